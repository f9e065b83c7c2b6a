"""The independent reference: the same clearance computed with shapely.

Slow and obviously right.  Each outline is densely polygonised straight from
the design's radius function (``n`` vertices evenly spaced in angle, plus every
knot), placed and turned with plain trigonometry, and handed to GEOS:

- apart: ``shapely.distance`` of the two polygons;
- overlapping: minus the *deepest boundary intrusion*: the largest distance
  from a vertex of one polygon that lies inside the other to the other's
  boundary.  This is a different quantity from the kernel's sector
  penetration depth; the two agree in sign (and both vanish at first contact),
  which is all the differential tests compare on overlapping pairs.

Its own error: the polygons are inscribed, so when apart the reference
over-reports by at most ``2 * chord_error(n)`` (see :func:`reference_error_bound`).
Nothing here shares code with the kernel beyond ``TailDesign.radius``.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from ..model.design import TailDesign
from .clearance import pair_offset

__all__ = ['reference_polygon', 'reference_clearance', 'reference_error_bound']

DEFAULT_VERTICES = 2880


def _angles(design: TailDesign, n: int) -> np.ndarray:
    base = np.linspace(-math.pi, math.pi, n, endpoint=False)
    knots = np.array([k[0] for k in design.knots])
    return np.unique(np.concatenate([base, knots[knots < math.pi]]))


def reference_polygon(design: TailDesign, phi: float, centre=(0.0, 0.0), n: int = DEFAULT_VERTICES):
    """Shapely polygon of one boat's bottom body at motor angle ``phi`` (rad), centre in m."""
    delta = _angles(design, n)
    r = design.radius(delta)
    psi = phi - math.pi / 2.0
    x = centre[0] + r * np.cos(delta + psi)
    y = centre[1] + r * np.sin(delta + psi)
    return shapely.Polygon(np.column_stack([x, y]))


def _intrusion(p, q) -> float:
    """Largest distance from a vertex of p inside q to q's boundary."""
    pts = shapely.points(np.asarray(p.exterior.coords)[:-1])
    inside = shapely.contains_xy(q, np.asarray(p.exterior.coords)[:-1, 0], np.asarray(p.exterior.coords)[:-1, 1])
    if not inside.any():
        return 0.0
    return float(np.max(shapely.distance(pts[inside], q.exterior)))


def reference_clearance(design, pair, phi_a: float, phi_b: float, n: int = DEFAULT_VERTICES) -> float:
    """Signed clearance (m) by shapely; see the module docstring for the negative side.

    Examples
    --------
    >>> round(reference_clearance(None, "vertical", 0.0, 0.0) * 1000, 1)
    39.4
    """
    design = TailDesign.modboat() if design is None else design
    dx, dy = pair_offset(design, pair)
    for name, v in (("phi_a", phi_a), ("phi_b", phi_b)):
        if not math.isfinite(float(v)):
            raise ValueError(f"{name}={v!r} must be finite (rad)")
    a = reference_polygon(design, float(phi_a), (0.0, 0.0), n)
    b = reference_polygon(design, float(phi_b), (dx, dy), n)
    if not shapely.intersects(a, b):
        return float(shapely.distance(a, b))
    depth = max(_intrusion(a, b), _intrusion(b, a))
    return -depth


def reference_error_bound(design=None, n: int = DEFAULT_VERTICES) -> float:
    """Bound (m) on how much the reference over-reports the true clearance when apart.

    A chord spanning ``h`` rad of a piece with slope ``s`` lies within
    ``h^2/8 * sqrt(r_max^2 + 4 s^2)`` of the arc; two outlines.
    """
    design = TailDesign.modboat() if design is None else design
    delta = _angles(design, n)
    gaps = np.diff(np.concatenate([delta, [delta[0] + 2 * math.pi]]))
    kd, kr = design.knot_arrays()
    s_max = float(np.max(np.abs(np.diff(kr) / np.diff(kd))))
    return 2.0 * float(np.max(gaps)) ** 2 / 8.0 * math.sqrt(design.r_max**2 + 4 * s_max**2)
