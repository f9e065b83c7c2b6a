"""Stop plans: every released command leaves a proven way to stop, and every stop executes it.

The oracle is the shapely reference (:func:`reference_clearance`) sampled along
each region a command sweeps (its cycle and, under ``independent`` motors, the
four edges and the diagonal of the jump's rectangle), from the boundary the
command before it leaves; nothing of the guard's kernels or planner is used
to judge it.

State C is the fault campaign's worst case: the paper's L, the design's own
(independent) motors, every ``phi0 = pi``, amplitudes
``[0.157, 2.283, 2.425, 2.424, 0.278]`` from rest.  Its one-step stop collides.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _released import released_angles  # tests/_released.py
from _udp import FakeBoat, controller_socket, wait_for  # tests/_udp.py
from hypothesis import given, settings, strategies as st

from modboat_verify import Lattice, TailDesign
from modboat_verify.independent.check_audit import check_audit
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.runtime import stop_plan as stop_plan_module
from modboat_verify.runtime.audit import read_audit
from modboat_verify.runtime.guard import Guard
from modboat_verify.runtime.proxy import GuardProxy

PI = math.pi
DESIGN = TailDesign.modboat()
REF_N = 720
REF_ERR = reference_error_bound(DESIGN, n=REF_N)
#: the motors the fault campaign ran under (any relative timing): state C's one-step stop collides there
MOTORS = "independent"
L = Lattice.from_file("L")
C_AMPS = [0.157, 2.283, 2.425, 2.424, 0.278]


def cmd(amps, phis=None, period=1.5, ids=None):
    ids = ids if ids is not None else list(range(1, len(amps) + 1))
    phis = phis if phis is not None else [0.0] * len(amps)
    return {"period_s": period, "boats": [{"id": i, "phi0": float(p), "amplitude": float(a)}
                                          for i, p, a in zip(ids, phis, amps)]}


C = cmd(C_AMPS, [PI] * 5)


def _seg(kind, p, q, k=17):
    return min(reference_clearance(DESIGN, kind, p[0] + (q[0] - p[0]) * s, p[1] + (q[1] - p[1]) * s, n=REF_N)
               for s in np.linspace(0.0, 1.0, k))


def oracle(lattice, released, prev_boundary, k=17):
    """Least sampled reference clearance (m) of a command's cycle and its independent-motor jump."""
    idx, _, _, lo, hi = released_angles(lattice, released)
    worst = math.inf
    for kind, a, b in lattice.pairs():
        if kind.startswith("diagonal"):
            continue  # settled by the disc bound (tests/test_guard.py checks it)
        i, j = idx[a], idx[b]
        p0, p1 = (prev_boundary[i], prev_boundary[j]), (hi[i], hi[j])
        worst = min(worst, _seg(kind, (lo[i], lo[j]), (hi[i], hi[j]), k), _seg(kind, p0, p1, k),
                    _seg(kind, p0, (p0[0], p1[1]), k), _seg(kind, p0, (p1[0], p0[1]), k),
                    _seg(kind, (p0[0], p1[1]), p1, k), _seg(kind, (p1[0], p0[1]), p1, k))
    return worst


def boundary_of(lattice, released):
    return released_angles(lattice, released)[4]


def assert_plan_is_safe(lattice, start_command, plan):
    """The oracle's verdict on a plan executed one command per cycle from ``start_command``."""
    assert 1 <= len(plan) <= 4
    prev = boundary_of(lattice, start_command)
    for step in plan:
        assert oracle(lattice, step, prev) > -REF_ERR, step
        prev = boundary_of(lattice, step)
    assert all(b["amplitude"] == 0.0 for b in plan[-1]["boats"])


# ------------------------------------------------------------------------------------------------ state C
def test_state_c_one_step_stop_collides_by_the_oracle():
    # The hazard is real (shapely, not the guard): C's one-step stop sweeps a rectangle where tails touch.
    stop = cmd([0.0] * 5, [PI] * 5)
    assert oracle(L, stop, boundary_of(L, C)) < -REF_ERR


def test_state_c_passes_with_a_plan_the_oracle_confirms():
    g = Guard(L, transition=MOTORS)
    d = g.check(C)
    assert d.verdict == "pass"
    assert_plan_is_safe(L, C, g.stop_plan)


def test_a_planner_that_returns_the_one_step_stop_is_caught(monkeypatch):
    # Planted bug: the unchecked one-step stop as the "plan".  The oracle above catches it.
    monkeypatch.setattr(stop_plan_module, "plan_stop",
                        lambda safe, boundary, state, starts, k=4, **kw: [(state[0], state[1].copy(),
                                                                           np.zeros_like(state[2]))])
    import modboat_verify.runtime.guard as guard_module

    monkeypatch.setattr(guard_module, "plan_stop", stop_plan_module.plan_stop)
    g = Guard(L, transition=MOTORS)
    assert g.check(C).verdict == "pass"
    with pytest.raises(AssertionError):
        assert_plan_is_safe(L, C, g.stop_plan)


def test_state_c_every_guard_stop_path_executes_the_plan():
    for trigger in ("rejection", "safe_stop", "internal error"):
        g = Guard(L, transition=MOTORS)
        assert g.check(C).verdict == "pass"
        plan = g.stop_plan
        sent = []
        if trigger == "rejection":
            sent.append(g.check({"period_s": 1.5}))
        elif trigger == "safe_stop":
            sent.append(g.safe_stop("watchdog", origin="watchdog"))
        else:
            g._parser = None  # planted: parsing raises inside the guard
            sent.append(g.check(C))
        while not g.at_rest:
            sent.append(g.safe_stop("continuing"))
            assert len(sent) <= len(plan)
        assert [s.command for s in sent] == plan, trigger
        assert all(s.command != C for s in sent)
        for k, s in enumerate(sent, start=1):
            assert f"stop plan {k}/{len(plan)}" in " ".join(s.reasons), (trigger, s.reasons)


def test_no_plan_within_k_rejects_with_the_reason():
    g = Guard(L, transition=MOTORS, stop_steps=1)  # one command: C's one-step stop collides, so C has no plan
    d = g.check(C)
    assert d.verdict == "rejected" and d.reasons[0].startswith("no stop plan")
    assert g.at_rest


def test_no_plan_in_repair_mode_is_repaired_to_a_command_with_a_plan():
    g = Guard(L, transition=MOTORS, stop_steps=1, mode="repair")
    d = g.check(C)
    assert d.verdict == "repaired" and d.reasons[0].startswith("no stop plan")
    assert_plan_is_safe(L, d.command, g.stop_plan)
    # and what was released is safe from rest by the oracle
    assert oracle(L, d.command, np.zeros(5)) > -REF_ERR


def test_plan_parameters_are_checked():
    with pytest.raises(ValueError, match="stop_steps"):
        Guard(Lattice.from_ascii("##"), stop_steps=0)
    with pytest.raises(ValueError, match="stop_steps"):
        Guard(Lattice.from_ascii("##"), stop_steps=True)


@settings(max_examples=12, deadline=None)
@given(st.lists(st.floats(0.0, 2.5), min_size=5, max_size=5), st.lists(st.sampled_from([0.0, PI]), min_size=5,
                                                                         max_size=5))
def test_whatever_is_released_has_a_plan_the_oracle_confirms(amps, phis):
    # Would catch a release without a plan, a plan that does not end at 0, a plan step the checker got wrong.
    g = _GUARD_L
    g._prev, g._prev_boundary = g._rest, np.zeros(5)
    g._stop_plan, g._stop_done = [g._rest], 0
    c = cmd(amps, phis)
    d = g.check(c)
    if d.verdict in ("pass", "repaired"):
        assert_plan_is_safe(L, d.command, g.stop_plan)


_GUARD_L = Guard(L, transition=MOTORS, mode="repair")


# ------------------------------------------------------------------------------------------------ audit
def test_audit_check_re_proves_the_plans_and_catches_a_tampered_one(tmp_path):
    log = tmp_path / "c.jsonl"
    g = Guard(L, transition=MOTORS, audit_log=log, proofs=True)
    assert g.check(C).verdict == "pass"
    g.check({"period_s": 1.5})
    while not g.at_rest:
        g.safe_stop("test")
    g.close()
    res = check_audit(log)
    assert res.verified, res.problems
    assert res.unproven_stops == 0
    recs = [json.loads(x) for x in log.read_text().splitlines()]
    # tamper 1: the pass's plan replaced by C's one-step stop (with C's evidence: any proof of it must fail)
    bad = [dict(r) for r in recs]
    for r in bad:
        if r.get("verdict") == "pass":
            r["stop_plan"] = [cmd([0.0] * 5, [PI] * 5)]
            r["stop_plan_proof"] = r["stop_plan_proof"][-1:]
    p1 = tmp_path / "t1.jsonl"
    p1.write_text("".join(json.dumps(r) + "\n" for r in bad))
    assert not check_audit(p1).verified
    # tamper 2: a stop that is not the stored plan's next command
    bad = [dict(r) for r in recs]
    for r in bad:
        if r.get("verdict") == "rejected":
            r["output"] = cmd([0.0] * 5, [PI] * 5)
            r["released"] = "output"
    p2 = tmp_path / "t2.jsonl"
    p2.write_text("".join(json.dumps(r) + "\n" for r in bad))
    res2 = check_audit(p2)
    assert not res2.verified and any("stored stop plan" in p for p in res2.problems)
    # tamper 3: the plan removed from a pass
    bad = [dict(r) for r in recs]
    for r in bad:
        if r.get("verdict") == "pass":
            r.pop("stop_plan")
    p3 = tmp_path / "t3.jsonl"
    p3.write_text("".join(json.dumps(r) + "\n" for r in bad))
    assert not check_audit(p3).verified


def test_audit_summary_keeps_every_reason_whole(tmp_path):
    from modboat_verify.runtime.audit import format_summary, summarize

    log = tmp_path / "s.jsonl"
    g = Guard(L, transition=MOTORS, audit_log=log)
    g.check(C)
    g.check({"period_s": 1.5, "boats": "x" * 400})
    g.close()
    text = format_summary(summarize(log))
    rec = [r for r in read_audit(log).decisions if r["verdict"] == "rejected"][0]
    for reason in rec["reasons"]:
        assert reason in text
    assert "stop plan 1/" in text


# ------------------------------------------------------------------------------------------------ proxy
@pytest.fixture
def l_boats():
    bs = {i: FakeBoat() for i in L.ids}
    yield bs
    for b in bs.values():
        b.close()


def _messages(boats):
    """The commands the boats received, one per (session, cycle), in order of arrival (dict form)."""
    by_cycle: dict = {}
    first: dict = {}
    for i, b in boats.items():
        for ts, m in list(b.got):
            key = (m["session"], m["cycle"])
            by_cycle.setdefault(key, {})[i] = m
            first[key] = min(first.get(key, ts), ts)
    out = []
    for key in sorted(by_cycle, key=lambda k: first[k]):
        ms = by_cycle[key]
        if len(ms) < len(L.ids):
            continue  # still arriving
        out.append(cmd([ms[i]["amplitude"] for i in L.ids], [ms[i]["phi0"] for i in L.ids],
                       period=ms[L.ids[0]]["period_s"]))
    return out


def _after_c(msgs):
    return msgs[msgs.index(C):] if C in msgs else []


def c_cycle(boats):
    return [m["cycle"] for _, m in boats[2].got if m["amplitude"] == C_AMPS[1]][0]


@pytest.mark.parametrize("path", [pytest.param("watchdog", marks=pytest.mark.slow), "rejection",
                                  pytest.param("shutdown", marks=pytest.mark.slow)])
def test_state_c_over_loopback_every_stop_path_sends_the_plan(l_boats, tmp_path, path):
    g = Guard(L, transition=MOTORS, audit_log=tmp_path / "p.jsonl")
    px = GuardProxy(g, {i: b.address for i, b in l_boats.items()}, watchdog_periods=0.2)
    plan_holder = {}
    t = px.run_in_thread()
    try:
        with controller_socket() as ctl:
            ctl.sendto(json.dumps(C).encode(), px.address)
            assert wait_for(lambda: C in _messages(l_boats))
            plan_holder["plan"] = g.stop_plan
            if path == "rejection":
                ctl.sendto(b'{"period_s": 1.5}', px.address)
            elif path == "shutdown":
                px.shutdown("test")
                t.join(10)
            n = 1 + len(plan_holder["plan"])
            assert wait_for(lambda: len(_after_c(_messages(l_boats))) >= n, timeout=8)
    finally:
        px.shutdown("end")
        t.join(10)
    got = _after_c(_messages(l_boats))  # the watchdog's holds at rest may come first
    plan = plan_holder["plan"]
    assert got[0] == C
    assert got[1:1 + len(plan)] == plan  # the plan, in order, never C again
    assert all(m != C for m in got[1:])
    assert_plan_is_safe(L, C, got[1:1 + len(plan)])
    # one command per (spaced) cycle: the firmware never gets two plan commands within one period
    stamps = sorted({m["cycle"]: ts for _, b in l_boats.items() for ts, m in b.got}.items())
    c_at = [k for k, (cyc, _) in enumerate(stamps) if cyc == c_cycle(l_boats)][0]
    gaps = np.diff([ts for _, ts in stamps[c_at + 1:c_at + 1 + len(plan)]])
    assert np.all(gaps >= 1.5 * 0.99), gaps
    recs = read_audit(tmp_path / "p.jsonl").decisions
    assert any("stop plan 1/" in " ".join(r["reasons"]) for r in recs)


# ------------------------------------------------------------------------------------------ real processes
def _serve(tmp_path, boats, *extra, log):
    import subprocess
    import sys
    import threading

    bt = tmp_path / "boats.toml"
    bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{b.address[1]}"\n' for i, b in boats.items()))
    p = subprocess.Popen([sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", "L", "--transition", MOTORS, "--boats",
                          str(bt), "--listen", "127.0.0.1:0", "--audit-log", str(log), *extra],
                         stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    port, lines = None, []
    for line in p.stderr:
        lines.append(line)
        if "listening on" in line:
            port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
            break
    assert port, "".join(lines)
    threading.Thread(target=lambda: [lines.append(x) for x in p.stderr], daemon=True).start()
    return p, port, lines


@pytest.mark.slow
def test_state_c_sigterm_and_restart_send_the_plan(l_boats, tmp_path):
    import signal

    g = Guard(L, transition=MOTORS)
    plan = [cmd(t[2].tolist(), t[1].tolist()) for t in g._plan_from(g._parse(C))]
    for how in ("SIGTERM", "SIGKILL then restart"):
        log = tmp_path / f"{how.split()[0]}.jsonl"
        for b in l_boats.values():
            b.got.clear()
        p, port, lines = _serve(tmp_path, l_boats, "--resume-from-log", log=log)
        with controller_socket() as ctl:
            ctl.sendto(json.dumps(C).encode(), ("127.0.0.1", port))
            assert wait_for(lambda: C in _messages(l_boats), timeout=10), "".join(lines)
        if how == "SIGTERM":
            p.send_signal(signal.SIGTERM)
            assert p.wait(20) == 0
            got = _after_c(_messages(l_boats))
            assert got[1:1 + len(plan)] == plan, got
            assert_plan_is_safe(L, C, got[1:])
        else:
            p.send_signal(signal.SIGKILL)
            p.wait(10)
            session = l_boats[1].got[-1][1]["session"]
            p, port, lines = _serve(tmp_path, l_boats, "--resume-from-log", log=log)
            new = lambda: [m for _, m in l_boats[2].got if m["session"] != session]  # noqa: E731
            assert wait_for(lambda: new() and new()[-1]["amplitude"] == 0.0, timeout=10)
            p.send_signal(signal.SIGTERM)
            assert p.wait(20) == 0
            got = _after_c(_messages(l_boats))[1:]
            ends = [k for k, m in enumerate(got) if all(b["amplitude"] == 0.0 for b in m["boats"])]
            got = got[:ends[0] + 1]  # up to the first command at amplitude 0 (the shutdown's hold follows)
            # The restarted proxy does not know whether C reached every boat: its plan must hold from C and
            # from rest (the state before C); judged here from both, by the oracle.
            assert_plan_is_safe(L, C, got)
            assert oracle(L, got[0], np.zeros(5)) > -REF_ERR
        assert all(m != C for m in got[1:])


@settings(max_examples=10, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=5, max_size=5), st.lists(st.floats(0.0, 1.0), min_size=5, max_size=5))
def test_a_stop_proven_by_containment_is_safe_by_the_oracle(big, frac):
    # Under independent motors a one-step stop dominated by a proven one is taken without a kernel call;
    # would catch a containment argument that does not hold (e.g. a region that is not the rectangle).
    g = Guard(L, transition=MOTORS, cell_rad=None) if not hasattr(test_a_stop_proven_by_containment_is_safe_by_the_oracle, "g") \
        else test_a_stop_proven_by_containment_is_safe_by_the_oracle.g
    test_a_stop_proven_by_containment_is_safe_by_the_oracle.g = g
    phi0 = np.full(5, PI)
    a_big = np.array(big) * 2.5
    if g._plan_from((1.5, phi0, a_big)) is None or len(g._plan_from((1.5, phi0, a_big))) != 1:
        return
    a = a_big * np.array(frac)
    plan = g._plan_from((1.5, phi0, a))
    assert plan is not None and len(plan) == 1
    start = cmd(a.tolist(), phi0.tolist())
    assert oracle(L, cmd([0.0] * 5, [PI] * 5), boundary_of(L, start)) > -REF_ERR
