"""numba kernels of the runtime guard: every pair's cycle and cycle change in one call.

The regions are those of :func:`modboat_verify.kernel.checker.cycle_region` and
:func:`modboat_verify.kernel.checker.transition_region`; every exact decision is made
by the shared checker's batched kernel (:func:`modboat_verify.kernel._region.batch_region_min`).
The only shortcuts are two tables of *certified cells* the checker has proven
(:mod:`modboat_verify.runtime.cells`): a cycle whose amplitudes fall in a
proven amplitude cell is safe, because it lies inside the cell's polygons
(:func:`cell_regions`, :func:`banded_cell_regions`); a cycle change whose path
passes only through proven leg cells is safe, because the path swept by the
motor model's band lies inside their union (:func:`leg_cells`,
:func:`leg_cell_regions`, :func:`jump_bound`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel._region import SAFE, UNSAFE, _hull, batch_region_min

__all__ = ['cell_regions', 'banded_cell_regions', 'leg_cells', 'leg_cell_regions', 'jump_bound', 'assess',
           'assess_and_stop', 'boundary',
           'MODEL_CODES', 'LEG_GROW']

#: motor models as the kernel takes them (names as in :data:`modboat_verify.model.design.MOTOR_MODELS`)
MODEL_CODES = {"synchronized": 0, "equal-speed": 1, "independent": 2, "phase-locked": 3}

#: rad: every cell of the leg table (:func:`leg_cell_regions`) is grown by this much on every side beyond the
#: motor model's band box; it covers the slack the exact rows add (corner rounding plus 1e-12 rad) and the
#: rounding of the angles interpolated along a leg (:func:`leg_cells`)
LEG_GROW = 2.0**-30
#: most leg cells an ``independent`` jump's rectangle is looked up in (beyond, the exact check is faster)
_BOX_CELLS = 64


@njit(cache=True)
def cell_regions(kinds, q, h, rxs, rys, kind_out):
    """Polygons covering every cycle segment whose amplitudes lie in one cell.

    For centrelines ``(p_a, p_b)`` (signs ``s = cos p``) and amplitudes
    ``(A_a, A_b)`` in the cell ``[q_a h, (q_a + 1) h] x [q_b h, (q_b + 1) h]``,
    the cycle visits ``(p_a + t s_a A_a, p_b + t s_b A_b)``, ``t in [-1, 1]``.
    Its ``t >= 0`` half, over the whole cell, is the convex hull of the centre
    and the cell box ``B = [a0, a1] x [b0, b1]`` (scaled by the signs): as
    ``a0, b0 >= 0`` that hull is the quadrilateral ``0, (a1, b0), (a1, b1),
    (a0, b1)`` (the corner ``(a0, b0)`` lies inside it).  The ``t <= 0`` half
    is its mirror image through the centre.

    Rows are written for every kind of ``kinds``, centreline combination
    ``c = 2 [p_a = pi] + [p_b = pi]``, ``q_a``, ``q_b`` in ``range(q)`` and half,
    in that order (row ``((((k * 4 + c) * q + q_a) * q + q_b) * 2 + half``
    with ``k`` the position in ``kinds``).
    """
    r = 0
    for ki in range(len(kinds)):
        for c in range(4):
            pa = math.pi if c >= 2 else 0.0
            pb = math.pi if c % 2 == 1 else 0.0
            sa = 1.0 if c < 2 else -1.0
            sb = 1.0 if c % 2 == 0 else -1.0
            for qa in range(q):
                a0 = qa * h
                a1 = (qa + 1) * h
                for qb in range(q):
                    b0 = qb * h
                    b1 = (qb + 1) * h
                    for half in range(2):
                        m = 1.0 if half == 0 else -1.0
                        us = (0.0, a1, a1, a0)
                        vs = (0.0, b0, b1, b1)
                        # a reflection in one axis reverses the vertex order; keep it counter-clockwise
                        flip = sa * sb < 0.0
                        for v in range(4):
                            src = 3 - v if flip else v
                            rxs[r, v] = pa + m * sa * us[src]
                            rys[r, v] = pb + m * sb * vs[src]
                        kind_out[r] = kinds[ki]
                        r += 1
    return r


@njit(cache=True)
def banded_cell_regions(kinds, q, h, e, rxs, rys, nvs, kind_out, hx, hy, ix):
    """Polygons covering every phase-locked cycle (band ``e``, ``0 <= e <= 2``) whose amplitudes lie in one cell.

    A phase-locked cycle of amplitudes ``(A_a, A_b)`` is the hexagon
    ``{(p_a + s_a A_a c, p_b + s_b A_b c') : c, c' in [-1, 1], |c - c'| <= e}``
    (as :func:`assess` builds it).  The line ``c + c' = 0`` cuts it into two
    pentagons; the ``c + c' >= 0`` half has the vertices ``(-e/2, e/2)``,
    ``(e/2, -e/2)``, ``(1, 1 - e)``, ``(1, 1)``, ``(1 - e, 1)`` (in ``(c, c')``),
    the other half their negatives.  The image of one vertex ``(c, c')`` over
    the cell ``[a0, a1] x [b0, b1]`` is the box spanned by its images under the
    cell's four corner amplitude pairs (the map is linear in each amplitude),
    so every half-pentagon of the cell lies in the convex hull of those 20
    points.  Rows as for :func:`cell_regions`; ``nvs[r]`` receives the hull's
    vertex count, 0 when it has more than 8 (the cell is then not certified).
    Scratch ``hx``, ``hy`` hold at least 41 floats, ``ix`` 20 integers.
    """
    cu = (-0.5 * e, 0.5 * e, 1.0, 1.0, 1.0 - e)
    cv = (0.5 * e, -0.5 * e, 1.0 - e, 1.0, 1.0)
    px = np.empty(20)
    py = np.empty(20)
    r = 0
    for ki in range(len(kinds)):
        for c in range(4):
            pa = math.pi if c >= 2 else 0.0
            pb = math.pi if c % 2 == 1 else 0.0
            sa = 1.0 if c < 2 else -1.0
            sb = 1.0 if c % 2 == 0 else -1.0
            for qa in range(q):
                for qb in range(q):
                    for half in range(2):
                        m = 1.0 if half == 0 else -1.0
                        k = 0
                        for v in range(5):
                            for al in (qa * h, (qa + 1) * h):
                                for be in (qb * h, (qb + 1) * h):
                                    px[k] = pa + sa * (m * cu[v] * al)
                                    py[k] = pb + sb * (m * cv[v] * be)
                                    k += 1
                        nh = _hull(px, py, 20, hx, hy, ix)
                        if nh <= 8:
                            for v in range(nh):
                                rxs[r, v] = hx[v]
                                rys[r, v] = hy[v]
                            nvs[r] = nh
                        else:
                            nvs[r] = 0
                        kind_out[r] = kinds[ki]
                        r += 1
    return r


@njit(cache=True)
def assess(kargs, table, q, inv_h, codes, ia, ib, settled, settled_value, phi0, amp, prevb, model,
           margin, ptol, max_evals, kbuf, rxbuf, rybuf, nvbuf, rbuf, rowmap, cyc, tr, band, ltab, lgeo):
    """Decide every pair's cycle and cycle change; True when all are safe.

    ``band = (long, short, e)`` (rad, rad, -) is used by ``phase-locked``
    (model 3, :mod:`modboat_verify.kernel.bands`): a cycle is the hexagon
    ``{(phi0_a + s_a A_a c, phi0_b + s_b A_b c') : |c - c'| <= e}``, a cycle
    change the two equal-speed triangles' legs swept by the box
    ``(long, short)`` (long along the longer move), grown by the corner
    slack, not cut to the jump's box (a superset of the certificate's bands).
    Buffers are 8 vertices wide.

    ``model`` is a :data:`MODEL_CODES` value; the cycle change is checked on
    the regions of :func:`modboat_verify.kernel.checker.transition_path` (one
    segment, two corner-widened triangles, or one rectangle).  Buffers hold
    ``3 P`` rows (P pairs).  For ``equal-speed`` a pair's cycle change is the
    worse of its two pieces.

    Per pair ``j`` (lattice pair order) ``cyc[j]`` and ``tr[j]`` receive
    ``(status, clearance, witness_a, witness_b)``: the certified lower bound
    when safe, the clearance at the witness when unsafe.  ``settled[j]``
    pairs (diagonal and farther pairs under their disc bound) get ``settled_value[j]``.
    ``table[kind, c, q_a, q_b]`` holds certified lower bounds of cells
    (``-inf`` when not certified), built for this ``model`` and ``band``
    (:func:`cell_regions`, :func:`banded_cell_regions`); ``q == 0`` disables it.

    ``ltab`` is the leg table of this model and band (:func:`leg_cell_regions`,
    ``lgeo`` its geometry, see :func:`leg_cells`; ``q == 0`` disables it): a
    pair's cycle change is settled by it when every cell its legs pass
    through is certified above the margin (:func:`jump_bound`; the reported
    bound is the least of them).  Anything else is checked exactly.
    """
    m = 0
    for j in range(len(codes)):
        if settled[j]:
            for o in (cyc, tr):
                o[j, 0] = SAFE
                o[j, 1] = settled_value[j]
                o[j, 2] = np.nan
                o[j, 3] = np.nan
            continue
        tr[j, 0] = -1.0  # not yet written (equal-speed writes two pieces per pair)
        a = ia[j]
        b = ib[j]
        k = codes[j]
        pa = phi0[a]
        pb = phi0[b]
        sa = 1.0 if pa == 0.0 else -1.0
        sb = 1.0 if pb == 0.0 else -1.0
        ea = pa + sa * amp[a]
        eb = pb + sb * amp[b]
        from_table = False
        banded = model == 3 and band[2] > 0.0
        if q > 0 and amp[a] >= 0.0 and amp[b] >= 0.0:  # the table is built for this model's cycles
            # exact: inv_h is a power of two, so q h <= A < (q + 1) h (int() truncates: A >= 0 only)
            qa = int(amp[a] * inv_h)
            qb = int(amp[b] * inv_h)
            if qa >= q and amp[a] <= q / inv_h:
                qa = q - 1
            if qb >= q and amp[b] <= q / inv_h:
                qb = q - 1
            if qa < q and qb < q:
                lb = table[k, (2 if sa < 0.0 else 0) + (1 if sb < 0.0 else 0), qa, qb]
                if lb > margin:
                    cyc[j, 0] = SAFE
                    cyc[j, 1] = lb
                    cyc[j, 2] = np.nan
                    cyc[j, 3] = np.nan
                    from_table = True
        if not from_table and banded:
            # (c, c') in [-1, 1]^2 with |c - c'| <= e: a hexagon, mapped affinely to the angles
            e = min(band[2], 2.0)
            cs = (-1.0, -1.0, 1.0 - e, 1.0, 1.0, -1.0 + e)
            cps = (-1.0, -1.0 + e, 1.0, 1.0, 1.0 - e, -1.0)
            for v in range(6):
                rxbuf[m, v] = pa + sa * amp[a] * cs[v]
                rybuf[m, v] = pb + sb * amp[b] * max(-1.0, min(1.0, cps[v]))
            kbuf[m] = k
            nvbuf[m] = 6
            rowmap[m] = j
            m += 1
        elif not from_table:
            kbuf[m] = k
            rxbuf[m, 0] = pa - sa * amp[a]
            rxbuf[m, 1] = ea
            rybuf[m, 0] = pb - sb * amp[b]
            rybuf[m, 1] = eb
            nvbuf[m] = 2
            rowmap[m] = j
            m += 1
        a0 = prevb[a]
        b0 = prevb[b]
        if a0 == ea and b0 == eb and from_table and model != 3:
            # no jump: the pair stays at this cycle's boundary point, which the certified cycle covers
            # (not so for phase-locked motors: their start skew sweeps a box around it)
            tr[j, 0] = SAFE
            tr[j, 1] = cyc[j, 1]
            tr[j, 2] = np.nan
            tr[j, 3] = np.nan
            continue
        if q > 0:
            lb = jump_bound(ltab, lgeo, k, model, a0, b0, ea, eb, margin)
            if lb > margin:
                tr[j, 0] = SAFE
                tr[j, 1] = lb
                tr[j, 2] = np.nan
                tr[j, 3] = np.nan
                continue
        kbuf[m] = k
        rowmap[m] = len(codes) + j
        if model == 2:
            x0 = min(a0, ea)
            x1 = max(a0, ea)
            y0 = min(b0, eb)
            y1 = max(b0, eb)
            rxbuf[m, 0] = x0
            rxbuf[m, 1] = x1
            rxbuf[m, 2] = x1
            rxbuf[m, 3] = x0
            rybuf[m, 0] = y0
            rybuf[m, 1] = y0
            rybuf[m, 2] = y1
            rybuf[m, 3] = y1
            nvbuf[m] = 4
        elif model == 1:
            m = _equal_speed_rows(a0, b0, ea, eb, k, len(codes) + j, m, kbuf, rxbuf, rybuf, nvbuf, rowmap)
            continue
        elif model == 3:
            m = _phase_locked_rows(a0, b0, ea, eb, k, len(codes) + j, m, kbuf, rxbuf, rybuf, nvbuf, rowmap,
                                   band[0], band[1])
            continue
        else:
            rxbuf[m, 0] = a0
            rxbuf[m, 1] = ea
            rybuf[m, 0] = b0
            rybuf[m, 1] = eb
            nvbuf[m] = 2
        m += 1
    if m > 0:
        batch_region_min(*kargs, kbuf[:m], rxbuf[:m], rybuf[:m], nvbuf[:m], margin, np.inf, ptol, False,
                         max_evals, rbuf[:m])
    n = len(codes)
    for r in range(m):
        j = rowmap[r]
        is_tr = j >= n
        o = tr if is_tr else cyc
        if is_tr:
            j -= n
        st = rbuf[r, 0]
        v = rbuf[r, 2] if st == UNSAFE else rbuf[r, 1]
        if is_tr and o[j, 0] >= 0.0:
            # keep the worse piece: unsafe over undecided over safe, then the lower value
            old = o[j, 0]
            rank_new = 2 if st == UNSAFE else (1 if st != SAFE else 0)
            rank_old = 2 if old == UNSAFE else (1 if old != SAFE else 0)
            if rank_new < rank_old or (rank_new == rank_old and not v < o[j, 1]):
                continue
        o[j, 0] = st
        o[j, 1] = v
        o[j, 2] = rbuf[r, 3]
        o[j, 3] = rbuf[r, 4]
    for j in range(n):
        if cyc[j, 0] != SAFE or tr[j, 0] != SAFE:
            return False
    return True


@njit(cache=True)
def assess_and_stop(kargs, table, q, inv_h, codes, ia, ib, settled, settled_value, phi0, amp, prevb, model,
                    margin, ptol, max_evals, kbuf, rxbuf, rybuf, nvbuf, rbuf, rowmap, cyc, tr, band, ltab, lgeo,
                    stop_evals, stop_b, stop_cyc, stop_tr):
    """:func:`assess`, and when the command is safe, the one-step stop from the state it leads to, in one call.

    The stop is the command's centrelines at amplitude 0, checked exactly as
    :func:`assess` checks any command (report tolerance inf, budget
    ``stop_evals``) from the command's boundary angles, which are written to
    ``stop_b``; its results go to ``stop_cyc``, ``stop_tr``.  Returns 0 (the
    command is not safe; the stop is not checked), 1 (safe, its one-step stop
    is not proven) or 2 (both proven).
    """
    if not assess(kargs, table, q, inv_h, codes, ia, ib, settled, settled_value, phi0, amp, prevb, model,
                  margin, ptol, max_evals, kbuf, rxbuf, rybuf, nvbuf, rbuf, rowmap, cyc, tr, band, ltab, lgeo):
        return 0
    boundary(phi0, amp, stop_b)
    zero = np.zeros(len(amp))
    if assess(kargs, table, q, inv_h, codes, ia, ib, settled, settled_value, phi0, zero, stop_b, model,
              margin, np.inf, stop_evals, kbuf, rxbuf, rybuf, nvbuf, rbuf, rowmap, stop_cyc, stop_tr, band, ltab,
              lgeo):
        return 2
    return 1


@njit(cache=True)
def leg_cell_regions(model, band, orient, origin, h, i, j):
    """The box ``(x0, x1, y0, y1)`` (rad) of leg-table cell ``(i, j)`` of orientation ``orient``.

    The cell ``[origin + i h, origin + (i + 1) h] x [origin + j h, origin + (j + 1) h]``
    of boundary-angle space, grown by the half-widths the model sweeps a leg
    with (``phase-locked``: ``(short, long)`` for orientation 0, motor a
    arriving first, and ``(long, short)`` for 1; the other models: none),
    plus :data:`LEG_GROW`.  A leg (a segment of the motors' path, swept by that
    box) lies in the union of the grown cells its segment passes through.
    """
    wa = 0.0
    wb = 0.0
    if model == 3:
        wa = band[1] if orient == 0 else band[0]
        wb = band[0] if orient == 0 else band[1]
    wa += LEG_GROW
    wb += LEG_GROW
    return (origin + i * h - wa, origin + (i + 1) * h + wa, origin + j * h - wb, origin + (j + 1) * h + wb)


@njit(cache=True)
def leg_cells(lgeo, x0, y0, x1, y1, out):
    """Cells of the leg grid whose union holds the segment ``(x0, y0) - (x1, y1)`` (rad), column by column.

    ``lgeo = (origin, h, 1/h, n)``: cells of side ``h`` (a power of two) from
    ``origin``, ``n`` per axis.  Row ``c`` of ``out`` receives ``(i, j0, j1)``:
    the cells ``(i, j)``, ``j0 <= j <= j1``.  The columns are those the
    segment's angle range meets, and in each the segment's range of the other
    angle is interpolated at the column's ends; both are widened by
    :data:`LEG_GROW`, far more than the interpolation's rounding (a few float
    steps of the segment's own extent).  A segment steeper than 1e5 takes its
    whole bounding range in every column (so ``dy / dx`` never overflows).
    Returns the number of rows, or -1 when the segment leaves the grid or
    ``out`` is too short.
    """
    o = lgeo[0]
    h = lgeo[1]
    inv_h = lgeo[2]
    n = int(lgeo[3])
    d = LEG_GROW
    xlo = min(x0, x1)
    xhi = max(x0, x1)
    ylo = min(y0, y1)
    yhi = max(y0, y1)
    if not (xlo - d - o >= 0.0 and ylo - d - o >= 0.0 and xhi + d - o < n * h and yhi + d - o < n * h):
        return -1
    i0 = int(math.floor((xlo - d - o) * inv_h))
    i1 = min(n - 1, int(math.floor((xhi + d - o) * inv_h)))
    if i1 - i0 + 1 > len(out):
        return -1
    dx = x1 - x0
    dy = y1 - y0
    steep = dx == 0.0 or not abs(dy) <= 1e5 * abs(dx)
    c = 0
    for i in range(i0, i1 + 1):
        if steep:
            ya = ylo
            yb = yhi
        else:
            cx0 = min(max(o + i * h, xlo), xhi)
            cx1 = min(max(o + (i + 1) * h, xlo), xhi)
            ya = y0 + (cx0 - x0) * (dy / dx)
            yb = y0 + (cx1 - x0) * (dy / dx)
            if ya > yb:
                ya, yb = yb, ya
        out[c, 0] = i
        out[c, 1] = max(0, int(math.floor((ya - d - o) * inv_h)))
        out[c, 2] = min(n - 1, int(math.floor((yb + d - o) * inv_h)))
        c += 1
    return c


@njit(cache=True)
def _segment_bound(ltab, lgeo, k, orient, x0, y0, x1, y1, margin, cols):
    """Least leg-table bound over the cells of one segment; -inf at the first cell not above the margin."""
    c = leg_cells(lgeo, x0, y0, x1, y1, cols)
    if c < 0:
        return -np.inf
    best = np.inf
    for r in range(c):
        i = cols[r, 0]
        for jj in range(cols[r, 1], cols[r, 2] + 1):
            v = ltab[k, orient, i, jj]
            if not v > margin:  # not proven (or not built: NaN)
                return -np.inf
            if v < best:
                best = v
    return best


@njit(cache=True)
def _box_bound(ltab, lgeo, k, x0, y0, x1, y1, margin):
    """Least leg-table bound over every cell of a box (an ``independent`` jump's rectangle), or -inf (also for
    a box of more than ``_BOX_CELLS`` cells)."""
    o = lgeo[0]
    inv_h = lgeo[2]
    n = int(lgeo[3])
    d = LEG_GROW
    if not (x0 - d - o >= 0.0 and y0 - d - o >= 0.0 and x1 + d - o < n * lgeo[1] and y1 + d - o < n * lgeo[1]):
        return -np.inf
    i0 = int(math.floor((x0 - d - o) * inv_h))
    i1 = int(math.floor((x1 + d - o) * inv_h))
    j0 = int(math.floor((y0 - d - o) * inv_h))
    j1 = int(math.floor((y1 + d - o) * inv_h))
    if (i1 - i0 + 1) * (j1 - j0 + 1) > _BOX_CELLS:
        return -np.inf  # a large rectangle: the exact check's field pyramid decides it faster
    best = np.inf
    for i in range(i0, i1 + 1):
        for jj in range(j0, j1 + 1):
            v = ltab[k, 0, i, jj]
            if not v > margin:
                return -np.inf
            best = min(best, v)
    return best


@njit(cache=True)
def jump_bound(ltab, lgeo, k, model, a0, b0, a1, b1, margin):
    """The leg table's bound (m) for a pair's jump from ``(a0, b0)`` to ``(a1, b1)`` (rad) under ``model``.

    The path is the one the exact rows check: one segment (``synchronized``),
    start -> corner -> end (``equal-speed``, ``phase-locked``; the corner as
    :func:`_equal_speed_rows` and :func:`_phase_locked_rows` compute it, the
    band box's orientation by which motor arrives first), or the rectangle
    (``independent``).  The least bound of the cells the path passes
    through when all are proven above ``margin``; -inf otherwise, or when the
    path leaves the grid.
    """
    if model == 2:
        return _box_bound(ltab, lgeo, k, min(a0, a1), min(b0, b1), max(a0, a1), max(b0, b1), margin)
    cols = np.empty((int(lgeo[3]), 3), dtype=np.int64)
    if model == 0:
        return _segment_bound(ltab, lgeo, k, 0, a0, b0, a1, b1, margin, cols)
    da = a1 - a0
    db = b1 - b0
    a_first = abs(da) <= abs(db)
    if a_first:
        ca = a1
        cb = b0 + math.copysign(abs(da), db)
    else:
        ca = a0 + math.copysign(abs(db), da)
        cb = b1
    orient = 0 if (a_first or model != 3) else 1
    v = _segment_bound(ltab, lgeo, k, orient, a0, b0, ca, cb, margin, cols)
    if not v > margin:
        return v
    return min(v, _segment_bound(ltab, lgeo, k, orient, ca, cb, a1, b1, margin, cols))


@njit(cache=True)
def _equal_speed_rows(a0, b0, a1, b1, k, tag, m, kbuf, rxbuf, rybuf, nvbuf, rowmap):
    """Write the two triangles of an equal-speed jump (as :func:`~modboat_verify.kernel.checker.transition_path`)."""
    da = a1 - a0
    db = b1 - b0
    if abs(da) <= abs(db):
        ca = a1
        cb = b0 + math.copysign(abs(da), db)
        e = 4.0 * max(abs(cb), 8.0) * 2.0**-52
        la, lb_, ha, hb = ca, cb - e, ca, cb + e
    else:
        ca = a0 + math.copysign(abs(db), da)
        cb = b1
        e = 4.0 * max(abs(ca), 8.0) * 2.0**-52
        la, lb_, ha, hb = ca - e, cb, ca + e, cb
    for piece in range(2):
        if piece == 0:
            xs = (a0, la, ha)
            ys = (b0, lb_, hb)
        else:
            xs = (la, ha, a1)
            ys = (lb_, hb, b1)
        flip = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0]) < 0.0
        for v in range(3):
            src = v
            if flip and v > 0:
                src = 3 - v
            rxbuf[m, v] = xs[src]
            rybuf[m, v] = ys[src]
        nvbuf[m] = 3
        kbuf[m] = k
        rowmap[m] = tag
        m += 1
    return m


@njit(cache=True)
def _phase_locked_rows(a0, b0, a1, b1, k, tag, m, kbuf, rxbuf, rybuf, nvbuf, rowmap, wl, ws):
    """Two regions per jump: each leg of the equal-speed path (start -> corner -> end) swept by the band box.

    The leg is a segment; the box's half-widths grow by the corner slack
    (the rounded corner is within it of the exact one) and by 1e-12 rad (so
    that rounding ``v +- w`` never moves a vertex inwards).  Eight points
    per leg: both ends at the four corners of the box (their hull is the
    swept set).
    """
    da = a1 - a0
    db = b1 - b0
    a_first = abs(da) <= abs(db)
    if a_first:
        ca = a1
        cb = b0 + math.copysign(abs(da), db)
        wa, wb = ws, wl
    else:
        ca = a0 + math.copysign(abs(db), da)
        cb = b1
        wa, wb = wl, ws
    e = 4.0 * max(abs(ca), abs(cb), 8.0) * 2.0**-52
    wa = wa + e + 1e-12
    wb = wb + e + 1e-12
    for piece in range(2):
        if piece == 0:
            xs = (a0, ca)
            ys = (b0, cb)
        else:
            xs = (ca, a1)
            ys = (cb, b1)
        v = 0
        for end in range(2):
            for sx in (-1.0, 1.0):
                for sy in (-1.0, 1.0):
                    rxbuf[m, v] = xs[end] + sx * wa
                    rybuf[m, v] = ys[end] + sy * wb
                    v += 1
        nvbuf[m] = 8
        kbuf[m] = k
        rowmap[m] = tag
        m += 1
    return m


@njit(cache=True)
def boundary(phi0, amp, out):
    """Cycle-boundary angles ``phi0 + A cos(phi0)`` for ``phi0`` exactly 0 or pi (no rounding)."""
    for i in range(len(phi0)):
        out[i] = phi0[i] + amp[i] if phi0[i] == 0.0 else phi0[i] - amp[i]
