"""Drag by projection and allocation: P f = b, linearity, column sign sharing in floats (App. A)."""

from __future__ import annotations


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import modboat_verify.model.allocation as allocation_mod
from modboat_verify import ControlError, Lattice, TailDesign, allocate, drag_coefficients, structural_matrix
from modboat_verify.model.allocation import drag_at_width
from modboat_verify.testing.strategies import lattices, wrenches

PAPER_C_L = [2.48, 4.67, 7.00, 9.75, 13.7]
PAPER_C_R = [0.00040, 0.00650, 0.0320, 0.107, 0.307]

lattice_and_wrench = lattices(min_columns=2).flatmap(lambda lat: wrenches(lat).map(lambda w: (lat, w)))


def _column_bits_equal(lat, f) -> bool:
    for col in lat.columns:
        vals = {np.float64(f[lat.index_of(b)]).tobytes() for b in col}
        if len(vals) > 1:
            return False
    return True


# ------------------------------------------------------------------ drag
@pytest.mark.parametrize("n", range(1, 6))
def test_parallel_drag_is_the_table(n):
    d = drag_coefficients(Lattice.from_ascii("#" * n))
    assert (d.c_l, d.c_r) == (PAPER_C_L[n - 1], PAPER_C_R[n - 1])
    assert not d.extrapolated


@pytest.mark.parametrize(
    "name, w_l, w_r", [("L", 2, 4), ("4LT", 2, 3), ("4LW", 3, 3), ("T", 3, 3), ("square", 2, 2), ("P", 2, 3)]
)
def test_drag_by_projection(name, w_l, w_r):
    d = drag_coefficients(Lattice.from_file(name), TailDesign.modboat())
    assert (d.width_l, d.width_r) == (w_l, w_r)
    assert d.c_l == PAPER_C_L[w_l - 1] and d.c_r == PAPER_C_R[w_r - 1]


def test_drag_extrapolation_is_flagged_continuous_and_growing():
    six = drag_coefficients(Lattice.from_ascii("######"))
    assert six.c_l_extrapolated and six.c_r_extrapolated and six.extrapolated
    assert six.to_dict()["extrapolated"] is True
    tall = drag_coefficients(Lattice.from_ascii("\n".join(["##"] * 6)))
    assert not tall.c_l_extrapolated and tall.c_r_extrapolated
    # C_L: linear growth with the LS slope of the table; C_R: quadratic fit anchored at the last entry.
    slope = np.polyfit(np.arange(1, 6), PAPER_C_L, 1)[0]
    assert six.c_l == pytest.approx(13.7 + slope)
    prev_l, prev_r = 13.7, 0.307
    for w in range(6, 12):
        c_l, _ = drag_at_width(PAPER_C_L, w, degree=1)
        c_r, _ = drag_at_width(PAPER_C_R, w, degree=2)
        assert c_l > prev_l and c_r > prev_r
        prev_l, prev_r = c_l, c_r
    r = [drag_at_width(PAPER_C_R, w, degree=2)[0] for w in (6, 7, 8)]
    q = np.polyfit(np.arange(1, 6), PAPER_C_R, 2)[0]
    assert r[2] - 2 * r[1] + r[0] == pytest.approx(2 * q)


def test_drag_extrapolation_never_decreases():
    c, ext = drag_at_width([3.0, 2.0, 1.0], 5, degree=1)  # a falling table must not fall further
    assert ext and c == 1.0
    c, ext = drag_at_width([1.0, 4.0], 3, degree=2)  # too short for a quadratic: a n^2 through 0
    assert ext and c > 4.0


def test_drag_at_width_rejects_bad_arguments():
    with pytest.raises(ValueError, match="width=0"):
        drag_at_width(PAPER_C_L, 0, degree=1)
    with pytest.raises(ValueError, match="degree=3"):
        drag_at_width(PAPER_C_L, 2, degree=3)


# ------------------------------------------------------------------ allocation
def test_structural_matrix():
    lat = Lattice.from_file("L")
    P = structural_matrix(lat)
    assert P.shape == (2, 5)
    assert P[0].tolist() == [1.0] * 5 and P[1].tolist() == lat.x.tolist()


def test_allocation_matches_the_paper_pseudo_inverse():
    lat = Lattice.from_file("P")
    P = structural_matrix(lat)
    b = np.array([0.03, -0.004])
    ref = P.T @ np.linalg.solve(P @ P.T, b)
    assert np.allclose(allocate(lat, b), ref, rtol=1e-12, atol=1e-15)


def test_one_column_lattice_is_refused():
    with pytest.raises(ControlError, match="one column wide"):
        allocate(Lattice.from_ascii("#\n#"), (1.0, 0.0))


@pytest.mark.parametrize(
    "wrench, match",
    [
        ((float("nan"), 0.0), "surge force=nan"),
        ((0.0, float("inf")), "yaw torque=inf"),
        ((1.0, 2.0, 3.0), r"shape \(3,\)"),
        (1.0, r"shape \(\)"),
        ("ab", "must be two numbers"),
        ((True, False), "real numbers"),
        (("a", "b"), "real numbers"),
        ((1e308, 1e308), "too large"),
    ],
)
def test_bad_wrench_raises_value_error_naming_it(wrench, match):
    with pytest.raises(ValueError, match=match):
        allocate(Lattice.from_file("parallel-2"), wrench)


@given(lattice_and_wrench)
def test_p_f_equals_b(lw):
    """Catches a wrong formula for the force line (e.g. a missing Sum x term)."""
    lat, w = lw
    f = allocate(lat, w)
    P = structural_matrix(lat)
    scale = np.abs(P) @ np.abs(f) + np.abs(w) + 1e-300
    assert np.all(np.abs(P @ f - w) <= 1e-12 * scale)


@given(lattice_and_wrench)
def test_column_sign_sharing_bitwise(lw):
    """App. A in floating point: equal x -> bitwise-equal force -> equal centreline, even for column-zeroing wrenches."""
    lat, w = lw
    f = allocate(lat, w)
    assert _column_bits_equal(lat, f)


@given(lattices(min_columns=2), wrenches(adversarial=False), wrenches(adversarial=False),
       st.floats(-10, 10, allow_nan=False))
def test_allocation_is_linear(lat, w1, w2, s):
    """Catches any nonlinearity (clipping, abs) slipped into allocation."""
    f1, f2 = allocate(lat, w1), allocate(lat, w2)
    f12 = allocate(lat, w1 + s * w2)
    scale = np.abs(f1) + abs(s) * np.abs(f2) + 1e-18
    assert np.all(np.abs(f12 - (f1 + s * f2)) <= 1e-9 * scale)


def test_zeroing_a_column_keeps_its_signs_shared():
    lat = Lattice.from_file("L")
    P = structural_matrix(lat)
    xc = lat.x[0]
    for c in np.linspace(-1, 1, 41):
        w = P @ P.T @ np.array([-c * xc, c])
        f = allocate(lat, w)
        assert _column_bits_equal(lat, f)
        assert abs(f[0]) < 1e-12


def _pinv_allocate(lattice, wrench):
    w = allocation_mod.check_wrench(wrench)
    return np.linalg.pinv(structural_matrix(lattice)) @ w


def test_planted_pinv_allocation_breaks_column_sign_sharing(monkeypatch):
    """The suite must catch a general pinv product: on column-zeroing wrenches it splits a column's bits and signs."""
    monkeypatch.setattr(allocation_mod, "allocate", _pinv_allocate)
    broken_bits = broken_sign = 0
    rng = np.random.default_rng(1)
    for name in ("L", "P", "U", "T", "4LT", "4LW", "square", "3L"):
        lat = Lattice.from_file(name)
        P = structural_matrix(lat)
        for col in lat.columns:
            if len(col) < 2:
                continue
            xc = lat.x[lat.index_of(col[0])]
            for c in rng.normal(size=40) * 0.05:
                w = P @ P.T @ np.array([-c * xc, c])
                f = allocation_mod.allocate(lat, w)
                if not _column_bits_equal(lat, f):
                    broken_bits += 1
                idx = [lat.index_of(b) for b in col]
                if len({bool(v >= 0) for v in f[idx]}) > 1:
                    broken_sign += 1
    assert broken_bits > 0 and broken_sign > 0


@pytest.mark.slow  # about 8-10 s
def test_pinv_property_fails_under_hypothesis(monkeypatch):
    """Run the column-sharing property itself against the planted pinv: Hypothesis must find a counterexample."""
    from hypothesis import find

    monkeypatch.setattr(allocation_mod, "allocate", _pinv_allocate)

    def breaks(lw):
        lat, w = lw
        return not _column_bits_equal(lat, allocation_mod.allocate(lat, w))

    lat, w = find(lattice_and_wrench, breaks, settings=settings(max_examples=2000, database=None))
    assert breaks((lat, w))


# ------------------------------------------------------------------ a batch of wrenches at once
@settings(max_examples=60, deadline=None)
@given(lattices(min_columns=2), st.data())
def test_allocate_many_is_allocate_bit_for_bit(lat, data):
    """Each row of the batched allocation, and of the amplitudes computed from it, has exactly the bits of the
    one-wrench path (the configuration sweep checks the controller's own commands)."""
    from modboat_verify.model.allocation import allocate_many
    from modboat_verify.model.controller import amplitudes_for_forces

    design = TailDesign.modboat()
    ws = data.draw(st.lists(wrenches(lat), min_size=1, max_size=12))
    # wrenches that zero a column's force (the signed-zero and sign-flip cases of App. A)
    x0 = float(lat.x[0])
    n, sx, sxx = float(lat.n), float(np.sum(lat.x)), float(np.sum(np.square(lat.x)))
    ws = [np.asarray(w, dtype=float) for w in ws] + [np.array([n * -x0 + sx, sx * -x0 + sxx]), np.zeros(2),
                                                     np.array([-0.0, 0.0])]
    many = allocate_many(lat, np.array(ws))
    one = np.array([allocate(lat, w) for w in ws])
    assert many.tobytes() == one.tobytes()
    phi0, amp = amplitudes_for_forces(lat, design, many)
    for i, f in enumerate(one):
        p1, a1 = amplitudes_for_forces(lat, design, f)
        assert phi0[i].tobytes() == p1.tobytes() and amp[i].tobytes() == a1.tobytes()
    for rule in ("thrust", "none"):
        _, amp2 = amplitudes_for_forces(lat, design, many, wake_rule=rule, wake_direction="travel")
        a2 = np.array([amplitudes_for_forces(lat, design, f, wake_rule=rule, wake_direction="travel")[1] for f in one])
        assert amp2.tobytes() == a2.tobytes()


def test_allocate_many_refuses_bad_wrenches():
    from modboat_verify.model.allocation import allocate_many

    lat = Lattice.from_file("L")
    for bad in ([1.0, 2.0], [[1.0, 2.0, 3.0]], [[1.0, np.nan]], [[True, False]], [["a", "b"]]):
        with pytest.raises(ValueError, match="wrench"):
            allocate_many(lat, bad)
    with pytest.raises(ValueError, match="overflow"):
        allocate_many(lat, [[1e308, 1e308]])
    with pytest.raises(ControlError):
        allocate_many(Lattice.from_ascii("#\n#"), [[1.0, 0.0]])
