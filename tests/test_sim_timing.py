"""The phase-locked plant: timing draws within their bounds, the model's motor paths, rafts against the tolerances.

The motor paths are re-derived here from the model as docs/model.md states it
(each boat on its own clock, a change started after its own delay, straight at
the slew rate), never from the simulator's functions; contacts are re-measured
with shapely; the tolerances are the ones certify wrote to the committed
certificate.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modboat_verify import Lattice, Setpoint, TailDesign
from modboat_verify.cli import main
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.sim.plant import Plant, draw_timing
from modboat_verify.sim.simulator import Simulator, setpoint_schedule
from modboat_verify.sim.timing_sweep import RandomWrenchController, raft, timing_sweep

D = TailDesign.modboat()
CERT = json.loads((Path(__file__).resolve().parents[1] / "proofs" / "certificates" / "modboat.json").read_text())
TOL = CERT["tolerances"]
SKEW_SAFE = TOL["start_skew_s"]["safe_up_to"]
OFFSET_SAFE = TOL["clock_offset_s"]["safe_up_to"]
REF_ERR = reference_error_bound(D)


def _locked(sigma, delta, **kw):
    return Plant(motors="phase-locked", start_skew_s=sigma, clock_offset_s=delta, **kw)


# ---------------------------------------------------------------------- the draws
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 40), bound=st.floats(0.0, 1.0),
       dist=st.sampled_from(["uniform", "extremes"]))
def test_draws_lie_within_the_bound_and_pairs_differ_by_at_most_it(seed, n, bound, dist):
    # Catches: draws centred on 0 (pairs 2x the bound apart), negative delays, a distribution ignored.
    d = draw_timing(np.random.default_rng(seed), n, bound, dist)
    assert d.shape == (n,)
    assert np.all((d >= 0.0) & (d <= bound))
    if n:
        assert d.max() - d.min() <= bound
    if dist == "extremes":
        assert set(d.tolist()) <= {0.0, bound}


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 20), dist=st.sampled_from(["uniform", "extremes"]))
def test_zero_bound_draws_nothing_from_the_generator(seed, n, dist):
    # Catches: a zero-skew plant whose runs differ from the zero-skew model's because it consumed random numbers.
    a, b = np.random.default_rng(seed), np.random.default_rng(seed)
    assert draw_timing(a, n, 0.0, dist).tolist() == [0.0] * n
    assert a.random() == b.random()


def test_uniform_draws_fill_the_interval_and_extremes_hit_both_ends():
    rng = np.random.default_rng(1)
    u = draw_timing(rng, 20000, 0.05)
    assert u.min() < 0.001 and u.max() > 0.049 and abs(u.mean() - 0.025) < 0.001
    e = draw_timing(rng, 20000, 0.05, "extremes")
    assert 0.45 < np.mean(e == 0.05) < 0.55


@pytest.mark.parametrize("args, needle", [
    ((5, -0.01), "bound_s=-0.01"), ((5, math.nan), "bound_s=nan"), ((-1, 0.01), "n=-1"), ((2.5, 0.01), "n=2.5"),
    ((5, 0.01, "normal"), "distribution='normal'"),
])
def test_draw_errors_name_the_field_and_value(args, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(")):
        draw_timing(np.random.default_rng(0), *args)


def test_plant_timing_defaults_to_the_design_declaration_and_checks_its_fields():
    assert Plant(motors="phase-locked").timing(D) == (D.slew_rate, D.start_skew_s, D.clock_offset_s)
    assert _locked(0.05, 0.02, slew_rate_rad_per_s=8.0).timing(D) == (8.0, 0.05, 0.02)
    undeclared = D.replace(motors=None)
    assert Plant(motors="phase-locked", motor_speed=9.0).timing(undeclared) == (9.0, 0.0, 0.0)
    for kw, needle in [(dict(start_skew_s=-0.001), "start_skew_s"), (dict(clock_offset_s=math.inf), "clock_offset_s"),
                       (dict(slew_rate_rad_per_s=0.0), "slew_rate_rad_per_s"),
                       (dict(timing_distribution="gauss"), "timing_distribution"),
                       (dict(clock_offset_draw="never"), "clock_offset_draw")]:
        with pytest.raises(ValueError, match=needle):
            Plant(motors="phase-locked", **kw)
    with pytest.raises(ValueError, match="phase-locked"):
        Plant(motors="synchronized", start_skew_s=0.01)
    with pytest.raises(ValueError, match="quarter"):
        _locked(0.0, 0.3).timing(D)
    lat = Lattice.from_file("parallel-2")
    with pytest.raises(ValueError, match="phase-locked motors only"):
        Simulator(lat, transition="synchronized", plant=Plant(start_skew_s=0.01))


# ---------------------------------------------------------------------- one default everywhere
def test_simulator_follows_the_design_declared_model_by_default_and_names_it():
    lat = Lattice.from_file("parallel-2")
    sim = Simulator(lat)
    assert sim.transition == "phase-locked" == sim.guard.transition and sim.motors == "phase-locked"
    assert sim.timing == (D.slew_rate, D.start_skew_s, D.clock_offset_s)
    r = sim.run(Setpoint(0.04, None), 4.0)
    assert r.info["motors"] == D.motor_summary() and "start skew <= 10 ms" in r.info["motors"]
    assert r.info["plant_timing"]["start_skew_s"] == D.start_skew_s
    old = Simulator(lat, transition="synchronized")
    assert old.motors == "synchronized" and old.timing is None


# ---------------------------------------------------------------------- the motor paths
def _wrench_run(lat, plant, seconds=8.0, seed=4, dt=1.0 / 120.0, mocap_rate=120.0):
    from modboat_verify.sim.plant import MotionCapture

    ctrl = RandomWrenchController(lat, D, seed=seed, period_s=D.period_min_s)
    sim = Simulator(lat, D, controller=ctrl, plant=plant, seed=seed, dt=dt, mocap=MotionCapture(rate_hz=mocap_rate))
    return sim.run(Setpoint(0.0, 0.0), seconds)


def test_zero_bounds_are_the_equal_speed_plant_and_the_same_run_as_synchronized_motors():
    # Catches: a zero-skew phase-locked plant that drifts from its special case (extra random draws, an
    # extra pause per cycle, a different change duration, a shifted waveform).
    lat = raft("3x3")
    rate = 10.0
    pl = _wrench_run(lat, _locked(0.0, 0.0, slew_rate_rad_per_s=rate))
    es = _wrench_run(lat, Plant(motors="equal-speed", motor_speed=rate))
    sy = _wrench_run(lat, Plant(motors="synchronized", motor_speed=rate))
    for other in (es, sy):
        assert np.array_equal(pl.t, other.t) and np.array_equal(pl.state, other.state)
        assert [d.applied for d in pl.decisions] == [d.applied for d in other.decisions]
    # Angles: equal wherever the waveform runs; during changes each motor on the equal-speed path at the rate.
    cycle = np.zeros(pl.t.size, dtype=bool)
    starts = [d.time_s for d in pl.decisions]
    for k, d in enumerate(pl.info["timing_draws"]):
        assert d["start_delay_s"] == [0.0] * lat.n and d["clock_offset_s"] == [0.0] * lat.n
        t0 = d["t_s"] + d["change_s"]
        t1 = starts[k + 1] if k + 1 < len(starts) else math.inf
        cycle |= (pl.t > t0 + 1e-9) & (pl.t <= t1 + 1e-9)  # at t0 equal-speed rounds a0 + (a1 - a0)
        if d["change_s"] == 0.0:
            continue
        sel = (pl.t >= d["t_s"] - 1e-9) & (pl.t <= t0 + 1e-9)
        a, b = pl.phi[sel][0], pl.phi[sel][-1]
        tau = pl.t[sel] - d["t_s"]
        expect = a + np.sign(b - a) * np.minimum(rate * tau[:, None], np.abs(b - a))
        assert np.allclose(pl.phi[sel], expect, atol=1e-12)
    assert np.array_equal(pl.phi[cycle], es.phi[cycle]) and np.array_equal(pl.phi[cycle], sy.phi[cycle])


def _check_motor_paths(lat, r, sigma, delta):
    """Every sample of every boat against the model re-derived from docs/model.md; returns the samples checked.

    Each boat on its own clock (delta_i late) within a cycle, at its boundary once its cycle is over, starting the
    change at t_c + s_i from where it is, straight at the slew rate, then holding until the last motor arrives.
    """
    rate = D.slew_rate
    draws = r.info["timing_draws"]
    assert len(draws) == len(r.decisions)
    prev = None  # (phi0, A, w, offsets) of the previous cycle
    checked = 0
    for k, (dec, d) in enumerate(zip(r.decisions, draws)):
        s_i, o_i = np.array(d["start_delay_s"]), np.array(d["clock_offset_s"])
        assert np.all((s_i >= 0) & (s_i <= sigma)) and np.all((o_i >= 0) & (o_i <= delta))
        ap = dec.applied["boats"]
        phi0 = np.array([b["phi0"] for b in ap])
        amp = np.array([b["amplitude"] for b in ap])
        w = 2 * math.pi / dec.applied["period_s"]
        sgn = np.where(phi0 == 0.0, 1.0, -1.0)
        target = phi0 + amp * sgn
        t_c = dec.time_s
        t_cycle = t_c + d["change_s"]
        t_next = r.decisions[k + 1].time_s if k + 1 < len(r.decisions) else r.t[-1]

        def old(t, i):
            if prev is None:
                return 0.0
            p0, a, w0, op = prev
            rho = t - t_c - op[i]
            return p0[i] + a[i] * (1.0 if p0[i] == 0.0 else -1.0) * (math.cos(w0 * rho) if rho < 0 else 1.0)

        # the change lasts until the last motor has arrived, rounded up to a whole step
        if d["change_s"] > 0:
            need = max(s_i[i] + abs(target[i] - old(t_c + s_i[i], i)) / rate for i in range(lat.n))
            assert need - 1e-9 <= d["change_s"] < need + r.info["dt_s"] + 1e-9
        for j in np.nonzero((r.t >= t_c - 1e-9) & (r.t <= t_next + 1e-9))[0]:
            t = r.t[j]
            for i in range(lat.n):
                if t <= t_cycle + 1e-9 and d["change_s"] > 0:
                    start = t_c + s_i[i]
                    if t < start - 1e-9:
                        want = old(t, i)
                    else:
                        p = old(start, i)
                        want = p + math.copysign(min(rate * (t - start), abs(target[i] - p)), target[i] - p)
                        if t >= t_cycle - 1e-9:
                            want = target[i]
                else:
                    tt = t - t_cycle - o_i[i]
                    want = phi0[i] + amp[i] * sgn[i] * (math.cos(w * tt) if tt > 0 else 1.0)
                assert r.phi[j, i] == pytest.approx(want, abs=1e-9), (k, t, i)
                checked += 1
        prev = (phi0, amp, w, o_i)
    speeds = np.abs(np.diff(r.phi, axis=0)) / np.diff(r.t)[:, None]
    assert speeds.max() <= max(rate, D.amplitude_max * 2 * math.pi / D.period_min_s) * (1 + 1e-9)
    return checked


@pytest.mark.parametrize("draw", ["cycle", "run"])
def test_motor_paths_follow_the_model_with_their_drawn_delays_and_offsets(draw):
    # Catches: delays or offsets outside their bounds, a late boat that waits for its cycle end before starting,
    # a clock offset applied with the wrong sign, a slew faster or slower than the rate, a boat moving before its
    # start, a change that ends before the last motor arrives.  dt = 1 ms so that the checks see inside a skew.
    lat = Lattice.from_file("L")
    sigma, delta = 0.05, 0.03
    r = _wrench_run(lat, _locked(sigma, delta, clock_offset_draw=draw), seconds=6.0, dt=1e-3, mocap_rate=100.0)
    offs = np.array([d["clock_offset_s"] for d in r.info["timing_draws"]])
    if draw == "run":
        assert np.all(offs == offs[0])
    else:
        assert len({tuple(o) for o in offs}) > 1
    assert any(d["change_s"] > 0 for d in r.info["timing_draws"]) and len(r.decisions) >= 4
    assert _check_motor_paths(lat, r, sigma, delta) > 1000


@pytest.mark.slow
@settings(max_examples=12, deadline=None)
@given(sigma=st.floats(0.0, 0.3), delta=st.floats(0.0, 0.15), seed=st.integers(0, 2**16),
       dist=st.sampled_from(["uniform", "extremes"]), draw=st.sampled_from(["cycle", "run"]),
       name=st.sampled_from(["L", "3x3", "parallel-2"]))
def test_motor_paths_follow_the_model_for_any_bounds(sigma, delta, seed, dist, draw, name):
    lat = raft(name)
    r = _wrench_run(lat, _locked(sigma, delta, timing_distribution=dist, clock_offset_draw=draw), seconds=4.0,
                    seed=seed, dt=1e-3, mocap_rate=100.0)
    assert _check_motor_paths(lat, r, sigma, delta) > 0


def test_clock_offsets_shift_each_waveform_and_keep_its_shape():
    # A boat delta late reaches the bottom of its stroke delta later: measured on the sampled angles.
    lat = Lattice.from_file("parallel-2")
    from modboat_verify.sim.plant import MotionCapture
    ctrl = RandomWrenchController(lat, D, seed=2, period_s=D.period_min_s)
    r = Simulator(lat, D, controller=ctrl, plant=_locked(0.0, 0.04, timing_distribution="extremes"), seed=11,
                  dt=1e-3, mocap=MotionCapture(rate_hz=100.0)).run(Setpoint(0.0, 0.0), 5.0)
    seen = 0
    for k, (dec, d) in enumerate(zip(r.decisions[:-1], r.info["timing_draws"])):
        t0 = dec.time_s + d["change_s"]
        sel = (r.t >= t0) & (r.t <= t0 + dec.applied["period_s"])
        for i, b in enumerate(dec.applied["boats"]):
            if b["amplitude"] < 0.5:
                continue
            seg = r.phi[sel, i]
            extreme = np.argmin(seg) if b["phi0"] == 0.0 else np.argmax(seg)  # cos(w t) = -1: half a period in
            assert r.t[sel][extreme] - t0 == pytest.approx(dec.applied["period_s"] / 2 + d["clock_offset_s"][i],
                                                            abs=1.5e-3)
            seen += 1
    assert seen >= 4


# ---------------------------------------------------------------------- rafts against the certified tolerances
def _shapely_least(design, lat, res, every=1):
    """Least shapely clearance over the run's samples (every ``every``-th), per pair, and its argmin."""
    best = (math.inf, None)
    for j in range(0, res.t.size, every):
        for kind, a, b in lat.pairs():
            if kind.startswith("diagonal"):
                continue  # 2 sqrt(2) r_t > 2 r_max: no angle can make a diagonal pair touch
            ia, ib = lat.ids.index(a), lat.ids.index(b)
            c = reference_clearance(design, kind, res.phi[j, ia], res.phi[j, ib], n=360)
            if c < best[0]:
                best = (c, (kind, a, b, float(res.t[j])))
    return best


def test_skew_and_offset_below_the_certified_tolerances_never_touch_fast():
    # Both bounds at 90 % of what certify proved, drawn at their extremes; L and 3x3 under random paper commands.
    assert SKEW_SAFE > 0.05 and OFFSET_SAFE > 0.05
    for name in ("L", "3x3"):
        lat = raft(name)
        res = _wrench_run(lat, _locked(0.9 * SKEW_SAFE, 0.9 * OFFSET_SAFE, timing_distribution="extremes"),
                          seconds=8.0, seed=3)
        assert res.contacts == [] and res.monitor["unresolved_intervals"] == 0
        c, where = _shapely_least(D, lat, res, every=5)
        assert c > REF_ERR, (name, c, where)  # shapely agrees: apart at every sample checked


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["start-skew", "clock-offset"])
def test_a_sweep_below_the_certified_tolerance_never_touches(axis):
    safe = SKEW_SAFE if axis == "start-skew" else OFFSET_SAFE
    out = timing_sweep(axis, [0.5 * safe, 0.8 * safe, safe], runs=8, seconds=30.0, seed=5, tolerances=TOL)
    assert out["contacts_below_tolerance"] == 0
    assert all(r["runs_with_contact"] == 0 and r["least_clearance_m"] > 0 for r in out["rows"])
    assert all(r["guard_interventions"] == 0 for r in out["rows"])


@pytest.mark.parametrize("axis, value", [("start-skew", 0.3), ("clock-offset", 0.15)])
def test_well_above_the_tolerance_a_raft_touches_and_shapely_agrees(axis, value):
    # Deterministic: seed 0, the 3x3 raft, 10 s of random paper commands.  The same commands with the bound at 0
    # do not touch: the contact is the timing's doing (a plant that ignored its draws would fail here).
    out = timing_sweep(axis, [0.0, value], rafts=("3x3",), runs=1, seconds=10.0, seed=0, tolerances=TOL)
    zero, above = out["rows"]
    assert zero["runs_with_contact"] == 0 and above["runs_with_contact"] == 1
    c = above["first_contact"]
    assert c["depth_m"] > 1e-3
    assert c["shapely_clearance_m"] < 0.0 and abs(c["shapely_clearance_m"] + c["depth_m"]) < 2e-4
    assert value > 2 * out["certified"]["safe_up_to_s"]
    assert out["first_contact_s"] == value and out["model"] == D.motor_summary("phase-locked")


def test_sweep_checks_its_input():
    for kw, needle in [(dict(axis="skew"), "axis='skew'"), (dict(values_s=[-0.01]), "-0.01"),
                       (dict(values_s=[0.3], axis="clock-offset"), "0.3"), (dict(runs=0), "runs=0"),
                       (dict(commands="random"), "commands='random'"), (dict(rafts="L"), "rafts='L'"),
                       (dict(seconds=math.nan), "seconds=nan"), (dict(distribution="x"), "distribution='x'")]:
        with pytest.raises(ValueError, match=needle):
            timing_sweep(**{"tolerances": TOL, **kw})
    with pytest.raises(ValueError, match="slew_rate"):
        timing_sweep(design=D.replace(motors=None), tolerances=TOL)
    with pytest.raises(ValueError, match="period_s=0.5"):
        RandomWrenchController(raft("3x3"), D, period_s=0.5)


def test_experiments_skew_writes_json_text_and_figure(tmp_path, capsys):
    cert = Path(__file__).resolve().parents[1] / "proofs" / "certificates" / "modboat.json"
    rc = main(["experiments", "skew", "--axis", "start-skew", "--values-ms", "0", "20", "--rafts", "square",
               "--runs", "1", "--seconds", "3", "--out", str(tmp_path), "--quiet", "--certificate", str(cert)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "phase-locked (slew 10.47 rad/s" in out and "certified: X holds for start-skew <= " in out
    rep = json.loads((tmp_path / "timing-sweep.json").read_text())
    sw = rep["sweeps"]["start-skew"]
    assert [r["value_s"] for r in sw["rows"]] == [0.0, 0.02] and sw["model"] == D.motor_summary()
    assert sw["certified"]["safe_up_to_s"] == SKEW_SAFE and rep["tolerances_from"] == str(cert)
    assert (tmp_path / "sim-start-skew.png").stat().st_size > 10_000
    assert main(["experiments", "skew", "--values-ms", "10"]) == 2  # one grid needs one axis
    assert "--values-ms needs --axis" in capsys.readouterr().err
    assert main(["experiments", "skew", "--axis", "clock-offset", "--values-ms", "-5", "--rafts", "square"]) == 2
    assert "-0.005" in capsys.readouterr().err
    other = tmp_path / "other.json"
    other.write_text(json.dumps({**json.loads(cert.read_text()), "design": {"name": "x", "sha256": "0" * 64}}))
    assert main(["experiments", "skew", "--axis", "start-skew", "--values-ms", "0", "--certificate", str(other)]) == 2
    assert "another design" in capsys.readouterr().err
    assert main(["experiments", "skew", "--axis", "start-skew", "--values-ms", "0", "--certificate",
                 str(tmp_path / "timing-sweep.json")]) == 2
    assert "tolerances" in capsys.readouterr().err


def test_sim_command_names_the_model_and_takes_timing_bounds(capsys):
    rc = main(["sim", "square", "--protocol", "yaw-step", "--seconds", "4", "--ideal", "--start-skew-ms", "30",
               "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert rep["info"]["transition"] == "phase-locked" and rep["info"]["motors"] == D.motor_summary()
    assert rep["info"]["plant_timing"]["start_skew_s"] == 0.03
    assert main(["sim", "square", "--protocol", "yaw-step", "--seconds", "2", "--motors", "equal-speed",
                 "--clock-offset-ms", "5"]) == 2
    assert "phase-locked" in capsys.readouterr().err


def test_raft_names_rectangles_and_refuses_bad_ones():
    sq = raft("3x3")
    assert sq.n == 9 and sq.name == "3x3" and sq.width_x == 3 and sq.width_y == 3
    assert raft("L").n == 5
    for bad in ("0x3", "9x9"):
        with pytest.raises(ValueError, match=bad):
            raft(bad)
    with pytest.raises(ValueError):
        raft("no-such-raft")


def test_paper_experiments_name_the_motor_model(capsys):
    assert main(["experiments", "--repeats", "1", "--configs", "parallel-2", "--no-variants"]) == 0
    out = capsys.readouterr().out
    assert f"motors: guard {D.motor_summary()}; simulated motors as the guard's model" in out
