"""Identification: the measurement files, the impulse-response drag fit and the thrust-stand alpha fit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from modboat_verify.cli import main
from modboat_verify.errors import DataError
from modboat_verify.model.design import TailDesign
from modboat_verify.model.lattice import Lattice
from modboat_verify.identification.identify import (fit_alpha, fit_drag, gammas_from_alphas, simulate_impulse,
                                         synthetic_thrust_stand)
from modboat_verify.identification.logs import read_mocap_csv, read_thrust_csv, write_mocap_csv, write_thrust_csv
from modboat_verify.sim.plant import MotionCapture, Plant

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------- files
def _write(tmp_path, text, name="log.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _mocap_text(n=12, header="t_s,x_m,y_m,yaw_rad", row=lambda i: f"{i / 120},0,{i * 1e-3},0"):
    return header + "\n" + "\n".join(row(i) for i in range(n)) + "\n"


def test_mocap_round_trip_extra_columns_any_order_comments_bom(tmp_path):
    t = np.arange(20) / 120.0
    p = write_mocap_csv(tmp_path / "a.csv", t, np.sin(t), np.cos(t), np.linspace(-3.1, 3.1, 20), comment="from a test")
    log = read_mocap_csv(p)
    assert np.array_equal(log.t, t) and np.array_equal(log.x, np.sin(t))
    text = "\ufeff# tracker export\nyaw_rad,frame,y_m,t_s,x_m,quality\n" + "\n".join(
        f"0.1,{i},{i * 1e-3},{i / 120},2.0,good" for i in range(12)) + "\n\n"
    log = read_mocap_csv(_write(tmp_path, text, "b.csv"))
    assert len(log) == 12 and log.x[0] == 2.0 and log.yaw[3] == 0.1


def test_mocap_yaw_is_unwrapped(tmp_path):
    yaw = [3.1, -3.1, -3.0] + [-3.0] * 9
    log = read_mocap_csv(_write(tmp_path, _mocap_text(row=lambda i: f"{i},0,0,{yaw[i]}")))
    assert log.yaw[1] == pytest.approx(2 * math.pi - 3.1)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("", "empty file"),
        (_mocap_text(header="t_s,x_m,y_m"), "lacks column(s) yaw_rad"),
        (_mocap_text(header="t,x,y,yaw"), "lacks column(s) t_s, x_m, y_m, yaw_rad"),
        (_mocap_text(row=lambda i: f"{i},0,{'abc' if i == 4 else 0},0"), ":6: column y_m: 'abc' is not a number"),
        (_mocap_text(row=lambda i: f"{i},{'nan' if i == 2 else 0},0,0"), ":4: column x_m: 'nan' must be finite"),
        (_mocap_text(row=lambda i: f"{i},{'1e999' if i == 2 else 0},0,0"), ":4: column x_m: '1e999' must be finite"),
        (_mocap_text(row=lambda i: f"{0 if i == 5 else i},0,0,0"), ":7: column t_s"),
        (_mocap_text(row=lambda i: f"{i},0,0" + (",9" if i == 3 else ",0") + (",1" if i == 3 else "")), ":5: 5 fields"),
        (_mocap_text(n=5), "5 data rows; at least 10"),
        (_mocap_text(row=lambda i: f"{i},{'9' * 5000 if i == 1 else 0},0,0"), ":3: column x_m: a 5000-character"),
        ("t_s,t_s,x_m,y_m,yaw_rad\n", "appears twice"),
        (_mocap_text(row=lambda i: f"{i * 1e-300},0,{i * 1e-3},0"), "s apart; a tracker samples at most"),
        (_mocap_text(row=lambda i: f"{i * 1e10},0,{i * 1e-3},0"), "spans"),
    ],
)
def test_mocap_errors_name_file_line_and_column(tmp_path, text, needle):
    p = _write(tmp_path, text)
    with pytest.raises(DataError) as exc:
        read_mocap_csv(p)
    assert needle in str(exc.value) and str(p) in str(exc.value)


def test_missing_file_and_binary_file(tmp_path):
    with pytest.raises(DataError, match="no such file"):
        read_mocap_csv(tmp_path / "none.csv")
    b = tmp_path / "bin.csv"
    b.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(DataError, match="not UTF-8"):
        read_mocap_csv(b)


@pytest.mark.parametrize(
    "rows, needle",
    [
        (["1,1.0,0.1", "1,2.0,0.2"], "no 'baseline' rows"),
        (["baseline,1,0.1", "baseline,2,0.2", "2,1,0.1", "2,2,0.3"], "must run 1..K without gaps"),
        (["baseline,1,0.1", "baseline,2,0.2", "front,1,0.1"], ":4: column case: 'front'"),
        (["baseline,1,0.1", "baseline,2,0.2", "1,x,0.1"], ":4: column amplitude_rad: 'x'"),
        (["baseline,1,0.1", "baseline,2,0.2", "1,1,0.1"], "case 1 has 1 row"),
    ],
)
def test_thrust_table_errors(tmp_path, rows, needle):
    p = _write(tmp_path, "case,amplitude_rad,thrust_n\n" + "\n".join(rows) + "\n", "thrust.csv")
    with pytest.raises(DataError, match=None) as exc:
        read_thrust_csv(p)
    assert needle in str(exc.value)


# ---------------------------------------------------------------------- drag
def _truth(lat, plant):
    c_l, c_r, _ = plant.drag(lat, TailDesign.modboat())
    return {"surge": c_l, "yaw": c_r}


@pytest.mark.parametrize("name", ["parallel-3", "L", "4LW"])
@pytest.mark.parametrize("motion", ["surge", "yaw"])
def test_fit_recovers_the_simulators_true_drag_within_its_interval(name, motion):
    # A plant whose drag is NOT the projection, so the fit cannot pass by returning the controller's table.
    lat = Lattice.from_file(name)
    plant = Plant(c_l=1.3 * _truth(lat, Plant())["surge"], c_r=0.8 * _truth(lat, Plant())["yaw"],
                  thrust_noise=0.1)
    truth = _truth(lat, plant)[motion]
    logs = [simulate_impulse(lat, plant=plant, mocap=MotionCapture.optitrack(), motion=motion, seed=s, seconds=8.0)
            for s in (11, 12)]
    fit = fit_drag(logs, lat)
    assert fit.motion == motion
    assert fit.interval[0] <= truth <= fit.interval[1]
    assert fit.std / truth < 0.01


def test_drag_interval_coverage_over_noise_draws():
    lat = Lattice.from_file("parallel-2")
    truth = _truth(lat, Plant())["surge"]
    z = []
    for s in range(30):
        f = fit_drag(simulate_impulse(lat, motion="surge", seed=s, seconds=6.0), lat)
        z.append((f.value - truth) / f.std)
    z = np.array(z)
    assert abs(z.mean()) < 0.6 and 0.6 < z.std() < 1.6  # standard errors neither far too small nor far too large
    assert np.mean(np.abs(z) < 1.96) >= 0.8


def test_a_wrong_mass_is_caught_by_the_interval():
    # Planted bug: the fit told the raft is twice as heavy as it is returns twice the drag, far outside the interval.
    lat = Lattice.from_file("parallel-3")
    heavy = Lattice.from_file("parallel-3", design=TailDesign.modboat().replace(boat={"mass_kg": 1.32}))
    log = simulate_impulse(lat, motion="surge", seed=3, seconds=8.0)
    truth = _truth(lat, Plant())["surge"]
    f = fit_drag(log, heavy)
    assert not f.interval[0] <= truth <= f.interval[1]
    assert f.value == pytest.approx(2 * truth, rel=0.01)


def test_noise_free_fit_is_exact_and_window_is_after_the_push():
    lat = Lattice.from_file("T")
    log = simulate_impulse(lat, mocap=MotionCapture.ideal(), motion="yaw", seconds=6.0, rest_s=1.0, pulse_s=0.3)
    f = fit_drag(log, lat, motion="yaw")
    assert f.value == pytest.approx(_truth(lat, Plant())["yaw"], rel=1e-6)
    assert f.windows[0][0] >= 1.3


def test_drag_fit_rejects_a_log_without_motion():
    lat = Lattice.from_file("parallel-2")
    t = np.arange(50) / 120.0
    from modboat_verify.identification.logs import MocapLog

    with pytest.raises(DataError, match="no impulse"):
        fit_drag(MocapLog(t, np.zeros(50), np.zeros(50), np.zeros(50)), lat, motion="surge")
    with pytest.raises(ValueError, match="confidence"):
        fit_drag(MocapLog(t, np.zeros(50), t, np.zeros(50)), lat, confidence=1.0)


# ---------------------------------------------------------------------- alpha
def test_alpha_fit_noise_free_is_exact_and_gamma_follows_the_definition():
    fit = fit_alpha(synthetic_thrust_stand(noise_n=0.0), resamples=100)
    assert fit.alpha == pytest.approx((1.0, 0.72, 0.67), abs=1e-12)
    assert fit.intercept_rad == pytest.approx(0.75, abs=1e-12)
    # gamma(2) = alpha(1)/alpha(2) = 1.389, not the paper's printed 1.49 (= alpha(1)/alpha(3)).
    assert fit.gamma[1] == pytest.approx(1 / 0.72) and fit.gamma[1] != pytest.approx(1.49, abs=0.05)
    assert gammas_from_alphas([1.0, 0.67])[1] == pytest.approx(1.4925, abs=1e-4)


def test_alpha_intervals_cover_the_truth_and_the_example_file_reads():
    hits = 0
    for s in range(12):
        fit = fit_alpha(synthetic_thrust_stand(seed=s), resamples=300, seed=s)
        hits += all(lo <= a <= hi for a, (lo, hi) in zip((1.0, 0.72, 0.67), fit.alpha_interval))
    assert hits >= 8
    table = read_thrust_csv(ROOT / "geometry" / "thrust-stand-example.csv")
    assert table.cases == (1, 2, 3)
    alphas, gammas, notes = fit_alpha(table, resamples=200).design_tables()
    assert all(0 < a <= 1 for a in alphas) and gammas[0] == 1.0


def test_alpha_design_tables_refuse_a_gain_in_the_wake():
    fit = fit_alpha(synthetic_thrust_stand(alpha=(1.0, 1.3), noise_n=0.0005), resamples=200)
    with pytest.raises(DataError, match="above 1"):
        fit.design_tables()


def test_alpha_amplitude_range_and_bad_arguments():
    t = synthetic_thrust_stand()
    assert fit_alpha(t, amplitude_range=(1.2, 2.8), resamples=100).rows < t.case.size
    with pytest.raises(ValueError, match="amplitude_range"):
        fit_alpha(t, amplitude_range=(2.0, 1.0))
    with pytest.raises(DataError, match="share one amplitude"):
        fit_alpha(t, amplitude_range=(2.7, 2.8), resamples=100)
    with pytest.raises(ValueError, match="resamples"):
        fit_alpha(t, resamples=5)


# ---------------------------------------------------------------------- CLI
def test_cli_impulse_then_drag(tmp_path, capsys):
    log = tmp_path / "push.csv"
    assert main(["identify", "impulse", "4LT", "--out", str(log), "--seconds", "6"]) == 0
    assert main(["identify", "drag", str(log), "--config", "4LT"]) == 0
    out = capsys.readouterr().out
    assert "C_L = 4.67" in out and "95 % interval" in out


def test_cli_alpha_and_errors(tmp_path, capsys):
    assert main(["identify", "alpha", str(ROOT / "geometry" / "thrust-stand-example.csv"), "--resamples", "200"]) == 0
    assert "gamma(k)" in capsys.readouterr().out
    bad = _write(tmp_path, _mocap_text(row=lambda i: f"{i},0,{'x' if i == 3 else 0},0"))
    assert main(["identify", "drag", str(bad), "--config", "L"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:5: column y_m" in err


def test_certify_alpha_from_conflicts_with_alpha(capsys):
    path = str(ROOT / "geometry" / "thrust-stand-example.csv")
    assert main(["certify", "--alpha-from", path, "--alpha", "1.0", "0.7"]) == 2
    assert "--alpha-from replaces" in capsys.readouterr().err


@pytest.mark.slow
def test_certify_alpha_from_chains_into_a_certificate(capsys):
    path = str(ROOT / "geometry" / "thrust-stand-example.csv")
    assert main(["certify", "--alpha-from", path, "--config", "parallel-2", "--quiet", "--json"]) == 0
    import json

    cert = json.loads(capsys.readouterr().out)
    assert json.dumps(cert).count("1.44") >= 1


# ---------------------------------------------------------------------- properties
from hypothesis import given, settings, strategies as st  # noqa: E402

_finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=25)
@given(st.lists(st.tuples(_finite, _finite, _finite), min_size=10, max_size=40), st.permutations(range(5)),
       st.floats(1e-4, 10.0))
def test_mocap_csv_round_trips_any_finite_values_in_any_column_order(tmp_path_factory, rows, order, dt):
    t = dt * np.arange(len(rows))
    x, y, yaw = (np.array(c) for c in zip(*rows))
    cols = {"t_s": t, "x_m": x, "y_m": y, "yaw_rad": yaw, "quality": np.ones(len(rows))}
    names = [list(cols)[i] for i in order]
    p = tmp_path_factory.mktemp("rt") / "log.csv"
    p.write_text(",".join(names) + "\n" + "\n".join(",".join(repr(float(cols[n][i])) for n in names)
                                                     for i in range(len(rows))) + "\n", encoding="utf-8")
    log = read_mocap_csv(p)
    assert np.array_equal(log.t, t) and np.array_equal(log.x, x) and np.array_equal(log.y, y)
    assert np.allclose(np.cos(log.yaw), np.cos(yaw)) and np.allclose(np.sin(log.yaw), np.sin(yaw))


_PUSH = simulate_impulse(Lattice.from_file("parallel-3"), motion="surge", seed=5, seconds=6.0)
_PUSH_FIT = fit_drag(_PUSH, Lattice.from_file("parallel-3"))


@settings(max_examples=15)
@given(st.floats(-math.pi, math.pi), st.floats(-5.0, 5.0), st.floats(-5.0, 5.0))
def test_drag_fit_does_not_depend_on_where_the_world_frame_is(rot, dx, dy):
    # The same push seen from a rotated, shifted world frame is the same push: C_L must not move.
    from modboat_verify.identification.logs import MocapLog

    c, s = math.cos(rot), math.sin(rot)
    log = MocapLog(_PUSH.t, c * _PUSH.x - s * _PUSH.y + dx, s * _PUSH.x + c * _PUSH.y + dy, _PUSH.yaw + rot)
    f = fit_drag(log, Lattice.from_file("parallel-3"))
    assert f.value == pytest.approx(_PUSH_FIT.value, rel=1e-6)
    assert f.std == pytest.approx(_PUSH_FIT.std, rel=1e-3)


# ---------------------------------------------------------------------- correlated noise, coasts, thrust
from modboat_verify.identification.identify import ar1_noise, fit_thrust, simulate_swim, ThrustFit  # noqa: E402
from modboat_verify.identification.logs import MocapLog as _Log  # noqa: E402


def _coverage(motion, rho, draws, noise="ar", seed=0, seconds=6.0):
    """Fraction of 95 % intervals holding the simulator's true drag, AR(1) tracker noise of lag-one correlation rho.

    The noise-free coast is simulated once; each draw adds OptiTrack-sized AR(1) noise (0.5 mm, 0.005 rad).
    """
    lat = Lattice.from_file("parallel-2")
    truth = _truth(lat, Plant())[motion]
    clean = simulate_impulse(lat, motion=motion, mocap=MotionCapture.ideal(), seconds=seconds)
    rng = np.random.default_rng(seed)
    n, hits = clean.t.size, 0
    for _ in range(draws):
        log = _Log(clean.t, clean.x + 5e-4 * ar1_noise(rng, n, rho), clean.y + 5e-4 * ar1_noise(rng, n, rho),
                   clean.yaw + 5e-3 * ar1_noise(rng, n, rho))
        f = fit_drag(log, lat, motion=motion, noise=noise)
        hits += f.interval[0] <= truth <= f.interval[1]
    return hits / draws


def test_intervals_stay_honest_under_strongly_correlated_noise():
    # rho = 0.9 at 120 Hz: a white-noise interval covers about a third of the time (the planted bug), ours >= 90 %.
    assert _coverage("surge", 0.9, 40, noise="white", seed=5) < 0.6
    assert _coverage("surge", 0.9, 40, seed=5) >= 0.8


@pytest.mark.slow
@pytest.mark.parametrize("motion", ["surge", "yaw"])
@pytest.mark.parametrize("rho", [0.0, 0.5, 0.9])
def test_interval_coverage_over_ar1_noise(motion, rho):
    # 200 draws: an honest 95 % interval falls below 90 % with probability below 1e-3 (binomial)
    assert _coverage(motion, rho, 200, seed=100 + int(10 * rho), seconds=10.0) >= 0.90


def test_ar1_noise_has_the_asked_correlation_and_spread():
    e = ar1_noise(np.random.default_rng(3), 200000, 0.5)
    assert np.std(e) == pytest.approx(1.0, abs=0.01)
    assert np.corrcoef(e[1:], e[:-1])[0, 1] == pytest.approx(0.5, abs=0.01)


def test_several_logs_report_the_repeat_spread():
    lat = Lattice.from_file("parallel-2")
    logs = [simulate_impulse(lat, motion="surge", seed=s, seconds=5.0) for s in (1, 2, 3)]
    f = fit_drag(logs, lat)
    vals = [p["value"] for p in f.per_log]
    assert len(vals) == 3 and f.repeat_std == pytest.approx(np.std(vals, ddof=1))
    assert f.repeat_mean == pytest.approx(np.mean(vals)) and 0.0 <= f.heterogeneity_p <= 1.0
    assert fit_drag(logs[0], lat).per_log == [] and math.isnan(fit_drag(logs[0], lat).repeat_std)


_REST_PUSH = simulate_impulse(Lattice.from_file("4LT"), motion="surge", seed=0, seconds=1.0, rest_s=1.0)


@pytest.mark.parametrize("rows", [12, 20, 28, 80, 40, 150])
def test_a_log_of_rest_and_part_of_a_push_exits_2_with_what_it_found(tmp_path, capsys, rows):
    # Rest, then a push cut short: there is no coast; no traceback, no absurd estimate.
    end = 120 + min(30, max(2, rows // 3))  # the push starts at row 120
    sl = slice(end - rows, end)
    p = write_mocap_csv(tmp_path / f"rest{rows}.csv", _REST_PUSH.t[sl], _REST_PUSH.x[sl], _REST_PUSH.y[sl],
                        _REST_PUSH.yaw[sl])
    assert main(["identify", "drag", str(p), "--config", "4LT"]) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "C_L =" not in captured.out
    assert any(w in captured.err for w in ("no coast", "no impulse", "too short", "holds"))
    assert "np.float64" not in captured.err


def test_a_short_or_flat_coast_is_refused_and_a_second_push_ends_the_window():
    lat = Lattice.from_file("parallel-2")
    log = simulate_impulse(lat, motion="surge", seed=1, seconds=0.5)
    with pytest.raises(DataError, match="too short"):
        fit_drag(log, lat, motion="surge")
    log = simulate_impulse(lat, motion="surge", seed=1, seconds=0.9)
    with pytest.raises(DataError, match="does not decay"):
        fit_drag(log, lat, motion="surge", min_decay=0.5)
    one = simulate_impulse(lat, motion="surge", seed=2, seconds=4.0)
    # a second push 3 s into the coast: the coast ends before it, and the fit still finds the drag
    extra = np.where(one.t > 4.3, 0.035 * (one.t - 4.3), 0.0)
    two = _Log(one.t, one.x, one.y + extra, one.yaw)
    f = fit_drag(two, lat, motion="surge")
    assert f.windows[0][1] < 4.3 and f.interval[0] <= _truth(lat, Plant())["surge"] <= f.interval[1]


def test_messages_show_plain_numbers():
    from modboat_verify.errors import show_value

    assert show_value(np.float64(1.6583333333333334)) == "1.6583333333333334"
    t = np.arange(12) / 120.0
    t[5] = t[4]
    with pytest.raises(DataError) as e:
        _Log(t, np.zeros(12), np.zeros(12), np.zeros(12))
    assert "np." not in str(e.value) and "0.03333333333333333" in str(e.value)
    with pytest.raises(ValueError) as e:
        fit_drag(simulate_impulse(Lattice.from_file("parallel-2"), seconds=2.0), Lattice.from_file("parallel-2"),
                 confidence=np.float64(1.5))
    assert "np." not in str(e.value) and "1.5" in str(e.value)


def test_calibration_refuses_overlapping_rows():
    from modboat_verify.identification.calibrate import calibrate, check_split

    with pytest.raises(ValueError, match="overlap.*parallel-2"):
        calibrate(train=("parallel-2", "parallel-3"), held_out=("parallel-2", "L"))
    with pytest.raises(ValueError, match="more than once"):
        check_split(("L", "L"), ("U",))
    assert check_split(["parallel-2"], ["L"]) == (("parallel-2",), ("L",))


def _straight_swim(amplitude, k, a_dz, c_l, n_boats, rng, seconds=40.0):
    """A raft already at its steady speed, straight along +y, tracked with 0.5 mm noise (an independent model)."""
    v = math.sqrt(n_boats * k * max(amplitude - a_dz, 0.0) / c_l) * (1.0 + 0.01 * rng.standard_normal())
    t = np.arange(0.0, seconds, 1.0 / 120.0)
    return _Log(t, 5e-4 * rng.standard_normal(t.size), v * t + 5e-4 * rng.standard_normal(t.size),
                np.zeros(t.size), amplitude=amplitude)


def test_thrust_fit_recovers_slope_and_dead_zone_of_straight_swims():
    lat = Lattice.from_file("parallel-3")
    rng = np.random.default_rng(4)
    amps = (0.5, 1.0, 1.3, 1.6, 1.9, 2.2, 2.5)  # the first is inside the dead zone: no thrust, it must not bend the line
    logs = [_straight_swim(a, 0.015, 0.8, 7.0, 3, rng) for a in amps]
    f = fit_thrust(logs, lat, c_l=7.0)
    assert f.slope_interval[0] <= 0.015 <= f.slope_interval[1] and f.deadzone_interval[0] <= 0.8 <= f.deadzone_interval[1]
    assert f.wake_sum == 3.0 and f.speeds[0] == pytest.approx(0.0, abs=1e-3)
    # planted bug: a C_L twice the truth doubles the slope, far outside the interval; the dead zone does not move
    g = fit_thrust(logs, lat, c_l=14.0)
    assert not g.slope_interval[0] <= 0.015 <= g.slope_interval[1]
    assert g.deadzone == pytest.approx(f.deadzone)
    d = f.design()
    assert d.thrust_slope == pytest.approx(f.slope) and d.amplitude_deadzone == pytest.approx(f.deadzone)
    assert not d.thrust_slope_is_estimate
    assert ThrustFit.from_dict(f.to_dict()).slope == f.slope


def test_thrust_fit_refuses_what_it_cannot_fit():
    lat = Lattice.from_file("parallel-3")
    rng = np.random.default_rng(5)
    logs = [_straight_swim(a, 0.015, 0.8, 7.0, 3, rng) for a in (1.5, 2.0)]
    with pytest.raises(DataError, match="at least 3"):
        fit_thrust(logs, lat)
    no_amp = _Log(logs[0].t, logs[0].x, logs[0].y, logs[0].yaw)
    with pytest.raises(DataError, match="amplitude"):
        fit_thrust([no_amp] * 3, lat)
    t = logs[0].t  # still speeding up: the halves of the steady part differ
    rising = _Log(t, 0 * t, 0.002 * t ** 2, 0 * t, amplitude=2.0)
    with pytest.raises(DataError, match="not steady"):
        fit_thrust([rising, *logs, logs[0]], lat)
    turning = _Log(t, 0 * t, 0.05 * t, 0.05 * t, amplitude=2.0)
    with pytest.raises(DataError, match="not straight"):
        fit_thrust([turning, *logs, logs[0]], lat)


def test_cli_thrust_and_thrust_from(tmp_path, capsys):
    lat = Lattice.from_file("parallel-3")
    rng = np.random.default_rng(6)
    paths = []
    for i, a in enumerate((1.2, 1.6, 2.0, 2.4)):
        g = _straight_swim(a, 0.015, 0.8, 7.0, 3, rng, seconds=20.0)
        paths.append(str(write_mocap_csv(tmp_path / f"s{i}.csv", g.t, g.x, g.y, g.yaw, amplitude=a)))
    out = tmp_path / "fit.json"
    assert main(["identify", "thrust", *paths, "--config", "parallel-3", "--c-l", "7.0", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "k    = 0.01" in text and "A_dz = 0." in text and "95 % interval" in text and "np." not in text
    assert main(["sim", "parallel-2", "--protocol", "velocity-step", "--seconds", "3", "--thrust-from", str(out),
                 "--json"]) == 0
    import json

    info = json.loads(capsys.readouterr().out)["info"]
    assert info["thrust_slope_n_per_rad"] == pytest.approx(json.loads(out.read_text())["slope"])
    assert info["thrust_slope_is_estimate"] is False
    bad = tmp_path / "bad.json"
    bad.write_text('{"kind": "thrust-fit", "slope": 1}')
    assert main(["certify", "--thrust-from", str(bad), "--quiet"]) == 2
    assert "lacks" in capsys.readouterr().err


@pytest.mark.slow
def test_thrust_fit_recovers_a_known_map_from_simulated_swims():
    # The closed-loop simulator (fixed command through the guard, the plant's thrust map and stroke modulation,
    # per-cycle thrust noise, tracker noise) with a slope and dead zone that are not the design's defaults.
    d = TailDesign.modboat().replace(thrust={"slope_n_per_rad": 0.03}, waveform={"amplitude_deadzone_rad": 0.9})
    lat = Lattice.from_file("parallel-3", design=d)
    plant = Plant(thrust_scale=0.6, thrust_noise=0.02, thrust_oscillation=1.0)
    logs = [simulate_swim(lat, a, design=d, plant=plant, seconds=50.0, seed=10 + i)
            for i, a in enumerate((1.2, 1.5, 1.8, 2.1, 2.4))]
    f = fit_thrust(logs, lat, design=d)
    assert f.slope_interval[0] <= 0.03 * 0.6 <= f.slope_interval[1]
    assert f.deadzone_interval[0] <= 0.9 <= f.deadzone_interval[1]


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(10, 400), st.floats(0.0, 0.95), st.sampled_from(["surge", "yaw", "auto"]))
def test_any_log_gives_a_sound_fit_or_a_data_error(seed, rows, rho, motion):
    # Attack: random walks, rest, parts of pushes, correlated noise. Either an estimate with a finite positive
    # interval around it, or DataError; never another exception, never a degenerate interval.
    rng = np.random.default_rng(seed)
    kind = seed % 3
    if kind == 0:  # a random walk: no coast in it
        t = np.arange(rows) / 120.0
        log = _Log(t, np.cumsum(rng.normal(0, 1e-3, rows)), np.cumsum(rng.normal(0, 1e-3, rows)),
                   np.cumsum(rng.normal(0, 1e-2, rows)))
    else:  # a simulated impulse cut anywhere
        full = simulate_impulse(Lattice.from_file("parallel-2"), motion="surge" if kind == 1 else "yaw",
                                seed=seed % 1000, seconds=3.0, noise_rho=rho)
        a = int(rng.integers(0, max(1, len(full) - rows)))
        sl = slice(a, a + rows)
        if full.t[sl].size < 10:
            return
        log = _Log(full.t[sl], full.x[sl], full.y[sl], full.yaw[sl])
    try:
        f = fit_drag(log, Lattice.from_file("parallel-2"), motion=motion)
    except DataError as exc:
        assert "np." not in str(exc)
        return
    lo, hi = f.interval
    assert 0 < lo < f.value < hi and math.isfinite(hi) and f.std > 0


@given(st.one_of(st.floats(allow_nan=True), st.integers(-2**70, 2**70)),
       st.sampled_from([np.float64, np.float32, np.float16, np.int64, np.int8, np.uint16]))
def test_show_value_shows_numpy_numbers_plainly(v, kind):
    from modboat_verify.errors import show_value

    try:
        with np.errstate(over="ignore", invalid="ignore"):
            x = kind(v)
    except (OverflowError, ValueError):
        return
    text = show_value(x)
    assert "np." not in text and "float64" not in text and len(text) <= 80
