"""Agreement check: the clearance kernel against its frozen predecessor, pair by pair.

Run ``python benchmarks/check_kernel_agreement.py [--pairs N]`` from the
repository root.  On N random pairs (default 10^6) of the paper's design and
N more spread over random piecewise-linear designs, for the four pair kinds
and two general offsets, each split between uniformly random motor angles
and pairs near contact (|clearance| < 1 mm, kept from a larger uniform
sample), it compares ``_kernels.clearance_many``, its warm-started form
``clearance_many_warm`` (the offset's warm-start table built as the wrappers build it)
and ``collides_many`` (at margins 0 and 1 mm) with the kernel as it was before issue 26
(``benchmarks/_kernel_v1.py``, the same outline tables).  It prints the
largest difference per design family, pair kind and set, and exits 1 when a
difference exceeds ``--tol`` (default 1e-12 m; where both overlap, beyond EPA's own
stopping gap ``_EPA_TOL`` = 1e-11 m: the warm-started kernel reaches the deepest edge
from another start) or a decision differs away from the margin (outside +-1e-11 m of it).

It is a check for people changing the kernel, not a unit test: the default
tier's fast version against the shapely reference is
``tests/test_kernel_agreement.py``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _kernel_v1 as old  # noqa: E402

from modboat_verify.kernel import _kernels as new  # noqa: E402
from modboat_verify.kernel.clearance import PAIRS, pair_offset  # noqa: E402
from modboat_verify.kernel.outline import outline_table  # noqa: E402
from modboat_verify.model.design import TailDesign  # noqa: E402

GENERAL_OFFSETS = ((0.1, 0.23), (0.2286, -0.1524))  # m: beyond the four named kinds (e.g. a 2-cell offset)


def random_design(rng, base: TailDesign) -> TailDesign:
    """A random piecewise-linear outline: 3 to 9 knots, radii 0.02..0.09 m, one of them near the tip."""
    n = int(rng.integers(3, 10))
    d = np.sort(rng.uniform(-math.pi, math.pi, n - 1))
    d = np.concatenate([d, [0.0]]) if not np.any(np.abs(d) < 1e-3) else d
    d = np.unique(np.round(d, 9))
    d = d[(d > -math.pi + 1e-6) & (d < math.pi - 1e-6)]
    r = rng.uniform(0.02, 0.07, len(d))
    r[np.argmin(np.abs(d))] = rng.uniform(0.06, 0.09)
    r_end = float(rng.uniform(0.02, 0.07))
    knots = [[-math.pi, r_end], *([float(a), float(b)] for a, b in zip(d, r)), [math.pi, r_end]]
    return base.replace(tail={"profile": "piecewise-linear", "r_t": base.r_t, "knots": knots})


def _args(design):
    t = outline_table(design)
    return (t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, t.sup)


def _sets(args, dx, dy, n, rng):
    pa = math.pi - 2.0 * math.pi * rng.random(n)
    pb = math.pi - 2.0 * math.pi * rng.random(n)
    ca = math.pi - 2.0 * math.pi * rng.random(20 * n)
    cb = math.pi - 2.0 * math.pi * rng.random(20 * n)
    c = np.empty(len(ca))
    new.clearance_many(*args, dx, dy, ca, cb, c)
    m = np.abs(c) < 1e-3
    if m.sum() < n:  # few contacts for this offset: the closest pairs instead
        m = np.argsort(np.abs(c))[:n]
    return {"uniform": (pa, pb), "near": (ca[m][:n].copy(), cb[m][:n].copy())}


_WARM: dict = {}


def _warm(args, dx, dy):
    """The warm-start table and coarse supports of this outline and offset, as the wrappers build them."""
    key = (id(args[0]), dx, dy)
    if key not in _WARM:
        g = new._WARM_GRID
        wk = np.empty(g * g, dtype=np.int16)
        wu = np.empty((g * g, 2), dtype=np.float32)
        new.warm_table(*args, dx, dy, g, wk, wu)
        supc = np.empty((len(args[5]) - 1, new._COARSE_SAMPLES))
        new.coarse_support(args[0], args[1], args[5], supc)
        _WARM[key] = (wk, wu, supc)
    return _WARM[key]


def compare(args, dx, dy, pa, pb):
    n = len(pa)
    o1 = np.empty(n)
    o2 = np.empty(n)
    o3 = np.empty(n)
    old.clearance_many(*args, dx, dy, pa, pb, o1)
    new.clearance_many(*args, dx, dy, pa, pb, o2)
    # the warm-started path (what signed_clearance runs for batches of 4096 pairs or more)
    wk, wu, supc = _warm(args, dx, dy)
    new.clearance_many_warm(*args[:7], supc, dx, dy, wk, wu, pa, pb, o3)
    both = (o1 <= 0.0) & (o3 <= 0.0)
    d3 = np.abs(o1 - o3)
    d3[both] = np.maximum(d3[both] - new._EPA_TOL, 0.0)
    # EPA stops once its bounds agree to _EPA_TOL (GJK to _GJK_TOL), so where both overlap the two
    # kernels' depths may differ by that much when they approach the same edge from different starts
    both = (o1 <= 0.0) & (o2 <= 0.0)
    diff = np.abs(o1 - o2)
    diff[both] = np.maximum(diff[both] - new._EPA_TOL, 0.0)
    worst = max(float(np.max(diff)), float(np.max(d3))) if n else 0.0
    bad_decisions = 0
    for margin in (0.0, 1e-3):
        c1 = np.empty(n, dtype=np.bool_)
        c2 = np.empty(n, dtype=np.bool_)
        old.collides_many(*args, dx, dy, pa, pb, margin, c1)
        new.collides_many(*args, dx, dy, pa, pb, margin, c2)
        away = np.abs(o1 - margin) > 1e-11
        bad_decisions += int(np.sum((c1 != c2) & away))
        bad_decisions += int(np.sum((c2 != (o2 <= margin)) & away))
    return worst, bad_decisions, float(np.mean(o1 <= 0.0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=1_000_000, help="pairs per design family (default 10^6)")
    ap.add_argument("--designs", type=int, default=20, help="random piecewise-linear designs (default 20)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tol", type=float, default=1e-12, help="largest allowed |new - old| in m (default 1e-12)")
    a = ap.parse_args(argv)
    if a.pairs < 24 or a.designs < 1:
        ap.error("--pairs must be >= 24 and --designs >= 1")
    rng = np.random.default_rng(a.seed)
    base = TailDesign.modboat()
    offsets = [(k, None) for k in sorted(PAIRS)] + [(f"offset {o}", o) for o in GENERAL_OFFSETS]
    families = [("modboat", [base])] + [("random piecewise-linear", [random_design(rng, base) for _ in range(a.designs)])]
    print(f"load average {os.getloadavg()[0]:.2f}; tolerance {a.tol:g} m")
    failed = False
    total = 0
    t0 = time.perf_counter()
    for fam, designs in families:
        per = max(1, a.pairs // (len(designs) * len(offsets) * 2))
        rows = {}
        for design in designs:
            args = _args(design)
            for name, off in offsets:
                dx, dy = pair_offset(design, name if off is None else off)
                for sname, (pa, pb) in _sets(args, dx, dy, per, rng).items():
                    w, bad, contact = compare(args, dx, dy, pa, pb)
                    total += len(pa)
                    r = rows.setdefault((name, sname), [0.0, 0, 0, 0.0])
                    r[0] = max(r[0], w)
                    r[1] += bad
                    r[2] += len(pa)
                    r[3] += contact * len(pa)
        print(f"{fam} ({len(designs)} design{'s' if len(designs) > 1 else ''}):")
        for (name, sname), (w, bad, cnt, contact) in rows.items():
            flag = "" if w <= a.tol and bad == 0 else "   <-- FAIL"
            failed |= bool(flag)
            print(f"  {name:26s} {sname:8s} {cnt:8d} pairs, {100 * contact / cnt:5.1f} % in contact: "
                  f"max |new - old| {w:.3g} m, {bad} decisions differ{flag}")
    print(f"{total} pairs in {time.perf_counter() - t0:.0f} s: {'FAIL' if failed else 'agree'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
