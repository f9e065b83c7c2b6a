"""Step-response metrics of a run: rise time, settling time, RMS error, interquartile range."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import show_value

__all__ = ['rise_time', 'settle_time', 'rms_after', 'iqr']


# ---------------------------------------------------------------------- metrics
def _series(t: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape:
        raise ValueError(f"t and y must be 1-D of one length; got shapes {t.shape} and {y.shape}")
    if t.size and not np.all(np.diff(t) > 0):
        raise ValueError("t must increase strictly (s)")
    return t, y


def _first_crossing(t, y, level, rising) -> float:
    """First time (s) ``y`` reaches ``level``, interpolated; NaN if never."""
    hit = y >= level if rising else y <= level
    idx = np.nonzero(hit)[0]
    if idx.size == 0:
        return math.nan
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    f = (level - y0) / (y1 - y0) if y1 != y0 else 1.0
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def rise_time(t: ArrayLike, y: ArrayLike, y_start: float, y_final: float, *, lo: float = 0.3, hi: float = 0.9,
              t_from: float = 0.0) -> float:
    """Rise time (s) from ``lo`` to ``hi`` of a step from ``y_start`` to ``y_final`` (paper: 0.3 to 0.9).

    Parameters
    ----------
    t, y : ndarray (T,)
        Sample times (s, increasing) and the response.
    y_start, y_final : float
        Value before and after the step (either order: falling steps work).
    lo, hi : float
        Fractions of the step, ``0 <= lo < hi <= 1``.
    t_from : float, s
        Only samples at ``t >= t_from`` count (the time of the step).

    Returns
    -------
    float, s
        NaN when the response never reaches ``hi`` of the step.

    Raises
    ------
    ValueError
        Shapes, unsorted times, a zero step, bad fractions.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> round(rise_time(t, t / 10.0, 0.0, 1.0), 3)   # a ramp: 3 s to 9 s
    6.0
    """
    t, y = _series(t, y)
    if not (0.0 <= lo < hi <= 1.0):
        raise ValueError(f"lo={show_value(lo)}, hi={show_value(hi)} must satisfy 0 <= lo < hi <= 1")
    step = float(y_final) - float(y_start)
    if step == 0.0 or not math.isfinite(step):
        raise ValueError(f"y_start={show_value(y_start)} and y_final={show_value(y_final)} must differ by a finite step")
    keep = t >= t_from
    t, y = t[keep], y[keep]
    rising = step > 0
    t_lo = _first_crossing(t, y, y_start + lo * step, rising)
    t_hi = _first_crossing(t, y, y_start + hi * step, rising)
    if math.isnan(t_lo) or math.isnan(t_hi):
        return math.nan
    return t_hi - t_lo


def settle_time(t, y, y_start: float, y_final: float, *, fraction: float = 0.9, t_from: float = 0.0) -> float:
    """First time (s) the response reaches ``fraction`` of the step (our "settled from" time); NaN if never.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> round(settle_time(t, t / 10.0, 0.0, 1.0), 6)
    9.0
    """
    t, y = _series(t, y)
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction={show_value(fraction)} must be in (0, 1]")
    step = float(y_final) - float(y_start)
    if step == 0.0:
        raise ValueError(f"y_start={show_value(y_start)} and y_final={show_value(y_final)} must differ")
    keep = t >= t_from
    return _first_crossing(t[keep], y[keep], y_start + fraction * step, step > 0)


def rms_after(t: ArrayLike, err: ArrayLike, t_from: float, t_to: float = math.inf) -> float:
    """Root mean square of ``err`` over the samples with ``t_from <= t < t_to``; NaN if none or ``t_from`` is NaN.

    Examples
    --------
    >>> t = np.arange(4.0)
    >>> rms_after(t, np.array([9.0, 3.0, -3.0, 3.0]), 1.0)
    3.0
    """
    t, e = _series(t, err)
    if isinstance(t_from, float) and math.isnan(t_from):
        return math.nan
    sel = (t >= t_from) & (t < t_to)
    if not sel.any():
        return math.nan
    return float(np.sqrt(np.mean(e[sel] ** 2)))


def iqr(values) -> tuple[float, float]:
    """``(q25, q75)`` of the finite values (NaN, NaN if there are none).

    Examples
    --------
    >>> iqr([1.0, 2.0, 3.0, 4.0, 5.0])
    (2.0, 4.0)
    """
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return (math.nan, math.nan)
    q = np.percentile(v, [25.0, 75.0])
    return (float(q[0]), float(q[1]))
