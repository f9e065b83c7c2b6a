"""Benchmark: certify the paper's design (its configurations; cold and warm) and every fixed polyomino up to N boats.

Targets (issue 4): the paper's design with its configurations <= 30 s on the project machine, cold
(including building the clearance fields); every fixed polyomino up to 8 boats <= 5 min.

Usage: python benchmarks/bench_certify.py [--max-boats N] [--skip-polyominoes]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time


def _cold_run() -> float:
    """A fresh process with an empty field cache: numba kernels load from their cache, fields are rebuilt."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, MODBOAT_VERIFY_CACHE=tmp)
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "modboat_verify", "certify", "--quiet"], env=env, check=True,
                       stdout=subprocess.DEVNULL)
        return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--max-boats", type=int, default=8)
    ap.add_argument("--skip-polyominoes", action="store_true")
    args = ap.parse_args()
    from modboat_verify.proof.certification import certify

    cold = _cold_run()
    print(f"paper design, paper configurations, cold process (fields rebuilt): {cold:.1f} s (target 30 s)")
    t = time.perf_counter()
    cert = certify()
    warm = time.perf_counter() - t
    print(f"paper design, paper configurations, warm (in process): {warm:.1f} s; verdict {cert.verdict}")
    print("  phases: " + ", ".join(f"{k} {v:.2f} s" for k, v in cert.timings_s.items()))
    if args.skip_polyominoes:
        return
    t = time.perf_counter()
    cert = certify(configurations=[], max_boats=args.max_boats,
                   progress=lambda m: print("  " + m, file=sys.stderr) if "polyominoes" in m else None)
    dt = time.perf_counter() - t
    conf = cert.configurations
    print(f"every fixed polyomino up to {args.max_boats} boats: {dt:.1f} s (target 300 s for 8); "
          f"{conf['certified']} swept, {conf['one_column']} one-column, {conf['commands']} commands; "
          f"by size {conf['by_size']}; verdict {cert.verdict}")
    print(f"  per configuration: {1000 * cert.timings_s['configurations'] / max(conf['certified'], 1):.1f} ms")


if __name__ == "__main__":
    main()
