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
    "show_value",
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


def show_value(value: object, limit: int = 80) -> str:
    """A value as an error message shows it: numbers as plain numbers, never ``np.float64(1.65)``.

    numpy scalars become the Python number they hold (``repr`` of a float
    keeps every digit, so the message names the exact value), numpy arrays a
    list; anything else its ``repr``.  The text is cut to ``limit``
    characters, and showing a value never raises (a value's ``repr`` must not
    turn a clear error into a crash).

    Examples
    --------
    >>> import numpy as np
    >>> show_value(np.float64(1.6583333333333334)), show_value(np.int64(3)), show_value(np.array([1.5, 2.0]))
    ('1.6583333333333334', '3', '[1.5, 2.0]')
    """
    try:
        item = getattr(value, "item", None)
        tolist = getattr(value, "tolist", None)
        mod = type(value).__module__
        if mod == "numpy" and callable(tolist):
            value = tolist()  # a scalar gives its Python number, an array a (nested) list of them
        elif mod == "numpy" and callable(item):
            value = item()
        if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
            return f"<integer of {value.bit_length()} bits>"
        text = repr(value)
    except Exception:  # noqa: BLE001
        return f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."
