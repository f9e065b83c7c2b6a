"""General waveforms with ``proofs=True``: what the leaves cost the guard, and what ``audit --check`` costs.

Run: ``python benchmarks/bench_general_evidence.py [--commands N] [--seed K] [--transition MODEL]``.
A 3 x 3 raft under the design's declared motor model (phase-locked: leaves over ``(w t, clock offset)``),
random in-step-ish general commands (one centreline, amplitude and phase for the raft, phases spread by
0.05 rad per boat) until ``N`` pass; prints the decision's wall clock with and without proofs, the size
of a passed record, and the independent checker's time to re-prove the log.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from modboat_verify import Guard, Lattice
from modboat_verify.independent.check_audit import check_audit


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commands", type=int, default=30, help="passed commands to time (default 30)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--transition", default=None, help="motor model (default: the design's declared one)")
    args = ap.parse_args(argv)
    lat = Lattice.from_ascii("###\n###\n###")
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "audit.jsonl"
        g = Guard(lat, waveform="general", proofs=True, audit_log=str(log), transition=args.transition)
        plain = Guard(lat, waveform="general", transition=args.transition)
        with_p, without, passes, tried = [], [], 0, 0
        while passes < args.commands and tried < 20 * args.commands:
            tried += 1
            phi0, amp, f = rng.uniform(-0.4, 0.4), rng.uniform(0.3, 1.0), rng.uniform(-math.pi, math.pi)
            cmd = {"period_s": 1.5, "boats": [{"id": i, "phi0": phi0, "amplitude": amp, "phase": f + 0.05 * j}
                                              for j, i in enumerate(lat.ids)]}
            t = time.perf_counter()
            plain.check(cmd)
            without.append(time.perf_counter() - t)
            t = time.perf_counter()
            d = g.check(cmd)
            with_p.append(time.perf_counter() - t)
            passes += d.verdict == "pass"
        g.close()
        recs = [json.loads(x) for x in log.read_text().splitlines()]
        sizes = [len(json.dumps(r)) for r in recs if r.get("verdict") == "pass"]
        t = time.perf_counter()
        r = check_audit(log)
        dt = time.perf_counter() - t
    print(f"3 x 3, {g.transition} motors: {passes} of {tried} commands passed")
    for name, v in (("without proofs", without), ("with proofs   ", with_p)):
        print(f"decision {name}: p50 {1e3 * np.median(v):.2f} ms, p99 {1e3 * np.percentile(v, 99):.2f} ms")
    print(f"passed record: p50 {np.median(sizes) / 1e3:.0f} kB")
    print(f"audit --check: {'VERIFIED' if r.verified else 'FAILED'}, {dt:.1f} s for {r.decisions} decisions "
          f"({dt / max(r.decisions, 1):.2f} s each), {r.leaves} leaves")
    return 0 if r.verified else 1


if __name__ == "__main__":
    raise SystemExit(main())
