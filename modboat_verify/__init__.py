"""modboat-verify: proofs, tests and a runtime guard for docked Modboats.

The public names are re-exported here; everything else is internal.
"""

__version__ = "0.1.0"

from .errors import CommandError, ControlError, DesignError, LatticeError, ModboatVerifyError
from .design import TailDesign, wrap_angle

__all__ = [
    "__version__",
    "ModboatVerifyError",
    "DesignError",
    "LatticeError",
    "CommandError",
    "ControlError",
    "TailDesign",
    "wrap_angle",
]
