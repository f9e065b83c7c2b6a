"""numba kernel of the guard's general waveform: every pair's cycle change in one call.

The regions are the paper guard's own (:mod:`._guard_kernels`): the segment
(``synchronized``), the rectangle (``independent``), the two equal-speed
triangles (``equal-speed``) and their legs swept by the band box
(``phase-locked``, with the band of :func:`~.general.general_band`); every
decision is the shared checker's batched region kernel.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernel._region import SAFE, UNSAFE, batch_region_min
from ._guard_kernels import _equal_speed_rows, _phase_locked_rows

__all__ = ["jumps"]


@njit(cache=True)
def jumps(kargs, codes, ia, ib, settled, start, end, model, wl, ws, margin, max_evals,
          kbuf, rxbuf, rybuf, nvbuf, rowmap, rbuf, lb):
    """Prove every pair's jump from boundary angles ``start`` to ``end``; True when all are safe.

    ``lb[j]`` receives pair ``j``'s least lower bound over its pieces (``inf``
    for a pair its disc bound settles), or its least clearance found where a
    piece is unsafe.  Buffers hold two rows per pair, 8 vertices wide.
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
