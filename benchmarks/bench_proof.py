"""Benchmark: the independent proof checker on the paper's committed certificate, and its evaluator.

Targets: ``check-proof`` of the paper's design <= 30 s on the idle project machine (2 cores), run as
``python -m modboat_verify.independent`` (the checker alone in its process);
the proof <= 20 MB; the checker's own evaluator against the numba kernel on 10^5 random pairs, the
largest difference inside the two stated error bounds (kernel: it never under-reports and
over-reports by at most ``kernel_error_bound``; checker: its inscribed polygons over-report by at
most ``2 e``).

Usage: python benchmarks/bench_proof.py [--pairs N]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CERT = ROOT / "proofs" / "certificates" / "modboat.json"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--pairs", type=int, default=100_000, help="random pairs for the evaluator comparison")
    args = ap.parse_args()
    from modboat_verify.kernel.clearance import kernel_error_bound, pair_offset, signed_clearance
    from modboat_verify.model.design import TailDesign
    from modboat_verify.independent.check_outline import own_outline, polygon_distance
    from modboat_verify.independent.check_proof import CHECKER_N, load_proof

    ok = True
    size = CERT.with_name("modboat.proof.npz").stat().st_size
    meta, _ = load_proof(CERT.with_name("modboat.proof.npz"))
    counts = ", ".join(f"{k} {v['leaves']}" for k, v in meta["obligations"].items())
    print(f"proof of the paper's design: {size / 1e6:.3f} MB, {meta['n_leaves']} leaves ({counts}) (goal <= 20 MB)")
    ok &= size <= 20e6
    design_file = ROOT / "modboat_verify" / "data" / "modboat.toml"
    t = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "modboat_verify.independent", "check-proof", str(CERT), "--design",
                          str(design_file)], check=False, capture_output=True, text=True)
    dt = time.perf_counter() - t
    rows = run.stdout.split("\n  statements ")
    counts = {r.split(":", 1)[0]: r.count("\n    ") for r in rows[1:]}
    print(f"python -m modboat_verify.independent check-proof proofs/certificates/modboat.json --design ...: exit "
          f"{run.returncode}, {dt:.1f} s wall, fresh process (goal <= 30 s idle); statements "
          + ", ".join(f"{k} {v}" for k, v in counts.items()))
    ok &= run.returncode == 0 and dt <= 30

    d = TailDesign.modboat()
    o = own_outline(d.knots, n=CHECKER_N)
    kerr = kernel_error_bound(d)
    rng = np.random.default_rng(20261216)
    n = args.pairs
    kinds = ("vertical", "horizontal", "diagonal-right", "diagonal-left")
    lo, hi, apart, t_eval = np.inf, -np.inf, 0, 0.0
    for i, kind in enumerate(kinds):
        m = n // len(kinds) + (1 if i < n % len(kinds) else 0)
        a, b = rng.uniform(-np.pi, np.pi, m), rng.uniform(-np.pi, np.pi, m)
        k = signed_clearance(d, kind, a, b)
        t = time.perf_counter()
        p = polygon_distance(o, pair_offset(d, kind), a, b)
        t_eval += time.perf_counter() - t
        sel = k > 0
        apart += int(sel.sum())
        if sel.any():
            g = k[sel] - p[sel]
            lo, hi = min(lo, float(g.min())), max(hi, float(g.max()))
        meet = ~sel
        if meet.any() and float(p[meet].max()) > 2 * o.chord_error:
            print(f"  {kind}: the kernel reports contact where the checker's polygons are "
                  f"{float(p[meet].max()) * 1e3:.6f} mm apart")
            ok = False
    inside = lo >= -2 * o.chord_error - 1e-12 and hi <= kerr + 1e-12
    print(f"evaluator vs kernel on {n} random pairs ({apart} apart): kernel - checker in "
          f"[{lo * 1e6:+.4f}, {hi * 1e6:+.4f}] um; stated bounds [-{2 * o.chord_error * 1e6:.4f}, "
          f"+{kerr * 1e6:.4f}] um: {'inside' if inside else 'OUTSIDE'}; checker {t_eval / n * 1e6:.0f} us per pair "
          f"({o.n_vertices}-vertex polygons)")
    ok &= inside
    # the finer polygons (for leaves next to a contact) against the kernel, and both against shapely's distance
    from modboat_verify.independent.check_proof import CHECKER_REFINE
    import shapely

    fine = own_outline(d.knots, n=CHECKER_N * CHECKER_REFINE[-1])
    m = max(1000, n // 20)
    a, b = rng.uniform(-np.pi, np.pi, m), rng.uniform(-np.pi, np.pi, m)
    k = signed_clearance(d, "vertical", a, b)
    t = time.perf_counter()
    p = polygon_distance(fine, pair_offset(d, "vertical"), a, b)
    t_fine = time.perf_counter() - t
    sel = k > 0
    g = k[sel] - p[sel]
    inside_f = g.min() >= -2 * fine.chord_error - 1e-12 and g.max() <= kerr + 1e-12
    print(f"finer polygons ({fine.n_vertices} vertices) vs kernel on {m} vertical pairs: kernel - checker in "
          f"[{g.min() * 1e6:+.4f}, {g.max() * 1e6:+.4f}] um; stated [-{2 * fine.chord_error * 1e6:.4f}, "
          f"+{kerr * 1e6:.4f}] um: {'inside' if inside_f else 'OUTSIDE'}; {t_fine / m * 1e6:.0f} us per pair")
    ok &= bool(inside_f)
    for poly, label in ((o, "coarse"), (fine, "finer")):
        q = 300
        t = time.perf_counter()
        mine = polygon_distance(poly, pair_offset(d, "vertical"), a[:q], b[:q])
        t_mine = time.perf_counter() - t
        t = time.perf_counter()
        ga = shapely.polygons([poly.boundary(x) for x in a[:q]])
        gb = shapely.polygons([poly.boundary(y, pair_offset(d, "vertical")) for y in b[:q]])
        ref = shapely.distance(ga, gb)
        t_ref = time.perf_counter() - t
        same = float(np.abs(mine - ref).max())
        print(f"{label} polygons: the checker's distance vs shapely's on {q} pairs: largest difference "
              f"{same:.1e} m; checker {t_mine / q * 1e6:.0f} us, shapely {t_ref / q * 1e6:.0f} us per pair "
              f"(shapely / checker = {t_ref / t_mine:.1f}x)")
        ok &= same <= 1e-15
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
