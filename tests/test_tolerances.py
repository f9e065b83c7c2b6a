"""Phase-locked motors with skew: the band regions cover the motor paths, and the tolerances are proofs.

The judge is independent of the code under test: motor paths are simulated
in time from their definition (each motor at the slew rate from its own start
time; each waveform on its own clock), and membership of a sampled point in
the union of the cover regions is decided by shapely.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st

from modboat_verify import TailDesign
from modboat_verify.errors import DesignError
from modboat_verify.kernel import bands
from modboat_verify.kernel.checker import transition_path
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.proof.band_regions import (
    column_band_regions,
    horizontal_band_regions,
    phase_locked_transition_regions,
)
from modboat_verify.proof.regions import boundary_sets
from modboat_verify.proof.tolerances import _bisect

PI = math.pi
DESIGN = TailDesign.modboat()
RATE = DESIGN.slew_rate
W_MAX = 2.0 * PI / DESIGN.period_min_s
SLACK = 1e-8  # rad: cover regions are rounded; membership is judged within this distance


def _union(regions):
    polys = []
    for r in regions:
        v = np.asarray(r["vertices"] if isinstance(r, dict) else r, dtype=float)
        if len(v) >= 3:
            polys.append(shapely.Polygon(v).buffer(SLACK))
        elif len(v) == 2:
            polys.append(shapely.LineString(v).buffer(SLACK))
        else:
            polys.append(shapely.Point(v[0]).buffer(SLACK))
    return shapely.union_all(polys)


def skewed_path(p, q, t_a, t_b, rate, k=41):
    """Both motors at ``rate`` towards ``q``, motor a from ``t_a``, motor b from ``t_b`` (s); sampled in time."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    t_end = max(t_a, t_b) + float(np.max(np.abs(d))) / rate
    ts = np.linspace(min(t_a, t_b), t_end, k)
    u = np.clip(rate * (ts - t_a), 0.0, abs(d[0]))
    v = np.clip(rate * (ts - t_b), 0.0, abs(d[1]))
    return np.stack([p[0] + np.sign(d[0]) * u, p[1] + np.sign(d[1]) * v], axis=1)


def _sample_set(poly, rng):
    w = rng.dirichlet(np.ones(len(poly)))
    return w @ np.asarray(poly)


# ------------------------------------------------------------------------------------------------ declaration
def test_paper_design_declares_phase_locked_with_the_waveforms_slew_rate_and_assumed_skews():
    d = DESIGN
    assert d.motor_model == "phase-locked"
    assert d.slew_rate >= d.amplitude_max * 2 * PI / d.period_s - 1e-3  # 2.5 x 2 pi / 1.5 = 10.47 rad/s
    assert d.start_skew_s == 0.010 and d.clock_offset_s == 0.010
    assert TailDesign.from_dict(d.to_sections(), name=d.name) == d
    assert "phase-locked" in d.motor_summary() and "10 ms" in d.motor_summary()


@pytest.mark.parametrize("motors, needle", [
    ({"model": "phase-locked", "start_skew_s": 0.01, "clock_offset_s": 0.01}, "slew_rate_rad_per_s"),
    ({"model": "phase-locked", "slew_rate_rad_per_s": 10.0, "clock_offset_s": 0.01}, "start_skew_s"),
    ({"model": "phase-locked", "slew_rate_rad_per_s": 10.0, "start_skew_s": 0.01}, "clock_offset_s"),
    ({"model": "phase-locked", "slew_rate_rad_per_s": 10.0, "start_skew_s": -0.01, "clock_offset_s": 0.0},
     "start_skew_s=-0.01"),
    ({"model": "phase-locked", "slew_rate_rad_per_s": 10.0, "start_skew_s": float("nan"), "clock_offset_s": 0.0},
     "start_skew_s=nan"),
    ({"model": "phase-locked", "slew_rate_rad_per_s": 10.0, "start_skew_s": 2.0, "clock_offset_s": 0.0},
     "at most 1 s"),
    ({"model": "equal-speed", "slew_rate_rad_per_s": 10.0, "start_skew_s": 0.01}, "only to model='phase-locked'"),
])
def test_phase_locked_errors_name_field_and_value(motors, needle):
    with pytest.raises(DesignError) as e:
        TailDesign.from_dict({"motors": motors})
    assert needle in str(e.value)


# ------------------------------------------------------------------------------------------------ covers
@pytest.mark.parametrize("kind, ratio", [("horizontal", 1.0), ("vertical", 1.49)])
@pytest.mark.parametrize("sigma, delta", [(0.0, 0.0), (0.03, 0.0), (0.05, 0.02)])
def test_band_regions_cover_every_skewed_path_between_boundary_sets(kind, ratio, sigma, delta):
    """Every skewed path between any two boundary points lies in the union of the obligation's bands."""
    regs = phase_locked_transition_regions(DESIGN, kind=kind, ratio=ratio, start_skew_s=sigma,
                                           clock_offset_s=delta)
    cover = _union(regs)
    sets = boundary_sets(DESIGN, kind=kind, ratio=ratio)
    rng = np.random.default_rng(7)
    w = 1.0 - math.cos(W_MAX * delta)
    for _ in range(25):
        (li, si), (_, sj) = sets[rng.integers(len(sets))], sets[rng.integers(len(sets))]
        p, q = _sample_set(si, rng), _sample_set(sj, rng)
        t_a, t_b = 0.0, float(rng.uniform(-sigma, sigma))
        pts = skewed_path(p, q, t_a, t_b, RATE)
        # the late cycle's tail: one boat still on its old cycle, within A_max (1 - cos(w delta)) of p
        if delta:
            tail = p.copy()
            axis = int(rng.integers(2))
            p0 = _phi0_of(li, axis)  # phi0 = 0 sits at +A, phi0 = pi at pi - A: the tail runs back towards phi0
            amp = abs(p[axis] - p0)
            tail[axis] -= math.cos(p0) * amp * w
            pts = np.vstack([pts, tail])
        for x, y in pts:
            assert cover.contains(shapely.Point(x, y)), (p.tolist(), q.tolist(), t_b, (x, y))


def _phi0_of(label, axis):
    """The centreline of boat ``axis`` (0: a, 1: b) named by a boundary set's label."""
    if label.startswith("column"):
        return 0.0 if label.endswith("=0") else PI
    names = label.split("(")[1].rstrip(")").split(", ")
    return 0.0 if names[axis] == "0" else PI


def test_a_band_half_as_wide_is_caught():
    """Planted bug: a band of s sigma / 2 (or none: the equal-speed path) leaves skewed points outside the cover."""
    sigma = 0.05
    p, q = np.array([0.3, 0.2]), np.array([1.2, 2.4])  # b has the longer move
    long_w, short_w = bands.skew_widths(DESIGN, sigma, 0.0)
    good = _union(transition_path(p, q, "phase-locked", band=(long_w, short_w)))
    half = _union(transition_path(p, q, "phase-locked", band=(long_w / 2, short_w)))
    none = _union(transition_path(p, q, "equal-speed"))
    pts = np.vstack([skewed_path(p, q, 0.0, tb, RATE, k=81) for tb in (-sigma, sigma)])
    assert all(good.contains(shapely.Point(x, y)) for x, y in pts)
    for bad in (half, none):
        assert not all(bad.contains(shapely.Point(x, y)) for x, y in pts)


@given(st.floats(-2.5, 2.5), st.floats(0.6, 3.2), st.floats(-2.5, 2.5), st.floats(0.6, 3.2),
       st.floats(0.0, 0.08), st.floats(0.0, 1.0))
@settings(max_examples=60, deadline=None)
def test_per_jump_band_contains_the_skewed_path(a0, b0, a1, b1, sigma, frac):
    """transition_path('phase-locked') (the guard's and the sweep's regions) holds the actual skewed path."""
    band = bands.skew_widths(DESIGN, sigma, 0.0)
    cover = _union(transition_path((a0, b0), (a1, b1), "phase-locked", band=band))
    for tb in (-sigma * frac, sigma * frac):
        for x, y in skewed_path((a0, b0), (a1, b1), 0.0, tb, RATE):
            assert cover.contains(shapely.Point(x, y))


def late_clock_path(p, q, old_phi0, t_a, t_b, late_a, late_b, rate, w, k=61):
    """Both motors change ``p -> q`` at ``rate``, motor ``i`` from ``t_i >= 0`` (s after the nominal cycle end),
    its old cycle (centreline ``old_phi0[i]``, boundary angle ``p[i]``) ending ``late_i`` s late: until its change
    starts a late boat is still on its old cycle, short of its boundary angle, and its change starts from there.
    Sampled from the nominal cycle end."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    starts, lates = (t_a, t_b), (late_a, late_b)
    amp = [abs(p[i] - old_phi0[i]) for i in range(2)]
    sgn = [math.cos(old_phi0[i]) for i in range(2)]

    def old(i, t):  # the old cycle's angle at time t <= its own end (late_i)
        return old_phi0[i] + sgn[i] * amp[i] * math.cos(w * min(0.0, t - lates[i]))

    begin = [old(i, starts[i]) for i in range(2)]
    t_end = max(starts) + float(np.max(np.abs(q - np.asarray(begin)))) / rate
    out = []
    for t in np.linspace(0.0, t_end, k):
        xy = []
        for i in range(2):
            if t < starts[i]:
                xy.append(old(i, t))
            else:
                move = q[i] - begin[i]
                xy.append(begin[i] + math.copysign(min(rate * (t - starts[i]), abs(move)), move))
        out.append(xy)
    return np.asarray(out)


@given(st.sampled_from([0.0, PI]), st.sampled_from([0.0, PI]), st.floats(0.0, 2.5), st.floats(0.0, 2.5),
       st.floats(-2.5, 2.5), st.floats(0.6, 3.2), st.floats(0.0, 0.08), st.floats(0.0, 0.1),
       st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
@settings(max_examples=80, deadline=None)
def test_per_jump_band_contains_the_path_of_a_boat_on_a_late_clock(pa, pb, aa, ab, a1, b1, sigma, delta,
                                                                   fs, fa, fb):
    """transition_path('phase-locked') holds the path when a boat's old cycle runs late: it starts its change
    short of its boundary angle, which can lie outside the box the jump's ends span (amplitude growing)."""
    p = (pa + math.cos(pa) * aa, pb + math.cos(pb) * ab)
    band = bands.skew_widths(DESIGN, sigma, delta)
    cover = _union(transition_path(p, (a1, b1), "phase-locked", band=band))
    for starts in ((0.0, sigma * fs), (sigma * fs, 0.0)):
        for lates in ((delta * fa, 0.0), (0.0, delta * fb), (delta * fa, delta * fb)):
            for x, y in late_clock_path(p, (a1, b1), (pa, pb), *starts, *lates, RATE, W_MAX):
                assert cover.contains(shapely.Point(x, y)), (p, (a1, b1), starts, lates, (x, y))


def test_a_per_jump_cover_cut_to_the_jumps_own_box_misses_a_late_clock():
    """Planted bug: the cover cut to the box of the jump's ends misses the late boat's start (amplitude 1 -> 2)."""
    p, q, delta = (1.0, 1.0), (2.0, 2.0), 0.04
    band = bands.skew_widths(DESIGN, 0.0, delta)
    path = late_clock_path(p, q, (0.0, 0.0), 0.0, 0.0, 0.0, delta, RATE, W_MAX)
    assert path[:, 1].min() < 1.0 - 1e-4  # the late boat is short of its boundary angle when the other starts
    cover = _union(transition_path(p, q, "phase-locked", band=band))
    assert all(cover.contains(shapely.Point(x, y)) for x, y in path)
    from modboat_verify.kernel.bands import clip_to_box
    tight = _union([clip_to_box(r, (1.0, 1.0, 2.0, 2.0)) for r in transition_path(p, q, "phase-locked", band=band)])
    assert not all(tight.contains(shapely.Point(x, y)) for x, y in path)


@pytest.mark.parametrize("delta", [0.0, 0.01, 0.04])
def test_cycle_bands_cover_waveforms_on_offset_clocks(delta):
    """H's and V's bands hold every pair of waveforms whose clocks differ by up to delta."""
    rng = np.random.default_rng(3)
    h = _union(horizontal_band_regions(DESIGN, clock_offset_s=delta))
    amax = DESIGN.amplitude_max
    for _ in range(400):
        p0a, p0b = rng.choice([0.0, PI]), rng.choice([0.0, PI])
        aa, ab = rng.uniform(0, amax, 2)
        th = rng.uniform(0, 2 * PI)
        off = rng.uniform(-delta, delta)
        w = rng.uniform(2 * PI / DESIGN.period_max_s, W_MAX)
        pa = p0a + aa * math.cos(th) * math.cos(p0a)
        pb = p0b + ab * math.cos(th - w * off) * math.cos(p0b)
        assert h.contains(shapely.Point(pa, pb))
    for p0 in (0.0, PI):
        v = _union(column_band_regions(DESIGN, 1.49, clock_offset_s=delta, phi0=p0))
        for _ in range(300):
            a = rng.uniform(0, amax)
            b = min(amax, a * rng.uniform(1.0, 1.49))
            th, off = rng.uniform(0, 2 * PI), rng.uniform(-delta, delta)
            w = rng.uniform(2 * PI / DESIGN.period_max_s, W_MAX)
            pa = p0 + a * math.cos(th) * math.cos(p0)
            pb = p0 + b * math.cos(th - w * off) * math.cos(p0)
            assert v.contains(shapely.Point(pa, pb))


def test_zero_skew_bands_are_the_equal_speed_regions():
    from modboat_verify.proof.regions import transition_regions

    es = _union(transition_regions(DESIGN, kind="vertical", transition="equal-speed", ratio=1.49))
    pl = _union(phase_locked_transition_regions(DESIGN, kind="vertical", ratio=1.49, start_skew_s=0.0,
                                                clock_offset_s=0.0))
    assert es.symmetric_difference(pl).area < 1e-6


# ------------------------------------------------------------------------------------------------ bisection
def test_bisection_brackets_a_monotone_threshold_and_never_calls_an_unsafe_value_safe():
    calls = []

    def holds(x):
        calls.append(x)
        return (x <= 0.0371), (None if x <= 0.0371 else {"case": "t"})

    lo, hi, why, steps = _bisect(holds, 0.01, 0.5, 1e-3)
    assert lo <= 0.0371 < hi and hi - lo <= 1e-3 and why == {"case": "t"}
    assert all(x <= 0.0371 for x in list(calls) if x <= lo)  # every value called safe is safe
    assert _bisect(lambda x: (False, {"case": "z"}), 0.01, 0.5, 1e-3)[:2] == (None, 0.0)
    assert _bisect(lambda x: (True, None), 0.01, 0.5, 1e-3)[:2] == (0.5, None)


@pytest.mark.slow
def test_paper_tolerances_are_proven_and_no_sampled_path_below_them_touches():
    """The tolerances certify states; dense sampling of real skewed paths finds no contact below them."""
    from modboat_verify.proof.tolerances import timing_tolerances

    t = timing_tolerances(DESIGN, precision_s=2e-3)
    s, c = t["start_skew_s"], t["clock_offset_s"]
    assert s["declared_within"] and c["declared_within"]
    assert 0.01 < s["safe_up_to"] < s["unsafe_at"] and 0.01 < c["safe_up_to"] < c["unsafe_at"]
    err = reference_error_bound(DESIGN, n=720)
    rng = np.random.default_rng(11)
    sets = boundary_sets(DESIGN, kind="vertical", ratio=1.49)
    sigma = s["safe_up_to"]
    for _ in range(150):
        (_, si), (_, sj) = sets[rng.integers(2)], sets[rng.integers(2)]
        p, q = _sample_set(si, rng), _sample_set(sj, rng)
        for x, y in skewed_path(p, q, 0.0, float(rng.choice([-sigma, sigma])), RATE, k=25):
            assert reference_clearance(DESIGN, "vertical", float(x), float(y), n=720) > -err
