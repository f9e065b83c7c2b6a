"""The regions the checker proves for phase-locked motors with skew (convex polygons in (phi_a, phi_b), rad).

They are the ideal regions of :mod:`.regions` widened into bands
(:mod:`modboat_verify.kernel.bands` derives the widths):

- :func:`phase_locked_transition_regions`: each leg of each piece of the
  equal-speed jump set, swept by the box of half-widths ``(long, short)``
  (:func:`~modboat_verify.kernel.bands.skew_widths`), cut to the bounding box
  of the two boundary sets (every jump stays in the box its ends span);
- :func:`horizontal_band_regions`: H's squares with boat ``b``'s coordinate
  extended by ``A_max e`` to the other side of the centreline
  (``e = w_max delta``, boat ``a`` the reference clock);
- :func:`column_band_regions`: V's fans swept by ``A_max e`` along the rear
  boat's axis, cut to the angles the rear boat can hold in that half-cycle.

With zero skew they are the equal-speed, H and V regions themselves.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernel.bands import clip_to_box, minkowski_box, phase_deviation, skew_widths
from ..kernel.clearance import _check_design
from .regions import _VERTEX_SLACK, _phase_locked_regions, column_regions, horizontal_regions
from .results import _check_amax

__all__ = ["phase_locked_transition_regions", "horizontal_band_regions", "column_band_regions"]


def phase_locked_transition_regions(design=None, *, kind: str = "horizontal", ratio: float = 1.0,
                                    a_max: float | None = None, front_larger_reverse: bool = False,
                                    start_skew_s: float | None = None,
                                    clock_offset_s: float | None = None) -> list[dict]:
    """Convex regions covering every angle a phase-locked cycle change of one pair can pass through.

    Parameters
    ----------
    design : TailDesign or None
        Needs a slew rate (``[motors] slew_rate_rad_per_s``).
    kind, ratio, a_max, front_larger_reverse
        As for :func:`~modboat_verify.proof.regions.transition_regions`.
    start_skew_s, clock_offset_s : float or None, s
        The tolerances to cover; default the design's declared ones.

    Returns
    -------
    list of dict with ``label``, ``vertices`` (k <= 8, 2) rad, ``from``, ``to``, ``slack_rad``
    """
    design = _check_design(design)
    sigma = design.start_skew_s if start_skew_s is None else start_skew_s
    delta = design.clock_offset_s if clock_offset_s is None else clock_offset_s
    if sigma is None or delta is None:
        raise ValueError("transition='phase-locked' needs start_skew_s and clock_offset_s (the design declares "
                         "none: give them, or declare them in [motors])")
    return _phase_locked_regions(design, kind, float(ratio), a_max, bool(front_larger_reverse),
                                 *skew_widths(design, sigma, delta))


def horizontal_band_regions(design=None, *, clock_offset_s: float, a_max: float | None = None) -> list[dict]:
    """H's eight squares widened for a clock offset (boat ``b``'s angle up to ``A_max e`` past its centreline).

    Returns
    -------
    list of dict as :func:`~modboat_verify.proof.regions.horizontal_regions` (``vertices`` (4, 2), rad)
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    e = phase_deviation(design, clock_offset_s)
    if e > 1.0:
        raise ValueError(f"clock_offset_s={clock_offset_s!r} is more than 1 / w_max "
                         f"({design.period_min_s / (2 * math.pi):.4g} s); the cover assumes w_max delta <= 1")
    out = []
    for reg in horizontal_regions(design, a_max=amax):
        p0a, p0b = reg["phi0"]
        sa, sb = (1.0 if p0a == 0.0 else -1.0), (1.0 if p0b == 0.0 else -1.0)
        h = reg["half"]
        # signed offsets (u, v) = (A_a c, A_b c'), c in h [0, 1], |c - c'| <= e: the square, and where c' has
        # the other sign (so |c| < e), |v| <= A (e - |c|) <= A e - |u|: the triangle below the u axis. Their
        # union is not convex, so they are two regions.
        for part, uv in (("square", [(0.0, 0.0), (amax, 0.0), (amax, amax), (0.0, amax)]),
                         ("past the centreline", [(0.0, 0.0), (amax * e, 0.0), (0.0, -amax * e)])):
            verts = minkowski_box([(p0a + sa * h * u, p0b + sb * h * v) for u, v in uv], 0.0, 0.0)
            out.append({**reg, "label": reg["label"] + f", {part}, clock offset {clock_offset_s * 1e3:.4g} ms",
                        "vertices": verts, "slack_rad": _VERTEX_SLACK, "group": reg["label"] + f", {part}"})
    return out


def column_band_regions(design=None, ratio: float = 1.0, *, clock_offset_s: float, phi0: float = 0.0,
                        a_max: float | None = None, front_larger: bool = False) -> list[dict]:
    """V's fans swept along the rear boat's axis by ``A_max e`` for a clock offset, cut to its range.

    Returns
    -------
    list of dict as :func:`~modboat_verify.proof.regions.column_regions`
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    e = min(2.0, phase_deviation(design, clock_offset_s))
    s = 1.0 if phi0 == 0.0 else -1.0
    out = []
    for reg in column_regions(design, ratio, phi0=phi0, a_max=amax, front_larger=front_larger):
        band = minkowski_box(reg["vertices"], 0.0, amax * e)
        # rear angle phi0 + s A c' with c' in [-min(e, 1), 1] on the half cos(wt) >= 0 (mirrored for the other)
        lo_u, hi_u = -amax * min(e, 1.0), amax
        ends = sorted((phi0 + s * reg["half"] * lo_u, phi0 + s * reg["half"] * hi_u))
        band = clip_to_box(band, (-np.inf, ends[0], np.inf, ends[1]))
        out.append({**reg, "label": reg["label"] + f", clock offset {clock_offset_s * 1e3:.4g} ms",
                    "vertices": band, "slack_rad": _VERTEX_SLACK, "group": reg["label"]})
    return out

