"""Proof obligations on designs built to pass and designs built to fail, checked against the shapely reference.

Every witness an obligation reports is re-evaluated with ``reference_clearance``
(shapely, no shared code with the kernel): a failing obligation must point at
angles where the reference also finds contact, and a passing one must report a
lower bound that the reference does not undercut at its witness.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from modboat_verify import Lattice, TailDesign, allocate
from modboat_verify.proof.gamma import gamma_max, obligation_b
from modboat_verify.proof.obligations import obligation_a, obligation_d, obligation_h, obligation_k, obligation_r, obligation_v, obligation_x
from modboat_verify.proof.regions import column_regions, horizontal_regions, transition_regions, wake_ratios
from modboat_verify.model.controller import amplitudes_for_forces
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.kernel.clearance import kernel_error_bound

PI = math.pi


@pytest.fixture(scope="module")
def paper():
    return TailDesign.modboat()


@pytest.fixture(scope="module")
def long_tail():
    """A spiky piecewise-linear tail so long that diagonal neighbours touch (r_max > sqrt(2) r_t)."""
    return TailDesign.piecewise_linear([(-PI, 0.05), (-0.3, 0.07), (0.0, 0.14), (0.3, 0.07), (PI, 0.05)], name="long")


def _slack(design):
    """How far kernel and reference may disagree when apart: both error bounds."""
    return kernel_error_bound(design) + reference_error_bound(design) + 1e-9


def _ref(design, w):
    return reference_clearance(design, w["pair"], w["phi_a_rad"], w["phi_b_rad"])


# ---------------------------------------------------------------------- H
def test_h_holds_on_paper_design_and_bound_is_not_undercut(paper):
    r = obligation_h(paper, tol=1e-5)
    assert r.holds and r.safety and r.proven
    ref = _ref(paper, r.witness)
    # the certified bound may not exceed the true clearance at a point of the region
    assert r.min_clearance_m <= ref + _slack(paper)
    assert ref > 0.004  # a few mm: the horizontal pair's least clearance is about 4.9 mm (hand check)


def test_h_fails_on_a_tail_that_reaches_its_side_neighbour(paper):
    fat = paper.replace(tail={"r_p": 0.0185, "theta_w": 0.75})  # tip r = 94.7 mm; reaches past the side neighbour
    r = obligation_h(fat, tol=1e-5)
    assert not r.holds
    assert r.least_found_m <= 0
    assert _ref(fat, r.witness) <= _slack(fat)


def test_h_margin_larger_than_the_least_clearance_fails(paper):
    r = obligation_h(paper, margin=0.006, tol=1e-4)
    assert not r.holds  # 6 mm > the 4.9 mm the pair actually keeps


# ---------------------------------------------------------------------- V and B
def test_v_holds_on_paper_design(paper):
    r = obligation_v(paper, tol=1e-5)
    assert r.holds
    ref = _ref(paper, r.witness)
    assert r.min_clearance_m <= ref + _slack(paper)
    ratios = {round(row["ratio"], 4) for row in r.details["ratios"]}
    assert {1.49, 1.3889, 1.07, 1.0746} <= ratios  # table gammas and controller ratios are both checked


def test_v_fails_for_a_gamma_above_gamma_max(paper):
    bad = paper.replace(wake={"gamma": [1.0, 3.2, 1.07]})
    r = obligation_v(bad, tol=1e-5)
    assert not r.holds
    assert _ref(bad, r.witness) <= _slack(bad)
    assert r.witness["ratio"] == 3.2


def test_gamma_max_brackets_first_contact(paper):
    g = gamma_max(paper, capped=True, precision=1e-3)
    lo, hi = g["bracket"]
    assert hi - lo <= 1e-3
    # the upper end has a contact that shapely confirms (within both error bounds)
    a, b = g["witness_rad"]
    assert reference_clearance(paper, "vertical", a, b) <= _slack(paper) + 1e-6
    # and the ratio below the bracket is safe when re-checked from scratch
    assert obligation_v(paper.replace(wake={"gamma": [1.0, lo - 0.01]}), tol=1e-4).holds


def test_gamma_max_uncapped_differs_from_paper_and_b_explains(paper):
    r = obligation_b(paper, precision=1e-3)
    assert r.holds
    gu = r.details["gamma_max"]["uncapped"]
    assert 2.1 < gu < 2.3
    assert any("1.9" in f.message for f in r.findings)
    # the wedge at the paper's 1.9 really is clear: a point on the slope-1.9 line, checked with shapely
    t = 1.5
    assert reference_clearance(paper, "vertical", t, 1.9 * t) > 0


def test_b_fails_when_a_gamma_exceeds_capped_gamma_max(paper):
    r = obligation_b(paper.replace(wake={"gamma": [1.0, 3.2, 1.07]}), precision=1e-2)
    assert not r.holds


# ---------------------------------------------------------------------- D
def test_d_bound_settles_the_paper_design(paper):
    r = obligation_d(paper)
    assert r.holds and r.min_clearance_m == pytest.approx(2 * math.sqrt(2) * 0.0762 - 2 * 0.0912)


def test_d_fails_for_a_long_tail_with_a_reference_confirmed_witness(long_tail):
    r = obligation_d(long_tail, tol=1e-4)
    assert not r.holds
    assert _ref(long_tail, r.witness) <= _slack(long_tail)


# ---------------------------------------------------------------------- K
def test_k_reports_the_papers_inconsistent_table(paper):
    r = obligation_k(paper)
    assert not r.holds and not r.safety
    ks = sorted(f.data["k"] for f in r.findings)
    assert ks == [2, 4]  # 1.49 vs 1/0.72; hold-last 1.07 vs 0.67/0.67
    f2 = next(f for f in r.findings if f.data["k"] == 2)
    assert f2.data["alpha_ratio"] == pytest.approx(1 / 0.72)


def test_k_holds_for_a_consistent_table(paper):
    d = paper.replace(wake={"alpha": [1.0, 0.8, 0.64], "gamma": [1.0, 1.25, 1.25]})
    # beyond the table: alpha holds at 0.64 (ratio 1.0) but gamma at 1.25 -> still one finding, at k = 4
    r = obligation_k(d)
    assert [f.data["k"] for f in r.findings] == [4]
    d2 = paper.replace(wake={"alpha": [1.0, 0.8], "gamma": [1.0, 1.25, 1.0]})
    assert obligation_k(d2).holds


# ---------------------------------------------------------------------- A
def test_a_holds_for_the_allocation_code(paper):
    r = obligation_a(paper, [Lattice.from_file(n) for n in ("L", "square", "4LW")], n_random=24)
    assert r.holds and r.details["allocations_checked"] > 50


def test_a_catches_a_planted_allocation_bug(paper, monkeypatch):
    def skewed(lattice, wrench):
        f = allocate(lattice, wrench)
        f[0] = np.nextafter(f[0], np.inf)  # one ulp off for the front boat of the long column
        return f

    monkeypatch.setattr("modboat_verify.proof.obligations.allocate", skewed)
    r = obligation_a(paper, [Lattice.from_file("L")], n_random=6)
    assert not r.holds
    assert r.witness["column_ids"]


# ---------------------------------------------------------------------- X and R
def test_x_synchronized_holds_independent_is_a_finding(paper):
    r = obligation_x(paper, transition="synchronized", tol=1e-4)
    assert r.holds
    assert r.details["other_model"]["holds"] is False
    f = next(f for f in r.findings if f.id == "X")
    assert f.data["pair"] == "vertical" and f.data["transition"] == "independent"
    assert reference_clearance(paper, "vertical", f.data["phi_a_rad"], f.data["phi_b_rad"]) <= _slack(paper)
    # every model is checked on the same call; the paper design's declaration (independent) fails
    assert r.details["models"]["independent"]["holds"] is False
    assert r.details["models"]["equal-speed"]["holds"] is True


def test_r_holds_and_reports_the_wake_order(paper):
    r = obligation_r(paper, tol=1e-4)
    assert r.holds and not r.safety
    assert r.findings and "direction of travel" in r.findings[0].message


# ---------------------------------------------------------------------- the regions contain what the controller does
def _inside(verts, p, eps=1e-9):
    """Point in convex polygon (or on a segment) test, for the containment properties."""
    v = np.asarray(verts)
    if len(v) == 2:
        d = v[1] - v[0]
        t = np.clip(np.dot(np.asarray(p) - v[0], d) / max(np.dot(d, d), 1e-300), 0, 1)
        return np.linalg.norm(v[0] + t * d - p) <= eps
    for i in range(len(v)):
        a, b = v[i], v[(i + 1) % len(v)]
        if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) < -eps:
            return False
    return True


@given(
    st.sampled_from([0.0, PI]), st.sampled_from([0.0, PI]),
    st.floats(0, 2.5), st.floats(0, 2.5), st.floats(-1, 1),
)
def test_horizontal_regions_contain_every_cycle_point(p0a, p0b, aa, ab, c):
    """Catches: an H region builder that misses a centreline choice, a half-cycle or an amplitude range."""
    p = (p0a + math.cos(p0a) * aa * c, p0b + math.cos(p0b) * ab * c)
    assert any(_inside(r["vertices"], p) for r in horizontal_regions())


@given(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-1, 1), st.sampled_from(["L", "square", "3L", "P"]))
def test_column_regions_contain_the_controllers_column_motions(fx, tau, c, name):
    """Catches: a V fan that is too thin for the ratios the controller's amplitude rule produces."""
    d = TailDesign.modboat()
    lat = Lattice.from_file(name)
    phi0, amp = amplitudes_for_forces(lat, d, allocate(lat, (fx, tau)))
    ratio = max(w["alpha_ratio"] for w in wake_ratios(d))
    for a_id, b_id in lat.vertical:
        i, j = lat.index_of(a_id), lat.index_of(b_id)
        assert phi0[i] == phi0[j]
        s = math.cos(phi0[i])
        p = (phi0[i] + s * amp[i] * c, phi0[j] + s * amp[j] * c)
        regs = column_regions(d, ratio, phi0=float(phi0[i]))
        assert any(_inside(r["vertices"], p, 1e-9) for r in regs), (name, fx, tau, p)


@given(st.sampled_from(["synchronized", "independent"]), st.floats(0, 1), st.floats(0, 1),
       st.floats(0, 2.5), st.floats(0, 2.5), st.floats(0, 2.5), st.floats(0, 2.5),
       st.sampled_from([0.0, PI]), st.sampled_from([0.0, PI]), st.sampled_from([0.0, PI]), st.sampled_from([0.0, PI]))
def test_transition_regions_contain_every_jump(model, s, t, a1, b1, a2, b2, pa, pb, qa, qb):
    """Catches: an X region that misses part of a jump under either motor model (horizontal pairs)."""
    def bnd(p0, a):
        return p0 + math.cos(p0) * a

    start = (bnd(pa, a1), bnd(pb, b1))
    end = (bnd(qa, a2), bnd(qb, b2))
    if model == "synchronized":
        p = (start[0] + s * (end[0] - start[0]), start[1] + s * (end[1] - start[1]))
    else:
        p = (start[0] + s * (end[0] - start[0]), start[1] + t * (end[1] - start[1]))
    regs = transition_regions(kind="horizontal", transition=model)
    assert any(_inside(r["vertices"], p, 1e-9) for r in regs)


def test_invalid_inputs_are_rejected(paper):
    with pytest.raises(ValueError, match="margin"):
        obligation_h(paper, margin=-1.0)
    with pytest.raises(ValueError, match="transition"):
        obligation_x(paper, transition="sometimes")
    with pytest.raises(ValueError, match="ratio"):
        column_regions(paper, -1.0)
    with pytest.raises(ValueError, match="phi0"):
        column_regions(paper, 1.2, phi0=1.0)
    with pytest.raises(TypeError):
        obligation_v("not a design")


# ---------------------------------------------------------------------- canonical region polygons
# The regions a certificate states are canonical (regions._canonical): the same bytes for the same set on every
# machine, whatever the BLAS, and within the stated slack_rad of the set they stand for.  Coverage is judged with
# shapely here, not with the code under test.
import shapely  # noqa: E402

from modboat_verify.proof import regions as _regions  # noqa: E402

_GRID = 1.0 / 512  # input vertices on a dyadic grid: exact in binary and in 12 decimals, far from rounding ties


def _clean_points(ks):
    return [(kx * _GRID, ky * _GRID) for kx, ky in ks]


def _with_extras(points):
    """The points, plus a copy of each hull vertex and the midpoint of each hull edge (hull by shapely)."""
    hull = shapely.multipoints(np.array(points)).convex_hull
    ring = shapely.get_coordinates(hull)
    ring = ring[:-1] if hull.geom_type == "Polygon" else ring
    extra = [tuple(v) for v in ring] + [tuple((ring[i] + ring[(i + 1) % len(ring)]) / 2) for i in range(len(ring))]
    return list(points) + extra


def _is_canonical_form(v, rounded=True):
    """Counter-clockwise, from the lexicographically least vertex, no repeated vertices, on the 12-digit grid."""
    v = np.asarray(v)
    assert v.ndim == 2 and v.shape[1] == 2 and len(v) >= 1
    assert not np.any(np.signbit(v) & (v == 0.0))
    assert np.array_equal(np.round(v, 12), v) or not rounded
    rows = [tuple(r) for r in v.tolist()]
    assert len(set(rows)) == len(rows) and rows[0] == min(rows)
    if len(v) >= 3:
        assert shapely.Polygon(v).exterior.is_ccw
        for i in range(len(v)):  # every vertex is a real corner: farther than the tolerance from its neighbours' chord
            a, b, c = v[i - 1], v[i], v[(i + 1) % len(v)]
            assert shapely.LineString([a, c]).distance(shapely.Point(b)) > _regions._CANON_TOL


_points_st = st.lists(st.tuples(st.integers(-1600, 1600), st.integers(-1600, 1600)), min_size=1, max_size=10)


@given(_points_st, st.integers(0, 40), st.booleans(),
       st.lists(st.floats(-1e-14, 1e-14, allow_subnormal=False), min_size=80, max_size=80))
def test_canonical_polygon_is_invariant_under_rotation_reversal_and_tiny_perturbations(ks, rot, rev, noise):
    """Catches: region vertices whose order, start, count or last digits depend on how (and how exactly) the
    points were computed: what made the committed certificate differ from one BLAS to another."""
    clean = _clean_points(ks)
    want = _regions._canonical(clean)
    _is_canonical_form(want)
    pts = np.array(_with_extras(clean))
    pts = pts + np.array(noise[: 2 * len(pts)] + [0.0] * max(0, 2 * len(pts) - 80)).reshape(-1, 2)
    pts = np.roll(pts, rot % len(pts), axis=0)
    if rev:
        pts = pts[::-1]
    got = _regions._canonical(pts)
    assert got.shape == want.shape and got.tobytes() == want.tobytes(), (clean, got, want)


@given(_points_st, st.lists(st.floats(-1e-11, 1e-11, allow_subnormal=False), min_size=80, max_size=80),
       st.floats(-4.0, 4.0), st.floats(-4.0, 4.0), st.sampled_from([12, None]))
def test_canonical_polygon_covers_its_input_within_its_slack(ks, noise, dx, dy, digits):
    """Catches: a canonical form that drops a vertex, rounds or dedupes so that part of the input set falls
    outside the region by more than the slack_rad the region check allows for (which would be unsound)."""
    pts = np.array(_with_extras(_clean_points(ks))) + (dx, dy)  # off the grid: rounding moves every point
    pts = pts + np.array(noise[: 2 * len(pts)] + [0.0] * max(0, 2 * len(pts) - 80)).reshape(-1, 2)
    got = _regions._canonical(pts, digits)
    _is_canonical_form(got, rounded=digits is not None)
    given_set = shapely.multipoints(pts).convex_hull
    canon = shapely.multipoints(got).convex_hull
    # the buffer's arcs are inscribed (a subset of the true slack neighbourhood), so this judges conservatively
    assert canon.buffer(_regions._CANON_SLACK, quad_segs=16).covers(given_set)
    assert canon.hausdorff_distance(given_set) <= _regions._CANON_SLACK
    # and canonical is a fixed point
    assert _regions._canonical(got, digits).tobytes() == got.tobytes()


def test_canonical_polygon_drops_near_duplicates_and_near_collinear_vertices():
    sq = [(0.0, 0.0), (2.5, 0.0), (2.5, 2.5), (0.0, 2.5)]
    noisy = sq + [(2.5 + 3e-13, 1.25), (1.25, 2.5 + 4e-16), (2.5, 2.5 + 2e-12), (-1e-17, 0.0)]
    # the bulge of 3e-13 goes (within the tolerance of the side), the 4e-16 and -1e-17 are rounded away, and of the
    # two near-duplicate corners the outer one stays (a canonical polygon keeps only input points, rounded)
    assert _regions._canonical(noisy).tolist() == [[0.0, 0.0], [2.5, 0.0], [2.5, 2.500000000002], [0.0, 2.5]]
    assert _regions._canonical(sq[::-1] + sq).tolist() == [[0.0, 0.0], [2.5, 0.0], [2.5, 2.5], [0.0, 2.5]]
    # a triangle thinner than the tolerance is its long side; a segment shorter than it, a point
    assert _regions._canonical([(0.0, 0.0), (1.0, 1.0), (0.5, 0.5 + 5e-11)]).tolist() == [[0.0, 0.0], [1.0, 1.0]]
    assert _regions._canonical([(1.0, 1.0), (1.0 + 5e-11, 1.0)]).tolist() == [[1.0, 1.0]]
    with pytest.raises(ValueError):
        _regions._canonical(np.zeros((0, 2)))


def test_certificate_regions_are_canonical_and_state_their_slack(paper):
    """Catches: a region builder that skips the canonical form, or a region without the slack that covers it.

    The equal-speed vertices are computed (by elimination) and rounded; the others are exact expressions of the
    design (0, pi, pi - A, A / ratio), kept exact."""
    exact = horizontal_regions(paper) + column_regions(paper, 1.49) + column_regions(paper, 1.49, phi0=PI)
    regs = [(None, r) for r in exact]
    for model in ("synchronized", "independent", "equal-speed"):
        for kind, ratio in (("horizontal", 1.0), ("vertical", 1.3889), ("vertical", 1.0)):
            regs += [(12 if model == "equal-speed" else None, r)
                     for r in transition_regions(paper, kind=kind, transition=model, ratio=ratio)]
    for digits, r in regs:
        _is_canonical_form(r["vertices"], rounded=digits is not None)
        assert _regions._canonical(r["vertices"], digits).tobytes() == np.asarray(r["vertices"]).tobytes()
        assert r["slack_rad"] >= _regions._CANON_SLACK + (_regions._VERTEX_SLACK if digits else 0.0)
    # the anchors stay exact: each fan has its apex at the centreline
    assert all((PI, PI) in [tuple(v) for v in r["vertices"].tolist()] for r in column_regions(paper, 1.49, phi0=PI))


def test_equal_speed_regions_do_not_use_lapack_or_blas(paper, monkeypatch):
    """Catches: vertex enumeration that goes back to np.linalg (its rounding differs between BLAS builds)."""
    want = [r["vertices"].tobytes() for r in transition_regions(paper, kind="vertical", transition="equal-speed",
                                                                 ratio=1.49)]

    def banned(*a, **k):
        raise AssertionError("np.linalg called while building regions")

    for name in ("solve", "det", "norm", "inv", "lstsq"):
        monkeypatch.setattr(np.linalg, name, banned)
    got = [r["vertices"].tobytes() for r in transition_regions(paper, kind="vertical", transition="equal-speed",
                                                                ratio=1.49)]
    assert got == want


@given(st.lists(st.floats(-1.0, 1.0), min_size=20, max_size=20))
def test_the_4x4_solver_agrees_with_lapack(vals):
    a = np.array(vals[:16]).reshape(1, 4, 4) + 5.0 * np.eye(4)  # strictly diagonally dominant: well conditioned
    b = np.array(vals[16:]).reshape(1, 4)
    x, det = _regions._solve4(a, b)
    assert np.allclose(x[0], np.linalg.solve(a[0], b[0]), rtol=1e-10, atol=1e-10)
    assert math.isclose(det[0], abs(np.linalg.det(a[0])), rel_tol=1e-9)
