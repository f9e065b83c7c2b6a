"""Kernel benchmark: signed_clearance and collides per pair against a vectorised shapely baseline.

Run ``python benchmarks/bench_kernel.py [--pairs N] [--json]`` from the
repository root (the same as ``modboat-verify bench``).  It prints, on the
same uniformly random motor angles: batched ``signed_clearance`` and
``collides`` per pair, the shapely baseline per pair (720-vertex polygons,
``shapely.distance`` + ``shapely.intersects``), the ratios, a warm 1024 x 1024
``collision_map``, and whether a fresh process's first call recompiles.
"""

import sys

from modboat_verify.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
