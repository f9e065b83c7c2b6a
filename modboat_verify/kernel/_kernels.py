"""numba kernels for the signed clearance of two docked boats.

Plain loops over float64 arrays; no validation, no Python objects.  Callers
are the wrappers in :mod:`modboat_verify.kernel.clearance`; users never call these.

Geometry: boat A's centre is at the origin, boat B's at ``(dx, dy)``; a boat
with motor angle ``phi`` has its tail tip along ``psi = phi - pi/2``.  Each
outline is a union of convex sector polygons (see :mod:`modboat_verify.kernel.outline`).
For every pair of sectors that its support-sample and bounding-circle bounds
do not rule out, GJK on the Minkowski difference gives their distance (with a
lower and an upper bound that agree to ``_GJK_TOL``); overlapping pairs go to
EPA for the penetration depth.  The clearance is the least sector-pair
distance when every pair is apart, and minus the largest sector-pair
penetration depth otherwise.  See docs/kernel.md ("How it computes it") for
the order of the pairs, the pruning, GJK's secant steps and the parallel
batches.

Batches of many pairs start from a warm-start table per offset (the sector pair that decides
and its direction at a grid of tip angles): the distance by a walk on the boundary of the
Minkowski difference certified by one support, the depth by a walk to the deepest edge certified
by an inner polygon; GJK and EPA take over where a walk cannot certify (see the section
"Warm-start tables" below).

The inner loop works in scalars: the poses and supports are passed and
returned as floats, never through array views, so nothing is reloaded after a
store.  Batches run fixed chunks of ``_CHUNK`` pairs in parallel, each from
fresh scratch, so their results do not depend on the number of threads.

No fastmath: a verifier needs IEEE semantics, NaN must stay NaN.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__: list[str] = []

_TWO_PI = 2.0 * math.pi
_GJK_TOL = 1e-12  # m, gap between GJK's upper and lower bound at convergence
_GJK_MAXIT = 96
_SECANT_MIN_SIN = 4e-3  # GJK takes secant steps while its segment's two queries are farther apart than this (rad)
_EPA_TOL = 1e-11  # m
_EPA_MAXIT = 80
_EPA_CAP = 96
_WARM_TURN = 2.5e-3  # rad: a warm-started GJK's first two queries lie this far either side of the warm direction
_WARM_COS = math.cos(_WARM_TURN)
_WARM_SIN = math.sin(_WARM_TURN)

# statuses of _gjk
_APART = 0
_OVERLAP = 1
_CLEAR = 2  # collide mode: proven farther than the margin
_HIT = 3  # collide mode: proven within the margin


@njit(cache=True)
def pseudo_angle(x, y):
    """A monotone stand-in for atan2 on [0, 4): 0 along +x, 1 along +y, 2 along -x, 3 along -y."""
    if y >= 0.0:
        if x >= 0.0:
            s = x + y
            return y / s if s > 0.0 else 0.0
        return 1.0 - x / (y - x)
    if x < 0.0:
        return 2.0 - y / (-x - y)
    return 3.0 + x / (x - y)


@njit(cache=True)
def _support(pq, bk, s, o, e, x, y):
    """Index of the vertex of sector polygon ``s`` ([o, e)) farthest along (x, y) in the sector's normal frame.

    ``(x, y)`` is the direction rotated so that the sector's first edge
    normal lies along +x.  ``pq[i]`` is the pseudo-angle of edge i's outward
    normal in that frame; it is non-decreasing.  The answer follows the last
    edge with ``pq[i] <= t``; the bucket table ``bk`` gives a start at or
    before it, and a short forward scan finishes.
    """
    t = pseudo_angle(x, y)
    nb = bk.shape[1]
    b = int(t * (nb * 0.25))
    if b >= nb:
        b = nb - 1
    i = bk[s, b]
    while i + 1 < e and pq[i + 1] <= t:
        i += 1
    i += 1
    return o if i >= e else i


@njit(cache=True)
def _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, ux, uy):
    """Support point of K = A_i - B_j in world direction (ux, uy), as two scalars.

    Boat A sits at the origin with tip-frame rotation (ca, sa), boat B at
    (dx, dy) with (cb, sb).  ``(ci, si)`` is the cosine and sine of psi_a plus
    sector i's first normal angle (``(cj, sj)`` likewise for B's sector j), so
    one rotation takes a world direction into the sector's normal frame.
    Scalars in, scalars out: no array is written, so nothing is reloaded.
    """
    ia = _support(pq, bk, i, oi, ei, ci * ux + si * uy, ci * uy - si * ux)
    ib = _support(pq, bk, j, oj, ej, -(cj * ux + sj * uy), -(cj * uy - sj * ux))
    xa = vx[ia]
    ya = vy[ia]
    xb = vx[ib]
    yb = vy[ib]
    return (ca * xa - sa * ya) - (dx + cb * xb - sb * yb), (sa * xa + ca * ya) - (dy + sb * xb + cb * yb)


@njit(cache=True)
def _closest_on_segment(px, py, qx, qy):
    """Closest point to the origin on segment p-q: (x, y, t) with t in [0, 1]."""
    ex = qx - px
    ey = qy - py
    ee = ex * ex + ey * ey
    if ee <= 0.0:
        return px, py, 0.0
    t = -(px * ex + py * ey) / ee
    if t <= 0.0:
        return px, py, 0.0
    if t >= 1.0:
        return qx, qy, 1.0
    return px + t * ex, py + t * ey, t


@njit(cache=True)
def _epa(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
         has_tri, t0x, t0y, t1x, t1y, t2x, t2y, eb):
    """Penetration depth of two overlapping convex polygons.

    Starts from the GJK triangle ``t0 t1 t2`` when ``has_tri`` (it contains
    the origin), else from the supports of K in eight directions; edges the
    origin lies outside of are expanded like any other, so either start
    converges.  ``eb`` is scratch of at least ``5 * _EPA_CAP`` floats.
    Returns ``(depth, nx, ny)``: the depth and the outward unit normal of the
    polytope edge that gave it (a warm start for nearby pairs).
    """
    bnx = 0.0
    bny = 0.0
    px = eb[0:_EPA_CAP]
    py = eb[_EPA_CAP : 2 * _EPA_CAP]
    enx = eb[2 * _EPA_CAP : 3 * _EPA_CAP]
    eny = eb[3 * _EPA_CAP : 4 * _EPA_CAP]
    ed = eb[4 * _EPA_CAP : 5 * _EPA_CAP]
    if has_tri:
        cross = (t1x - t0x) * (t2y - t0y) - (t1y - t0y) * (t2x - t0x)
        px[0] = t0x
        py[0] = t0y
        if cross >= 0:  # counter-clockwise
            px[1] = t1x
            py[1] = t1y
            px[2] = t2x
            py[2] = t2y
        else:
            px[1] = t2x
            py[1] = t2y
            px[2] = t1x
            py[2] = t1y
        n = 3
    else:
        for k in range(8):
            a = k * (math.pi / 4.0)
            wx, wy = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                             math.cos(a), math.sin(a))
            px[k] = wx
            py[k] = wy
        n = 8
    # per edge k (px[k] -> px[k+1]): outward unit normal and its distance from the origin
    for k in range(n):
        _epa_edge(px, py, n, k, enx, eny, ed)
    best = 0.0
    for _ in range(_EPA_MAXIT):
        bi = -1
        bd = np.inf
        for k in range(n):
            if ed[k] < bd:
                bd = ed[k]
                bi = k
        if bi < 0:
            return 0.0, 0.0, 0.0
        best = bd
        nx = enx[bi]
        ny = eny[bi]
        bnx = nx
        bny = ny
        wx, wy = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, nx, ny)
        dw = nx * wx + ny * wy
        if dw - bd <= _EPA_TOL or n >= _EPA_CAP:
            return max(bd, 0.0), nx, ny
        for k in range(n, bi + 1, -1):
            px[k] = px[k - 1]
            py[k] = py[k - 1]
            enx[k] = enx[k - 1]
            eny[k] = eny[k - 1]
            ed[k] = ed[k - 1]
        px[bi + 1] = wx
        py[bi + 1] = wy
        n += 1
        _epa_edge(px, py, n, bi, enx, eny, ed)
        _epa_edge(px, py, n, bi + 1, enx, eny, ed)
    return max(best, 0.0), bnx, bny


@njit(cache=True)
def _epa_edge(px, py, n, k, enx, eny, ed):
    """Normal and origin distance of polygon edge k; degenerate edges get distance inf."""
    m = k + 1 if k + 1 < n else 0
    ex = px[m] - px[k]
    ey = py[m] - py[k]
    ln = math.sqrt(ex * ex + ey * ey)
    if ln <= 0.0:
        enx[k] = 0.0
        eny[k] = 0.0
        ed[k] = np.inf
        return
    enx[k] = ey / ln
    eny[k] = -ex / ln
    ed[k] = enx[k] * px[k] + eny[k] * py[k]


@njit(cache=True)
def _gjk(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
         v0x, v0y, mode, margin, cutoff, eb, warm=0):
    """Distance or penetration of sector i of A and sector j of B (arguments as for :func:`_supp_k`).

    Returns ``(status, value, vx, vy)``.  mode 0: full answer; ``value`` is
    the distance (APART) or depth (OVERLAP).  Stops early, with
    ``value >= cutoff``, once the distance is proven >= cutoff.  mode 1:
    decide against ``margin`` only (CLEAR or HIT), stopping early.
    ``(vx, vy)`` is the last search vector (a warm start for the next call;
    any value is safe).  The first support, in direction ``-v0``, is already
    a bound: every point k of K has ``|k| >= v0 . k / |v0| >= v0 . s0 / |v0|``,
    so a sector pair that lies beyond the cutoff (or the margin) along ``v0``
    costs one support evaluation.  ``eb``: EPA scratch.
    """
    n0 = math.sqrt(v0x * v0x + v0y * v0y)
    if warm == 1 and n0 > 0.0:
        # warm start: (v0x, v0y) is close to the answer's direction; two supports at q0 turned by
        # +-_WARM_TURN usually bracket the closest feature, so the secant step lands on it
        ux = v0x / n0
        uy = v0y / n0
        q0x = _WARM_COS * ux - _WARM_SIN * uy
        q0y = _WARM_SIN * ux + _WARM_COS * uy
        q1x = _WARM_COS * ux + _WARM_SIN * uy
        q1y = -_WARM_SIN * ux + _WARM_COS * uy
        s0x, s0y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, -q0x, -q0y)
        s1x, s1y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, -q1x, -q1y)
        lb = 0.0
        sep = q0x * s0x + q0y * s0y
        if sep > lb:
            lb = sep
        sep = q1x * s1x + q1y * s1y
        if sep > lb:
            lb = sep
        if mode == 1:
            if lb > margin:
                return _CLEAR, lb, v0x, v0y
        elif lb >= cutoff and lb > 0.0:
            return _APART, lb, v0x, v0y
        cx, cy, t = _closest_on_segment(s0x, s0y, s1x, s1y)
        vx_ = cx
        vy_ = cy
        if t <= 0.0:
            ns = 1
        elif t >= 1.0:
            ns = 1
            s0x = s1x
            s0y = s1y
            q0x = q1x
            q0y = q1y
        else:
            ns = 2
    else:
        s0x, s0y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, -v0x, -v0y)
        lb = 0.0
        if n0 > 0.0:
            sep = (v0x * s0x + v0y * s0y) / n0
            if sep > lb:
                lb = sep
            if mode == 1:
                if lb > margin:
                    return _CLEAR, lb, v0x, v0y
            elif lb >= cutoff and lb > 0.0:
                return _APART, lb, v0x, v0y
        s1x = 0.0
        s1y = 0.0
        # unit query direction that found each simplex point (s_k minimises q_k . k over K)
        q0x = v0x / n0 if n0 > 0.0 else 0.0
        q0y = v0y / n0 if n0 > 0.0 else 0.0
        q1x = 0.0
        q1y = 0.0
        ns = 1
        vx_ = s0x
        vy_ = s0y
    secant_ok = True
    for _ in range(_GJK_MAXIT):
        vv = vx_ * vx_ + vy_ * vy_
        if vv <= 1e-30:
            break  # touching: the origin is on the simplex
        vn = math.sqrt(vv)
        # the query: GJK's -v, or a secant step on f(q) = q x s(q) between the segment's two queries;
        # only once the pair is proven apart (lb > 0), so an overlapping pair follows GJK's own path to EPA
        qx = vx_ / vn
        qy = vy_ / vn
        secant = False
        if ns == 2 and secant_ok and lb > 0.0 and abs(q0x * q1y - q0y * q1x) > _SECANT_MIN_SIN:
            f0 = q0x * s0y - q0y * s0x
            f1 = q1x * s1y - q1y * s1x
            if (f0 > 0.0 and f1 < 0.0) or (f0 < 0.0 and f1 > 0.0):
                t = f0 / (f0 - f1)
                mx = q0x + t * (q1x - q0x)
                my = q0y + t * (q1y - q0y)
                mn = math.sqrt(mx * mx + my * my)
                if mn > 0.5:
                    qx = mx / mn
                    qy = my / mn
                    secant = True
        wx, wy = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, -qx, -qy)
        sep = qx * wx + qy * wy  # every point of K is at least this far along q
        if sep > lb:
            lb = sep
        if mode == 1:
            if lb > margin:
                return _CLEAR, lb, vx_, vy_
            if vn <= margin:
                return _HIT, lb, vx_, vy_
        elif (lb >= cutoff and lb > 0.0) or vn - lb <= _GJK_TOL:
            return _APART, lb, vx_, vy_
        if ns == 1:
            cx, cy, t = _closest_on_segment(s0x, s0y, wx, wy)
            if t <= 0.0:
                break  # the new point does not help: converged up to rounding
            if t >= 1.0:
                s0x = wx
                s0y = wy
                q0x = qx
                q0y = qy
            else:
                s1x = wx
                s1y = wy
                q1x = qx
                q1y = qy
                ns = 2
            vx_ = cx
            vy_ = cy
        else:
            # triangle (s0, s1, w): does it contain the origin?
            d1 = (s1x - s0x) * (-s0y) - (s1y - s0y) * (-s0x)
            d2 = (wx - s1x) * (-s1y) - (wy - s1y) * (-s1x)
            d3 = (s0x - wx) * (-wy) - (s0y - wy) * (-wx)
            if (d1 >= 0 and d2 >= 0 and d3 >= 0) or (d1 <= 0 and d2 <= 0 and d3 <= 0):
                if mode == 1:
                    return _HIT, 0.0, vx_, vy_
                dep, enx, eny = _epa(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb,
                                     dx, dy, True, s0x, s0y, s1x, s1y, wx, wy, eb)
                return _OVERLAP, dep, -enx, -eny
            ax1, ay1, ta = _closest_on_segment(s0x, s0y, wx, wy)
            bx1, by1, tb = _closest_on_segment(s1x, s1y, wx, wy)
            na_ = ax1 * ax1 + ay1 * ay1
            nb_ = bx1 * bx1 + by1 * by1
            newv = na_ if na_ <= nb_ else nb_
            if newv >= vv:
                if secant:
                    secant_ok = False  # the secant point did not help: GJK's own step next
                    continue
                break  # no progress: converged up to rounding
            secant_ok = True
            if na_ <= nb_:
                vx_ = ax1
                vy_ = ay1
                if ta >= 1.0:
                    s0x = wx
                    s0y = wy
                    q0x = qx
                    q0y = qy
                    ns = 1
                elif ta <= 0.0:
                    ns = 1
                else:
                    s1x = wx
                    s1y = wy
                    q1x = qx
                    q1y = qy
            else:
                vx_ = bx1
                vy_ = by1
                if tb >= 1.0:
                    s0x = wx
                    s0y = wy
                    q0x = qx
                    q0y = qy
                    ns = 1
                elif tb <= 0.0:
                    s0x = s1x
                    s0y = s1y
                    q0x = q1x
                    q0y = q1y
                    ns = 1
                else:
                    s0x = s1x
                    s0y = s1y
                    q0x = q1x
                    q0y = q1y
                    s1x = wx
                    s1y = wy
                    q1x = qx
                    q1y = qy
    # converged by stalling, touching, or out of iterations
    if mode == 1:
        return (_HIT if lb <= margin else _CLEAR), lb, vx_, vy_
    if lb > 0.0:
        return _APART, lb, vx_, vy_
    dep, enx, eny = _epa(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                         False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, eb)
    return _OVERLAP, dep, -enx, -eny


@njit(cache=True)
def _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, phi_a, phi_b, mode, margin, ws, wi):
    """Signed clearance (mode 0) or collision decision (mode 1: 1.0 hit, 0.0 clear) of one pair.

    The call form for one pair of any offset; batches hoist the offset's
    length and direction with :func:`_pair_pre`.  ``ws``, ``wi``: scratch
    from :func:`_scratch`.
    """
    return _pair_pre(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, math.sqrt(dx * dx + dy * dy), math.atan2(dy, dx),
                     phi_a, phi_b, mode, margin, ws, wi)


@njit(cache=True)
def _pair_pre(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, phi_a, phi_b, mode, margin, ws, wi):
    """:func:`_pair` with the offset's length ``dist`` and direction ``th = atan2(dy, dx)`` given.

    Sector pairs are examined in order of the gap along the line of centres
    from the sampled support functions ``sup`` (upper bounds); a pair is
    skipped when that gap, or its bounding-circle gap (computed only for the
    pairs that reach it), already rules it out.  GJK on a later pair starts
    along the best pair's separating direction, so a pair that lies beyond
    the best distance along it costs one support evaluation.
    ``ws``: float scratch from :func:`_scratch`; its last three slots carry a
    warm start between calls (the best sector pair and its closest-point
    vector), which only chooses GJK's first search direction: any value is safe.
    ``wi``: int scratch of S^2.
    """
    psi_a = phi_a - 0.5 * math.pi
    psi_b = phi_b - 0.5 * math.pi
    ns = len(sec) - 1
    # support-function samples along the line of centres u (A) and -u (B), in each tip frame
    nt = sup.shape[1]
    scale = nt / (2.0 * math.pi)
    ta = int(math.floor(((th - psi_a) % (2.0 * math.pi)) * scale + 0.5)) % nt
    tb = int(math.floor(((th + math.pi - psi_b) % (2.0 * math.pi)) * scale + 0.5)) % nt
    if mode == 1:
        # fast exit: every sector pair is separated along the line of centres by more than the margin
        ha = sup[0, ta]
        hb = sup[0, tb]
        for s in range(1, ns):
            ha = max(ha, sup[s, ta])
            hb = max(hb, sup[s, tb])
        if dist - ha - hb > margin:
            return 0.0
    ca = math.cos(psi_a)
    sa = math.sin(psi_a)
    cb = math.cos(psi_b)
    sb = math.sin(psi_b)
    npair = ns * ns
    lbs = ws[:npair]
    idx = wi[:npair]
    nws = len(ws)
    eb = ws[npair : npair + 5 * _EPA_CAP]
    for i in range(ns):
        ha = dist - sup[i, ta]
        for j in range(ns):
            k = i * ns + j
            lbs[k] = ha - sup[j, tb]
            idx[k] = k
    for a in range(1, npair):  # insertion sort by lower bound (few pairs)
        key = idx[a]
        kv = lbs[key]
        b = a - 1
        while b >= 0 and lbs[idx[b]] > kv:
            idx[b + 1] = idx[b]
            b -= 1
        idx[b + 1] = key
    best = np.inf
    depth = 0.0
    overlap = False
    hk = -1
    hx = 0.0
    hy = 0.0
    wk = int(ws[nws - 3])
    for a in range(npair):
        k = idx[a]
        lb = lbs[k]
        if mode == 1:
            if lb > margin:
                return 0.0
        elif overlap:
            if lb >= 0.0:
                break
        elif lb >= best:
            break
        i = k // ns
        j = k - i * ns
        # bounding-circle gap, only for the pairs that get this far
        ddx = (dx + cb * bc[j, 0] - sb * bc[j, 1]) - (ca * bc[i, 0] - sa * bc[i, 1])
        ddy = (dy + sb * bc[j, 0] + cb * bc[j, 1]) - (sa * bc[i, 0] + ca * bc[i, 1])
        lc = math.sqrt(ddx * ddx + ddy * ddy) - bc[i, 2] - bc[j, 2]
        if mode == 1:
            if lc > margin:
                continue
        elif overlap:
            if lc >= 0.0:
                continue
        elif lc >= best:
            continue
        cut = 0.0 if overlap else best
        # GJK's first search direction: a warm start from the previous pair of a batch, else the
        # best pair's separating direction found so far, else the line of centres (A - B)
        if wk == k:
            v0x = ws[nws - 2]
            v0y = ws[nws - 1]
        elif hk >= 0:
            v0x = hx
            v0y = hy
        else:
            v0x = -dx
            v0y = -dy
        oi = sec[i]
        oj = sec[j]
        n0c = sc[i, 0]
        n0s = sc[i, 1]
        ci = ca * n0c - sa * n0s
        si = sa * n0c + ca * n0s
        n0c = sc[j, 0]
        n0s = sc[j, 1]
        cj = cb * n0c - sb * n0s
        sj = sb * n0c + cb * n0s
        st, val, gx, gy = _gjk(vx, vy, pq, bk, i, oi, sec[i + 1], ci, si, j, oj, sec[j + 1], cj, sj,
                               ca, sa, cb, sb, dx, dy, v0x, v0y, mode, margin, cut, eb)
        if mode == 1:
            if st == _HIT:
                return 1.0
            continue
        if st == _OVERLAP:
            overlap = True
            if val > depth:
                depth = val
        elif val < best:
            best = val
            hk = k
            hx = gx
            hy = gy
    if mode == 1:
        return 0.0
    if overlap:
        return -depth
    if hk >= 0:
        ws[nws - 3] = hk
        ws[nws - 2] = hx
        ws[nws - 1] = hy
    return best


@njit(cache=True)
def _scratch(sec):
    """Float and int scratch for :func:`_pair` (sector-pair bounds, EPA buffers, the warm start)."""
    ns = len(sec) - 1
    ws = np.zeros(ns * ns + 5 * _EPA_CAP + 3)
    ws[len(ws) - 3] = -1.0  # no warm start yet
    return ws, np.empty(ns * ns, dtype=np.int64)


#: pairs per independent run of a batch: each starts from fresh scratch (no warm start), so a
#: batch's results do not depend on how many threads share its chunks
_CHUNK = 512


@njit(cache=True)
def _clearance_chunk(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, pa, pb, out, lo, hi):
    ws, wi = _scratch(sec)
    for k in range(lo, hi):
        a = pa[k]
        b = pb[k]
        if math.isfinite(a) and math.isfinite(b):
            out[k] = _pair_pre(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, a, b, 0, 0.0, ws, wi)
        else:
            out[k] = np.nan


@njit(cache=True)
def _collides_chunk(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, pa, pb, margin, out, lo, hi):
    """``_pair_pre`` in mode 1 over pairs lo..hi, with its fast exit (the whole outlines separated along
    the line of centres by more than the margin) read from the per-sample maximum over sectors, built once."""
    ws, wi = _scratch(sec)
    ns = len(sec) - 1
    nt = sup.shape[1]
    hmax = np.empty(nt)
    for t in range(nt):
        h = sup[0, t]
        for s in range(1, ns):
            h = max(h, sup[s, t])
        hmax[t] = h
    scale = nt / (2.0 * math.pi)
    for k in range(lo, hi):
        psi_a = pa[k] - 0.5 * math.pi
        psi_b = pb[k] - 0.5 * math.pi
        ta = int(math.floor(((th - psi_a) % (2.0 * math.pi)) * scale + 0.5)) % nt
        tb = int(math.floor(((th + math.pi - psi_b) % (2.0 * math.pi)) * scale + 0.5)) % nt
        if dist - hmax[ta] - hmax[tb] > margin:
            out[k] = False
            continue
        out[k] = _pair_pre(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, pa[k], pb[k], 1, margin, ws, wi) > 0.5


@njit(cache=True, parallel=True)
def clearance_many(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, pa, pb, out):
    """Signed clearance for flat arrays of angles (same offset for all); NaN for non-finite angles.

    Chunks of ``_CHUNK`` pairs run in parallel, each from fresh scratch, so
    the results are bit-identical whatever the number of threads.  A batch of at least
    ``_WARM_BATCH_BUILD`` pairs first builds a warm-start table for its offset and runs
    :func:`clearance_many_warm`.
    """
    n = len(pa)
    if n >= _WARM_BATCH_BUILD:
        # a batch this large pays for its own warm-start table (the wrappers keep theirs)
        g = np.int64(_WARM_GRID)  # not a literal: one compiled form of warm_table for every caller
        wk = np.empty(g * g, dtype=np.int16)
        wu = np.empty((g * g, 2), dtype=np.float32)
        warm_table(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, g, wk, wu)
        supc = np.empty((len(sec) - 1, _COARSE_SAMPLES))
        coarse_support(vx, vy, sec, supc)
        clearance_many_warm(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, wk, wu, pa, pb, out)
        return
    dist = math.sqrt(dx * dx + dy * dy)
    th = math.atan2(dy, dx)
    nch = (n + _CHUNK - 1) // _CHUNK
    if nch <= 1:
        _clearance_chunk(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, pa, pb, out, np.int64(0), n)
        return
    for c in prange(nch):
        lo = c * _CHUNK
        hi = min(n, lo + _CHUNK)
        _clearance_chunk(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, pa, pb, out, lo, hi)


@njit(cache=True, parallel=True)
def collides_many(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, pa, pb, margin, out):
    """Collision decision (clearance <= margin) for flat arrays of angles, chunks in parallel."""
    n = len(pa)
    dist = math.sqrt(dx * dx + dy * dy)
    th = math.atan2(dy, dx)
    nch = (n + _CHUNK - 1) // _CHUNK
    if nch <= 1:
        _collides_chunk(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, pa, pb, margin, out, np.int64(0), n)
        return
    for c in prange(nch):
        lo = c * _CHUNK
        hi = min(n, lo + _CHUNK)
        _collides_chunk(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, pa, pb, margin, out, lo, hi)


@njit(cache=True, parallel=True)
def clearance_grid(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, ga, gb, out):
    """Signed clearance on the grid ga x gb (out[i, j] at ga[i], gb[j]), rows in parallel."""
    dist = math.sqrt(dx * dx + dy * dy)
    th = math.atan2(dy, dx)
    for i in prange(len(ga)):
        ws, wi = _scratch(sec)
        for j in range(len(gb)):
            out[i, j] = _pair_pre(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, ga[i], gb[j], 0, 0.0, ws, wi)


# ---------------------------------------------------------------------------------------------
# Warm-start tables: where GJK should start, per offset, over a grid of the two tip angles.
#
# A table for one outline and one offset holds, at the nodes of a G x G grid over
# (alpha, beta) = ((th - psi_a) mod 2 pi, (th + pi - psi_b) mod 2 pi) (the two tips' angles from
# the line of centres, in the units of ``sup``'s samples), the sector pair that decided the
# clearance there and the unit direction GJK ended on (for an overlap: minus EPA's normal).  A pair
# starts GJK on that sector pair from the direction interpolated between the four nodes around
# it.  The table only chooses where GJK starts: every value comes from GJK's own bounds, and every
# other sector pair is still examined (pruned by the same support-sample, bounding-circle and
# support bounds as in :func:`_pair_pre`), so a wrong or stale table costs time, never accuracy.
# ---------------------------------------------------------------------------------------------

#: nodes per axis of a warm-start table (a power of two)
_WARM_GRID = 128
_WARM_NONE = -32768  # table code (int16): no warm start at this node
_WARM_OVERLAP = 1  # GJK start for a pair whose node overlaps (when the depth walk fails): 1 the bracketing warm start, 0 plain
_COARSE_SAMPLES = 512  # support samples per sector for the other sector pairs' bounds (12 kB for three sectors)
_WARM_BATCH_BUILD = 2 * _WARM_GRID * _WARM_GRID  # clearance_many builds its own table from this many pairs


#: most K edges a depth walk adds on each side of the deepest edge before it hands over to EPA
_CHAIN_MAX = 64
#: a depth walk's certificate polygon: K's supports at the deepest edge's normal turned by these (rad)
#: and by 2 pi / 3, either side; the chain of K's edges only has to reach the chord to the first
_FAR_TURN1 = 0.06
_CHAIN_SHORT = 8  # chain steps towards the far points alone before the nearer supports are added
_FAR_TURN2 = 0.4
_FAR_C1 = math.cos(_FAR_TURN1)
_FAR_S1 = math.sin(_FAR_TURN1)
_FAR_C2 = math.cos(_FAR_TURN2)
_FAR_S2 = math.sin(_FAR_TURN2)


@njit(cache=True)
def _knext(vx, vy, oi, ei, oj, ej, ia, ib, ca, sa, cb, sb):
    """The vertex of K = A_i - B_j after vertex ``a[ia] - b[ib]`` counter-clockwise: A's edge or -B's, whichever turns first."""
    na = ia + 1 if ia + 1 < ei else oi
    nb = ib + 1 if ib + 1 < ej else oj
    ux = vx[na] - vx[ia]
    uy = vy[na] - vy[ia]
    wx = vx[nb] - vx[ib]
    wy = vy[nb] - vy[ib]
    eax = ca * ux - sa * uy
    eay = sa * ux + ca * uy
    ebx = -(cb * wx - sb * wy)
    eby = -(sb * wx + cb * wy)
    if eax * eby - eay * ebx >= 0.0:
        return na, ib
    return ia, nb


@njit(cache=True)
def _kprev(vx, vy, oi, ei, oj, ej, ia, ib, ca, sa, cb, sb):
    """The vertex of K before vertex ``a[ia] - b[ib]`` counter-clockwise (see :func:`_knext`)."""
    pa = ia - 1 if ia > oi else ei - 1
    pb = ib - 1 if ib > oj else ej - 1
    ux = vx[ia] - vx[pa]
    uy = vy[ia] - vy[pa]
    wx = vx[ib] - vx[pb]
    wy = vy[ib] - vy[pb]
    eax = ca * ux - sa * uy
    eay = sa * ux + ca * uy
    ebx = -(cb * wx - sb * wy)
    eby = -(sb * wx + cb * wy)
    if eax * eby - eay * ebx > 0.0:
        return ia, pb
    return pa, ib


@njit(cache=True)
def _kpt(vx, vy, ia, ib, ca, sa, cb, sb, dx, dy):
    """The point ``a[ia] - b[ib]`` of K in world coordinates."""
    return ((ca * vx[ia] - sa * vy[ia]) - (dx + cb * vx[ib] - sb * vy[ib]),
            (sa * vx[ia] + ca * vy[ia]) - (dy + sb * vx[ib] + cb * vy[ib]))


@njit(cache=True)
def _line_dist(px, py, qx, qy):
    """Signed distance of the origin from the line through edge p -> q, positive when the origin is on its left."""
    ex = qx - px
    ey = qy - py
    ln = math.sqrt(ex * ex + ey * ey)
    if not ln > 0.0:
        return -np.inf
    return (ey * px - ex * py) / ln


@njit(cache=True)
def _chord(px, py, qx, qy):
    """:func:`_line_dist` of the chord p -> q of a certificate polygon; inf when p and q coincide (no edge)."""
    if px == qx and py == qy:
        return np.inf
    return _line_dist(px, py, qx, qy)


@njit(cache=True)
def _depth_walk(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, qx, qy):
    """Penetration depth of sector i of A and sector j of B by a walk on K's boundary, certified by an inner polygon.

    Arguments as for :func:`_walk`; ``(qx, qy)``: minus a unit normal near the deepest edge's.
    From the support of K along ``-q`` the walk follows K's boundary to the edge ``e`` whose line
    is nearest the origin (a local minimum), at distance ``h``.  The certificate is a polygon of
    points of K: the edges of K on either side of ``e`` (a chain, lengthened as needed, at most
    ``_CHAIN_MAX`` each side) closed through K's supports at the normal turned by +-_FAR_TURN1,
    +-_FAR_TURN2 and +-2 pi / 3 (a closed path of points of K that winds once around the origin).  When
    the origin lies left of every edge of that closed polygon, at least ``lb`` from each line,
    the disc of radius ``lb`` about the origin lies in the polygon's hull and so in K: the depth
    is at least ``lb``.  A support of K along e's normal bounds it from above.  Returns
    ``(ok, lb, nx, ny)``, ok when the two agree to ``_EPA_TOL``; (nx, ny): e's outward normal.
    """
    sa_ = _support(pq, bk, i, oi, ei, ci * -qx + si * -qy, ci * -qy - si * -qx)
    sb_ = _support(pq, bk, j, oj, ej, -(cj * -qx + sj * -qy), -(cj * -qy - sj * -qx))
    ta_, tb_ = _knext(vx, vy, oi, ei, oj, ej, sa_, sb_, ca, sa, cb, sb)
    spx, spy = _kpt(vx, vy, sa_, sb_, ca, sa, cb, sb, dx, dy)
    tpx, tpy = _kpt(vx, vy, ta_, tb_, ca, sa, cb, sb, dx, dy)
    h = _line_dist(spx, spy, tpx, tpy)
    way = 0
    done = False
    for _ in range(_WALK_MAX):
        if way >= 0:
            ua, ub = _knext(vx, vy, oi, ei, oj, ej, ta_, tb_, ca, sa, cb, sb)
            upx, upy = _kpt(vx, vy, ua, ub, ca, sa, cb, sb, dx, dy)
            hn = _line_dist(tpx, tpy, upx, upy)
            if hn < h:
                sa_ = ta_
                sb_ = tb_
                spx = tpx
                spy = tpy
                ta_ = ua
                tb_ = ub
                tpx = upx
                tpy = upy
                h = hn
                way = 1
                continue
            if way == 1:
                done = True
                break
        ra, rb = _kprev(vx, vy, oi, ei, oj, ej, sa_, sb_, ca, sa, cb, sb)
        rpx, rpy = _kpt(vx, vy, ra, rb, ca, sa, cb, sb, dx, dy)
        hp = _line_dist(rpx, rpy, spx, spy)
        if hp < h:
            ta_ = sa_
            tb_ = sb_
            tpx = spx
            tpy = spy
            sa_ = ra
            sb_ = rb
            spx = rpx
            spy = rpy
            h = hp
            way = -1
            continue
        done = True
        break
    if not done or not h > 0.0:
        return False, 0.0, 0.0, 0.0
    ex = tpx - spx
    ey = tpy - spy
    ln = math.sqrt(ex * ex + ey * ey)
    nx = ey / ln
    ny = -ex / ln
    # far points: K's supports (true supports, so points of K) at the normal turned by +-2 pi / 3; once the
    # chain is _CHAIN_SHORT long, more at the normal turned by +-_FAR_TURN2 and +-_FAR_TURN1, so that a
    # short chain reaches a chord that clears the deepest edge's line
    c3 = -0.5
    s3 = 0.8660254037844386
    w1x, w1y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                       c3 * nx - s3 * ny, s3 * nx + c3 * ny)
    w2x, w2y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                       c3 * nx + s3 * ny, -s3 * nx + c3 * ny)
    lb = min(h, _line_dist(w1x, w1y, w2x, w2y))
    # the chain: right end (ra, rb) from T forwards, left end (la, lb_) from S backwards
    ra = ta_
    rb = tb_
    rpx = tpx
    rpy = tpy
    la = sa_
    lb_ = sb_
    lpx = spx
    lpy = spy
    ok = False
    okr = False
    okl = False
    for it in range(2 * _CHAIN_MAX + 1):
        if it == _CHAIN_SHORT:
            # a long chain: on each side still short of its chord, chords from the far point to supports
            # nearer the deepest edge, which the chain then only has to reach
            if not okr:
                m1x, m1y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                                   _FAR_C2 * nx - _FAR_S2 * ny, _FAR_S2 * nx + _FAR_C2 * ny)
                f1x, f1y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                                   _FAR_C1 * nx - _FAR_S1 * ny, _FAR_S1 * nx + _FAR_C1 * ny)
                lb = min(lb, _chord(m1x, m1y, w1x, w1y), _chord(f1x, f1y, m1x, m1y))
                w1x = f1x
                w1y = f1y
            if not okl:
                m2x, m2y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                                   _FAR_C2 * nx + _FAR_S2 * ny, -_FAR_S2 * nx + _FAR_C2 * ny)
                f2x, f2y = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                                   _FAR_C1 * nx + _FAR_S1 * ny, -_FAR_S1 * nx + _FAR_C1 * ny)
                lb = min(lb, _chord(w2x, w2y, m2x, m2y), _chord(m2x, m2y, f2x, f2y))
                w2x = f2x
                w2y = f2y
            if lb < h - _EPA_TOL:
                return False, 0.0, nx, ny  # the far chords alone come closer than the depth
        dr = _chord(rpx, rpy, w1x, w1y)
        dl = _chord(w2x, w2y, lpx, lpy)
        okr = dr >= h
        okl = dl >= h
        if okr and okl:
            lb = min(lb, dr, dl)
            ok = True
            break
        if not okr:
            na, nb = _knext(vx, vy, oi, ei, oj, ej, ra, rb, ca, sa, cb, sb)
            npx, npy = _kpt(vx, vy, na, nb, ca, sa, cb, sb, dx, dy)
            lb = min(lb, _line_dist(rpx, rpy, npx, npy))
            ra = na
            rb = nb
            rpx = npx
            rpy = npy
        if not okl:
            na, nb = _kprev(vx, vy, oi, ei, oj, ej, la, lb_, ca, sa, cb, sb)
            npx, npy = _kpt(vx, vy, na, nb, ca, sa, cb, sb, dx, dy)
            lb = min(lb, _line_dist(npx, npy, lpx, lpy))
            la = na
            lb_ = nb
            lpx = npx
            lpy = npy
    if not ok or not lb > 0.0:
        return False, 0.0, nx, ny
    # upper bound: the support of K along n, max over A of n . a minus min over B of n . b
    ma = _descend(vx, vy, oi, ei, -(ca * nx + sa * ny), -(ca * ny - sa * nx), sa_)
    mb = _descend(vx, vy, oj, ej, cb * nx + sb * ny, cb * ny - sb * nx, sb_)
    if ma >= 0 and mb >= 0:
        wx, wy = _kpt(vx, vy, ma, mb, ca, sa, cb, sb, dx, dy)
    else:
        wx, wy = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, nx, ny)
    ub = nx * wx + ny * wy
    if ub - lb <= _EPA_TOL:
        return True, lb, nx, ny
    return False, lb, nx, ny


@njit(cache=True)
def _coarse_dir(t, nt):
    """Direction of coarse sample ``t`` of ``nt``: the vector of pseudo-angle ``4 t / nt`` with ``|x| + |y| = 1``.

    Not a unit vector; its coordinates are exact (``nt`` a power of two), and two neighbouring
    samples' cross product is exactly ``4 / nt``.
    """
    p = 4.0 * t / nt
    q = int(p)
    r = p - q
    if q == 0:
        return 1.0 - r, r
    if q == 1:
        return -r, 1.0 - r
    if q == 2:
        return r - 1.0, -r
    return r, r - 1.0


@njit(cache=True)
def _coarse_cell(x, y, nt):
    """The coarse samples either side of direction ``(x, y)``: ``(t0, t1, w0, w1)`` with ``(x, y) = w0 u_t0 + w1 u_t1``.

    ``u_t`` from :func:`_coarse_dir`; ``w0, w1 >= 0`` (clamped: rounding may leave either a few ulp
    below zero).  A support function is sublinear, so ``h(x, y) <= w0 h(u_t0) + w1 h(u_t1)``.
    """
    s = nt * 0.25
    t0 = int(pseudo_angle(x, y) * s)
    if t0 >= nt:
        t0 = nt - 1
    t1 = t0 + 1 if t0 + 1 < nt else 0
    u0x, u0y = _coarse_dir(t0, nt)
    u1x, u1y = _coarse_dir(t1, nt)
    w0 = (x * u1y - y * u1x) * s
    w1 = (u0x * y - u0y * x) * s
    return t0, t1, max(w0, 0.0), max(w1, 0.0)


@njit(cache=True)
def coarse_support(vx, vy, sec, out):
    """Upper bounds on each sector polygon's support function at the ``T = out.shape[1]`` directions of :func:`_coarse_dir`.

    ``out[s, t] >= max over the vertices v of sector s of u_t . v`` (tip frame), with an allowance
    for rounding (``1e-12 R_s``, ``R_s`` the sector's largest vertex radius) that also covers the
    rounding of the interpolation :func:`_coarse_cell` allows: for a unit direction between two
    samples the two weighted samples bound the support from above (a support function is
    sublinear).  ``T`` a power of two; 12 kB for three sectors at 512 samples, so it stays in cache.
    """
    nt = out.shape[1]
    for s in range(len(sec) - 1):
        rs = 0.0
        for m in range(sec[s], sec[s + 1]):
            rs = max(rs, math.sqrt(vx[m] * vx[m] + vy[m] * vy[m]))
        slack = rs * 1e-12 + 1e-15
        for t in range(nt):
            c, sn = _coarse_dir(t, nt)
            h = -np.inf
            for m in range(sec[s], sec[s + 1]):
                h = max(h, c * vx[m] + sn * vy[m])
            out[s, t] = h + slack


@njit(cache=True)
def _node_info(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, phi_a, phi_b, ws, wi):
    """The deciding sector pair and GJK's final unit direction at one pair of angles (for a table node).

    Apart: the pair :func:`_pair_pre` ends on and its closest-point direction.  Overlapping: the
    deepest overlapping sector pair and minus its EPA normal.  Returns ``(code, ux, uy)``: code
    ``k >= 0`` for sector pair k apart, ``-1 - k`` for sector pair k overlapping, ``_WARM_NONE``
    when nothing was found.
    """
    nws = len(ws)
    ws[nws - 3] = -1.0
    v = _pair_pre(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th, phi_a, phi_b, 0, 0.0, ws, wi)
    if v > 0.0:
        k = int(ws[nws - 3])
        ux = ws[nws - 2]
        uy = ws[nws - 1]
    else:
        ns = len(sec) - 1
        psi_a = phi_a - 0.5 * math.pi
        psi_b = phi_b - 0.5 * math.pi
        ca = math.cos(psi_a)
        sa = math.sin(psi_a)
        cb = math.cos(psi_b)
        sb = math.sin(psi_b)
        eb = ws[ns * ns : ns * ns + 5 * _EPA_CAP]
        k = -1
        ux = 0.0
        uy = 0.0
        deep = -1.0
        for kk in range(ns * ns):
            i = kk // ns
            j = kk - i * ns
            ci = ca * sc[i, 0] - sa * sc[i, 1]
            si = sa * sc[i, 0] + ca * sc[i, 1]
            cj = cb * sc[j, 0] - sb * sc[j, 1]
            sj = sb * sc[j, 0] + cb * sc[j, 1]
            st, val, gx, gy = _gjk(vx, vy, pq, bk, i, sec[i], sec[i + 1], ci, si, j, sec[j], sec[j + 1], cj, sj,
                                   ca, sa, cb, sb, dx, dy, -dx, -dy, 0, 0.0, np.inf, eb)
            if st == _OVERLAP and val > deep:
                deep = val
                k = kk
                ux = gx
                uy = gy
    n = math.sqrt(ux * ux + uy * uy)
    if k < 0 or not n > 0.0:
        return _WARM_NONE, 0.0, 0.0
    if v <= 0.0:
        k = -1 - k  # overlapping at the node
    return k, ux / n, uy / n


#: most boundary steps a walk takes before it hands over to GJK
_WALK_MAX = 12


#: most steps of :func:`_descend` before it gives up (and a table look-up takes over)
_DESCENT_MAX = 4


@njit(cache=True)
def _descend(vx, vy, o, e, mx, my, m):
    """Vertex of sector polygon [o, e) minimising ``(mx, my) . v`` (tip frame), by descent from vertex m; -1 if not reached.

    The polygon is convex, so ``(mx, my) . v`` is unimodal around its vertex cycle and a vertex
    no greater than both its neighbours is a global minimum.  At most ``_DESCENT_MAX`` steps.
    """
    f = mx * vx[m] + my * vy[m]
    for _ in range(_DESCENT_MAX):
        p = m - 1 if m > o else e - 1
        q = m + 1 if m + 1 < e else o
        fp = mx * vx[p] + my * vy[p]
        fq = mx * vx[q] + my * vy[q]
        if fp >= f and fq >= f:
            return m
        if fp < fq:
            m = p
            f = fp
        else:
            m = q
            f = fq
    return -1


@njit(cache=True)
def _walk(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, qx, qy, cutoff):
    """Distance of sector i of A and sector j of B by a walk on the boundary of K = A_i - B_j, certified by one support.

    Arguments as for :func:`_supp_k`; ``(qx, qy)``: a unit direction near the answer's (from the
    origin towards K).  The support of K along ``-q`` gives a vertex ``P = a - b`` and its two
    polygon indices; the walk then follows K's boundary (the edges of A and of -B merged by angle,
    read straight from the vertex tables) towards the origin's foot point ``c``, at most
    ``_WALK_MAX`` steps.  The answer is certified as GJK's is: ``|c|`` is an upper bound (c lies
    on a segment between two points of K) and a true support of K along ``-c / |c|`` a lower bound.
    Returns ``(ok, lb, cx, cy)``: ``ok`` when the two agree to ``_GJK_TOL`` (the distance is ``lb``) or
    ``lb >= cutoff`` (``lb > 0``); otherwise ``lb`` is still a valid lower bound and ``c`` a good start for GJK.
    """
    ax_ = ci * -qx + si * -qy
    ay_ = ci * -qy - si * -qx
    ia = _support(pq, bk, i, oi, ei, ax_, ay_)
    bx_ = cj * -qx + sj * -qy
    by_ = cj * -qy - sj * -qx
    ib = _support(pq, bk, j, oj, ej, -bx_, -by_)
    # P = a[ia] - b[ib] in world coordinates
    pax = ca * vx[ia] - sa * vy[ia]
    pay = sa * vx[ia] + ca * vy[ia]
    pbx = dx + cb * vx[ib] - sb * vy[ib]
    pby = dy + sb * vx[ib] + cb * vy[ib]
    px = pax - pbx
    py = pay - pby
    lb = qx * px + qy * py
    if lb < 0.0:
        lb = 0.0
    if lb >= cutoff and lb > 0.0:
        return True, lb, qx, qy
    cx = px
    cy = py
    way = 0  # 1: walking counter-clockwise, -1: clockwise
    for _ in range(_WALK_MAX):
        if way >= 0:
            # outgoing edge of K at (ia, ib): A's edge ia -> ia+1 or -B's edge ib -> ib+1, whichever turns first
            na = ia + 1 if ia + 1 < ei else oi
            nb = ib + 1 if ib + 1 < ej else oj
            qax = ca * vx[na] - sa * vy[na]
            qay = sa * vx[na] + ca * vy[na]
            qbx = dx + cb * vx[nb] - sb * vy[nb]
            qby = dy + sb * vx[nb] + cb * vy[nb]
            eax = qax - pax
            eay = qay - pay
            ebx = pbx - qbx
            eby = pby - qby
            if eax * eby - eay * ebx >= 0.0:
                ex = eax
                ey = eay
                step_a = True
            else:
                ex = ebx
                ey = eby
                step_a = False
            ee = ex * ex + ey * ey
            t = -(px * ex + py * ey) / ee if ee > 0.0 else 0.0
            if t > 0.0:
                if t < 1.0:
                    cx = px + t * ex
                    cy = py + t * ey
                    break
                way = 1
                if step_a:
                    ia = na
                    pax = qax
                    pay = qay
                else:
                    ib = nb
                    pbx = qbx
                    pby = qby
                px = pax - pbx
                py = pay - pby
                cx = px
                cy = py
                continue
            if way == 1:
                break  # the foot point is the vertex P
        # incoming edge of K at (ia, ib): A's edge ia-1 -> ia or -B's edge ib-1 -> ib, whichever turns last
        na = ia - 1 if ia > oi else ei - 1
        nb = ib - 1 if ib > oj else ej - 1
        qax = ca * vx[na] - sa * vy[na]
        qay = sa * vx[na] + ca * vy[na]
        qbx = dx + cb * vx[nb] - sb * vy[nb]
        qby = dy + sb * vx[nb] + cb * vy[nb]
        eax = pax - qax
        eay = pay - qay
        ebx = qbx - pbx
        eby = qby - pby
        if eax * eby - eay * ebx > 0.0:
            ex = ebx
            ey = eby
            step_a = False
        else:
            ex = eax
            ey = eay
            step_a = True
        ee = ex * ex + ey * ey
        t = (px * ex + py * ey) / ee if ee > 0.0 else 0.0
        if t > 0.0:
            if t < 1.0:
                cx = px - t * ex
                cy = py - t * ey
                break
            way = -1
            if step_a:
                ia = na
                pax = qax
                pay = qay
            else:
                ib = nb
                pbx = qbx
                pby = qby
            px = pax - pbx
            py = pay - pby
            cx = px
            cy = py
            continue
        break  # neither edge leads closer: the foot point is the vertex P
    ub = math.sqrt(cx * cx + cy * cy)
    if not ub > 0.0:
        return False, lb, qx, qy
    nx = cx / ub
    ny = cy / ub
    # the certificate: min over K of n . k, i.e. min over A of n . a minus max over B of n . b; on a
    # convex polygon a vertex no worse than both neighbours is a global optimum, so a short descent
    # from the walk's vertices finds them (next to where the walk already is); else a table look-up
    ma = _descend(vx, vy, oi, ei, ca * nx + sa * ny, ca * ny - sa * nx, ia)
    mb = _descend(vx, vy, oj, ej, -(cb * nx + sb * ny), -(cb * ny - sb * nx), ib)
    if ma >= 0 and mb >= 0:
        wx = (ca * vx[ma] - sa * vy[ma]) - (dx + cb * vx[mb] - sb * vy[mb])
        wy = (sa * vx[ma] + ca * vy[ma]) - (dy + sb * vx[mb] + cb * vy[mb])
    else:
        wx, wy = _supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, -nx, -ny)
    sep = nx * wx + ny * wy
    if sep > lb:
        lb = sep
    if lb > 0.0 and (lb >= cutoff or ub - lb <= _GJK_TOL):
        return True, lb, cx, cy
    return False, lb, cx, cy


@njit(cache=True, parallel=True)
def warm_table(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, g, wk, wu):
    """Fill a warm-start table of ``g x g`` nodes: ``wk[a * g + b]`` the sector pair, ``wu[a * g + b]`` the direction.

    Node ``(a, b)`` is at alpha = 2 pi a / g, beta = 2 pi b / g (see the section comment); rows run
    in parallel, each node from its own computation, so the table does not depend on the threads.
    """
    dist = math.sqrt(dx * dx + dy * dy)
    th = math.atan2(dy, dx)
    for a in prange(g):
        ws, wi = _scratch(sec)
        psi_a = th - _TWO_PI * a / g
        for b in range(g):
            psi_b = th + math.pi - _TWO_PI * b / g
            k, ux, uy = _node_info(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, dist, th,
                                   psi_a + 0.5 * math.pi, psi_b + 0.5 * math.pi, ws, wi)
            wk[a * g + b] = k
            wu[a * g + b, 0] = ux
            wu[a * g + b, 1] = uy


@njit(cache=True)
def _pair_warm(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, dist, th, phi_a, phi_b, g, wk, wu, ws):
    """Signed clearance of one pair, GJK started from a warm-start table (see the section comment).

    The table's sector pair is run first, from the direction interpolated at the pair's angles;
    then every other sector pair is skipped when its support-sample gap along the line of centres
    or its bounding-circle gap already rules it out, else run through GJK from the best pair's
    direction (whose first support is a bound along it).  ``ws``: scratch from :func:`_scratch`;
    ``supc``: the coarse support samples of :func:`coarse_support`.
    """
    psi_a = phi_a - 0.5 * math.pi
    psi_b = phi_b - 0.5 * math.pi
    ns = len(sec) - 1
    xa = (th - psi_a) % _TWO_PI
    xb = (th + math.pi - psi_b) % _TWO_PI
    ca = math.cos(psi_a)
    sa = math.sin(psi_a)
    cb = math.cos(psi_b)
    sb = math.sin(psi_b)
    eb = ws[ns * ns : ns * ns + 5 * _EPA_CAP]
    # the table: the four nodes around (xa, xb), the nearest one's sector pair
    gs = g / _TWO_PI
    fa = xa * gs
    fb = xb * gs
    ia = int(fa)
    ib = int(fb)
    if ia >= g:
        ia = g - 1
    if ib >= g:
        ib = g - 1
    ra = fa - ia
    rb = fb - ib
    ia1 = ia + 1 if ia + 1 < g else 0
    ib1 = ib + 1 if ib + 1 < g else 0
    n00 = ia * g + ib
    n10 = ia1 * g + ib
    n01 = ia * g + ib1
    n11 = ia1 * g + ib1
    nn = (ia1 if ra >= 0.5 else ia) * g + (ib1 if rb >= 0.5 else ib)
    k0 = np.int64(wk[nn])  # int64 from here on: one compiled form of the callees, whatever the table dtype
    best = np.inf
    depth = 0.0
    overlap = False
    hk = -1
    hx = 0.0
    hy = 0.0
    if k0 != _WARM_NONE:
        ux0 = wu[nn, 0]
        uy0 = wu[nn, 1]
        w = (1.0 - ra) * (1.0 - rb)
        if wk[n00] == k0:
            v0x = w * wu[n00, 0]
            v0y = w * wu[n00, 1]
        else:
            v0x = w * ux0
            v0y = w * uy0
        w = ra * (1.0 - rb)
        if wk[n10] == k0:
            v0x += w * wu[n10, 0]
            v0y += w * wu[n10, 1]
        else:
            v0x += w * ux0
            v0y += w * uy0
        w = (1.0 - ra) * rb
        if wk[n01] == k0:
            v0x += w * wu[n01, 0]
            v0y += w * wu[n01, 1]
        else:
            v0x += w * ux0
            v0y += w * uy0
        w = ra * rb
        if wk[n11] == k0:
            v0x += w * wu[n11, 0]
            v0y += w * wu[n11, 1]
        else:
            v0x += w * ux0
            v0y += w * uy0
        kk = k0 if k0 >= 0 else -1 - k0
        i = kk // ns
        j = kk - i * ns
        ci = ca * sc[i, 0] - sa * sc[i, 1]
        si = sa * sc[i, 0] + ca * sc[i, 1]
        cj = cb * sc[j, 0] - sb * sc[j, 1]
        sj = sb * sc[j, 0] + cb * sc[j, 1]
        nv = math.sqrt(v0x * v0x + v0y * v0y)
        ok = False
        dok = False
        val = 0.0
        dep = 0.0
        gx = v0x
        gy = v0y
        if nv > 0.0:
            # the walk when the node is apart, the depth walk when it overlaps; near contact a pair can
            # lie on the other side of contact from its node, so when the first fails without proving
            # the pair apart the other one follows (each certifies its own answer)
            for attempt in range(2):
                if (k0 >= 0) == (attempt == 0):
                    ok, val, gx, gy = _walk(vx, vy, pq, bk, i, sec[i], sec[i + 1], ci, si, j, sec[j], sec[j + 1],
                                            cj, sj, ca, sa, cb, sb, dx, dy, v0x / nv, v0y / nv, np.inf)
                    if ok or val > 0.0:
                        break
                else:
                    dok, dep, nx_, ny_ = _depth_walk(vx, vy, pq, bk, i, sec[i], sec[i + 1], ci, si, j, sec[j],
                                                     sec[j + 1], cj, sj, ca, sa, cb, sb, dx, dy, v0x / nv, v0y / nv)
                    if dok:
                        break
        if ok:
            st = _APART
        elif dok:
            st = _OVERLAP
            val = dep
        else:
            if not val > 0.0:  # not proven apart by a walk: GJK from the table's direction
                gx = v0x
                gy = v0y
            st, val, gx, gy = _gjk(vx, vy, pq, bk, i, sec[i], sec[i + 1], ci, si, j, sec[j], sec[j + 1], cj, sj,
                                   ca, sa, cb, sb, dx, dy, gx, gy, 0, 0.0, np.inf, eb, _WARM_OVERLAP if k0 < 0 else 1)
        if st == _OVERLAP:
            overlap = True
            depth = val
        else:
            best = val
            hk = kk
            hx = gx
            hy = gy
    k0 = -1 if k0 == _WARM_NONE else (k0 if k0 >= 0 else -1 - k0)
    # bounds for the other sector pairs along one unit direction u (the best pair's, else the line of
    # centres): min over K_k of u . k >= -u . d - h_Ai(-u) - h_Bj(u), with the support functions h
    # from the coarse samples (upper bounds)
    if hk >= 0:
        un = math.sqrt(hx * hx + hy * hy)
        ux = hx / un
        uy = hy / un
    else:
        ux = -dx / dist
        uy = -dy / dist
    # -u in A's tip frame, u in B's, each between two coarse samples
    nt = supc.shape[1]
    ta, ta1, wa0, wa1 = _coarse_cell(-(ca * ux + sa * uy), -(ca * uy - sa * ux), nt)
    tb, tb1, wb0, wb1 = _coarse_cell(cb * ux + sb * uy, cb * uy - sb * ux, nt)
    base = -(ux * dx + uy * dy)
    for k in range(ns * ns):
        if k == k0:
            continue
        i = k // ns
        j = k - i * ns
        lb = base - (wa0 * supc[i, ta] + wa1 * supc[i, ta1]) - (wb0 * supc[j, tb] + wb1 * supc[j, tb1])
        if overlap:
            if lb >= 0.0:
                continue
        elif lb >= best:
            continue
        ddx = (dx + cb * bc[j, 0] - sb * bc[j, 1]) - (ca * bc[i, 0] - sa * bc[i, 1])
        ddy = (dy + sb * bc[j, 0] + cb * bc[j, 1]) - (sa * bc[i, 0] + ca * bc[i, 1])
        lc = math.sqrt(ddx * ddx + ddy * ddy) - bc[i, 2] - bc[j, 2]
        if overlap:
            if lc >= 0.0:
                continue
        elif lc >= best:
            continue
        cut = 0.0 if overlap else best
        if hk >= 0:
            v0x = hx
            v0y = hy
        else:
            v0x = -dx
            v0y = -dy
        ci = ca * sc[i, 0] - sa * sc[i, 1]
        si = sa * sc[i, 0] + ca * sc[i, 1]
        cj = cb * sc[j, 0] - sb * sc[j, 1]
        sj = sb * sc[j, 0] + cb * sc[j, 1]
        st, val, gx, gy = _gjk(vx, vy, pq, bk, i, sec[i], sec[i + 1], ci, si, j, sec[j], sec[j + 1], cj, sj,
                               ca, sa, cb, sb, dx, dy, v0x, v0y, 0, 0.0, cut, eb, 0)
        if st == _OVERLAP:
            overlap = True
            if val > depth:
                depth = val
        elif val < best:
            best = val
            hk = k
            hx = gx
            hy = gy
    if overlap:
        return -depth
    return best


@njit(cache=True)
def _clearance_warm_chunk(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, dist, th, g, wk, wu, pa, pb, out, lo, hi):
    ws, wi = _scratch(sec)
    for k in range(lo, hi):
        a = pa[k]
        b = pb[k]
        if math.isfinite(a) and math.isfinite(b):
            out[k] = _pair_warm(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, dist, th, a, b, g, wk, wu, ws)
        else:
            out[k] = np.nan


@njit(cache=True, parallel=True)
def clearance_many_warm(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, wk, wu, pa, pb, out):
    """:func:`clearance_many` with GJK started from the warm-start table ``wk``, ``wu`` of this offset.

    ``supc``: the outline's coarse support samples (:func:`coarse_support`) in place of ``sup``.

    Each pair's start depends only on its angles and the table, so the results are bit-identical
    whatever the number of threads and wherever the pair sits in the batch.
    """
    n = len(pa)
    g = int(math.sqrt(len(wk)) + 0.5)
    dist = math.sqrt(dx * dx + dy * dy)
    th = math.atan2(dy, dx)
    nch = (n + _CHUNK - 1) // _CHUNK
    if nch <= 1:
        _clearance_warm_chunk(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, dist, th, g, wk, wu, pa, pb, out, np.int64(0), n)
        return
    for c in prange(nch):
        lo = c * _CHUNK
        hi = min(n, lo + _CHUNK)
        _clearance_warm_chunk(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, dist, th, g, wk, wu, pa, pb, out, lo, hi)
