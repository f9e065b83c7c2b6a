"""``python -m modboat_verify.independent check-proof DIR/STEM.json`` (or ``audit --check LOG``).

Runs the independent checker from a checkout with only numpy and shapely
installed: nothing of the kernels (or numba) is needed or loaded.
"""

import sys

from .cli import main

sys.exit(main(prog="python -m modboat_verify.independent"))
