"""Leaf evidence: a region of motor angles covered by boxes, each closed by one kernel sample.

:func:`cover_region` is how certificates and the guard write down *why* a
region is safe, in a form that a second program can re-check without this
package's kernels or its branch and bound.  The region (a convex polygon,
segment or point in ``(phi_a, phi_b)``, rad) is covered by boxes from
adaptive subdivision of its bounding box; a box is a *leaf* when the public
batched kernel (:func:`~modboat_verify.kernel.clearance.signed_clearance`)
at its centre ``c`` gives a value ``v`` with

``v - kernel_error_bound - allowance - r_max * L1radius > margin``

where ``L1radius = half_width + half_height`` is the largest L1 distance from
``c`` to a point of the box (docs/conventions.md §3: the clearance is Lipschitz with
constant ``r_max`` per angle).  ``allowance`` (m) is extra slack left for the
checker, whose own evaluator has its own, larger error bound; a leaf that
closes here then closes there too.  Boxes that miss the region are dropped;
the leaves' union covers it.

Children share their parent's midpoints exactly (``(lo + hi) / 2`` computed
once), so the union of the leaves is free of float slivers.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .clearance import _check_design, _check_margin, kernel_error_bound, signed_clearance

if TYPE_CHECKING:  # annotations only
    from ..model.design import TailDesign

__all__ = ["Cover", "cover_region", "DEFAULT_ALLOWANCE", "region_geometry"]

#: Slack (m) left for an independent checker with a coarser evaluator (its error bound must stay below this).
DEFAULT_ALLOWANCE = 2e-6
_MIN_HALF = 1e-7  # rad: a box this small that still does not close means the region is not provable here
_PAD = 1e-6  # rad: half-width given to a region's bounding box along an axis where it has none


@dataclasses.dataclass(frozen=True, eq=False)
class Cover:
    """The leaves that close one region, or where closing failed.

    Attributes
    ----------
    closed : bool
        True when every part of the region is covered by closed leaves.
    boxes : ndarray (n, 4), rad
        ``phi_a_lo, phi_b_lo, phi_a_hi, phi_b_hi`` of each leaf.
    points : ndarray (n, 2), rad
        The angles evaluated (the box centres).
    values : ndarray (n,), m
        The kernel's clearance at each point.
    lipschitz : ndarray (n,), m
        ``r_max * L1radius`` of each leaf.
    kernel_error : float, m
    allowance : float, m
    r_max : float, m
    evaluations : int
        Kernel evaluations spent.
    failure : dict or None
        When not closed: ``point_rad``, ``value_m``, ``half_size_rad`` and a ``reason``.
    """

    closed: bool
    boxes: np.ndarray
    points: np.ndarray
    values: np.ndarray
    lipschitz: np.ndarray
    kernel_error: float
    allowance: float
    r_max: float
    evaluations: int
    failure: dict | None

    @property
    def n_leaves(self) -> int:
        return int(len(self.values))


def region_geometry(vertices):
    """The shapely geometry of a convex region given by its vertices (polygon, segment or point)."""
    import shapely

    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    pts = np.unique(v, axis=0)
    if len(pts) == 1:
        return shapely.points(pts[0])
    hull = shapely.multipoints(pts).convex_hull
    return hull


def _boxes_meeting(geom, boxes: np.ndarray) -> np.ndarray:
    import shapely

    if len(boxes) == 0:
        return np.zeros(0, dtype=bool)
    return shapely.intersects(geom, shapely.box(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]))


def _split(boxes: np.ndarray) -> np.ndarray:
    """Halve each box along every side longer than half its longest side (2 or 4 children)."""
    out = []
    w = boxes[:, 2] - boxes[:, 0]
    h = boxes[:, 3] - boxes[:, 1]
    mx = (boxes[:, 0] + boxes[:, 2]) * 0.5
    my = (boxes[:, 1] + boxes[:, 3]) * 0.5
    sx = w * 2.0 > np.maximum(w, h)
    sy = h * 2.0 > np.maximum(w, h)
    both = sx & sy
    only_x = sx & ~sy
    only_y = sy & ~sx
    b = boxes[both]
    if len(b):
        m_x, m_y = mx[both], my[both]
        out += [np.c_[b[:, 0], b[:, 1], m_x, m_y], np.c_[m_x, b[:, 1], b[:, 2], m_y],
                np.c_[b[:, 0], m_y, m_x, b[:, 3]], np.c_[m_x, m_y, b[:, 2], b[:, 3]]]
    b = boxes[only_x]
    if len(b):
        m_x = mx[only_x]
        out += [np.c_[b[:, 0], b[:, 1], m_x, b[:, 3]], np.c_[m_x, b[:, 1], b[:, 2], b[:, 3]]]
    b = boxes[only_y]
    if len(b):
        m_y = my[only_y]
        out += [np.c_[b[:, 0], b[:, 1], b[:, 2], m_y], np.c_[b[:, 0], m_y, b[:, 2], b[:, 3]]]
    return np.vstack(out) if out else np.zeros((0, 4))


def cover_region(design: TailDesign | None, pair: str | tuple[float, float], vertices: ArrayLike, *,
                 margin: float = 0.0, allowance: float = DEFAULT_ALLOWANCE, max_evaluations: int = 2_000_000) -> Cover:
    """Cover a convex region of motor angles with leaves closed by kernel samples.

    Parameters
    ----------
    design : TailDesign or None
    pair : str or (float, float)
        Pair name or offset (m), as for :func:`signed_clearance`.
    vertices : array_like (k, 2), rad
        The region: the convex hull of these points (a polygon, a segment or a point).
    margin : float, m
        Clearance that counts as safe (a leaf's bound must exceed it).
    allowance : float, m
        Extra slack per leaf left for an independent checker (>= 0).
    max_evaluations : int
        Kernel evaluations before giving up (the cover is then not closed).

    Returns
    -------
    Cover

    Raises
    ------
    ValueError
        Non-finite or empty vertices, a negative margin or allowance.

    Examples
    --------
    >>> c = cover_region(None, "horizontal", [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    >>> c.closed, c.n_leaves > 0
    (True, True)
    """
    design = _check_design(design)
    margin = _check_margin(margin)
    if isinstance(allowance, bool) or not isinstance(allowance, (int, float)) or not math.isfinite(allowance) \
            or allowance < 0:
        raise ValueError(f"allowance={allowance!r} must be a finite length >= 0 in m")
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int) or max_evaluations < 1:
        raise ValueError(f"max_evaluations={max_evaluations!r} must be a positive integer")
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) == 0:
        raise ValueError(f"vertices has shape {v.shape}; expected (k, 2) angles in rad with k >= 1")
    if not np.all(np.isfinite(v)):
        raise ValueError("vertices must be finite angles in rad")
    geom = region_geometry(v)
    lo = v.min(axis=0)
    hi = v.max(axis=0)
    for i in range(2):
        if hi[i] - lo[i] < 2 * _PAD:
            mid = 0.5 * (lo[i] + hi[i])
            lo[i], hi[i] = mid - _PAD, mid + _PAD
    err = kernel_error_bound(design)
    r_max = float(design.r_max)
    todo = np.array([[lo[0], lo[1], hi[0], hi[1]]])
    kept = []
    evals = 0
    failure = None
    while len(todo):
        cx = (todo[:, 0] + todo[:, 2]) * 0.5
        cy = (todo[:, 1] + todo[:, 3]) * 0.5
        val = np.asarray(signed_clearance(design, pair, cx, cy), dtype=float).reshape(-1)
        evals += len(todo)
        half = np.maximum(todo[:, 2] - todo[:, 0], todo[:, 3] - todo[:, 1]) * 0.5
        lip = r_max * ((todo[:, 2] - todo[:, 0]) * 0.5 + (todo[:, 3] - todo[:, 1]) * 0.5)
        ok = val - err - allowance - lip > margin
        if ok.any():
            kept.append((todo[ok], np.c_[cx[ok], cy[ok]], val[ok], lip[ok]))
        rest = todo[~ok]
        if len(rest) == 0:
            break
        bad = ~ok
        worst = int(np.argmin(np.where(bad, val, np.inf)))
        # a point of the region where the kernel is not above margin + allowance (less its error) lies in no
        # leaf: a leaf holding it would make the true clearance there exceed margin + allowance
        low = np.nonzero(bad & (val <= margin + allowance - err))[0]
        if len(low):
            inside = low[_points_in(geom, cx[low], cy[low])]
            if len(inside):
                w = int(inside[np.argmin(val[inside])])
                failure = {"reason": (f"the kernel gives clearance {val[w]:.6g} m here, not above margin "
                                      f"{margin:g} m + allowance {allowance:g} m - its error {err:.3g} m"),
                           "point_rad": [float(cx[w]), float(cy[w])], "value_m": float(val[w]),
                           "half_size_rad": float(half[w])}
                break
        if np.any(half[bad] < _MIN_HALF):
            j = int(np.argmin(np.where(bad, half, np.inf)))
            failure = {"reason": f"a box of half-size {half[j]:.3g} rad still does not close",
                       "point_rad": [float(cx[j]), float(cy[j])], "value_m": float(val[j]),
                       "half_size_rad": float(half[j])}
            break
        if evals >= max_evaluations:
            failure = {"reason": f"no cover within {max_evaluations} kernel evaluations",
                       "point_rad": [float(cx[worst]), float(cy[worst])], "value_m": float(val[worst]),
                       "half_size_rad": float(half[worst])}
            break
        children = _split(rest)
        todo = children[_boxes_meeting(geom, children)]
    if kept:
        boxes = np.vstack([k[0] for k in kept])
        points = np.vstack([k[1] for k in kept])
        values = np.concatenate([k[2] for k in kept])
        lips = np.concatenate([k[3] for k in kept])
    else:
        boxes, points, values, lips = np.zeros((0, 4)), np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    return Cover(closed=failure is None, boxes=boxes, points=points, values=values, lipschitz=lips,
                 kernel_error=err, allowance=float(allowance), r_max=r_max, evaluations=evals, failure=failure)


def _points_in(geom, x, y) -> np.ndarray:
    """Which points ``(x, y)`` lie in the (closed) region ``geom``."""
    import shapely

    return np.asarray(shapely.intersects(geom, shapely.points(np.c_[x, y])), dtype=bool)

