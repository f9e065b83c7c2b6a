"""Run every ``benchmarks/bench_*.py`` with its default settings and print their figures.

Usage: ``python benchmarks/run_all.py [NAME ...]``, e.g. ``python benchmarks/run_all.py kernel``
to run only ``bench_kernel.py``.  Each benchmark takes its own options when run
directly (see ``benchmarks/README.md``).  Exits 1 if any benchmark fails.
"""

import subprocess
import sys
import time
from pathlib import Path

__all__ = ["main"]


def main(argv=None) -> int:
    wanted = set(sys.argv[1:] if argv is None else argv)
    here = Path(__file__).resolve().parent
    scripts = sorted(here.glob("bench_*.py"))
    if wanted:
        unknown = wanted - {s.stem[len("bench_"):] for s in scripts}
        if unknown:
            print(f"unknown benchmark(s) {sorted(unknown)}; have {[s.stem[6:] for s in scripts]}", file=sys.stderr)
            return 2
        scripts = [s for s in scripts if s.stem[len("bench_"):] in wanted]
    failed = []
    for script in scripts:
        print(f"== {script.name}", flush=True)
        t = time.perf_counter()
        rc = subprocess.run([sys.executable, str(script)], check=False).returncode
        print(f"== {script.name}: exit {rc}, {time.perf_counter() - t:.1f} s wall", flush=True)
        if rc != 0:
            failed.append(f"{script.name} (exit {rc})")
    if failed:
        print("failed: " + ", ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
