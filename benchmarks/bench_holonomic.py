"""The holonomic controller's solve time per cycle (goal <= 50 ms), warm-started as in a closed loop.

For the paper's L and a 3 x 3 raft: the first (cold) solve, then ``--cycles`` solves of a wrench
request that drifts like a closed loop's (a random walk of surge, sway and yaw, partly beyond what the
admissible sets allow), each warm-started from the previous one (wall clock and the thread's CPU time; every output judged by the
tables' own lookup); and the solve times of the closed-loop
runs of ``experiments holonomic`` (yaw-hold and sway) when ``--closed-loop`` is given.

Run: ``python benchmarks/bench_holonomic.py [--cycles N] [--seed K] [--closed-loop] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from modboat_verify import Lattice
from modboat_verify.sim.holonomic import holonomic_controller


def _lattice(name):
    return Lattice.from_ascii("###\n###\n###") if name == "3x3" else Lattice.from_file(name)


def bench_solve(name, cycles, seed):
    lat = _lattice(name)
    t = time.perf_counter()
    ctl = holonomic_controller(lat)
    build = time.perf_counter() - t
    rng = np.random.default_rng(seed)
    top = float(ctl._fmax(np.zeros(lat.n)).sum())  # the raft's largest surge force, N
    w = np.zeros(3)
    ctl.solve(w)  # scipy's first call
    ctl.reset()
    t = time.perf_counter()
    ctl.solve((0.3 * top, 0.0, 0.0))
    cold = time.perf_counter() - t
    times, cpu, errors, inadmissible = [], [], [], 0
    for _ in range(cycles):
        w = 0.9 * w + rng.normal(0.0, 1.0, 3) * np.array([0.15 * top, 0.15 * top, 0.15 * top * lat.pitch])
        t, c = time.perf_counter(), time.thread_time()
        cmd = ctl.solve(w)
        cpu.append(time.thread_time() - c)
        times.append(time.perf_counter() - t)
        errors.append(ctl.last["error"] / top)
        p = cmd.ordered(lat.ids).phi0  # judged by the tables' own lookup, not by the solver's report
        inadmissible += any(ctl.tables[k].lookup(p[a], p[b]) not in ("every-phase", "zero-phase")
                            for k, a, b in ctl.pairs)
    ms, cms = np.array(times) * 1e3, np.array(cpu) * 1e3
    return {"boats": lat.n, "pairs_constrained": len(ctl.pairs), "library": len(ctl._lib), "tables_s": build,
            "cold_ms": cold * 1e3, "cycles": cycles, "p50_ms": float(np.percentile(ms, 50)),
            "p90_ms": float(np.percentile(ms, 90)), "p99_ms": float(np.percentile(ms, 99)), "max_ms": float(ms.max()),
            "cpu_p50_ms": float(np.percentile(cms, 50)), "cpu_p99_ms": float(np.percentile(cms, 99)),
            "cpu_max_ms": float(cms.max()), "over_50ms": int(np.sum(ms > 50.0)),
            "cpu_over_50ms": int(np.sum(cms > 50.0)), "inadmissible": inadmissible,
            "median_error_of_top": float(np.median(errors))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=300, help="warm solves per raft (default 300)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--closed-loop", action="store_true",
                    help="also the solve times of 'experiments holonomic' (60 s runs; about a minute)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    res = {name: bench_solve(name, a.cycles, a.seed) for name in ("L", "3x3")}
    if a.closed_loop:
        from modboat_verify.sim.holonomic import holonomic_experiments

        out = holonomic_experiments(seconds=60.0, seed=a.seed)
        res["closed_loop"] = {f"{c} {task}": {k: row[task]["holonomic"][k] for k in (
            "solve_ms_p50", "solve_ms_p99", "solve_ms_max", "solve_cpu_ms_p50", "solve_cpu_ms_p99", "solve_cpu_ms_max")}
            for c, row in out["configs"].items() for task in row}
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    for name in ("L", "3x3"):
        r = res[name]
        print(f"{name:4s} {r['boats']} boats, {r['pairs_constrained']} constrained pairs, library "
              f"{r['library']}: tables and library {r['tables_s']:.1f} s, cold solve {r['cold_ms']:.1f} ms; "
              f"{r['cycles']} warm solves: wall p50 {r['p50_ms']:.1f} ms  p90 {r['p90_ms']:.1f} ms  "
              f"p99 {r['p99_ms']:.1f} ms  max {r['max_ms']:.1f} ms  over 50 ms {r['over_50ms']}; thread CPU p50 "
              f"{r['cpu_p50_ms']:.1f} ms  p99 {r['cpu_p99_ms']:.1f} ms  max {r['cpu_max_ms']:.1f} ms  over 50 ms "
              f"{r['cpu_over_50ms']}  (goal <= 50 ms); outside the tables {r['inadmissible']}; median error "
              f"{100 * r['median_error_of_top']:.1f} % of the raft's largest force")
    for k, v in res.get("closed_loop", {}).items():
        print(f"closed loop {k} (screening included): wall p50 {v['solve_ms_p50']:.1f} ms, p99 {v['solve_ms_p99']:.1f} ms, "
              f"max {v['solve_ms_max']:.1f} ms; CPU p50 {v['solve_cpu_ms_p50']:.1f} ms, p99 {v['solve_cpu_ms_p99']:.1f} ms, "
              f"max {v['solve_cpu_ms_max']:.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
