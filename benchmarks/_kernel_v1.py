"""The clearance kernel as it was before issue 26, frozen: the agreement check's point of comparison.

Only ``benchmarks/check_kernel_agreement.py`` imports it; it takes the same
outline tables as :mod:`modboat_verify.kernel._kernels`.  Do not edit.

Original docstring: numba kernels for the signed clearance of two docked boats.

Plain loops over float64 arrays; no validation, no Python objects.  Callers
are the wrappers in :mod:`modboat_verify.kernel.clearance`; users never call these.

Geometry: boat A's centre is at the origin, boat B's at ``(dx, dy)``; a boat
with motor angle ``phi`` has its tail tip along ``psi = phi - pi/2``.  Each
outline is a union of convex sector polygons (see :mod:`modboat_verify.kernel.outline`).
For every pair of sectors whose bounding circles are close enough, GJK on the
Minkowski difference gives their distance (with a lower and an upper bound
that agree to ``_GJK_TOL``); overlapping pairs go to EPA for the penetration
depth.  The clearance is the least sector-pair distance when every pair is
apart, and minus the largest sector-pair penetration depth otherwise.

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
_EPA_TOL = 1e-11  # m
_EPA_MAXIT = 80
_EPA_CAP = 96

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
def _support(pq, bk, s, n0c, n0s, o, e, ux, uy):
    """Index of the vertex of sector polygon ``s`` ([o, e)) farthest along tip-frame direction (ux, uy).

    ``pq[i]`` is the pseudo-angle of edge i's outward normal relative to the
    sector's first normal (cosine, sine ``n0c``, ``n0s``); it is non-decreasing.
    The answer follows the last edge with ``pq[i] <= t``; the bucket table
    ``bk`` gives a start at or before it, and a short forward scan finishes.
    """
    t = pseudo_angle(n0c * ux + n0s * uy, n0c * uy - n0s * ux)
    nb = bk.shape[1]
    b = int(t * (nb / 4.0))
    if b >= nb:
        b = nb - 1
    i = bk[s, b]
    while i + 1 < e and pq[i + 1] <= t:
        i += 1
    i += 1
    return o if i >= e else i


@njit(cache=True)
def _supp_k(vx, vy, pq, bk, sc, sec, i, j, pose, ux, uy, out):
    """Support point of K = A_i - B_j in world direction (ux, uy), written to out[0:2].

    ``pose`` = (ax, ay, cos psi_a, sin psi_a, bx, by, cos psi_b, sin psi_b).
    """
    ca = pose[2]
    sa = pose[3]
    cb = pose[6]
    sb = pose[7]
    ia = _support(pq, bk, i, sc[i, 0], sc[i, 1], sec[i], sec[i + 1], ca * ux + sa * uy, ca * uy - sa * ux)
    ib = _support(pq, bk, j, sc[j, 0], sc[j, 1], sec[j], sec[j + 1], -(cb * ux + sb * uy), -(cb * uy - sb * ux))
    out[0] = (pose[0] + ca * vx[ia] - sa * vy[ia]) - (pose[4] + cb * vx[ib] - sb * vy[ib])
    out[1] = (pose[1] + sa * vx[ia] + ca * vy[ia]) - (pose[5] + sb * vx[ib] + cb * vy[ib])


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
def _epa(vx, vy, pq, bk, sc, sec, i, j, pose, tri, w):
    """Penetration depth of two overlapping convex polygons.

    Starts from the GJK triangle ``tri`` when ``tri[6] > 0`` (it contains the
    origin), else from the supports of K in eight directions; edges the origin
    lies outside of are expanded like any other, so either start converges.
    """
    px = np.empty(_EPA_CAP)
    py = np.empty(_EPA_CAP)
    if tri[6] > 0.0:
        cross = (tri[2] - tri[0]) * (tri[5] - tri[1]) - (tri[3] - tri[1]) * (tri[4] - tri[0])
        for k in range(3):
            m = k if cross >= 0 else 2 - k  # counter-clockwise
            px[k] = tri[2 * m]
            py[k] = tri[2 * m + 1]
        n = 3
    else:
        for k in range(8):
            a = k * (math.pi / 4.0)
            _supp_k(vx, vy, pq, bk, sc, sec, i, j, pose, math.cos(a), math.sin(a), w)
            px[k] = w[0]
            py[k] = w[1]
        n = 8
    # per edge k (px[k] -> px[k+1]): outward unit normal and its distance from the origin
    enx = np.empty(_EPA_CAP)
    eny = np.empty(_EPA_CAP)
    ed = np.empty(_EPA_CAP)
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
            return 0.0
        best = bd
        _supp_k(vx, vy, pq, bk, sc, sec, i, j, pose, enx[bi], eny[bi], w)
        dw = enx[bi] * w[0] + eny[bi] * w[1]
        if dw - bd <= _EPA_TOL or n >= _EPA_CAP:
            return max(bd, 0.0)
        for k in range(n, bi + 1, -1):
            px[k] = px[k - 1]
            py[k] = py[k - 1]
            enx[k] = enx[k - 1]
            eny[k] = eny[k - 1]
            ed[k] = ed[k - 1]
        px[bi + 1] = w[0]
        py[bi + 1] = w[1]
        n += 1
        _epa_edge(px, py, n, bi, enx, eny, ed)
        _epa_edge(px, py, n, bi + 1, enx, eny, ed)
    return max(best, 0.0)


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
def _gjk(vx, vy, pq, bk, sc, sec, i, j, pose, v0x, v0y, mode, margin, cutoff, ws):
    """Distance or penetration of sector i of A and sector j of B.

    mode 0: full answer; ws[0] = distance (APART) or depth (OVERLAP).  Stops
    early, with ws[0] >= cutoff, once the distance is proven >= cutoff.
    mode 1: decide against ``margin`` only (CLEAR or HIT), stopping early.
    ``ws`` is scratch space of at least 12 floats.  Returns the status.
    """
    w = ws[1:5]
    tri = ws[5:12]
    tri[6] = 0.0
    _supp_k(vx, vy, pq, bk, sc, sec, i, j, pose, -v0x, -v0y, w)
    s0x = w[0]
    s0y = w[1]
    s1x = 0.0
    s1y = 0.0
    ns = 1
    vx_ = s0x
    vy_ = s0y
    lb = 0.0
    for _ in range(_GJK_MAXIT):
        vv = vx_ * vx_ + vy_ * vy_
        if vv <= 1e-30:
            break  # touching: the origin is on the simplex
        _supp_k(vx, vy, pq, bk, sc, sec, i, j, pose, -vx_, -vy_, w)
        vn = math.sqrt(vv)
        sep = (vx_ * w[0] + vy_ * w[1]) / vn  # every point of K is at least this far along v/|v|
        if sep > lb:
            lb = sep
        if mode == 1:
            if lb > margin:
                return _CLEAR
            if vn <= margin:
                return _HIT
        elif (lb >= cutoff and lb > 0.0) or vn - lb <= _GJK_TOL:
            ws[0] = lb
            ws[5] = vx_
            ws[6] = vy_
            return _APART
        wx = w[0]
        wy = w[1]
        if ns == 1:
            cx, cy, t = _closest_on_segment(s0x, s0y, wx, wy)
            if t <= 0.0:
                break  # the new point does not help: converged up to rounding
            if t >= 1.0:
                s0x = wx
                s0y = wy
            else:
                s1x = wx
                s1y = wy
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
                    return _HIT
                tri[0] = s0x
                tri[1] = s0y
                tri[2] = s1x
                tri[3] = s1y
                tri[4] = wx
                tri[5] = wy
                tri[6] = 1.0
                ws[0] = _epa(vx, vy, pq, bk, sc, sec, i, j, pose, tri, w)
                return _OVERLAP
            ax1, ay1, ta = _closest_on_segment(s0x, s0y, wx, wy)
            bx1, by1, tb = _closest_on_segment(s1x, s1y, wx, wy)
            na_ = ax1 * ax1 + ay1 * ay1
            nb_ = bx1 * bx1 + by1 * by1
            if na_ <= nb_:
                newv = na_
                vx_ = ax1
                vy_ = ay1
                if ta >= 1.0:
                    s0x = wx
                    s0y = wy
                    ns = 1
                elif ta <= 0.0:
                    ns = 1
                else:
                    s1x = wx
                    s1y = wy
            else:
                newv = nb_
                vx_ = bx1
                vy_ = by1
                if tb >= 1.0:
                    s0x = wx
                    s0y = wy
                    ns = 1
                elif tb <= 0.0:
                    s0x = s1x
                    s0y = s1y
                    ns = 1
                else:
                    s0x = s1x
                    s0y = s1y
                    s1x = wx
                    s1y = wy
            if newv >= vv:
                break  # no progress: converged up to rounding
    # converged by stalling, touching, or out of iterations
    if mode == 1:
        return _HIT if lb <= margin else _CLEAR
    if lb > 0.0:
        ws[0] = lb
        ws[5] = vx_
        ws[6] = vy_
        return _APART
    ws[0] = _epa(vx, vy, pq, bk, sc, sec, i, j, pose, tri, w)
    return _OVERLAP


@njit(cache=True)
def _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, phi_a, phi_b, mode, margin, ws, wi):
    """Signed clearance (mode 0) or collision decision (mode 1: 1.0 hit, 0.0 clear) of one pair.

    Sector pairs are examined in order of a lower bound on their distance:
    the better of the bounding-circle gap and the gap along the line of
    centres from the sampled support functions ``sup`` (upper bounds).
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
    dist = math.sqrt(dx * dx + dy * dy)
    th = math.atan2(dy, dx)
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
    pose = ws[12:20]  # after _gjk's scratch ws[0:12]
    pose[0] = 0.0
    pose[1] = 0.0
    pose[2] = math.cos(psi_a)
    pose[3] = math.sin(psi_a)
    pose[4] = dx
    pose[5] = dy
    pose[6] = math.cos(psi_b)
    pose[7] = math.sin(psi_b)
    ca = pose[2]
    sa = pose[3]
    cb = pose[6]
    sb = pose[7]
    npair = ns * ns
    lbs = ws[20 : 20 + npair]
    wcx = ws[20 + npair : 20 + npair + 2 * ns]
    wcy = ws[20 + npair + 2 * ns : 20 + npair + 4 * ns]
    idx = wi[:npair]
    for s in range(ns):
        wcx[s] = ca * bc[s, 0] - sa * bc[s, 1]
        wcy[s] = sa * bc[s, 0] + ca * bc[s, 1]
        wcx[ns + s] = dx + cb * bc[s, 0] - sb * bc[s, 1]
        wcy[ns + s] = dy + sb * bc[s, 0] + cb * bc[s, 1]
    for i in range(ns):
        for j in range(ns):
            k = i * ns + j
            ddx = wcx[ns + j] - wcx[i]
            ddy = wcy[ns + j] - wcy[i]
            lc = math.sqrt(ddx * ddx + ddy * ddy) - bc[i, 2] - bc[j, 2]
            ls = dist - sup[i, ta] - sup[j, tb]
            lbs[k] = lc if lc > ls else ls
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
    nws = len(ws)
    hk = -1
    hx = 0.0
    hy = 0.0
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
        cut = 0.0 if overlap else best
        # GJK's first search direction: along the line of centres (A - B), where the closest
        # points of far pairs lie; a warm start from the previous pair of a batch overrides it
        v0x = -dx
        v0y = -dy
        if ws[nws - 3] == k:
            v0x = ws[nws - 2]
            v0y = ws[nws - 1]
        st = _gjk(vx, vy, pq, bk, sc, sec, i, j, pose, v0x, v0y, mode, margin, cut, ws)
        if mode == 1:
            if st == _HIT:
                return 1.0
            continue
        if st == _OVERLAP:
            overlap = True
            if ws[0] > depth:
                depth = ws[0]
        elif ws[0] < best:
            best = ws[0]
            hk = k
            hx = ws[5]
            hy = ws[6]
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
    ns = len(sec) - 1
    ws = np.zeros(20 + ns * ns + 4 * ns + 8 + 3)
    ws[len(ws) - 3] = -1.0  # no warm start yet
    return ws, np.empty(ns * ns, dtype=np.int64)


@njit(cache=True)
def clearance_many(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, pa, pb, out):
    """Signed clearance for flat arrays of angles (same offset for all); NaN for non-finite angles."""
    ws, wi = _scratch(sec)
    for k in range(len(pa)):
        a = pa[k]
        b = pb[k]
        if math.isfinite(a) and math.isfinite(b):
            out[k] = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, a, b, 0, 0.0, ws, wi)
        else:
            out[k] = np.nan


@njit(cache=True)
def collides_many(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, pa, pb, margin, out):
    """Collision decision (clearance <= margin) for flat arrays of angles."""
    ws, wi = _scratch(sec)
    for k in range(len(pa)):
        out[k] = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, pa[k], pb[k], 1, margin, ws, wi) > 0.5


@njit(cache=True, parallel=True)
def clearance_grid(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, ga, gb, out):
    """Signed clearance on the grid ga x gb (out[i, j] at ga[i], gb[j]), rows in parallel."""
    for i in prange(len(ga)):
        ws, wi = _scratch(sec)
        for j in range(len(gb)):
            out[i, j] = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, ga[i], gb[j], 0, 0.0, ws, wi)
