"""The proxy under faults, over real loopback UDP sockets: it never dies, never starves, never releases stale commands.

Each test reproduces one way the proxy used to fail (deep nesting, huge numbers,
periods out of range, floods, overload, kill -9 and resume, a full disk, signals
during start-up, exceptions) and checks what the boats receive.  The guards here check
cycle changes under synchronized motors (the paper's design declares independent ones;
tests/test_motors.py covers the motor models and staging).
"""

from __future__ import annotations

import errno
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from modboat_verify import Lattice, TailDesign
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.runtime.audit import AuditLog, read_audit, summarize
from modboat_verify.runtime.guard import Guard
from modboat_verify.runtime.proxy import GuardProxy
from _udp import FakeBoat, controller_socket, fake_boats, wait_for  # tests/_udp.py: loopback endpoints

PI = math.pi
LAT = Lattice.from_ascii("##\n##")  # boats 1, 2 front; 3, 4 rear
COL = Lattice.from_ascii("#\n#")  # boat 1 in front of boat 2
FAST = TailDesign.modboat().replace(waveform={"period_s": 0.05, "period_min_s": 0.05, "period_max_s": 0.1})


def cmd(amps, phis=None, period=1.5, ids=None):
    ids = ids or list(range(1, len(amps) + 1))
    phis = phis or [0.0] * len(amps)
    return {"period_s": period, "boats": [{"id": i, "phi0": p, "amplitude": a} for i, p, a in zip(ids, phis, amps)]}




def enc(c) -> bytes:
    return json.dumps(c).encode()


@pytest.fixture
def boats():
    with fake_boats(LAT.ids) as bs:
        yield bs


@pytest.fixture
def controller():
    with controller_socket(2.0) as s:
        yield s


def start(boats, tmp_path, design=None, log=None, observe=False, **kw):
    g = Guard(LAT, design, audit_log=log if log is not None else tmp_path / "audit.jsonl", observe=observe,
              transition="synchronized")
    px = GuardProxy(g, {i: b.address for i, b in boats.items()}, **kw)
    return px, px.run_in_thread()


def stop(px, t):
    px.shutdown("test over")
    t.join(10)
    assert not t.is_alive()


def delivered(boats, amp):
    return all(amp in b.amps() for b in boats.values())


def dropped_counts(path) -> dict:
    return summarize(path)["dropped"]


# ------------------------------------------------------------------------------------------ the table's rows
@pytest.mark.parametrize("garbage, reason", [
    # what does not begin with "{" is dropped unparsed (deep arrays, huge numbers: no parser time spent)
    (b"[" * 1000 + b"]" * 1000, "not a JSON object"),
    (b"[" * 500 + b"]" * 500, "not a JSON object"),
    (b"[" * 32_600 + b"]" * 32_600, "oversized"),  # 65,200 bytes
    (b"[" * 30_000 + b"]" * 30_000, "not a JSON object"),
    (b"1" * 5000, "not a JSON object"),
    (b"-" + b"9" * 4400 + b".5e1", "not a JSON object"),
    (b'{"period_s": ' + b"[" * 500 + b"]" * 500 + b', "boats": []}', None),  # an object: decided, rejected
    (b'{"period_s": ' + b"1" * 5000 + b', "boats": []}', "not JSON"),
], ids=["deep1000", "deep500", "deep32k-oversized", "deep30k", "int5000", "float4400", "object-deep", "object-int5000"])
def test_hostile_datagrams_are_dropped_or_rejected_and_the_proxy_keeps_serving(boats, controller, tmp_path,
                                                                              garbage, reason):
    px, t = start(boats, tmp_path)
    controller.sendto(garbage, px.address)
    if reason is None:
        assert wait_for(lambda: px.stats["decisions"] == 1)
    else:
        assert wait_for(lambda: px.drop_totals.get(reason) == 1)
    controller.sendto(enc(cmd([0.4] * 4)), px.address)
    assert wait_for(lambda: delivered(boats, 0.4))  # still serving
    stop(px, t)
    c = read_audit(tmp_path / "audit.jsonl")
    assert c.torn is None and c.corrupt == []
    if reason is None:
        d = c.decisions[0]
        assert d["verdict"] == "rejected" and "nested deeper" in d["reasons"][0] and "not recorded" in d["input"]
    else:
        assert dropped_counts(tmp_path / "audit.jsonl") == {reason: 1}


@pytest.mark.parametrize("period", [1e10, 1e-300, 1e308, 1e-320])
def test_period_out_of_range_is_rejected_and_the_watchdog_keeps_the_designs_period(boats, controller, tmp_path,
                                                                                   period):
    px, t = start(boats, tmp_path, design=FAST, watchdog_periods=2)
    controller.sendto(enc(cmd([0.5] * 4, period=0.05)), px.address)
    assert wait_for(lambda: delivered(boats, 0.5))
    controller.sendto(enc(cmd([0.6] * 4, period=period)), px.address)
    assert wait_for(lambda: px.stats["decisions"] == 2)
    time.sleep(0.5)  # 5 watchdog intervals of 2 x 0.05 s: a handful of stops, not a storm
    stop(px, t)
    assert all(0.6 not in b.amps() for b in boats.values())
    n = len(boats[1].got)
    assert 2 <= n <= 2 + 0.5 / 0.1 + 3, n
    assert all(m["period_s"] == 0.05 for b in boats.values() for _, m in b.got)
    rej = read_audit(tmp_path / "audit.jsonl").decisions[1]
    assert rej["verdict"] == "rejected" and f"period_s={period!r} s is outside" in rej["reasons"][0]


def _flood(address, src, stop_ev, payload=b"\x00garbage", counter=None, rate=5000):
    """Send ``payload`` from ``src`` at about ``rate`` datagrams/s until ``stop_ev``."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind((src, 0))
    n = 0
    t0 = time.monotonic()
    while not stop_ev.is_set():
        for _ in range(25):
            try:
                s.sendto(payload, address)
                n += 1
            except OSError:
                pass
        ahead = n / rate - (time.monotonic() - t0)
        time.sleep(max(0.0, ahead))
    s.close()
    if counter is not None:
        counter.append(n)


def test_foreign_flood_never_holds_off_the_watchdog(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, design=FAST, watchdog_periods=2)
    controller.sendto(enc(cmd([0.5] * 4, period=0.05)), px.address)
    assert wait_for(lambda: delivered(boats, 0.5))
    ev, sent = threading.Event(), []
    flood = threading.Thread(target=_flood, args=(px.address, "127.0.0.2", ev, enc(cmd([0.7] * 4, period=0.05)), sent))
    flood.start()
    try:
        # the controller is silent; only foreign datagrams (valid commands, even) arrive
        assert wait_for(lambda: all(b.amps()[-1:] == [0.0] for b in boats.values()), timeout=5)
        assert wait_for(lambda: px.stats["watchdog"] >= 3, timeout=5)  # and again while the silence lasts
    finally:
        ev.set()
        flood.join()
    stop(px, t)
    assert all(0.7 not in b.amps() for b in boats.values())
    counts = dropped_counts(tmp_path / "audit.jsonl")
    assert counts["foreign sender"] > 100 and counts["foreign sender"] <= sent[0]
    assert px.stats["decisions"] == 1


def test_garbage_flood_from_the_allowed_host_is_aggregated_and_commands_get_through(boats, controller, tmp_path):
    log = tmp_path / "audit.jsonl"
    px, t = start(boats, tmp_path, log=AuditLog(log, fsync=True), freshness_s=5.0)
    ev, sent = threading.Event(), []
    floods = [threading.Thread(target=_flood, args=(px.address, "127.0.0.1", ev, b"{not json", sent)),
              threading.Thread(target=_flood, args=(px.address, "127.0.0.2", ev, b"x" * 40, sent))]
    for f in floods:
        f.start()
    t0 = time.monotonic()
    try:
        amps = [round(0.3 + 0.02 * k, 2) for k in range(15)]
        for a in amps:
            controller.sendto(enc(cmd([a] * 4)), px.address)
            assert wait_for(lambda: delivered(boats, a), timeout=5), a
            time.sleep(0.05)
    finally:
        ev.set()
        for f in floods:
            f.join()
    elapsed = time.monotonic() - t0
    stop(px, t)
    c = read_audit(log)
    agg = [r for r in c.records if r.get("event") == "dropped"]
    # at most one aggregate record a second (plus the one at shutdown), never one per datagram
    assert 1 <= len(agg) <= elapsed / 1.0 + 2, (len(agg), elapsed)
    counts = dropped_counts(log)
    assert counts["not JSON"] > 100 and counts["foreign sender"] > 100
    assert [d["verdict"] for d in c.decisions] == ["pass"] * 15 + ["stopped"]


def _slow_checks(guard, seconds):
    check = guard.check

    def slow(command):
        time.sleep(seconds)  # a slow disk: the decision takes this long
        return check(command)

    guard.check = slow


def test_overload_latest_wins_superseded_counted_and_nothing_stale_released(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, reply=True, freshness_s=0.05)
    _slow_checks(px.guard, 0.02)
    n = 300
    for k in range(n):  # far faster than 50 decisions/s
        c = cmd([0.3 + 0.001 * k] * 4)
        c["seq"] = k
        controller.sendto(enc(c), px.address)
        if k % 20 == 0:
            time.sleep(0.01)
    last = round(0.3 + 0.001 * (n - 1), 6)
    assert wait_for(lambda: any(abs(a - last) < 1e-9 for a in boats[1].amps()), timeout=10)  # the newest is decided
    replies = []
    try:
        while True:
            replies.append(json.loads(controller.recvfrom(65536)[0]))
            controller.settimeout(0.3)
    except socket.timeout:
        pass
    stop(px, t)
    totals = px.drop_totals
    decided = px.stats["decisions"]
    assert totals.get("superseded by a newer command", 0) > 0
    assert decided + sum(totals.values()) == n  # every command accounted for: decided, superseded or stale
    assert len(replies) == decided and all(r["verdict"] == "pass" for r in replies)
    assert all(r["waited_s"] <= 0.05 for r in replies)  # none decided after waiting beyond the bound
    seqs = [r["seq"] for r in replies]
    assert seqs == sorted(seqs) and seqs[-1] == n - 1
    counts = dropped_counts(tmp_path / "audit.jsonl")
    assert counts.get("superseded by a newer command", 0) == totals["superseded by a newer command"]


def test_freshness_bound_drops_commands_that_waited_too_long(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, freshness_s=0.005, reply=True)
    check, busy = px.guard.check, threading.Event()

    def slow(command):
        busy.set()
        time.sleep(0.1)
        return check(command)

    px.guard.check = slow
    controller.sendto(enc(cmd([0.3] * 4)), px.address)
    assert busy.wait(5)
    controller.sendto(enc(cmd([0.4] * 4)), px.address)  # both wait while the first is being decided
    controller.sendto(enc(cmd([0.5] * 4)), px.address)
    assert wait_for(lambda: px.drop_totals.get("stale", 0) == 1, timeout=5), (px.drop_totals, px.stats,
                                                                              [b.got for b in boats.values()])
    stop(px, t)
    assert px.drop_totals == {"stale": 1, "superseded by a newer command": 1} and px.stats["decisions"] == 1
    assert all(0.4 not in b.amps() and 0.5 not in b.amps() for b in boats.values())


def test_seq_rejects_replays_and_reordering(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, reply=True)
    for seq, a in ((5, 0.5), (5, 0.6), (3, 0.7), (6, 0.8), ("7", 0.9), (True, 1.0)):
        c = cmd([a] * 4)
        c["seq"] = seq
        controller.sendto(enc(c), px.address)
        time.sleep(0.1)
    assert wait_for(lambda: delivered(boats, 0.8))
    stop(px, t)
    got = boats[2].amps()
    assert 0.5 in got and 0.8 in got and not {0.6, 0.7, 0.9, 1.0} & set(got)
    assert px.drop_totals == {"replayed or reordered (seq)": 2, "bad seq": 2}


def test_reply_tells_the_controller_the_verdict(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, reply=True)
    c = cmd([0.6, 1.0, 2.5, 1.0])  # boat 3 behind boat 1 at about 4x its amplitude: rejected
    c["seq"] = 1
    controller.sendto(enc(c), px.address)
    r = json.loads(controller.recvfrom(65536)[0])
    stop(px, t)
    assert r["cycle"] == 1 and r["verdict"] == "rejected" and r["seq"] == 1
    assert "vertical pair (1, 3)" in r["reasons"][0]


def test_allow_list_of_host_port_pairs(boats, controller, tmp_path):
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(("127.0.0.1", 0))
    px, t = start(boats, tmp_path, allow=[f"127.0.0.1:{controller.getsockname()[1]}"])
    other.sendto(enc(cmd([0.9] * 4)), px.address)  # the right host, another port
    assert wait_for(lambda: px.drop_totals.get("foreign sender") == 1)
    controller.sendto(enc(cmd([0.4] * 4)), px.address)
    assert wait_for(lambda: delivered(boats, 0.4))
    stop(px, t)
    other.close()
    assert all(0.9 not in b.amps() for b in boats.values())


def test_an_exception_while_handling_becomes_a_logged_stop_and_serving_goes_on(boats, controller, tmp_path):
    px, t = start(boats, tmp_path)
    check = px.guard.check
    calls = []

    def planted(command):
        calls.append(1)
        if len(calls) == 2:
            raise MemoryError("planted failure")
        return check(command)

    px.guard.check = planted
    for a in (0.5, 0.6, 0.7):
        controller.sendto(enc(cmd([a] * 4)), px.address)
        assert wait_for(lambda: len(calls) >= round((a - 0.4) * 10))
        time.sleep(0.05)
    assert wait_for(lambda: delivered(boats, 0.7))
    stop(px, t)
    assert px.stats["contained"] == 1
    assert all(b.amps()[:3] == [0.5, 0.0, 0.7] for b in boats.values())
    d = read_audit(tmp_path / "audit.jsonl").decisions
    assert d[1]["origin"] == "contained" and "MemoryError: planted failure" in d[1]["reasons"][0]


class FailingDisk:
    """An ``os.write`` stand-in: while ``full``, writes half of the data and then fails with ENOSPC."""

    def __init__(self):
        self.full = False

    def __call__(self, fd, data):
        if self.full:
            os.write(fd, bytes(data[: max(1, len(data) // 2)]))
            raise OSError(errno.ENOSPC, "No space left on device")
        return os.write(fd, data)


@pytest.mark.parametrize("observe", [False, True])
def test_disk_full_fails_closed_keeps_running_and_retries(boats, controller, tmp_path, observe):
    disk = FailingDisk()
    path = tmp_path / "full.jsonl"
    px, t = start(boats, tmp_path, log=AuditLog(path, writer=disk), observe=observe, summary_interval_s=0.1)
    controller.sendto(enc(cmd([0.5] * 4)), px.address)
    assert wait_for(lambda: delivered(boats, 0.5))
    disk.full = True
    controller.sendto(b"{garbage", px.address)  # a dropped datagram while the disk is full
    controller.sendto(enc(cmd([0.6] * 4)), px.address)
    assert wait_for(lambda: px.stats["decisions"] == 2)
    time.sleep(0.3)
    assert t.is_alive()
    assert all(b.amps()[-1] == 0.0 for b in boats.values())  # fail closed: the stop, even in observe mode
    assert all(0.6 not in b.amps() for b in boats.values())
    c = read_audit(path)
    assert c.torn is None  # never a torn record, though every write was cut in half
    disk.full = False
    controller.sendto(enc(cmd([0.7] * 4)), px.address)
    assert wait_for(lambda: delivered(boats, 0.7))
    stop(px, t)
    c = read_audit(path)
    assert c.torn is None and c.corrupt == []
    verdicts = [(d["verdict"], d["cycle"]) for d in c.decisions]
    assert verdicts[:3] == [("pass", 1), ("rejected", 2), ("pass", 3)]  # the stop's record was written later
    assert any("audit record not written" in r for r in c.decisions[1]["reasons"])
    assert "stop plan 1/" in c.decisions[1]["reasons"][-1]  # what was sent instead
    assert dropped_counts(path).get("not JSON") == 1


# ------------------------------------------------------------------------------------------ real processes
def _spawn(tmp_path, boats, *extra, lattice_text="##\n##\n", wait_listen=True, log=None):
    bt = tmp_path / "boats.toml"
    bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{b.address[1]}"\n' for i, b in boats.items()))
    cfg = tmp_path / "lat.txt"
    cfg.write_text(lattice_text)
    log = log or tmp_path / "proc.jsonl"
    p = subprocess.Popen(
        [sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg), "--boats", str(bt),
         "--listen", "127.0.0.1:0", "--audit-log", str(log), "--transition", "synchronized", *extra],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
    )
    lines = []
    port = None
    end = time.monotonic() + 120
    while time.monotonic() < end:
        line = p.stderr.readline()
        if not line:
            break
        lines.append(line)
        if not wait_listen and "building the checker" in line:
            break
        if "listening on" in line:
            port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
            break
    assert port or not wait_listen, "".join(lines)
    threading.Thread(target=lambda: [lines.append(x) for x in p.stderr], daemon=True).start()
    return p, port, log, lines


@pytest.mark.slow
def test_killed_proxy_restarted_sends_the_stop_first(boats, controller, tmp_path):
    # What a supervisor (systemd Restart=always) does: the process dies, a new one starts on the same log.
    p, port, log, _ = _spawn(tmp_path, boats)
    try:
        controller.sendto(enc(cmd([1.0] * 4, [PI] * 4)), ("127.0.0.1", port))
        assert wait_for(lambda: delivered(boats, 1.0))
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    n = {i: len(b.got) for i, b in boats.items()}
    p2, port2, _, _ = _spawn(tmp_path, boats, "--resume-from-log", log=log)
    try:
        assert wait_for(lambda: all(len(b.got) >= n[i] + 1 and b.got[-1][1]["amplitude"] == 0.0
                                    for i, b in boats.items()), timeout=10)
        for i, b in boats.items():
            after = [m for _, m in b.got[n[i]:]]
            # the first thing sent is the stop plan (proven from the logged state), never a cycle-0 plain stop
            assert after[0]["cycle"] >= 1 and after[0]["phi0"] == PI and after[0]["amplitude"] < 1.0
            assert after[0]["session"] != b.got[0][1]["session"]
            amps = [m["amplitude"] for m in after]
            assert amps == sorted(amps, reverse=True) and amps[-1] == 0.0
        controller.sendto(enc(cmd([0.8] * 4, [PI] * 4)), ("127.0.0.1", port2))
        assert wait_for(lambda: delivered(boats, 0.8))
    finally:
        p2.send_signal(signal.SIGTERM)
        assert p2.wait(10) == 0
    c = read_audit(log)
    assert sum(r.get("event") == "start-up" for r in c.records) == 2  # one per process
    assert sum(r.get("origin") == "start-up" for r in c.decisions) == 1  # only the resumed one sends at start-up
    assert c.records[-1]["type"] == "close"


def test_sigterm_during_start_up_sends_the_stop(boats, controller, tmp_path):
    log = tmp_path / "resume.jsonl"
    g = Guard(LAT, audit_log=log, transition="synchronized")
    g.check(cmd([1.0] * 4, [PI] * 4))
    g.close()
    p, _, _, lines = _spawn(tmp_path, boats, "--resume-from-log", wait_listen=False, log=log)
    n0 = len(boats[1].got)
    p.send_signal(signal.SIGTERM)  # while the guard is being built (or at the latest right after)
    assert p.wait(30) == 0
    time.sleep(0.2)
    for b in boats.values():
        later = [m for _, m in b.got]
        assert later and all(m["amplitude"] == 0.0 and m["phi0"] == PI for m in later)
    assert len(boats[1].got) >= max(n0, 1) + 1  # a stop came after the signal, not only the one at start
    text = "".join(lines)
    assert "SIGTERM" in text


# The resume hazard: A then B were released; the proxy was killed after B's record and before its sends,
# so boat 1 still runs A while boat 2 got B.  From B, C passes; from (A for boat 1, B for boat 2) it collides.
A = cmd([0.54, 1.6])
B = cmd([2.01, 2.41])
C = cmd([0.38, 1.21])


def test_the_resume_hazard_is_real():
    g = Guard(COL, initial=A, transition="synchronized")
    assert g.check(B).verdict == "pass" and g.check(C).verdict == "pass"  # from B, C passes
    ref = min(reference_clearance(TailDesign.modboat(), "vertical", 0.54 + (0.38 - 0.54) * s,
                                  2.41 + (1.21 - 2.41) * s, n=720) for s in np.linspace(0, 1, 41))
    assert ref < -reference_error_bound(TailDesign.modboat(), n=720)  # from the mixed state: contact (shapely)


@pytest.fixture
def column():
    col = {i: FakeBoat() for i in COL.ids}
    yield col
    for b in col.values():
        b.close()


def _killed_after_b(tmp_path):
    log = tmp_path / "col.jsonl"
    g = Guard(COL, audit_log=log, transition="synchronized")
    assert g.check(A).verdict == "pass" and g.check(B).verdict == "pass"  # both recorded; B's sends lost
    g.audit_log._fd, fd = None, g.audit_log._fd  # no close record: as after kill -9
    os.close(fd)
    return log


def test_resume_checks_the_first_command_from_every_combination(column, controller, tmp_path):
    from modboat_verify.commands.guard import _last_two_released

    log = _killed_after_b(tmp_path)
    history = _last_two_released(log, COL)
    assert history == [A, B]
    g = Guard(COL, audit_log=log, initial=history[-1], uncertain=history[:-1], transition="synchronized")
    px = GuardProxy(g, {i: b.address for i, b in column.items()})
    t = px.run_in_thread()
    controller.sendto(enc(C), px.address)
    assert wait_for(lambda: all(len(b.got) >= 1 for b in column.values()))
    controller.sendto(enc(C), px.address)  # after the stop the state is known again: C is safe from there
    assert wait_for(lambda: all(len(b.got) >= 2 for b in column.values()))
    stop(px, t)
    assert [b.amps()[:2] for b in column.values()] == [[0.0, 0.38], [0.0, 1.21]]
    d = [r for r in read_audit(log).decisions if r["input"] == C]
    assert d[0]["verdict"] == "rejected" and "uncertain" in d[0]["reasons"][0] and d[1]["verdict"] == "pass"


@pytest.mark.slow
def test_resumed_process_stages_through_the_stop(column, controller, tmp_path):
    log = _killed_after_b(tmp_path)
    p, port, _, _ = _spawn(tmp_path, column, "--resume-from-log", lattice_text="#\n#\n", log=log)
    try:
        controller.sendto(enc(C), ("127.0.0.1", port))
        assert wait_for(lambda: all(len(b.got) >= 3 for b in column.values()))
    finally:
        p.send_signal(signal.SIGTERM)
        assert p.wait(10) == 0
    for b in column.values():
        assert b.amps()[0] == 0.0 and b.got[0][1]["cycle"] >= 1  # the stop plan proven from every state first
    recs = read_audit(log).decisions
    start = [r for r in recs if r.get("origin") == "start-up"]
    assert len(start) == 1 and start[0]["verdict"] == "stopped"
    # From the mixed state (boat 1 in A, boat 2 in B) the tails already overlap, so no stop is provable from
    # it: the record says so instead of claiming a proof.
    assert "UNPROVEN from one of them" in start[0]["reasons"][-1]


def test_a_failure_that_repeats_backs_off_instead_of_a_storm_of_stops(boats, controller, tmp_path):
    px, t = start(boats, tmp_path)
    real = px._drain

    def broken():
        raise OSError("planted: the socket keeps failing")

    px._drain = broken
    controller.sendto(enc(cmd([0.4] * 4)), px.address)
    time.sleep(1.0)
    stops = len(boats[1].got)
    assert 1 <= stops <= 10, stops  # backing off: a handful in a second, not thousands
    px._drain = real
    stop(px, t)
