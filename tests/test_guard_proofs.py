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


# ---------------------------------------------------------------------- phase-locked motors (the paper's design)
@pytest.fixture(scope="module")
def phase_locked_session(tmp_path_factory):
    """A session under the design's declared phase-locked motors: centreline changes and amplitude steps."""
    path = tmp_path_factory.mktemp("audit-pl") / "session.jsonl"
    lat = Lattice.from_file("L")
    g = Guard(lat, audit_log=str(path), proofs=True)  # the declared model: phase-locked, 10 ms skews
    assert g.transition == "phase-locked"
    rng = np.random.default_rng(5)
    verdicts = []
    for k in range(8):
        cmd = {"period_s": 1.5, "boats": [{"id": i, "phi0": float(rng.choice([0.0, math.pi])),
                                           "amplitude": float(rng.uniform(0.0, 2.5 if k % 2 else 1.0))}
                                          for i in lat.ids]}
        verdicts.append(g.check(cmd).verdict)
    g.close()
    assert "pass" in verdicts
    return path


def test_a_phase_locked_session_verifies(phase_locked_session, capsys):
    """Guard(proofs=True) is no longer refused under phase-locked motors, and audit --check rebuilds its bands."""
    res = check_audit(phase_locked_session)
    assert res.verified, res.problems
    assert res.proven >= 1 and res.leaves > 0
    assert main(["audit", str(phase_locked_session), "--check"]) == 0
    assert "VERIFIED" in capsys.readouterr().out


def test_equal_speed_leaves_relabelled_phase_locked_do_not_cover_the_bands(tmp_path):
    """Catches: an audit checker that checks a phase-locked session on the equal-speed (skew-free) regions."""
    path = tmp_path / "es.jsonl"
    lat = Lattice.from_file("L")
    g = Guard(lat, audit_log=str(path), proofs=True, transition="equal-speed")
    rng = np.random.default_rng(5)
    for _ in range(4):
        g.check({"period_s": 1.5, "boats": [{"id": i, "phi0": float(rng.choice([0.0, math.pi])),
                                             "amplitude": float(rng.uniform(0.0, 2.5))} for i in lat.ids]})
    g.close()
    assert check_audit(path).verified
    recs = _records(path)
    for r in recs:
        if r.get("type") == "open":
            r["transition"] = "phase-locked"
    bad = tmp_path / "relabelled.jsonl"
    _write(bad, recs)
    res = check_audit(bad)
    assert not res.verified and any("not covered" in p for p in res.problems), res.problems


def test_a_raised_clock_offset_in_the_logged_design_is_not_covered(phase_locked_session, tmp_path):
    """The logged design's skews widen the bands the checker rebuilds: leaves for 10 ms do not cover 40 ms."""
    from modboat_verify.independent.check_design import sections_hash

    recs = _records(phase_locked_session)
    for r in recs:
        if r.get("type") == "open":
            r["proofs"]["design"]["motors"]["clock_offset_s"] = 0.04
            r["proofs"]["design"]["motors"]["start_skew_s"] = 0.04
            r["design_hash"] = sections_hash(r["proofs"]["design"])
    bad = tmp_path / "wide.jsonl"
    _write(bad, recs)
    res = check_audit(bad)
    assert not res.verified and any("not covered" in p for p in res.problems), res.problems


def test_the_audits_phase_locked_regions_hold_every_skewed_motion():
    """The checker's per-command regions against motions simulated from the model's definition (shapely judges).

    Cycle: boat b's waveform on a clock up to delta off; jump: each motor at the slew rate from its own start
    (up to sigma apart), one boat possibly still on its old cycle (back towards its centreline by up to
    A_max (1 - cos(w_max delta))).
    """
    import shapely

    from modboat_verify import TailDesign
    from modboat_verify.independent.check_audit import _motions
    from modboat_verify.independent.check_proof import read_design

    td = TailDesign.modboat()
    d = read_design(td.to_sections())
    rate, sigma, delta, t_min = d.skews
    w_max = 2 * math.pi / t_min
    rng = np.random.default_rng(9)
    for _ in range(60):
        phi0 = {1: float(rng.choice([0.0, math.pi])), 2: float(rng.choice([0.0, math.pi]))}
        amp = {1: float(rng.uniform(0, 2.5)), 2: float(rng.uniform(0, 2.5))}
        old0 = {i: float(rng.choice([0.0, math.pi])) for i in (1, 2)}
        old_a = {i: float(rng.uniform(0, 2.5)) for i in (1, 2)}
        prev = {i: old0[i] + old_a[i] * math.cos(old0[i]) for i in (1, 2)}
        got = {m: shapely.union_all([x.buffer(1e-9) for x in g])
               for _, _, _, _, m, g in _motions(d, [("vertical", 1, 2)], "phase-locked", set(), phi0, amp, prev)}
        for _ in range(40):
            th, off = rng.uniform(0, 2 * math.pi), rng.uniform(-delta, delta)
            w = rng.uniform(2 * math.pi / 3.0, w_max)
            p = (phi0[1] + math.cos(phi0[1]) * amp[1] * math.cos(th),
                 phi0[2] + math.cos(phi0[2]) * amp[2] * math.cos(th - w * off))
            assert got["cycle"].covers(shapely.Point(p)), p
        start = np.array([prev[1], prev[2]])
        end = np.array([phi0[1] + amp[1] * math.cos(phi0[1]), phi0[2] + amp[2] * math.cos(phi0[2])])
        t_b = float(rng.uniform(-sigma, sigma))
        dd = end - start
        ts = np.linspace(min(0.0, t_b), max(0.0, t_b) + float(np.abs(dd).max()) / rate, 60)
        u = np.clip(rate * ts, 0, abs(dd[0]))
        v = np.clip(rate * (ts - t_b), 0, abs(dd[1]))
        pts = list(np.c_[start[0] + np.sign(dd[0]) * u, start[1] + np.sign(dd[1]) * v])
        lag = 1 - math.cos(w_max * delta)
        for axis, i in ((0, 1), (1, 2)):  # a boat still on its old cycle, running back towards its centreline
            tail = start.copy()
            tail[axis] -= math.cos(old0[i]) * old_a[i] * lag
            pts.append(tail)
        for x, y in pts:
            assert got["jump"].covers(shapely.Point(x, y)), (start, end, t_b, (x, y))
