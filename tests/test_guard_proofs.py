"""Guard(..., proofs=True) and ``audit --check``: a logged session re-verified offline by the independent checker."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from modboat_verify import Guard, Lattice
from modboat_verify.cli import main
from modboat_verify.independent.check_audit import check_audit, pairs_from_ascii


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    path = tmp_path_factory.mktemp("audit") / "session.jsonl"
    lat = Lattice.from_file("L")
    g = Guard(lat, audit_log=str(path), proofs=True, transition="independent")
    rng = np.random.default_rng(3)
    verdicts = []
    for _ in range(8):
        cmd = {"period_s": 1.5, "boats": [{"id": i, "phi0": float(rng.choice([0.0, math.pi])),
                                           "amplitude": float(rng.uniform(0.0, 2.5))} for i in lat.ids]}
        verdicts.append(g.check(cmd).verdict)
    g.close()
    assert "pass" in verdicts
    return path


def _records(path):
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _write(path, recs):
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))


def _first_pass_with_leaves(recs):
    for r in recs:
        if r.get("type") == "decision" and r["verdict"] == "pass":
            for e in r["proof"]["pairs"]:
                if len(e["leaves"]) > 1:
                    return r, e
    raise AssertionError("no pass with leaves")


def test_a_logged_session_verifies(session, capsys):
    res = check_audit(session)
    assert res.verified, res.problems
    assert res.proven >= 1 and res.leaves > 0
    assert main(["audit", str(session), "--check"]) == 0
    assert "VERIFIED" in capsys.readouterr().out


def test_a_lowered_leaf_value_fails_the_audit(session, tmp_path, capsys):
    recs = _records(session)
    _, e = _first_pass_with_leaves(recs)
    e["leaves"][0][6] -= 1e-3
    bad = tmp_path / "low.jsonl"
    _write(bad, recs)
    res = check_audit(bad)
    assert not res.verified and any("outside the stated error bounds" in p for p in res.problems)
    assert main(["audit", str(bad), "--check"]) == 1


def test_a_dropped_leaf_leaves_a_gap(session, tmp_path):
    recs = _records(session)
    _, e = _first_pass_with_leaves(recs)
    del e["leaves"][0]
    bad = tmp_path / "drop.jsonl"
    _write(bad, recs)
    res = check_audit(bad)
    assert not res.verified and any("not covered" in p for p in res.problems)


def test_a_changed_command_no_longer_matches_its_leaves(session, tmp_path):
    """The regions come from the logged command: a command edited after the fact is not covered."""
    recs = _records(session)
    r, _ = _first_pass_with_leaves(recs)
    cmd = r["output"] if r["released"] == "output" else r["released"]
    # move every boat to the other centreline: the edited command's regions lie where no leaf is
    # (shrinking an amplitude would not do: a smaller region stays covered by the same leaves)
    for b in cmd["boats"]:
        b["phi0"] = 0.0 if b["phi0"] > 1.0 else math.pi
        b["amplitude"] = max(b["amplitude"], 1.0)
    bad = tmp_path / "edit.jsonl"
    _write(bad, recs)
    assert not check_audit(bad).verified


def test_a_log_without_proofs_is_an_input_error(tmp_path):
    path = tmp_path / "plain.jsonl"
    g = Guard(Lattice.from_file("L"), audit_log=str(path), transition="independent")
    g.check({"period_s": 1.5, "boats": [{"id": i, "phi0": 0.0, "amplitude": 0.0} for i in range(1, 6)]})
    g.close()
    assert main(["audit", str(path), "--check"]) == 2


def test_pairs_from_the_picture_match_the_lattice():
    """Catches: the auditor's own neighbour rule drifting from the lattice's (judged on every paper configuration)."""
    from modboat_verify.model.lattice import PAPER_CONFIGS

    for name in PAPER_CONFIGS:
        lat = Lattice.from_file(name)
        if list(lat.ids) == list(range(1, lat.n + 1)):
            assert pairs_from_ascii(lat.to_ascii()) == set(lat.pairs()), name
