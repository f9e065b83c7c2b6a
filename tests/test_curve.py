"""The rigorous check of a general cycle, judged by dense shapely sampling of the true outlines.

The judge never calls the code under test: the outlines are built here from
the design's knots (docs/conventions.md §3), turned to the waveform's angles at
dense instants, and measured by shapely.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modboat_verify.kernel.checker import PairChecker, cycle_region, region_min
from modboat_verify.kernel.curve import CurveChecker, curve_min

from _dense_ref import DESIGN, REF_TOL, reference_curve, reference_distances  # tests/_dense_ref.py

OFFSETS = ("horizontal", "vertical")


def waveforms(max_amp=2.5):
    return st.tuples(st.floats(-math.pi, math.pi), st.floats(0.0, max_amp), st.floats(-math.pi, math.pi))


_FAST = settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
_SLOW = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _no_false_pass(kind, wa, wb, margin):
    """Catches a pass with contact between samples (a missing or too small bound), and invented witnesses."""
    r = curve_min(DESIGN, kind, wa, wb, margin=margin)
    ref_min, _ = reference_curve(kind, wa, wb)
    if r.safe:
        assert ref_min > margin - REF_TOL, (r, ref_min)
    elif r.status == "unsafe":
        # the witness is a point of the curve where shapely agrees the clearance is within the margin
        phi_a = wa[0] + wa[1] * math.cos(2 * math.pi / 1.5 * r.witness_t + wa[2])
        phi_b = wb[0] + wb[1] * math.cos(2 * math.pi / 1.5 * r.witness_t + wb[2])
        assert r.witness == pytest.approx((phi_a, phi_b), abs=1e-9)
        d = reference_distances(kind, np.array([phi_a]), np.array([phi_b]))[0]
        assert d <= margin + REF_TOL, (r, d)


def _lower_bound(kind, wa, wb, n=1000):
    """Catches a lower bound above the true least clearance (unsound) or far below it (a useless bound)."""
    r = curve_min(DESIGN, kind, wa, wb, tol=1e-5, field=False)
    ref_min, _ = reference_curve(kind, wa, wb, n=n)
    assert r.lower_bound <= max(ref_min, 0.0) + REF_TOL
    if ref_min > 0.0:  # apart: the bound is within the tolerance of the sampled minimum
        assert r.lower_bound >= ref_min - 1e-5 - 5e-4, (r, ref_min)  # 5e-4: the reference's own sampling in t


def _clock_offset(kind, wa, wb, n=360):
    """With a clock offset, boat b may run up to delta off: no pass with contact at any such offset."""
    delta = 0.05  # s
    r = curve_min(DESIGN, kind, wa, wb, clock_offset_s=delta)
    if r.safe:
        e = 2 * math.pi / 1.5 * delta
        ref_min, _ = reference_curve(kind, wa, wb, n=n, offsets=(-e, 0.0, e))
        assert ref_min > -REF_TOL


@_FAST
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms(), margin=st.sampled_from([0.0, 0.002]))
def test_no_false_pass_and_witnesses_are_real(kind, wa, wb, margin):
    """Catches a pass with contact between samples (a missing or too small bound), and invented witnesses."""
    _no_false_pass(kind, wa, wb, margin)


@pytest.mark.slow
@_SLOW
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms(), margin=st.sampled_from([0.0, 0.002]))
def test_no_false_pass_and_witnesses_are_real_many(kind, wa, wb, margin):
    _no_false_pass(kind, wa, wb, margin)


@_FAST
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms())
def test_lower_bound_is_below_the_true_minimum_and_tight(kind, wa, wb):
    """Catches a lower bound above the true least clearance (unsound) or far below it (a useless bound)."""
    _lower_bound(kind, wa, wb, n=600)


@pytest.mark.slow
@_SLOW
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms())
def test_lower_bound_is_below_the_true_minimum_and_tight_many(kind, wa, wb):
    _lower_bound(kind, wa, wb)


@_FAST
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms())
def test_clock_offset_is_covered(kind, wa, wb):
    """With a clock offset, boat b may run up to delta off: no pass with contact at any such offset."""
    _clock_offset(kind, wa, wb, n=180)


@pytest.mark.slow
@_SLOW
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms())
def test_clock_offset_is_covered_many(kind, wa, wb):
    _clock_offset(kind, wa, wb)


def _offset_witness_and_early_stop(kind, wa, wb, margin, delta=0.01, n=180):
    """Under a clock offset: a witness is a real contact at an admissible offset (catches a scan that reports
    angles off the band, or a contact shapely does not see), and the guard's early-stopping search
    (stop_at_witness, with its resolution) is never safe where shapely sees contact at some offset."""
    e = 2 * math.pi / 1.5 * delta
    for stop in (False, True):
        r = curve_min(DESIGN, kind, wa, wb, margin=margin, clock_offset_s=delta, stop_at_witness=stop)
        if r.safe:
            ref_min, _ = reference_curve(kind, wa, wb, n=n, offsets=np.linspace(-e, e, 5))
            assert ref_min > margin - REF_TOL, (stop, r, ref_min)
        elif r.status == "unsafe":
            th = 2 * math.pi / 1.5 * r.witness_t
            assert r.witness[0] == pytest.approx(wa[0] + wa[1] * math.cos(th + wa[2]), abs=1e-9)
            d = np.linspace(-e, e, 20001)  # boat b's angle is reached at an offset |d| <= e (to 1e-5 rad)
            gap = np.min(np.abs(wb[0] + wb[1] * np.cos(th + d + wb[2]) - r.witness[1]))
            assert gap <= wb[1] * 2 * e / 20000 + 1e-9, (stop, r, gap)
            dist = reference_distances(kind, np.array([r.witness[0]]), np.array([r.witness[1]]))[0]
            assert dist <= margin + REF_TOL, (stop, r, dist)
        if stop:
            assert r.status != "safe" or full.status == "safe" or full.status == "undecided", (r, full)
            if full.status == "unsafe":
                assert r.status != "safe"
        full = r


@_FAST
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms(), margin=st.sampled_from([0.0, 0.002]))
def test_offset_witnesses_are_real_and_early_stops_never_pass_a_contact(kind, wa, wb, margin):
    _offset_witness_and_early_stop(kind, wa, wb, margin)


@pytest.mark.slow
@_SLOW
@given(kind=st.sampled_from(OFFSETS), wa=waveforms(), wb=waveforms(), margin=st.sampled_from([0.0, 0.002]))
def test_offset_witnesses_are_real_and_early_stops_never_pass_a_contact_many(kind, wa, wb, margin):
    _offset_witness_and_early_stop(kind, wa, wb, margin, n=360)


def test_a_contact_only_an_offset_makes_is_found_by_the_scan():
    """A side-by-side pair whose in-step cycle just clears (boat a's centreline found by bisection) touches
    when boat b's clock runs 10 ms off (shapely agrees): the scan at the extreme offsets finds it at once."""
    e = 2 * math.pi / 1.5 * 0.01
    wb = (-0.6, 1.0, 0.0)
    lo, hi = -1.0, 0.5
    ok = lambda m: curve_min(DESIGN, "horizontal", (m, 1.0, math.pi / 2), wb, stop_at_witness=True).safe  # noqa: E731
    assert ok(lo) and not ok(hi)
    for _ in range(16):
        m = 0.5 * (lo + hi)
        lo, hi = (m, hi) if ok(m) else (lo, m)
    wa = (lo - 2e-4, 1.0, math.pi / 2)
    assert curve_min(DESIGN, "horizontal", wa, wb).safe  # in step: clear by a little
    ref_in_step, _ = reference_curve("horizontal", wa, wb, n=720)
    ref_off, _ = reference_curve("horizontal", wa, wb, n=720, offsets=(-e, e))
    assert ref_in_step > 0.0 and ref_off == 0.0  # shapely: only an offset touches
    r = curve_min(DESIGN, "horizontal", wa, wb, clock_offset_s=0.01, stop_at_witness=True)
    assert r.status == "unsafe" and r.evaluations <= 2 * 32 * 3, r


def test_resolution_is_checked():
    for bad in (-1e-4, math.nan, math.inf, True, "0.1"):
        with pytest.raises(ValueError, match="resolution"):
            curve_min(DESIGN, "vertical", (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), resolution=bad)
    with pytest.raises(ValueError, match="resolution"):
        CurveChecker(PairChecker(DESIGN), [], resolution=-1.0)


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["vertical", "horizontal"]), p=st.sampled_from([(0.0, 0.0), (0.0, math.pi),
                                                                         (math.pi, 0.0), (math.pi, math.pi)]),
       aa=st.floats(0.0, 2.5), ab=st.floats(0.0, 2.5), margin=st.sampled_from([0.0, 0.001, 0.004]))
def test_restricted_commands_get_the_existing_checkers_verdict(kind, p, aa, ab, margin):
    """The paper's commands are a special case: where the segment checker is decisive, the same verdict."""
    old = region_min(DESIGN, kind, cycle_region(p[0], aa, p[1], ab), margin=margin, tol=math.inf)
    fa = 0.0 if p[0] == 0.0 else math.pi
    fb = 0.0 if p[1] == 0.0 else math.pi
    new = curve_min(DESIGN, kind, (p[0], aa, fa), (p[1], ab, fb), margin=margin)
    if old.status != "undecided" and new.status != "undecided":
        assert new.status == old.status, (old, new)


def test_known_cases():
    """Hand cases: in step the column pair is safe at full amplitude; opposed centrelines touch; a stopped
    pair is one point (one evaluation)."""
    assert curve_min(DESIGN, "vertical", (0.0, 2.5, 0.0), (0.0, 2.5, 0.0)).safe
    r = curve_min(DESIGN, "horizontal", (1.2, 0.3, 0.0), (-1.2, 0.3, 0.0))
    assert r.status == "unsafe" and 0.0 <= r.witness_t < 1.5
    r = curve_min(DESIGN, "vertical", (0.3, 0.0, 0.0), (0.1, 0.0, 1.0), field=False)
    assert r.safe and r.evaluations == 1
    # a column pair with the rear boat's centreline turned to the front boat's side is hit
    r = curve_min(DESIGN, "vertical", (0.0, 0.5, 0.0), (math.pi, 0.5, 0.0))
    assert r.status == "unsafe" and reference_curve("vertical", (0.0, 0.5, 0.0), (math.pi, 0.5, 0.0))[0] == 0.0


def test_a_planted_samples_only_check_is_caught():
    """The judge has teeth: a check that trusts 32 samples (no error bound, no Lipschitz term) passes a
    contact that shapely sees between them; the real check does not.

    Boat b swings at full amplitude past a stopped boat a, placed just inside contact (found by bisection).
    """
    from modboat_verify.kernel import _curve
    from modboat_verify.kernel.clearance import _table_args, pair_offset

    wb = (0.0, 2.5, 0.0)
    lo, hi = 0.0, 1.5
    assert curve_min(DESIGN, "horizontal", (lo, 0.0, 0.0), wb).safe
    for _ in range(40):
        m = 0.5 * (lo + hi)
        lo, hi = (m, hi) if curve_min(DESIGN, "horizontal", (m, 0.0, 0.0), wb).safe else (lo, m)
    wa = (hi + 1e-4, 0.0, 0.0)
    real = curve_min(DESIGN, "horizontal", wa, wb)
    th = real.witness_t * 2 * math.pi / 1.5
    window = np.linspace(th - 0.01, th + 0.01, 201)
    assert reference_distances("horizontal", np.full(201, wa[0]), 2.5 * np.cos(window)).min() == 0.0  # contact
    assert real.status == "unsafe"
    dx, dy = pair_offset(DESIGN, "horizontal")
    out = np.empty(9)
    _curve.curve_min(*_table_args(DESIGN), dx, dy, 0.0, 0.0, np.zeros(1), np.zeros(2, dtype=np.int64), 0,
                     *wa, *wb, 0.0, 0.0, 0.0, math.inf, False, 1, out, np.empty((0, 2)))  # eps = 0, r_max = 0, one pass of samples
    assert out[0] == 0  # the planted bug passes it: the judge above is what catches it


def test_input_is_checked():
    with pytest.raises(ValueError, match="amplitude=-1.0 must be >= 0"):
        curve_min(DESIGN, "vertical", (0.0, -1.0, 0.0), (0.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="phase=nan must be a finite"):
        curve_min(DESIGN, "vertical", (0.0, 1.0, math.nan), (0.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="waveform_b"):
        curve_min(DESIGN, "vertical", (0.0, 1.0, 0.0), (0.0, 1.0))
    with pytest.raises(ValueError, match="period_s=0"):
        curve_min(DESIGN, "vertical", (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), period_s=0)
    with pytest.raises(ValueError, match="clock_offset_s=-1"):
        curve_min(DESIGN, "vertical", (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), clock_offset_s=-1)
    with pytest.raises(ValueError, match="exceeds"):
        curve_min(DESIGN, "vertical", (0.0, 2000.0, 0.0), (0.0, 1.0, 0.0))


def test_batched_checker_agrees_with_one_pair_calls():
    """CurveChecker over a raft's pairs gives each pair's own verdict (catches swapped boats or kinds)."""
    from modboat_verify import Lattice

    lat = Lattice.from_ascii("##\n##")
    idx = {b: i for i, b in enumerate(lat.ids)}
    pairs = [(k, idx[a], idx[b]) for k, a, b in lat.pairs_within(2.0 * DESIGN.r_max * (1 + 1e-9))]
    cc = CurveChecker(PairChecker(DESIGN), pairs)
    rng = np.random.default_rng(5)
    for _ in range(20):
        phi0 = rng.uniform(-math.pi, math.pi, 4)
        amp = rng.uniform(0, 2.5, 4)
        ph = rng.uniform(-math.pi, math.pi, 4)
        ok, rows = cc.check(phi0, amp, ph, 1.5)
        for (k, a, b), row in zip(pairs, rows):
            if k.startswith("diagonal"):
                assert row[0] == 0
                continue
            one = curve_min(DESIGN, k, (phi0[a], amp[a], ph[a]), (phi0[b], amp[b], ph[b]))
            assert {0: "safe", 1: "unsafe", 2: "undecided"}[int(row[0])] == one.status
        assert ok == all(r[0] == 0 for r in rows)


def test_stop_at_witness_leaves_later_pairs_unchecked_never_safe():
    """A batch that stops at the first contact marks the other pairs 3 (not checked), never 0 (safe)."""
    from modboat_verify import Lattice

    lat = Lattice.from_ascii("##\n##")
    idx = {b: i for i, b in enumerate(lat.ids)}
    pairs = [(k, idx[a], idx[b]) for k, a, b in lat.pairs()]
    cc = CurveChecker(PairChecker(DESIGN), pairs)
    # boats 1 and 2 (the first horizontal pair) face each other: contact
    phi0 = np.array([1.4, -1.4, 0.0, 0.0])
    ok, rows = cc.check(phi0, np.array([0.2, 0.2, 0.0, 0.0]), np.zeros(4), 1.5, stop_at_witness=True)
    hit = [r for r in range(len(pairs)) if rows[r, 0] == 1]
    assert not ok and len(hit) == 1 and pairs[hit[0]][1:] == (0, 1)  # the pair that touches, and only it
    others = [r for r in range(len(pairs)) if r != hit[0]]
    assert np.all(rows[others, 0] == 3)  # not checked: never reported safe
    # the contact in the last boats' pair: the first pass's scan finds it before any proof of the others
    phi0 = np.array([0.0, 0.0, 1.4, -1.4])
    ok, rows = cc.check(phi0, np.array([0.0, 0.0, 0.2, 0.2]), np.zeros(4), 1.5, stop_at_witness=True)
    hit = [r for r in range(len(pairs)) if rows[r, 0] == 1]
    assert not ok and len(hit) == 1 and pairs[hit[0]][1:] == (2, 3)
    assert reference_distances("horizontal", np.array([rows[hit[0], 4]]), np.array([rows[hit[0], 5]]))[0] == 0.0
    assert np.all(rows[[r for r in range(len(pairs)) if r != hit[0]], 0] == 3)
