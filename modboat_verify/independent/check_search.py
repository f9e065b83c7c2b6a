"""The checker's own branch and bound: proving a region safe without anyone's leaves.

Where a log holds no proof for a command the guard released (a safe stop,
a rejection, or a record edited after the fact), the checker does not take
the guard's word: :func:`prove_region` covers the region with boxes of its
own and closes each on its own polygons,

    d(point) - 2 e - r_max * L1radius > margin,

exactly the test :func:`~.check_proof.check_leaves` applies to a leaf.  A
box centre inside the region where the polygons' distance is at most the
margin is a contact (the polygons are inscribed, so the true clearance there
is at most their distance): the region is refuted.  A region neither proven
nor refuted within the budget is not proven.
"""

from __future__ import annotations

import numpy as np
import shapely

from .check_outline import polygon_distance

__all__ = ["prove_region", "SEARCH_BUDGET"]

#: box evaluations :func:`prove_region` may spend on one region
SEARCH_BUDGET = 200_000


def prove_region(d, outline, kind: str, geom, margin: float, *, budget: int = SEARCH_BUDGET,
                 finer=()) -> tuple[str, dict]:
    """Prove ``geom`` (a shapely geometry in angle space, rad: a polygon, a union of them, a segment) safe for ``kind``.

    A box that does not close on ``outline`` but would close on polygons of a
    smaller error (its Lipschitz term below the margin's distance less the
    error of the ``finer`` outline, coarsest first) is evaluated on those
    before it is split.

    Returns
    -------
    (status, figures)
        ``status`` is ``proven``, ``contact`` (a point of the region where the
        checker's clearance is at most the margin; ``figures["witness"]``) or
        ``undecided`` (the budget ran out); ``figures`` also holds
        ``evaluations`` and ``least_bound_m``.
    """
    err = 2.0 * outline.chord_error + 1e-12
    x0, y0, x1, y1 = geom.bounds
    boxes = np.array([[x0, y0, x1, y1]], dtype=float)
    used = 0
    least = np.inf
    off = d.offset(kind)
    while len(boxes):
        if used + len(boxes) > budget:
            return "undecided", {"evaluations": used, "least_bound_m": None}
        cx = 0.5 * (boxes[:, 0] + boxes[:, 2])
        cy = 0.5 * (boxes[:, 1] + boxes[:, 3])
        dist = polygon_distance(outline, off, cx, cy)
        used += len(boxes)
        lip = d.r_max * (0.5 * (boxes[:, 2] - boxes[:, 0]) + 0.5 * (boxes[:, 3] - boxes[:, 1]))
        lower = dist - err - lip
        closed = lower > margin
        for fine in finer:
            f_err = 2.0 * fine.chord_error + 1e-12
            # a box whose centre is nearly clear: the coarse polygons' error, not the box, keeps it open
            try_ = np.nonzero(~closed & (dist - f_err - lip > margin))[0]
            if not len(try_):
                continue
            f_dist = polygon_distance(fine, off, cx[try_], cy[try_])
            used += len(try_)
            f_lower = f_dist - f_err - lip[try_]
            ok = f_lower > margin
            closed[try_[ok]] = True
            lower[try_[ok]] = f_lower[ok]
        if closed.any():
            least = min(least, float(lower[closed].min()))
        open_ = np.nonzero(~closed)[0]
        if not len(open_):
            break
        near = open_[dist[open_] <= margin]
        if len(near):
            inside = shapely.covers(geom.buffer(1e-12), shapely.points(cx[near], cy[near]))
            if inside.any():
                j = int(near[np.nonzero(inside)[0][0]])
                return "contact", {"evaluations": used, "least_bound_m": None,
                                   "witness": (float(cx[j]), float(cy[j])), "clearance_m": float(dist[j])}
        b = boxes[open_]
        mx = 0.5 * (b[:, 0] + b[:, 2])
        my = 0.5 * (b[:, 1] + b[:, 3])
        wide = (b[:, 2] - b[:, 0]) > 0
        tall = (b[:, 3] - b[:, 1]) > 0
        if not (wide | tall).all():  # a point that does not close cannot be split: not proven
            return "undecided", {"evaluations": used, "least_bound_m": None}
        parts = []
        for lo_x, hi_x, lo_y, hi_y, sel in (
                (b[:, 0], mx, b[:, 1], my, wide & tall), (mx, b[:, 2], b[:, 1], my, wide & tall),
                (b[:, 0], mx, my, b[:, 3], wide & tall), (mx, b[:, 2], my, b[:, 3], wide & tall),
                (b[:, 0], mx, b[:, 1], b[:, 3], wide & ~tall), (mx, b[:, 2], b[:, 1], b[:, 3], wide & ~tall),
                (b[:, 0], b[:, 2], b[:, 1], my, ~wide & tall), (b[:, 0], b[:, 2], my, b[:, 3], ~wide & tall)):
            parts.append(np.c_[lo_x, lo_y, hi_x, hi_y][sel])
        nb = np.vstack(parts)
        pad = 1e-12  # rad: a box of zero width (a segment's) is tested as a thin one, never dropped for its shape
        keep = shapely.intersects(shapely.box(nb[:, 0] - pad, nb[:, 1] - pad, nb[:, 2] + pad, nb[:, 3] + pad), geom)
        boxes = nb[keep]
    return "proven", {"evaluations": used, "least_bound_m": None if least == np.inf else least}
