"""General waveforms: the rigorous cycle check of a 3 x 3 raft, and its verdicts against a dense reference.

Goals (issue "general waveforms"): a general 3 x 3 cycle check p99 <= 2 ms; over random general
commands, zero false passes against a dense reference (shapely polygons of the true outline at dense
instants of the cycle, built here, independent of the checker) and at least 90 % of the commands the
reference finds safe by 1 mm or more passed.

Run: ``python benchmarks/bench_general.py [--timing N] [--pairs N] [--samples S] [--seed K] [--only PART]
[--progress] [--start K] [--clock-offset-ms MS] [--workers W] [--raw PATH] [--check-brute N] [--json]``
(``--only reference --pairs 10000 --progress --workers 2``: the reference run alone over two processes, with
a progress line on stderr every 100 commands; ``--check-brute N``: the fast reference against the brute
force on the run's first N commands).
Timings are warm wall clock of ``CurveChecker.check`` (one numba call for every pair of the raft), and the
thread's CPU time beside it (on a shared machine the wall clock's tail is the scheduler's);
the reference's commands are one pair each (a column or a side-by-side pair, uniform centrelines,
amplitudes and phases).  The reference finds the least distance of the 720-vertex outlines over the 720
instants by a best-first search over coarse containing outlines (``reference_min``): the same figure as
measuring every instant (``reference_min_brute``, 1-2 s a command) in tens of milliseconds.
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


def _outline_body(n_verts):
    """Polar angles (rad) and radii (m) of the true outline's vertices: ``n_verts`` even angles and the knots."""
    d = np.array([k[0] for k in DESIGN.knots] + [DESIGN.knots[0][0] + 2 * math.pi])
    r = np.array([k[1] for k in DESIGN.knots] + [DESIGN.knots[0][1]])
    delta = np.unique(np.r_[np.linspace(-math.pi, math.pi, n_verts, endpoint=False),
                            [k[0] for k in DESIGN.knots if k[0] < math.pi]])
    return delta, np.interp(d[0] + np.mod(delta - d[0], 2 * math.pi), d, r)


def _place(delta, rr, phi, centre):
    """(m, n, 2) vertices of the outline ``(delta, rr)`` turned to each angle of ``phi`` about ``centre``."""
    th = delta[None, :] + np.asarray(phi)[:, None] - math.pi / 2
    return np.stack([centre[0] + rr * np.cos(th), centre[1] + rr * np.sin(th)], axis=-1)


def _outline_xy(phi, centre, n_verts):
    """(m, n, 2) vertices of the true outline (r linear in the polar angle between knots) at each angle."""
    return _place(*_outline_body(n_verts), phi, centre)


_COARSE = {}


def _coarse_body(n_verts, n_coarse):
    """A star polygon of about ``n_coarse`` vertices that contains the ``n_verts``-vertex outline.

    Its vertices are every k-th vertex ``P_k`` of the fine outline (and the knots), each pushed out from
    the boat's centre by the larger of its two sectors' factors ``s >= 1``, a sector's factor being the
    least that puts every fine vertex of the sector under the sector's chord.  Sound: the fine outline is
    star-shaped about the centre (radii > 0, polar angles increasing by < pi), so it is the union of its
    fan triangles (centre, v_j, v_j+1); each of those lies in the convex triangle (centre, s_k P_k,
    s_k P_k+1) of its sector, since its three corners do, and that triangle lies in the coarse one
    (centre, t_k P_k, t_k+1 P_k+1) with t >= s; so the fine outline lies in the coarse one, and at every
    instant (both turned by the same angle about the same centre) the coarse pair's distance is a lower
    bound of the fine pair's.  Each factor carries a relative 1e-9 more than needed: the float rotation
    moves a vertex by ~1e-17 m, far less than the >= 1e-11 m that leaves between the two outlines.
    """
    key = (n_verts, n_coarse)
    if key not in _COARSE:
        delta, rr = _outline_body(n_verts)
        n = len(delta)
        knots = [int(np.argmin(np.abs(delta - k[0]))) for k in DESIGN.knots if k[0] < math.pi]
        idx = np.unique(np.r_[np.linspace(0, n, n_coarse, endpoint=False).astype(int), knots])
        xy = np.stack([rr * np.cos(delta), rr * np.sin(delta)], axis=-1)
        fac = []
        for k0, k1 in zip(idx, np.r_[idx[1:], idx[0] + n]):
            p0, p1 = xy[k0], xy[k1 % n]
            nrm = np.array([p1[1] - p0[1], p0[0] - p1[0]])  # outward normal of the chord (vertices run CCW)
            c = float(nrm @ p0)
            if not c > 0.0 or not (delta[k1 % n] - delta[k0]) % (2 * math.pi) < math.pi:
                raise ValueError(f"coarse outline: sector {k0}-{k1} is not a proper fan (chord offset {c})")
            fac.append(max(1.0, float(np.max(xy[np.arange(k0, k1 + 1) % n] @ nrm)) / c) * (1.0 + 1e-9))
        fac = np.array(fac)
        _COARSE[key] = (delta[idx], rr[idx] * np.maximum(fac, np.roll(fac, 1)))  # P_k ends sectors k-1 and k
    return _COARSE[key]


def _pair_angles(kind, wa, wb, samples, shifts):
    p = DESIGN.pitch
    off = {"vertical": (0.0, -p), "horizontal": (p, 0.0)}[kind]
    th = np.linspace(0.0, 2 * math.pi, samples, endpoint=False)
    a = wa[0] + wa[1] * np.cos(th + wa[2])
    b = [wb[0] + wb[1] * np.cos(th + s + wb[2]) for s in shifts]
    return off, a, b


def reference_min_brute(kind, wa, wb, samples, n_verts=720, shifts=(0.0,)):
    """Least shapely distance along the cycle, over each shift (rad of ``w t``) of boat b's clock: every
    instant measured (the reference as first built; ``reference_min`` gives the same figure faster)."""
    off, a, bs = _pair_angles(kind, wa, wb, samples, shifts)
    pa = shapely.polygons(_outline_xy(a, (0.0, 0.0), n_verts))
    best = math.inf
    for b in bs:
        best = min(best, float(np.min(shapely.distance(pa, shapely.polygons(_outline_xy(b, off, n_verts))))))
    return best


def reference_min(kind, wa, wb, samples, n_verts=720, shifts=(0.0,), n_coarse=(12, 32, 96), batch=8, stats=None):
    """Least shapely distance along the cycle, over each shift (rad of ``w t``) of boat b's clock.

    The same figure as ``reference_min_brute`` (the fine outlines at every instant), by best-first search.
    The distance of coarse containing outlines (``_coarse_body``; ``n_coarse``: their vertex counts,
    coarsest first) at an instant and shift is a lower bound of the fine distance there.  Each level
    bounds the instants still live, measures the fine distance at the one of least bound (an upper bound
    of the minimum) and drops every instant whose bound exceeds the least fine distance found; on the
    last level's bounds the fine distance is measured in their order, ``batch`` instants at a time, until
    the least bound left exceeds the least fine distance found (or that is 0).  An instant dropped or left
    unmeasured has a fine distance >= its bound > the minimum, so the minimum is the one the brute force
    finds (up to shapely's rounding, ~1e-16 m).  ``stats``: a dict that receives the number of instants,
    of coarse and of fine measurements.
    """
    off, a, bs = _pair_angles(kind, wa, wb, samples, shifts)
    phi_a, phi_b = np.tile(a, len(bs)), np.concatenate(bs)
    ia = np.tile(np.arange(len(a)), len(bs))  # boat a's instant of each (shift, instant): one polygon each
    fd, fr = _outline_body(n_verts)
    levels = (n_coarse,) if isinstance(n_coarse, int) else tuple(n_coarse)
    counts = {"instants": len(phi_a), "coarse": 0, "fine": 0}

    def fine_at(sel):
        counts["fine"] += len(sel)
        return float(np.min(shapely.distance(shapely.polygons(_place(fd, fr, phi_a[sel], (0.0, 0.0))),
                                             shapely.polygons(_place(fd, fr, phi_b[sel], off)))))

    live, best = np.arange(len(phi_a)), math.inf
    for level, nc in enumerate(levels):
        cd, cr = _coarse_body(n_verts, nc)
        ua, inv = np.unique(ia[live], return_inverse=True)
        lb = shapely.distance(shapely.polygons(_place(cd, cr, a[ua], (0.0, 0.0)))[inv],
                              shapely.polygons(_place(cd, cr, phi_b[live], off)))
        counts["coarse"] += len(live)
        if level < len(levels) - 1:
            best = min(best, fine_at(live[[int(np.argmin(lb))]]))
        keep = lb <= best
        live, lb = live[keep], lb[keep]
        if best <= 0.0:
            break
    order = np.argsort(lb, kind="stable")
    pos = 0
    while pos < len(order) and best > 0.0 and lb[order[pos]] <= best:
        sel = order[pos:pos + batch]
        sel = sel[lb[sel] <= best]
        best = min(best, fine_at(live[sel]))
        pos += batch
    if stats is not None:
        for k, v in counts.items():
            stats[k] = stats.get(k, 0) + v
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


def reference_commands(n_cmds, seed):
    """The reference run's one-pair commands ``(i, kind, wa, wb)``: columns and side-by-side pairs in turn,
    every other two of them near-step; the same stream whatever part of it a run judges."""
    rng = np.random.default_rng(seed + 1)
    out = []
    for i in range(n_cmds):
        kind = ("vertical", "horizontal")[i % 2]
        phi0, amp, phase = _random_general(rng, 2, near_step=(i % 4 >= 2))
        out.append((i, kind, (float(phi0[0]), float(amp[0]), float(phase[0])),
                    (float(phi0[1]), float(amp[1]), float(phase[1]))))
    return out


def _shifts(clock_offset_s):
    e = 2 * math.pi / 1.5 * clock_offset_s
    return tuple(float(x) for x in np.linspace(-e, e, 5)) if clock_offset_s > 0 else (0.0,)


def _judge_chunk(job):
    """Check and reference for a chunk of commands (one worker's share): a row per command."""
    cmds, samples, clock_offset_s = job
    shifts = _shifts(clock_offset_s)
    rows = []
    for i, kind, wa, wb in cmds:
        t0 = time.perf_counter()
        if clock_offset_s > 0:
            r = curve_min(DESIGN, kind, wa, wb, clock_offset_s=clock_offset_s, stop_at_witness=True)
        else:
            r = curve_min(DESIGN, kind, wa, wb)
        t1 = time.perf_counter()
        ref = reference_min(kind, wa, wb, samples, shifts=shifts)
        rows.append((i, kind, wa, wb, bool(r.safe), ref, t1 - t0, time.perf_counter() - t1))
    return rows


def bench_reference(n_cmds, samples, seed, progress=False, start=0, clock_offset_s=0.0, workers=1, raw=None,
                    chunk=20):
    """Verdicts against the dense reference; with a clock offset, the check stops at the first contact (as the
    guard does) and the reference takes the least distance over 5 clock shifts across the band.  ``workers``
    processes share the commands (in chunks of ``chunk``); ``raw``: a path for the per-command rows (JSON)."""
    cmds = reference_commands(n_cmds, seed)[start:]  # drawn and skipped: disjoint stretches of one seed add up
    jobs = [(cmds[k:k + chunk], samples, clock_offset_s) for k in range(0, len(cmds), chunk)]
    t_start = time.perf_counter()
    false_pass, safe_1mm, passed_1mm, passed, unsafe_ref = 0, 0, 0, 0, 0
    worst, t_check, t_ref, rows = [], [], [], []
    if workers > 1:
        import concurrent.futures
        import multiprocessing

        pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
        results = pool.map(_judge_chunk, jobs)
    else:
        pool, results = None, map(_judge_chunk, jobs)
    try:
        for chunk_rows in results:
            for i, kind, wa, wb, safe, ref, tc, tr in chunk_rows:
                rows.append((i, kind, safe, ref))
                t_check.append(tc)
                t_ref.append(tr)
                passed += safe
                if ref <= 0.0:
                    unsafe_ref += 1
                    if safe:
                        false_pass += 1
                        worst.append((i, kind, wa, wb, ref))
                if ref >= 1e-3:
                    safe_1mm += 1
                    passed_1mm += safe
            done = len(rows)
            if progress and (done % 100 < chunk or done == len(cmds)):
                el = time.perf_counter() - t_start
                print(f"reference {start + done}/{n_cmds} (from {start})  {el:.0f} s elapsed, about "
                      f"{el / done * (len(cmds) - done):.0f} s "
                      f"left; false passes {false_pass}, safe by 1 mm {safe_1mm}, of those passed {passed_1mm}",
                      file=sys.stderr, flush=True)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    wall = time.perf_counter() - t_start
    res = {"commands": len(cmds), "from_command": start, "seed": seed, "clock_offset_s": clock_offset_s,
           "reference_samples_per_cycle": samples, "reference_vertices": 720, "workers": workers,
           "passed": passed, "reference_in_contact": unsafe_ref, "false_passes": false_pass,
           "reference_safe_by_1mm": safe_1mm, "of_those_passed": passed_1mm,
           "pass_rate_safe_by_1mm": passed_1mm / safe_1mm if safe_1mm else math.nan,
           "check_p50_ms": float(np.percentile(np.array(t_check) * 1e3, 50)) if t_check else math.nan,
           "reference_p50_ms": float(np.percentile(np.array(t_ref) * 1e3, 50)) if t_ref else math.nan,
           "wall_s": wall, "false_pass_examples": [str(w) for w in worst[:5]]}
    if raw:
        with open(raw, "w") as f:
            json.dump({"summary": res, "columns": ["command", "kind", "passed", "reference_min_m"],
                       "rows": [[i, k[0], int(s), ref] for i, k, s, ref in rows]}, f, separators=(",", ":"))
    return res


def check_brute(n_cmds, samples, seed, clock_offset_s=0.0, n_verts=720, start=0, progress=False):
    """The fast reference against the brute force on reference commands ``start`` to ``n_cmds - 1``: the
    largest difference of their least distances (m), the verdicts (in contact, safe by 1 mm) that differ, the
    times."""
    shifts = _shifts(clock_offset_s)
    worst, differ, tf, tb, n = 0.0, [], 0.0, 0.0, 0
    for i, kind, wa, wb in reference_commands(n_cmds, seed)[start:]:
        t0 = time.perf_counter()
        f = reference_min(kind, wa, wb, samples, n_verts=n_verts, shifts=shifts)
        t1 = time.perf_counter()
        b = reference_min_brute(kind, wa, wb, samples, n_verts=n_verts, shifts=shifts)
        tb += time.perf_counter() - t1
        tf += t1 - t0
        n += 1
        worst = max(worst, abs(f - b))
        if (f <= 0.0) != (b <= 0.0) or (f >= 1e-3) != (b >= 1e-3):
            differ.append((i, kind, wa, wb, f, b))
        if progress and (n % 20 == 0 or i + 1 == n_cmds):
            print(f"brute force {i + 1}/{n_cmds} (from {start}): largest difference {worst:.3g} m, verdicts that "
                  f"differ {len(differ)}", file=sys.stderr, flush=True)
    return {"commands": n, "from_command": start, "max_abs_diff_m": worst, "verdicts_differ": len(differ),
            "examples": [str(d) for d in differ[:5]], "fast_mean_ms": tf / max(n, 1) * 1e3,
            "brute_mean_ms": tb / max(n, 1) * 1e3}


def refine_near(raw, below_m, n_verts=2880, steps=400):
    """The commands of a ``--raw`` run (no clock offset) the reference put within ``below_m`` (m) of contact and
    the check passed, measured again in continuous time: about every local minimum of the 720 instants under
    0.5 mm, the instants one either side at ``steps`` sub-steps, with ``n_verts``-vertex outlines.  That
    distance is an upper bound of the true least distance (instants and inscribed vertices, up to the outline's
    chord error), so a check's certified lower bound above it, or a pass where it is 0, would be unsound."""
    with open(raw) as f:
        data = json.load(f)
    summ = data["summary"]
    if summ["clock_offset_s"] != 0.0:
        raise ValueError(f"{raw}: clock_offset_s={summ['clock_offset_s']!r}; refine_near takes runs without offset")
    near = sorted((ref, i) for i, _, ok, ref in data["rows"] if ok and 0.0 < ref < below_m)
    cmds = reference_commands(max(i for _, i in near) + 1 if near else 0, summ["seed"])
    fd, fr = _outline_body(720)
    gd, gr = _outline_body(n_verts)
    out = []
    for ref, i in near:
        _, kind, wa, wb = cmds[i]
        off, a, (b,) = _pair_angles(kind, wa, wb, 720, (0.0,))
        d = shapely.distance(shapely.polygons(_place(fd, fr, a, (0.0, 0.0))), shapely.polygons(_place(fd, fr, b, off)))
        best = math.inf
        for k in np.flatnonzero((d <= np.roll(d, 1)) & (d <= np.roll(d, -1)) & (d < 5e-4)):
            th = 2 * math.pi * (k + np.linspace(-1.0, 1.0, steps + 1)) / 720
            pa, pb = wa[0] + wa[1] * np.cos(th + wa[2]), wb[0] + wb[1] * np.cos(th + wb[2])
            best = min(best, float(np.min(shapely.distance(shapely.polygons(_place(gd, gr, pa, (0.0, 0.0))),
                                                           shapely.polygons(_place(gd, gr, pb, off))))))
        r = curve_min(DESIGN, kind, wa, wb, tol=1e-7)
        out.append({"command": i, "kind": kind, "reference_m": ref, "refined_m": best, "check": r.status,
                    "check_lower_bound_m": r.lower_bound, "check_least_found_m": r.least_found,
                    "unsound": bool(r.lower_bound > best or (best <= 0.0 and r.safe))})
    return out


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
    ap.add_argument("--workers", type=int, default=1, help="processes that share the reference commands")
    ap.add_argument("--raw", metavar="PATH", help="write the reference run's per-command rows (JSON) to PATH")
    ap.add_argument("--refine-near", type=float, default=0.0, metavar="M",
                    help="with --raw of a finished run: measure again, in continuous time, its passed commands "
                         "within M metres of contact")
    ap.add_argument("--check-brute", type=int, default=0, metavar="N",
                    help="compare the fast reference with the brute force on the first N reference commands")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    if a.workers < 1 or a.pairs < 0 or a.samples < 1 or a.check_brute < 0 or not (
            a.check_brute or 0 <= a.start <= a.pairs):
        ap.error(f"--workers {a.workers}, --pairs {a.pairs}, --samples {a.samples}, --start {a.start}, "
                 f"--check-brute {a.check_brute}: need workers >= 1, samples >= 1, 0 <= start <= pairs")
    if a.refine_near:
        if not a.raw:
            ap.error("--refine-near needs --raw PATH (a finished run's per-command rows)")
        rows = refine_near(a.raw, a.refine_near)
        for r in rows:
            print(json.dumps(r) if a.json else
                  f"command {r['command']} ({r['kind']}): reference {r['reference_m']:.3e} m, refined "
                  f"{r['refined_m']:.3e} m; check {r['check']}, lower bound {r['check_lower_bound_m']:.3e} m, "
                  f"least found {r['check_least_found_m']:.3e} m{'  UNSOUND' if r['unsound'] else ''}")
        return 1 if any(r["unsound"] for r in rows) else 0
    if a.check_brute:
        if not 0 <= a.start <= a.check_brute:
            ap.error(f"--start {a.start}, --check-brute {a.check_brute}: need 0 <= start <= N")
        r = check_brute(a.check_brute, a.samples, a.seed, clock_offset_s=a.clock_offset_ms * 1e-3, start=a.start,
                        progress=a.progress)
        print(json.dumps(r, indent=2) if a.json else
              f"fast reference against brute force, {r['commands']} commands: largest difference "
              f"{r['max_abs_diff_m']:.3g} m, verdicts that differ {r['verdicts_differ']}; mean "
              f"{r['fast_mean_ms']:.1f} ms against {r['brute_mean_ms']:.1f} ms per command")
        return 0 if r["verdicts_differ"] == 0 and r["max_abs_diff_m"] <= 1e-9 else 1
    parts = set(a.only or ("timing", "guard", "reference"))
    res = {}
    if "timing" in parts:
        res["timing_3x3"] = bench_timing(a.timing, a.seed)
    if "guard" in parts:
        res["guard_3x3"] = bench_guard(a.timing // 4, a.seed)
    if "reference" in parts:
        res["reference"] = bench_reference(a.pairs, a.samples, a.seed, progress=a.progress, start=a.start,
                                           clock_offset_s=a.clock_offset_ms * 1e-3, workers=a.workers, raw=a.raw)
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
          f"({100 * r['pass_rate_safe_by_1mm']:.1f} %, goal >= 90 %); check p50 {r['check_p50_ms']:.3f} ms, "
          f"reference p50 {r['reference_p50_ms']:.1f} ms; wall {r['wall_s']:.0f} s on {r['workers']} process(es)")
    for w in r["false_pass_examples"]:
        print("  false pass:", w)
    return 0 if r["false_passes"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
