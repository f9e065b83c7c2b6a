"""numba kernel of the guard's general waveform: every pair's cycle change in one call.

The regions are the paper guard's own (:mod:`._guard_kernels`): the segment
(``synchronized``), the rectangle (``independent``), the two equal-speed
triangles (``equal-speed``) and their legs swept by the band box
(``phase-locked``: per pair, the start skew's shift along the longer move plus
each boat's clock term along its own axis, :func:`~.general.clock_args`); every decision is
the shared checker's batched region kernel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel._region import SAFE, UNSAFE, batch_region_min
from ._guard_kernels import _equal_speed_rows, _phase_locked_rows

__all__ = ["jumps"]


#: rad: added to every clock term for the rounding of its few float operations (far above them)
CLOCK_ROUND = 1e-12


@njit(cache=True)
def clock_term(amp, phase, x):
    """Bound (rad) on how far a boat on ``phi0 + amp cos(theta + phase)`` is from its boundary angle
    ``phi0 + amp cos(phase)`` while ``theta`` is up to ``x`` short of a whole turn:
    ``|cos(f - s) - cos f| <= min(|sin f| s + s^2 / 2, s, 2)``, plus :data:`CLOCK_ROUND`."""
    return amp * min(min(x, abs(math.sin(phase)) * x + 0.5 * x * x), 2.0) + CLOCK_ROUND


@njit(cache=True)
def band_widths(a0, b0, a1, b1, skew, ca, cb):
    """``(long, short)`` half-widths (rad) of a phase-locked jump's band box, as :func:`_phase_locked_rows` takes
    them: the start skew ``skew`` along the longer move (the motor that arrives last), and each boat's own
    clock term (``ca`` for boat a, ``cb`` for boat b) along its own axis."""
    if abs(a1 - a0) <= abs(b1 - b0):  # a arrives first: b's is the longer move
        return skew + cb, ca
    return skew + ca, cb


@njit(cache=True)
def jumps(kargs, codes, ia, ib, settled, start, end, model, skew, x, amp, phase, margin, max_evals,
          kbuf, rxbuf, rybuf, nvbuf, rowmap, rbuf, lb):
    """Prove every pair's jump from boundary angles ``start`` to ``end``; True when all are safe.

    ``model`` as :data:`~._guard_kernels.MODEL_CODES`; for ``phase-locked``
    (3), ``skew`` (rad) is the start skew's shift along the longer move,
    and each boat's clock term is :func:`clock_term` of its amplitude
    ``amp[i]`` and phase ``phase[i]`` on the cycle it leaves, with
    ``x = w delta`` (rad) of that cycle (:func:`band_widths`).  ``lb[j]`` receives pair
    ``j``'s least lower bound over its pieces (``inf`` for a pair its disc
    bound settles), or its least clearance found where a piece is unsafe.
    Buffers hold two rows per pair, 8 vertices wide.
    """
    m = 0
    for j in range(len(codes)):
        lb[j] = np.inf
        if settled[j]:
            continue
        a = ia[j]
        b = ib[j]
        a0 = start[a]
        b0 = start[b]
        a1 = end[a]
        b1 = end[b]
        k = codes[j]
        if model == 1:
            m = _equal_speed_rows(a0, b0, a1, b1, k, j, m, kbuf, rxbuf, rybuf, nvbuf, rowmap)
            continue
        if model == 3:
            wl, ws = band_widths(a0, b0, a1, b1, skew, clock_term(amp[a], phase[a], x),
                                 clock_term(amp[b], phase[b], x))
            m = _phase_locked_rows(a0, b0, a1, b1, k, j, m, kbuf, rxbuf, rybuf, nvbuf, rowmap, wl, ws)
            continue
        kbuf[m] = k
        rowmap[m] = j
        if model == 2:
            x0 = min(a0, a1)
            x1 = max(a0, a1)
            y0 = min(b0, b1)
            y1 = max(b0, b1)
            rxbuf[m, 0] = x0
            rxbuf[m, 1] = x1
            rxbuf[m, 2] = x1
            rxbuf[m, 3] = x0
            rybuf[m, 0] = y0
            rybuf[m, 1] = y0
            rybuf[m, 2] = y1
            rybuf[m, 3] = y1
            nvbuf[m] = 4
        else:
            rxbuf[m, 0] = a0
            rxbuf[m, 1] = a1
            rybuf[m, 0] = b0
            rybuf[m, 1] = b1
            nvbuf[m] = 2
        m += 1
    ok = True
    if m > 0:
        batch_region_min(*kargs, kbuf[:m], rxbuf[:m], rybuf[:m], nvbuf[:m], margin, np.inf, np.inf, False,
                         max_evals, rbuf[:m])
    for r in range(m):
        j = rowmap[r]
        st = rbuf[r, 0]
        v = rbuf[r, 2] if st == UNSAFE else rbuf[r, 1]
        if st != SAFE:
            ok = False
        lb[j] = min(lb[j], v)
    return ok
