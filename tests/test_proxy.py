"""The UDP proxy on real loopback sockets, with fake boats that record what they receive."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from modboat_verify import Lattice, TailDesign
from modboat_verify.runtime.audit import read_audit
from modboat_verify.runtime.guard import Guard
from modboat_verify.runtime.proxy import GuardProxy, format_boat_message, load_boats, parse_address
from _udp import controller_socket, fake_boats, wait_for  # tests/_udp.py: loopback endpoints

PI = math.pi
LAT = Lattice.from_ascii("##\n##")  # boats 1, 2 front; 3, 4 rear


def cmd(amps, phis=None, period=1.5):
    phis = phis or [0.0] * len(amps)
    return {"period_s": period, "boats": [{"id": i + 1, "phi0": p, "amplitude": a}
                                          for i, (p, a) in enumerate(zip(phis, amps))]}





@pytest.fixture
def boats():
    with fake_boats(LAT.ids) as bs:
        yield bs


@pytest.fixture
def controller():
    with controller_socket() as s:
        yield s


#: a design whose admissible periods are short, for watchdog tests that must not wait seconds
FAST = TailDesign.modboat().replace(waveform={"period_s": 0.05, "period_min_s": 0.05, "period_max_s": 0.1})


def start(boats, tmp_path, **kw):
    g = Guard(LAT, kw.pop("design", None), audit_log=tmp_path / "audit.jsonl", observe=kw.pop("observe", False),
              mode=kw.pop("mode", "reject"), transition=kw.pop("transition", "synchronized"))
    px = GuardProxy(g, {i: b.address for i, b in boats.items()}, **kw)
    t = px.run_in_thread()
    return px, t


def stop(px, t):
    px.shutdown("test over")
    t.join(5)
    assert not t.is_alive()


def amps_of(boats, cycle):
    return {i: m["amplitude"] for i, b in boats.items() for _, m in b.got if m["cycle"] == cycle}


def test_session_of_valid_commands(boats, controller, tmp_path):
    px, t = start(boats, tmp_path)
    seq = [cmd([0.5, 0.6, 0.7, 0.8]), cmd([1.0, 1.0, 1.2, 1.2]), cmd([0.9, 0.9, 0.9, 0.9], [PI] * 4)]
    for k, c in enumerate(seq, start=1):
        controller.sendto(json.dumps(c).encode(), px.address)
        assert wait_for(lambda: all(any(m["cycle"] == k for _, m in b.got) for b in boats.values()))
    stop(px, t)
    for k, c in enumerate(seq, start=1):
        assert amps_of(boats, k) == {b["id"]: b["amplitude"] for b in c["boats"]}
    msg = boats[3].got[2][1]
    assert msg == {"id": 3, "session": px.session, "cycle": 3, "period_s": 1.5, "phi0": PI, "amplitude": 0.9}
    # shutdown released the safe stop on the last centrelines (each boat's listener thread may still be reading
    # it off its socket), and the log was closed cleanly
    assert wait_for(lambda: all(b.got[-1][1]["amplitude"] == 0.0 and b.got[-1][1]["phi0"] == PI
                                for b in boats.values()))
    c = read_audit(tmp_path / "audit.jsonl")
    assert [d["verdict"] for d in c.decisions] == ["pass", "pass", "pass", "stopped"]
    assert c.records[-1]["type"] == "close" and c.torn is None


def test_hazard_never_reaches_the_boats(boats, controller, tmp_path):
    px, t = start(boats, tmp_path)
    controller.sendto(json.dumps(cmd([1.0, 1.0, 1.0, 1.0])).encode(), px.address)
    assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()))  # latest wins: one at a time
    hazard = cmd([0.6, 1.0, 2.5, 1.0])  # boat 3 behind boat 1 at about 4x its amplitude
    controller.sendto(json.dumps(hazard).encode(), px.address)
    assert wait_for(lambda: all(len(b.got) >= 2 for b in boats.values()))
    stop(px, t)
    assert all(m["amplitude"] != 2.5 for b in boats.values() for _, m in b.got)
    assert amps_of(boats, 2) == {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}
    rec = read_audit(tmp_path / "audit.jsonl").decisions[1]
    assert rec["verdict"] == "rejected" and "vertical pair (1, 3)" in rec["reasons"][0]


def test_repair_mode_sends_the_repaired_command(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, mode="repair")
    controller.sendto(json.dumps(cmd([0.6, 1.0, 2.5, 1.0])).encode(), px.address)
    assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()))
    stop(px, t)
    a = amps_of(boats, 1)
    assert a[2] == 1.0 and a[4] == 1.0 and 0.0 <= a[3] < 2.5


def test_garbage_and_oversized_datagrams_dropped(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, max_bytes=2000)
    bad = [b"\xff\xfe not utf-8", b"{not json", b"", b"[1, 2", json.dumps(cmd([1.0] * 4)).encode() + b" " * 3000]
    for d in bad:
        controller.sendto(d, px.address)
    controller.sendto(json.dumps(cmd([0.4] * 4)).encode(), px.address)  # the proxy still works afterwards
    assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()))
    stop(px, t)
    assert amps_of(boats, 1) == {1: 0.4, 2: 0.4, 3: 0.4, 4: 0.4}
    ev = [r for r in read_audit(tmp_path / "audit.jsonl").records if r["type"] == "event" and r["event"] == "dropped"]
    counts = {}
    for e in ev:  # aggregate records: counts by reason, the first example of each
        for k, v in e["counts"].items():
            counts[k] = counts.get(k, 0) + v
    # what does not begin with "{" is not parsed at all (a flood of 64 kB arrays costs nothing)
    assert counts == {"not UTF-8": 1, "not JSON": 1, "not a JSON object": 2, "oversized": 1}
    assert any("> max 2000" in e["examples"].get("oversized", {}).get("detail", "") for e in ev)


def test_valid_json_but_malformed_command_is_rejected_and_stops(boats, controller, tmp_path):
    px, t = start(boats, tmp_path)
    controller.sendto(json.dumps(cmd([1.0, 1.0, 1.0, 1.0], [PI] * 4)).encode(), px.address)
    assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()))
    controller.sendto(json.dumps({"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": float("nan")}]})
                      .encode(), px.address)  # json.dumps writes NaN; the guard must refuse it
    assert wait_for(lambda: all(len(b.got) >= 2 for b in boats.values()))
    stop(px, t)
    assert amps_of(boats, 2) == {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}
    assert all(m["phi0"] == PI for b in boats.values() for _, m in b.got if m["cycle"] == 2)


def test_foreign_sender_not_heard(boats, tmp_path):
    px, t = start(boats, tmp_path)
    foreign = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    foreign.bind(("127.0.0.2", 0))  # another loopback address: not on the allowlist
    foreign.sendto(json.dumps(cmd([1.0] * 4)).encode(), px.address)
    foreign.close()
    assert wait_for(lambda: px.drop_totals.get("foreign sender") == 1)
    stop(px, t)
    assert all(m["amplitude"] == 0.0 for b in boats.values() for _, m in b.got)  # only the shutdown stop
    ev = [r for r in read_audit(tmp_path / "audit.jsonl").records if r["type"] == "event"]
    assert ev[0]["counts"] == {"foreign sender": 1}
    assert ev[0]["examples"]["foreign sender"]["sender"].startswith("127.0.0.2:")


def test_silent_controller_triggers_watchdog(boats, controller, tmp_path):
    period = 0.05
    px, t = start(boats, tmp_path, watchdog_periods=2, design=FAST)
    controller.sendto(json.dumps(cmd([1.0] * 4, period=period)).encode(), px.address)
    assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()))
    t_cmd = boats[1].got[0][0]
    assert wait_for(lambda: all(len(b.got) >= 2 for b in boats.values()), timeout=2)
    t_stop = boats[1].got[1][0]
    stop(px, t)
    assert boats[1].got[1][1]["amplitude"] == 0.0
    assert 2 * period * 0.9 <= t_stop - t_cmd <= 2 * period + 0.5
    d = read_audit(tmp_path / "audit.jsonl").decisions
    assert d[1]["verdict"] == "stopped" and d[1]["origin"] == "watchdog"


def test_observe_mode_forwards_unchanged_and_never_stops(boats, controller, tmp_path):
    px, t = start(boats, tmp_path, observe=True, watchdog_periods=1, design=FAST)
    controller.sendto(json.dumps(cmd([0.5] * 4, period=0.05)).encode(), px.address)
    assert wait_for(lambda: all(len(b.got) >= 1 for b in boats.values()))
    hazard = cmd([0.6, 1.0, 2.5, 1.0], period=0.05)
    controller.sendto(json.dumps(hazard).encode(), px.address)
    assert wait_for(lambda: all(len(b.got) >= 2 for b in boats.values()))
    time.sleep(0.2)  # several watchdog periods
    stop(px, t)
    assert amps_of(boats, 2) == {1: 0.6, 2: 1.0, 3: 2.5, 4: 1.0}
    assert all(len(b.got) == 2 for b in boats.values())  # no watchdog or shutdown stop was sent
    c = read_audit(tmp_path / "audit.jsonl")
    assert c.decisions[1]["verdict"] == "rejected" and c.decisions[1]["observe"] is True
    assert any(r.get("event") == "watchdog" for r in c.records)


def test_formatter_is_replaceable(boats, controller, tmp_path):
    def csv(boat, *, period_s, cycle, session):
        return f"{boat['id']},{boat['phi0']:.4f},{boat['amplitude']:.4f}".encode()

    got = []
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2)
    g = Guard(LAT, transition="synchronized")
    px = GuardProxy(g, {i: sock.getsockname() for i in LAT.ids}, formatter=csv)
    t = px.run_in_thread()
    controller.sendto(json.dumps(cmd([0.5] * 4)).encode(), px.address)
    for _ in range(4):
        got.append(sock.recvfrom(100)[0])
    stop(px, t)
    sock.close()
    assert sorted(got) == [b"1,0.0000,0.5000", b"2,0.0000,0.5000", b"3,0.0000,0.5000", b"4,0.0000,0.5000"]


def test_boats_file_and_address_validation(tmp_path):
    p = tmp_path / "b.toml"
    p.write_text('[boats]\n1 = "127.0.0.1:7001"\n2 = "127.0.0.1:7002"\n')
    lat2 = Lattice.from_ascii("##")
    assert load_boats(p, lat2) == {1: ("127.0.0.1", 7001), 2: ("127.0.0.1", 7002)}
    with pytest.raises(ValueError, match=r"no address for boats \[3, 4\]"):
        load_boats(p, LAT)
    p.write_text('[boats]\n1 = "127.0.0.1:7001"\n2 = "127.0.0.1:7002"\n9 = "127.0.0.1:1"\n')
    with pytest.raises(ValueError, match=r"\[9\] that are not in"):
        load_boats(p, lat2)
    p.write_text('[boats]\n1 = "127.0.0.1"\n')
    with pytest.raises(ValueError, match="host:port"):
        load_boats(p, lat2)
    p.write_text('[boat]\n1 = "127.0.0.1:1"\n')
    with pytest.raises(ValueError, match="unknown table"):
        load_boats(p, lat2)
    with pytest.raises(ValueError, match="port"):
        parse_address("localhost:99999")
    assert format_boat_message({"id": 1, "phi0": 0.0, "amplitude": 0.5}, period_s=1.5, cycle=2, session="s")


def test_example_boats_file_matches_L():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    b = load_boats(os.path.join(root, "geometry", "boats-example.toml"), Lattice.from_file("L"))
    assert sorted(b) == [1, 2, 3, 4, 5]


# ---------------------------------------------------------------------------------------------- a real process
def _spawn(tmp_path, boats, *extra):
    bt = tmp_path / "boats.toml"
    bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{b.address[1]}"\n' for i, b in boats.items()))
    cfg = tmp_path / "square.txt"
    cfg.write_text("##\n##\n")
    log = tmp_path / "proc.jsonl"
    p = subprocess.Popen(
        [sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg), "--boats", str(bt),
         "--listen", "127.0.0.1:0", "--audit-log", str(log), *extra],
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
        if "listening on" in line:
            port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
            break
    assert port, "".join(lines)
    threading.Thread(target=lambda: [lines.append(x) for x in p.stderr], daemon=True).start()
    return p, port, log, lines


@pytest.mark.slow
def test_sigkill_mid_run_leaves_a_complete_log(boats, controller, tmp_path):
    p, port, log, _ = _spawn(tmp_path, boats)
    try:
        k = 0
        while len(boats[4].got) < 40 and k < 2000:
            a = 0.3 + 0.01 * (k % 50)
            controller.sendto(json.dumps(cmd([a, a, a, a])).encode(), ("127.0.0.1", port))
            k += 1
            time.sleep(0.002)
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    time.sleep(0.1)
    c = read_audit(log)
    assert c.corrupt == []
    by_cycle = {d["cycle"]: d for d in c.decisions}
    released = {}
    for i, b in boats.items():
        for _, m in b.got:
            released.setdefault(m["cycle"], {})[i] = m["amplitude"]
    assert len(released) >= 40
    assert 0 not in released  # nothing unchecked before the guard is ready (without --resume-from-log: nothing)
    for cyc, amps in released.items():  # every command a boat received has its record
        rec = by_cycle[cyc]
        out = rec["output"] if rec["released"] == "output" else rec["released"]
        assert {b["id"]: b["amplitude"] for b in out["boats"] if b["id"] in amps} == amps
    assert c.records[-1]["type"] != "close"  # killed: no clean close


@pytest.mark.slow
def test_sigterm_sends_stop_and_closes_log(boats, controller, tmp_path):
    p, port, log, lines = _spawn(tmp_path, boats, "--observe")
    try:
        assert any("OBSERVE MODE" in x for x in lines)  # announced before it listens
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(10)
    p2, port2, log2, _ = _spawn(tmp_path, boats, "--transition", "synchronized")
    controller.sendto(json.dumps(cmd([1.0, 1.0, 1.0, 1.0], [PI] * 4)).encode(), ("127.0.0.1", port2))
    assert wait_for(lambda: all(b.got and b.got[-1][1]["amplitude"] == 1.0 for b in boats.values()))
    n = len(boats[1].got)
    p2.send_signal(signal.SIGTERM)
    assert p2.wait(10) == 0
    assert wait_for(lambda: all(len(b.got) > n for b in boats.values()))
    assert all(b.got[-1][1]["amplitude"] == 0.0 and b.got[-1][1]["phi0"] == PI for b in boats.values())
    c = read_audit(log2)
    assert c.records[-1]["type"] == "close"
    assert c.decisions[-1]["origin"] == "shutdown" and "SIGTERM" in c.decisions[-1]["reasons"][0]


def test_cli_rejects_bad_boats_file(tmp_path):
    from modboat_verify.cli import main

    bt = tmp_path / "boats.toml"
    bt.write_text('[boats]\n1 = "127.0.0.1:1"\n')
    assert main(["guard", "serve", "--config", "L", "--boats", str(bt), "--listen", "127.0.0.1:0"]) == 2


def test_resume_from_log_starts_from_the_last_released_command(tmp_path):
    from modboat_verify.commands.guard import _last_released

    p = tmp_path / "r.jsonl"
    g = Guard(LAT, audit_log=p, transition="synchronized")
    g.check(cmd([1.0, 1.0, 1.0, 1.0], [PI] * 4))
    g.check(cmd([0.6, 1.0, 2.5, 1.0]))  # rejected: the stop on the pi centrelines is what went out
    g.close()
    last = _last_released(p, LAT)
    assert last == cmd([0.0, 0.0, 0.0, 0.0], [PI] * 4)
    g2 = Guard(LAT, initial=last)
    assert g2.previous == last and list(g2.previous_boundary) == [PI] * 4


def test_send_spread_is_measured_per_cycle_and_warned_above_a_tenth_of_the_declared_skew(boats, controller, tmp_path,
                                                                                         caplog):
    """The proxy logs the time between its first and last send of a cycle; a formatter that stalls makes it warn."""
    import logging
    import time as _time

    def slow(boat, **kw):  # each send 2 ms late: 6 ms from the first to the fourth boat > 10 ms / 10
        _time.sleep(0.002)
        return json.dumps({"id": boat["id"], "cycle": kw["cycle"], "amplitude": boat["amplitude"]}).encode()

    design = TailDesign.modboat()  # declares start_skew_s = 10 ms
    with caplog.at_level(logging.WARNING, logger="modboat_verify.runtime.proxy"):
        px, t = start(boats, tmp_path, design=design, transition="phase-locked", formatter=slow)
        controller.sendto(json.dumps(cmd([0.5, 0.6, 0.7, 0.8])).encode(), px.address)
        assert wait_for(lambda: all(b.got for b in boats.values()))
        stop(px, t)
    assert px.stats["send_spread_max_s"] >= 0.004
    assert px.stats["send_spread_warnings"] >= 1
    assert any("more than a tenth of the declared start skew" in r.getMessage() for r in caplog.records)
