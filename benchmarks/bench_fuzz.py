"""Throughput of the fuzz campaigns (examples per second), against the targets of issue 6.

Run: ``python benchmarks/bench_fuzz.py [--seconds S]``.  Prints one line per
target and whether it meets its floor (allocation >= 1000/s, guard >= 200/s;
the others are reported).  Start-up (compiling, building the guard's fields)
is excluded, as in a campaign; the Hypothesis phase is included.
"""

from __future__ import annotations

import argparse
import sys

from modboat_verify.testing.fuzz import run_campaign

__all__ = ["main", "FLOORS"]

FLOORS = {"allocation": 1000.0, "guard": 200.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=5.0, help="budget per target (s)")
    ap.add_argument("--seed", type=int, default=20261213)
    args = ap.parse_args(argv)
    ok = True
    for target in ("allocation", "kernel", "guard", "controller"):
        res = run_campaign(target, seconds=args.seconds, seed=args.seed)
        st = res.per_target[target]
        rate = st["examples"] / st["elapsed_s"]
        floor = FLOORS.get(target)
        verdict = "" if floor is None else (f"  (floor {floor:.0f}/s: {'ok' if rate >= floor else 'BELOW'})")
        ok &= floor is None or rate >= floor
        print(f"fuzz {target:<11} {rate:9.0f} examples/s  ({st['examples']} in {st['elapsed_s']:.1f} s, "
              f"start-up {st['startup_s']:.1f} s){verdict}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
