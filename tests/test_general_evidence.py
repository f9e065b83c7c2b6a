"""Evidence of the general waveform under the paper design's declared phase-locked motors: (w t, clock offset)
leaves with their values and bounds, stop plan proofs and trajectory records, re-proven by the independent
checker (which rebuilds the curves, the offset band and the trajectory boxes itself); every tamper fails."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from modboat_verify import Guard, Lattice
from modboat_verify.independent.check_audit import check_audit

PAIR = Lattice.from_ascii("##")  # one horizontal pair: the boats 1 (left) and 2 (right)
#: safe at every admissible clock offset with 0.63 mm to spare (the leaves split in w t and in the offset)
NEAR = ((0.6777, 1.636, -2.8379), (0.46, 1.1164, 0.2215))
#: safe in step (0.41 mm, shapely 0.51 mm) but in contact at a clock offset of less than 10 ms (shapely: 0)
OFFSET_CONTACT = ((-1.1543, 1.5994, -2.1484), (-0.9692, 0.925, 2.6781))


def _cmd(wa, wb, period=1.5):
    return {"period_s": period, "boats": [{"id": 1, "phi0": wa[0], "amplitude": wa[1], "phase": wa[2]},
                                          {"id": 2, "phi0": wb[0], "amplitude": wb[1], "phase": wb[2]}]}


def _trajectory():
    t = np.linspace(0.0, 0.5, 11)
    ang = np.stack([0.4 * np.sin(2 * math.pi * t), -0.3 * np.sin(2 * math.pi * t)], axis=1)
    return t, ang, 0.4 * 2 * math.pi * 1.05


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """A phase-locked (the design's declared model) general session with proofs: two passes, a trajectory,
    a rejection, a stop."""
    log = tmp_path_factory.mktemp("general-evidence") / "audit.jsonl"
    g = Guard(PAIR, waveform="general", proofs=True, audit_log=str(log), cell_rad=None)
    assert g.transition == "phase-locked"
    assert g.check(_cmd((0.1, 0.5, 0.2), (0.0, 0.5, 0.0))).verdict == "pass"
    d = g.check(_cmd(*NEAR))
    assert d.verdict == "pass", d.reasons
    g.safe_stop("towards rest")  # the stop plan's first step
    assert g.check_trajectory(*_trajectory()).safe
    assert g.check({"period_s": 1.5}).verdict == "rejected"
    g.safe_stop("end")
    g.close()
    return log


def _records(log):
    return [json.loads(x) for x in log.read_text().splitlines()]


def _write(path, recs):
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    return path


def _near_record(recs):
    return next(r for r in recs if r.get("type") == "decision" and r.get("verdict") == "pass"
                and r["output"]["boats"][0]["phi0"] == NEAR[0][0])


def test_the_phase_locked_session_is_verified_and_its_leaves_span_the_offset(session):
    recs = _records(session)
    rec = _near_record(recs)
    e = 2 * math.pi / 1.5 * 0.010  # the design's declared clock offset at the command's period
    pr = rec["proof"]
    assert pr["format"] == "modboat-verify.general-proof/2" and pr["offset_rad"] == pytest.approx(e)
    rows = np.array(pr["pairs"][0]["leaves"])
    assert rows.shape[1] == 6 and len(rows) > 32  # split beyond the seeds
    assert rows[:, 2].min() == pytest.approx(-e) and rows[:, 3].max() == pytest.approx(e)
    assert np.any(rows[:, 3] - rows[:, 2] < 2 * e * 0.99)  # split along the offset too
    assert len(rec["stop_plan_proof"]) == len(rec["stop_plan"])
    traj = next(r for r in recs if r.get("type") == "trajectory")
    assert traj["status"] == "safe" and traj["clock_offset_s"] == 0.010 and traj["proof"]["pairs"]
    r = check_audit(session)
    assert r.verified, r.problems
    assert r.trajectories == 1 and r.leaves > len(rows)


def _edit_leaf(rec, fn):
    rows = rec["proof"]["pairs"][0]["leaves"]
    j = int(np.argmin([x[5] for x in rows]))  # the leaf with the least bound (nearest the contact)
    fn(rows, j)


TAMPERS = {
    "move a box": lambda rec: _edit_leaf(rec, lambda rows, j: rows[j].__setitem__(slice(0, 2), [
        rows[j][0] + 0.5 * (rows[j][1] - rows[j][0]), rows[j][1] + 0.5 * (rows[j][1] - rows[j][0])])),
    "raise a bound": lambda rec: _edit_leaf(rec, lambda rows, j: rows[j].__setitem__(5, rows[j][5] + 5e-3)),
    "raise a value": lambda rec: _edit_leaf(rec, lambda rows, j: rows[j].__setitem__(4, rows[j][4] + 1e-4)),
    "drop a leaf": lambda rec: _edit_leaf(rec, lambda rows, j: rows.pop(j)),
    "narrow the offsets": lambda rec: [row.__setitem__(slice(2, 4), [0.5 * row[2], 0.5 * row[3]])
                                       for row in rec["proof"]["pairs"][0]["leaves"]],
    "edit the logged offset": lambda rec: rec["proof"].__setitem__("offset_rad", 0.5 * rec["proof"]["offset_rad"]),
    "edit the command": lambda rec: rec["output"]["boats"][1].__setitem__("amplitude", NEAR[1][1] + 0.01),
    "drop the stop plan's proof": lambda rec: rec.pop("stop_plan_proof"),
    "first-format leaves": lambda rec: rec["proof"].update(
        format="modboat-verify.general-proof/1", pairs=[{"pair": 0, "leaves": [[0.0, 2 * math.pi]]}]),
}


@pytest.mark.parametrize("what", sorted(TAMPERS))
def test_every_tamper_of_a_general_proof_fails(session, tmp_path, what):
    recs = _records(session)
    TAMPERS[what](_near_record(recs))
    r = check_audit(_write(tmp_path / "t.jsonl", recs))
    assert not r.verified, what
    assert any("cycle 2" in p for p in r.problems), r.problems


def test_an_edited_clock_offset_in_the_design_fails_its_hash(session, tmp_path):
    recs = _records(session)
    recs[0]["proofs"]["design"]["motors"]["clock_offset_s"] = 0.001
    r = check_audit(_write(tmp_path / "t.jsonl", recs))
    assert not r.verified and any("hash" in p for p in r.problems), r.problems


def _traj_edit(what):
    def edit(rec):
        rows = rec["proof"]["pairs"][0]["leaves"]
        if what == "drop a trajectory leaf":
            rows.pop(3)
        elif what == "raise a trajectory bound":
            rows[0][3] += 0.05
        elif what == "move a trajectory piece":
            rows[2][1] += 0.5 * (rows[2][2] - rows[2][1])
        elif what == "samples into contact":  # the tails turned towards each other (shapely: they overlap)
            rec["angles"][-1] = [1.5, -1.5]
            rec["rate_bound_rad_per_s"] = 100.0
        elif what == "a slower rate bound":
            rec["rate_bound_rad_per_s"] = 0.5
        else:
            del rec["proof"]
    return edit


@pytest.mark.parametrize("what", ["drop a trajectory leaf", "raise a trajectory bound", "move a trajectory piece",
                                  "samples into contact", "a slower rate bound", "no proof"])
def test_every_tamper_of_a_trajectory_proof_fails(session, tmp_path, what):
    recs = _records(session)
    _traj_edit(what)(next(r for r in recs if r.get("type") == "trajectory"))
    r = check_audit(_write(tmp_path / "t.jsonl", recs))
    assert not r.verified and any("trajectory" in p for p in r.problems), r.problems
    if what == "samples into contact":
        from _dense_ref import reference_distances

        assert reference_distances("horizontal", np.array([1.5]), np.array([-1.5]))[0] == 0.0


@pytest.fixture(scope="module")
def offset_contact_log(tmp_path_factory):
    """The command that touches only at a clock offset, passed by a synchronized guard (its log verifies)."""
    from _dense_ref import reference_curve

    wa, wb = OFFSET_CONTACT
    e = 2 * math.pi / 1.0 * 0.010
    assert reference_curve("horizontal", wa, wb, n=720)[0] > 4e-4  # clear in step
    assert reference_curve("horizontal", wa, wb, n=720, offsets=(-e,))[0] == 0.0  # boat 2's clock 10 ms early
    log = tmp_path_factory.mktemp("offset-contact") / "sync.jsonl"
    g = Guard(PAIR, waveform="general", proofs=True, transition="synchronized", audit_log=str(log), cell_rad=None)
    assert g.check(_cmd(wa, wb, period=1.0)).verdict == "pass"
    g.close()
    assert check_audit(log).verified
    return log


@pytest.mark.parametrize("with_leaves", [True, False])
def test_a_contact_only_a_clock_offset_makes_fails_and_a_checker_without_the_offset_misses_it(
        offset_contact_log, tmp_path, monkeypatch, with_leaves):
    """The synchronized session's log relabelled phase-locked (the design's declared model) fails: its leaves
    span no clock offset, and without leaves the checker's own search finds the contact at an offset.  Catches
    a checker that skips the offset dimension (planted below: it then passes every cycle)."""
    from modboat_verify.independent import check_general

    recs = _records(offset_contact_log)
    recs[0]["transition"] = "phase-locked"
    rec = next(r for r in recs if r.get("type") == "decision")
    if with_leaves:  # a consistent forger states the model's offset; the leaves still span none of it
        for entry in [rec["proof"], *rec["stop_plan_proof"]]:
            entry["offset_rad"] = 2 * math.pi / 1.0 * 0.010
    else:  # a stop's record carries no leaves: the checker's own search must find the contact
        rec["verdict"] = "stopped"
        del rec["proof"], rec["stop_plan_proof"]
    path = _write(tmp_path / "relabelled.jsonl", recs)
    r = check_audit(path)
    assert not r.verified
    cycle = [p for p in r.problems if "horizontal pair (1, 2), cycle" in p]
    assert cycle, r.problems
    assert ("uncovered" in cycle[0]) if with_leaves else ("contact" in cycle[0] and "clock offset" in cycle[0])
    monkeypatch.setattr(check_general, "offset_rad", lambda delta, period: 0.0)  # the planted bug
    monkeypatch.setattr(check_general, "general_band", lambda d: (0.0, 0.0))
    assert not [p for p in check_audit(path).problems if ", cycle" in p]


def test_a_trajectory_is_checked_under_the_clock_offset():
    """Tails turned towards each other until they clear by about 1.3 mm: proven under synchronized motors,
    not under the declared phase-locked ones, whose 10 ms clock offset lets boat 2 be 0.1 rad farther along
    at the rate bound, where the tails overlap (shapely judges both)."""
    from _dense_ref import reference_distances

    t = np.array([0.0, 0.077])
    ang = np.array([[0.0, 0.0], [0.77, -0.77]])
    rate = 10.0 * 1.001
    assert reference_distances("horizontal", np.array([0.77]), np.array([-0.77]))[0] > 1e-3
    assert reference_distances("horizontal", np.array([0.77]), np.array([-0.77 - rate * 0.010]))[0] == 0.0
    sync = Guard(PAIR, waveform="general", transition="synchronized", cell_rad=None)
    locked = Guard(PAIR, waveform="general", cell_rad=None)
    assert sync.check_trajectory(t, ang, rate).status == "safe"
    r = locked.check_trajectory(t, ang, rate)
    assert r.status != "safe" and any("between samples 0 and 1" in x for x in r.reasons), r.reasons


def test_a_general_proof_entry_matches_its_schema(session):
    """The documented shape of a general decision's proof and of a trajectory record (docs/general.md)."""
    jsonschema = pytest.importorskip("jsonschema")
    num = {"type": "number"}
    leaves = {"type": "array", "items": {"type": "array", "items": num, "minItems": 6, "maxItems": 6}}
    proof = {"type": "object", "required": ["format", "offset_rad", "kernel_error_m", "pairs"],
             "properties": {"format": {"const": "modboat-verify.general-proof/2"}, "offset_rad": num,
                            "kernel_error_m": num,
                            "pairs": {"type": "array", "items": {"type": "object", "required": ["pair", "leaves"],
                                                                 "properties": {"pair": {"type": "integer"},
                                                                                "leaves": leaves}}}}}
    decision = {"type": "object", "required": ["proof", "stop_plan", "stop_plan_proof"],
                "properties": {"proof": proof, "stop_plan_proof": {"type": "array", "items": proof}}}
    tleaves = {"type": "array", "items": {"type": "array", "items": num, "minItems": 4, "maxItems": 4}}
    trajectory = {"type": "object", "required": ["status", "times", "angles", "rate_bound_rad_per_s",
                                                 "clock_offset_s", "proof"],
                  "properties": {"proof": {"type": "object", "required": ["format", "pairs"], "properties": {
                      "format": {"const": "modboat-verify.trajectory-proof/1"},
                      "pairs": {"type": "array", "items": {"type": "object", "properties": {"leaves": tleaves}}}}}}}
    recs = _records(session)
    v = jsonschema.Draft202012Validator(decision)
    passes = [r for r in recs if r.get("verdict") == "pass"]
    assert passes and all(v.is_valid(r) for r in passes), [e.message for r in passes for e in v.iter_errors(r)][:3]
    bad = copy.deepcopy(passes[0])
    bad["proof"]["pairs"][0]["leaves"][0] = bad["proof"]["pairs"][0]["leaves"][0][:2]
    assert not v.is_valid(bad)
    tv = jsonschema.Draft202012Validator(trajectory)
    assert all(tv.is_valid(r) for r in recs if r.get("type") == "trajectory")


@pytest.mark.slow
def test_guard_serve_general_with_proofs_and_audit_check_in_real_processes(tmp_path):
    """``guard serve --waveform general --proofs`` under the design's phase-locked motors, real loopback sockets;
    ``audit --check`` verifies its log (exit 0) and fails it after a leaf is dropped (exit 1)."""
    import signal
    import subprocess
    import sys
    import threading
    import time

    from _udp import controller_socket, fake_boats, wait_for

    log = tmp_path / "a.jsonl"
    with fake_boats(PAIR.ids) as boats, controller_socket() as ctl:
        bt = tmp_path / "boats.toml"
        bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{b.address[1]}"\n' for i, b in boats.items()))
        cfg = tmp_path / "pair.txt"
        cfg.write_text("##\n")
        p = subprocess.Popen([sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg),
                              "--boats", str(bt), "--listen", "127.0.0.1:0", "--audit-log", str(log),
                              "--waveform", "general", "--proofs"], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                             text=True)
        port, lines, end = None, [], time.monotonic() + 180
        while time.monotonic() < end and port is None:
            line = p.stderr.readline()
            if not line:
                break
            lines.append(line)
            if "listening on" in line:
                port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
        assert port, "".join(lines)
        threading.Thread(target=lambda: [lines.append(x) for x in p.stderr], daemon=True).start()
        ctl.sendto(json.dumps(_cmd(*NEAR)).encode(), ("127.0.0.1", port))
        assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()), timeout=30), "".join(lines)
        assert boats[2].got[0][1]["phase"] == NEAR[1][2]
        p.send_signal(signal.SIGTERM)
        assert p.wait(60) == 0, "".join(lines)
    recs = _records(log)
    opened = next(r for r in recs if r.get("type") == "open")
    assert opened["transition"] == "phase-locked" and _near_record(recs)["proof"]["offset_rad"] > 0
    ok = subprocess.run([sys.executable, "-m", "modboat_verify", "audit", "--check", str(log)], capture_output=True,
                        text=True, timeout=300)
    assert ok.returncode == 0 and "VERIFIED" in ok.stdout, ok.stdout + ok.stderr
    TAMPERS["drop a leaf"](_near_record(recs))
    bad = subprocess.run([sys.executable, "-m", "modboat_verify", "audit", "--check",
                          str(_write(tmp_path / "t.jsonl", recs))], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 1 and "FAILED" in bad.stdout, bad.stdout + bad.stderr


from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

_angle = st.floats(-1.6, 1.6, allow_nan=False)
_amp = st.floats(0.0, 2.0, allow_nan=False)
_phase = st.floats(-math.pi, math.pi, allow_nan=False)
_wave = st.tuples(_angle, _amp, _phase)


def _cover_is_sound(wa, wb, period):
    """Whenever the guard's cover of a pair's cycle over every clock offset closes, the dense shapely reference
    finds no contact at sampled offsets, and the independent checker re-proves the cover from its leaves."""
    from _dense_ref import reference_curve

    from modboat_verify import TailDesign
    from modboat_verify.independent.check_angles import read_design
    from modboat_verify.independent.check_general import prove_curve
    from modboat_verify.independent.check_outline import own_outline
    from modboat_verify.independent.check_proof import CHECKER_N
    from modboat_verify.runtime.general_evidence import cover_curve, offset_rad

    design = TailDesign.modboat()
    e = offset_rad(0.010, period)
    closed, rows = cover_curve(design, (design.pitch, 0.0), wa, wb, e, 0.0, max_evaluations=20_000)
    if not closed:
        return
    assert reference_curve("horizontal", wa, wb, n=120, offsets=(-e, 0.0, e))[0] > 0.0, (wa, wb, period)
    d = read_design(design.to_sections())
    outline = _OUTLINE.setdefault("o", own_outline(d.knots, n=CHECKER_N))
    status, fig = prove_curve(d, outline, "horizontal", wa, wb, 0.0, e=e, leaves=rows.tolist())
    assert status == "proven", (status, fig)


_OUTLINE: dict = {}


def test_a_closed_cover_is_clear_by_the_reference_and_re_proven():
    _cover_is_sound(NEAR[0], NEAR[1], 1.5)  # closes only after splits in w t and in the offset


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_wave, _wave, st.sampled_from([1.0, 1.5, 3.0]))
def test_a_closed_cover_is_clear_by_the_reference_and_re_proven_many(wa, wb, period):
    _cover_is_sound(wa, wb, period)
