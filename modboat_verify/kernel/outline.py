"""Polygon tables of a tail outline, as the clearance kernels consume them.

The outline ``r(delta)`` of docs/conventions.md §3 is piecewise linear in the polar angle, so
each piece is an arc of an Archimedean spiral with positive curvature
(``kappa = (r^2 + 2 r'^2) / (r^2 + r'^2)^{3/2}``): the region is locally convex
everywhere except at knots where the slope ``r'`` increases (reflex knots; the
tent has one, opposite the tip).  We therefore cut the region into *convex
sectors* ``{(rho, delta): delta in [d0, d1], rho <= r(delta)}`` at every
reflex knot and so that no sector spans more than ``max_sector_span`` (pi by
default; the arc holding the tip is cut so the tip lies mid-sector, where
contacts happen).  Each sector is convex: a convex arc closed by two radii
meeting at an angle of at most pi (at exactly pi they form one straight edge
through the centre).  The paper's tent becomes three sectors: the front half
``[-pi/2, pi/2]`` and two back quarters.  Each sector is approximated by its inscribed polygon: the centre plus
arc vertices that include every knot, with the arc pieces subdivided evenly.

Error bound.  On a linear piece, ``p(delta) = r(delta) (cos delta, sin delta)``
has ``|p''| = sqrt(r^2 + 4 r'^2)``, so a chord spanning ``h`` rad lies within
``h^2 / 8 * max|p''|`` of the arc, and on its concave side (inside the
region).  Hence every polygon is contained in its true sector and the true
sector lies within ``chord_error`` of the polygon (Hausdorff).  For two boats
the polygon clearance ``c_poly`` therefore satisfies
``c_true <= c_poly <= c_true + 2 * chord_error`` when the outlines are apart.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from ..model.design import TailDesign

__all__ = ['OutlineTable', 'outline_table']

DEFAULT_CHORD_ERROR = 2.5e-8  # m, per outline; the kernel's bound is twice this plus GJK tolerance
DEFAULT_MAX_SECTOR_SPAN = math.pi  # rad; the tent becomes three sectors, the tip in the middle of one
SUPPORT_BUCKETS = 2048  # per sector: pseudo-angle buckets that start the support search
SUPPORT_SAMPLES = 2048  # per sector; interpolation slack r_max * pi / T = 0.14 mm for the paper's tail


@dataclasses.dataclass(frozen=True, eq=False)
class OutlineTable:
    """Convex-sector polygons of one design's outline, in the tip frame (tip along +x).

    Attributes
    ----------
    sec_off : ndarray (S+1,) int64
        Sector ``s`` owns vertices ``sec_off[s]:sec_off[s+1]`` of ``vx``/``vy``.
    vx, vy : ndarray (M,) float64, m
        Polygon vertices, counter-clockwise per sector, the centre first.
    na : ndarray (M,) float64, rad
        Outward normal angle of edge ``i -> i+1`` (within the sector),
        non-decreasing within each sector (unwrapped).
    pq : ndarray (M,) float64
        Pseudo-angle (a monotone stand-in for atan2, in [0, 4)) of each edge
        normal relative to its sector's first normal; the kernels binary-search it.
    sc : ndarray (S, 2) float64
        Cosine and sine of each sector's first normal angle.
    bc : ndarray (S, 3) float64
        Bounding circle of each sector: centre x, y and radius (m).
    bk : ndarray (S, B) int64
        For pseudo-angle bucket ``b`` (of ``B`` over [0, 4)) of sector ``s``:
        the largest vertex-edge index ``i`` of the sector with
        ``pq[i] <= 4 b / B``; the support search starts there.
    sup : ndarray (S, T) float64, m
        Support function of each sector polygon sampled at tip-frame angles
        ``2 pi t / T``, plus the interpolation slack ``R_s pi / T`` (a support
        function is Lipschitz with the sector's largest radius ``R_s``), so
        ``sup[s, round(theta T / 2 pi) % T]`` bounds the support at ``theta`` from above.
    chord_error : float, m
        Hausdorff distance bound between each true sector and its polygon.
    r_max : float, m
        Largest outline radius (the Lipschitz constant per angle).
    """

    sec_off: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    na: np.ndarray
    pq: np.ndarray
    sc: np.ndarray
    bc: np.ndarray
    sup: np.ndarray
    bk: np.ndarray
    chord_error: float
    r_max: float

    @property
    def n_sectors(self) -> int:
        return len(self.sec_off) - 1

    @property
    def n_vertices(self) -> int:
        return len(self.vx)


def _split_points(kd: np.ndarray, kr: np.ndarray, max_span: float) -> list[float]:
    """Sector boundaries over one turn starting at a reflex knot (or at kd[0]).

    Cuts go at every reflex knot, and the arcs between are split evenly into
    spans of at most ``max_span`` — except that the arc holding the tip (the
    largest radius) is split so the tip lies in the middle of a sector: contacts
    happen at the tip, and one sector there means one GJK run instead of two.
    """
    n = len(kd) - 1  # pieces
    slopes = np.diff(kr) / np.diff(kd)
    reflex = []
    for i in range(n):
        s_in = slopes[i - 1]  # periodic: piece before knot i
        s_out = slopes[i]
        if s_out > s_in + 1e-15:
            reflex.append(kd[i])
    start = reflex[0] if reflex else kd[0]
    cuts = sorted({start + math.fmod(c - start + 4 * math.pi, 2 * math.pi) for c in reflex} | {start})
    cuts.append(start + 2 * math.pi)
    tip = float(kd[int(np.argmax(kr[:-1]))])
    tip = start + math.fmod(tip - start + 4 * math.pi, 2 * math.pi)
    out = [cuts[0]]

    def even(a, b):
        k = max(1, math.ceil((b - a) / max_span - 1e-12))
        for j in range(1, k + 1):
            out.append(a + (b - a) * j / k)

    for a, b in zip(cuts[:-1], cuts[1:]):
        half = 0.5 * max_span
        if a + half < tip < b - half:
            even(a, tip - half)
            even(tip - half, tip + half)
            even(tip + half, b)
        else:
            even(a, b)
    return out


def _pseudo_angle(x, y):
    """Vectorised twin of ``_kernels.pseudo_angle`` (0 along +x, 1 along +y, 2 along -x, 3 along -y)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        q0 = np.where(x + y > 0, y / (x + y), 0.0)
        q1 = 1.0 - x / (y - x)
        q2 = 2.0 - y / (-x - y)
        q3 = 3.0 + x / (x - y)
    return np.where(y >= 0, np.where(x >= 0, q0, q1), np.where(x < 0, q2, q3))


def _radius_periodic(kd, kr, x):
    return np.interp(kd[0] + np.mod(np.asarray(x) - kd[0], 2 * math.pi), kd, kr)


def build_outline_table(
    design: TailDesign,
    *,
    chord_error: float = DEFAULT_CHORD_ERROR,
    max_sector_span: float = DEFAULT_MAX_SECTOR_SPAN,
) -> OutlineTable:
    """Cut a design's outline into convex sector polygons with a stated chord error.

    Parameters
    ----------
    design : TailDesign
    chord_error : float, m
        Target Hausdorff distance between each true sector and its polygon.
    max_sector_span : float, rad
        Largest angular span of one sector (at most pi).
    """
    if not (math.isfinite(chord_error) and chord_error > 0):
        raise ValueError(f"{chord_error=} must be a positive finite length in m")
    if not (0 < max_sector_span <= math.pi):
        raise ValueError(f"{max_sector_span=} must be in (0, pi] rad")
    kd, kr = design.knot_arrays()
    cuts = _split_points(kd, kr, max_sector_span)
    # every knot (shifted into the turn that starts at cuts[0]) must be a vertex
    knots_in_turn = sorted(cuts[0] + math.fmod(k - cuts[0] + 4 * math.pi, 2 * math.pi) for k in kd[:-1])
    xs, ys, offs, bcs = [], [], [0], []
    worst = 0.0
    for a, b in zip(cuts[:-1], cuts[1:]):
        breaks = [a] + [k for k in knots_in_turn if a + 1e-12 < k < b - 1e-12] + [b]
        arc = [a]
        for p, q in zip(breaks[:-1], breaks[1:]):
            rp, rq = _radius_periodic(kd, kr, [p, q])
            slope = (rq - rp) / (q - p)
            c2 = math.sqrt(max(rp, rq) ** 2 + 4 * slope**2)
            h_max = math.sqrt(8 * chord_error / c2)
            m = max(1, math.ceil((q - p) / h_max))
            h = (q - p) / m
            worst = max(worst, h * h / 8 * c2)
            arc.extend(p + (q - p) * np.arange(1, m + 1) / m)
        arc = np.array(arc)
        r = _radius_periodic(kd, kr, arc)
        px = np.concatenate([[0.0], r * np.cos(arc)])
        py = np.concatenate([[0.0], r * np.sin(arc)])
        xs.append(px)
        ys.append(py)
        offs.append(offs[-1] + len(px))
        cx = 0.5 * (px.max() + px.min())
        cy = 0.5 * (py.max() + py.min())
        rad = float(np.max(np.hypot(px - cx, py - cy))) * (1 + 1e-12) + 1e-15
        bcs.append((cx, cy, rad))
    vx = np.concatenate(xs)
    vy = np.concatenate(ys)
    na = np.empty_like(vx)
    pq = np.empty_like(vx)
    sc = np.empty((len(offs) - 1, 2))
    for s in range(len(offs) - 1):
        o, e = offs[s], offs[s + 1]
        ex = np.roll(vx[o:e], -1) - vx[o:e]
        ey = np.roll(vy[o:e], -1) - vy[o:e]
        ang = np.arctan2(ey, ex) - math.pi / 2
        ang = np.unwrap(ang)
        # unwrap can step backwards only through numerical noise on collinear edges
        ang = np.maximum.accumulate(ang)
        if ang[-1] - ang[0] >= 2 * math.pi + 1e-9:
            raise AssertionError("sector polygon is not convex")  # pragma: no cover - construction invariant
        na[o:e] = ang
        rel = ang - ang[0]
        pq[o:e] = np.maximum.accumulate(_pseudo_angle(np.cos(rel), np.sin(rel)))
        sc[s] = (math.cos(ang[0]), math.sin(ang[0]))
    theta = 2 * math.pi * np.arange(SUPPORT_SAMPLES) / SUPPORT_SAMPLES
    ct, st_ = np.cos(theta), np.sin(theta)
    sup = np.empty((len(offs) - 1, SUPPORT_SAMPLES))
    for s in range(len(offs) - 1):
        o, e = offs[s], offs[s + 1]
        h = np.max(np.outer(ct, vx[o:e]) + np.outer(st_, vy[o:e]), axis=1)
        rs = float(np.max(np.hypot(vx[o:e], vy[o:e])))
        sup[s] = h + rs * math.pi / SUPPORT_SAMPLES * (1 + 1e-9) + 1e-15
    bk = np.empty((len(offs) - 1, SUPPORT_BUCKETS), dtype=np.int64)
    starts = 4.0 * np.arange(SUPPORT_BUCKETS) / SUPPORT_BUCKETS
    for s in range(len(offs) - 1):
        o, e = offs[s], offs[s + 1]
        bk[s] = o + np.searchsorted(pq[o:e], starts, side="right") - 1
    return OutlineTable(
        sec_off=np.array(offs, dtype=np.int64),
        vx=vx,
        vy=vy,
        na=na,
        pq=pq,
        sc=sc,
        bc=np.array(bcs, dtype=float),
        sup=sup,
        bk=bk,
        chord_error=float(worst),
        r_max=float(design.r_max),
    )


@functools.lru_cache(maxsize=32)
def outline_table(design: TailDesign) -> OutlineTable:
    """The cached default-resolution :class:`OutlineTable` of a design."""
    return build_outline_table(design)
