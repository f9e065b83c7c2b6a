"""Closed-loop simulator speed: a 60 s run of the five-boat L with guard and monitor (target <= 1 s), and the
full ``experiments`` table (target <= 5 min).

Usage: ``python benchmarks/bench_sim.py [--json] [--quick]``; ``--quick`` skips the full table.
"""

from __future__ import annotations

import json
import math
import sys
import time

__all__ = ["main"]


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    from modboat_verify import Lattice, Setpoint
    from modboat_verify.kernel.warmup import warmup
    from modboat_verify.sim.experiments import run_experiments
    from modboat_verify.sim.plant import MotionCapture, Plant
    from modboat_verify.sim.simulator import Simulator, setpoint_schedule

    warmup()
    lat = Lattice.from_file("L")
    sp = setpoint_schedule([(0.0, Setpoint(0.04, 0.0)), (30.0, Setpoint(0.04, math.pi))])
    # One run to build/load the guard's clearance fields and compile kernels: not part of the figure.
    Simulator(lat, plant=Plant.tank(), mocap=MotionCapture.optitrack()).run(sp, 3.0)
    times = []
    for seed in range(5):
        sim = Simulator(lat, plant=Plant.tank(), mocap=MotionCapture.optitrack(), seed=seed)
        t0 = time.perf_counter()
        r = sim.run(sp, 60.0)
        times.append(time.perf_counter() - t0)
    best, worst = min(times), max(times)
    fig = {
        "l_60s_run_s_best": best,
        "l_60s_run_s_worst": worst,
        "realtime_factor_best": 60.0 / best,
        "target_s": 1.0,
        "meets_target": worst <= 1.0,
        "decisions": len(r.decisions),
        "monitor_kernel_evaluations": r.monitor["kernel_evaluations"],
        "steps": int(r.t.size - 1),
    }
    print(f"L, 60 s (guard + monitor + tracker noise): best {best:.3f} s, worst {worst:.3f} s "
          f"({60.0 / best:.0f}x real time; target <= 1 s: {'ok' if fig['meets_target'] else 'MISSED'})")
    print(f"  {fig['steps']} steps, {fig['decisions']} guard decisions, {fig['monitor_kernel_evaluations']} monitor "
          "kernel evaluations")
    if "--quick" not in args:
        t0 = time.perf_counter()
        out = run_experiments(repeats=5, seed=0)
        el = time.perf_counter() - t0
        fig.update(experiments_s=el, experiments_runs=len(out["runs"]), experiments_target_s=300.0,
                   experiments_meets_target=el <= 300.0)
        print(f"experiments (5 repeats, variants included): {el:.1f} s for {len(out['runs'])} table runs "
              f"(target <= 300 s: {'ok' if el <= 300.0 else 'MISSED'})")
    if "--json" in args:
        print(json.dumps(fig, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
