"""The paper's per-cycle waveform (eq. "waveformNew", docs/conventions.md §4).

For one cycle of a :class:`~modboat_verify.model.command.CycleCommand`,

    phi_i(t) = phi0_i + A_i cos(omega t) cos(phi0_i),   omega = 2 pi / T,

with ``t`` measured from the start of the cycle, ``0 <= t <= T``.  The
parameters ``(phi0_i, A_i)`` change **only at cycle boundaries**, where
``cos(omega t) = 1`` and every boat sits at ``phi0_i + A_i cos(phi0_i)``
(Assumption "Phase Lock": decisions are made concurrently at the end of each
cycle).  So one cycle's end is ``boundary_angles(previous)`` and the next
cycle's start is ``boundary_angles(next)``; the jump between them is what
claim X examines.

Angles are *unwrapped*: a boat on ``phi0 = pi`` moves in
``[pi - A, pi + A]`` (the ``cos(phi0)`` factor flips the sign of the
excursion), not wrapped to (-pi, pi].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .command import CycleCommand

__all__ = ['motor_angles', 'boundary_angles', 'check_cycle_time']


def check_cycle_time(t: ArrayLike, period_s: float) -> np.ndarray:
    """Validate times within one cycle, ``0 <= t <= period_s``; return them as a float array.

    Raises
    ------
    ValueError
        Non-finite, or outside the cycle (the message names the value).
    """
    arr = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"t={t!r} s must be finite")
    if np.any(arr < 0.0) or np.any(arr > period_s):
        bad = arr[(arr < 0.0) | (arr > period_s)].ravel()[0]
        raise ValueError(f"t={float(bad)!r} s is outside the cycle [0, {period_s!r}] s")
    return arr


def motor_angles(command: CycleCommand, t: ArrayLike) -> np.ndarray:
    """Motor angles ``phi_i(t)`` of every boat within one cycle.

    Parameters
    ----------
    command : CycleCommand
    t : float or ndarray, s
        Time since the start of the cycle, in ``[0, period_s]``.

    Returns
    -------
    ndarray, rad
        Shape ``(N,)`` for a scalar ``t``, else ``t.shape + (N,)``; boats in
        the command's order; unwrapped (see the module docstring).

    Raises
    ------
    ValueError
        ``t`` outside the cycle or not finite.

    Examples
    --------
    >>> import math
    >>> c = CycleCommand.from_arrays([1, 2], [0.0, math.pi], [1.0, 0.5], 1.5)
    >>> motor_angles(c, 0.75).round(6).tolist()   # half a cycle: cos(omega t) = -1
    [-1.0, 3.641593]
    """
    tt = check_cycle_time(t, command.period_s)
    phi0 = command.phi0
    amp = command.amplitudes
    # cos(phi0) is exactly +-1 for phi0 in {0.0, math.pi}; use the sign so no rounding enters.
    sign = np.where(phi0 == 0.0, 1.0, -1.0)
    c = np.cos(command.omega * tt)[..., None]
    return phi0 + amp * sign * c


def boundary_angles(command: CycleCommand) -> np.ndarray:
    """Motor angles at a cycle boundary (``cos(omega t) = 1``): ``phi0_i + A_i cos(phi0_i)``.

    Returns
    -------
    ndarray, shape (N,), rad
        ``A`` for forward boats, ``pi - A`` for reverse ones; command order.

    Examples
    --------
    >>> import math
    >>> c = CycleCommand.from_arrays([1, 2], [0.0, math.pi], [1.0, 0.5], 1.5)
    >>> boundary_angles(c).round(6).tolist()
    [1.0, 2.641593]
    """
    phi0 = command.phi0
    sign = np.where(phi0 == 0.0, 1.0, -1.0)
    return phi0 + command.amplitudes * sign
