"""The sets of motor angles that the obligations hand to the checker (convex polygons in (phi_a, phi_b), rad)."""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math

import numpy as np

from ..kernel.bands import _hull, clip_to_box, minkowski_box, skew_widths
from ..kernel.checker import TRANSITIONS, UNDECIDED, RegionResult, clearance_field, region_min
from ..kernel.clearance import _check_design
from ..model.design import TailDesign
from .results import _PI, _check_amax, _check_ratio, _num

__all__ = ['wake_ratios', 'horizontal_regions', 'column_regions', 'wedge_region', 'boundary_sets', 'transition_regions']


#: decimals of region vertices (rad) that are computed (the equal-speed polytope vertices and corners), and of
#: every vertex the certificate writes (:func:`_region_rows`)
_DIGITS = 12
#: rad: a hull vertex within this of the segment joining its neighbours (a near-duplicate or a near-collinear
#: vertex, which floating point and BLAS rounding make or not) is dropped from a canonical polygon
_CANON_TOL = 1e-10
#: rad: how far a point of the hull of a canonical polygon's input may lie outside it (Euclidean): the dropped
#: vertices (``_CANON_TOL``) plus rounding to ``_DIGITS`` decimals (at most ``sqrt(2) 0.5e-12`` rad for
#: ``|angle| <= 1024``), with room for the rounding of the distances; every region built here carries it as
#: ``slack_rad``
_CANON_SLACK = _CANON_TOL + 1e-11


def _seg_dist(p, a, b) -> float:
    """Euclidean distance from point ``p`` to the closed segment ``a b`` (2-tuples)."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    px, py = p[0] - a[0], p[1] - a[1]
    ee = ex * ex + ey * ey
    t = 0.0 if ee == 0.0 else min(1.0, max(0.0, (px * ex + py * ey) / ee))
    return math.hypot(px - t * ex, py - t * ey)


def _canonical(points, digits: int | None = _DIGITS) -> np.ndarray:
    """The canonical polygon of the convex hull of a few 2-D points: the same bytes for the same set, on any machine.

    Every point is rounded to ``digits`` decimals (``-0.0`` made ``0.0``)
    and the hull taken (:func:`_hull`: exact duplicates and collinear points
    gone); then, while some hull vertex and the points already dropped beside
    it lie within ``_CANON_TOL`` of the segment joining its two neighbours,
    the one with the least such distance (ties: the lexicographically least
    vertex) is dropped; a segment shorter than ``_CANON_TOL`` becomes a point.
    The result is counter-clockwise and starts at its lexicographically least
    vertex (a segment: the lesser end first); it is a subset of the rounded
    points, and is the same for any order, rotation or reversal of the input,
    and (rounded) for any perturbation that does not cross a rounding tie.

    ``digits=None`` leaves the coordinates as they are: for vertices that are
    exact expressions of the design (``0``, ``pi``, ``pi - A``,
    ``A / ratio``, ...), computed in a few IEEE operations that give the same
    bits on every machine, so the region keeps its anchors (the centrelines)
    exactly and contains the exact set but for dropped vertices.  Vertices
    computed by elimination (:func:`_polytope_vertices`) are rounded.

    It need not contain the input's hull, but comes within ``_CANON_SLACK``
    rad (Euclidean) of each of its points: every dropped point stays within
    ``_CANON_TOL`` of the segment that replaced it, and rounding moves a point
    by less than ``1e-12`` rad.  A region check covers that with the region's
    ``slack_rad`` (:func:`_check_regions`).

    Returns
    -------
    ndarray (k, 2), rad, ``1 <= k``
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) == 0 or not np.all(np.isfinite(p)):
        raise ValueError("a region needs at least one point, all finite")
    hull = [(float(x), float(y)) for x, y in (p if digits is None else np.round(p, digits)) + 0.0]
    hull = [tuple(v) for v in _hull(hull).tolist()]
    # dropped points, per edge (index i: the edge from hull[i] to hull[i + 1])
    kept: list[list] = [[] for _ in hull]
    while len(hull) >= 3:
        n = len(hull)
        best = None
        for i in range(n):
            a, v, b = hull[i - 1], hull[i], hull[(i + 1) % n]
            cost = max([_seg_dist(q, a, b) for q in [v, *kept[i - 1], *kept[i]]])
            if cost <= _CANON_TOL and (best is None or (cost, v) < best[:2]):
                best = (cost, v, i)
        if best is None:
            break
        i = best[2]
        kept[i - 1] = [*kept[i - 1], hull[i], *kept[i]]
        del hull[i], kept[i]
    if len(hull) == 2:
        a, b = sorted(hull)
        if all(_seg_dist(q, a, a) <= _CANON_TOL for q in [b, *kept[0], *kept[1]]):
            hull = [a]
    start = min(range(len(hull)), key=lambda k: hull[k])
    hull = hull[start:] + hull[:start]
    return np.array(hull, dtype=float).reshape(-1, 2) + 0.0


def _bbox(points) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x0, y0 = p.min(axis=0)
    x1, y1 = p.max(axis=0)
    return _hull([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


# ---------------------------------------------------------------------- regions
def horizontal_regions(design=None, *, a_max: float | None = None) -> list[dict]:
    """The eight sets of angles a phase-locked pair can visit: 4 centreline choices x 2 half-cycles.

    Parameters
    ----------
    design : TailDesign or None
    a_max : float, rad, optional
        Amplitude cap; default the design's ``amplitude_max``.

    Returns
    -------
    list of dict
        Each with ``label``, ``phi0`` (pair of rad), ``half`` (+1: ``cos(wt) >= 0``,
        -1: ``cos(wt) <= 0``), ``vertices`` (ndarray (4, 2), rad): the square
        ``{(phi0_a + s_a u, phi0_b + s_b v) : u, v in half * [0, a_max]}`` in
        canonical form (:func:`_canonical`), and ``slack_rad``.

    Examples
    --------
    >>> regs = horizontal_regions()
    >>> len(regs), regs[0]["vertices"].shape
    (8, (4, 2))
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    out = []
    for p0a in (0.0, _PI):
        for p0b in (0.0, _PI):
            sa, sb = (1.0 if p0a == 0.0 else -1.0), (1.0 if p0b == 0.0 else -1.0)
            for half in (1, -1):
                u = half * amax
                verts = [(p0a, p0b), (p0a + sa * u, p0b), (p0a + sa * u, p0b + sb * u), (p0a, p0b + sb * u)]
                out.append(
                    {
                        "label": f"phi0=({_pname(p0a)}, {_pname(p0b)}), cos(wt){'>=' if half > 0 else '<='}0",
                        "phi0": (p0a, p0b),
                        "half": half,
                        "vertices": _canonical(verts, None),
                        "slack_rad": _CANON_SLACK,
                    }
                )
    return out


def _pname(p0: float) -> str:
    return "0" if p0 == 0.0 else "pi"


def _fan(a_max: float, ratio: float, front_larger: bool) -> list[tuple[float, float]]:
    """Triangle of boundary offsets ``(u_front, u_rear) >= 0`` for a column pair, before placing it."""
    if front_larger:
        # front = ratio x rear (the wake ordering reversed, claim R)
        corner = (a_max, a_max / ratio) if ratio >= 1 else (ratio * a_max, a_max)
    else:
        corner = (a_max / ratio, a_max) if ratio >= 1 else (a_max, ratio * a_max)
    return [(0.0, 0.0), corner, (a_max, a_max)]


def column_regions(design=None, ratio: float = 1.0, *, phi0: float = 0.0, a_max: float | None = None,
                   front_larger: bool = False) -> list[dict]:
    """The fan of angles a column pair visits, for amplitude ratios between 1 and ``ratio``.

    Parameters
    ----------
    design : TailDesign or None
    ratio : float
        Largest ratio of the downstream boat's amplitude to the upstream one's
        (``gamma``).  Both amplitudes are clipped to ``a_max``.
    phi0 : {0.0, pi}, rad
        The column's shared centreline.
    a_max : float, rad, optional
    front_larger : bool
        False (the paper): the rear boat has the larger amplitude.  True: the
        front boat does (wake counted along the direction of travel in reverse).

    Returns
    -------
    list of dict
        Two regions (``half`` = +1, -1), each a triangle ``vertices`` (3, 2) in
        (front, rear) angles, containing every cycle segment of the pair to
        within ``slack_rad`` (canonical form, :func:`_canonical`).

    Examples
    --------
    >>> [r["vertices"].round(3).tolist() for r in column_regions(None, 1.25)][0]
    [[0.0, 0.0], [2.5, 2.5], [2.0, 2.5]]
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    r = _check_ratio(ratio)
    if phi0 not in (0.0, _PI):
        raise ValueError(f"phi0={phi0!r} must be 0 or pi rad")
    s = 1.0 if phi0 == 0.0 else -1.0
    tri = _fan(amax, r, front_larger)
    out = []
    for half in (1, -1):
        verts = [(phi0 + s * half * u, phi0 + s * half * v) for u, v in tri]
        out.append(
            {
                "label": f"column phi0={_pname(phi0)}, ratio<={r:.4g}, cos(wt){'>=' if half > 0 else '<='}0",
                "phi0": (phi0, phi0),
                "half": half,
                "ratio": r,
                "vertices": _canonical(verts, None),
                "slack_rad": _CANON_SLACK,
            }
        )
    return out


def wedge_region(slope: float, *, centre=(0.0, 0.0), half: int = 1, low_slope: float = 0.0) -> np.ndarray:
    """Union of the lines through ``centre`` with slopes in ``[low_slope, slope]``, inside the square of half-side pi.

    This is the paper's construction (App. B) made into one convex set: the
    line ``phi_b = slope * phi_a`` through the centreline point, amplitudes
    uncapped, drawn inside the plotted square ``[-pi, pi]^2`` about it.
    ``half`` = +1 takes the ``phi_a >= 0`` half, -1 the other.

    Returns
    -------
    ndarray (k, 2), rad

    Examples
    --------
    >>> wedge_region(2.0).round(3).tolist()
    [[0.0, 0.0], [3.142, 0.0], [3.142, 3.142], [1.571, 3.142]]
    """
    g = float(slope)
    lo = float(low_slope)
    if not (math.isfinite(g) and math.isfinite(lo) and 0 <= lo <= g):
        raise ValueError(f"slopes low_slope={low_slope!r}, slope={slope!r} must satisfy 0 <= low_slope <= slope")

    def edge(s):
        return (_PI, s * _PI) if s <= 1 else (_PI / s, _PI)

    pts = [(0.0, 0.0), edge(lo)]
    if lo < 1 < g:
        pts.append((_PI, _PI))
    pts.append(edge(g))
    cx, cy = centre
    return _hull([(cx + half * x, cy + half * y) for x, y in pts])


def boundary_sets(design=None, *, kind: str = "horizontal", ratio: float = 1.0, a_max: float | None = None,
                  front_larger_reverse: bool = False) -> list[tuple[str, np.ndarray]]:
    """Angles a pair can hold at a cycle boundary (``cos(wt) = 1``), as a list of convex pieces.

    A boat on ``phi0 = 0`` sits at ``A`` in ``[0, a_max]``, one on ``pi`` at
    ``pi - A``.  A horizontal (or diagonal) pair's boats choose independently:
    four rectangles.  A column pair shares ``phi0`` (claim A) and its
    amplitudes lie in the fan (:func:`column_regions`): two triangles.

    Returns
    -------
    list of (label, vertices (k, 2) rad)
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    if kind == "vertical":
        r = _check_ratio(ratio)
        t0 = _fan(amax, r, False)
        tpi_off = _fan(amax, r, front_larger_reverse)
        return [
            ("column phi0=0", _hull(t0)),
            ("column phi0=pi", _hull([(_PI - u, _PI - v) for u, v in tpi_off])),
        ]
    if kind not in ("horizontal", "diagonal-right", "diagonal-left"):
        raise ValueError(f"kind={kind!r} must be a pair name")
    seg = {0.0: (0.0, amax), _PI: (_PI - amax, _PI)}
    out = []
    for p0a in (0.0, _PI):
        for p0b in (0.0, _PI):
            (a0, a1), (b0, b1) = seg[p0a], seg[p0b]
            out.append((f"phi0=({_pname(p0a)}, {_pname(p0b)})", _hull([(a0, b0), (a1, b0), (a1, b1), (a0, b1)])))
    return out


def transition_regions(design=None, *, kind: str = "horizontal", transition: str = "synchronized",
                       ratio: float = 1.0, a_max: float | None = None,
                       front_larger_reverse: bool = False, start_skew_s: float | None = None,
                       clock_offset_s: float | None = None) -> list[dict]:
    """Every angle a cycle-boundary jump of one pair can pass through, as convex regions.

    ``phase-locked`` jumps (equal-speed with a start skew and a clock offset,
    default the design's declared ones) are the equal-speed regions widened
    into bands: :func:`~modboat_verify.proof.band_regions.phase_locked_transition_regions`.

    Between boundary sets ``S_i`` and ``S_j`` (see :func:`boundary_sets`),
    ``synchronized`` jumps (both motors slew linearly over the same interval)
    sweep the segments from ``S_i`` to ``S_j``, whose union is the convex hull
    of ``S_i`` and ``S_j``; ``independent`` jumps (any timing) sweep the
    rectangles spanned by a point of each, whose union is the bounding box of
    ``S_i`` and ``S_j``.  For these two the sets do not depend on the
    direction of the jump, and the choices ``i <= j`` are returned.

    ``equal-speed`` jumps (both motors start together at the same rate) go
    diagonally from ``p`` in ``S_i`` to a corner ``c(p, q)``, then along one
    axis to ``q`` in ``S_j`` (:func:`~modboat_verify.kernel.checker.equal_speed_corner`).
    The pairs ``(p, q)`` split into eight pieces (the signs of the two moves
    and which motor arrives first); on each piece ``c`` is affine in
    ``(p, q)``, so the piece is a 4-D polytope whose vertices ``v`` give
    every reachable corner as a convex combination.  The first segments of
    the piece lie in the hull of the points ``p(v)`` and ``c(v)``, the second
    in the hull of ``c(v)`` and ``q(v)``: two convex regions per piece (split
    into triangles when a hull has more than eight vertices), for every
    ordered choice ``(i, j)`` (the path depends on the direction).  The
    vertices are computed in floating point without BLAS (the same bits on
    every machine), rounded to ``_DIGITS`` decimals and kept only where they
    meet their defining constraints within ``1e-9`` rad (``_VERTEX_SLACK``).

    Every region is in canonical form (:func:`_canonical`: counter-clockwise
    from its lexicographically least vertex, no repeated or
    collinear-within-``1e-10``-rad vertices; the computed equal-speed vertices
    rounded to ``_DIGITS`` decimals, the others exact expressions of the
    design), so a design gives the same regions, bit for bit, whatever the
    BLAS.  ``slack_rad``
    states how far a point of the exact set may lie from its region
    (``_CANON_SLACK``, plus ``_VERTEX_SLACK`` for ``equal-speed``);
    :func:`_check_regions` covers it by checking against the margin plus
    ``r_max`` times ``2 slack_rad``.

    Returns
    -------
    list of dict with ``label``, ``vertices`` (k <= 8, 2), rad, and ``slack_rad``

    Examples
    --------
    >>> len(transition_regions(kind="horizontal")), len(transition_regions(kind="vertical", ratio=1.4))
    (10, 3)
    """
    if transition not in TRANSITIONS:
        raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
    if transition == "phase-locked":
        design = _check_design(design)
        sigma = design.start_skew_s if start_skew_s is None else start_skew_s
        delta = design.clock_offset_s if clock_offset_s is None else clock_offset_s
        if sigma is None or delta is None:
            raise ValueError("transition='phase-locked' needs start_skew_s and clock_offset_s (the design declares "
                             "none: give them, or declare them in [motors])")
        return _phase_locked_regions(design, kind, float(ratio), a_max, bool(front_larger_reverse),
                                     *skew_widths(design, sigma, delta))
    sets = boundary_sets(design, kind=kind, ratio=ratio, a_max=a_max, front_larger_reverse=front_larger_reverse)
    out = []
    if transition == "equal-speed":
        for li, lj, _box, piece, legs in _equal_speed_legs(_check_design(design), kind, float(ratio), a_max,
                                                           bool(front_larger_reverse)):
            for part, verts in legs:
                for t, tri in enumerate(_at_most_8(verts)):
                    out.append({"label": f"{li} -> {lj}, {piece}, {part} segment" + (f" #{t}" if t else ""),
                                "vertices": tri, "from": li, "to": lj, "slack_rad": _VERTEX_SLACK + _CANON_SLACK})
        return out
    for i in range(len(sets)):
        for j in range(i, len(sets)):
            (li, si), (lj, sj) = sets[i], sets[j]
            pts = np.vstack([si, sj])
            verts = _canonical(pts if transition == "synchronized" else _bbox(pts), None)
            out.append({"label": f"{li} -> {lj}", "vertices": verts, "from": li, "to": lj, "slack_rad": _CANON_SLACK})
    return out


def _phase_locked_regions(design, kind, ratio, a_max, front_larger_reverse, long_w, short_w) -> list[dict]:
    """The equal-speed legs of every ordered pair of boundary sets swept by the band box, cut to the sets' box.

    See :mod:`.band_regions` and :mod:`modboat_verify.kernel.bands` for why this covers every phase-locked path.
    """
    out = []
    for li, lj, box, piece, legs in _equal_speed_legs(design, kind, float(ratio), a_max, bool(front_larger_reverse)):
        a_first = "a arrives first" in piece  # then b has the longer move
        wa, wb = (short_w, long_w) if a_first else (long_w, short_w)
        for part, verts in legs:
            t = 0
            for g, tri in enumerate(_triangles(verts)):
                band = clip_to_box(minkowski_box(tri, wa, wb), box)
                if len(band) == 0:
                    continue
                for piece_verts in _at_most_8(band):
                    out.append({"label": f"{li} -> {lj}, {piece}, {part} band" + (f" #{t}" if t else ""),
                                "vertices": piece_verts, "from": li, "to": lj, "slack_rad": _VERTEX_SLACK,
                                "group": f"{li} -> {lj}, {piece}, {part} #{g}"})
                    t += 1
    return out


def _triangles(verts: np.ndarray) -> list[np.ndarray]:
    if len(verts) <= 4:
        return [verts]
    return [np.array([verts[0], verts[k], verts[k + 1]]) for k in range(1, len(verts) - 1)]


@functools.lru_cache(maxsize=64)
def _equal_speed_legs(design, kind, ratio, a_max, front_larger_reverse):
    """The equal-speed pieces of every ordered pair of boundary sets, with the box the two sets span (cached)."""
    sets = boundary_sets(design, kind=kind, ratio=ratio, a_max=a_max, front_larger_reverse=front_larger_reverse)
    out = []
    for (li, si), (lj, sj) in itertools.product(sets, sets):
        both = np.vstack([si, sj])
        box = (*both.min(axis=0), *both.max(axis=0))
        for piece, (first, second) in _equal_speed_pieces(si, sj):
            out.append((li, lj, box, piece, (("diagonal", first), ("axis", second))))
    return tuple(out)


_VERTEX_SLACK = 1e-9  # rad: how far a computed polytope vertex may be from its exact position (see transition_regions)


def _halfspaces(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(G, h)`` with ``poly = {x : G x <= h}`` for a convex polygon, segment or point (ccw vertices)."""
    p = np.asarray(poly, dtype=float).reshape(-1, 2)
    rows, rhs = [], []
    if len(p) == 1:
        for g in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rows.append(g)
            rhs.append(g[0] * p[0, 0] + g[1] * p[0, 1])
    elif len(p) == 2:
        e = p[1] - p[0]
        nrm = np.array([e[1], -e[0]])
        for g in (nrm, -nrm, -e, e):
            rows.append(g)
        rhs = [_dot2(nrm, p[0]), -_dot2(nrm, p[0]), -_dot2(e, p[0]), _dot2(e, p[1])]
    else:
        for k in range(len(p)):
            e = p[(k + 1) % len(p)] - p[k]
            g = np.array([e[1], -e[0]])  # outward normal of a counter-clockwise polygon
            rows.append(g)
            rhs.append(_dot2(g, p[k]))
    g = np.array(rows, dtype=float)
    scale = np.sqrt(g[:, 0] * g[:, 0] + g[:, 1] * g[:, 1])  # elementwise: no BLAS, the same bits everywhere
    return g / scale[:, None], np.array(rhs, dtype=float) / scale


def _dot2(u, v) -> float:
    """``u . v`` of two 2-vectors in plain float arithmetic (``@`` may call BLAS, whose rounding varies)."""
    return float(u[0]) * float(v[0]) + float(u[1]) * float(v[1])


def _solve4(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x, |det a|)`` for a stack of 4 x 4 systems ``a x = b``, by Gaussian elimination with partial pivoting.

    Elementwise numpy arithmetic only (no LAPACK or BLAS, whose kernels round
    differently from one machine to the next): the same bits everywhere.
    Singular systems give ``det`` 0 and a meaningless ``x``.
    """
    a = np.array(a, dtype=float)
    b = np.array(b, dtype=float)
    k = len(a)
    at = np.arange(k)
    det = np.ones(k)
    for col in range(4):
        piv = col + np.argmax(np.abs(a[:, col:, col]), axis=1)
        row, brow = a[at, col].copy(), b[at, col].copy()
        a[at, col], b[at, col] = a[at, piv], b[at, piv]
        a[at, piv], b[at, piv] = row, brow
        d = a[:, col, col]
        det = det * np.abs(d)
        d = np.where(d == 0.0, 1.0, d)
        for r in range(col + 1, 4):
            f = a[:, r, col] / d
            a[:, r, col:] = a[:, r, col:] - f[:, None] * a[:, col, col:]
            b[:, r] = b[:, r] - f * b[:, col]
    x = np.zeros((k, 4))
    for r in range(3, -1, -1):
        acc = b[:, r]
        for c in range(r + 1, 4):
            acc = acc - a[:, r, c] * x[:, c]
        d = a[:, r, r]
        x[:, r] = acc / np.where(d == 0.0, 1.0, d)
    return x, det


def _polytope_vertices(G: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Vertices of the bounded polytope ``{x in R^4 : G x <= h}`` (rows of 4), by enumeration of bases.

    Solved without BLAS (:func:`_solve4`), kept where every constraint holds
    within ``_VERTEX_SLACK``, rounded to ``_DIGITS`` decimals (a degenerate
    vertex reached from several bases is then one row, but for a rounding tie
    that :func:`_canonical` absorbs; rounding moves a vertex by far less than
    ``_VERTEX_SLACK``) and sorted.
    """
    G = np.asarray(G, dtype=float)
    h = np.asarray(h, dtype=float)
    idx = np.array(list(itertools.combinations(range(len(G)), 4)), dtype=np.int64).reshape(-1, 4)
    if not len(idx):
        return np.zeros((0, 4))
    x, det = _solve4(G[idx], h[idx])
    x = x[det >= 1e-12]
    lhs = G[None, :, 0] * x[:, None, 0]
    for c in range(1, 4):
        lhs = lhs + G[None, :, c] * x[:, None, c]  # G x, elementwise in a fixed order
    x = x[np.all(lhs <= h[None, :] + _VERTEX_SLACK, axis=1)]
    if not len(x):
        return np.zeros((0, 4))
    return np.unique(np.round(x, _DIGITS) + 0.0, axis=0)


def _equal_speed_pieces(si: np.ndarray, sj: np.ndarray):
    """``(label, (first-segment hull, second-segment hull))`` for each non-empty piece of ``S_i x S_j``."""
    gi, hi = _halfspaces(si)
    gj, hj = _halfspaces(sj)
    base_g = np.zeros((len(gi) + len(gj), 4))
    base_g[: len(gi), :2] = gi
    base_g[len(gi):, 2:] = gj
    base_h = np.concatenate([hi, hj])
    out = []
    for sa, sb, a_first in itertools.product((1.0, -1.0), (1.0, -1.0), (True, False)):
        # x = (p_a, p_b, q_a, q_b); s_a (q_a - p_a) >= 0, s_b (q_b - p_b) >= 0, and the arriving motor's move
        # is the shorter one
        extra = [
            (np.array([sa, 0.0, -sa, 0.0]), 0.0),
            (np.array([0.0, sb, 0.0, -sb]), 0.0),
        ]
        if a_first:
            extra.append((np.array([-sa, sb, sa, -sb]) / 2.0, 0.0))  # s_a da <= s_b db
        else:
            extra.append((np.array([sa, -sb, -sa, sb]) / 2.0, 0.0))
        g = np.vstack([base_g] + [e[0][None, :] for e in extra])
        h = np.concatenate([base_h, [e[1] for e in extra]])
        v = _polytope_vertices(g, h)
        if len(v) == 0:
            continue
        p, q = v[:, :2], v[:, 2:]
        if a_first:
            c = np.stack([q[:, 0], p[:, 1] + sb * sa * (q[:, 0] - p[:, 0])], axis=1)
        else:
            c = np.stack([p[:, 0] + sa * sb * (q[:, 1] - p[:, 1]), q[:, 1]], axis=1)
        label = f"moves ({'+' if sa > 0 else '-'}, {'+' if sb > 0 else '-'}), {'a' if a_first else 'b'} arrives first"
        out.append((label, (_canonical(np.vstack([p, c])), _canonical(np.vstack([c, q])))))
    return out


def _at_most_8(verts: np.ndarray) -> list[np.ndarray]:
    """A canonical polygon as itself, or as a fan of canonical triangles from its first vertex when it has more than
    eight vertices."""
    if len(verts) <= 8:
        return [verts]
    return [_canonical([verts[0], verts[k], verts[k + 1]]) for k in range(1, len(verts) - 1)]


# ---------------------------------------------------------------------- checks
class EvaluationBudget:
    """Kernel evaluations left for a group of region checks (one sweep point): shared, spent in order.

    A region met after the budget is spent is not searched: it is reported
    ``undecided`` with lower bound ``-inf`` (never ``safe``), and a region
    searched with what is left may end ``undecided`` too
    (:func:`~modboat_verify.kernel.checker.region_min` says ``safe`` only on a
    proof).  ``spent`` counts the evaluations used, ``skipped`` the regions
    not searched.
    """

    __slots__ = ("total", "spent", "skipped")

    def __init__(self, total: int):
        if isinstance(total, bool) or not isinstance(total, int) or total < 0:
            raise ValueError(f"max_evaluations={total!r} must be an integer >= 0 (kernel evaluations)")
        self.total = total
        self.spent = 0
        self.skipped = 0

    @property
    def remaining(self) -> int:
        return max(0, self.total - self.spent)


#: the result of a region met after the budget is spent: not searched, so nothing is claimed
_NOT_SEARCHED = RegionResult(status=UNDECIDED, lower_bound=-math.inf, least_found=math.inf,
                             witness=(math.nan, math.nan), evaluations=0, boxes=0)


def _check_regions(design, kind, regions, *, margin, tol, max_evaluations=400_000, field_n: int | None = None,
                   budget: EvaluationBudget | None = None, memo: dict | None = None,
                   first_evaluations: int | None = None, stop_at_witness: bool = False):
    """region_min over each region; the least lower bound, the least found value and its region.

    ``field_n``: the size of the clearance field the search starts from (default
    the checker's, 1024); ``budget``: an :class:`EvaluationBudget` shared with
    other checks (each region gets at most ``max_evaluations`` of what is left);
    ``memo``: searches already made for this design, keyed by everything a
    search depends on (pair kind, vertices, margin, tolerance, field size,
    evaluation cap), so a region met again (X's jump sets contain H's squares)
    gets the very result it would get again, without spending the budget;
    ``first_evaluations``: search each region with this cap first and again
    with the full cap only when that did not decide it (most regions are
    decided quickly either way; the cap bounds how much of it goes into
    tightening the bounds of regions that fail); ``stop_at_witness``: only
    decide (each search stops at its first witness, and the regions after
    the first that fails are not searched: the answer is then "fails", with
    that witness, and no lower bound).
    """
    field = True if field_n is None else clearance_field(design, kind, field_n)
    results = []
    for reg in regions:
        cap = max_evaluations
        if budget is not None:
            cap = min(cap, budget.remaining)
            if cap <= 0:
                budget.skipped += 1
                results.append((reg, _NOT_SEARCHED))
                continue
        # regions built from rounded vertices may miss points within slack_rad of them (L1 2 slack_rad)
        extra = design.r_max * 2.0 * reg.get("slack_rad", 0.0)
        verts = np.ascontiguousarray(reg["vertices"], dtype=float)
        first = cap if first_evaluations is None else min(cap, first_evaluations)
        key = (kind, verts.shape, verts.tobytes(), margin + extra, tol, field_n, first, cap, stop_at_witness)
        res = memo.get(key) if memo is not None else None
        if res is None:
            for n in (first, cap) if first < cap else (cap,):
                if budget is not None:
                    n = min(n, budget.remaining)
                    if n <= 0:
                        break
                res = region_min(design, kind, verts, margin=margin + extra, tol=tol, field=field, max_evaluations=n,
                                 stop_at_witness=stop_at_witness)
                if budget is not None:
                    budget.spent += res.evaluations
                if res.status != UNDECIDED:
                    break
            if memo is not None:
                memo[key] = res
        if extra:
            res = dataclasses.replace(res, lower_bound=res.lower_bound - extra)
        results.append((reg, res))
        if stop_at_witness and res.status == "unsafe":
            break
    worst_lb = min(results, key=lambda t: t[1].lower_bound)
    worst_found = min(results, key=lambda t: t[1].least_found)
    holds = all(r.status == "safe" for _, r in results)
    return holds, worst_lb[1].lower_bound, worst_found, results


def _region_rows(results) -> list[dict]:
    return [
        {
            "region": reg["label"],
            "vertices_rad": (np.round(np.asarray(reg["vertices"], dtype=float), _DIGITS) + 0.0).tolist(),
            "status": res.status,
            "lower_bound_m": _num(res.lower_bound),
            "least_found_m": _num(res.least_found),
            "witness_rad": [float(res.witness[0]), float(res.witness[1])],
        }
        for reg, res in results
    ]


def wake_ratios(design=None, *, k_max: int | None = None) -> list[dict]:
    """The amplitude ratios a column pair can have, per wake position k >= 2.

    For each ``k``: the design's tabulated ``gamma(k)`` (what the paper's
    Thm 1 checks) and the controller's ratio ``alpha(k-1) / alpha(k)`` (what
    the amplitude rule actually produces; the ``thrust`` rule produces ratios
    between 1 and it).  ``k`` runs to one past the longer table, so the
    hold-last rule beyond the table shows.

    Returns
    -------
    list of dict with ``k``, ``gamma_table``, ``alpha_ratio``

    Examples
    --------
    >>> [round(w["alpha_ratio"], 4) for w in wake_ratios()]
    [1.3889, 1.0746, 1.0]
    """
    design = _check_design(design)
    kmax = max(len(design.alpha), len(design.gamma)) + 1 if k_max is None else int(k_max)
    if kmax < 2:
        raise ValueError(f"k_max={k_max!r} must be >= 2")
    return [
        {"k": k, "gamma_table": design.gamma_of(k), "alpha_ratio": design.alpha_of(k - 1) / design.alpha_of(k)}
        for k in range(2, kmax + 1)
    ]


def _ratio_cases(design: TailDesign) -> list[dict]:
    """Distinct (ratio, source) cases for V and X: table gammas and controller ratios."""
    cases: dict[float, dict] = {}
    for w in wake_ratios(design):
        for src, key in (("table gamma", "gamma_table"), ("controller alpha(k-1)/alpha(k)", "alpha_ratio")):
            r = float(w[key])
            c = cases.setdefault(r, {"ratio": r, "sources": []})
            c["sources"].append(f"{src}, k={w['k']}")
    return sorted(cases.values(), key=lambda c: -c["ratio"])
