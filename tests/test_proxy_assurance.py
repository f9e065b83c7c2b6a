"""The proxy as a run-time assurance layer: the fault table, one row per test, over real loopback sockets.

Rows: bounded work per loop (floods of large arrays never hold off the
watchdog or a signal's stop), one writer (flock; a replaced log is followed,
failing closed meanwhile), addresses resolved once (an unresolvable boat or a
boat on the proxy's own address is refused; IPv6 works), seq restarts (epoch,
bounded window), replies only to the controller and never larger than the
request, the log keeps the input as received and rate-limits rejected
commands' full records, and start-up reads the log from its end.
"""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import threading
import time

import pytest
from _udp import FakeBoat, wait_for  # tests/_udp.py

from modboat_verify import Lattice
from modboat_verify.runtime.audit import AuditError, AuditLocked, AuditLog, last_released, read_audit
from modboat_verify.runtime.guard import Guard
from modboat_verify.runtime.proxy import SEQ_WINDOW, GuardProxy

PI = math.pi
LAT = Lattice.from_ascii("##\n##")


def cmd(amps, phis=None, period=1.5):
    phis = phis if phis is not None else [0.0] * len(amps)
    return {"period_s": period, "boats": [{"id": i + 1, "phi0": float(p), "amplitude": float(a)}
                                          for i, (p, a) in enumerate(zip(phis, amps))]}


def enc(c) -> bytes:
    return json.dumps(c).encode()


@pytest.fixture
def boats():
    bs = {i: FakeBoat() for i in LAT.ids}
    yield bs
    for b in bs.values():
        b.close()


@pytest.fixture
def ctl():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(2.0)
    yield s
    s.close()


def start(boats, tmp_path, log=None, **kw):
    g = Guard(LAT, audit_log=log if log is not None else tmp_path / "audit.jsonl", transition="synchronized")
    px = GuardProxy(g, {i: b.address for i, b in boats.items()}, **kw)
    return px, px.run_in_thread()


def stop(px, t):
    px.shutdown("test over")
    t.join(15)
    assert not t.is_alive()


# ------------------------------------------------------------------------------- bounded work per loop
def _array_flood(address, stop_ev, counter):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    payload = ("[" + ",".join(["0.123456789012345"] * 3600) + "]").encode()[:64000]
    payload = payload[:payload.rfind(b",")] + b"]"
    while not stop_ev.is_set():
        try:
            s.sendto(payload, address)
            counter[0] += 1
        except OSError:
            pass
    s.close()


def test_a_flood_of_large_arrays_never_holds_off_the_watchdog_or_the_signal(boats, tmp_path, ctl):
    px, t = start(boats, tmp_path, watchdog_periods=0.2)  # 0.3 s at the design's 1.5 s period
    ev, n = threading.Event(), [0]
    fl = threading.Thread(target=_array_flood, args=(px.address, ev, n), daemon=True)
    fl.start()
    try:
        w0 = px.stats["watchdog"]
        assert wait_for(lambda: px.stats["watchdog"] >= w0 + 3, timeout=3), px.stats  # it keeps firing
        t0 = time.monotonic()
        before = len(boats[1].got)
        px.shutdown("SIGTERM (test)")
        assert wait_for(lambda: len(boats[1].got) > before, timeout=2)  # the stop goes out under the flood
        assert time.monotonic() - t0 < 2
    finally:
        ev.set()
        fl.join(2)
        t.join(15)
    assert n[0] > 50


# ------------------------------------------------------------------------------------------ one writer
def test_a_second_writer_is_refused_and_writes_nothing(tmp_path):
    path = tmp_path / "one.jsonl"
    first = AuditLog(path)
    first.write({"type": "event", "event": "first"})
    size = path.stat().st_size
    with pytest.raises(AuditLocked, match="locked by another writer"):
        AuditLog(path)
    assert path.stat().st_size == size
    first.close()
    AuditLog(path).close()  # free again once the first is closed


def test_a_second_guard_serve_exits_2_writes_and_sends_nothing(boats, tmp_path):
    path = tmp_path / "held.jsonl"
    holder = AuditLog(path)
    holder.write({"type": "event", "event": "the running proxy"})
    size = path.stat().st_size
    bt = tmp_path / "boats.toml"
    bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{b.address[1]}"\n' for i, b in boats.items()))
    cfg = tmp_path / "lat.txt"
    cfg.write_text("##\n##\n")
    p = subprocess.run([sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg), "--boats",
                        str(bt), "--listen", "127.0.0.1:0", "--audit-log", str(path), "--resume-from-log"],
                       capture_output=True, text=True, timeout=60)
    time.sleep(0.2)
    holder.close()
    assert p.returncode == 2 and "locked by another writer" in p.stderr
    assert all(b.got == [] for b in boats.values())  # nothing sent
    assert read_audit(path).records[0]["event"] == "the running proxy"
    assert len([r for r in read_audit(path).records if r.get("type") != "close"]) == 1  # nothing written
    assert path.stat().st_size > size  # only the holder's own close record


def test_a_deleted_log_is_reopened_and_a_missing_one_fails_closed(tmp_path):
    path = tmp_path / "gone.jsonl"
    g = Guard(LAT, audit_log=path, transition="synchronized")
    assert g.check(cmd([0.5] * 4)).verdict == "pass"
    os.unlink(path)
    d = g.check(cmd([0.6] * 4))
    assert d.verdict == "pass" and d.logged  # a new file at the path
    recs = read_audit(path).records
    assert recs[0]["event"] == "log_replaced" and recs[1]["cycle"] == 2
    # replaced by another file (moved into place): detected by its inode as well
    other = tmp_path / "other.jsonl"
    other.write_text("")
    os.replace(other, path)
    assert g.check(cmd([0.7] * 4)).logged
    assert read_audit(path).records[0]["event"] == "log_replaced"
    # the path cannot be opened again: every decision fails closed (the stop plan, not logged)
    os.unlink(path)
    os.mkdir(path)
    d = g.check(cmd([0.8] * 4))
    assert d.verdict == "rejected" and d.logged is False and "stop plan" in d.reasons[-1]
    assert all(b["amplitude"] == 0.0 for b in d.command["boats"])
    os.rmdir(path)
    d = g.check(cmd([0.5] * 4))
    assert d.logged and d.verdict == "pass"


# ------------------------------------------------------------------------------------------- addresses
def test_an_unresolvable_boat_is_refused_at_start(boats):
    g = Guard(LAT, transition="synchronized")
    addrs = {i: b.address for i, b in boats.items()}
    addrs[4] = ("no-such-boat.invalid", 5005)
    with pytest.raises(ValueError, match="boat 4 host 'no-such-boat.invalid' cannot be resolved"):
        GuardProxy(g, addrs)


def test_a_boat_at_the_proxys_own_address_is_refused(boats):
    g = Guard(LAT, transition="synchronized")
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    addrs = {i: b.address for i, b in boats.items()}
    addrs[2] = ("127.0.0.1", port)
    with pytest.raises(ValueError, match="boat 2's address .* own"):
        GuardProxy(g, addrs, listen=("127.0.0.1", port))


def test_the_cli_refuses_an_unresolvable_boat_with_exit_2(tmp_path, capsys):
    from modboat_verify.cli import main

    bt = tmp_path / "boats.toml"
    bt.write_text('[boats]\n1 = "127.0.0.1:47001"\n2 = "no-such-boat.invalid:47002"\n')
    cfg = tmp_path / "lat.txt"
    cfg.write_text("##\n")
    log = tmp_path / "a.jsonl"
    rc = main(["guard", "serve", "--config", str(cfg), "--boats", str(bt), "--listen", "127.0.0.1:0",
               "--audit-log", str(log)])
    assert rc == 2 and "no-such-boat.invalid" in capsys.readouterr().err
    assert not log.exists()  # nothing written


def _ipv6_loopback() -> bool:
    try:
        s = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        s.bind(("::1", 0))
        s.close()
        return True
    except OSError:
        return False


@pytest.mark.skipif(not _ipv6_loopback(), reason="no IPv6 loopback on this machine")
def test_ipv6_listen_allow_and_boats():
    class Boat6(FakeBoat):
        def __init__(self):
            self.sock = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
            self.sock.bind(("::1", 0))
            self.sock.settimeout(0.05)
            self.got, self._run = [], True
            self.t = threading.Thread(target=self._loop, daemon=True)
            self.t.start()

    bs = {i: Boat6() for i in LAT.ids}
    try:
        g = Guard(LAT, transition="synchronized")
        px = GuardProxy(g, {i: b.address[:2] for i, b in bs.items()}, listen=("::1", 0), allow=["::1"], reply=True)
        t = px.run_in_thread()
        c6 = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        c6.bind(("::1", 0))
        c6.settimeout(2)
        c6.sendto(enc(dict(cmd([0.5] * 4), seq=1)), px.address[:2])
        assert json.loads(c6.recvfrom(65536)[0])["verdict"] == "pass"
        assert wait_for(lambda: all(b.got and b.got[-1][1]["amplitude"] == 0.5 for b in bs.values()))
        c6.close()
        stop(px, t)
    finally:
        for b in bs.values():
            b.close()


# ------------------------------------------------------------------------------------------------- seq
def test_an_absurd_seq_never_locks_the_controller_out_and_an_epoch_restarts(boats, tmp_path, ctl):
    px, t = start(boats, tmp_path, reply=True)
    try:
        def send(amp, **k):
            ctl.sendto(enc(dict(cmd([amp] * 4), **k)), px.address)

        send(0.5, seq=3)
        assert json.loads(ctl.recvfrom(65536)[0])["seq"] == 3
        send(0.6, seq=2**63 - 1)  # beyond the window: dropped, not remembered
        send(0.7, seq=4)
        r = json.loads(ctl.recvfrom(65536)[0])
        assert r["seq"] == 4 and r["verdict"] == "pass"
        send(0.8, seq=3)  # a replay: dropped
        send(0.9, seq=0, epoch=1)  # the controller restarted its sequence
        r = json.loads(ctl.recvfrom(65536)[0])
        assert (r["epoch"], r["seq"]) == (1, 0)
        send(0.4, seq=10)  # the old epoch: a replay now
        send(0.3, seq=1, epoch=2 + SEQ_WINDOW)  # an absurd epoch: dropped
        send(0.35, seq=1, epoch=1)
        r = json.loads(ctl.recvfrom(65536)[0])
        assert (r["epoch"], r["seq"]) == (1, 1)
    finally:
        stop(px, t)
    totals = px.drop_totals
    assert totals["seq beyond the window"] == 2 and totals["replayed or reordered (seq)"] == 2
    assert all(0.6 not in b.amps() and 0.8 not in b.amps() and 0.4 not in b.amps() for b in boats.values())


# ----------------------------------------------------------------------------------------------- replies
def test_replies_never_exceed_the_request_and_never_go_to_a_boat(boats, tmp_path, ctl):
    px, t = start(boats, tmp_path, reply=True)
    try:
        for data in (b"{}", b'{"period_s": 1.5}', enc(cmd([0.5] * 4)), b'{"boats": 1, "x": ' + b"1" * 40 + b"}"):
            ctl.sendto(data, px.address)
            try:
                reply = ctl.recvfrom(65536)[0]
            except socket.timeout:
                reply = b""
            assert len(reply) <= len(data), (data, reply)
        # a boat's own socket is on the allowed host: its datagram is decided, but never answered
        boats[1].sock.sendto(enc(cmd([0.6] * 4)), px.address)
        assert wait_for(lambda: px.stats["decisions"] == 5)
        time.sleep(0.2)
        assert not any("verdict" in m for _, m in boats[1].got)
    finally:
        stop(px, t)


# ------------------------------------------------------------------------------------- the log's input
def test_the_log_keeps_the_input_as_received(boats, tmp_path, ctl):
    px, t = start(boats, tmp_path)
    texts = ['{"period_s": NaN, "boats": []}',
             '{"period_s": 1.5, "period_s": 2.0, "boats": [{"id": 1, "phi0": 0, "amplitude": 0.5}]}']
    try:
        for k, x in enumerate(texts, start=1):
            ctl.sendto(x.encode(), px.address)
            assert wait_for(lambda: px.stats["decisions"] == k)  # one at a time: latest wins otherwise
    finally:
        stop(px, t)
    recs = [r for r in read_audit(tmp_path / "audit.jsonl").decisions if r["origin"] == "controller"]
    assert [r["input_received"] for r in recs] == texts


def test_rejected_commands_full_records_are_rate_limited(boats, tmp_path, ctl):
    px, t = start(boats, tmp_path)
    big = json.dumps({"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 0.5}], "pad": "x" * 50000})
    try:
        for k in range(60):
            ctl.sendto(big.encode(), px.address)
            time.sleep(0.002)
        assert wait_for(lambda: px.stats["decisions"] + px.drop_totals.get("superseded by a newer command", 0)
                        + px.drop_totals.get("stale", 0) == 60, timeout=10)
        elapsed = 1.0 + 60 * 0.004
    finally:
        stop(px, t)
    recs = [r for r in read_audit(tmp_path / "audit.jsonl").decisions if r["verdict"] == "rejected"
            and r["origin"] == "controller"]
    full = [r for r in recs if isinstance(r["input"], dict)]
    assert len(recs) == px.stats["decisions"]  # every rejection has its record
    assert len(full) <= 10 * math.ceil(elapsed) + 10
    assert all(r["input"].startswith("<input not recorded: more than 10") for r in recs if r not in full)


# --------------------------------------------------------------------------------------------- start-up
def test_the_last_released_commands_are_read_from_the_end(tmp_path):
    path = tmp_path / "long.jsonl"
    other = {"type": "open", "ids": [9]}
    lines = [json.dumps(other)] + [json.dumps({"type": "decision", "released": cmd([0.1] * 4)})] * 3
    lines.append(json.dumps({"type": "open", "ids": [1, 2, 3, 4]}))
    for k in range(100_000):
        lines.append(json.dumps({"type": "decision", "cycle": k, "released": "output",
                                 "output": cmd([round(1e-5 * k, 6)] * 4)}))
    lines.append(json.dumps({"type": "event", "event": "dropped"}))
    path.write_text("\n".join(lines) + "\n" + '{"type": "decision", "torn')
    got = last_released(path, [1, 2, 3, 4], 2)
    assert [g["boats"][0]["amplitude"] for g in got] == [round(1e-5 * 99_998, 6), round(1e-5 * 99_999, 6)]
    # another configuration's session ends the search: only what came after it counts
    short = tmp_path / "short.jsonl"
    short.write_text("\n".join(lines[:5] + lines[5:6]) + "\n")
    assert len(last_released(short, [1, 2, 3, 4], 2)) == 1
    assert last_released(short, [9], 2) == []  # the newer session for 1..4 ends the search for 9
    assert last_released(tmp_path / "missing.jsonl", [1, 2, 3, 4], 2) is None  # a fresh install


def test_the_summarys_latency_includes_each_records_own_write(tmp_path):
    from modboat_verify.runtime.audit import summarize

    slow = []

    def writer(fd, data):  # a disk that takes 50 ms per write: the summary's latency must show it
        time.sleep(0.05)
        slow.append(len(data))
        return os.write(fd, data)

    log = AuditLog(tmp_path / "w.jsonl", writer=writer, fsync=False)
    g = Guard(LAT, audit_log=log, transition="synchronized")
    for a in (0.5, 0.6, 0.7):
        g.check(cmd([a] * 4))
    g.close()
    log.close()
    recs = read_audit(tmp_path / "w.jsonl").decisions
    assert all(r["latency_s"] < 0.05 for r in recs)  # a record cannot hold its own write ...
    assert all(r["previous_write_s"] >= 0.05 for r in recs[1:])  # ... the next one carries it
    lat = summarize(tmp_path / "w.jsonl")["latency_s"]
    assert lat["p50"] >= 0.05  # the first two decisions' latencies include their writes
