"""One error hierarchy for the whole suite.

Every specific error also subclasses the built-in exception a caller would
naturally catch (``ValueError`` for bad values), so ``except ValueError``
keeps working for users who do not import this module.
"""

__all__ = [
    "ModboatVerifyError",
    "DesignError",
    "LatticeError",
    "CommandError",
    "ControlError",
    "DataError",
    "ProofError",
]


class ModboatVerifyError(Exception):
    """Base class of every error raised on purpose by modboat-verify."""


class DesignError(ModboatVerifyError, ValueError):
    """A tail design or design file is invalid (names the field and the value)."""


class LatticeError(ModboatVerifyError, ValueError):
    """A lattice configuration is invalid (says what and where)."""


class CommandError(ModboatVerifyError, ValueError):
    """A cycle command is malformed (names the boat, the field and the value)."""


class ControlError(ModboatVerifyError, ValueError):
    """A request the controller cannot serve, e.g. a one-column lattice."""


class DataError(ModboatVerifyError, ValueError):
    """A measurement file or data set is malformed or cannot be fitted (names the file, line and column)."""


class ProofError(ModboatVerifyError, ValueError):
    """A proof file or certificate that cannot be read (missing, malformed, of an unknown format)."""
