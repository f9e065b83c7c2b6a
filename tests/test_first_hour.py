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
