"""Options that several commands share, so that they read and behave the same everywhere.

- ``--margin-mm``: the clearance that counts as safe, in mm (docs/conventions.md §1);
- ``--quiet`` and :func:`progress_bar`: a tqdm bar with an ETA on stderr;
- ``--format png|svg|pdf`` and ``--dpi`` for figures;
- ``--gamma`` / ``--alpha`` wake tables (:func:`add_wake_tables`, :func:`check_wake_tables`);
- angles given on the command line (:func:`check_angles`).

Values in the wrong unit are refused with the likely fix (exit 2): an angle
beyond 2 pi without ``--deg`` (degrees typed as rad), a length beyond a metre
(mm typed as m, or m as mm), a gamma table that does not start at gamma(1) = 1.
"""

from __future__ import annotations

import argparse
import math
import sys

__all__ = [
    "margin_mm",
    "add_margin_mm",
    "add_quiet",
    "add_figure_options",
    "add_dpi",
    "progress_bar",
    "FIGURE_FORMATS",
    "MAX_LENGTH_M",
    "check_angles",
    "add_wake_tables",
    "check_wake_tables",
]

#: Lengths beyond this (m) are refused as unit slips: a Modboat is about 0.15 m across.
MAX_LENGTH_M = 1.0
_TWO_PI = 2.0 * math.pi

#: File formats a figure can be written in.
FIGURE_FORMATS = ("png", "svg", "pdf")


def margin_mm(text: str) -> float:
    """Parse a ``--margin-mm`` value: a finite length >= 0, in mm."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--margin-mm {text!r} is not a number of mm") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"--margin-mm {text!r} must be a finite length >= 0 (mm)")
    if v > 1e3 * MAX_LENGTH_M:
        raise argparse.ArgumentTypeError(f"--margin-mm {text!r} is beyond a metre: the margin is in mm "
                                         f"(did you mean --margin-mm {v / 1e3:g}?)")
    return v


def check_angles(values, *, option: str, deg: bool, names=None) -> list[float]:
    """Angles from the command line, in rad: finite, and within 2 pi in magnitude unless ``deg``.

    Parameters
    ----------
    values : sequence of float
        As typed: degrees when ``deg``, else rad.
    option : str
        The option's name for the messages (``"--phi"``).
    deg : bool
        The values are degrees (``--deg``).
    names : sequence of str, optional
        A name per value (``("A", "B")``).

    Returns
    -------
    list of float, rad

    Raises
    ------
    ValueError
        A value that is not finite, or (without ``deg``) beyond 2 pi in
        magnitude: almost surely degrees, so the message proposes ``--deg``.

    Examples
    --------
    >>> check_angles([0.0, 180.0], option="--phi", deg=True)
    [0.0, 3.141592653589793]
    """
    vals = [float(v) for v in values]
    names = list(names) if names is not None else [str(i + 1) for i in range(len(vals))]
    unit = "deg" if deg else "rad"
    for name, v in zip(names, vals):
        if not math.isfinite(v):
            raise ValueError(f"{option} {name}={v!r} must be a finite angle in {unit}")
    if not deg:
        big = [(name, v) for name, v in zip(names, vals) if abs(v) > _TWO_PI]
        if big:
            typed = " ".join(f"{v:g}" for v in vals)
            raise ValueError(
                f"{option} {typed}: {', '.join(f'{n}={v:g}' for n, v in big)} rad is beyond 2 pi: angles are in "
                f"rad unless --deg is given (did you mean {option} {typed} --deg?)")
        return vals
    return [math.radians(v) for v in vals]


def _table_value(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return v


def add_wake_tables(parser: argparse.ArgumentParser, *, base: bool = False) -> None:
    """Add ``--gamma G1 G2 ...`` and ``--alpha A1 A2 ...`` (the wake tables, from wake position 1)."""
    what = "base " if base else ""
    parser.add_argument("--gamma", nargs="+", type=_table_value, metavar="G",
                        help=f"{what}wake compensation factors gamma(1) = 1, gamma(2), ... (gamma(1) first)")
    parser.add_argument("--alpha", nargs="+", type=_table_value, metavar="A",
                        help=f"{what}thrust proportions alpha(1), alpha(2), ..., each in (0, 1]")


def check_wake_tables(gammas, alphas) -> tuple[list[float] | None, list[float] | None]:
    """``--gamma`` and ``--alpha`` checked: gamma(1) = 1 (the front boat is in no wake), alphas in (0, 1].

    Raises
    ------
    ValueError
        With the likely fix: ``--gamma 1.49 1.07`` forgot gamma(1), so the
        message proposes ``--gamma 1 1.49 1.07``.
    """
    if gammas is not None:
        gammas = [float(g) for g in gammas]
        if gammas[0] != 1.0:
            typed = " ".join(f"{g:g}" for g in gammas)
            raise ValueError(
                f"--gamma {typed}: the table starts at gamma(1), which is 1 (the front boat of a column swims "
                f"in no wake), not {gammas[0]:g}; did you forget it? (did you mean --gamma 1 {typed}?)")
    if alphas is not None:
        alphas = [float(a) for a in alphas]
        bad = [a for a in alphas if a > 1.0]
        if bad:
            raise ValueError(f"--alpha {' '.join(f'{a:g}' for a in alphas)}: every thrust proportion must be in "
                             f"(0, 1] (alpha(1) is the front boat's, 1 in the paper); {bad[0]:g} is not")
    return gammas, alphas


class _MetresAlias(argparse.Action):
    """``--margin M`` in metres, the old spelling: stored as mm in ``margin_mm``, with a warning."""

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            v = float(values)
        except ValueError:
            parser.error(f"--margin {values!r} is not a number of m")
        if not (math.isfinite(v) and v >= 0):
            parser.error(f"--margin {values!r} must be a finite length >= 0 (m)")
        if v > MAX_LENGTH_M:
            parser.error(f"--margin {values!r} m is beyond a metre: --margin is in m, and deprecated "
                         f"(did you mean --margin-mm {v:g}?)")
        print(f"{parser.prog}: warning: --margin (m) is deprecated; use --margin-mm {1e3 * v:g}",
              file=sys.stderr)
        setattr(namespace, self.dest, 1e3 * v)


def add_margin_mm(parser: argparse.ArgumentParser, *, what: str = "clearance that counts as safe",
                  metres_alias: bool = False) -> None:
    """Add ``--margin-mm MM`` (default 0); with ``metres_alias`` also the deprecated ``--margin M`` (m)."""
    parser.add_argument("--margin-mm", type=margin_mm, default=0.0, metavar="MM", dest="margin_mm",
                        help=f"{what}, mm (default 0)")
    if metres_alias:
        parser.add_argument("--margin", action=_MetresAlias, dest="margin_mm", metavar="M",
                            help=argparse.SUPPRESS)


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """Add ``--quiet``: no progress bar and no progress messages on stderr."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar or progress messages on stderr")


def _dpi(text: str) -> int:
    try:
        v = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--dpi {text!r} is not an integer (dots per inch)") from None
    if not 20 <= v <= 1200:
        raise argparse.ArgumentTypeError(f"--dpi {text!r} must be in [20, 1200] dots per inch")
    return v


def add_figure_options(parser: argparse.ArgumentParser, *, flag: str = "--format", dest: str = "fig_format") -> None:
    """Add the figure file format (``--format png|svg|pdf``, default png) and ``--dpi`` (default 150)."""
    parser.add_argument(flag, choices=FIGURE_FORMATS, default="png", dest=dest,
                        help="figure file format (default png)")
    add_dpi(parser)


def add_dpi(parser: argparse.ArgumentParser, default: int = 150) -> None:
    """Add ``--dpi DPI``: the resolution of PNG figures, 20..1200 dots per inch."""
    parser.add_argument("--dpi", type=_dpi, default=default, metavar="DPI",
                        help=f"figure resolution in dots per inch, for png (default {default})")


class _NoBar:
    """Stands in for a bar when progress is off."""

    def __init__(self, total=None):
        self.total = total
        self.n = 0

    def update(self, n=1):
        self.n += n

    def set_postfix_str(self, *_a, **_k):
        pass

    def set_description_str(self, *_a, **_k):
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def progress_bar(total=None, *, desc: str = "", unit: str = "it", quiet: bool = False, stream=None):
    """A tqdm progress bar with an ETA on stderr, or a silent stand-in when ``quiet``.

    Parameters
    ----------
    total : float or None
        Amount of work (in ``unit``); None for an open-ended count.
    desc : str
        Label at the left of the bar.
    unit : str
        Unit of ``total`` and of the rate shown (``"s"``, ``"run"``, ...).
    quiet : bool
        No bar at all.
    stream : file, optional
        Where to draw (default ``sys.stderr``).

    Notes
    -----
    As tqdm does by default for ``disable=None``, no bar is drawn when the
    stream is not a terminal (a CI log gets the commands' plain messages).
    """
    if quiet:
        return _NoBar(total)
    from tqdm import tqdm

    fmt = None
    if unit == "s" and total is not None:  # a time budget: elapsed and ETA, no "s/s" rate
        fmt = "{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}{postfix}]"
    return tqdm(total=total, desc=desc, unit=unit, file=stream or sys.stderr, dynamic_ncols=True, disable=None,
                leave=True, mininterval=0.2, smoothing=0.1, bar_format=fmt)


def _jsonable(v):
    """JSON-ready: non-finite floats as null, numpy values as Python ones."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "item") and callable(v.item):
        return _jsonable(v.item())
    return v
