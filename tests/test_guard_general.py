"""Guard(waveform="general"): general commands decided by the curve check, jumps under the motor model,
stop plans; malformed input rejected with the field named; judged by shapely where geometry is asserted."""

from __future__ import annotations

import json
import math
import time

import numpy as np

import pytest

from modboat_verify import Guard, Lattice, TailDesign
from modboat_verify.model.general import GeneralCommand
from modboat_verify.runtime.audit import AuditLog

LAT = Lattice.from_ascii("##\n##")


def _cmd(phi0, amp, phase, period=1.5):
    return {"period_s": period, "boats": [{"id": i, "phi0": p, "amplitude": a, "phase": f}
                                          for i, p, a, f in zip(LAT.ids, phi0, amp, phase)]}


@pytest.fixture(scope="module")
def guard_factory():
    return lambda **kw: Guard(LAT, waveform="general", **kw)


def test_in_step_general_command_passes_and_carries_its_phase(guard_factory):
    g = guard_factory()
    d = g.check(_cmd([0.3, 0.3, 0.3, 0.3], [1.0] * 4, [0.4] * 4))
    assert d.verdict == "pass", d.reasons
    assert d.released["boats"][0] == {"id": 1, "phi0": 0.3, "amplitude": 1.0, "phase": 0.4}
    assert isinstance(d.released_command, GeneralCommand)


def test_side_by_side_tails_turned_towards_each_other_are_rejected(guard_factory):
    """Boats 1 and 2 side by side, tails pointing at each other (shapely: they overlap at rest)."""
    g = guard_factory()
    d = g.check(_cmd([1.4, -1.4, 0.0, 0.0], [0.2, 0.2, 0.0, 0.0], [0.0] * 4))
    assert d.verdict == "rejected"
    assert any("horizontal pair (1, 2)" in r for r in d.reasons), d.reasons
    assert all(b["amplitude"] == 0.0 for b in d.released["boats"])  # the stop plan's step


@pytest.mark.parametrize("boat, match", [({"phase": math.nan}, "boat 2: phase=nan must be finite"),
                                         ({"phi0": 4.0}, r"phi0=4.0 rad must lie in \[-pi, pi\]"),
                                         ({"amplitude": 3.0}, "exceeds the design's A_max"),
                                         ({"phase": True}, "phase=True must be a number"),
                                         ({"id": 9}, "unknown boats|missing")])
def test_malformed_general_input_is_rejected_with_the_field(guard_factory, boat, match):
    g = guard_factory()
    c = _cmd([0.0] * 4, [1.0] * 4, [0.0] * 4)
    c["boats"][1].update(boat)
    d = g.check(c)
    assert d.verdict == "rejected"
    assert any(pytest.importorskip("re").search(match, r) for r in d.reasons), d.reasons


@pytest.mark.parametrize("transition", ["independent", "synchronized"])
def test_restricted_commands_get_the_paper_guards_verdict(transition):
    """The paper's commands as general ones, from rest: the same verdict as the paper's guard (catches a
    general guard looser or stricter than the paper's on the special case)."""
    rng = np.random.default_rng(3)
    verdicts = []
    for _ in range(15):
        old = Guard(LAT, transition=transition)
        new = Guard(LAT, transition=transition, waveform="general")
        phi0 = rng.choice([0.0, math.pi], 4)
        amp = rng.uniform(0.0, 2.5, 4)
        c = {"period_s": 1.5, "boats": [{"id": i, "phi0": float(p), "amplitude": float(a)}
                                        for i, p, a in zip(LAT.ids, phi0, amp)]}
        g = _cmd(phi0.tolist(), amp.tolist(), [0.0 if p == 0.0 else math.pi for p in phi0])
        a, b = old.check(c), new.check(g)
        assert a.verdict == b.verdict, (c, a.reasons, b.reasons)
        verdicts.append(a.verdict)
    assert {"pass", "rejected"} <= set(verdicts)  # both verdicts occur: the comparison means something


def test_every_decision_is_logged_with_phases(tmp_path, guard_factory):
    log = tmp_path / "audit.jsonl"
    g = Guard(LAT, waveform="general", audit_log=str(log))
    g.check(_cmd([0.2] * 4, [0.5] * 4, [1.0] * 4))
    g.check({"period_s": 1.5})
    g.close()
    recs = [json.loads(line) for line in log.read_text().splitlines()]
    dec = [r for r in recs if r.get("type") == "decision"]
    assert [r["verdict"] for r in dec] == ["pass", "rejected"]
    assert dec[0]["waveform"] == "general" and dec[0]["output"]["boats"][0]["phase"] == 1.0
    assert dec[0]["stop_plan"][-1]["boats"][0]["amplitude"] == 0.0


def test_unknown_waveform_and_unsupported_options():
    with pytest.raises(ValueError, match="waveform='sine' is unknown"):
        Guard(LAT, waveform="sine")
    with pytest.raises(ValueError, match="uncertain="):
        Guard(LAT, waveform="general", uncertain=[_cmd([0.0] * 4, [0.0] * 4, [0.0] * 4)])


def _traj_guard():
    return Guard(LAT, waveform="general")


def test_trajectory_in_step_is_proven():
    g = _traj_guard()
    t = np.linspace(0.0, 1.5, 31)
    w = 2 * math.pi / 1.5
    ang = np.stack([np.cos(w * t + 0.2 * i) - math.cos(0.2 * i) for i in range(4)], axis=1)  # from rest
    r = g.check_trajectory(t, ang, 1.05 * w)
    assert r.status == "safe", r.reasons


def test_trajectory_into_contact_is_not_passed_and_shapely_agrees():
    """Boats 1 and 2 turn their tails towards each other; the last samples overlap (shapely)."""
    from _dense_ref import reference_distances

    g = _traj_guard()
    t = np.linspace(0.0, 1.0, 21)
    ang = np.zeros((21, 4))
    ang[:, 0] = np.linspace(0.0, 1.5, 21)
    ang[:, 1] = np.linspace(0.0, -1.5, 21)
    assert reference_distances("horizontal", ang[-1:, 0], ang[-1:, 1])[0] == 0.0
    r = g.check_trajectory(t, ang, 1.6)
    assert r.status == "unsafe" and any("horizontal pair (1, 2)" in x for x in r.reasons)


@pytest.mark.parametrize("kw, match", [
    (dict(times=[0.0, 0.0], angles=np.zeros((2, 4)), rate_bound=1.0), "must be later than"),
    (dict(times=[0.0, 0.1], angles=np.zeros((2, 3)), rate_bound=1.0), r"must be \(2, 4\)"),
    (dict(times=[0.0, 0.1], angles=[[0, 0, 0, 0], [1, 0, 0, 0]], rate_bound=1.0), "more than rate_bound"),
    (dict(times=[0.0, 0.1], angles=[[0, 0, 0, math.nan], [0, 0, 0, 0]], rate_bound=1.0), "not finite"),
    (dict(times=[0.0, 0.1], angles=np.zeros((2, 4)), rate_bound=math.inf), "rate_bound=inf"),
])
def test_trajectory_input_is_checked(kw, match):
    from modboat_verify import CommandError

    with pytest.raises(CommandError, match=match):
        _traj_guard().check_trajectory(**kw)


def test_proxy_forwards_general_commands_with_their_phase_and_stops_a_hazard(tmp_path):
    """Real loopback sockets: each boat receives its phase; a command with touching tails never reaches them."""
    from modboat_verify.runtime.proxy import GuardProxy
    from _udp import controller_socket, fake_boats, wait_for

    with fake_boats(LAT.ids) as boats, controller_socket() as ctl:
        g = Guard(LAT, audit_log=tmp_path / "audit.jsonl", transition="synchronized", waveform="general")
        px = GuardProxy(g, {i: b.address for i, b in boats.items()})
        t = px.run_in_thread()
        try:
            good = _cmd([0.2] * 4, [0.8] * 4, [0.5, 0.6, 0.5, 0.6])
            ctl.sendto(json.dumps(good).encode(), px.address)
            assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()))
            m = boats[2].got[0][1]
            assert (m["phi0"], m["amplitude"], m["phase"]) == (0.2, 0.8, 0.6)
            bad = _cmd([1.4, -1.4, 0.0, 0.0], [0.2, 0.2, 0.0, 0.0], [0.0] * 4)
            ctl.sendto(json.dumps(bad).encode(), px.address)
            assert wait_for(lambda: all(len(b.got) >= 2 for b in boats.values()))
        finally:
            px.shutdown("test over")
            t.join(5)
    assert all(m["phi0"] != 1.4 for b in boats.values() for _, m in b.got)
    assert boats[1].got[1][1]["amplitude"] == 0.0


def _proof_session(tmp_path):
    log = tmp_path / "audit.jsonl"
    g = Guard(LAT, waveform="general", proofs=True, transition="independent", audit_log=str(log))
    for p, a, f in [(0.2, 0.8, 0.3), (0.2, 1.0, 0.3), (-0.3, 1.2, 0.0)]:
        assert g.check(_cmd([p] * 4, [a] * 4, [f + 0.1 * i for i in range(4)])).verdict == "pass"
    g.check({"period_s": 1.5})  # rejected: the stop plan's step
    g.safe_stop("end")
    g.close()
    return log


def test_general_session_with_proofs_is_verified_by_the_independent_checker(tmp_path):
    from modboat_verify.independent.check_audit import check_audit

    r = check_audit(_proof_session(tmp_path))
    assert r.verified, r.problems
    assert r.decisions == 5 and r.leaves > 0


def _tamper(log, edit):
    lines = log.read_text().splitlines()
    out = []
    done = False
    for line in lines:
        rec = json.loads(line)
        if not done and rec.get("type") == "decision" and rec.get("verdict") == "pass" and rec["cycle"] == 2:
            edit(rec)
            done = True
        out.append(json.dumps(rec))
    log.write_text("\n".join(out) + "\n")


@pytest.mark.parametrize("what", ["touching command", "a leaf dropped", "no proof"])
def test_tampered_general_logs_fail_the_independent_check(tmp_path, what):
    """Catches a checker that trusts the log: a released command edited into contact (shapely: the tails
    overlap), a gap in the leaves, a pass without its proof."""
    from modboat_verify.independent.check_audit import check_audit

    log = _proof_session(tmp_path)

    def edit(rec):
        if what == "touching command":
            rec["output"]["boats"][0].update(phi0=1.4, amplitude=0.2, phase=0.0)
            rec["output"]["boats"][1].update(phi0=-1.4, amplitude=0.2, phase=0.0)
        elif what == "a leaf dropped":
            rec["proof"]["pairs"][0]["leaves"].pop(3)
        else:
            del rec["proof"]

    _tamper(log, edit)
    r = check_audit(log)
    assert not r.verified
    if what == "touching command":
        from _dense_ref import reference_distances

        assert reference_distances("horizontal", np.array([1.4 + 0.2]), np.array([-1.4 + 0.2]))[0] == 0.0
        assert any("horizontal pair (1, 2)" in p for p in r.problems), r.problems


def _no_pass_with_contact(cmd):
    from _dense_ref import reference_curve

    g = _SHARED_GUARD
    d = g.check(cmd)
    if d.verdict != "pass":
        return
    c = cmd.ordered(LAT.ids)
    for kind, a, b in g.pairs:
        if kind.startswith("diagonal"):
            continue
        wa = (c.boat(a).phi0, c.boat(a).amplitude, c.boat(a).phase)
        wb = (c.boat(b).phi0, c.boat(b).amplitude, c.boat(b).phase)
        ref_min, th = reference_curve(kind, wa, wb, n=180)
        assert ref_min > 0.0, (kind, a, b, wa, wb, ref_min, th)


_SHARED_GUARD = Guard(LAT, waveform="general")


from hypothesis import HealthCheck, given, settings  # noqa: E402

from modboat_verify.testing.strategies import general_commands  # noqa: E402


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(general_commands(LAT))
def test_the_guard_never_passes_a_general_command_in_contact(cmd):
    """Judged by shapely on the true outlines at 180 instants per cycle, for every pair."""
    _no_pass_with_contact(cmd)


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(general_commands(LAT))
def test_the_guard_never_passes_a_general_command_in_contact_many(cmd):
    _no_pass_with_contact(cmd)


@given(general_commands(LAT))
def test_general_strategy_values_parse(cmd):
    from modboat_verify.model.general import GeneralCommand

    assert GeneralCommand.from_json(cmd.to_json(), design=TailDesign.modboat(), lattice=LAT) == cmd


@pytest.mark.slow
def test_guard_serve_waveform_general_in_a_real_process(tmp_path):
    """``modboat-verify guard serve --waveform general``: boats receive the phase; SIGTERM sends the stop."""
    import signal
    import subprocess
    import sys
    import threading
    import time

    from _udp import controller_socket, fake_boats, wait_for

    with fake_boats(LAT.ids) as boats, controller_socket() as ctl:
        bt = tmp_path / "boats.toml"
        bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{b.address[1]}"\n' for i, b in boats.items()))
        cfg = tmp_path / "square.txt"
        cfg.write_text("##\n##\n")
        p = subprocess.Popen([sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg),
                              "--boats", str(bt), "--listen", "127.0.0.1:0", "--audit-log", str(tmp_path / "a.jsonl"),
                              "--waveform", "general"], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        port, lines, end = None, [], time.monotonic() + 120
        while time.monotonic() < end and port is None:
            line = p.stderr.readline()
            if not line:
                break
            lines.append(line)
            if "listening on" in line:
                port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
        assert port, "".join(lines)
        threading.Thread(target=lambda: [lines.append(x) for x in p.stderr], daemon=True).start()
        ctl.sendto(json.dumps(_cmd([0.2] * 4, [0.8] * 4, [0.5, 0.6, 0.5, 0.6])).encode(), ("127.0.0.1", port))
        assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()), timeout=20), "".join(lines)
        assert boats[2].got[0][1]["phase"] == 0.6
        p.send_signal(signal.SIGTERM)
        assert p.wait(30) == 0, "".join(lines)
        assert wait_for(lambda: all(b.got[-1][1]["amplitude"] == 0.0 for b in boats.values())), "".join(lines)


@pytest.mark.slow
def test_guard_serve_refuses_general_with_resume_from_log(tmp_path):
    import subprocess
    import sys

    cfg = tmp_path / "square.txt"
    cfg.write_text("##\n##\n")
    bt = tmp_path / "boats.toml"
    bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{9000 + i}"\n' for i in LAT.ids))
    r = subprocess.run([sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg), "--boats",
                        str(bt), "--listen", "127.0.0.1:0", "--waveform", "general", "--audit-log",
                        str(tmp_path / "a.jsonl"), "--resume-from-log"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--waveform general takes no" in r.stderr, r.stderr


def test_the_guards_view_follows_the_general_state():
    """period_s, previous_boundary, stopping and stop_plan describe the general state (the proxy paces
    stop plans and sends its last-resort stop from them)."""
    g = Guard(LAT, waveform="general", stop_steps=3)
    c = _cmd([0.2] * 4, [2.0] * 4, [0.5] * 4, period=2.0)
    d = g.check(c)
    assert d.verdict == "pass", d.reasons
    assert g.period_s == 2.0
    assert np.allclose(g.previous_boundary, 0.2 + 2.0 * math.cos(0.5))
    plan = g.stop_plan
    assert plan[-1]["boats"][0]["amplitude"] == 0.0 and "phase" in plan[0]["boats"][0]
    g.safe_stop("test")
    assert g.stopping == (len(plan) > 1)
    last = g._plain_stop(["test"], 0.0)
    assert last.logged is None and last.released["boats"][0]["phi0"] == 0.2


def test_a_flood_of_rejected_general_commands_is_logged_by_size(tmp_path, monkeypatch):
    """Within one second, rejected records beyond the limit keep only their size and head (the clock is held, so a
    slow machine cannot spread the flood over several seconds)."""
    import modboat_verify.runtime.guard as guard_module

    log = tmp_path / "audit.jsonl"
    g = Guard(LAT, waveform="general", audit_log=str(log))
    big = {"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 1.0, "phase": 0.0, "x" * 50: 1}] * 2000}
    held = time.monotonic()
    monkeypatch.setattr(guard_module.time, "monotonic", lambda: held)
    for _ in range(20):
        assert g.check(big).verdict == "rejected"
    monkeypatch.undo()
    g.close()
    recs = [json.loads(x) for x in log.read_text().splitlines()]
    inputs = [r["input"] for r in recs if r.get("type") == "decision"]
    limited = sum(isinstance(i, str) and i.startswith("<input not recorded") for i in inputs)
    assert limited == 20 - guard_module.REJECTED_FULL_RECORDS_PER_S


def test_an_internal_error_ends_in_the_stop_and_never_raises(monkeypatch):
    """Fail closed: a checker that raises mid-decision gives a rejection with the stop plan's step."""
    g = Guard(LAT, waveform="general")
    assert g.check(_cmd([0.2] * 4, [0.8] * 4, [0.3] * 4)).verdict == "pass"

    def boom(*a, **k):
        raise RuntimeError("planted")

    monkeypatch.setattr(g._general, "cycle", boom)
    d = g.check(_cmd([0.2] * 4, [0.9] * 4, [0.3] * 4))
    assert d.verdict == "rejected" and "internal error" in d.reasons[0] and "planted" in d.reasons[0]
    assert d.released["boats"][0]["amplitude"] < 0.8  # the ramp's step, not the controller's command


def test_an_unproven_cycle_change_never_passes(monkeypatch):
    """The jump's verdict alone decides: a jump reported unproven with no failing pair still rejects."""
    g = Guard(LAT, waveform="general")
    monkeypatch.setattr(g._general, "jump", lambda s, e, max_evaluations=None: (False, np.full(len(g.pairs), 1.0)))
    d = g.check(_cmd([0.2] * 4, [0.8] * 4, [0.3] * 4))
    assert d.verdict == "rejected" and any("cycle change is not proven" in r for r in d.reasons)


@pytest.mark.slow
def test_general_strategy_shrinks_toward_the_papers_commands():
    """A failing example's minimal form is a restricted command (phi0 in {0, pi}, the paper's phase)."""
    from hypothesis import find

    c = find(general_commands(LAT), lambda c: any(b.amplitude > 1.0 for b in c.boats))
    assert all(b.phi0 in (0.0, math.pi) and b.phase == (0.0 if b.phi0 == 0.0 else math.pi) for b in c.boats)
