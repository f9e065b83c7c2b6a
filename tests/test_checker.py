"""The one checker (region_min, PairChecker): its verdicts tested against dense sampling and the reference.

What a verdict promises (checker.py): ``safe`` means the *true* clearance is
above the margin everywhere in the region, and ``lower_bound`` is below the
true clearance everywhere; ``unsafe`` means the kernel reads at most the
margin at ``witness``, a point of the region.  The kernel reads at least the
true clearance (inscribed polygons, up to GJK's 1e-12 m), so no kernel sample
of the region may fall below ``lower_bound``; the reference's inscribed
polygons likewise never read below the true distance.

A planted bug (a branch and bound that trusts its samples, i.e. Lipschitz
constant and kernel error taken as zero) must be caught by the same harness.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

from modboat_verify import CycleCommand, TailDesign, kernel_error_bound, motor_angles, signed_clearance
from modboat_verify.kernel import _region
from modboat_verify.kernel.checker import PairChecker, cycle_region, diagonal_bound, region_min, transition_region
from modboat_verify.kernel.reference import reference_clearance

PI = math.pi
GJK_SLACK = 1e-11  # the kernel may read up to GJK's gap (1e-12 m, plus rounding) below the true value
EPS = kernel_error_bound(TailDesign.modboat())
FIELD_N = 256  # small fields keep the tests fast; the default 1024 differs only in resolution


@pytest.fixture(autouse=True)
def _private_field_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("MODBOAT_VERIFY_CACHE", str(tmp_path_factory.getbasetemp() / "field-cache"))


def region_samples(region, n: int, rng) -> np.ndarray:
    """Points of a convex polygon (or segment or point): its vertices, edge points and random interior points."""
    v = np.asarray(region, dtype=float)
    pts = [v]
    k = len(v)
    t = rng.random((n, 1))
    for i in range(k):
        pts.append(v[i] + t * (v[(i + 1) % k] - v[i]))
    w = rng.dirichlet(np.ones(k), size=n)
    pts.append(w @ v)
    return np.vstack(pts)


def _cross(u, v):
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def in_region(p, region, tol: float = 1e-9) -> bool:
    """Whether point p lies in the convex polygon / segment / point ``region`` (rad), within tol."""
    v = np.asarray(region, dtype=float)
    p = np.asarray(p, dtype=float)
    if len(v) == 1:
        return bool(np.linalg.norm(p - v[0]) <= tol)
    if len(v) == 2 or np.allclose(_cross(v[1] - v[0], v[2:] - v[0]), 0):
        a, b = v[np.argmin(v @ (v[-1] - v[0]))], v[np.argmax(v @ (v[-1] - v[0]))]
        d = b - a
        s = np.clip(np.dot(p - a, d) / np.dot(d, d), 0, 1)
        return bool(np.linalg.norm(p - (a + s * d)) <= tol)
    signs = [_cross(v[(i + 1) % len(v)] - v[i], p - v[i]) for i in range(len(v))]
    return bool(all(s >= -tol for s in signs) or all(s <= tol for s in signs))


def contradictions(result, design, pair, region, margin, rng, n=400):
    """Every way dense kernel sampling contradicts a region verdict (empty list: consistent)."""
    out = []
    pts = region_samples(region, n, rng)
    c = signed_clearance(design, pair, pts[:, 0], pts[:, 1])
    if np.isfinite(result.lower_bound) and c.min() < result.lower_bound - GJK_SLACK:
        i = int(np.argmin(c))
        out.append(f"kernel reads {c[i]!r} at {pts[i]} below lower_bound {result.lower_bound!r}")
    if result.status == "safe" and c.min() <= margin:
        i = int(np.argmin(c))
        out.append(f"safe, but kernel reads {c[i]!r} <= margin {margin!r} at {pts[i]}")
    if result.status == "unsafe":
        if not in_region(result.witness, region):
            out.append(f"witness {result.witness} is not in the region")
        w = signed_clearance(design, pair, *result.witness)
        if w > margin:
            out.append(f"unsafe, but the witness reads {w!r} > margin {margin!r}")
    if np.isfinite(result.least_found) and not np.isnan(result.witness[0]):
        w = signed_clearance(design, pair, *result.witness)
        if abs(w - result.least_found) > GJK_SLACK:
            out.append(f"least_found {result.least_found!r} but the witness reads {w!r}")
    if result.lower_bound > result.least_found + 1e-15:
        out.append(f"lower_bound {result.lower_bound!r} above least_found {result.least_found!r}")
    return out


# ---------------------------------------------------------------- regions as the waveform defines them


def test_cycle_region_is_the_segment_the_waveform_traverses():
    for phi0_a, amp_a, phi0_b, amp_b in ((0.0, 1.2, 0.0, 1.8), (PI, 0.5, PI, 2.5), (0.0, 0.0, PI, 1.0)):
        seg = cycle_region(phi0_a, amp_a, phi0_b, amp_b)
        assert seg.shape == (2, 2)
        cmd = CycleCommand.from_arrays([1, 2], [phi0_a, phi0_b], [amp_a, amp_b], 1.5)
        # docs/conventions.md §4: phi = phi0 + A cos(wt) cos(phi0); cos(wt) = -1 at half a cycle, +1 at the boundary
        np.testing.assert_allclose(seg[0], [phi0_a - amp_a * math.cos(phi0_a), phi0_b - amp_b * math.cos(phi0_b)])
        np.testing.assert_allclose(seg[1], [phi0_a + amp_a * math.cos(phi0_a), phi0_b + amp_b * math.cos(phi0_b)])
        np.testing.assert_allclose(motor_angles(cmd, 0.75), seg[0], atol=1e-12)
        np.testing.assert_allclose(motor_angles(cmd, 0.0), seg[1], atol=1e-12)
        for t in np.linspace(0, 1.5, 17):  # every angle of the cycle lies on the segment
            assert in_region(motor_angles(cmd, t), seg, tol=1e-9)


def test_transition_region_shapes():
    s, e = (0.3, -1.0), (-0.2, 0.5)
    np.testing.assert_array_equal(transition_region(s, e, "synchronized"), [s, e])
    rect = transition_region(s, e, "independent")
    assert rect.shape == (4, 2)
    assert set(map(tuple, rect)) == {(-0.2, -1.0), (0.3, -1.0), (0.3, 0.5), (-0.2, 0.5)}
    # vertices in order around the rectangle (consecutive vertices share one coordinate)
    for i in range(4):
        assert np.sum(rect[i] == rect[(i + 1) % 4]) == 1
    assert transition_region(s, e).shape == (2, 2)  # synchronized is the default
    with pytest.raises(ValueError, match="transition"):
        transition_region(s, e, "sequential")


def test_diagonal_bound_of_the_paper_design():
    b = diagonal_bound(None)
    assert b["bound_m"] == pytest.approx(2 * math.sqrt(2) * 0.0762 - 2 * 0.0912)
    assert b["holds"] and not diagonal_bound(None, margin=0.034)["holds"]


# ---------------------------------------------------------------- verdicts against dense sampling

CASES = [
    # (pair, region, margin) -- cycles, transitions, points, across contact and clear of it
    ("vertical", cycle_region(0.0, 1.0, 0.0, 1.49), 0.0),
    ("vertical", cycle_region(0.0, 1.5, 0.0, 2.5), 0.0),
    ("vertical", cycle_region(PI, 2.5, PI, 2.5), 0.005),
    ("vertical", transition_region((0.0, 0.0), (0.5, 2.8), "independent"), 0.0),
    ("horizontal", cycle_region(0.0, 2.5, PI, 2.5), 0.0),
    ("horizontal", cycle_region(0.0, 2.5, 0.0, 2.5), 0.002),
    ("horizontal", transition_region((0.2, -2.0), (1.0, 0.0), "independent"), 0.0),
    ("horizontal", [(1.5, -1.5)], 0.0),
    ("diagonal-right", transition_region((-3.0, -3.0), (3.0, 3.0), "independent"), 0.03),
    ("diagonal-left", cycle_region(PI, 2.5, 0.0, 2.5), 0.0),
    ("vertical", [(0.1, 1.7), (0.6, 2.2), (0.2, 2.6)], 0.0),
]


@pytest.mark.parametrize("use_field", [False, True], ids=["no-field", "field"])
@pytest.mark.parametrize("pair, region, margin", CASES)
def test_verdict_is_never_contradicted_by_dense_sampling(pair, region, margin, use_field):
    from modboat_verify.kernel.checker import clearance_field

    field = clearance_field(None, pair, FIELD_N) if use_field else False
    r = region_min(None, pair, region, margin=margin, field=field)
    assert r.status in ("safe", "unsafe", "undecided")
    assert contradictions(r, None, pair, region, margin, np.random.default_rng(0)) == []


@pytest.mark.parametrize("pair, region, margin", CASES)
def test_results_agree_with_and_without_a_field(pair, region, margin):
    from modboat_verify.kernel.checker import clearance_field

    with_f = region_min(None, pair, region, margin=margin, field=clearance_field(None, pair, FIELD_N))
    without = region_min(None, pair, region, margin=margin, field=False)
    decided = {"safe", "unsafe"}
    if with_f.status in decided and without.status in decided:
        assert with_f.status == without.status
    # both brackets hold the true minimum, so they overlap (the kernel reads at most EPS above the truth)
    assert max(with_f.lower_bound, without.lower_bound) <= min(with_f.least_found, without.least_found) + 1e-12
    # least_found is only what each search happened to evaluate (a field decides without evaluating), so
    # it is not compared; neither verdict may be contradicted by sampling
    rng = np.random.default_rng(3)
    for r in (with_f, without):
        assert contradictions(r, None, pair, region, margin, rng) == []


def test_safe_verdicts_hold_at_the_reference(paper_design):
    """The shapely reference, at sampled points of safe regions, never reads below the certified bound."""
    rng = np.random.default_rng(4)
    for pair, region, margin in CASES:
        r = region_min(paper_design, pair, region, margin=margin, field=False)
        if r.status != "safe":
            continue
        for a, b in region_samples(region, 2, rng)[:4]:
            ref = reference_clearance(paper_design, pair, a, b)
            assert ref > margin and ref >= r.lower_bound, (pair, a, b, ref, r)


def test_known_verdicts(paper_design):
    """Hand-picked: claim H's phase-locked horizontal pair is safe; a column pair on opposite centrelines is not.

    With the front boat swimming about phi0 = 0 (tip rearward) and the rear boat held at phi = pi (tip
    forward), the tips meet at phi_a = 0 (docs/conventions.md §2): the segment crosses the contact region.
    """
    h = region_min(paper_design, "horizontal", cycle_region(0.0, 2.5, 0.0, 2.5), field=False)
    assert h.status == "safe" and h.lower_bound > 0
    seg = cycle_region(0.0, 1.2, PI, 0.0)
    v = region_min(paper_design, "vertical", seg, field=False)
    assert v.status == "unsafe" and v.least_found <= 0
    assert in_region(v.witness, seg)
    stop = region_min(paper_design, "vertical", seg, stop_at_witness=True, field=False)
    assert stop.status == "unsafe" and stop.lower_bound == -math.inf
    assert stop.evaluations < v.evaluations


def test_bracket_is_tight_when_asked(paper_design):
    region = transition_region((0.0, 0.0), (1.0, 1.0), "independent")
    r = region_min(paper_design, "vertical", region, tol=1e-5, field=False)
    assert r.status == "safe"
    assert r.least_found - r.lower_bound <= 1e-5 + 1e-12
    grid = np.linspace(0, 1, 201)
    dense = signed_clearance(paper_design, "vertical", grid[:, None], grid[None, :]).min()
    # lower_bound <= true minimum <= dense sample minimum, and least_found is within tol of lower_bound
    assert r.lower_bound - GJK_SLACK <= dense and r.least_found <= dense + 1e-5 + 1e-12


def test_asking_for_more_precision_does_not_lose_the_verdict(paper_design):
    """A region whose least clearance is 17.5 mm is safe at tol=1e-6; tol=1e-7 must not make it undecided."""
    region = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert region_min(paper_design, "vertical", region, tol=1e-6, field=False).status == "safe"
    assert region_min(paper_design, "vertical", region, tol=1e-7, field=False).status == "safe"


angles = st.floats(-PI, PI)


@st.composite
def regions(draw):
    kind = draw(st.sampled_from(["point", "segment", "rectangle", "triangle"]))
    c = np.array([draw(angles), draw(angles)])
    if kind == "point":
        return [tuple(c)]
    w = np.array([draw(st.floats(0.01, 1.5)), draw(st.floats(0.01, 1.5))])
    if kind == "segment":
        return [tuple(c - w / 2), tuple(c + w / 2 * np.array([1, draw(st.sampled_from([1, -1]))]))]
    if kind == "rectangle":
        return transition_region(tuple(c - w / 2), tuple(c + w / 2), "independent").tolist()
    return [tuple(c), (c[0] + w[0], c[1]), (c[0], c[1] + w[1])]


@settings(max_examples=max(15, settings.default.max_examples // 2))
@given(region=regions(), pair=st.sampled_from(["vertical", "horizontal", "diagonal-left"]),
       margin=st.sampled_from([0.0, 0.001, 0.01]), use_field=st.booleans(), seed=st.integers(0, 2**16))
def test_random_regions_are_never_contradicted(region, pair, margin, use_field, seed):
    """Catches an unsound bound (safe where the kernel finds contact) or a witness outside its region."""
    from modboat_verify.kernel.checker import clearance_field

    field = clearance_field(None, pair, FIELD_N) if use_field else False
    r = region_min(None, pair, region, margin=margin, field=field)
    note(repr(r))
    assert contradictions(r, None, pair, region, margin, np.random.default_rng(seed), n=150) == []


# ---------------------------------------------------------------- PairChecker, the batched form


def test_pair_checker_matches_region_min():
    chk = PairChecker(None, margin=0.001, field_n=FIELD_N)
    kinds = [p for p, r, _ in CASES]
    regs = [np.asarray(r, dtype=float) for p, r, _ in CASES]
    k = max(len(r) for r in regs)
    arr = np.zeros((len(regs), k, 2))
    nv = np.array([len(r) for r in regs])
    for i, r in enumerate(regs):
        arr[i, : len(r)] = r
        arr[i, len(r):] = r[-1]
    res = chk.check(kinds, arr, nv, tol=1e-6)
    assert len(res) == len(regs)
    for i, (pair, reg) in enumerate(zip(kinds, regs)):
        one = region_min(None, pair, reg, margin=0.001, field=False)
        if res.status[i] in ("safe", "unsafe") and one.status in ("safe", "unsafe"):
            assert res.status[i] == one.status, (pair, reg)
        if pair.startswith("diagonal"):
            assert res.status[i] == "safe" and res.lower_bound[i] == pytest.approx(diagonal_bound(None)["bound_m"])
            continue
        assert res.lower_bound[i] <= one.least_found + 1e-12
        assert one.lower_bound <= res.least_found[i] + 1e-12
    assert not res.all_safe  # CASES include contact


def test_pair_checker_rejects_malformed_regions():
    chk = PairChecker(None, field_n=None)
    with pytest.raises(ValueError, match="shape"):
        chk.check(["vertical"], np.zeros((1, 9, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        chk.check(["vertical"], np.full((1, 2, 2), np.nan))
    with pytest.raises(ValueError, match="shape"):
        chk.check(["vertical", "horizontal"], np.zeros((1, 2, 2)))


@pytest.mark.parametrize(
    "region", [[], np.zeros((9, 2)), [(0.0, math.nan)], [(0.0, 1.0, 2.0)], "abc"], ids=["empty", "nine", "nan", "3d", "str"]
)
def test_region_min_rejects_bad_regions(region):
    with pytest.raises(ValueError):
        region_min(None, "vertical", region, field=False)


def test_region_min_rejects_bad_arguments():
    with pytest.raises(ValueError, match="margin"):
        region_min(None, "vertical", [(0.0, 0.0)], margin=-1.0, field=False)
    with pytest.raises(ValueError, match="tol"):
        region_min(None, "vertical", [(0.0, 0.0)], tol=0.0, field=False)
    with pytest.raises(ValueError, match="unknown"):
        region_min(None, "sideways", [(0.0, 0.0)], field=False)


# ---------------------------------------------------------------- the planted bug


@pytest.fixture
def checker_with_zero_lipschitz(monkeypatch):
    """The real checker, but its branch and bound is handed a Lipschitz constant of zero.

    This is the bug a verifier must never have: it treats each sample as the
    minimum of its box.  The kernel call is intercepted by parameter name, so
    only the bound changes and the geometry stays the checker's own.
    """
    real = _region.region_min
    names = list(inspect.signature(real.py_func).parameters)
    i_lip = names.index("lip")

    def planted(*args):
        args = list(args)
        args[i_lip] = 0.0
        return real(*args)

    monkeypatch.setattr(_region, "region_min", planted)

    def check(design, pair, region, margin):
        return region_min(design, pair, region, margin=margin, field=False)

    return check


def _planted_cases():
    # regions that graze the vertical pair's contact diamond: segments and thin rectangles near its edge
    rng = np.random.default_rng(2024)
    cases = []
    for _ in range(60):
        c = np.array([rng.uniform(-1.5, 1.5), rng.uniform(1.4, 3.1)])
        d = rng.normal(size=2)
        d *= rng.uniform(0.5, 2.5) / np.linalg.norm(d)
        cases.append([tuple(c - d / 2), tuple(c + d / 2)])
    return cases


def test_planted_bug_zero_lipschitz_constant_is_caught(paper_design, checker_with_zero_lipschitz):
    """The harness that passes the real checker must reject one that ignores the Lipschitz constant."""
    rng = np.random.default_rng(1)
    caught = 0
    for region in _planted_cases():
        bad = checker_with_zero_lipschitz(paper_design, "vertical", region, 0.0)
        caught += bool(contradictions(bad, paper_design, "vertical", region, 0.0, rng))
    assert caught > 0, "the harness missed a checker with Lipschitz constant zero"


def test_the_real_checker_passes_the_planted_cases(paper_design):
    rng = np.random.default_rng(1)
    for region in _planted_cases():
        r = region_min(paper_design, "vertical", region, margin=0.0, field=False)
        assert contradictions(r, paper_design, "vertical", region, 0.0, rng) == [], region
