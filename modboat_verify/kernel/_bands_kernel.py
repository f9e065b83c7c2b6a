"""Phase-locked jump bands for arrays of jumps, compiled: the same floating-point steps as ``transition_path``.

:func:`~modboat_verify.kernel.checker.transition_path` (``"phase-locked"``)
builds each band in Python: the two equal-speed triangles of the jump
(:func:`~modboat_verify.kernel.checker.equal_speed_corner`, widened at the
corner by ``_corner_slack``), each swept by the box of half-widths ``band``
(:func:`~modboat_verify.kernel.bands.minkowski_box`: the hull of the twelve
shifted vertices) and cut to the jump's grown box
(:func:`~modboat_verify.kernel.bands.clip_to_box`, Sutherland-Hodgman, then a
hull).  :func:`phase_locked_bands_many` runs the same operations, in the same
order, on IEEE doubles (numba compiles without fast-math, so nothing is
reassociated or contracted), so every vertex it returns is the one
``transition_path`` returns, bit for bit but for the sign of a zero (the
hull's de-duplication keeps whichever of ``0.0`` and ``-0.0`` it meets
first; they are the same number to the region search).  The property tests
(tests/test_bands_kernel.py) hold it to ``transition_path`` vertex by vertex
and judge the cover with shapely.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["phase_locked_bands_many", "BAND_VERTICES"]

#: vertices per band in the output (a band has at most 7: a triangle swept by a box, k + 4, cut to a box)
BAND_VERTICES = 8
_WIDTH_PAD = 1e-12  # the same pad as bands._WIDTH_PAD
_ULP = 2.0 ** -52


@njit(cache=True)
def _corner_slack(v):
    return 4.0 * max(abs(v), 8.0) * _ULP


@njit(cache=True)
def _less(ax, ay, bx, by):
    return ax < bx or (ax == bx and ay < by)


@njit(cache=True)
def _hull(xs, ys, n, hx, hy):
    """Python's ``bands._hull`` on ``n`` points: sorted distinct points, monotone chain; returns the count."""
    # sort (insertion sort: a dozen points), then drop repeats (== as numbers, as a Python set does)
    for i in range(1, n):
        x, y = xs[i], ys[i]
        j = i - 1
        while j >= 0 and _less(x, y, xs[j], ys[j]):
            xs[j + 1] = xs[j]
            ys[j + 1] = ys[j]
            j -= 1
        xs[j + 1] = x
        ys[j + 1] = y
    m = 0
    for i in range(n):
        if m == 0 or not (xs[i] == xs[m - 1] and ys[i] == ys[m - 1]):
            xs[m] = xs[i]
            ys[m] = ys[i]
            m += 1
    if m <= 2:
        for i in range(m):
            hx[i] = xs[i]
            hy[i] = ys[i]
        return m
    # lower chain into hx/hy, upper chain after it (a hull has at most m + 1 entries here)
    k = 0
    for i in range(m):
        px, py = xs[i], ys[i]
        while k >= 2 and ((hx[k - 1] - hx[k - 2]) * (py - hy[k - 2]) - (hy[k - 1] - hy[k - 2]) * (px - hx[k - 2])) <= 0:
            k -= 1
        hx[k] = px
        hy[k] = py
        k += 1
    lower = k - 1  # lower[:-1]
    # upper chain, built in a scratch area after the lower one
    base = k
    u = 0
    for i in range(m - 1, -1, -1):
        px, py = xs[i], ys[i]
        while u >= 2 and ((hx[base + u - 1] - hx[base + u - 2]) * (py - hy[base + u - 2])
                          - (hy[base + u - 1] - hy[base + u - 2]) * (px - hx[base + u - 2])) <= 0:
            u -= 1
        hx[base + u] = px
        hy[base + u] = py
        u += 1
    # hull = lower[:-1] + upper[:-1]
    for i in range(u - 1):
        hx[lower + i] = hx[base + i]
        hy[lower + i] = hy[base + i]
    h = lower + u - 1
    if h < 2:
        hx[0], hy[0] = xs[0], ys[0]
        hx[1], hy[1] = xs[m - 1], ys[m - 1]
        h = 2
    return h


@njit(cache=True)
def _minkowski_box(tx, ty, wa, wb, xs, ys, hx, hy):
    """``bands.minkowski_box`` of a triangle: hull of the 12 box-shifted vertices into hx/hy; returns the count."""
    if wa == 0.0 and wb == 0.0:
        for i in range(3):
            xs[i] = tx[i]
            ys[i] = ty[i]
        return _hull(xs, ys, 3, hx, hy)
    wa = wa + _WIDTH_PAD if wa > 0 else 0.0
    wb = wb + _WIDTH_PAD if wb > 0 else 0.0
    n = 0
    for i in range(3):
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                xs[n] = tx[i] + sx * wa
                ys[n] = ty[i] + sy * wb
                n += 1
    return _hull(xs, ys, n, hx, hy)


@njit(cache=True)
def _clip_to_box(px, py, n, x0, y0, x1, y1, ax, ay, bx, by, xs, ys, hx, hy):
    """``bands.clip_to_box`` of the convex polygon px/py (n vertices) into hx/hy; returns the count (0: empty)."""
    if n <= 2:  # a segment or a point: Liang-Barsky, as bands._clip_segment
        sx, sy, ex, ey = px[0], py[0], px[n - 1], py[n - 1]
        t0, t1 = 0.0, 1.0
        for c in range(4):
            if c == 0:
                p, q = -(ex - sx), sx - x0
            elif c == 1:
                p, q = ex - sx, x1 - sx
            elif c == 2:
                p, q = -(ey - sy), sy - y0
            else:
                p, q = ey - sy, y1 - sy
            if p == 0.0:
                if q < 0:
                    return 0
                continue
            r = q / p
            if p < 0:
                t0 = max(t0, r)
            else:
                t1 = min(t1, r)
        if t0 > t1:
            return 0
        xs[0] = sx + t0 * (ex - sx)
        ys[0] = sy + t0 * (ey - sy)
        xs[1] = sx + t1 * (ex - sx)
        ys[1] = sy + t1 * (ey - sy)
        return _hull(xs, ys, 2, hx, hy)
    # Sutherland-Hodgman: x <= x1, x >= x0, y <= y1, y >= y0, ping-ponging between (ax, ay) and (bx, by)
    for i in range(n):
        ax[i] = px[i]
        ay[i] = py[i]
    m = n
    for c in range(4):
        if c == 0:
            axis, bound, keep_le = 0, x1, True
        elif c == 1:
            axis, bound, keep_le = 0, x0, False
        elif c == 2:
            axis, bound, keep_le = 1, y1, True
        else:
            axis, bound, keep_le = 1, y0, False
        k = 0
        for j in range(m):
            cx, cy = ax[j], ay[j]
            nx, ny = ax[(j + 1) % m], ay[(j + 1) % m]
            cv = cx if axis == 0 else cy
            nv = nx if axis == 0 else ny
            cin = cv <= bound if keep_le else cv >= bound
            nin = nv <= bound if keep_le else nv >= bound
            if cin:
                bx[k] = cx
                by[k] = cy
                k += 1
            if cin != nin:
                t = (bound - cv) / (nv - cv)
                qx = cx + t * (nx - cx)
                qy = cy + t * (ny - cy)
                if axis == 0:
                    qx = bound
                else:
                    qy = bound
                bx[k] = qx
                by[k] = qy
                k += 1
        for j in range(k):
            ax[j] = bx[j]
            ay[j] = by[j]
        m = k
        if m == 0:
            return 0
    for j in range(m):
        xs[j] = ax[j]
        ys[j] = ay[j]
    return _hull(xs, ys, m, hx, hy)


@njit(cache=True)
def phase_locked_bands_many(a0s, b0s, a1s, b1s, long_w, short_w, out):
    """``transition_path(start, end, "phase-locked", band=(long_w, short_w))`` for arrays of jumps.

    Parameters
    ----------
    a0s, b0s, a1s, b1s : ndarray (n,), rad
        Each jump's start ``(a0, b0)`` and end ``(a1, b1)``.
    long_w, short_w : float, rad
        The band's half-widths (:func:`~modboat_verify.kernel.bands.skew_widths`).
    out : ndarray (n, 2, BAND_VERTICES, 2), rad
        Filled with each jump's two bands, each padded to ``BAND_VERTICES``
        vertices by repeating its last one (the hull is the same).

    Returns
    -------
    int
        -1 when every band was built; else the index of a jump whose band was
        empty or had more than ``BAND_VERTICES`` vertices (``out`` is then not
        complete; the caller falls back to ``transition_path``, which raises).
    """
    tx = np.empty(3)
    ty = np.empty(3)
    xs = np.empty(24)
    ys = np.empty(24)
    hx = np.empty(40)
    hy = np.empty(40)
    gx = np.empty(40)
    gy = np.empty(40)
    ax = np.empty(40)
    ay = np.empty(40)
    bx = np.empty(40)
    by = np.empty(40)
    for r in range(len(a0s)):
        a0, b0, a1, b1 = a0s[r], b0s[r], a1s[r], b1s[r]
        a_first = abs(a1 - a0) <= abs(b1 - b0)
        if a_first:
            wa, wb = short_w, long_w
        else:
            wa, wb = long_w, short_w
        e = _corner_slack(max(max(abs(a0), abs(a1)), max(abs(b0), abs(b1))) + short_w) + short_w
        x0 = min(a0, a1) - e
        y0 = min(b0, b1) - e
        x1 = max(a0, a1) + e
        y1 = max(b0, b1) + e
        # equal_speed_corner and the corner's widening (transition_path, "equal-speed")
        da = a1 - a0
        db = b1 - b0
        if abs(da) <= abs(db):
            ca, cb = a1, b0 + math.copysign(abs(da), db)
        else:
            ca, cb = a0 + math.copysign(abs(db), da), b1
        if a_first:
            s = _corner_slack(cb)
            lox, loy, hix, hiy = ca, cb - s, ca, cb + s
        else:
            s = _corner_slack(ca)
            lox, loy, hix, hiy = ca - s, cb, ca + s, cb
        for t in range(2):
            if t == 0:
                tx[0], ty[0], tx[1], ty[1], tx[2], ty[2] = a0, b0, lox, loy, hix, hiy
            else:
                tx[0], ty[0], tx[1], ty[1], tx[2], ty[2] = lox, loy, hix, hiy, a1, b1
            k = _minkowski_box(tx, ty, wa, wb, xs, ys, gx, gy)
            k = _clip_to_box(gx, gy, k, x0, y0, x1, y1, ax, ay, bx, by, xs, ys, hx, hy)
            if k == 0 or k > BAND_VERTICES:
                return r
            for v in range(BAND_VERTICES):
                w = v if v < k else k - 1
                out[r, t, v, 0] = hx[w]
                out[r, t, v, 1] = hy[w]
    return -1
