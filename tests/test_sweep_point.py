"""A sweep point, checked the cheap way: it agrees with certify, its budget never says safe, its memo changes nothing.

The verdicts and bounds of a sweep point (a 256 x 256 field, X under one
motor model, identical regions searched once, a budget of kernel
evaluations) are judged against certify's own obligation checks (the
1024 x 1024 field, every region searched), and witnesses and bounds against
the shapely reference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modboat_verify.kernel.checker import kernel_error_bound
from modboat_verify.kernel.reference import reference_clearance
from modboat_verify.model.design import TailDesign
from modboat_verify.proof.obligations import _x_cases, obligation_d, obligation_h, obligation_v
from modboat_verify.design_tools.parameters import apply_parameters
from modboat_verify.proof.regions import EvaluationBudget, _check_regions, horizontal_regions
from modboat_verify.design_tools.sweep_point import check_obligation, evaluate_point

PAPER = TailDesign.modboat()
EPS = kernel_error_bound(PAPER)


def _task(values, obligations=("H", "V", "D", "X"), *, margin=0.0, transition="synchronized", **extra):
    return {"design": PAPER.to_sections(), "name": "modboat", "margin_m": margin, "values": values,
            "obligations": list(obligations), "tol_m": 1e-4, "transition": transition, **extra}


# safe, H and X failing, V failing (a large wake ratio), a margin H cannot keep, a round-ish tail near contact
CASES = [
    ({"r_p": 0.015}, "synchronized"),
    ({"r_p": 0.015, "theta_w": 0.9}, "synchronized"),
    ({"gamma(2)": 3.2}, "synchronized"),
    ({"margin_mm": 5.0}, "synchronized"),
    ({"r_p": 0.012, "theta_w": 0.66}, "independent"),
    ({"r_p": 0.018, "theta_w": 0.64}, "equal-speed"),
]


def _certify_rows(values, transition):
    """What certify computes for the same design: its obligation functions, at certify's tolerances."""
    design, margin = apply_parameters(PAPER, 0.0, values)
    h = obligation_h(design, margin=margin, tol=1e-6)
    v = obligation_v(design, margin=margin, tol=1e-6)
    d = obligation_d(design, margin=margin, tol=1e-6)
    xh, xlb, (_k, _reg, xres, _c), _rows = _x_cases(design, transition, margin, 1e-5)
    return design, margin, {
        "H": (h.holds, h.min_clearance_m, h.least_found_m),
        "V": (v.holds, v.min_clearance_m, v.least_found_m),
        "D": (d.holds, d.min_clearance_m, d.least_found_m),
        "X": (xh, xlb, xres.least_found),
    }


@pytest.mark.slow
@pytest.mark.parametrize("values, transition", CASES, ids=[f"{v}-{t}" for v, t in CASES])
def test_a_sweep_point_agrees_with_certify(values, transition):
    """Same verdict per obligation, and the two brackets of the least clearance overlap (each lower bound at most
    the other's least value found, plus the kernel's error); every witness is a contact shapely confirms."""
    p = evaluate_point(_task(values, transition=transition))
    design, margin, cert = _certify_rows(values, transition)
    assert p["verdict"] == ("safe" if all(c[0] for c in cert.values()) else "unsafe")
    for oid, (holds, lb, least) in cert.items():
        row = p["obligations"][oid]
        assert row["holds"] == holds and not row.get("undecided"), oid
        if "lower_bound_m" in row and least is not None:
            assert row["lower_bound_m"] <= least + EPS + 1e-12, oid
        if "least_found_m" in row and math.isfinite(lb):
            assert lb <= row["least_found_m"] + EPS + 1e-12, oid
        if not holds:
            w = row["witness"]
            assert reference_clearance(design, w["pair"], w["phi_a_rad"], w["phi_b_rad"]) <= margin + 1e-4, oid
            assert oid in p["failed"]


def test_a_safe_point_bound_is_below_a_dense_reference_sample_of_the_jumps():
    """X at the paper's design under synchronized motors: the point's certified bound against shapely on a dense
    sample of every jump region (convex hulls of the boundary sets)."""
    from modboat_verify.proof.regions import transition_regions

    p = evaluate_point(_task({"r_p": 0.015}, ("X",)))
    lb = p["obligations"]["X"]["lower_bound_m"]
    rng = np.random.default_rng(3)
    worst = math.inf
    for reg in transition_regions(PAPER, kind="horizontal", transition="synchronized"):
        v = np.asarray(reg["vertices"])
        w = rng.dirichlet(np.ones(len(v)), 12)  # points of the hull: convex combinations of its vertices
        for a, b in w @ v:
            worst = min(worst, reference_clearance(PAPER, "horizontal", float(a), float(b)))
    assert p["verdict"] == "safe" and lb <= worst + 1e-4


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(budget=st.integers(0, 60_000), rp=st.sampled_from([0.010, 0.0125, 0.015, 0.0175]),
       tw=st.sampled_from([0.62, 0.7, 0.78, 0.9]))
def test_a_budget_never_turns_into_safe(budget, rp, tw):
    """Whatever the budget, the answer is the full answer or undecided; safe with a budget only where the
    full search proves it, unsafe only with a witness."""
    small = evaluate_point(_task({"r_p": rp, "theta_w": tw}, ("H",), max_evaluations=budget))
    full = evaluate_point(_task({"r_p": rp, "theta_w": tw}, ("H",)))
    if full["verdict"] == "invalid":
        assert small["verdict"] == "invalid"
        return
    assert small["verdict"] in (full["verdict"], "undecided")
    assert small["evaluations"] <= budget + 64  # a search overruns its cap by a box's corners at most
    if small["verdict"] == "undecided":
        assert small["undecided"] == ["H"] and small["obligations"]["H"]["holds"] is False


def test_a_contact_along_a_whole_curve_is_never_safe():
    """r_p = 0: round tails of radius r_t at pitch 2 r_t touch wherever they face each other, so at margin 0 the
    clearance sits at the margin; no budget proves it safe, and this one ends undecided or with a witness."""
    p = evaluate_point(_task({"r_p": 0.0}, ("H",), max_evaluations=50_000))
    assert p["verdict"] in ("undecided", "unsafe")
    if p["verdict"] == "undecided":
        assert "lower_bound_m" not in p["obligations"]["H"] or p["obligations"]["H"]["lower_bound_m"] <= EPS


def test_regions_met_after_the_budget_are_undecided():
    b = EvaluationBudget(0)
    holds, lb, worst, results = _check_regions(PAPER, "horizontal", horizontal_regions(PAPER), margin=0.0, tol=1e-4,
                                               field_n=256, budget=b)
    assert not holds and lb == -math.inf and b.skipped == 8
    assert all(r.status == "undecided" and r.lower_bound == -math.inf for _, r in results)
    with pytest.raises(ValueError, match="max_evaluations"):
        EvaluationBudget(-1)


def test_the_memo_changes_no_bit():
    """The shared-region memo (X's jump sets contain H's squares) gives exactly what searching again gives."""
    design, margin = apply_parameters(PAPER, 0.0, {"r_p": 0.015, "theta_w": 0.9})
    memo = {}
    with_memo = {o: check_obligation(o, design, margin=margin, tol=1e-4, transition="synchronized",
                                     budget=EvaluationBudget(10**8), memo=memo) for o in "HX"}
    without = {o: check_obligation(o, design, margin=margin, tol=1e-4, transition="synchronized",
                                   budget=EvaluationBudget(10**8)) for o in "HX"}
    assert with_memo == without
    assert memo  # and it was used


@pytest.mark.parametrize("values, transition", CASES[:5], ids=[f"{v}-{t}" for v, t in CASES[:5]])
def test_deciding_only_gives_the_same_verdicts(values, transition):
    """What the hints ask (stop at the first witness, no bounds tightened) decides as the full check does."""
    fast = evaluate_point(_task(values, transition=transition, decide_only=True))
    full = evaluate_point(_task(values, transition=transition))
    assert fast["verdict"] == full["verdict"]
    for oid, row in full["obligations"].items():
        assert fast["obligations"][oid]["holds"] == row["holds"], oid


def test_an_inadmissible_point_is_reported_at_once():
    p = evaluate_point(_task({"r_p": 0.025, "theta_w": 0.3}))
    assert p["verdict"] == "invalid" and p["evaluations"] == 0 and "radius" in p["reason"]
