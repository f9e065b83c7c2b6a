"""The proof checker's own outline and clearance evaluator (shares no code with the numba kernels).

A tail outline is the star-shaped region ``{rho <= r(delta)}`` about the
boat's centre, ``r`` piecewise linear in the polar angle ``delta`` measured
from the tail tip, periodic (the paper's tent is the case with knots at
``-pi, 0, pi``).  A boat at motor angle ``phi`` has its tip along world angle
``psi = phi - pi/2``, so its boundary point at world angle ``theta`` is
``centre + r(theta - psi) (cos theta, sin theta)``.

The evaluator works on the *inscribed polygon* of the outline: vertices on
the outline at every knot and at an even subdivision of each linear piece,
no chord spanning more than ``2 pi / n`` rad.

Error bound (stated and tested).  On a linear piece
``p(delta) = r(delta) (cos delta, sin delta)`` has
``|p''| = sqrt(r^2 + 4 r'^2)``, so the arc over a chord spanning ``h`` rad
lies within ``e = h^2 / 8 * max|p''|`` of the chord (linear interpolation
error of a vector function), and on its inner side: the spiral piece curves
towards the centre, so the chord is inside the region.  Hence, with ``P``
the polygon and ``T`` the true region, ``P`` is contained in ``T`` and ``T``
in ``P`` grown by ``e``, and for two boats

``d(P_a, P_b) - 2 e <= d(T_a, T_b) <= d(P_a, P_b)``.

:func:`clearance_lower_bound` returns ``d(P_a, P_b) - 2 e - ROUNDING``, a
value that is never above the true distance (and 0 minus that error when the
polygons meet).  ``ROUNDING`` covers the float rounding of the vertex
coordinates and of the distance (values about 0.1 m, so about 1e-17 m each).

Speed.  Each boundary is cut into chains of 8 edges with bounding discs
(grouped, for polygons of more than 1,024 vertices, into about 128 groups
with discs of their own, pruned first).
The exact distance of the chain pair whose discs are closest is an upper
bound ``D`` (a distance between actual boundary points); only chain pairs
whose discs come within ``D`` can hold a nearer pair, and only those are
compared edge by edge, nearest discs first, ``D`` tightened as they go.  The result is the exact polygon distance (the
boundaries' distance; the outlines cannot nest, their centres being farther
apart than ``r_max``; closer centres fall back to whole polygons).
"""

from __future__ import annotations

import concurrent.futures
import concurrent.futures.process
import dataclasses
import math

import numpy as np
import shapely

__all__ = ["OwnOutline", "own_outline", "clearance_lower_bound", "polygon_distance", "ROUNDING"]

#: Float rounding allowance (m) added to the polygon error in every value the checker uses.
ROUNDING = 1e-12
_TWO_PI = 2.0 * math.pi
_CHAIN = 8  # edges per chain of the pruning step
_FAN = 8  # nodes per group of the next level of discs
_TOP = 16  # nodes of the top level of discs (every pair of them is compared)
_PARALLEL_MIN = 1024  # leaves per job when a batch is shared between processes


@dataclasses.dataclass(frozen=True, eq=False)
class OwnOutline:
    """The checker's inscribed polygon of one outline, in the tip frame.

    Attributes
    ----------
    delta : ndarray (n,), rad
        Vertex polar angles, increasing over one turn starting at the first knot.
    radius : ndarray (n,), m
        ``r(delta)`` at each vertex (the vertices lie on the outline).
    r_max, r_min : float, m
        Largest and smallest radius (at knots).
    chord_error : float, m
        ``e``: the true outline lies within ``e`` of the polygon.
    max_step : float, rad
        Largest angle a chord spans.
    """

    delta: np.ndarray
    radius: np.ndarray
    r_max: float
    r_min: float
    chord_error: float
    max_step: float

    @property
    def n_vertices(self) -> int:
        return int(len(self.delta))

    @property
    def _chains(self):
        c = self.__dict__.get("_chain_cache")
        if c is None:
            c = _chains(self)
            object.__setattr__(self, "_chain_cache", c)
        return c

    @property
    def _tree(self):
        """Discs of the chains and of groups of ``_FAN`` consecutive nodes, level by level up to at most ``_TOP``.

        Each level is ``(cx, cy, rad, vx, vy)``: disc centres and radii holding
        every vertex below the node, and one actual vertex of the node (its
        distance to another node's is an upper bound of the polygons' distance).
        """
        if "_tree_cache" not in self.__dict__:
            tx, ty, cx, cy, rad = self._chains
            mid = tx.shape[1] // 2
            levels = [(cx, cy, rad, tx[:, mid].copy(), ty[:, mid].copy())]
            members = np.arange(len(cx))[:, None]  # the chains under each node of the current level
            while len(levels[-1][0]) > _TOP:
                n_up = -(-len(members) // _FAN)
                idx = np.minimum(np.arange(n_up)[:, None] * _FAN + np.arange(_FAN)[None, :], len(members) - 1)
                members = members[idx].reshape(n_up, -1)
                gx, gy = tx[members].reshape(n_up, -1), ty[members].reshape(n_up, -1)
                gcx = 0.5 * (gx.min(axis=1) + gx.max(axis=1))
                gcy = 0.5 * (gy.min(axis=1) + gy.max(axis=1))
                grad = np.sqrt(((gx - gcx[:, None]) ** 2 + (gy - gcy[:, None]) ** 2).max(axis=1)) * (1 + 1e-12) + 1e-15
                rep = members[:, members.shape[1] // 2]
                levels.append((gcx, gcy, grad, tx[rep, mid].copy(), ty[rep, mid].copy()))
            object.__setattr__(self, "_tree_cache", tuple(levels))
        return self.__dict__["_tree_cache"]

    @property
    def _edge_discs(self):
        """Discs of the edges of every chain, tip frame: centres ``(c, _CHAIN)`` and radii (padded for rounding)."""
        if "_edge_cache" not in self.__dict__:
            tx, ty = self._chains[:2]
            ex = 0.5 * (tx[:, :-1] + tx[:, 1:])
            ey = 0.5 * (ty[:, :-1] + ty[:, 1:])
            erad = 0.5 * np.hypot(tx[:, 1:] - tx[:, :-1], ty[:, 1:] - ty[:, :-1]) * (1 + 1e-12) + 1e-15
            object.__setattr__(self, "_edge_cache", (ex, ey, erad))
        return self.__dict__["_edge_cache"]

    def boundary(self, phi: float, centre=(0.0, 0.0)) -> np.ndarray:
        """Vertices (n, 2), m, of the polygon of a boat at motor angle ``phi`` (rad)."""
        th = self.delta + (phi - 0.5 * math.pi)
        return np.c_[centre[0] + self.radius * np.cos(th), centre[1] + self.radius * np.sin(th)]


def own_outline(knots, n: int = 4096) -> OwnOutline:
    """The inscribed polygon of the periodic piecewise-linear outline through ``knots``.

    Parameters
    ----------
    knots : sequence of (delta rad, r m)
        Increasing ``delta`` in ``[-pi, pi]``; a knot at ``pi`` repeating one
        at ``-pi`` (the same direction) is dropped.  Radii must be positive.
    n : int
        Chords per turn, at least: no chord spans more than ``2 pi / n`` rad.

    Raises
    ------
    ValueError
        Fewer than two distinct knots, unordered or out-of-range angles,
        non-positive or non-finite radii, or knots at -pi and pi that disagree.

    Examples
    --------
    >>> o = own_outline([(-math.pi, 0.0152), (0.0, 0.0912), (math.pi, 0.0152)], n=1024)
    >>> o.r_max, o.chord_error < 1e-6
    (0.0912, True)
    """
    k = [(float(d), float(r)) for d, r in knots]
    if len(k) < 2:
        raise ValueError(f"knots={knots!r}: an outline needs at least two knots")
    for i, (d, r) in enumerate(k):
        if not (math.isfinite(d) and -math.pi <= d <= math.pi):
            raise ValueError(f"knots[{i}].delta={d!r} must be in [-pi, pi] rad")
        if not (math.isfinite(r) and r > 0):
            raise ValueError(f"knots[{i}].r={r!r} must be a positive length in m")
        if i and not d > k[i - 1][0]:
            raise ValueError(f"knots[{i}].delta={d!r} must be greater than knots[{i - 1}].delta={k[i - 1][0]!r}")
    if k[0][0] == -math.pi and k[-1][0] == math.pi:
        if k[0][1] != k[-1][1]:
            raise ValueError(f"knots at -pi and pi are one direction but give r={k[0][1]!r} and r={k[-1][1]!r}")
        k = k[:-1]
    if len(k) < 1 or (len(k) == 1):
        # one knot over the whole turn: a circle; keep it as one piece from d to d + 2 pi
        pass
    if isinstance(n, bool) or not isinstance(n, int) or not 8 <= n <= 1_000_000:
        raise ValueError(f"n={n!r} must be an integer from 8 to 1000000")
    h_target = _TWO_PI / n
    deltas, radii = [], []
    err = 0.0
    step = 0.0
    m_k = len(k)
    for i in range(m_k):
        d0, r0 = k[i]
        d1, r1 = k[i + 1] if i + 1 < m_k else (k[0][0] + _TWO_PI, k[0][1])
        span = d1 - d0
        m = max(1, math.ceil(span / h_target))
        h = span / m
        slope = (r1 - r0) / span
        err = max(err, h * h / 8.0 * math.sqrt(max(r0, r1) ** 2 + 4.0 * slope * slope))
        step = max(step, h)
        j = np.arange(m)
        deltas.append(d0 + span * j / m)
        radii.append(r0 + (r1 - r0) * j / m)
    delta = np.concatenate(deltas)
    radius = np.concatenate(radii)
    rs = [r for _, r in k]
    return OwnOutline(delta=delta, radius=radius, r_max=max(rs), r_min=min(rs), chord_error=err, max_step=step)


def _chains(outline: OwnOutline, size: int = _CHAIN):
    """Runs of ``size`` consecutive edges: vertices (c, size+1) and bounding discs, in the tip frame."""
    n = outline.n_vertices
    nch = -(-n // size)
    starts = np.minimum(np.arange(nch)[:, None] * size + np.arange(size + 1)[None, :], n)  # pad: repeat the last
    idx = np.mod(starts, n)
    tx = outline.radius[idx] * np.cos(outline.delta[idx])
    ty = outline.radius[idx] * np.sin(outline.delta[idx])
    cx = 0.5 * (tx.min(axis=1) + tx.max(axis=1))
    cy = 0.5 * (ty.min(axis=1) + ty.max(axis=1))
    rad = np.sqrt(((tx - cx[:, None]) ** 2 + (ty - cy[:, None]) ** 2).max(axis=1)) * (1 + 1e-12) + 1e-15
    return tx, ty, cx, cy, rad


def _rot(x, y, psi):
    c, s = np.cos(psi), np.sin(psi)
    return c * x - s * y, s * x + c * y


def _point_segment(px, py, sx0, sy0, sx1, sy1):
    ux, uy = sx1 - sx0, sy1 - sy0
    den = ux * ux + uy * uy
    # a chain padded with repeats of a vertex has segments of length 0: the distance is to that vertex
    t = np.clip(((px - sx0) * ux + (py - sy0) * uy) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    return np.hypot(px - sx0 - t * ux, py - sy0 - t * uy)


def _segment_distance(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1):
    """Distance between segments (broadcast arrays), 0 when they cross.

    Only a proper crossing (each segment's ends strictly on both sides of the
    other's line) is read as 0 here; segments that meet otherwise (an end on
    the other, collinear overlap) have an end at distance 0 from the other,
    and a segment of length 0 (a chain's padding) never reads as crossing.
    """
    o1 = (ax1 - ax0) * (by0 - ay0) - (ay1 - ay0) * (bx0 - ax0)
    o2 = (ax1 - ax0) * (by1 - ay0) - (ay1 - ay0) * (bx1 - ax0)
    o3 = (bx1 - bx0) * (ay0 - by0) - (by1 - by0) * (ax0 - bx0)
    o4 = (bx1 - bx0) * (ay1 - by0) - (by1 - by0) * (ax1 - bx0)
    meet = (o1 * o2 < 0) & (o3 * o4 < 0)
    d = np.minimum(np.minimum(_point_segment(ax0, ay0, bx0, by0, bx1, by1), _point_segment(ax1, ay1, bx0, by0, bx1, by1)),
                   np.minimum(_point_segment(bx0, by0, ax0, ay0, ax1, ay1), _point_segment(bx1, by1, ax0, ay0, ax1, ay1)))
    return np.where(meet, 0.0, d)


def _chain_pair_distance(ch, psi_a, psi_b, dx, dy, ka, kb):
    """Exact distance between chain ``ka`` of boat a and chain ``kb`` of boat b, one per row.

    Two polylines that do not cross are nearest at a vertex of one of them,
    so the distance is the least vertex-to-segment distance both ways, or 0
    when two of their segments cross (as :func:`_segment_distance` reads a crossing).
    """
    tx, ty = ch[0], ch[1]
    ax, ay = _rot(tx[ka], ty[ka], psi_a[:, None])
    bx, by = _rot(tx[kb], ty[kb], psi_b[:, None])
    bx, by = bx + dx, by + dy
    a0x, a0y, a1x, a1y = ax[:, :-1, None], ay[:, :-1, None], ax[:, 1:, None], ay[:, 1:, None]
    b0x, b0y, b1x, b1y = bx[:, None, :-1], by[:, None, :-1], bx[:, None, 1:], by[:, None, 1:]
    o1 = (a1x - a0x) * (b0y - a0y) - (a1y - a0y) * (b0x - a0x)
    o2 = (a1x - a0x) * (b1y - a0y) - (a1y - a0y) * (b1x - a0x)
    o3 = (b1x - b0x) * (a0y - b0y) - (b1y - b0y) * (a0x - b0x)
    o4 = (b1x - b0x) * (a1y - b0y) - (b1y - b0y) * (a1x - b0x)
    meet = ((o1 * o2 < 0) & (o3 * o4 < 0)).any(axis=(1, 2))
    d_ab = _point_segment(ax[:, :, None], ay[:, :, None], b0x, b0y, b1x, b1y).min(axis=(1, 2))
    d_ba = _point_segment(bx[:, :, None], by[:, :, None], ax[:, :-1][:, None, :], ay[:, :-1][:, None, :],
                          ax[:, 1:][:, None, :], ay[:, 1:][:, None, :]).min(axis=(1, 2))
    return np.where(meet, 0.0, np.minimum(d_ab, d_ba))


def polygon_distance(outline: OwnOutline, offset, phi_a, phi_b, *, chunk: int = 64, pool=None) -> np.ndarray:
    """Distance (m) between the polygons of boat a (centre 0) and boat b (centre ``offset``), 0 where they meet.

    Parameters
    ----------
    outline : OwnOutline
    offset : (float, float), m
        Boat b's centre relative to boat a's.
    phi_a, phi_b : array_like (n,), rad
    chunk : int
        Leaves evaluated together (memory grows with it).
    pool : concurrent.futures.Executor, optional
        Processes to share a long batch between (the result is the same).

    Returns
    -------
    ndarray (n,), m
    """
    pa = np.atleast_1d(np.asarray(phi_a, dtype=float)).ravel()
    pb = np.atleast_1d(np.asarray(phi_b, dtype=float)).ravel()
    if pa.shape != pb.shape:
        raise ValueError(f"phi_a has shape {pa.shape}, phi_b {pb.shape}; they must match")
    if not (np.all(np.isfinite(pa)) and np.all(np.isfinite(pb))):
        raise ValueError("angles must be finite (rad)")
    dx, dy = float(offset[0]), float(offset[1])
    if pool is not None and len(pa) >= 2 * _PARALLEL_MIN:
        parts = np.array_split(np.arange(len(pa)), max(2, len(pa) // _PARALLEL_MIN))
        try:
            jobs = [pool.submit(polygon_distance, outline, (dx, dy), pa[i], pb[i], chunk=chunk) for i in parts]
            return np.concatenate([j.result() for j in jobs])
        except (concurrent.futures.process.BrokenProcessPool, RuntimeError, OSError):
            pass  # the processes could not start or died: evaluate here
    dist = math.hypot(dx, dy)
    out = np.empty(len(pa))
    for s in range(0, len(pa), chunk):
        out[s:s + chunk] = _distance_chunk(outline, dx, dy, dist, pa[s:s + chunk], pb[s:s + chunk])
    return out


def _distance_chunk(outline, dx, dy, dist, pa, pb):
    if not dist > outline.r_max:
        # one centre may lie inside the other outline: compare whole polygons (nesting counts as meeting)
        ga = shapely.polygons([outline.boundary(a) for a in pa])
        gb = shapely.polygons([outline.boundary(b, (dx, dy)) for b in pb])
        return shapely.distance(ga, gb)
    psi_a = pa - 0.5 * math.pi
    psi_b = pb - 0.5 * math.pi
    ca, sa = np.cos(psi_a), np.sin(psi_a)
    cb, sb = np.cos(psi_b), np.sin(psi_b)
    levels = outline._tree
    m = len(pa)
    upper = np.full(m, np.inf)
    # the top level: every pair of its discs, per leaf; then, level by level, the children of the pairs kept
    rows = np.arange(m)
    ka = kb = np.zeros((m, 1), dtype=np.intp)
    top = True
    for cx, cy, rad, vx, vy in reversed(levels):
        if top:
            ia = ib = np.broadcast_to(np.arange(len(cx)), (m, len(cx)))
            top = False
        else:
            ia = np.minimum(ka[:, None] * _FAN + np.arange(_FAN), len(cx) - 1)  # (pairs, FAN): a repeat is harmless
            ib = np.minimum(kb[:, None] * _FAN + np.arange(_FAN), len(cx) - 1)
        lb, ub = _disc_bounds(ca[rows], sa[rows], cb[rows], sb[rows], dx, dy, cx, cy, rad, vx, vy, ia, ib)
        np.minimum.at(upper, rows, ub.reshape(len(rows), -1).min(axis=1))
        p, i, k = np.nonzero(lb <= upper[rows][:, None, None])  # discs farther apart than two vertices: no nearer pair
        rows, ka, kb, lb = rows[p], ia[p, i], ib[p, k], lb[p, i, k]
    # chains: the exact distance of each leaf's most promising pair first, then of every pair it does not rule out
    ch = outline._chains
    order = np.lexsort((lb, rows))
    rows, ka, kb, lb = rows[order], ka[order], kb[order], lb[order]
    first = np.zeros(len(rows), dtype=bool)
    first[np.searchsorted(rows, np.arange(m), side="left")] = True
    out = np.full(m, np.inf)
    out[rows[first]] = _chain_pair_distance(ch, psi_a[rows[first]], psi_b[rows[first]], dx, dy, ka[first], kb[first])
    rest = ~first & (lb <= out[rows])
    if not rest.any():
        return out
    # the other chain pairs edge by edge: the edges' discs first, then the exact distance of the edges they keep
    rows, ka, kb = rows[rest], ka[rest], kb[rest]
    ex, ey, erad = outline._edge_discs
    r_ca, r_sa, r_cb, r_sb = ca[rows][:, None], sa[rows][:, None], cb[rows][:, None], sb[rows][:, None]
    ax, ay = r_ca * ex[ka] - r_sa * ey[ka], r_sa * ex[ka] + r_ca * ey[ka]
    bx, by = r_cb * ex[kb] - r_sb * ey[kb] + dx, r_sb * ex[kb] + r_cb * ey[kb] + dy
    lb = _dist(ax[:, :, None] - bx[:, None, :], ay[:, :, None] - by[:, None, :]) - erad[ka][:, :, None] \
        - erad[kb][:, None, :]
    p, ea, eb = np.nonzero(lb <= out[rows][:, None, None])
    if not len(p):
        return out
    rows, ka, kb = rows[p], ka[p], kb[p]
    tx, ty = ch[0], ch[1]
    r_ca, r_sa, r_cb, r_sb = ca[rows], sa[rows], cb[rows], sb[rows]
    # the vertices rotated as :func:`_chain_pair_distance` rotates them (the same values, to the last bit)
    a0x, a0y = r_ca * tx[ka, ea] - r_sa * ty[ka, ea], r_sa * tx[ka, ea] + r_ca * ty[ka, ea]
    a1x, a1y = r_ca * tx[ka, ea + 1] - r_sa * ty[ka, ea + 1], r_sa * tx[ka, ea + 1] + r_ca * ty[ka, ea + 1]
    b0x, b0y = r_cb * tx[kb, eb] - r_sb * ty[kb, eb] + dx, r_sb * tx[kb, eb] + r_cb * ty[kb, eb] + dy
    b1x, b1y = (r_cb * tx[kb, eb + 1] - r_sb * ty[kb, eb + 1] + dx,
                r_sb * tx[kb, eb + 1] + r_cb * ty[kb, eb + 1] + dy)
    np.minimum.at(out, rows, _segment_distance(a0x, a0y, a1x, a1y, b0x, b0y, b1x, b1y))
    return out


def _disc_bounds(ca, sa, cb, sb, dx, dy, cx, cy, rad, vx, vy, ia, ib):
    """Per pair (rows of ``ia``, ``ib``: node indices of boat a and of boat b), bounds of every child pair.

    Returns ``(lb, ub)`` of shape ``(pairs, len(ia[0]), len(ib[0]))``: the distance
    of the two discs (a lower bound of any two points in them) and the
    distance of the two nodes' vertices (an upper bound of the polygons' distance).
    """
    ca, sa, cb, sb = ca[:, None], sa[:, None], cb[:, None], sb[:, None]
    ax, ay = ca * cx[ia] - sa * cy[ia], sa * cx[ia] + ca * cy[ia]
    bx, by = cb * cx[ib] - sb * cy[ib] + dx, sb * cx[ib] + cb * cy[ib] + dy
    lb = _dist(ax[:, :, None] - bx[:, None, :], ay[:, :, None] - by[:, None, :]) - rad[ia][:, :, None] \
        - rad[ib][:, None, :]
    ax, ay = ca * vx[ia] - sa * vy[ia], sa * vx[ia] + ca * vy[ia]
    bx, by = cb * vx[ib] - sb * vy[ib] + dx, sb * vx[ib] + cb * vy[ib] + dy
    ub = _dist(ax[:, :, None] - bx[:, None, :], ay[:, :, None] - by[:, None, :])
    return lb, ub


def _dist(x, y):
    """``sqrt(x^2 + y^2)`` for the pruning bounds (lengths of about 0.1 m: no overflow; the discs' radii carry
    1e-15 m for its rounding, and the values it prunes with are never reported)."""
    return np.sqrt(x * x + y * y)


def clearance_lower_bound(outline: OwnOutline, offset, phi_a, phi_b) -> tuple[np.ndarray, float]:
    """A value never above the true clearance, and the error it subtracted.

    Returns
    -------
    (ndarray (n,), m ; float, m)
        ``polygon_distance - (2 e + ROUNDING)`` and ``2 e + ROUNDING``.

    Examples
    --------
    >>> o = own_outline([(-math.pi, 0.0152), (0.0, 0.0912), (math.pi, 0.0152)], n=2048)
    >>> v, err = clearance_lower_bound(o, (0.0, -0.1524), [0.0], [0.0])
    >>> round(float(v[0]) * 1000, 1), err < 1e-6
    (39.4, True)
    """
    err = 2.0 * outline.chord_error + ROUNDING
    return polygon_distance(outline, offset, phi_a, phi_b) - err, err
