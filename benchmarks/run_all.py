"""Run every ``benchmarks/bench_*.py`` in turn and print their figures.

Usage: ``python benchmarks/run_all.py [--json]``; extra arguments are passed
to every benchmark.  Exits non-zero if any benchmark fails.
"""

import subprocess
import sys
from pathlib import Path

__all__ = ["main"]


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    here = Path(__file__).resolve().parent
    failed = []
    for script in sorted(here.glob("bench_*.py")):
        print(f"== {script.name}", flush=True)
        rc = subprocess.run([sys.executable, str(script), *args], check=False).returncode
        if rc != 0:
            failed.append(f"{script.name} (exit {rc})")
    if failed:
        print("failed: " + ", ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
