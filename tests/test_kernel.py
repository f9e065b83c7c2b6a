"""The clearance kernel's API, its stated error bound and Lipschitz constant, and metamorphic properties.

Expected values are independent of the kernel: hand geometry (a disc-shaped
tail has clearance ``|offset| - 2 R``), the paper's numbers typed from docs/conventions.md §3,
and symmetries of the plane (swapping the boats, turning everything by one
angle, mirroring a symmetric tail, scaling).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, note
from hypothesis import strategies as st

from modboat_verify import (
    PAIRS,
    TailDesign,
    collides,
    collision_map,
    kernel_error_bound,
    lipschitz_constant,
    pair_offset,
    signed_clearance,
    warmup,
)

PI = math.pi
R_T, R_P, THETA_W = 0.0762, 0.015, 0.62  # docs/conventions.md §3, the paper's tail
R_MAX = R_T + R_P
PITCH = 2 * R_T
EPS_PAPER = kernel_error_bound(TailDesign.modboat())

angles = st.floats(-2 * PI, 2 * PI, allow_nan=False)
pair_names = st.sampled_from(sorted(PAIRS))


def disc_design(radius: float) -> TailDesign:
    """A tail whose outline is a disc (constant radius): the clearance is known in closed form."""
    return TailDesign.piecewise_linear([(-PI, radius), (PI, radius)], name=f"disc-{radius}")


# ---------------------------------------------------------------- API


def test_scalars_in_float_out():
    c = signed_clearance(None, "vertical", 0.1, -0.2)
    assert type(c) is float
    assert type(collides(None, "vertical", 0.1, -0.2)) is bool
    assert type(signed_clearance(None, "vertical", np.float64(0.1), np.array(0.3))) is float


def test_arrays_broadcast():
    a = np.linspace(-PI, PI, 3)[:, None]
    b = np.linspace(-1, 1, 4)[None, :]
    c = signed_clearance(None, "horizontal", a, b)
    assert c.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert c[i, j] == signed_clearance(None, "horizontal", float(a[i, 0]), float(b[0, j]))
    k = collides(None, "horizontal", a, b, margin=0.01)
    assert k.shape == (3, 4) and k.dtype == bool
    assert signed_clearance(None, "vertical", [0.0, 1.0], 0.5).shape == (2,)
    assert signed_clearance(None, "vertical", np.zeros((2, 0)), 0.0).shape == (2, 0)


def test_shapes_that_do_not_broadcast_raise():
    with pytest.raises(ValueError, match="broadcast"):
        signed_clearance(None, "vertical", np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="broadcast"):
        collides(None, "vertical", np.zeros(3), np.zeros(4))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, [0.0, math.nan], np.array([[1.0], [math.inf]])])
@pytest.mark.parametrize("fn", [signed_clearance, collides], ids=["signed_clearance", "collides"])
def test_non_finite_angles_raise(fn, bad):
    with pytest.raises(ValueError, match="phi_a"):
        fn(None, "vertical", bad, 0.0)
    with pytest.raises(ValueError, match="phi_b"):
        fn(None, "vertical", 0.0, bad)


@pytest.mark.parametrize(
    "bad",
    [
        "abc",
        "1.0",
        np.array(["1.0"]),
        True,
        None,
        {"a": 1},
    ],
)
def test_non_numeric_angles_raise(bad):
    with pytest.raises(ValueError):
        signed_clearance(None, "vertical", bad, 0.0)


@pytest.mark.parametrize("pair", ["Vertical", "up", "", "diagonal", "horizontal "])
def test_unknown_pair_raises(pair):
    with pytest.raises(ValueError, match="unknown"):
        signed_clearance(None, pair, 0.0, 0.0)
    with pytest.raises(ValueError, match="unknown"):
        collides(None, pair, 0.0, 0.0)
    with pytest.raises(ValueError, match="unknown"):
        collision_map(None, pair, n=4)


@pytest.mark.parametrize(
    "offset",
    [(0.0, 0.0), (math.nan, 0.1), (0.1, math.inf), ("0.1", 0.0), (True, 0.1), (0.1,), (0.1, 0.2, 0.3), 3.0, None],
    ids=["zero", "nan", "inf", "string", "bool", "one", "three", "scalar", "none"],
)
def test_bad_offset_raises(offset):
    with pytest.raises(ValueError):
        signed_clearance(None, offset, 0.0, 0.0)
    with pytest.raises(ValueError):
        collides(None, offset, 0.0, 0.0)


@pytest.mark.parametrize("margin", [-0.001, math.nan, math.inf, "0", True])
def test_bad_margin_raises(margin):
    with pytest.raises(ValueError, match="margin"):
        collides(None, "vertical", 0.0, 0.0, margin=margin)
    with pytest.raises(ValueError, match="margin"):
        collision_map(None, "vertical", n=4, margin=margin)


def test_design_must_be_a_design():
    with pytest.raises(TypeError, match="TailDesign"):
        signed_clearance("modboat", "vertical", 0.0, 0.0)


def test_named_pairs_are_spec_offsets(paper_design):
    # docs/conventions.md §3: the second boat's centre relative to the first's, pitch 2 r_t
    expected = {
        "vertical": (0.0, -PITCH),
        "horizontal": (PITCH, 0.0),
        "diagonal-right": (PITCH, -PITCH),
        "diagonal-left": (-PITCH, -PITCH),
    }
    assert set(PAIRS) == set(expected)
    rng = np.random.default_rng(7)
    a, b = rng.uniform(-PI, PI, (2, 200))
    for name, off in expected.items():
        assert pair_offset(paper_design, name) == pytest.approx(off)
        np.testing.assert_array_equal(signed_clearance(paper_design, name, a, b), signed_clearance(paper_design, off, a, b))


def test_none_means_the_paper_design(paper_design):
    assert signed_clearance(None, "vertical", 0.3, 2.0) == signed_clearance(paper_design, "vertical", 0.3, 2.0)


def test_warmup_runs():
    warmup()


# ---------------------------------------------------------------- values known in closed form


@pytest.mark.parametrize("radius", [0.05, 0.07, 0.076])
@pytest.mark.parametrize("pair", sorted(PAIRS))
def test_disc_tail_clearance_is_centre_distance_minus_two_radii(radius, pair):
    d = disc_design(radius)
    eps = kernel_error_bound(d)
    dx, dy = pair_offset(d, pair)
    true = math.hypot(dx, dy) - 2 * radius  # > 0 for these radii
    rng = np.random.default_rng(11)
    a, b = rng.uniform(-PI, PI, (2, 500))
    c = signed_clearance(d, pair, a, b)
    # stated bound (clearance.py): when apart, true <= value <= true + kernel_error_bound
    assert np.all(c >= true - 1e-12), float(np.min(c - true))
    assert np.all(c <= true + eps), float(np.max(c - true))


def test_disc_tail_overlap_is_negative():
    d = disc_design(0.09)  # two discs of 0.09 m at 0.1524 m overlap by 27.6 mm
    c = signed_clearance(d, "horizontal", np.linspace(-PI, PI, 50), 0.3)
    assert np.all(c < 0)
    # the magnitude is a lower bound on the separating translation (2 R - d for discs)
    assert np.all(-c <= 2 * 0.09 - PITCH + kernel_error_bound(d))


def test_paper_tips_meeting_overlap_and_tips_away_are_apart():
    # horizontal: left tip to +x (phi = +pi/2), right tip to -x (phi = -pi/2); tips overlap by 2 r_max - 2 r_t
    assert signed_clearance(None, "horizontal", PI / 2, -PI / 2) < 0
    assert -signed_clearance(None, "horizontal", PI / 2, -PI / 2) <= 2 * R_MAX - PITCH + EPS_PAPER
    # tips pointing away from each other leave at least 2 r_t - 2 r(pi) ... i.e. clearly apart
    assert signed_clearance(None, "horizontal", -PI / 2, PI / 2) > 0.1
    # vertical: front tip rearward (phi_a = 0) and rear tip forward (phi_b = pi) overlap (docs/conventions.md §2 angles)
    assert signed_clearance(None, "vertical", 0.0, PI) < 0
    assert signed_clearance(None, "vertical", PI, 0.0) > 0.1


# ---------------------------------------------------------------- collides is the same predicate


@given(a=angles, b=angles, pair=pair_names, margin=st.sampled_from([0.0, 1e-4, 1e-3, 0.01, 0.03]))
def test_collides_equals_clearance_at_most_margin(a, b, pair, margin):
    """Catches a fast path whose early exit decides differently from the full clearance."""
    assert collides(None, pair, a, b, margin=margin) == (signed_clearance(None, pair, a, b) <= margin)


def test_collides_equals_clearance_at_most_margin_batched():
    rng = np.random.default_rng(3)
    a, b = rng.uniform(-PI, PI, (2, 100_000))
    for pair in PAIRS:
        c = signed_clearance(None, pair, a, b)
        for margin in (0.0, 0.002, 0.02):
            np.testing.assert_array_equal(collides(None, pair, a, b, margin=margin), c <= margin)


def test_collides_near_the_boundary():
    """Pairs bisected onto the contact boundary, where an early exit is most likely to go wrong."""
    rng = np.random.default_rng(5)
    a = rng.uniform(-1.0, 1.0, 400)
    lo = np.full_like(a, 0.0)  # vertical: phi_b = 0 leaves room, phi_b = pi is in contact for |phi_a| <= 1 rad
    hi = np.full_like(a, PI)
    assert np.all(signed_clearance(None, "vertical", a, lo) > 0)
    assert np.all(signed_clearance(None, "vertical", a, hi) < 0)
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        inside = signed_clearance(None, "vertical", a, mid) <= 0
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    # GJK stops at a 1e-12 m gap (part of kernel_error_bound); with rounding and warm starts, values within
    # about 1.4e-12 m of the margin have been seen to go either way, which the error bound covers
    gjk_tol = 1e-11
    for b in (lo, hi, 0.5 * (lo + hi)):
        c = signed_clearance(None, "vertical", a, b)
        assert np.all(np.abs(c) < 1e-9)
        hit = collides(None, "vertical", a, b)
        decided = np.abs(c) > gjk_tol
        np.testing.assert_array_equal(hit[decided], c[decided] <= 0)


def test_batch_context_changes_a_value_by_at_most_1e_11_m():
    """Each pair's clearance, alone or in a batch, agrees to about GJK's stopping gap (warm starts differ)."""
    rng = np.random.default_rng(8)
    a, b = rng.uniform(-PI, PI, (2, 300))
    batch = signed_clearance(None, "vertical", a, b)
    alone = np.array([signed_clearance(None, "vertical", float(x), float(y)) for x, y in zip(a, b)])
    np.testing.assert_allclose(batch, alone, rtol=0, atol=1e-11)
    np.testing.assert_array_equal(signed_clearance(None, "vertical", a, b), batch)  # deterministic


# ---------------------------------------------------------------- the stated bounds


def test_error_bound_and_lipschitz_constant_of_the_paper_design(paper_design):
    assert 0 < kernel_error_bound(paper_design) <= 1e-7  # clearance.py states about 5e-8 m
    assert kernel_error_bound(None) == kernel_error_bound(paper_design)
    assert lipschitz_constant(paper_design) == pytest.approx(R_MAX)  # docs/conventions.md §3: r_max per angle
    assert lipschitz_constant(None) == lipschitz_constant(paper_design)


@given(
    a=angles,
    b=angles,
    da=st.floats(-0.2, 0.2),
    db=st.floats(-0.2, 0.2),
    pair=pair_names,
)
def test_clearance_is_lipschitz_with_r_max(a, b, da, db, pair):
    """Catches a kernel jump (a missed sector pair, a wrong branch) or a constant too small to cover it."""
    lip = lipschitz_constant(None)
    eps = kernel_error_bound(None)
    c1 = signed_clearance(None, pair, a, b)
    c2 = signed_clearance(None, pair, a + da, b + db)
    note(f"c1={c1}, c2={c2}, step={abs(da) + abs(db)}")
    assert abs(c2 - c1) <= lip * (abs(da) + abs(db)) + 2 * eps


# A tail with a spike: its flanks are almost radial, so turning it sweeps them sideways at
# nearly r_max per rad, and the clearance's slope comes close to the Lipschitz constant.
SPIKE = TailDesign.piecewise_linear([(-PI, 0.03), (-0.06, 0.03), (0.0, 0.09), (0.06, 0.03), (PI, 0.03)])


@pytest.mark.parametrize("design", [None, SPIKE], ids=["paper", "spike"])
@pytest.mark.parametrize("pair", ["vertical", "horizontal"])
def test_lipschitz_constant_is_needed_and_sufficient_on_dense_samples(pair, design):
    """The largest slope seen is at most r_max; for the spiked tail it exceeds r_t, so r_t would be caught.

    (The paper's tent turns its steepest flank at only r_p / theta_w = 24 mm/rad, far below r_max.)
    """
    rng = np.random.default_rng(17)
    a, b = rng.uniform(-PI, PI, (2, 100_000))
    h = 1e-3
    lip = lipschitz_constant(design)
    slack = 2 * kernel_error_bound(design) / h
    c = signed_clearance(design, pair, a, b)
    slope = np.maximum(
        np.abs(signed_clearance(design, pair, a + h, b) - c), np.abs(signed_clearance(design, pair, a, b + h) - c)
    ) / h
    assert slope.max() <= lip + slack
    if design is SPIKE:
        assert slope.max() > R_T + slack  # the lever arm really reaches beyond r_t


@given(a=angles, b=angles, pair=pair_names)
def test_kernel_never_under_reports_a_disc_design(a, b, pair):
    """Catches a violated error bound: inscribed polygons must never report less than the true distance."""
    d = disc_design(0.072)
    true = math.hypot(*pair_offset(d, pair)) - 0.144
    c = signed_clearance(d, pair, a, b)
    assert true - 1e-12 <= c <= true + kernel_error_bound(d)


# ---------------------------------------------------------------- metamorphic properties

offsets = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)).filter(lambda o: math.hypot(*o) > 0.02)


@given(off=offsets, a=angles, b=angles)
def test_swapping_the_boats_with_the_mirrored_offset(off, a, b):
    """Catches an asymmetry between the first and the second boat (e.g. a pose applied to one only)."""
    c = signed_clearance(None, off, a, b)
    swapped = signed_clearance(None, (-off[0], -off[1]), b, a)
    assert swapped == pytest.approx(c, abs=2 * EPS_PAPER)


@given(off=offsets, a=angles, b=angles, t=angles)
def test_turning_both_boats_and_the_offset(off, a, b, t):
    """Catches a frame error: the clearance cannot depend on how the pair is oriented in the plane."""
    ct, stt = math.cos(t), math.sin(t)
    turned = (ct * off[0] - stt * off[1], stt * off[0] + ct * off[1])
    c = signed_clearance(None, off, a, b)
    assert signed_clearance(None, turned, a + t, b + t) == pytest.approx(c, abs=2 * EPS_PAPER)


@given(a=angles, b=angles)
def test_named_pairs_are_quarter_turns_of_each_other(a, b):
    """vertical is horizontal turned by -pi/2; diagonal-left is diagonal-right turned by -pi/2."""
    assert signed_clearance(None, "vertical", a, b) == pytest.approx(
        signed_clearance(None, "horizontal", a + PI / 2, b + PI / 2), abs=2 * EPS_PAPER
    )
    assert signed_clearance(None, "diagonal-left", a, b) == pytest.approx(
        signed_clearance(None, "diagonal-right", a + PI / 2, b + PI / 2), abs=2 * EPS_PAPER
    )


@given(off=offsets, a=angles, b=angles)
def test_mirror_image_of_a_symmetric_tail(off, a, b):
    """Reflecting x -> -x maps phi -> -phi and (dx, dy) -> (-dx, dy); the tent is symmetric, so c is unchanged."""
    c = signed_clearance(None, off, a, b)
    assert signed_clearance(None, (-off[0], off[1]), -a, -b) == pytest.approx(c, abs=2 * EPS_PAPER)


@given(s=st.floats(0.5, 3.0), a=angles, b=angles, pair=pair_names)
def test_scaling_the_design_scales_the_clearance(s, a, b, pair):
    """Catches a hidden length constant in the kernel (a tolerance or size that does not scale)."""
    big = TailDesign.modboat().replace(tail={"r_t": R_T * s, "r_p": R_P * s})
    c = signed_clearance(None, pair, a, b)
    tol = kernel_error_bound(big) + s * EPS_PAPER
    assert signed_clearance(big, pair, a, b) == pytest.approx(s * c, abs=tol)


@given(a=angles, b=angles)
def test_angles_are_2pi_periodic(a, b):
    c = signed_clearance(None, "vertical", a, b)
    assert signed_clearance(None, "vertical", a + 2 * PI, b - 2 * PI) == pytest.approx(c, abs=2 * EPS_PAPER)


# ---------------------------------------------------------------- diagonal neighbours (claim D)


def test_diagonal_neighbours_never_come_within_their_margin():
    # docs/conventions.md §5 D: each outline lies in its r_max disc and diagonal centres are 2 sqrt(2) r_t apart
    bound = 2 * math.sqrt(2) * R_T - 2 * R_MAX  # 33.1 mm for the paper's design
    assert bound > 0.033
    for pair in ("diagonal-right", "diagonal-left"):
        m = collision_map(None, pair, n=512)
        assert m.clearance.min() >= bound - EPS_PAPER
        assert not m.contact.any()
        assert not collides(None, pair, m.phi[:, None], m.phi[None, :], margin=0.03).any()
        # and the bound is nearly reached (both tips pointing at each other along the diagonal)
        assert m.clearance.min() <= bound + 1e-3


@given(a=angles, b=angles, pair=st.sampled_from(["diagonal-right", "diagonal-left"]))
def test_diagonal_clearance_at_any_angles(a, b, pair):
    assert signed_clearance(None, pair, a, b) >= 2 * math.sqrt(2) * R_T - 2 * R_MAX - EPS_PAPER


# ---------------------------------------------------------------- the collision map


def test_collision_map_grid_and_orientation():
    n = 64
    m = collision_map(None, "vertical", n=n)
    assert m.phi.shape == (n,) and m.clearance.shape == (n, n)
    np.testing.assert_allclose(np.diff(m.phi), 2 * PI / n)
    assert m.phi[-1] == pytest.approx(PI) and m.phi[0] > -PI
    rng = np.random.default_rng(2)
    for i, j in rng.integers(0, n, (40, 2)):
        # the grid kernel may round differently from the pointwise one in the last bits
        assert m.clearance[i, j] == pytest.approx(signed_clearance(None, "vertical", m.phi[i], m.phi[j]), abs=1e-13)
    # rows are phi_a (front), columns phi_b (rear): front tip rearward + rear tip forward is contact
    i0 = int(np.argmin(np.abs(m.phi)))
    ipi = int(np.argmin(np.abs(m.phi - PI)))
    assert m.contact[i0, ipi] and not m.contact[ipi, i0]


def test_collision_map_summary_and_margin():
    m0 = collision_map(None, "horizontal", n=128)
    m5 = collision_map(None, "horizontal", n=128, margin=0.005)
    s0, s5 = m0.summary(), m5.summary()
    assert s0["fraction_in_contact"] == pytest.approx(np.mean(m0.clearance <= 0))
    assert 0.0 < s0["fraction_in_contact"] < s5["fraction_in_contact"] < 0.5
    assert s0["min_clearance_m"] == m0.clearance.min() < 0
    assert s0["max_clearance_m"] == m0.clearance.max()
    ia, ib = (int(np.argmin(np.abs(m0.phi - v))) for v in s0["min_at_rad"])
    assert m0.clearance[ia, ib] == s0["min_clearance_m"]
    # horizontal contact needs the left tip to starboard (phi_a in (0, pi)) and the right tip to port
    lo_a, hi_a = s0["contact_extent_rad"]["phi_a"]
    lo_b, hi_b = s0["contact_extent_rad"]["phi_b"]
    assert 0 < lo_a < hi_a < PI and -PI < lo_b < hi_b < 0
    none = collision_map(None, "diagonal-right", n=32).summary()
    assert none["fraction_in_contact"] == 0 and none["contact_extent_rad"] == {"phi_a": None, "phi_b": None}


@pytest.mark.parametrize("n", [0, 1, 8193, 2.5, True, "64"])
def test_collision_map_rejects_bad_n(n):
    with pytest.raises(ValueError, match="n="):
        collision_map(None, "vertical", n=n)
