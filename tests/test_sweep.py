"""Design-space sweeps: parameters, the per-point verdict, executors (bit for bit), resume, boundaries, the CLI."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from modboat_verify.errors import DesignError
from modboat_verify.kernel.reference import reference_clearance
from modboat_verify.model.design import TailDesign
from modboat_verify.proof.executor import ProcessExecutor, SerialExecutor, check_scheduler, make_executor
from modboat_verify.design_tools.parameters import admissible_range, apply_parameters, check_parameter, parameter_value
from modboat_verify.design_tools.sweep import evaluate_point, parse_axis, run_sweep

PAPER = TailDesign.modboat()
# a small sweep with a safe point, an unsafe one and inadmissible ones; H only keeps it quick
SMALL = dict(axes=["r_p=0.012:0.024:2", "theta_w=0.6:0.9:2"], obligations="H")


def _points_json(res) -> str:
    return json.dumps(res.to_dict()["points"], sort_keys=True)


# ---------------------------------------------------------------------- parameters
def test_parameter_names_and_units():
    assert check_parameter("r_p").unit == "m"
    assert check_parameter("theta_w").unit == "rad"
    assert check_parameter("knots[2].r") == "knot[2].r"
    assert check_parameter("alpha(3)").index == 3
    for bad in ("rp", "gamma(0)", "gamma(x)", "knot[-1].r", "", "r_p; rm -rf", 3.0):
        with pytest.raises(DesignError):
            check_parameter(bad)


def test_apply_sets_each_kind_of_parameter():
    d, m = apply_parameters(PAPER, 0.0, {"r_p": 0.012, "theta_w": 0.7, "A_max": 2.0, "gamma(2)": 1.6,
                                         "alpha(4)": 0.6, "margin_mm": 1.5})
    assert (d.r_p, d.theta_w, d.amplitude_max, d.gamma, d.alpha) == (0.012, 0.7, 2.0, (1.0, 1.6, 1.07),
                                                                      (1.0, 0.72, 0.67, 0.6))
    assert m == 0.0015
    pl = TailDesign.piecewise_linear([(-math.pi, 0.06), (0.0, 0.09), (math.pi, 0.06)])
    d2, _ = apply_parameters(pl, 0.0, {"knot[1].r": 0.085})
    assert d2.knots[1] == (0.0, 0.085)
    with pytest.raises(DesignError, match="piecewise-linear"):
        apply_parameters(PAPER, 0.0, {"knot[1].r": 0.085})
    with pytest.raises(DesignError, match="tent"):
        apply_parameters(pl, 0.0, {"r_p": 0.01})


def test_refusal_states_the_admissible_range():
    with pytest.raises(DesignError, match=r"r_p < 0\.0187"):
        apply_parameters(PAPER, 0.0, {"r_p": 0.019})
    with pytest.raises(DesignError, match="Admissible"):
        PAPER.replace(tail={"r_p": 0.019})


@given(frac=st.floats(0.001, 0.999), r_t=st.floats(0.03, 0.12), tw=st.floats(0.2, 3.0))
def test_admissible_range_of_r_p_matches_the_outline(frac, r_t, tw):
    """Inside the stated range the design is accepted and its radius opposite the tip (the tent formula,
    evaluated here independently) is positive; just past the upper end it is refused."""
    d = PAPER.replace(tail={"r_t": r_t, "theta_w": tw, "r_p": 0.0})
    lo, hi, _ = admissible_range(d, "r_p")
    rp = lo + frac * (min(hi, 0.1) - lo)
    d2, _ = apply_parameters(d, 0.0, {"r_p": rp})
    assert r_t + rp * (1.0 - math.pi / tw) > 0
    if math.isfinite(hi):
        with pytest.raises(DesignError):
            apply_parameters(d, 0.0, {"r_p": hi * (1 + 1e-9) + 1e-15})


def test_parameter_value_reads_back():
    assert parameter_value(PAPER, 0.002, "margin_mm") == 2.0
    assert parameter_value(PAPER, 0.0, "gamma(4)") == 1.07  # hold-last beyond the table


@pytest.mark.parametrize("text", ["r_p", "r_p=1:2", "r_p=a:2:3", "r_p=2:1:3", "r_p=0:1:0", "r_p=0:1:1001",
                                  "r_p=nan:1:3", "r_p=0:inf:3", "r_p=0:1:" + "9" * 5000, "zz=0:1:2"])
def test_parse_axis_refuses(text):
    with pytest.raises(DesignError):
        parse_axis(text)


def test_scheduler_values():
    assert check_scheduler(None) is None
    for bad in ("", "local:", "local:0", "local:x", "a b", 7):
        with pytest.raises(ValueError):
            check_scheduler(bad)


# ---------------------------------------------------------------------- one point
def _task(values, obligations=("H",), margin=0.0):
    return {"design": PAPER.to_sections(), "name": "modboat", "margin_m": margin, "values": values,
            "obligations": list(obligations), "tol_m": 1e-5, "transition": "synchronized"}


def test_unsafe_point_has_a_witness_the_reference_confirms():
    p = evaluate_point(_task({"r_p": 0.015, "theta_w": 0.9}))
    assert p["verdict"] == "unsafe" and p["failed"] == ["H"]
    w = p["obligations"]["H"]["witness"]
    assert reference_clearance(PAPER.replace(tail={"theta_w": 0.9}), w["pair"], w["phi_a_rad"], w["phi_b_rad"]) <= 1e-4


def test_safe_point_matches_a_dense_reference_sample():
    """The paper's design: the certified lower bound never exceeds a shapely sample over H's regions."""
    from modboat_verify.proof.regions import horizontal_regions

    p = evaluate_point(_task({"r_p": 0.015}))
    lb = p["obligations"]["H"]["lower_bound_m"]
    import numpy as np

    worst = math.inf
    for reg in horizontal_regions(PAPER)[:4]:
        v = np.asarray(reg["vertices"])
        for s in np.linspace(0, 1, 9):
            for t in np.linspace(0, 1, 9):
                a = v[0] + s * (v[1] - v[0]) + t * s * (v[2] - v[1])
                worst = min(worst, reference_clearance(PAPER, "horizontal", float(a[0]), float(a[1])))
    assert p["verdict"] == "safe" and lb <= worst + 1e-4


def test_invalid_point_says_why():
    p = evaluate_point(_task({"r_p": 0.03}))
    assert p["verdict"] == "invalid" and "r_p <" in p["reason"] and p["least_margin_m"] is None


def test_margin_is_a_sweep_parameter():
    lo = evaluate_point(_task({"margin_mm": 1.0}))
    hi = evaluate_point(_task({"margin_mm": 6.0}))
    assert lo["verdict"] == "safe" and hi["verdict"] == "unsafe"


# ---------------------------------------------------------------------- executors, resume
@pytest.fixture(scope="module")
def serial_result(tmp_path_factory):
    return run_sweep(PAPER, out=tmp_path_factory.mktemp("serial"), executor=SerialExecutor(), **SMALL)


def test_small_sweep_verdicts(serial_result):
    assert [p["verdict"] for p in serial_result.points] == ["safe", "unsafe", "invalid", "unsafe"]


@pytest.mark.slow
def test_process_pool_gives_the_same_bits(serial_result, tmp_path):
    with ProcessExecutor(2) as ex:
        res = run_sweep(PAPER, out=tmp_path, executor=ex, **SMALL)
    assert _points_json(res) == _points_json(serial_result)
    assert res.executor == "processes:2"


@pytest.mark.slow
def test_local_dask_cluster_gives_the_same_bits(serial_result, tmp_path):
    pytest.importorskip("distributed", reason="Dask distributed is not installed (pip install -e '.[cluster]')")
    with make_executor("local:2") as ex:
        res = run_sweep(PAPER, out=tmp_path, executor=ex, **SMALL)
    assert ex.name == "dask:local:2"
    assert _points_json(res) == _points_json(serial_result)


def test_resume_after_a_torn_write(serial_result, tmp_path):
    run_sweep(PAPER, out=tmp_path, **SMALL)
    lines = (tmp_path / "points.jsonl").read_text().splitlines(keepends=True)
    # keep two finished points and half of a third, as a kill -9 mid-write would
    (tmp_path / "points.jsonl").write_text("".join(lines[:2]) + lines[2][: len(lines[2]) // 2])
    res = run_sweep(PAPER, out=tmp_path, **SMALL)
    assert res.reused == 2
    assert _points_json(res) == _points_json(serial_result)


def test_a_different_sweep_in_the_same_directory_is_refused(tmp_path):
    run_sweep(PAPER, axes=["r_p=0.012:0.014:2"], obligations="D", out=tmp_path)
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(PAPER, axes=["r_p=0.012:0.015:2"], obligations="D", out=tmp_path)
    run_sweep(PAPER, axes=["r_p=0.012:0.015:2"], obligations="D", out=tmp_path, fresh=True)


# ---------------------------------------------------------------------- boundary
@pytest.mark.slow
def test_one_d_boundary_brackets_the_change_of_verdict():
    """theta_w at the paper's r_p: the bracket is within the tolerance, safe on one side, not on the other,
    and both ends are re-checked here from scratch."""
    res = run_sweep(PAPER, axes=["theta_w=0.6:0.9:3"], obligations="H", boundary_tol=1e-3)
    (b,) = res.boundaries
    assert b["direction"] == "max" and b["width"] <= 1e-3
    assert evaluate_point(_task({"theta_w": b["safe_value"]}))["verdict"] == "safe"
    assert evaluate_point(_task({"theta_w": b["unsafe_value"]}))["verdict"] != "safe"
    assert "largest safe theta_w" in res.summary()


# ---------------------------------------------------------------------- CLI
def test_cli_two_d_map(tmp_path, capsys):
    from modboat_verify.cli import main

    rc = main(["sweep", "--vary", "r_p=0.012:0.016:2", "--vary", "theta_w=0.6:0.62:2", "--obligations", "D",
               "--out", str(tmp_path), "--workers", "1", "--format", "png,svg", "--quiet"])
    assert rc == 0
    assert (tmp_path / "map.png").stat().st_size > 1000 and (tmp_path / "map.svg").exists()
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["points"]) == 4 and all("D" in p["obligations"] for p in data["points"])
    assert "safe 4" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["--vary", "r_p=0:1"], ["--vary", "r_p=0.01:0.02:2", "--format", "gif"],
                                  ["--vary", "r_p=0.01:0.02:2", "--scheduler", "local:0"],
                                  ["--vary", "a=1:2:2", "--vary", "b=1:2:2", "--vary", "c=1:2:2"]])
def test_cli_bad_input_exits_2(tmp_path, argv, capsys):
    from modboat_verify.cli import main

    assert main(["sweep", *argv, "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


# ---------------------------------------------------------------------- hints
def test_hint_for_gamma_brackets_a_real_contact():
    """gamma(2) = 3.2 breaks V; the hint's failing end has a witness the shapely reference confirms, and its
    holding end is a value where V holds when checked again from scratch."""
    from modboat_verify.design_tools.hints import design_hints
    from modboat_verify.proof.obligations import obligation_v

    d = PAPER.replace(wake={"gamma": [1.0, 3.2, 1.07]})
    res = obligation_v(d, tol=1e-5)
    hints = design_hints(d, {"V": res}, parameters=["gamma(2)"])
    (margin_hint,) = [h for h in hints if h["parameter"] == "margin"]
    assert margin_hint["largest_margin_m"] is None and "no margin" in margin_hint["message"]
    (h,) = [h for h in hints if h["parameter"] == "gamma(2)"]
    assert h["direction"] == "<=" and h["holds_at"] < h["fails_at"] <= h["holds_at"] + h["tolerance"] * 1.0001
    assert "V would hold for gamma(2) <=" in h["message"]
    assert obligation_v(d.replace(wake={"gamma": [1.0, h["holds_at"], 1.07]}), tol=1e-5).holds
    bad = obligation_v(d.replace(wake={"gamma": [1.0, h["fails_at"], 1.07]}), tol=1e-5)
    w = bad.witness
    assert not bad.holds and reference_clearance(d, "vertical", w["phi_a_rad"], w["phi_b_rad"]) <= 1e-4


def test_no_hints_for_a_comfortable_design():
    from modboat_verify.design_tools.hints import design_hints
    from modboat_verify.proof.obligations import obligation_d

    assert design_hints(PAPER, {"D": obligation_d(PAPER)}) == []


# ---------------------------------------------------------------------- polyomino chunks
def test_polyomino_chunks_same_bits_with_memo_and_on_processes():
    """The memo of pair motions and the executor never change a result: chunks of 5-ominoes, checked
    with a fresh process each, against this process with its memo warm."""
    from modboat_verify.model.lattice import fixed_polyominoes
    from modboat_verify.proof.configurations import POLYOMINO_SWEEP, _MEMOS, sweep_polyomino_chunk

    cells = [[list(map(int, c)) for c in p] for p in fixed_polyominoes(5)]
    tasks = [{"design": PAPER.to_sections(), "name": "modboat", "margin_m": 0.0,
              "settings": POLYOMINO_SWEEP.to_dict(), "transition": "synchronized", "cells": cells[i:i + 20]}
             for i in range(0, len(cells), 20)]
    _MEMOS.clear()
    cold = [json.dumps(sweep_polyomino_chunk(t), sort_keys=True) for t in tasks]
    warm = [json.dumps(sweep_polyomino_chunk(t), sort_keys=True) for t in tasks]
    with ProcessExecutor(2) as ex:
        pooled = [json.dumps(r, sort_keys=True) for r in ex.map(sweep_polyomino_chunk, tasks)]
    assert cold == warm == pooled
    assert sum(json.loads(c)["swept"] + json.loads(c)["one_column"] for c in cold) == 63


def test_one_line_configuration_names():
    from modboat_verify.model.lattice import Lattice

    lat = Lattice.from_cells([(0, 0), (0, 1), (0, 2), (1, 0)])
    assert lat.label == "#./#./##" and "\n" not in lat.label


# ---------------------------------------------------------------------- wording of findings
def test_b_finding_wording_follows_the_sign():
    from modboat_verify.proof.gamma import obligation_b

    ok = next(f for f in obligation_b(precision=1e-2).findings if "paper's construction" in f.message)
    assert "conservative" in ok.message and ok.data["clearance_at_paper_gamma_m"] > 0
    tight = obligation_b(margin=0.006, precision=1e-2)  # 1.9 leaves about 4.7 mm: inside a 6 mm margin
    f = next(f for f in tight.findings if "paper's construction" in f.message)
    assert "conservative" not in f.message and "not safe for this design" in f.message


def test_r_failure_shows_the_failing_case():
    from modboat_verify.proof.obligations import obligation_r

    d = PAPER.replace(wake={"gamma": [1.0, 3.2, 1.07]})
    r = obligation_r(d, tol=1e-4)
    (f,) = r.findings
    assert not r.holds and "see the witness" not in f.message and "rad" in f.message
    assert r.min_clearance_m <= 0.0
    w = r.witness
    assert reference_clearance(d, w["pair"], w["phi_a_rad"], w["phi_b_rad"]) <= 1e-4


@pytest.mark.slow
def test_every_motor_model_is_swept_and_ordered():
    """X's least clearance can only shrink as the motor model allows more paths: synchronized ⊂ equal-speed ⊂ independent."""
    x = {}
    for model in ("synchronized", "equal-speed", "independent"):
        task = {**_task({"r_p": 0.015}), "obligations": ["X"], "transition": model}
        x[model] = evaluate_point(task)["obligations"]["X"]
    lows = [x[m]["lower_bound_m"] for m in ("synchronized", "equal-speed", "independent")]
    assert lows[0] >= lows[1] - 1e-9 >= lows[2] - 2e-9, lows
    assert not x["independent"]["holds"]  # a column reversal with uncoordinated motors touches
    with pytest.raises(ValueError, match="transition"):
        run_sweep(PAPER, [parse_axis("r_p=0.014:0.016:2")], transition="telepathic")


def test_pair_motion_memo_is_exact_when_every_hash_collides(monkeypatch):
    """The memo finds rows by a 64-bit hash; with a hash that sends every row to the same value it must still
    give every chunk exactly its own results (rows are compared, never trusted by their hash)."""
    import numpy as np

    from modboat_verify.model.lattice import fixed_polyominoes
    from modboat_verify.proof import configurations as conf

    cells = [[list(map(int, c)) for c in p] for p in fixed_polyominoes(4)]
    tasks = [{"design": PAPER.to_sections(), "name": "modboat", "margin_m": 0.0,
              "settings": conf.POLYOMINO_SWEEP.to_dict(), "transition": "independent", "cells": cells[i:i + 7]}
             for i in range(0, len(cells), 7)]
    conf._MEMOS.clear()
    honest = [json.dumps(conf.sweep_polyomino_chunk(t), sort_keys=True) for t in tasks]
    monkeypatch.setattr(conf, "_row_hashes", lambda rows: np.zeros(len(rows), dtype=np.uint64))
    conf._MEMOS.clear()
    colliding = [json.dumps(conf.sweep_polyomino_chunk(t), sort_keys=True) for t in tasks]
    conf._MEMOS.clear()
    assert colliding == honest


def test_a_different_budget_is_a_different_sweep(tmp_path):
    run_sweep(PAPER, axes=["r_p=0.012:0.014:2"], obligations="D", out=tmp_path)
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(PAPER, axes=["r_p=0.012:0.014:2"], obligations="D", out=tmp_path, max_evaluations=1000)
    with pytest.raises(ValueError, match="max_evaluations"):
        run_sweep(PAPER, axes=["r_p=0.012:0.014:2"], obligations="D", max_evaluations=0)


def test_undecided_points_are_counted_and_bound_no_boundary():
    """A budget too small to decide H: every point undecided, none safe, and the summary says so."""
    res = run_sweep(PAPER, axes=["r_p=0.012:0.016:3"], obligations="H", max_evaluations=10)
    assert res.counts() == {"safe": 0, "unsafe": 0, "undecided": 3, "invalid": 0}
    assert "undecided 3" in res.summary() and res.boundaries == []


# ---------------------------------------------------------------------- hints within a time budget
def test_hints_within_a_time_budget_are_checked_from_scratch():
    """gamma(2) = 3.2 breaks V. Whatever a time budget lets the search finish, each bracket it reports holds at
    one end and fails at the other when certify's own V checks them again; with no time at all nothing is
    claimed."""
    from modboat_verify.design_tools.hints import design_hints
    from modboat_verify.proof.obligations import obligation_v

    d = PAPER.replace(wake={"gamma": [1.0, 3.2, 1.07]})
    res = obligation_v(d, tol=1e-5)
    none = design_hints(d, {"V": res}, parameters=["gamma(2)", "A_max"], seconds=0)
    searched = [h for h in none if h["parameter"] in ("gamma(2)", "A_max")]
    assert len(searched) == 2 and all(h["cut_short"] and "not searched" in h["message"] for h in searched)
    assert not any("holds_at" in h for h in none)
    some = design_hints(d, {"V": res}, parameters=["gamma(2)", "A_max"], seconds=2.0)
    for h in some:
        if "holds_at" not in h:
            continue
        p = h["parameter"]
        at = {"gamma(2)": lambda v: d.replace(wake={"gamma": [1.0, v, 1.07]}),
              "A_max": lambda v: d.replace(waveform={"amplitude_max_rad": v})}[p]
        assert obligation_v(at(h["holds_at"]), tol=1e-5).holds, h["message"]
        assert not obligation_v(at(h["fails_at"]), tol=1e-5).holds, h["message"]
        assert abs(h["fails_at"] - h["holds_at"]) <= h["tolerance"] * (1 + 1e-9)


@pytest.mark.slow
def test_motor_model_hint_and_values_the_budget_does_not_decide():
    """The paper's design fails X under independent motors only: the hint names the models it holds under, as
    certify's X computed them; r_p ~ 0 (round tails touching along a curve) is neither side of a bracket."""
    from modboat_verify.design_tools.hints import design_hints
    from modboat_verify.proof.obligations import obligation_x

    x = obligation_x(PAPER, transition="independent", tol=1e-3)
    hints = design_hints(PAPER, {"X": x}, transition="independent", parameters=["r_p"])
    (motor,) = [h for h in hints if h["parameter"] == "motors"]
    assert motor["holds_with"] == [m for m in ("synchronized", "equal-speed", "phase-locked")
                                   if x.details["models"][m]["holds"]]
    assert motor["holds_with"] and "[motors] model" in motor["message"]
    (rp,) = [h for h in hints if h["parameter"] == "r_p"]
    assert "holds_at" not in rp and "not decided" in rp["message"]


@pytest.mark.slow
def test_certify_searches_hints_by_default_within_its_budget(capsys):
    from modboat_verify.cli import main

    argv = ["certify", "--config", "square", "--gamma", "1", "3.2", "1.07", "--transition", "synchronized",
            "--quiet", "--json"]
    assert main([*argv, "--hints-seconds", "0"]) == 1
    hints = json.loads(capsys.readouterr().out)["hints"]
    assert any(h["parameter"] == "margin" for h in hints)
    assert any(h.get("cut_short") and "not searched" in h["message"] for h in hints)
    assert main([*argv, "--no-hints"]) == 1
    assert json.loads(capsys.readouterr().out)["hints"] == []
    assert main([*argv, "--hints-seconds", "-1"]) == 2
    assert "--hints-seconds" in capsys.readouterr().err
