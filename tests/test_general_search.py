"""The general cycle check's search under a clock offset and its quick decisions, and the general cycle change's
band, judged by dense shapely sampling and by motor paths simulated in time (never by the code under test)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modboat_verify.kernel.curve import CurveChecker, curve_min
from modboat_verify.kernel.checker import PairChecker
from modboat_verify.runtime import _general_kernels

from _dense_ref import DESIGN, REF_TOL, reference_curve, reference_distances  # tests/_dense_ref.py

W = 2 * math.pi / 1.5
_FAST = settings(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow])
_SLOW = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def waveforms(max_amp=2.5):
    return st.tuples(st.floats(-1.0, 1.0), st.floats(0.0, max_amp), st.floats(-math.pi, math.pi))


def _offset_bound_is_sound(kind, wa, wb, delta, n=240, shifts=9):
    """Every pair check the guard and the batch run (tol = inf: the quick decisions are on) under a clock offset:
    the lower bound never exceeds the least clearance shapely finds at any shift of boat b's clock across the band,
    and a pass has no contact at any of them (catches a band clip that drops offsets, a box split that loses a
    piece, or a quick decision claiming more than its threshold shows)."""
    e = W * delta
    ref, _ = reference_curve(kind, wa, wb, n=n, offsets=np.linspace(-e, e, shifts))
    for stop in (False, True):
        r = curve_min(DESIGN, kind, wa, wb, clock_offset_s=delta, stop_at_witness=stop)
        assert r.lower_bound <= max(ref, 0.0) + REF_TOL, (stop, r, ref)
        if r.safe:
            assert ref > -REF_TOL, (stop, r, ref)


@_FAST
@given(kind=st.sampled_from(["vertical", "horizontal"]), wa=waveforms(), wb=waveforms())
def test_offset_search_bound_is_below_the_dense_minimum(kind, wa, wb):
    _offset_bound_is_sound(kind, wa, wb, 0.01, n=90, shifts=3)


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(["vertical", "horizontal"]), wa=waveforms(), wb=waveforms(),
       delta=st.sampled_from([0.01, 0.04]))
def test_offset_search_bound_is_below_the_dense_minimum_many(kind, wa, wb, delta):
    _offset_bound_is_sound(kind, wa, wb, delta, n=240, shifts=9)


def _quick_bound_is_sound(kind, wa, wb, margin, n=360):
    """Without a clock offset, tol = inf (quick decisions): the bound is below shapely's dense minimum and the
    verdict is never safe where shapely sees clearance <= margin."""
    r = curve_min(DESIGN, kind, wa, wb, margin=margin)
    ref, _ = reference_curve(kind, wa, wb, n=n)
    assert r.lower_bound <= max(ref, margin) + REF_TOL, (r, ref)
    if r.safe:
        assert ref > margin - REF_TOL, (r, ref)


@_FAST
@given(kind=st.sampled_from(["vertical", "horizontal"]), wa=waveforms(), wb=waveforms(),
       margin=st.sampled_from([0.0, 0.002]))
def test_quick_decisions_keep_the_bound_below_the_dense_minimum(kind, wa, wb, margin):
    _quick_bound_is_sound(kind, wa, wb, margin)


@pytest.mark.slow
@_SLOW
@given(kind=st.sampled_from(["vertical", "horizontal"]), wa=waveforms(), wb=waveforms(),
       margin=st.sampled_from([0.0, 0.002]))
def test_quick_decisions_keep_the_bound_below_the_dense_minimum_many(kind, wa, wb, margin):
    _quick_bound_is_sound(kind, wa, wb, margin, n=720)


@pytest.mark.slow
def test_near_tangent_pair_under_offset_is_bracketed():
    """A column pair whose least clearance over the offset band is a fraction of a millimetre (found by
    bisection on boat b's centreline, shapely's shifts judging): the check's bound stays below shapely's
    minimum, and it passes only what shapely finds clear."""
    e = W * 0.01
    wa = (0.2, 1.0, 0.5)

    def ref(p):
        return reference_curve("horizontal", wa, (p, 1.0, -0.5), n=240, offsets=np.linspace(-e, e, 9))[0]

    lo, hi = 0.0, -0.5  # clear at lo, contact at hi
    assert ref(lo) > 0.0 and ref(hi) == 0.0
    for _ in range(12):
        m = 0.5 * (lo + hi)
        lo, hi = (m, hi) if ref(m) > 0.0 else (lo, m)
    for p in (lo + 0.01, lo + 0.002, lo, hi):
        wb = (p, 1.0, -0.5)
        r = curve_min(DESIGN, "horizontal", wa, wb, clock_offset_s=0.01)
        d = ref(p)
        assert r.lower_bound <= d + REF_TOL, (p, r, d)
        assert not r.safe or d > 0.0, (p, r, d)


def test_batch_under_offset_agrees_with_one_pair_calls():
    """CurveChecker with a clock offset gives each pair the one-pair verdict (catches a batch that shares state
    between pairs, e.g. the kernel's warm start or the quick decisions' least bound)."""
    from modboat_verify import Lattice

    lat = Lattice.from_ascii("##\n##")
    idx = {b: i for i, b in enumerate(lat.ids)}
    pairs = [(k, idx[a], idx[b]) for k, a, b in lat.pairs_within(2.0 * DESIGN.r_max * (1 + 1e-9))]
    cc = CurveChecker(PairChecker(DESIGN), pairs, clock_offset_s=0.01)
    rng = np.random.default_rng(11)
    for _ in range(8):
        phi0 = rng.uniform(-0.6, 0.6, 4)
        amp = rng.uniform(0, 2.5, 4)
        ph = rng.normal(0.0, 0.6, 4)
        _, rows = cc.check(phi0, amp, ph, 1.5)
        for (k, a, b), row in zip(pairs, rows):
            if k.startswith("diagonal"):
                continue
            one = curve_min(DESIGN, k, (phi0[a], amp[a], ph[a]), (phi0[b], amp[b], ph[b]), clock_offset_s=0.01)
            assert {0: "safe", 1: "unsafe", 2: "undecided"}[int(row[0])] == one.status


# ---------------------------------------------------------------- the general cycle change's band

def _late_deviation(amp, phase, x, k=4001):
    """Dense: the largest distance of a boat on ``amp cos(theta + phase)`` from its boundary angle while theta is
    up to ``x`` short of a whole turn."""
    s = np.linspace(0.0, x, k)
    return float(np.max(np.abs(amp * np.cos(phase - s) - amp * math.cos(phase))))


@settings(max_examples=200, deadline=None)
@given(amp=st.floats(0.0, 2.5), phase=st.floats(-2 * math.pi, 2 * math.pi), period=st.floats(1.0, 3.0),
       delta=st.floats(0.0, 0.2))
def test_clock_term_bounds_a_late_boat(amp, phase, period, delta):
    x = 2 * math.pi / period * delta
    assert _late_deviation(amp, phase, x) <= _general_kernels.clock_term(amp, phase, x)


def test_the_paper_turning_point_term_is_caught():
    """Planted bug: the paper's term A (1 - cos x) (its commands change at a turning point) under-covers a general
    phase; the dense judge above catches it."""
    amp, phase, x = 2.0, 1.0, 2 * math.pi / 1.0 * 0.01
    assert _late_deviation(amp, phase, x) > amp * (1 - math.cos(x)) * 10
    assert _late_deviation(amp, phase, x) <= _general_kernels.clock_term(amp, phase, x)


def _late_general_path(p, q, old, starts, lates, rate, w, k=61):
    """Both motors change ``p -> q`` at ``rate``, motor ``i`` from ``starts[i] >= 0`` (s after the nominal cycle
    end); its old cycle ``old[i] = (phi0, A, phase)`` (boundary angle ``p[i]``) ends ``lates[i]`` s late: until
    its change starts a late boat is still on its old cycle, and its change starts from there."""
    def on_old(i, t):
        phi0, amp, phase = old[i]
        return phi0 + amp * math.cos(w * min(0.0, t - lates[i]) + phase)

    begin = [on_old(i, starts[i]) for i in range(2)]
    t_end = max(starts) + max(abs(q[i] - begin[i]) for i in range(2)) / rate
    out = []
    for t in np.linspace(0.0, t_end, k):
        xy = []
        for i in range(2):
            if t < starts[i]:
                xy.append(on_old(i, t))
            else:
                move = q[i] - begin[i]
                xy.append(begin[i] + math.copysign(min(rate * (t - starts[i]), abs(move)), move))
        out.append(xy)
    return np.asarray(out)


def _jump_cover(p, q, old, skew, x, clock=_general_kernels.clock_term):
    """The shapely union of the regions the general guard proves for the jump p -> q (the kernel's own rows)."""
    from modboat_verify.runtime._guard_kernels import _phase_locked_rows

    wl, ws = _general_kernels.band_widths(p[0], p[1], q[0], q[1], skew, clock(old[0][1], old[0][2], x),
                                          clock(old[1][1], old[1][2], x))
    kb, rx, ry = np.zeros(2, np.int64), np.zeros((2, 8)), np.zeros((2, 8))
    nv, rm = np.zeros(2, np.int64), np.zeros(2, np.int64)
    m = _phase_locked_rows(p[0], p[1], q[0], q[1], 0, 0, 0, kb, rx, ry, nv, rm, wl, ws)
    return shapely.union_all([shapely.MultiPoint(list(zip(rx[r, :nv[r]], ry[r, :nv[r]]))).convex_hull
                              for r in range(m)])


def _covers(cover, pts):
    return all(cover.buffer(1e-9).contains(shapely.Point(px, py)) for px, py in pts)


_JUMPS = dict(old_a=waveforms(), old_b=waveforms(), q=st.tuples(st.floats(-2.5, 2.5), st.floats(-2.5, 2.5)),
              period=st.floats(1.0, 3.0), fs=st.floats(0.0, 1.0), fa=st.floats(0.0, 1.0), fb=st.floats(0.0, 1.0))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(**_JUMPS)
def test_general_jump_band_contains_the_simulated_motors(old_a, old_b, q, period, fs, fa, fb):
    _jump_holds_the_motors(old_a, old_b, q, period, fs, fa, fb)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(**_JUMPS)
def test_general_jump_band_contains_the_simulated_motors_many(old_a, old_b, q, period, fs, fa, fb):
    _jump_holds_the_motors(old_a, old_b, q, period, fs, fa, fb)


def _jump_holds_the_motors(old_a, old_b, q, period, fs, fa, fb):
    """The cycle change's regions (the legs swept by the band box, each boat's clock term from the cycle it
    leaves) hold the motors' path for any start skew and late clocks within the design's (catches a clock term
    too small for a general phase, a band given to the wrong axis, or the skew on the shorter move)."""
    sigma, delta, rate = DESIGN.start_skew_s, DESIGN.clock_offset_s, DESIGN.slew_rate
    w = 2 * math.pi / period
    old = (old_a, old_b)
    p = tuple(o[0] + o[1] * math.cos(o[2]) for o in old)
    cover = _jump_cover(p, q, old, rate * sigma, w * delta)
    for starts in ((0.0, sigma * fs), (sigma * fs, 0.0)):
        for lates in ((delta * fa, 0.0), (0.0, delta * fb), (delta * fa, delta * fb)):
            pts = _late_general_path(p, q, old, starts, lates, rate, w)
            assert _covers(cover, pts), (p, q, old, starts, lates)


def test_a_jump_band_with_the_turning_point_term_misses_a_late_general_boat():
    """Planted bug: the band with the paper's clock term A (1 - cos x) misses the path of a boat whose old
    cycle, at phase 1.2 rad, runs 10 ms late; the real band holds it (the judge has teeth)."""
    sigma, delta, rate = DESIGN.start_skew_s, DESIGN.clock_offset_s, DESIGN.slew_rate
    w = 2 * math.pi / 1.0
    old = ((0.0, 0.0, 0.0), (0.3, 2.5, 1.2))
    p = tuple(o[0] + o[1] * math.cos(o[2]) for o in old)
    q = (0.8, p[1])  # only boat a moves: boat b, late, is still on its old cycle while a slews
    pts = _late_general_path(p, q, old, (0.0, 0.0), (0.0, delta), rate, w)
    assert _covers(_jump_cover(p, q, old, rate * sigma, w * delta), pts)
    paper = lambda amp, phase, x: amp * (1.0 - math.cos(x)) + 1e-12  # noqa: E731
    assert not _covers(_jump_cover(p, q, old, rate * sigma, w * delta, clock=paper), pts)


def _guard_cover(p, q, skew, x):
    """The regions the general guard proves for the jump p -> q, with the band its ``clock_args`` gives."""
    from modboat_verify.runtime.general import clock_args

    _s, _x, amp, phase = clock_args(DESIGN, "phase-locked", 2)
    clock = lambda a, ph, xx: _general_kernels.clock_term(amp[0], phase[0], xx)  # noqa: E731
    return _jump_cover(p, q, ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), skew, x, clock=clock)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(old=waveforms(max_amp=0.0), new=waveforms(max_amp=DESIGN.amplitude_max), b_end=st.floats(-2.5, 2.5),
       period=st.floats(DESIGN.period_min_s, 3.0), f=st.floats(0.0, 1.0))
def test_general_jump_band_holds_an_early_boat_on_the_cycle_it_enters(old, new, b_end, period, f):
    """A boat whose clock runs early starts the cycle it enters up to ``w delta`` before a late neighbour has
    left its end point: the guard's band must hold those angles too, not only the late boat's on the cycle it
    leaves (here the cycle left is at rest, so a band from the left cycle alone would be about zero wide)."""
    sigma, delta, rate = DESIGN.start_skew_s, DESIGN.clock_offset_s, DESIGN.slew_rate
    w = 2 * math.pi / period
    p = (old[0], b_end)
    q = (new[0] + new[1] * math.cos(new[2]), b_end)
    cover = _guard_cover(p, q, rate * sigma, 2 * math.pi / DESIGN.period_min_s * delta)
    s = w * delta * f
    pts = [(new[0] + new[1] * math.cos(u + new[2]), b_end) for u in np.linspace(0.0, s, 9)]
    assert _covers(cover, pts), (p, q, new, s)


def test_a_band_from_the_cycle_left_alone_misses_an_early_boat():
    """Planted bug: with the clock term of the cycle it leaves (at rest: zero), the band misses an early boat
    already on a phase-pi/2 cycle it enters; the guard's band holds it (the test above has teeth)."""
    delta = DESIGN.clock_offset_s
    w = 2 * math.pi / DESIGN.period_min_s
    new = (0.2, 1.0, 0.5 * math.pi)
    p, q = (0.2, 0.4), (new[0] + new[1] * math.cos(new[2]), 0.4)
    pts = [(new[0] + new[1] * math.cos(u + new[2]), 0.4) for u in np.linspace(0.0, w * delta, 9)]
    assert _covers(_guard_cover(p, q, 0.0, w * delta), pts)
    left_only = _jump_cover(p, q, ((0.2, 0.0, 0.0), (0.4, 0.0, 0.0)), 0.0, w * delta)
    assert not _covers(left_only, pts)
