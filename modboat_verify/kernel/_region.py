"""numba kernels: rigorous minimum of the clearance over a convex region of angle space.

A *region* is a convex polygon (1 to 8 vertices; a segment or a point is
allowed) in unwrapped motor-angle coordinates ``(phi_a, phi_b)``.  The least
clearance over it is bracketed by branch and bound over boxes:

- a box's lower bound comes either from a precomputed min-pyramid of grid
  cell bounds (see :mod:`modboat_verify.kernel.checker`) or from one kernel
  evaluation at a point ``p`` of region-and-box, minus the kernel's error
  bound, minus ``r_max`` times the largest L1 distance from ``p`` to the
  clipped region (the Lipschitz bound of docs/conventions.md §3);
- every kernel evaluation at a point of the region is also an upper bound on
  the minimum, and a witness.

The search refines a box while its lower bound is more than ``tol`` below the
best value found, or while it does not yet decide ``clearance > margin``.

Covering.  The seed boxes cover the region's closed bounding box, checked
against the very floating-point corners the boxes use (:func:`_cover`), so a
point, a segment or a zero-area polygon on a grid line, or one float step
beside it, always lies in some box.  A box is dropped only when a separating
axis clears it by more than the rounding of the test (:func:`_intersects`).
Every bound carries an allowance for the rounding of box corners, grid nodes
and clipped vertices, the same for every region so that equal bounds stay
equal: ``r_max * _ROUND * (_ANGLE_LIMIT + 2 pi)``, 5.3e-12 m for the paper's
design.  A region that no box meets is an internal error: it is
reported ``undecided`` with lower bound ``-inf``, never ``safe``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._kernels import _pair, _scratch

__all__: list[str] = []

SAFE = 0  # lower bound > margin: proven for the continuum
UNSAFE = 1  # a point of the region has kernel clearance <= margin (a witness)
UNDECIDED = 2  # budget or resolution exhausted between the two

_PI = math.pi
_STACK = 4096
_MIN_BOX = 1e-9  # rad
#: relative rounding allowance (rad per rad of |angle|): 256 float steps, well above the rounding of
#: box corners (a few steps, plus half a step per halving), grid nodes and clipped vertices
_ROUND = 2.0**-44
#: regions farther out than this (rad) are not searched (undecided): past it the rounding of the angles
#: themselves outgrows the kernel's support-sample slack (one float step at 1024 rad is 2.3e-13 rad)
_ANGLE_LIMIT = 2.0**10
_MAX_SEEDS = 1024  # seed boxes; a larger region is seeded with raw boxes on a coarser grid
_RAW_SEEDS = 32  # raw seed boxes per axis, at most


@njit(cache=True)
def _bbox(rx, ry, nv):
    """Bounding box (x min, x max, y min, y max) of the polygon (rx, ry)[:nv]."""
    mnx = rx[0]
    mxx = rx[0]
    mny = ry[0]
    mxy = ry[0]
    for k in range(1, nv):
        mnx = min(mnx, rx[k])
        mxx = max(mxx, rx[k])
        mny = min(mny, ry[k])
        mxy = max(mxy, ry[k])
    return mnx, mxx, mny, mxy


@njit(cache=True)
def _cover(lo, hi, h):
    """Cell indices ``i0 <= i1`` (floats) whose boxes ``[-pi + i h, -pi + (i + 1) h]`` cover ``[lo, hi]``.

    The quotient ``(lo + pi) / h`` is rounded, so ``floor`` of it can name the
    cell above a value that lies one float step below a grid line.  The range
    is corrected against the boxes' own corners, computed exactly as the
    seeding computes them, so the closed interval always lies in their union.
    """
    i0 = math.floor((lo + _PI) / h)
    i1 = math.floor((hi + _PI) / h)
    while -_PI + (i0 + 1.0) * h < lo:
        i0 += 1.0
    while -_PI + i0 * h > lo:
        i0 -= 1.0
    while -_PI + i1 * h > hi and i1 > i0:
        i1 -= 1.0
    while -_PI + (i1 + 1.0) * h < hi:
        i1 += 1.0
    return i0, i1


@njit(cache=True)
def _hull(rx, ry, nv, hx, hy, ix):
    """Convex hull of the points (rx, ry)[:nv], counter-clockwise, into (hx, hy); count returned.

    Andrew's monotone chain.  Coincident points give one vertex and collinear
    ones the two ends of their segment; a vertex within rounding of a hull
    edge may be dropped (the bounds' rounding allowance covers it).
    """
    for k in range(nv):
        ix[k] = k
    for a in range(1, nv):  # insertion sort by (x, y)
        key = ix[a]
        b = a - 1
        while b >= 0 and (rx[ix[b]] > rx[key] or (rx[ix[b]] == rx[key] and ry[ix[b]] > ry[key])):
            ix[b + 1] = ix[b]
            b -= 1
        ix[b + 1] = key
    m = 1  # drop exact duplicates
    for a in range(1, nv):
        if rx[ix[a]] != rx[ix[m - 1]] or ry[ix[a]] != ry[ix[m - 1]]:
            ix[m] = ix[a]
            m += 1
    if m <= 2:
        for a in range(m):
            hx[a] = rx[ix[a]]
            hy[a] = ry[ix[a]]
        return m
    k = 0
    for a in range(m):
        px = rx[ix[a]]
        py = ry[ix[a]]
        while k >= 2 and (hx[k - 1] - hx[k - 2]) * (py - hy[k - 2]) - (hy[k - 1] - hy[k - 2]) * (px - hx[k - 2]) <= 0.0:
            k -= 1
        hx[k] = px
        hy[k] = py
        k += 1
    t = k + 1
    for a in range(m - 2, -1, -1):
        px = rx[ix[a]]
        py = ry[ix[a]]
        while k >= t and (hx[k - 1] - hx[k - 2]) * (py - hy[k - 2]) - (hy[k - 1] - hy[k - 2]) * (px - hx[k - 2]) <= 0.0:
            k -= 1
        hx[k] = px
        hy[k] = py
        k += 1
    return k - 1


@njit(cache=True)
def _in_convex_order(rx, ry, nv):
    """Whether (rx, ry)[:nv] runs once around a convex polygon (either way; repeated and collinear
    vertices, segments and points allowed), so that clipping it directly is clipping its hull.

    The turns between consecutive non-zero edges must not change sign, and
    their absolute angles must add up to one turn (a star polygon adds two).
    """
    ex = np.empty(nv)
    ey = np.empty(nv)
    ne = 0
    for k in range(nv):
        q = k + 1 if k + 1 < nv else 0
        dx = rx[q] - rx[k]
        dy = ry[q] - ry[k]
        if dx != 0.0 or dy != 0.0:
            ex[ne] = dx
            ey[ne] = dy
            ne += 1
    pos = False
    neg = False
    total = 0.0
    for k in range(ne):
        q = k + 1 if k + 1 < ne else 0
        cr = ex[k] * ey[q] - ey[k] * ex[q]
        if cr > 0.0:
            pos = True
        elif cr < 0.0:
            neg = True
        total += abs(math.atan2(cr, ex[k] * ex[q] + ey[k] * ey[q]))
    return not (pos and neg) and total <= 2.0 * _PI + 1e-9


@njit(cache=True)
def _intersects(x0, x1, y0, y1, rx, ry, nv):
    """Separating-axis test: may the box meet the polygon (rx, ry)[:nv]?

    False only when an axis separates them by more than the rounding of the
    projections, so a box that holds a point of the region is never dropped.
    The axes are the box's and the normals of the polygon's edges; separation
    along any axis is a valid proof of disjointness, so the test stays
    conservative even when the vertices are not in convex order.
    """
    # box axes: exact comparisons of floats
    mnx, mxx, mny, mxy = _bbox(rx, ry, nv)
    if mxx < x0 or mnx > x1 or mxy < y0 or mny > y1:
        return False
    # |coordinates| <= _ANGLE_LIMIT for the region, plus a top cell's width for a box
    mag = _ANGLE_LIMIT + 2.0 * _PI
    # polygon edge normals
    for k in range(nv):
        m = k + 1 if k + 1 < nv else 0
        ex = rx[m] - rx[k]
        ey = ry[m] - ry[k]
        if ex == 0.0 and ey == 0.0:
            continue
        nx = -ey
        ny = ex
        pmin = np.inf
        pmax = -np.inf
        for q in range(nv):
            p = nx * rx[q] + ny * ry[q]
            pmin = min(pmin, p)
            pmax = max(pmax, p)
        b0 = nx * x0 + ny * y0
        b1 = nx * x1 + ny * y0
        b2 = nx * x0 + ny * y1
        b3 = nx * x1 + ny * y1
        bmin = min(min(b0, b1), min(b2, b3))
        bmax = max(max(b0, b1), max(b2, b3))
        slack = _ROUND * (abs(nx) + abs(ny)) * mag
        if bmax < pmin - slack or bmin > pmax + slack:
            return False
    return True


@njit(cache=True)
def _clip(rx, ry, nv, x0, x1, y0, y1, ox, oy, tx, ty):
    """Sutherland-Hodgman clip of the polygon to the box; result in (ox, oy), count returned."""
    n = nv
    for k in range(n):
        ox[k] = rx[k]
        oy[k] = ry[k]
    for side in range(4):
        m = 0
        for k in range(n):
            px = ox[k]
            py = oy[k]
            qx = ox[k + 1] if k + 1 < n else ox[0]
            qy = oy[k + 1] if k + 1 < n else oy[0]
            if side == 0:
                dp = px - x0
                dq = qx - x0
            elif side == 1:
                dp = x1 - px
                dq = x1 - qx
            elif side == 2:
                dp = py - y0
                dq = qy - y0
            else:
                dp = y1 - py
                dq = y1 - qy
            if dp >= 0.0:
                tx[m] = px
                ty[m] = py
                m += 1
            if (dp >= 0.0) != (dq >= 0.0):
                t = dp / (dp - dq)
                tx[m] = px + t * (qx - px)
                ty[m] = py + t * (qy - py)
                m += 1
        n = m
        for k in range(n):
            ox[k] = tx[k]
            oy[k] = ty[k]
        if n == 0:
            return 0
    return n


@njit(cache=True)
def region_min(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, eps, lip, pyr, pyr_off, pyr_n, rx, ry, nv,
               margin, tol, ptol, stop_at_witness, max_evals, out):
    """Bracket the least clearance over one convex region (see :func:`_region_min`)."""
    ws, wi = _scratch(sec)
    st = np.empty((_STACK, 5))
    cbuf = np.empty((6, 32))
    _region_min(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, eps, lip, pyr, pyr_off, pyr_n, rx, ry, nv,
                margin, tol, ptol, stop_at_witness, max_evals, out, ws, wi, st, cbuf)


@njit(cache=True)
def batch_region_min(vx, vy, pq, bk, sc, sec, bc, sup, offs, eps, lip, pyr, pyr_offs, pyr_ns, kind, rxs, rys, nvs,
                     margin, tol, ptol, stop_at_witness, max_evals, out):
    """Many regions in one call: region r uses pair kind ``kind[r]`` with offset ``offs[kind]``,
    pyramid ``pyr[pyr_offs[kind, 0]:]`` (level offsets relative, ``pyr_ns[kind] == 0`` for none),
    and vertices ``rxs[r, :nvs[r]]``, ``rys[r, :nvs[r]]``.  ``out[r, :7]`` as for one region."""
    ws, wi = _scratch(sec)
    st = np.empty((_STACK, 5))
    cbuf = np.empty((6, 32))
    res = np.empty(7)
    for r in range(len(kind)):
        k = kind[r]
        _region_min(vx, vy, pq, bk, sc, sec, bc, sup, offs[k, 0], offs[k, 1], eps, lip, pyr, pyr_offs[k], pyr_ns[k],
                    rxs[r], rys[r], nvs[r], margin, tol, ptol, stop_at_witness, max_evals, res, ws, wi, st, cbuf)
        for q in range(7):
            out[r, q] = res[q]


@njit(cache=True)
def _region_min(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, eps, lip, pyr, pyr_off, pyr_n, rx, ry, nv,
                margin, tol, ptol, stop_at_witness, max_evals, out, ws, wi, st, cbuf):
    """Bracket the least clearance over a convex region.

    Parameters: kernel table (vx..bc), pair offset (dx, dy), kernel error
    bound ``eps`` (m), Lipschitz constant ``lip`` (m/rad), the min-pyramid
    (``pyr`` flat, ``pyr_off`` level offsets, ``pyr_n`` cells per axis at
    level 0; ``pyr_n == 0`` for none), the region (the convex hull of its
    vertices), ``margin`` and ``tol`` (m), ``stop_at_witness`` (stop at the
    first witness <= margin), ``max_evals``.
    ``ptol`` (m): pyramid boxes are refined while their bound is more than
    ``ptol`` below the best leaf bound so far (a cheap, tighter report).

    The reported lower bound is the least bound over the leaf boxes, and the
    region lies in their union.  A box is refined when it must be to decide
    against the margin (bound <= margin, no witness yet), or to bring the bound
    within ``tol`` of the least value found; pyramid boxes, which cost no
    kernel work, are also refined whenever they could lower the reported bound.

    ``out`` receives: status, lower bound, least value found, witness phi_a,
    witness phi_b, kernel evaluations, boxes visited.
    """
    cx = cbuf[0]
    cy = cbuf[1]
    tx = cbuf[2]
    ty = cbuf[3]
    ub = np.inf
    wa = np.nan
    wb = np.nan
    evals = 0
    mag = np.inf
    if nv >= 1:
        mnx, mxx, mny, mxy = _bbox(rx, ry, nv)
        mag = max(max(abs(mnx), abs(mxx)), max(abs(mny), abs(mxy)))
    if not mag <= _ANGLE_LIMIT:
        # no point, or too far out to search with these box corners: never an answer of "safe"
        out[0] = UNDECIDED
        out[1] = -np.inf
        out[2] = np.inf
        out[3] = np.nan
        out[4] = np.nan
        out[5] = 0
        out[6] = 0
        return
    # rounding of box corners, grid nodes and clipped vertices, in m (see the module docstring); the
    # same for every region, so that it shifts all bounds alike and never reorders equal ones
    slack = lip * _ROUND * (_ANGLE_LIMIT + 2.0 * _PI)
    if tol < np.inf or pyr_n == 0:
        # early upper bounds from the region's vertices and centroid, for the precision rule
        gx = 0.0
        gy = 0.0
        for k in range(nv + 1):
            if k < nv:
                px = rx[k]
                py = ry[k]
                gx += px
                gy += py
            else:
                px = gx / nv
                py = gy / nv
            v = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, px, py, 0, 0.0, ws, wi)
            evals += 1
            if v < ub:
                ub = v
                wa = px
                wb = py
    # stack entries: level (>= 0 pyramid level, -1 raw box), x0, x1, y0, y1
    sp = 0
    nlev = len(pyr_off) - 1
    seeded = False
    if pyr_n > 0:
        top = nlev - 1
        ntop = pyr_n >> top
        h = 2.0 * _PI / ntop
        i0, i1 = _cover(mnx, mxx, h)
        j0, j1 = _cover(mny, mxy, h)
        if (i1 - i0 + 1.0) * (j1 - j0 + 1.0) <= _MAX_SEEDS:
            seeded = True
            for i in range(int(i0), int(i1) + 1):
                for j in range(int(j0), int(j1) + 1):
                    # the same expressions as in _cover: neighbouring boxes share their corners exactly
                    st[sp, 0] = top
                    st[sp, 1] = -_PI + i * h
                    st[sp, 2] = -_PI + (i + 1) * h
                    st[sp, 3] = -_PI + j * h
                    st[sp, 4] = -_PI + (j + 1) * h
                    sp += 1
    if not seeded:
        # raw boxes on a grid over the bounding box itself (exact cover: the outer corners are its sides)
        w = max(mxx - mnx, mxy - mny, 1e-12)
        h = max(min(w, _PI / 8.0), w / _RAW_SEEDS)
        ni = min(_RAW_SEEDS, max(1, int(math.ceil((mxx - mnx) / h))))
        nj = min(_RAW_SEEDS, max(1, int(math.ceil((mxy - mny) / h))))
        for i in range(ni):
            for j in range(nj):
                st[sp, 0] = -1
                st[sp, 1] = mnx + i * h
                st[sp, 2] = mxx if i + 1 == ni else mnx + (i + 1) * h
                st[sp, 3] = mny + j * h
                st[sp, 4] = mxy if j + 1 == nj else mny + (j + 1) * h
                sp += 1
    # the clipping below needs the region as a convex polygon in order: its hull unless it is one
    # already (decided once, on first use; well-ordered input is clipped as given)
    hulled = False
    hx = cbuf[4]
    hy = cbuf[5]
    lbg = np.inf
    undecided = False
    visited = 0
    stopped = False
    clb = np.empty(4)
    order = np.empty(4, dtype=np.int64)
    while sp > 0:
        sp -= 1
        lev = int(st[sp, 0])
        x0 = st[sp, 1]
        x1 = st[sp, 2]
        y0 = st[sp, 3]
        y1 = st[sp, 4]
        if not _intersects(x0, x1, y0, y1, rx, ry, nv):
            continue
        visited += 1
        if lev >= 0:
            nk = pyr_n >> lev
            hk = 2.0 * _PI / nk
            i = int(math.floor((x0 + _PI) / hk + 0.5)) % nk
            j = int(math.floor((y0 + _PI) / hk + 0.5)) % nk
            lb = pyr[pyr_off[lev] + i * nk + j] - slack
        else:
            if not hulled:
                hulled = True
                if not _in_convex_order(rx, ry, nv):
                    nv = _hull(rx, ry, nv, hx, hy, np.empty(nv, dtype=np.int64))
                    rx = hx
                    ry = hy
            nc = _clip(rx, ry, nv, x0, x1, y0, y1, cx, cy, tx, ty)
            if nc > 0:
                px = 0.0
                py = 0.0
                for k in range(nc):
                    px += cx[k]
                    py += cy[k]
                px /= nc
                py /= nc
            else:
                # the box passed the conservative test but clipping, rounded, left nothing:
                # bound the whole box from its centre (not a point of the region: no witness)
                px = 0.5 * (x0 + x1)
                py = 0.5 * (y0 + y1)
            v = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, px, py, 0, 0.0, ws, wi)
            evals += 1
            rad = 0.0
            if nc > 0:
                if v < ub:
                    ub = v
                    wa = px
                    wb = py
                for k in range(nc):
                    rad = max(rad, abs(cx[k] - px) + abs(cy[k] - py))
            else:
                rad = max(x1 - px, px - x0) + max(y1 - py, py - y0)
            lb = v - eps - lip * rad - slack
        if stop_at_witness and ub <= margin:
            stopped = True
            break
        decide = lb <= margin and ub > margin
        # precision may spend at most half the budget: the decision against the margin comes first
        precise = lb < ub - tol and 2 * evals < max_evals
        if lev >= 1:
            refine = decide or precise or lb < lbg - ptol
        else:
            refine = decide or precise
        small = lev < 0 and max(x1 - x0, y1 - y0) < _MIN_BOX
        if not refine or small or evals >= max_evals or sp + 4 > _STACK:
            if refine and decide:
                undecided = True
            lbg = min(lbg, lb)
            continue
        xm = 0.5 * (x0 + x1)
        ym = 0.5 * (y0 + y1)
        child = lev - 1 if lev > 0 else -1
        if child >= 0:
            nc2 = pyr_n >> child
            hc = 2.0 * _PI / nc2
            for q in range(4):
                cx0 = x0 if q < 2 else xm
                cy0 = y0 if q % 2 == 0 else ym
                ii = int(math.floor((cx0 + _PI) / hc + 0.5)) % nc2
                jj = int(math.floor((cy0 + _PI) / hc + 0.5)) % nc2
                clb[q] = pyr[pyr_off[child] + ii * nc2 + jj]
                order[q] = q
            # push the largest bound first so the smallest is explored first
            for a in range(1, 4):
                key = order[a]
                b = a - 1
                while b >= 0 and clb[order[b]] < clb[key]:
                    order[b + 1] = order[b]
                    b -= 1
                order[b + 1] = key
        else:
            for q in range(4):
                order[q] = q
        for a in range(4):
            q = order[a]
            st[sp, 0] = child
            st[sp, 1] = x0 if q < 2 else xm
            st[sp, 2] = xm if q < 2 else x1
            st[sp, 3] = y0 if q % 2 == 0 else ym
            st[sp, 4] = ym if q % 2 == 0 else y1
            sp += 1
    if stopped:
        lbg = -np.inf
    elif visited == 0 or lbg == np.inf:
        # no box met a region that has a point: the cover failed (a bug, not a proof)
        lbg = -np.inf
        undecided = True
    if ub <= margin:
        status = UNSAFE
    elif lbg > margin and not undecided:
        status = SAFE
    else:
        status = UNDECIDED
    out[0] = status
    out[1] = min(lbg, ub)
    out[2] = ub
    out[3] = wa
    out[4] = wb
    out[5] = evals
    out[6] = visited


@njit(cache=True)
def cell_lower_bounds(samples, eps, lip, h, out):
    """Level-0 pyramid: each cell's least corner sample minus eps and the Lipschitz slack lip * h."""
    n = samples.shape[0]
    for i in range(n):
        i1 = i + 1 if i + 1 < n else 0
        for j in range(n):
            j1 = j + 1 if j + 1 < n else 0
            m = min(min(samples[i, j], samples[i1, j]), min(samples[i, j1], samples[i1, j1]))
            out[i, j] = m - eps - lip * h
