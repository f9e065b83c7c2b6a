"""Bands about the ideal motor paths: the angles phase-locked motors with skew can visit.

The ``phase-locked`` motor model (docs/model.md) is the paper's Assumption 1
with the timing errors hardware has:

- at a cycle change every motor slews at the same rate ``s`` (rad/s) from its
  cycle-boundary angle to the next cycle's start, and the boats start the
  change up to ``sigma`` (s) apart (start skew);
- within a cycle a boat's waveform clock may run up to ``delta`` (s) off the
  others' (clock offset): it follows ``phi0 + A cos(w (t - delta_i)) cos(phi0)``.

Both turn the ideal paths into bands, and the checker proves bands that are
convex polygons covering them:

*Start skew.*  Boat ``a`` has moved ``u = clamp(s (t - t_a), 0, |da|)``, boat
``b`` ``v = clamp(s (t - t_b), 0, |db|)``, with ``|t_a - t_b| <= sigma``.
Clamping is 1-Lipschitz, so ``v`` is within ``s sigma`` of the value
``clamp(s (t - t_a), 0, |db|)`` that the zero-skew (equal-speed) path has at
the same ``u``, and ``u`` within ``s sigma`` of the equal-speed value at the
same ``v``: every skewed point is an equal-speed point shifted by at most
``s sigma`` along *either* axis.  The cover shifts along the axis of the motor
with the longer move (that leaves the axis leg of the path a segment).

*Clock offset at a change.*  A boat whose cycle ends up to ``delta`` later
than the other's is still on its old cycle, within
``A_max (1 - cos(w delta))`` of its boundary angle, while the other starts to
move: a shift of that size along each axis (needs ``w delta <= pi / 2``).

*Clock offset within a cycle.*  ``|cos(theta) - cos(theta - w delta)| <= w delta``,
so with boat ``a`` as the reference clock, boat ``b``'s angle is within
``A_b w delta`` of the one it would have in phase.

Each motor moves monotonically from where its change starts, so a jump stays
in the box its start and end span, grown by ``d`` on every side for a boat on
a late clock (still on its old cycle, up to ``d`` short of its boundary angle,
when its change starts): the per-jump covers are clipped to that grown box.
The obligations' covers are clipped to the box of the two boundary sets,
which holds those points already (a cycle's angles lie between its
centreline and its boundary angle).  Angles are unwrapped motor angles, rad.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["minkowski_box", "clip_to_box", "skew_widths", "phase_deviation"]

#: added to every band width (rad) so that the rounding of ``v +- w`` never moves a cover vertex inwards
_WIDTH_PAD = 1e-12


def phase_deviation(design, clock_offset_s: float) -> float:
    """Largest ``|cos(w t) - cos(w (t - delta))|`` over every admissible period: ``w_max delta``, at most 2.

    ``w_max = 2 pi / period_min_s`` (the shortest admissible period moves the
    waveform fastest).
    """
    w = 2.0 * math.pi / design.period_min_s
    return min(2.0, w * float(clock_offset_s))


def skew_widths(design, start_skew_s: float, clock_offset_s: float) -> tuple[float, float]:
    """``(long, short)`` half-widths (rad) of the band about an equal-speed jump.

    ``long = s sigma + d`` along the axis of the motor with the longer move,
    ``short = d`` along the other, with ``d = A_max (1 - cos(w_max delta))``.

    Raises
    ------
    ValueError
        A negative or non-finite skew, a design without a slew rate, or
        ``w_max delta > pi / 2`` (a boat a quarter cycle behind is not a
        clock offset the covers hold for).
    """
    sigma = float(start_skew_s)
    delta = float(clock_offset_s)
    if not (math.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"start_skew_s={start_skew_s!r} must be a finite time >= 0 (s)")
    if not (math.isfinite(delta) and delta >= 0):
        raise ValueError(f"clock_offset_s={clock_offset_s!r} must be a finite time >= 0 (s)")
    if design.slew_rate is None:
        raise ValueError("the phase-locked model needs the design's [motors] slew_rate_rad_per_s")
    wd = 2.0 * math.pi / design.period_min_s * delta
    if wd > math.pi / 2:
        raise ValueError(f"clock_offset_s={clock_offset_s!r} is more than a quarter of the shortest period "
                         f"({design.period_min_s / 4:g} s)")
    d = design.amplitude_max * (1.0 - math.cos(wd))
    return design.slew_rate * sigma + d, d


def minkowski_box(poly, wa: float, wb: float) -> np.ndarray:
    """Convex hull of a convex polygon (or segment, or point) swept by the box ``[-wa, wa] x [-wb, wb]``.

    Widths are padded by ``1e-12`` rad so that the rounded vertices contain
    the exact sum.  Returns the hull counter-clockwise (at most ``k + 4``
    vertices for ``k`` input vertices).
    """
    p = np.asarray(poly, dtype=float).reshape(-1, 2)
    if wa == 0.0 and wb == 0.0:
        return _hull(p)
    wa = wa + _WIDTH_PAD if wa > 0 else 0.0
    wb = wb + _WIDTH_PAD if wb > 0 else 0.0
    pts = [(x + sx * wa, y + sy * wb) for x, y in p for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)]
    return _hull(pts)


def clip_to_box(poly, box) -> np.ndarray:
    """A convex polygon cut to the axis-aligned box ``(x0, y0, x1, y1)`` (Sutherland-Hodgman).

    Intersection points are rounded; callers that need containment of the
    exact cut give the region a vertex slack (``slack_rad``).  Returns an
    empty array when nothing is left.
    """
    pts = [tuple(map(float, v)) for v in np.asarray(poly, dtype=float).reshape(-1, 2)]
    x0, y0, x1, y1 = (float(v) for v in box)
    if len(pts) <= 2:  # a segment or a point: clip it as a segment
        return _clip_segment(pts, x0, y0, x1, y1)
    for axis, bound, keep_le in ((0, x1, True), (0, x0, False), (1, y1, True), (1, y0, False)):
        out = []
        n = len(pts)
        for k in range(n):
            cur, nxt = pts[k], pts[(k + 1) % n]
            cin = cur[axis] <= bound if keep_le else cur[axis] >= bound
            nin = nxt[axis] <= bound if keep_le else nxt[axis] >= bound
            if cin:
                out.append(cur)
            if cin != nin:
                t = (bound - cur[axis]) / (nxt[axis] - cur[axis])
                q = [cur[0] + t * (nxt[0] - cur[0]), cur[1] + t * (nxt[1] - cur[1])]
                q[axis] = bound
                out.append((q[0], q[1]))
        pts = out
        if not pts:
            return np.zeros((0, 2))
    return _hull(pts)


def _clip_segment(pts, x0, y0, x1, y1) -> np.ndarray:
    (ax, ay), (bx, by) = pts[0], pts[-1]
    t0, t1 = 0.0, 1.0
    for p, q in ((-(bx - ax), ax - x0), (bx - ax, x1 - ax), (-(by - ay), ay - y0), (by - ay, y1 - ay)):
        if p == 0.0:
            if q < 0:
                return np.zeros((0, 2))
            continue
        r = q / p
        if p < 0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
    if t0 > t1:
        return np.zeros((0, 2))
    a = (ax + t0 * (bx - ax), ay + t0 * (by - ay))
    b = (ax + t1 * (bx - ax), ay + t1 * (by - ay))
    return _hull([a, b])


def _hull(points) -> np.ndarray:
    """Convex hull (counter-clockwise, no repeated points) of a few 2-D points; degenerate hulls allowed."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float).reshape(-1, 2)})
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]
    if len(hull) < 2:
        hull = [pts[0], pts[-1]]
    return np.array(hull, dtype=float)
