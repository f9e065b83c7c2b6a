"""Options that several commands share, so that they read and behave the same everywhere.

- ``--margin-mm``: the clearance that counts as safe, in mm (docs/conventions.md §1);
- ``--quiet`` and :func:`progress_bar`: a tqdm bar with an ETA on stderr;
- ``--format png|svg|pdf`` and ``--dpi`` for figures.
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
]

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
    return v


class _MetresAlias(argparse.Action):
    """``--margin M`` in metres, the old spelling: stored as mm in ``margin_mm``, with a warning."""

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            v = float(values)
        except ValueError:
            parser.error(f"--margin {values!r} is not a number of m")
        if not (math.isfinite(v) and v >= 0):
            parser.error(f"--margin {values!r} must be a finite length >= 0 (m)")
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
