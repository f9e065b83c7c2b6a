"""Experiment metrics on synthetic signals with known answers, the paper's tables as typed, protocol runs, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from modboat_verify.cli import main
from modboat_verify.sim.experiments import (
    PAPER_TABLES,
    format_tables,
    protocol_setpoints,
    run_experiments,
    run_protocol,
)
from modboat_verify.sim.metrics import iqr, rise_time, rms_after, settle_time


@given(tau=st.floats(0.2, 20.0), gain=st.floats(-5.0, 5.0).filter(lambda g: abs(g) > 1e-3))
def test_rise_time_of_a_first_order_step_is_tau_ln7(tau, gain):
    # Catches: wrong fractions, crossing levels not relative to the start, falling steps mishandled.
    t = np.linspace(0.0, 12 * tau, 20001)
    y = 1.0 + gain * (1.0 - np.exp(-t / tau))
    assert rise_time(t, y, 1.0, 1.0 + gain) == pytest.approx(tau * math.log(7.0), rel=1e-3)
    assert settle_time(t, y, 1.0, 1.0 + gain) == pytest.approx(tau * math.log(10.0), rel=1e-3)


def test_rise_time_interpolates_and_reports_nan_when_never_reached():
    t = np.array([0.0, 1.0, 2.0])
    assert rise_time(t, np.array([0.0, 0.5, 1.0]), 0.0, 1.0) == pytest.approx(1.2)  # 0.3 at 0.6 s, 0.9 at 1.8 s
    assert math.isnan(rise_time(t, np.array([0.0, 0.5, 0.8]), 0.0, 1.0))
    with pytest.raises(ValueError, match="differ"):
        rise_time(t, t, 1.0, 1.0)
    with pytest.raises(ValueError, match="lo"):
        rise_time(t, t, 0.0, 1.0, lo=0.9, hi=0.3)


def test_rise_time_ignores_samples_before_the_step():
    t = np.arange(0.0, 20.0, 0.01)
    y = np.where(t < 10.0, np.sin(t), 1.0 - np.exp(-(t - 10.0)))  # wild before the step at 10 s
    assert rise_time(t, y, 0.0, 1.0, t_from=10.0) == pytest.approx(math.log(7.0), rel=1e-2)


@given(a=st.floats(0.01, 10.0), f=st.floats(0.1, 5.0))
def test_rms_after_of_a_sine_is_amplitude_over_root_two(a, f):
    # Catches: mean instead of RMS, the window not applied (the huge value before t_from).
    # The window holds a whole number of periods, so the exact RMS is a / sqrt(2).
    t = np.linspace(0.0, 50.0, 200001)
    err = np.where(t < 10.0, 1e3, a * np.sin(2 * math.pi * f * t))
    t_to = 10.0 + math.floor(40.0 * f) / f
    assert rms_after(t, err, 10.0, t_to) == pytest.approx(a / math.sqrt(2.0), rel=1e-2)


def test_rms_after_edge_cases_and_iqr():
    t = np.arange(5.0)
    assert math.isnan(rms_after(t, t, 10.0)) and math.isnan(rms_after(t, t, math.nan))
    assert rms_after(t, np.array([1.0, 1.0, 2.0, 2.0, 100.0]), 2.0, 4.0) == 2.0
    assert iqr([1.0, 2.0, 3.0, 4.0, 5.0, math.nan]) == (2.0, 4.0)
    assert all(math.isnan(v) for v in iqr([]))


def test_paper_tables_as_typed_from_the_paper():
    # Spot checks against the paper's text (Tables resultsRMS, resultsYawRise, resultsVelRise).
    assert PAPER_TABLES["rms"]["rows"]["2"][0] == (0.12, 1.29)
    assert PAPER_TABLES["rms"]["rows"]["U"][3] == (0.035, 0.085)
    assert PAPER_TABLES["yaw_rise"]["rows"]["5"][1] == (7.3, 7.7)
    assert PAPER_TABLES["yaw_rise"]["rows"]["NP"][2] == (2.9, 4.4)
    assert PAPER_TABLES["vel_rise"]["rows"]["Square"][1] == (9.3, 12.1)
    assert PAPER_TABLES["vel_rise"]["rows"]["2"][0] == (3.8, 12.6)
    for tab in PAPER_TABLES.values():
        assert len(tab["rows"]) == 11
        for row in tab["rows"].values():
            assert len(row) == len(tab["columns"]) and all(lo <= hi for lo, hi in row)


def test_protocol_setpoints():
    f = protocol_setpoints("velocity-and-yaw", 0.06)
    assert (f(0.0).v_d, f(0.0).theta_des, f(44.9).theta_des) == (0.06, 0.0, 0.0)
    assert f(45.0).theta_des == math.pi and f(80.0).v_d == 0.06
    assert protocol_setpoints("yaw-step", 1.0)(3.0).v_d is None
    assert protocol_setpoints("velocity-step", 0.04)(3.0).theta_des is None
    with pytest.raises(ValueError, match="protocol"):
        protocol_setpoints("spin", 1.0)
    with pytest.raises(ValueError, match="step"):
        protocol_setpoints("yaw-step", 0.0)


def test_velocity_step_run_reaches_the_set_point():
    r = run_protocol("parallel-3", "velocity-step", 0.06, seconds=30.0, seed=2, keep_result=True)
    m = r.metrics
    assert 0.5 < m["rise_s"] < 15.0 and m["settled_s"] > m["rise_s"]
    assert 0.0 < m["v_rms_cm_s"] < 3.0 and m["contacts"] == 0 and m["ended_by"] == "time"
    assert abs(np.mean(r.result.surge[-1800:]) - 0.06) < 0.01


def test_yaw_step_of_pi_counts_a_turn_either_way():
    r = run_protocol("parallel-4", "yaw-step", math.pi, seconds=30.0, seed=1)
    assert math.isfinite(r.metrics["rise_s"]) and r.metrics["yaw_rms_rad"] < math.pi


@pytest.mark.slow
def test_run_experiments_tables_have_the_paper_layout():
    out = run_experiments(repeats=1, configs=("parallel-2", "L"), variants=False)
    rows = out["tables"]["rms"]["rows"]
    assert set(rows) == {"2", "Par.", "NP", "L"}
    assert rows["L"]["paper"] == PAPER_TABLES["rms"]["rows"]["L"]
    assert len(out["runs"]) == 2 * 6
    text = format_tables(out)
    assert "[0.260, 0.400]" in text  # the paper's L cell (v RMS, velocity only), printed with 3 decimals
    assert "Velocity rise time" in text and "Loop findings" in text
    with pytest.raises(ValueError, match="repeats"):
        run_experiments(repeats=0)
    with pytest.raises(ValueError, match="config"):
        run_experiments(configs=("Z",))


def test_cli_sim_writes_trajectory_plots_and_metrics(tmp_path, capsys):
    rc = main(["sim", "parallel-2", "--protocol", "yaw-step", "--step", "pi/2", "--seconds", "8", "--out",
               str(tmp_path), "--json"])
    assert rc == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["step"] == pytest.approx(math.pi / 2) and rep["metrics"]["contacts"] == 0
    for name in ("trajectory.csv", "response.png", "track.png", "metrics.json"):
        assert (tmp_path / name).stat().st_size > 0
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,x_m,y_m,theta_rad") and "phi_2_rad" in header
    rc = main(["sim", "parallel-2", "--protocol", "velocity-step", "--seconds", "3", "--format", "npz", "--out",
               str(tmp_path)])
    assert rc == 0 and (tmp_path / "trajectory.npz").exists()


def test_cli_bad_input_exits_2(capsys):
    assert main(["sim", "parallel-2", "--protocol", "yaw-step", "--step", "lots"]) == 2
    assert "--step" in capsys.readouterr().err
    assert main(["sim", "nowhere", "--protocol", "yaw-step"]) == 2


def test_cli_experiments_prints_side_by_side_tables(capsys):
    rc = main(["experiments", "--repeats", "1", "--configs", "parallel-2", "--no-variants"])
    out = capsys.readouterr().out
    assert rc == 0 and "sim" in out and "paper" in out and "[3.8, 12.6]" in out
    # one configuration: no mark can be tested, and the run must say so rather than "reproduces 0 of 4"
    assert "reproduces 0" not in out and "none of the paper's 4 marks could be tested" in out
