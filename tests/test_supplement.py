"""The experiments the paper reports without tables, the significance tests, tank-like variation, calibration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modboat_verify.model.controller import amplitudes_for_forces, inverse_thrust
from modboat_verify.model.design import TailDesign
from modboat_verify.model.lattice import Lattice, config_names
from modboat_verify.identification.calibrate import CALIBRATED, calibrated_plant, evaluate_rows
from modboat_verify.sim.experiments import PAPER_TABLES, run_protocol
from modboat_verify.sim.plant import Plant
from modboat_verify.sim.significance import PAPER_MARKS, format_significance, significance
from modboat_verify.sim.supplement import format_supplement, no_wake_experiment
from modboat_verify.sim.variation import TankVariation

D = TailDesign.modboat()


def test_no_wake_rule_drops_the_compensation_and_nothing_else():
    lat = Lattice.from_file("L")
    f = np.full(lat.n, 0.004)
    _, a_none = amplitudes_for_forces(lat, D, f, wake_rule="none")
    _, a_paper = amplitudes_for_forces(lat, D, f, wake_rule="amplitude")
    expect = np.minimum(inverse_thrust(np.abs(f), D), D.amplitude_max)
    assert np.array_equal(a_none, expect)
    ks = np.asarray(lat.k)
    assert np.all(a_paper[ks > 1] > a_none[ks > 1]) and np.array_equal(a_paper[ks == 1], a_none[ks == 1])
    with pytest.raises(ValueError, match="wake_rule"):
        amplitudes_for_forces(lat, D, f, wake_rule="off")


def test_the_six_boat_raft_is_a_named_configuration():
    six = Lattice.from_file("six")
    assert "six" in config_names() and six.n == 6 and (six.width_x, six.width_y) == (3, 2)
    r = run_protocol("six", "yaw-step", math.pi / 2, seconds=9.0)
    assert r.metrics["contacts"] == 0


def test_variation_is_seeded_bounded_and_reaches_the_run():
    v = TankVariation()
    a, b, c = v.draw(Plant.tank(), 1), v.draw(Plant.tank(), 1), v.draw(Plant.tank(), 2)
    assert a == b and a != c
    for s in range(50):
        pl, off = v.draw(Plant.tank(), s)
        assert 0.85 <= pl.thrust_scale <= 1.15 and 0.9 <= pl.drag_scale <= 1.1
        assert 0.025 <= pl.switch_force_n <= 0.075 and pl.name == "tank"
    off = (0.0, 0.0, 0.3, 0.01, -0.02, 0.05)
    r = run_protocol("parallel-2", "velocity-step", 0.04, seconds=3.0, initial_offset=off, keep_result=True)
    assert r.result.state[0, 2:] == pytest.approx(off[2:])
    with pytest.raises(ValueError, match="initial_offset"):
        run_protocol("parallel-2", "velocity-step", 0.04, seconds=3.0, initial_offset=(0.0, math.nan))


def _fake_runs(np_shift, rng, n=12, configs=None):
    """Runs whose configuration medians are set: NP rise times shifted by np_shift s; RMS equal in both groups."""
    par = ("parallel-2", "parallel-3", "parallel-4", "parallel-5")
    nonpar = ("square", "T", "P", "U", "L")
    runs = []
    for ci, cfg in enumerate(configs or par + nonpar):
        shift = np_shift if cfg in nonpar else 0.0
        base = 4.0 + 0.1 * (ci % 3)  # configurations differ a little among themselves
        for proto, step in (("yaw-step", math.pi / 2), ("yaw-step", math.pi), ("velocity-step", 0.04),
                            ("velocity-step", 0.06), ("velocity-and-yaw", 0.04)):
            for i in range(n):
                m = {"rise_s": base + shift + 0.3 * rng.standard_normal(), "v_rms_cm_s": 0.5 + 0.01 * (i % 5),
                     "yaw_rms_rad": 0.2 + 0.01 * (i % 4)}
                runs.append({"config": cfg, "protocol": proto, "step": step, "metrics": m})
    return runs


def test_significance_compares_configurations_and_names_direction_and_size():
    rng = np.random.default_rng(0)
    faster = significance(_fake_runs(-1.5, rng), PAPER_TABLES)  # NP rises 1.5 s faster in every rise column
    by = {(r["table"], r["column"]): r for r in faster}
    pi2 = by[("yaw_rise", "pi/2 step")]
    assert pi2["n_par"] == 4 and pi2["n_np"] == 5  # configurations, not runs, are the units
    assert pi2["outcome"] in ("direction and size", "direction only") and pi2["ratio_interval"][1] < 1
    assert by[("vel_rise", "6 cm/s step")]["outcome"] == "opposite"  # the paper says NP is slower there
    assert by[("rms", "v RMS vel only")]["outcome"] is None  # an unmarked cell claims nothing
    null = significance(_fake_runs(0.0, rng), PAPER_TABLES)
    assert all(r["outcome"] in ("inconclusive", None) for r in null)  # no effect: never "reproduced"
    text = "\n".join(format_significance(null))
    assert "inconclusive (interval contains 1; not agreement)" in text and "0 direction" not in text
    assert sum(m[5] for m in PAPER_MARKS) == 4


def test_significance_does_not_follow_the_number_of_repeats():
    # Pseudo-replication would shrink p and the interval as the repeats grow; configuration medians do not.
    one = significance(_fake_runs(-0.5, np.random.default_rng(1), n=1), PAPER_TABLES)
    many = [dict(r) for r in _fake_runs(-0.5, np.random.default_rng(1), n=1) for _ in range(6)]
    six = significance(many, PAPER_TABLES)
    for a, b in zip(one, six):
        assert (a["p"] == b["p"] or (math.isnan(a["p"]) and math.isnan(b["p"])))
        assert a["ratio_interval"] == b["ratio_interval"] or math.isnan(a["ratio"])


def test_significance_effect_matches_an_independent_welch_interval():
    from scipy import stats

    runs = _fake_runs(-1.0, np.random.default_rng(2), n=3)
    row = next(r for r in significance(runs, PAPER_TABLES) if r["column"] == "pi/2 step")
    med = row["medians"]
    la = np.log([med[c] for c in ("parallel-2", "parallel-3", "parallel-4", "parallel-5")])
    lb = np.log([med[c] for c in ("square", "T", "P", "U", "L")])
    ci = stats.ttest_ind(lb, la, equal_var=False).confidence_interval(0.95)
    assert row["ratio_interval"] == pytest.approx((math.exp(ci.low), math.exp(ci.high)), rel=1e-9)
    # the permutation p by brute force over the 126 labellings, independently
    import itertools

    both = np.concatenate([la, lb])
    obs = abs(lb.mean() - la.mean())
    ps = [abs(both[list(c)].mean() - np.delete(both, list(c)).mean()) >= obs - 1e-12
          for c in itertools.combinations(range(9), 5)]
    assert row["p"] == pytest.approx(np.mean(ps))


def test_a_reduced_run_says_no_mark_could_be_tested():
    rows = significance(_fake_runs(-1.0, np.random.default_rng(3), configs=("parallel-2", "L")), PAPER_TABLES)
    assert all(r["outcome"] == "not tested" for r in rows if r["paper_marked"])
    text = "\n".join(format_significance(rows))
    assert "reproduces 0" not in text and "none of the paper's 4 marks could be tested" in text


@pytest.mark.slow
def test_no_wake_experiment_is_paired_and_printed():
    out = no_wake_experiment(repeats=1)
    assert out["with wake"]["runs"] == out["no wake"]["runs"] == 2
    assert math.isfinite(out["increase"])
    text = "\n".join(format_supplement({"no_wake": out}))
    assert "paper mean 0.21 rad" in text and "+89 %" in text


def test_plant_names_and_yaw_drag_scale():
    lat = Lattice.from_file("T")
    assert Plant.tank().name == "tank" and Plant.ideal().name == "ideal"
    assert Plant(yaw_drag_scale=3.0).drag(lat, D)[1] == pytest.approx(3.0 * Plant().drag(lat, D)[1])
    assert Plant(yaw_drag_scale=3.0).drag(lat, D)[0] == Plant().drag(lat, D)[0]
    with pytest.raises(ValueError, match="yaw_drag_scale"):
        Plant(yaw_drag_scale=0.0)
    cal = calibrated_plant()
    assert cal.name == "calibrated" and cal.thrust_scale == CALIBRATED["thrust_scale"]
    with pytest.raises(ValueError, match="lacks"):
        calibrated_plant({"thrust_scale": 1.0})


def test_calibration_rows_compare_with_the_paper_midpoints():
    rows = evaluate_rows(Plant.tank(), ("parallel-2",), vary=False)
    cell = rows["parallel-2"]["yaw rise pi/2"]
    assert cell["paper"] == pytest.approx((2.9 + 3.8) / 2)
    assert cell["log_ratio"] == pytest.approx(math.log(cell["sim"] / cell["paper"]))
    assert len(rows["parallel-2"]) == 8


@pytest.mark.slow
def test_calibrate_reports_held_out_rows_for_both_plants():
    from modboat_verify.identification.calibrate import calibrate, format_calibration

    out = calibrate(train=("parallel-2",), held_out=("L",), max_evals=5, held_out_repeats=1)
    assert set(out["held_out"]["calibrated"]) == {"L"} and math.isfinite(out["held_out"]["uncalibrated_error"])
    text = format_calibration(out)
    assert "paper | calibrated | uncalibrated" in text
