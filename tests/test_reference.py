"""Differential tests: the numba kernel against the independent shapely reference.

The contract (issue 2): the two agree within 0.01 mm on pairs that are apart,
and on the sign everywhere outside a +-0.01 mm band, on random pairs and on
pairs found near the contact boundary by bisection, for every pair kind and
for random piecewise-linear designs.  On overlapping pairs the two compute
different negative quantities (sector penetration depth vs deepest boundary
intrusion), so only the sign is compared there.

Each reference call costs milliseconds (two 2880-vertex polygons through
GEOS), so the seeded tests use a few dozen points and the Hypothesis
properties a fraction of the profile's example count.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, note, settings
from hypothesis import strategies as st

from modboat_verify import PAIRS, TailDesign, collides, collision_map, kernel_error_bound, pair_offset, signed_clearance
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound

PI = math.pi
TOL = 1e-5  # m: 0.01 mm, the agreement the issue asks for
# Reference calls are slow: a quarter of the profile's examples (dev 15, ci 37, nightly 500).
N_REF = max(10, settings.default.max_examples // 4)


def _kernel_clearance(design, pair, a, b):
    return signed_clearance(design, pair, a, b)


def _kernel_collides(design, pair, a, b):
    return float(-1.0 if collides(design, pair, a, b) else 1.0)  # sign form: contact <=> -1


# Registry: each kernel entry point, how to read a clearance-signed number from it, and whether its
# magnitude is comparable with the reference (only signed_clearance's is; collides gives a sign).
COMPARISONS = {
    "signed_clearance": (_kernel_clearance, True),
    "collides": (_kernel_collides, False),
}


def assert_agrees(kernel_value: float, ref_value: float, *, magnitude: bool, context: str = ""):
    """The issue's contract for one point; ``magnitude`` False compares signs only."""
    if magnitude and ref_value > TOL and kernel_value > 0:
        assert abs(kernel_value - ref_value) <= TOL, f"apart, differ by {kernel_value - ref_value:.3e} m {context}"
    if abs(ref_value) > TOL:
        assert (kernel_value > 0) == (ref_value > 0), f"sign: kernel {kernel_value!r}, reference {ref_value!r} {context}"


def bisect_to_contact(design, pair, p_in, p_out, steps: int = 50):
    """Kernel bisection along the segment from a point in contact to one apart.

    Returns the last point in contact and the unit direction of the segment (towards the apart end).
    """
    p_in = np.asarray(p_in, dtype=float)
    p_out = np.asarray(p_out, dtype=float)
    assert signed_clearance(design, pair, *p_in) <= 0 < signed_clearance(design, pair, *p_out)
    direction = (p_out - p_in) / np.linalg.norm(p_out - p_in)
    for _ in range(steps):
        mid = 0.5 * (p_in + p_out)
        if signed_clearance(design, pair, *mid) <= 0:
            p_in = mid
        else:
            p_out = mid
    return p_in, direction


# ---------------------------------------------------------------- the reference itself


@pytest.mark.parametrize("pair", sorted(PAIRS))
def test_reference_gets_a_disc_right(pair):
    """The reference is trusted, so check it once against a closed form: discs at |offset|."""
    d = TailDesign.piecewise_linear([(-PI, 0.07), (PI, 0.07)])
    true = math.hypot(*pair_offset(d, pair)) - 0.14
    for a, b in ((0.0, 0.0), (1.0, -2.0)):
        r = reference_clearance(d, pair, a, b)
        assert true <= r <= true + reference_error_bound(d) + 1e-12


def test_reference_error_bound_is_far_below_the_tolerance(paper_design):
    assert reference_error_bound(paper_design) < TOL / 10


# ---------------------------------------------------------------- seeded random pairs, every kind


@pytest.mark.parametrize("name", sorted(COMPARISONS))
@pytest.mark.parametrize("pair", sorted(PAIRS))
def test_random_pairs_agree(paper_design, pair, name):
    fn, magnitude = COMPARISONS[name]
    rng = np.random.default_rng(100 + sorted(PAIRS).index(pair))
    # half uniform, half drawn from the part of angle space near this kind's closest approach
    m = collision_map(paper_design, pair, n=64)
    i, j = np.unravel_index(np.argsort(m.clearance, axis=None)[:6], m.clearance.shape)
    near = np.column_stack([m.phi[i], m.phi[j]]) + rng.normal(0, 0.15, (6, 2))
    pts = np.vstack([rng.uniform(-PI, PI, (6, 2)), near])
    for a, b in pts:
        k = fn(paper_design, pair, a, b)
        r = reference_clearance(paper_design, pair, a, b)
        assert_agrees(k, r, magnitude=magnitude, context=f"{pair} at ({a!r}, {b!r})")


def test_apart_values_agree_to_the_kernels_own_bound(paper_design):
    """Sharper than 0.01 mm where it is cheap to be: |kernel - reference| <= both error bounds."""
    rng = np.random.default_rng(42)
    bound = kernel_error_bound(paper_design) + reference_error_bound(paper_design)
    for a, b in rng.uniform(-PI, PI, (10, 2)):
        r = reference_clearance(paper_design, "horizontal", a, b)
        if r > TOL:
            assert abs(signed_clearance(paper_design, "horizontal", a, b) - r) <= bound


# ---------------------------------------------------------------- near the contact boundary


@pytest.mark.parametrize(
    "pair, p_in, p_out",
    [
        ("vertical", (0.0, PI), (0.0, 0.0)),  # front tip rearward, rear tip forward
        ("vertical", (0.3, 2.5), (1.6, 2.5)),
        ("vertical", (-0.9, -2.6), (-0.9, -1.0)),
        ("horizontal", (PI / 2, -PI / 2), (PI / 2, PI / 2)),  # tips facing each other
        ("horizontal", (1.2, -1.9), (-0.5, -1.9)),
        ("horizontal", (2.3, -1.6), (2.3, 0.5)),
    ],
)
def test_bisected_boundary_points_agree(paper_design, pair, p_in, p_out):
    """At the kernel's contact boundary the reference reads ~0, and steps to either side agree in sign."""
    inside, direction = bisect_to_contact(paper_design, pair, p_in, p_out)
    r0 = reference_clearance(paper_design, pair, *inside)
    assert abs(r0) <= TOL, f"reference reads {r0!r} m at the kernel's boundary {inside}"
    for step in (-1e-3, -2e-4, 2e-4, 1e-3):  # rad along the segment: clearances of order 0.01-0.1 mm
        p = inside + step * direction
        assert_agrees(signed_clearance(paper_design, pair, *p), reference_clearance(paper_design, pair, *p),
                      magnitude=True, context=f"{pair} at {p}")


def test_reference_bisection_finds_the_kernels_boundary(paper_design):
    """The other way round: bisect with the reference, and the kernel reads ~0 at its boundary."""
    p_in = np.array([0.2, PI])
    p_out = np.array([0.2, 0.5])
    for _ in range(22):  # 2.6 rad / 2^22 < 1e-6 rad, i.e. < 0.1 um of motion
        mid = 0.5 * (p_in + p_out)
        if reference_clearance(paper_design, "vertical", *mid) <= 0:
            p_in = mid
        else:
            p_out = mid
    assert abs(signed_clearance(paper_design, "vertical", *p_in)) <= TOL
    assert abs(signed_clearance(paper_design, "vertical", *p_out)) <= TOL


@pytest.mark.parametrize("pair", ["diagonal-right", "diagonal-left"])
def test_diagonal_closest_approach_agrees(paper_design, pair):
    """Diagonals never touch, so their 'boundary' is the closest approach; compare there."""
    m = collision_map(paper_design, pair, n=128)
    i, j = np.unravel_index(int(np.argmin(m.clearance)), m.clearance.shape)
    a, b = m.phi[i], m.phi[j]
    assert_agrees(signed_clearance(paper_design, pair, a, b), reference_clearance(paper_design, pair, a, b),
                  magnitude=True)


# ---------------------------------------------------------------- Hypothesis: paper design and random designs

angles = st.floats(-PI, PI)


@settings(max_examples=N_REF)
@given(a=angles, b=angles, pair=st.sampled_from(sorted(PAIRS)))
def test_random_angles_agree_with_reference(a, b, pair):
    """Catches any disagreement of the kernel with shapely at a random point of the paper's design."""
    d = TailDesign.modboat()
    assert_agrees(signed_clearance(d, pair, a, b), reference_clearance(d, pair, a, b), magnitude=True)


@st.composite
def piecewise_designs(draw):
    """Valid random piecewise-linear tails: 2-6 knots at least 0.15 rad apart, radii 30-100 mm."""
    n = draw(st.integers(2, 6))
    deltas = draw(st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n, unique=True).map(sorted))
    assume(all(q - p >= 0.15 for p, q in zip(deltas, deltas[1:])))
    assume(deltas[0] + 2 * PI - deltas[-1] >= 0.15)
    radii = draw(st.lists(st.floats(0.03, 0.1), min_size=n, max_size=n))
    return TailDesign.piecewise_linear(list(zip(deltas, radii)), name="random")


@settings(max_examples=N_REF)
@given(design=piecewise_designs(), a=angles, b=angles, pair=st.sampled_from(sorted(PAIRS)))
def test_random_designs_agree_with_reference(design, a, b, pair):
    """Catches outline-table errors (sector cuts, reflex knots, chord bounds) on tails unlike the tent."""
    assume(reference_error_bound(design) < TOL / 5)
    note(f"knots={design.knots}")
    assert_agrees(signed_clearance(design, pair, a, b), reference_clearance(design, pair, a, b), magnitude=True)


@settings(max_examples=max(5, N_REF // 3))
@given(design=piecewise_designs(), pair=st.sampled_from(["vertical", "horizontal"]), data=st.data())
def test_random_designs_agree_near_their_contact_boundary(design, pair, data):
    """The same on random designs at points bisected onto the kernel's contact boundary."""
    assume(reference_error_bound(design) < TOL / 5)
    m = collision_map(design, pair, n=24)
    hit = np.argwhere(m.contact)
    miss = np.argwhere(~m.contact)
    assume(len(hit) and len(miss))
    i = hit[data.draw(st.integers(0, len(hit) - 1), label="contact cell")]
    o = miss[data.draw(st.integers(0, len(miss) - 1), label="apart cell")]
    inside, direction = bisect_to_contact(design, pair, m.phi[i], m.phi[o], steps=40)
    note(f"knots={design.knots}, boundary at {inside}")
    r0 = reference_clearance(design, pair, *inside)
    assert abs(r0) <= TOL
    p = inside + 1e-3 * direction
    assert_agrees(signed_clearance(design, pair, *p), reference_clearance(design, pair, *p), magnitude=True)
