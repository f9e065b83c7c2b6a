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
