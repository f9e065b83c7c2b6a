"""General waveforms: the rigorous cycle check of a 3 x 3 raft, and its verdicts against a dense reference.

Goals (issue "general waveforms"): a general 3 x 3 cycle check p99 <= 2 ms; over random general
commands, zero false passes against a dense reference (shapely polygons of the true outline at dense
instants of the cycle, built here, independent of the checker) and at least 90 % of the commands the
reference finds safe by 1 mm or more passed.

Run: ``python benchmarks/bench_general.py [--timing N] [--pairs N] [--samples S] [--seed K] [--only PART]
[--progress] [--start K] [--clock-offset-ms MS] [--json]`` (``--only reference --pairs 10000 --progress``: the reference run alone, with a
progress line on stderr every 100 commands).
Timings are warm wall clock of ``CurveChecker.check`` (one numba call for every pair of the raft), and the
thread's CPU time beside it (on a shared machine the wall clock's tail is the scheduler's);
the reference's commands are one pair each (a column or a side-by-side pair, uniform centrelines,
amplitudes and phases), since the reference costs tens of milliseconds per command.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
import shapely

from modboat_verify import Lattice, TailDesign
from modboat_verify.kernel.checker import REACH_SLACK, PairChecker
from modboat_verify.kernel.curve import CurveChecker, curve_min

DESIGN = TailDesign.modboat()


def _outline_xy(phi, centre, n_verts):
    """(m, n, 2) vertices of the true outline (r linear in the polar angle between knots) at each angle."""
    d = np.array([k[0] for k in DESIGN.knots] + [DESIGN.knots[0][0] + 2 * math.pi])
    r = np.array([k[1] for k in DESIGN.knots] + [DESIGN.knots[0][1]])
    delta = np.unique(np.r_[np.linspace(-math.pi, math.pi, n_verts, endpoint=False),
                            [k[0] for k in DESIGN.knots if k[0] < math.pi]])
    rr = np.interp(d[0] + np.mod(delta - d[0], 2 * math.pi), d, r)
    th = delta[None, :] + np.asarray(phi)[:, None] - math.pi / 2
    return np.stack([centre[0] + rr * np.cos(th), centre[1] + rr * np.sin(th)], axis=-1)


def reference_min(kind, wa, wb, samples, n_verts=720, shifts=(0.0,)):
    """Least shapely distance along the cycle, over each shift (rad of ``w t``) of boat b's clock."""
    p = DESIGN.pitch
    off = {"vertical": (0.0, -p), "horizontal": (p, 0.0)}[kind]
    th = np.linspace(0.0, 2 * math.pi, samples, endpoint=False)
    a = wa[0] + wa[1] * np.cos(th + wa[2])
    pa = shapely.polygons(_outline_xy(a, (0.0, 0.0), n_verts))
    best = math.inf
    for s in shifts:
        b = wb[0] + wb[1] * np.cos(th + s + wb[2])
        best = min(best, float(np.min(shapely.distance(pa, shapely.polygons(_outline_xy(b, off, n_verts))))))
    return best


def _random_general(rng, n, *, near_step=False):
    if near_step:  # a holonomic controller's typical command: centrelines and phases spread a little
        phi0 = rng.uniform(-0.6, 0.6) + rng.normal(0.0, 0.25, n)
        phase = rng.normal(0.0, 0.6, n)
    else:
        phi0 = rng.uniform(-math.pi, math.pi, n)
        phase = rng.uniform(-math.pi, math.pi, n)
    return np.clip(phi0, -math.pi, math.pi), rng.uniform(0.0, 2.5, n), phase


def bench_timing(n_cmds, seed):
    lat = Lattice.from_ascii("###\n###\n###")
    idx = {b: i for i, b in enumerate(lat.ids)}
    pairs = [(k, idx[a], idx[b]) for k, a, b in lat.pairs_within(2.0 * DESIGN.r_max * (1.0 + REACH_SLACK))]
    pc = PairChecker(DESIGN)
    plain = CurveChecker(pc, pairs)
    offset = CurveChecker(pc, pairs, clock_offset_s=float(DESIGN.clock_offset_s))  # the design's phase-locked motors
    rng = np.random.default_rng(seed)
    out = {}
    ms = f"{DESIGN.clock_offset_s * 1e3:g} ms"
    cases = (("uniform, every pair", False, False, plain), ("uniform, stop at first witness", False, True, plain),
             ("near step, every pair", True, False, plain),
             (f"near step, clock offset {ms}", True, False, offset),
             (f"near step, clock offset {ms}, stop at first", True, True, offset))
    for label, near, stop, cc in cases:
        times, cpu, safe = [], [], 0
        cc.check(*_random_general(rng, 9), 1.5)  # warm
        for _ in range(n_cmds):
            phi0, amp, phase = _random_general(rng, 9, near_step=near)
            c0 = time.thread_time()
            t0 = time.perf_counter()
            ok, _ = cc.check(phi0, amp, phase, 1.5, stop_at_witness=stop)
            times.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
            safe += ok
        t = np.array(times) * 1e3
        c = np.array(cpu) * 1e3
        out[label] = {"p50_ms": float(np.percentile(t, 50)), "p99_ms": float(np.percentile(t, 99)),
                      "max_ms": float(t.max()), "cpu_p50_ms": float(np.percentile(c, 50)),
                      "cpu_p99_ms": float(np.percentile(c, 99)), "proven_safe": safe, "commands": n_cmds}
    return out


def bench_guard(n_cmds, seed):
    """Warm ``Guard.check`` decisions (cycle, cycle change, stop plan, under the design's phase-locked motors)."""
    from modboat_verify import Guard

    lat = Lattice.from_ascii("###\n###\n###")
    g = Guard(lat, DESIGN, waveform="general")
    rng = np.random.default_rng(seed + 2)

    def cmd():
        phi0, amp, phase = _random_general(rng, 9, near_step=True)
        return {"period_s": 1.5, "boats": [{"id": i, "phi0": float(p), "amplitude": float(a), "phase": float(f)}
                                           for i, p, a, f in zip(lat.ids, phi0, amp, phase)]}

    g.check(cmd())
    times, cpu, verdicts = [], [], []
    for _ in range(n_cmds):
        c = cmd()
        c0 = time.thread_time()
        d = g.check(c)
        cpu.append(time.thread_time() - c0)
        times.append(d.check_time_s)
        verdicts.append(d.verdict)
    t = np.array(times) * 1e3
    c = np.array(cpu) * 1e3
    return {"p50_ms": float(np.percentile(t, 50)), "p99_ms": float(np.percentile(t, 99)),
            "cpu_p50_ms": float(np.percentile(c, 50)), "cpu_p99_ms": float(np.percentile(c, 99)),
            "max_ms": float(t.max()), "passed": verdicts.count("pass"), "commands": n_cmds}


def bench_reference(n_cmds, samples, seed, progress=False, start=0, clock_offset_s=0.0):
    """Verdicts against the dense reference; with a clock offset, the check stops at the first contact (as the
    guard does) and the reference takes the least distance over 5 clock shifts across the band."""
    e = 2 * math.pi / 1.5 * clock_offset_s
    shifts = tuple(np.linspace(-e, e, 5)) if clock_offset_s > 0 else (0.0,)
    rng = np.random.default_rng(seed + 1)
    t_start = time.perf_counter()
    false_pass, safe_1mm, passed_1mm, passed, unsafe_ref = 0, 0, 0, 0, 0
    worst = []
    t_check = []
    for i in range(n_cmds):
        kind = ("vertical", "horizontal")[i % 2]
        phi0, amp, phase = _random_general(rng, 2, near_step=(i % 4 >= 2))
        if i < start:  # drawn and skipped: runs over disjoint stretches of one seed's commands add up
            continue
        wa, wb = (phi0[0], amp[0], phase[0]), (phi0[1], amp[1], phase[1])
        t0 = time.perf_counter()
        if clock_offset_s > 0:
            r = curve_min(DESIGN, kind, wa, wb, clock_offset_s=clock_offset_s, stop_at_witness=True)
        else:
            r = curve_min(DESIGN, kind, wa, wb)
        t_check.append(time.perf_counter() - t0)
        ref = reference_min(kind, wa, wb, samples, shifts=shifts)
        passed += r.safe
        if ref <= 0.0:
            unsafe_ref += 1
            if r.safe:
                false_pass += 1
                worst.append((kind, wa, wb, ref))
        if ref >= 1e-3:
            safe_1mm += 1
            passed_1mm += r.safe
        if progress and ((i + 1) % 100 == 0 or i + 1 == n_cmds):
            el = time.perf_counter() - t_start
            done = i + 1 - start
            print(f"reference {i + 1}/{n_cmds} (from {start})  {el:.0f} s elapsed, about "
                  f"{el / done * (n_cmds - i - 1):.0f} s "
                  f"left; false passes {false_pass}, safe by 1 mm {safe_1mm}, of those passed {passed_1mm}",
                  file=sys.stderr, flush=True)
    return {"commands": n_cmds - start, "from_command": start, "clock_offset_s": clock_offset_s,
            "reference_samples_per_cycle": samples, "passed": passed,
            "reference_in_contact": unsafe_ref, "false_passes": false_pass,
            "reference_safe_by_1mm": safe_1mm, "of_those_passed": passed_1mm,
            "pass_rate_safe_by_1mm": passed_1mm / safe_1mm if safe_1mm else math.nan,
            "check_p50_ms": float(np.percentile(np.array(t_check) * 1e3, 50)),
            "false_pass_examples": [str(w) for w in worst[:5]]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timing", type=int, default=2000, help="random 3 x 3 commands timed per distribution")
    ap.add_argument("--pairs", type=int, default=200, help="random one-pair commands judged by the reference")
    ap.add_argument("--clock-offset-ms", type=float, default=0.0,
                    help="reference run under this clock offset between the two boats (ms)")
    ap.add_argument("--start", type=int, default=0, help="skip the first K reference commands (split a long run)")
    ap.add_argument("--samples", type=int, default=720, help="reference instants per cycle")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", choices=("timing", "guard", "reference"), action="append",
                    help="run only this part (repeatable; default: all three)")
    ap.add_argument("--progress", action="store_true", help="a progress line on stderr every 100 reference commands")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    parts = set(a.only or ("timing", "guard", "reference"))
    res = {}
    if "timing" in parts:
        res["timing_3x3"] = bench_timing(a.timing, a.seed)
    if "guard" in parts:
        res["guard_3x3"] = bench_guard(a.timing // 4, a.seed)
    if "reference" in parts:
        res["reference"] = bench_reference(a.pairs, a.samples, a.seed, progress=a.progress, start=a.start,
                                           clock_offset_s=a.clock_offset_ms * 1e-3)
    if a.json:
        print(json.dumps(res, indent=2))
        return 0 if res.get("reference", {}).get("false_passes", 0) == 0 else 1
    if "timing_3x3" in res:
        print("general 3 x 3 cycle check (12 kernel pairs, 8 diagonal pairs settled by their bound), warm:")
    for label, r in res.get("timing_3x3", {}).items():
        print(f"  {label:44s} p50 {r['p50_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  max {r['max_ms']:.3f} ms  "
              f"(CPU p50 {r['cpu_p50_ms']:.3f} ms  p99 {r['cpu_p99_ms']:.3f} ms)  "
              f"proven safe {r['proven_safe']}/{r['commands']}   (goal p99 <= 2 ms)")
    if "guard_3x3" in res:
        r = res["guard_3x3"]
        print(f"general guard decision, 3 x 3, phase-locked motors (cycle, cycle change, stop plan), near-step commands: "
              f"p50 {r['p50_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  max {r['max_ms']:.3f} ms  (CPU p50 "
              f"{r['cpu_p50_ms']:.3f} ms  p99 {r['cpu_p99_ms']:.3f} ms)  passed {r['passed']}/{r['commands']}   "
              f"(goal p99 <= 2 ms)")
    if "reference" not in res:
        return 0
    r = res["reference"]
    print(f"dense reference ({r['reference_samples_per_cycle']} instants per cycle, 720-vertex shapely outlines), "
          f"{r['commands']} one-pair commands, clock offset {r['clock_offset_s'] * 1e3:g} ms:")
    print(f"  passed {r['passed']}, reference in contact {r['reference_in_contact']}, "
          f"false passes {r['false_passes']} (goal 0)")
    print(f"  safe by >= 1 mm: {r['reference_safe_by_1mm']}, passed {r['of_those_passed']} "
          f"({100 * r['pass_rate_safe_by_1mm']:.1f} %, goal >= 90 %); check p50 {r['check_p50_ms']:.3f} ms")
    for w in r["false_pass_examples"]:
        print("  false pass:", w)
    return 0 if r["false_passes"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
