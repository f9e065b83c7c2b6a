"""A lab's first hour: the names the docs give work, commands a newcomer mistypes are refused with the fix.

Each test replays a slip a new user made (docs/fuzz.md's register_target, a plugin counterexample's
replay command, check-proof given the proof file, angles and lengths in the wrong unit, a gamma table
without gamma(1), unknown keys) and requires the answer that tells them what to do.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from modboat_verify import cli
from modboat_verify.errors import ProofError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _run(capsys, argv):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


# ------------------------------------------------------------------ fuzz: the documented names
def test_documented_register_target_names_all_work():
    import modboat_verify
    from modboat_verify.testing import campaign, fuzz

    assert fuzz.register_target is campaign.register_target is modboat_verify.register_target
    for name in ("Target", "Violation", "Context", "Invalid"):
        assert getattr(fuzz, name) is getattr(campaign, name)
    for doc in (ROOT / "docs" / "fuzz.md", ROOT / "modboat_verify" / "commands" / "fuzz.py"):
        text = doc.read_text(encoding="utf-8")
        for dotted in {w.strip("`(),.;") for w in text.split() if w.strip("`(),.;").endswith(".register_target")}:
            mod, _, attr = dotted.rpartition(".")
            __import__(mod)
            assert hasattr(sys.modules[mod], attr), f"{doc.name} names {dotted}, which does not exist"


@pytest.fixture
def limiter_plugin(monkeypatch):
    """The example's plugin module importable as from its folder; unregistered and forgotten afterwards."""
    from modboat_verify.testing import campaign

    monkeypatch.chdir(EXAMPLES / "fuzz_target")
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(EXAMPLES / "fuzz_target"))])
    yield "amplitude_limiter"
    campaign._REGISTRY.pop("limiter", None)
    sys.modules.pop("amplitude_limiter", None)


def test_a_plugin_counterexample_prints_the_replay_command_that_works(capsys, tmp_path, limiter_plugin):
    from modboat_verify.testing import campaign

    rc, out, err = _run(capsys, ["fuzz", "--plugin", limiter_plugin, "--target", "limiter", "--seconds", "0.5",
                                 "--seed", "1", "--out", str(tmp_path), "--quiet"])
    assert rc == 1, out + err
    (line,) = [ln.strip() for ln in out.splitlines() if ln.strip().startswith("replay:")]
    argv = line.split()[2:]  # drop "replay:" and "modboat-verify"
    assert argv[:3] == ["replay", "--plugin", limiter_plugin], line
    (path,) = tmp_path.glob("limiter-*.json")
    assert json.loads(path.read_text())["plugin"] == limiter_plugin
    # a fresh process has not imported the plugin: without --plugin, replay says which module to import
    campaign._REGISTRY.pop("limiter")
    sys.modules.pop(limiter_plugin)
    with pytest.raises(SystemExit) as e:
        raise SystemExit(cli.main(["replay", str(path)]))
    assert e.value.code == 2
    msg = capsys.readouterr().err
    assert "not registered" in msg and f"--plugin {limiter_plugin} {path}" in msg
    # the printed command, as printed, reproduces it
    assert cli.main(argv) == 1
    assert "reproduced" in capsys.readouterr().out


def test_builtin_counterexamples_need_no_plugin():
    from modboat_verify.testing.campaign import target_module

    for name in ("allocation", "kernel", "guard", "controller", "closed-loop", "no-such-target"):
        assert target_module(name) is None


# ------------------------------------------------------------------ check-proof given the proof file
def test_check_proof_given_the_npz_names_the_certificate(tmp_path, capsys):
    from modboat_verify.independent.check_proof import check_proof

    npz = ROOT / "proofs" / "certificates" / "modboat.proof.npz"
    with pytest.raises(ProofError, match=r"proof file .*modboat\.json"):
        check_proof(npz)
    # renamed, it is still recognised by its content (a zip), not only by its name
    other = tmp_path / "proof.json"
    other.write_bytes(npz.read_bytes()[:4096])
    with pytest.raises(ProofError, match="proof file"):
        check_proof(other)
    with pytest.raises(SystemExit) as e:
        raise SystemExit(cli.main(["check-proof", str(npz)]))
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "modboat.json" in err and "decode" not in err


# ------------------------------------------------------------------ unit slips refused with the fix
def _exit_2(capsys, argv) -> str:
    with pytest.raises(SystemExit) as e:
        raise SystemExit(cli.main(argv))
    assert e.value.code == 2, argv
    return capsys.readouterr().err


def test_degrees_without_deg_are_refused_with_the_fix(capsys):
    err = _exit_2(capsys, ["clearance", "--phi", "0", "180"])
    assert "beyond 2 pi" in err and "--phi 0 180 --deg" in err
    # the fix works and gives the clearance of (0, pi) rad
    from modboat_verify import TailDesign, signed_clearance
    import math

    assert cli.main(["clearance", "--phi", "0", "180", "--deg", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["clearance_m"] == signed_clearance(TailDesign.modboat(), "vertical", 0.0, math.pi)


@pytest.mark.parametrize("phi", ["6.2831", "-6.2831", "3.1415926", "0"])
def test_angles_within_two_pi_in_rad_are_accepted(capsys, phi):
    assert cli.main(["clearance", "--phi", phi, "0"]) == 0
    capsys.readouterr()


def test_just_beyond_two_pi_is_refused(capsys):
    import math

    err = _exit_2(capsys, ["clearance", "--phi", repr(math.nextafter(2 * math.pi, 7.0)), "0"])
    assert "--deg" in err


def test_a_sweep_in_mm_is_refused_before_any_work(capsys, tmp_path):
    err = _exit_2(capsys, ["sweep", "--vary", "r_p=10:25:3", "--out", str(tmp_path / "s"), "--quiet"])
    assert "beyond a metre" in err and "r_p=0.01:0.025:3" in err
    assert not (tmp_path / "s").exists()
    err = _exit_2(capsys, ["sweep", "--vary", "theta_w=20:60:3", "--out", str(tmp_path / "s"), "--quiet"])
    assert "beyond 2 pi" in err and "degrees" in err


def test_a_sweep_of_inadmissible_designs_says_why_and_exits_2(capsys, tmp_path):
    err = _exit_2(capsys, ["sweep", "--vary", "r_p=0.019:0.025:3", "--out", str(tmp_path), "--quiet"])
    assert "invalid design 3" in err and "opposite the tip" in err and "Admissible: r_p <" in err
    assert not list(tmp_path.glob("profile.*"))


@pytest.mark.parametrize("cmd", ["certify", "sweep"])
def test_a_gamma_table_without_gamma_1_is_refused_with_the_fix(capsys, tmp_path, cmd):
    argv = [cmd, "--gamma", "1.49", "1.07"] + (["--vary", "r_p=0.01:0.012:2", "--out", str(tmp_path)] if cmd == "sweep" else [])
    err = _exit_2(capsys, argv)
    assert "gamma(1)" in err and "--gamma 1 1.49 1.07" in err


def test_a_design_file_with_slips_names_the_fix(tmp_path):
    from modboat_verify import TailDesign
    from modboat_verify.errors import DesignError

    cases = {
        "[tail]\nr_p = 15\n": "did you mean r_p = 0.015",
        "[tail]\nr_t = 76.2\n": "beyond 1 m",
        "[tail]\nprofile = 'piecewise-linear'\nknots = [[-3.1, 0.07], [0, 90.0], [3.1, 0.07]]\n": "knots[1].r=90.0 m",
        "[tail]\ntheta_w = 35\n": "35 deg is 0.610865 rad",
        "[wake]\ngamma = [1.49, 1.07]\n": "gamma = [1.0, 1.49, 1.07]",
        "[tail]\nrp = 0.015\n": "known: ['profile', 'r_p', 'r_t', 'theta_w']",
        "[waveform]\nperiod = 1.5\n": "known: ['amplitude_deadzone_rad'",
        "[tails]\nr_p = 0.015\n": "known: ['boat'",
    }
    for i, (text, fix) in enumerate(cases.items()):
        f = tmp_path / f"d{i}.toml"
        f.write_text(text)
        with pytest.raises(DesignError) as e:
            TailDesign.from_toml(f)
        assert fix in str(e.value), (text, str(e.value))
    # a metre exactly, and the paper's values, are still designs
    f = tmp_path / "ok.toml"
    f.write_text("[tail]\nr_t = 0.0762\nr_p = 0.015\ntheta_w = 0.62\n")
    assert TailDesign.from_toml(f).r_p == 0.015


def test_margin_in_the_wrong_unit_is_refused(capsys):
    err = _exit_2(capsys, ["certify", "--margin-mm", "2000"])
    assert "--margin-mm 2" in err
    err = _exit_2(capsys, ["fuzz", "--margin", "2", "--seconds", "0.1"])  # the old spelling, in m
    assert "--margin-mm 2" in err


def test_an_unknown_option_lists_the_valid_ones(capsys):
    err = _exit_2(capsys, ["certify", "--gama", "1", "1.49"])
    assert "unrecognized arguments" in err and "did you mean --gamma" in err and "--margin-mm" in err
    err = _exit_2(capsys, ["fuzz", "--sed", "3"])
    assert "did you mean --seed" in err and "--target" in err


# ------------------------------------------------------------------ hints read as sentences with units
def test_hint_sentences_carry_units_and_no_bare_none():
    from modboat_verify import TailDesign
    from modboat_verify.design_tools.hints import _hint_row
    from modboat_verify.proof.gamma import gamma_max_text

    d = TailDesign.modboat()
    none_found = _hint_row(d, {"obligation": "X", "parameter": "r_p", "value": 0.015, "holds": False,
                               "scan": [(0.01, False)] * 6, "found": False, "undecided": []})
    msg = none_found["message"]
    assert "0 .. 0.0187358 m" in msg and "0.015 m as designed" in msg and "still fails" in msg
    found = _hint_row(d, {"obligation": "V", "parameter": "gamma(2)", "value": 3.2, "holds": False, "scan": [],
                          "found": True, "same": 3.2, "other": 2.7, "tol": 1e-3})
    assert "V would hold for gamma(2) <= 2.7" in found["message"]
    found = _hint_row(d, {"obligation": "H", "parameter": "theta_w", "value": 0.8, "holds": False, "scan": [],
                          "found": True, "same": 0.8, "other": 0.7, "tol": 1e-3})
    assert "holds at 0.7 rad and fails at 0.8 rad" in found["message"] and "0.8 rad as designed" in found["message"]
    for m in (msg, found["message"]):
        assert "none" not in m.lower().split()
    assert gamma_max_text(None, [64.0, None]) == "no contact at any ratio up to 64"
    assert gamma_max_text(None, [None, 1.0]) == "touching already at ratio 1"


@pytest.mark.slow
def test_a_repair_that_leaves_another_claim_failing_says_so():
    """V fails by gamma(2) = 2.0 (above this tail's gamma_max, 1.70) and H by a fat tail: the gamma(2) hint repairs V, and the same hint says that H
    still fails at that value (checked there, and confirmed here by certify's own H)."""
    from modboat_verify import TailDesign
    from modboat_verify.design_tools.hints import design_hints
    from modboat_verify.proof.obligations import obligation_h, obligation_v

    d = TailDesign.from_dict({"tail": {"r_p": 0.021, "theta_w": 0.8}, "wake": {"gamma": [1.0, 2.0, 1.07]}})
    res = {"V": obligation_v(d, tol=1e-5), "H": obligation_h(d, tol=1e-5)}
    assert not res["V"].holds and not res["H"].holds
    hints = design_hints(d, res, parameters=["gamma(2)"])
    (h,) = [h for h in hints if h["parameter"] == "gamma(2)" and h["obligation"] == "V"]
    assert h["others_at_value"] == {"H": "fails"}
    assert "H still fails, so this change alone is not enough" in h["message"]
    at = d.replace(wake={"gamma": [1.0, h["holds_at"], 1.07]})
    assert obligation_v(at, tol=1e-5).holds and not obligation_h(at, tol=1e-5).holds
