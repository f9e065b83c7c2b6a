"""Benchmark: design-space sweeps and the polyomino sweep on the executors.

The four goals of the design tools, on the 2-core project machine:
- map: a 16 x 16 map of (r_p, theta_w) for the paper's tables, obligations H V D X: <= 10 min;
- boundary: the largest safe r_p at theta_w = 0.62 rad, to 1e-5 m: <= 2 min;
- poly: every fixed polyomino up to 10 boats (certify --max-boats 10 --workers 2): <= 5 min;
- cluster: the same up to 12 boats on a Dask LocalCluster of 2 workers: the throughput, and the speed-up
  from 1 worker to 2 (every K-th chunk of 400 polyominoes, --cluster-sample K; the throughput is per
  polyomino swept), in wall time and per CPU-second of the workers;
- chunks (not in the default set): consecutive chunks of one size in this process, CPU time per chunk,
  the rate a worker keeps with a warm memo (--chunk-boats 12 --chunk-first 500 --chunks 5).

Usage: python benchmarks/bench_sweep.py [--only map,boundary,poly,cluster,chunks] [--map-n 16] [--max-boats 10]
       [--cluster-boats 12] [--cluster-sample K] [--workers 2] [--chunk-boats N --chunk-first I --chunks K]

Prints one line per goal as it finishes, then the table of all of them.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

ROWS: list[tuple[str, str, str]] = []  # (what, measured, goal)


def _load() -> str:
    try:
        return "load average %.1f" % os.getloadavg()[0]
    except OSError:
        return "load average unknown"


def _map(n: int, workers: int) -> None:
    from modboat_verify.proof.executor import make_executor
    from modboat_verify.design_tools.sweep import run_sweep

    load = _load()
    with tempfile.TemporaryDirectory() as tmp, make_executor(workers=workers) as ex:
        t = time.perf_counter()
        res = run_sweep(axes=[f"r_p=0.010:0.025:{n}", f"theta_w=0.3:1.2:{n}"], out=tmp, executor=ex, progress="map")
        dt = time.perf_counter() - t
    c = res.counts()
    evals = sum(p["evaluations"] for p in res.points)
    line = (f"{dt:.0f} s on {ex.name} ({load} at the start); safe {c['safe']}, unsafe {c['unsafe']}, undecided "
            f"{c['undecided']}, invalid {c['invalid']}; {evals / 1e6:.1f} M kernel evaluations")
    print(f"{n} x {n} map of (r_p, theta_w), H V D X: {line}", flush=True)
    ROWS.append((f"{n} x {n} map of (r_p, theta_w), H V D X", line, "<= 600 s"))


def _boundary(workers: int) -> None:
    from modboat_verify.proof.executor import make_executor
    from modboat_verify.design_tools.sweep import run_sweep

    load = _load()
    with make_executor(workers=workers) as ex:
        t = time.perf_counter()
        res = run_sweep(axes=["r_p=0.010:0.0190:4"], boundary_tol=1e-5, executor=ex)
        dt = time.perf_counter() - t
    for b in res.boundaries:
        line = (f"{b['safe_value']:.7f} m +- {b['tolerance']:g} (next: {b['unsafe']}); {dt:.0f} s on {ex.name} "
                f"({load})")
        print(f"largest safe r_p at theta_w = 0.62 rad: {line}", flush=True)
        ROWS.append(("largest safe r_p at theta_w = 0.62 rad, to 1e-5 m", line, "<= 120 s"))
    if not res.boundaries:
        print(f"no change of verdict on the grid; {dt:.1f} s", flush=True)


def _timed_chunk(task):
    """sweep_polyomino_chunk and the CPU time (s) the worker spent on it (a shared machine's wall time is not)."""
    from modboat_verify.proof.configurations import sweep_polyomino_chunk

    t = time.process_time()
    out = sweep_polyomino_chunk(task)
    return out, time.process_time() - t


def _poly(max_boats: int, scheduler: str | None, workers: int | None, sample: int = 1) -> float:
    """Sweep every fixed polyomino up to max_boats boats on an executor; return polyominoes per second."""
    from modboat_verify.model.design import TailDesign
    from modboat_verify.proof import certification
    from modboat_verify.proof.configurations import POLYOMINO_SWEEP, pack_polyominoes, sweep_polyomino_chunk
    from modboat_verify.proof.executor import make_executor

    design = TailDesign.modboat()
    base = {"design": design.to_sections(), "name": design.name, "margin_m": 0.0,
            "settings": POLYOMINO_SWEEP.to_dict(), "transition": design.assumed_motor_model}
    t0 = time.perf_counter()
    tasks = []
    for n in range(1, max_boats + 1):  # packed as certify packs them
        tasks += [{**base, "packed_cells": p} for p in pack_polyominoes(n, certification._CHUNK)]
    tasks = tasks[::sample]
    t_enum = time.perf_counter() - t0
    load = _load()
    with make_executor(scheduler, workers) as ex:
        # the workers' start-up (imports, numba's cache, clearance fields) is not part of the throughput
        ex.map(sweep_polyomino_chunk, [{**base, "cells": [[[0, 0], [1, 0]]]}] * ex.workers)
        t = time.perf_counter()
        timed = ex.map(_timed_chunk, tasks, progress=f"polyominoes <= {max_boats} on {ex.name}")
        dt = time.perf_counter() - t
    out = [c for c, _ in timed]
    cpu = sum(s for _, s in timed)
    count = sum(c["swept"] + c["one_column"] for c in out)
    swept = sum(c["swept"] for c in out)
    note = "" if sample == 1 else f" (every {sample}th chunk)"
    print(f"polyominoes up to {max_boats} boats{note} on {ex.name}: {count} ({swept} swept) in {dt:.1f} s "
          f"+ {t_enum:.1f} s enumeration ({load} at the start, {_load()} at the end): {count / dt:.0f} "
          f"polyominoes/s wall; {count / cpu:.0f} per CPU-second of the workers ({cpu:.1f} s), "
          f"{ex.workers * count / cpu:.0f}/s on {ex.workers} idle cores", flush=True)
    return count / dt


def _chunks(boats: int, first: int, count: int) -> None:
    """Consecutive chunks of 400 polyominoes of ``boats`` cells in this process, as a worker runs them: CPU time each.

    Chunk ``first`` is swept once to warm the process (numba, fields, memo),
    then ``count`` chunks after it, each timed on its own.
    """
    import itertools

    from modboat_verify.model.design import TailDesign
    from modboat_verify.proof import certification
    from modboat_verify.proof.configurations import POLYOMINO_SWEEP, pack_polyominoes, sweep_polyomino_chunk

    design = TailDesign.modboat()
    base = {"design": design.to_sections(), "name": design.name, "margin_m": 0.0,
            "settings": POLYOMINO_SWEEP.to_dict(), "transition": design.assumed_motor_model}
    packs = list(itertools.islice(pack_polyominoes(boats, certification._CHUNK), first, first + count + 1))
    sweep_polyomino_chunk({**base, "packed_cells": packs[0]})
    load = _load()
    rates, cpu_all, n_all = [], 0.0, 0
    for p in packs[1:]:
        t = time.process_time()
        out = sweep_polyomino_chunk({**base, "packed_cells": p})
        cpu = time.process_time() - t
        n = out["swept"] + out["one_column"]
        rates.append(n / cpu)
        cpu_all += cpu
        n_all += n
    line = (f"{n_all} polyominoes in {cpu_all:.1f} CPU-s: {n_all / cpu_all:.0f} per CPU-second "
            f"(chunks {min(rates):.0f}-{max(rates):.0f}); {load} at the start, {_load()} at the end")
    print(f"{boats}-boat chunks {first + 1}-{first + count} of 400 in one process: {line}", flush=True)
    ROWS.append((f"{boats}-boat chunks {first + 1}-{first + count} in one process (CPU time)", line, "per core"))


def _certify_poly(max_boats: int, workers: int) -> None:
    from modboat_verify.proof.certification import certify
    from modboat_verify.proof.executor import make_executor

    load = _load()
    with make_executor(workers=workers) as ex:
        t = time.perf_counter()
        cert = certify(configurations=[], max_boats=max_boats, executor=ex)
        dt = time.perf_counter() - t
    total = sum(cert.configurations["by_size"].values())
    line = (f"{total:,} polyominoes ({cert.configurations['certified']:,} swept, "
            f"{cert.configurations['commands']:,} commands) in {dt:.0f} s ({load}); configurations phase "
            f"{cert.timings_s['configurations']:.0f} s, verdict {cert.verdict}")
    print(f"certify --max-boats {max_boats} --workers {workers}: {line}", flush=True)
    ROWS.append((f"every fixed polyomino up to {max_boats} boats (`certify --max-boats {max_boats} --workers "
                 f"{workers}`)", line, "<= 300 s"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="map,boundary,poly,cluster")
    ap.add_argument("--map-n", type=int, default=16)
    ap.add_argument("--max-boats", type=int, default=10)
    ap.add_argument("--cluster-boats", type=int, default=12)
    ap.add_argument("--cluster-sample", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-boats", type=int, default=12)
    ap.add_argument("--chunk-first", type=int, default=500)
    ap.add_argument("--chunks", type=int, default=5)
    args = ap.parse_args()
    only = set(args.only.split(","))
    if "map" in only:
        _map(args.map_n, args.workers)
    if "boundary" in only:
        _boundary(args.workers)
    if "poly" in only:
        _certify_poly(args.max_boats, args.workers)
    if "chunks" in only:
        _chunks(args.chunk_boats, args.chunk_first, args.chunks)
    if "cluster" in only:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print("cluster: Dask distributed is not installed (pip install -e '.[cluster]'); skipped")
        else:
            one = _poly(args.cluster_boats, "local:1", None, args.cluster_sample)
            two = _poly(args.cluster_boats, "local:2", None, args.cluster_sample)
            line = (f"{one:.0f} per s on 1 worker, {two:.0f} per s on 2 (speed-up {two / one:.2f}x; every "
                    f"{args.cluster_sample}th chunk of 400)")
            print(f"LocalCluster, polyominoes up to {args.cluster_boats} boats: {line}", flush=True)
            ROWS.append((f"polyominoes up to {args.cluster_boats} boats on a Dask LocalCluster", line,
                         "throughput, speed-up 1 -> 2 workers"))
    if ROWS:
        print("\n| what | measured | goal |\n|---|---|---|")
        for what, measured, goal in ROWS:
            print(f"| {what} | {measured} | {goal} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
