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
_ROUND = 3  # chain pairs per leaf compared before the bound is tightened again
_GROUPS = 128  # chains beyond this many are grouped for a first pruning step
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
    def _groups(self):
        """Discs of groups of consecutive chains (about 128 groups): ``(size, cx, cy, rad)``, or None for one chain each."""
        if "_group_cache" not in self.__dict__:
            tx, ty, _, _, _ = self._chains
            size = len(tx) // _GROUPS
            g = None
            if size >= 2:
                m = -(-len(tx) // size)
                idx = np.minimum(np.arange(m)[:, None] * size + np.arange(size)[None, :], len(tx) - 1)
                gx, gy = tx[idx].reshape(m, -1), ty[idx].reshape(m, -1)
                cx = 0.5 * (gx.min(axis=1) + gx.max(axis=1))
                cy = 0.5 * (gy.min(axis=1) + gy.max(axis=1))
                rad = np.sqrt(((gx - cx[:, None]) ** 2 + (gy - cy[:, None]) ** 2).max(axis=1)) * (1 + 1e-12) + 1e-15
                g = (size, cx, cy, rad)
            object.__setattr__(self, "_group_cache", g)
        return self.__dict__["_group_cache"]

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
    """Distance between segments (broadcast arrays), 0 when they meet (collinear ones read as meeting)."""
    o1 = (ax1 - ax0) * (by0 - ay0) - (ay1 - ay0) * (bx0 - ax0)
    o2 = (ax1 - ax0) * (by1 - ay0) - (ay1 - ay0) * (bx1 - ax0)
    o3 = (bx1 - bx0) * (ay0 - by0) - (by1 - by0) * (ax0 - bx0)
    o4 = (bx1 - bx0) * (ay1 - by0) - (by1 - by0) * (ax1 - bx0)
    meet = (o1 * o2 <= 0) & (o3 * o4 <= 0)
    d = np.minimum(np.minimum(_point_segment(ax0, ay0, bx0, by0, bx1, by1), _point_segment(ax1, ay1, bx0, by0, bx1, by1)),
                   np.minimum(_point_segment(bx0, by0, ax0, ay0, ax1, ay1), _point_segment(bx1, by1, ax0, ay0, ax1, ay1)))
    return np.where(meet, 0.0, d)


def _chain_pair_distance(ch, psi_a, psi_b, dx, dy, ka, kb):
    """Exact distance between chain ``ka`` of boat a and chain ``kb`` of boat b, one per row.

    Two polylines that do not cross are nearest at a vertex of one of them,
    so the distance is the least vertex-to-segment distance both ways, or 0
    when two of their segments meet (collinear ones read as meeting).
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
    meet = ((o1 * o2 <= 0) & (o3 * o4 <= 0)).any(axis=(1, 2))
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
    ch = outline._chains
    groups = outline._groups
    if groups is None:
        rows, ka, kb, lbv, upper = _candidates(ch, ch[2], ch[3], ch[4], psi_a, psi_b, dx, dy)
    else:
        # groups first: a chain pair can only be nearer than the best found if its groups' discs are
        size, gcx, gcy, grad = groups
        g_rows, ga, gb, _, _ = _candidates(None, gcx, gcy, grad, psi_a, psi_b, dx, dy, upper=math.inf)
        # the groups' exact bound comes from chain pairs, so take each leaf's nearest group pair's chains first
        _, _, cx, cy, rad = ch
        nch = len(cx)
        i = np.arange(size)
        ka = np.minimum(ga[:, None, None] * size + i[None, :, None], nch - 1) + 0 * i[None, None, :]
        kb = np.minimum(gb[:, None, None] * size + i[None, None, :], nch - 1) + 0 * i[None, :, None]
        rows = np.broadcast_to(g_rows[:, None, None], ka.shape).ravel()
        ka, kb = ka.ravel(), kb.ravel()
        axc, ayc = _rot(cx[ka], cy[ka], psi_a[rows])
        bxc, byc = _rot(cx[kb], cy[kb], psi_b[rows])
        lbv = np.hypot(axc - bxc - dx, ayc - byc - dy) - rad[ka] - rad[kb]
        order = np.lexsort((lbv, rows))
        rows, ka, kb, lbv = rows[order], ka[order], kb[order], lbv[order]
        first = np.searchsorted(rows, np.arange(len(pa)), side="left")
        upper = _chain_pair_distance(ch, psi_a, psi_b, dx, dy, ka[first], kb[first])
        keep = lbv <= upper[rows]
        rows, ka, kb, lbv = rows[keep], ka[keep], kb[keep], lbv[keep]
    order = np.lexsort((lbv, rows))  # per leaf, the most promising chain pairs first
    rows, ka, kb, lbv = rows[order], ka[order], kb[order], lbv[order]
    rank = np.arange(len(rows)) - np.searchsorted(rows, rows, side="left")
    out = upper.copy()
    r = 0
    while True:
        live = (rank >= r) & (lbv <= out[rows])  # a pair whose discs are farther than the best found is done
        if not live.any():
            break
        sel = np.nonzero(live & (rank < r + _ROUND))[0]
        if len(sel):
            d = _chain_pair_distance(ch, psi_a[rows[sel]], psi_b[rows[sel]], dx, dy, ka[sel], kb[sel])
            np.minimum.at(out, rows[sel], d)
        r += _ROUND
    return out


def _candidates(ch, cx, cy, rad, psi_a, psi_b, dx, dy, upper=None):
    """Disc pairs (one disc of each boat) that may hold a nearer pair than the best found, per leaf.

    Returns ``rows, ka, kb, lower bounds, upper`` with ``upper`` the exact
    distance of each leaf's most promising chain pair (``ch`` given), or the
    pairs below ``upper`` (a number) without it.
    """
    ax, ay = _rot(cx[None, :], cy[None, :], psi_a[:, None])
    bx, by = _rot(cx[None, :], cy[None, :], psi_b[:, None])
    bx, by = bx + dx, by + dy
    # a lower bound of each disc pair's distance
    lb = (np.hypot(ax[:, :, None] - bx[:, None, :], ay[:, :, None] - by[:, None, :])
          - rad[None, :, None] - rad[None, None, :])
    m, nch = lb.shape[0], lb.shape[1]
    if upper is None:
        best = np.argmin(lb.reshape(m, -1), axis=1)
        up = _chain_pair_distance(ch, psi_a, psi_b, dx, dy, best // nch, best % nch)
    else:
        # the groups' own bound: the least over group pairs of (centre distance + both radii)
        ub = (np.hypot(ax[:, :, None] - bx[:, None, :], ay[:, :, None] - by[:, None, :])
              + rad[None, :, None] + rad[None, None, :])
        up = ub.reshape(m, -1).min(axis=1)
    rows, ka, kb = np.nonzero(lb <= up[:, None, None])
    return rows, ka, kb, lb[rows, ka, kb], up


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
