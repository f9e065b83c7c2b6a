"""Claim B: the largest safe amplitude ratio of a column pair, ``gamma_max``, by bisection on the rigorous checker."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from ..kernel.checker import region_min
from ..kernel.clearance import _check_design, _check_margin, signed_clearance
from .regions import _hull, _ratio_cases, wedge_region
from .results import _PI, PAPER_GAMMA_MAX, Finding, ObligationResult, _bound, _reference

if TYPE_CHECKING:  # annotations only
    from ..model.design import TailDesign

__all__ = ['gamma_max', 'obligation_b', 'gamma_max_text']


# Per-step kernel budget of the bisection: a step that cannot decide within it counts as a contact,
# which only moves the bracket down (the safe end stays proven); it bounds the cost of steps whose
# trajectories graze the collision set at micrometres.
_BISECT_EVALS = 20_000


def _fan_piece(a_max: float, lo: float, hi: float, front_larger: bool) -> list[tuple[float, float]]:
    """Offsets swept by column trajectories whose ratio lies in [lo, hi] (lo >= 1): a thin triangle."""
    if front_larger:
        return [(0.0, 0.0), (a_max, a_max / lo), (a_max, a_max / hi)]
    return [(0.0, 0.0), (a_max / lo, a_max), (a_max / hi, a_max)]


def _fan_safe(design, lo, hi, a_max, margin, centres, front_larger=False):
    """Are all column trajectories with ratios in [lo, hi] (and their mirror halves) clear of the margin?"""
    for p0 in centres:
        s = 1.0 if p0 == 0.0 else -1.0
        tri = _fan_piece(a_max, lo, hi, front_larger and p0 == _PI)
        for half in (1, -1):
            reg = _hull([(p0 + s * half * u, p0 + s * half * v) for u, v in tri])
            r = region_min(design, "vertical", reg, margin=margin, tol=math.inf, stop_at_witness=True,
                           max_evaluations=_BISECT_EVALS)
            if r.status != "safe":
                return False, r
    return True, None


def _wedge_safe(design, lo, hi, margin, centre):
    for half in (1, -1):
        reg = wedge_region(hi, centre=centre, half=half, low_slope=lo)
        r = region_min(design, "vertical", reg, margin=margin, tol=math.inf, stop_at_witness=True,
                       max_evaluations=_BISECT_EVALS)
        if r.status != "safe":
            return False, r
    return True, None


def _first_contact(piece_safe, start: float, upper: float, precision: float):
    """Least ratio at which the trajectories first touch, given piece_safe(lo, hi) for the ratios in [lo, hi].

    The union of trajectories up to a ratio grows with it, so the predicate is
    monotone; each step only checks the new sliver [lo, mid] (the part up to
    lo is already proven), which keeps the regions thin.
    """
    ok, r = piece_safe(start, start)
    if not ok:
        return None, [None, start], r, True
    ok, r = piece_safe(start, upper)
    if ok:
        return None, [upper, None], None, False
    lo, hi, w = start, upper, r
    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        ok, r = piece_safe(lo, mid)
        if ok:
            lo = mid
        else:
            hi, w = mid, r
    return lo, [lo, hi], w, False


def gamma_max_text(value: float | None, bracket=None) -> str:
    """``gamma_max`` as words: the ratio, or what a missing one means (never "none").

    Parameters
    ----------
    value : float or None
        The certified-safe end of the bracket; None when there is none.
    bracket : [lo, hi], optional
        ``[upper, None]``: no ratio up to ``upper`` touches; ``[None, start]``:
        the pair touches already at ``start``.

    Examples
    --------
    >>> gamma_max_text(2.19612), gamma_max_text(None, [64.0, None]), gamma_max_text(None, [None, 1.0])
    ('2.1961', 'no contact at any ratio up to 64', 'touching already at ratio 1')
    """
    if value is not None:
        return f"{value:.4f}"
    lo, hi = (list(bracket) + [None, None])[:2] if bracket is not None else (None, None)
    if lo is not None and hi is None:
        return f"no contact at any ratio up to {lo:g}"
    if lo is None and hi is not None:
        return f"touching already at ratio {hi:g}"
    return "no contact within the ratios searched"


def gamma_max(design: TailDesign | None = None, *, margin: float = 0.0, capped: bool = True, precision: float = 1e-4,
              upper: float = 64.0, centre: str = "forward", front_larger_reverse: bool = False) -> dict:
    """The least wake ratio at which a column pair first touches, by bisection.

    Parameters
    ----------
    design : TailDesign or None
    margin : float, m
    capped : bool
        True: the fan of :func:`column_regions` (both amplitudes clipped to
        ``A_max``), both centrelines.  False: the paper's construction, the
        union of lines through the centreline point with slopes from the
        start value up to gamma, uncapped, inside the square of half-side pi
        (:func:`wedge_region`).
    precision : float
        Width of the final bracket.
    upper : float
        Largest ratio searched; if even it is safe the result is ``None``
        (no ratio up to ``upper`` makes the pair touch).
    centre : {"forward", "reverse"}
        Uncapped only: the centreline point (0, 0) (the paper's figure, slopes
        from 0) or (pi, pi) (slopes from 1).
    front_larger_reverse : bool
        Capped only: the front boat of a reverse column has the larger
        amplitude (claim R).

    Returns
    -------
    dict
        ``gamma_max`` (the certified-safe end of the bracket, or None),
        ``bracket`` [safe, first unsafe-or-undecided], ``precision``,
        ``touches_at_start``, ``witness_rad`` (first contact at the upper end)
        and ``method``.  Every ratio up to ``bracket[0]`` is proven safe; at
        ``bracket[1]`` the kernel found a contact (or could not decide).

    Examples
    --------
    >>> g = gamma_max(capped=False, precision=1e-2)
    >>> 2.1 < g["gamma_max"] < 2.3
    True
    """
    design = _check_design(design)
    margin = _check_margin(margin)
    if isinstance(precision, bool) or not isinstance(precision, (int, float)) or not 0 < precision < 1:
        raise ValueError(f"precision={precision!r} must be in (0, 1)")
    if centre not in ("forward", "reverse"):
        raise ValueError(f"centre={centre!r} must be 'forward' or 'reverse'")
    a_max = design.amplitude_max
    if capped:
        def piece(lo, hi):
            return _fan_safe(design, lo, hi, a_max, margin, (0.0, _PI), front_larger_reverse)
        start = 1.0
        how = "fan: triangles (0,0),(A/g,A),(A,A) and mirror about each centreline, A = A_max"
    else:
        c = (0.0, 0.0) if centre == "forward" else (_PI, _PI)
        start = 0.0 if centre == "forward" else 1.0

        def piece(lo, hi):
            return _wedge_safe(design, lo, hi, margin, c)
        how = (f"wedge: lines through ({'0, 0' if centre == 'forward' else 'pi, pi'}) with slopes in [{start:g}, g], "
               "amplitudes uncapped, inside the square of half-side pi")
    g, bracket, w, at_start = _first_contact(piece, start, float(upper), float(precision))
    out = {"gamma_max": g, "bracket": bracket, "precision": precision, "method": how,
           "touches_at_start": at_start, "witness_rad": None if w is None else [float(v) for v in w.witness],
           "witness_status": None if w is None else w.status}
    if g is None and not at_start:
        out["note"] = f"no contact up to ratio {upper:g}"
    return out


def obligation_b(design=None, *, margin: float = 0.0, precision: float = 1e-4) -> ObligationResult:
    """Claim B (App. B): gamma_max, uncapped and capped, and every gamma in use below it.

    Examples
    --------
    >>> r = obligation_b(precision=1e-2)
    >>> r.holds, round(r.details["gamma_max"]["capped"], 1)
    (True, 2.8)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    unc = gamma_max(design, margin=margin, capped=False, precision=precision)
    unc_rev = gamma_max(design, margin=margin, capped=False, precision=precision, centre="reverse")
    cap = gamma_max(design, margin=margin, capped=True, precision=precision)
    used = _ratio_cases(design)
    g_used = max(c["ratio"] for c in used)
    g_cap = cap["gamma_max"]
    capped_bracket_hi = cap["bracket"][1]
    holds = cap["touches_at_start"] is False and (g_cap is None or g_used < g_cap)
    findings = []
    gu = unc["gamma_max"]
    if gu is not None and abs(gu - PAPER_GAMMA_MAX) > max(precision, 0.05):
        # what margin reproduces the paper's number: the least clearance over the wedge up to 1.9
        reg_min = min(
            region_min(design, "vertical", wedge_region(PAPER_GAMMA_MAX, half=h), tol=1e-6).lower_bound for h in (1, -1)
        )
        if reg_min > margin:
            verdict = (f"at slope {PAPER_GAMMA_MAX} the lines still clear by {reg_min * 1000:.2f} mm, so the paper's "
                       f"value is conservative for this design (it matches a margin of about {reg_min * 1000:.1f} mm)")
        else:
            how = "already touch" if reg_min <= 0 else "come closer than the margin"
            verdict = (f"at slope {PAPER_GAMMA_MAX} the lines {how} (least clearance {reg_min * 1000:.2f} mm, "
                       f"margin {margin * 1000:g} mm), so the paper's value is not safe for this design: keep every "
                       f"gamma below {gu:.4f}")
        findings.append(
            Finding(
                "B",
                f"gamma_max for the paper's construction is {gu:.4f} (margin {margin * 1000:g} mm), not about "
                f"{PAPER_GAMMA_MAX}: {verdict}. " + (f"With the amplitude cap the first contact moves to gamma = {g_cap:.4f}."
                                                   if g_cap is not None else "With the amplitude cap: "
                                                   f"{gamma_max_text(None, cap['bracket'])}."),
                {"gamma_max_uncapped": gu, "gamma_max_capped": g_cap, "paper_gamma_max": PAPER_GAMMA_MAX,
                 "clearance_at_paper_gamma_m": reg_min, "witness_uncapped_rad": unc["witness_rad"]},
            )
        )
    if unc_rev["touches_at_start"]:
        findings.append(
            Finding(
                "B",
                "The paper's construction assumes the centreline point (0, 0). About the reverse centreline (pi, pi) "
                "the uncapped lines touch at every slope >= 1: amplitudes near pi bring the front tail back to 0 "
                "while the rear one points forward. Only the amplitude cap keeps reverse columns safe.",
                {"witness_rad": unc_rev["witness_rad"]},
            )
        )
    elif unc_rev["gamma_max"] is not None and gu is not None and unc_rev["gamma_max"] < gu - precision:
        findings.append(
            Finding(
                "B",
                f"About the reverse centreline (pi, pi) the paper's uncapped construction first touches at gamma = "
                f"{unc_rev['gamma_max']:.4f}, below the forward value {gu:.4f}.",
                {"gamma_max_uncapped_reverse": unc_rev["gamma_max"], "witness_rad": unc_rev["witness_rad"]},
            )
        )
    w = None
    if cap["witness_rad"] is not None:
        a, b = cap["witness_rad"]
        w = {"pair": "vertical", "region": f"fan at ratio {capped_bracket_hi:.6g}", "phi_a_rad": a, "phi_b_rad": b,
             "clearance_m": float(signed_clearance(design, "vertical", a, b)),
             "clearance_reference_m": _reference(design, "vertical", a, b)}
    return ObligationResult(
        id="B",
        claim=(
            "A column pair's phase trajectories are lines of slope gamma through the centreline point; they first "
            "touch the collision set at gamma_max, and every gamma the design uses is below it."
        ),
        holds=holds,
        safety=True,
        proven=True,
        min_clearance_m=None,
        least_found_m=None,
        witness=w,
        method=f"bisection to precision {precision:g} on convex unions of trajectories (region_min, stop at witness)",
        bound=_bound(design, margin, math.inf, None),
        details={
            "gamma_max": {"uncapped": gu, "capped": g_cap, "uncapped_reverse": unc_rev["gamma_max"]},
            "uncapped": unc,
            "uncapped_reverse": unc_rev,
            "capped": cap,
            "largest_ratio_in_use": g_used,
            "ratios_in_use": used,
            "paper_gamma_max": PAPER_GAMMA_MAX,
        },
        findings=tuple(findings),
        seconds=time.perf_counter() - t0,
    )
