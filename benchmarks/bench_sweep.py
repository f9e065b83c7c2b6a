"""Benchmark: design-space sweeps and the polyomino sweep on the executors.

Goals on the 2-core project machine:
- a 16 x 16 map of (r_p, theta_w) for the paper's tables, obligations H V D X: <= 10 min;
- the largest safe r_p at theta_w = 0.62 rad, to 1e-5 m: <= 2 min;
- every fixed polyomino up to 10 boats (certify --max-boats 10): <= 5 min;
- the same up to 12 boats on a LocalCluster of 2 workers: the throughput, and the speed-up from 1 worker to 2.

Usage: python benchmarks/bench_sweep.py [--only map,boundary,poly,cluster] [--map-n 16] [--max-boats 10]
       [--cluster-boats 12] [--cluster-sample K] [--workers 2]

``--cluster-sample K`` sweeps every K-th chunk of polyominoes only (the throughput is per polyomino swept).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time


def _map(n: int, workers: int) -> None:
    from modboat_verify.proof.executor import make_executor
    from modboat_verify.proof.sweep import run_sweep

    with tempfile.TemporaryDirectory() as tmp, make_executor(workers=workers) as ex:
        t = time.perf_counter()
        res = run_sweep(axes=[f"r_p=0.010:0.025:{n}", f"theta_w=0.3:1.2:{n}"], out=tmp, executor=ex, progress="map")
        dt = time.perf_counter() - t
    c = res.counts()
    print(f"{n} x {n} map of (r_p, theta_w), H V D X, {ex.name}: {dt:.1f} s (goal 600 s); "
          f"safe {c['safe']}, unsafe {c['unsafe']}, invalid {c['invalid']}", flush=True)


def _boundary(workers: int) -> None:
    from modboat_verify.proof.executor import make_executor
    from modboat_verify.proof.sweep import run_sweep

    with make_executor(workers=workers) as ex:
        t = time.perf_counter()
        res = run_sweep(axes=["r_p=0.010:0.0190:4"], boundary_tol=1e-5, executor=ex)
        dt = time.perf_counter() - t
    for b in res.boundaries:
        print(f"largest safe r_p at theta_w = 0.62 rad: {b['safe_value']:.7f} m +- {b['tolerance']:g} "
              f"(next: {b['unsafe']}); {dt:.1f} s on {ex.name} (goal 120 s)", flush=True)
    if not res.boundaries:
        print(f"no change of verdict on the grid; {dt:.1f} s", flush=True)


def _poly(max_boats: int, scheduler: str | None, workers: int | None, sample: int = 1) -> float:
    """Sweep every fixed polyomino up to max_boats boats on an executor; return polyominoes per second."""
    from modboat_verify.model.design import TailDesign
    from modboat_verify.model.lattice import fixed_polyominoes
    from modboat_verify.proof import certification
    from modboat_verify.proof.configurations import POLYOMINO_SWEEP, sweep_polyomino_chunk
    from modboat_verify.proof.executor import make_executor

    design = TailDesign.modboat()
    base = {"design": design.to_sections(), "name": design.name, "margin_m": 0.0,
            "settings": POLYOMINO_SWEEP.to_dict(), "transition": "synchronized"}
    t0 = time.perf_counter()
    tasks = []
    for n in range(1, max_boats + 1):
        polys = [[list(map(int, c)) for c in cells] for cells in fixed_polyominoes(n)]
        for i in range(0, len(polys), certification._CHUNK):
            tasks.append({**base, "cells": polys[i:i + certification._CHUNK]})
    tasks = tasks[::sample]
    t_enum = time.perf_counter() - t0
    with make_executor(scheduler, workers) as ex:
        t = time.perf_counter()
        out = ex.map(sweep_polyomino_chunk, tasks, progress=f"polyominoes <= {max_boats} on {ex.name}")
        dt = time.perf_counter() - t
    count = sum(c["swept"] + c["one_column"] for c in out)
    swept = sum(c["swept"] for c in out)
    note = "" if sample == 1 else f" (every {sample}th chunk)"
    print(f"polyominoes up to {max_boats} boats{note} on {ex.name}: {count} ({swept} swept) in {dt:.1f} s "
          f"+ {t_enum:.1f} s enumeration: {count / dt:.0f} polyominoes/s", flush=True)
    return count / dt


def _certify_poly(max_boats: int, workers: int) -> None:
    from modboat_verify.proof.certification import certify
    from modboat_verify.proof.executor import make_executor

    with make_executor(workers=workers) as ex:
        t = time.perf_counter()
        cert = certify(configurations=[], max_boats=max_boats, executor=ex)
        dt = time.perf_counter() - t
    total = sum(cert.configurations["by_size"].values())
    print(f"certify --max-boats {max_boats} --workers {workers}: {total} polyominoes "
          f"({cert.configurations['certified']} swept) in {dt:.1f} s (goal 300 s), verdict {cert.verdict}; "
          f"configurations phase {cert.timings_s['configurations']:.1f} s", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="map,boundary,poly,cluster")
    ap.add_argument("--map-n", type=int, default=16)
    ap.add_argument("--max-boats", type=int, default=10)
    ap.add_argument("--cluster-boats", type=int, default=12)
    ap.add_argument("--cluster-sample", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    only = set(args.only.split(","))
    if "boundary" in only:
        _boundary(args.workers)
    if "map" in only:
        _map(args.map_n, args.workers)
    if "poly" in only:
        _certify_poly(args.max_boats, args.workers)
    if "cluster" in only:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print("cluster: Dask distributed is not installed (pip install -e '.[cluster]'); skipped")
            return 0
        one = _poly(args.cluster_boats, "local:1", None, args.cluster_sample)
        two = _poly(args.cluster_boats, "local:2", None, args.cluster_sample)
        print(f"LocalCluster speed-up from 1 worker to 2: {two / one:.2f}x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
