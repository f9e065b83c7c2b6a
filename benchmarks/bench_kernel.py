"""Kernel benchmark, side by side: the project, shapely at 720 and 4,096 vertices, coal, and the floor.

Run ``python benchmarks/bench_kernel.py [--pairs N] [--json]`` from the
repository root.  On the same motor-angle pairs of the paper's design, for the
vertical and horizontal pair kinds and two angle sets (uniform in
(-pi, pi]^2, and near contact: |clearance| < 1 mm), it times, interleaved in
one process and repeated (medians).  Single-threaded figures are the calling
thread's CPU time (``time.thread_time``), so a loaded machine's preemptions do
not count; the all-threads figures are wall-clock:

* the project: batched ``signed_clearance`` on one thread and on every
  thread numba has, batched ``collides`` on one thread;
* shapely (vectorised ``shapely.polygons``, then ``shapely.distance`` +
  ``shapely.intersects``) with 720- and 4,096-vertex outline polygons, the
  build and the queries timed separately;
* coal (the optional ``bench`` extra): each outline as its convex sectors
  extruded to 1 m tall prisms (taller than any 2-D depth, so coal's signed
  distance is the 2-D one), nine sector-pair ``coal.distance`` calls per pair
  from Python, combined as the kernel does (least distance, or minus the
  largest depth); skipped with a note when coal is not installed;
* the floor: the trigonometry of both angles plus one support evaluation per
  outline, in numba.

It prints the per-pair times, the ratios, the load average before and after,
and how far the references are from the kernel where apart.  Figures are
printed, never asserted.  ``modboat-verify bench`` is the single-kernel
benchmark (map, fresh-process cache check) that works without the repository.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numba
import numpy as np
from numba import njit

from modboat_verify.kernel import _kernels
from modboat_verify.kernel.clearance import collides, pair_offset, signed_clearance
from modboat_verify.kernel.outline import outline_table
from modboat_verify.kernel.warmup import warmup
from modboat_verify.model.design import TailDesign

PAIR_KINDS = ("vertical", "horizontal")
COAL_PRISM_HEIGHT = 1.0  # m


@njit(cache=True)
def _floor(vx, vy, pq, bk, sc, sec, dx, dy, pa, pb, out):
    """The floor: per pair, both angles' cosine and sine and one support evaluation per outline."""
    for k in range(len(pa)):
        psi_a = pa[k] - 0.5 * math.pi
        psi_b = pb[k] - 0.5 * math.pi
        ca = math.cos(psi_a)
        sa = math.sin(psi_a)
        cb = math.cos(psi_b)
        sb = math.sin(psi_b)
        x, y = _kernels._supp_k(vx, vy, pq, bk, 0, sec[0], sec[1], ca * sc[0, 0] - sa * sc[0, 1],
                                sa * sc[0, 0] + ca * sc[0, 1], 0, sec[0], sec[1], cb * sc[0, 0] - sb * sc[0, 1],
                                sb * sc[0, 0] + cb * sc[0, 1], ca, sa, cb, sb, dx, dy, -dx, -dy)
        out[k] = x + y


def _cpu_time(fn) -> float:
    """CPU seconds of the calling thread for one call (a loaded machine's preemptions excluded)."""
    t = time.thread_time()
    fn()
    return time.thread_time() - t


def _wall_time(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def _angle_sets(design, pairs: int, rng) -> dict:
    sets = {}
    for kind in PAIR_KINDS:
        pa = math.pi - 2.0 * math.pi * rng.random(pairs)
        pb = math.pi - 2.0 * math.pi * rng.random(pairs)
        sets[(kind, "uniform")] = (pa, pb)
        qa, qb = [], []
        got = 0
        while got < pairs:
            ca = math.pi - 2.0 * math.pi * rng.random(20 * pairs)
            cb = math.pi - 2.0 * math.pi * rng.random(20 * pairs)
            c = signed_clearance(design, kind, ca, cb)
            m = np.abs(c) < 1e-3
            qa.append(ca[m])
            qb.append(cb[m])
            got += int(m.sum())
        sets[(kind, "near")] = (np.concatenate(qa)[:pairs].copy(), np.concatenate(qb)[:pairs].copy())
    return sets


def _shapely_polygons(design, phi, centre, n):
    import shapely

    delta = np.linspace(-math.pi, math.pi, n, endpoint=False)
    r = design.radius(delta)
    ang = delta[None, :] + (phi[:, None] - math.pi / 2.0)
    coords = np.stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)], axis=-1)
    return shapely.polygons(coords)


def _shapely(design, kind, pa, pb, n):
    """(build s, query s, distance, intersects) for the vertex count n."""
    import shapely

    dx, dy = pair_offset(design, kind)
    t = time.thread_time()
    a = _shapely_polygons(design, pa, (0.0, 0.0), n)
    b = _shapely_polygons(design, pb, (dx, dy), n)
    t_build = time.thread_time() - t
    t = time.thread_time()
    dist = shapely.distance(a, b)
    hit = shapely.intersects(a, b)
    t_query = time.thread_time() - t
    return t_build, t_query, dist, hit


class _Coal:
    """The outline's convex sectors as coal prisms (built once), queried pair by pair."""

    def __init__(self, design):
        import coal

        self.coal = coal
        t = outline_table(design)
        self.shapes = []
        for s in range(t.n_sectors):
            o, e = t.sec_off[s], t.sec_off[s + 1]
            pts = coal.StdVec_Vec3s()
            for x, y in zip(t.vx[o:e], t.vy[o:e]):
                pts.append(np.array([x, y, 0.0]))
                pts.append(np.array([x, y, COAL_PRISM_HEIGHT]))
            self.shapes.append(coal.Convex.convexHull(pts, False, ""))
        self.req = coal.DistanceRequest()
        self.req.enable_signed_distance = True

    def _tf(self, psi, cx, cy):
        c, s = math.cos(psi), math.sin(psi)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return self.coal.Transform3s(rot, np.array([cx, cy, 0.0]))

    def clearance(self, design, kind, pa, pb) -> np.ndarray:
        coal = self.coal
        dx, dy = pair_offset(design, kind)
        out = np.empty(len(pa))
        for k in range(len(pa)):
            ta = self._tf(pa[k] - 0.5 * math.pi, 0.0, 0.0)
            tb = self._tf(pb[k] - 0.5 * math.pi, dx, dy)
            best = math.inf
            depth = 0.0
            overlap = False
            for sa in self.shapes:
                for sb in self.shapes:
                    res = coal.DistanceResult()
                    d = coal.distance(sa, ta, sb, tb, self.req, res)
                    if d <= 0.0:
                        overlap = True
                        depth = max(depth, -d)
                    else:
                        best = min(best, d)
            out[k] = -depth if overlap else best
        return out


def run(pairs: int, baseline_pairs: int, coal_pairs: int, repeats: int, seed: int) -> dict:
    design = TailDesign.modboat()
    warmup()
    t = outline_table(design)
    load_before = os.getloadavg()
    threads = numba.get_num_threads()
    sets = _angle_sets(design, pairs, np.random.default_rng(seed))
    try:
        coal_ref = _Coal(design)
    except ImportError:
        coal_ref = None
    floor_out = np.empty(pairs)
    for (kind, _), (pa, pb) in list(sets.items())[:1]:
        dx, dy = pair_offset(design, kind)
        _floor(t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, dx, dy, pa, pb, floor_out)
    times: dict = {}
    agree: dict = {}

    def add(key, name, seconds, n):
        times.setdefault(key, {}).setdefault(name, []).append(1e6 * seconds / n)

    for rep in range(repeats):
        for key, (pa, pb) in sets.items():
            kind = key[0]
            dx, dy = pair_offset(design, kind)
            n = len(pa)
            numba.set_num_threads(1)
            add(key, "signed_clearance_1t", _cpu_time(lambda: signed_clearance(design, kind, pa, pb)), n)
            add(key, "collides_1t", _cpu_time(lambda: collides(design, kind, pa, pb)), n)
            add(key, "floor", _cpu_time(
                lambda: _floor(t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, dx, dy, pa, pb, floor_out)), n)
            numba.set_num_threads(threads)
            add(key, f"signed_clearance_{threads}t", _wall_time(lambda: signed_clearance(design, kind, pa, pb)), n)
            add(key, f"collides_{threads}t", _wall_time(lambda: collides(design, kind, pa, pb)), n)
            kern = signed_clearance(design, kind, pa, pb)
            nb = min(baseline_pairs, n)
            for nv, nbv in ((720, nb), (4096, max(1, nb // 10))):
                tb, tq, dist, hit = _shapely(design, kind, pa[:nbv], pb[:nbv], nv)
                add(key, f"shapely{nv}_build", tb, nbv)
                add(key, f"shapely{nv}_query", tq, nbv)
                if rep == 0:
                    apart = ~hit & (kern[:nbv] > 0)
                    agree[(key, f"shapely{nv}")] = (float(np.max(np.abs(dist[apart] - kern[:nbv][apart])))
                                                    if apart.any() else None)
            if coal_ref is not None:
                nc = min(coal_pairs, n)
                s = time.thread_time()
                cc = coal_ref.clearance(design, kind, pa[:nc], pb[:nc])
                add(key, "coal", time.thread_time() - s, nc)
                if rep == 0:
                    agree[(key, "coal")] = float(np.max(np.abs(cc - kern[:nc])))
    med = {f"{k[0]}/{k[1]}": {name: float(np.median(v)) for name, v in d.items()} for k, d in times.items()}
    return {
        "design": design.name,
        "pairs": pairs,
        "shapely720_pairs": min(baseline_pairs, pairs),
        "shapely4096_pairs": max(1, min(baseline_pairs, pairs) // 10),
        "coal_pairs": min(coal_pairs, pairs) if coal_ref is not None else 0,
        "coal": coal_ref is not None,
        "threads": threads,
        "repeats": repeats,
        "load_before": list(load_before),
        "load_after": list(os.getloadavg()),
        "us_per_pair_median": med,
        "max_abs_difference_m": {f"{k[0][0]}/{k[0][1]}/{k[1]}": v for k, v in agree.items()},
    }


def format_report(r: dict) -> str:
    th = r["threads"]
    lines = [
        f"kernel side by side: design {r['design']}, {r['pairs']} pairs per set (shapely-720 "
        f"{r['shapely720_pairs']}, shapely-4096 {r['shapely4096_pairs']}, coal {r['coal_pairs']}), "
        f"medians of {r['repeats']} interleaved repeats",
        "load average before %.2f %.2f %.2f, after %.2f %.2f %.2f" % (*r["load_before"], *r["load_after"]),
    ]
    if not r["coal"]:
        lines.append("coal is not installed (pip install -e '.[bench]'): its columns are skipped")
    for key, m in r["us_per_pair_median"].items():
        sc = m["signed_clearance_1t"]
        lines.append(f"{key}")
        lines.append(f"  signed_clearance 1 thread  {sc:8.3f} us/pair CPU  ({th} threads {m[f'signed_clearance_{th}t']:.3f} wall)")
        lines.append(f"  collides 1 thread          {m['collides_1t']:8.3f} us/pair CPU  ({th} threads {m[f'collides_{th}t']:.3f} wall)")
        lines.append(f"  floor (trig + 1 support per outline) {m['floor']:.3f} us/pair: signed_clearance is "
                     f"{sc / m['floor']:.1f} x the floor")
        for nv in (720, 4096):
            b, q = m[f"shapely{nv}_build"], m[f"shapely{nv}_query"]
            lines.append(f"  shapely-{nv:<4d} build {b:8.1f} + query {q:8.1f} us/pair: "
                         f"{(b + q) / sc:8.0f} x (queries only {q / sc:.0f} x)")
        if "coal" in m:
            lines.append(f"  coal (9 sector pairs, Python calls) {m['coal']:8.1f} us/pair: {m['coal'] / sc:.0f} x")
    lines.append("max |reference - kernel| (m; shapely where both apart, coal everywhere):")
    for k, v in r["max_abs_difference_m"].items():
        lines.append(f"  {k:36s} {'-' if v is None else f'{v:.3g}'}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=100_000, help="pairs per set (default 100000)")
    ap.add_argument("--baseline-pairs", type=int, default=2_000,
                    help="pairs for shapely-720 (a tenth of them for shapely-4096; default 2000)")
    ap.add_argument("--coal-pairs", type=int, default=300, help="pairs for coal (default 300)")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved repeats (default 5)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    for name in ("pairs", "baseline_pairs", "coal_pairs", "repeats"):
        if getattr(a, name) < 1:
            ap.error(f"--{name.replace('_', '-')}={getattr(a, name)} must be >= 1")
    r = run(a.pairs, a.baseline_pairs, a.coal_pairs, a.repeats, a.seed)
    print(json.dumps(r, indent=2) if a.json else format_report(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
