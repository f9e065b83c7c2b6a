"""Runtime guard latency: ``Guard.check`` (warm) by lattice size, and the UDP proxy round trip.

Targets: ``check`` p99 <= 50 us for 3 x 3, <= 5 ms for 30 x 30, linear in the number of
pairs; proxy round trip on loopback <= 1 ms p99 at 100 commands/s.  The proxy's reliability goals
(``bench_goals``): 100 commands/s with fsync for 30 s all delivered with p99 <= 15 ms; 1000/s without
fsync, none decided after waiting longer than the freshness bound and the superseded ones counted in
the log; 10/s under 10k/s foreign plus 10k/s allowed-host garbage, >= 99 % delivered with p99 <= 20 ms;
memory flat at 100/s (slope of the resident set over the second half of a 3-minute run).

Run-time assurance goals (``bench_assurance``, ``--assurance``): decision p99 with the stop plan
<= 200 us for 3 x 3; no state the guard released in 10,000 random controller and random commands
lacks a stop plan; the watchdog fires within K T + 100 ms and SIGTERM's first stop-plan command is
sent within 100 ms, under 20k/s foreign garbage, 20k/s allowed-host garbage and 300/s 64 kB arrays;
the last released commands of a 100,000-record log are read in well under 1 s with flat memory.

Run: ``python benchmarks/bench_guard.py [--quick] [--goals-only | --assurance | --decision]``
(``--decision``: only the decision time with the stop plan, 3 x 3 and L).

Prints tables; timings are wall clock on
this machine, so other load shows up in the tails.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from modboat_verify import Lattice, TailDesign
from modboat_verify.model.controller import command_for_wrench
from modboat_verify.runtime.guard import Guard

DESIGN = TailDesign.modboat()


def square(n: int) -> Lattice:
    return Lattice.from_cells([(c, r) for c in range(n) for r in range(n)], name=f"{n}x{n}")


def controller_commands(lat: Lattice, count: int, seed: int) -> list[dict]:
    """What the paper's allocation produces for a random walk of wrenches (surge and yaw), dict form."""
    rng = np.random.default_rng(seed)
    n = lat.n
    f, tau = 0.02 * n, 0.0
    out = []
    for _ in range(count):
        f = float(np.clip(f + rng.normal(0, 0.01 * n), -0.05 * n, 0.05 * n))
        tau = float(np.clip(tau + rng.normal(0, 0.002 * n), -0.01 * n, 0.01 * n))
        out.append(command_for_wrench(lat, DESIGN, (f, tau)).to_dict())
    return out


def pct(ts) -> tuple[float, float, float]:
    a = np.asarray(ts) * 1e6
    return float(np.percentile(a, 50)), float(np.percentile(a, 99)), float(a.max())


def bench_check(sizes, count: int) -> None:
    print("guard.check, warm, no audit log (us): wall clock, and CPU time of the calling thread (which")
    print("leaves out time slices lost to other processes)")
    print(f"{'lattice':>8} {'pairs':>6} {'commands':>16} {'p50':>9} {'p99':>9} {'max':>9} {'cpu p50':>9} "
          f"{'cpu p99':>9} {'cpu p99/pair':>12} verdicts")
    for n in sizes:
        lat = square(n)
        g = Guard(lat, transition="synchronized")  # the figures the README states; bench_motor_models for the others
        cmds = controller_commands(lat, count + 20, seed=n)
        for label, seq in (("controller walk", cmds), ("repeated", [cmds[0]] * (count + 20))):
            ts, cpu, verdicts = [], [], {}
            for c in seq:
                c0 = time.thread_time()
                t0 = time.perf_counter()
                d = g.check(c)
                ts.append(time.perf_counter() - t0)
                cpu.append(time.thread_time() - c0)
                verdicts[d.verdict] = verdicts.get(d.verdict, 0) + 1
            p50, p99, mx = pct(ts[20:])
            c50, c99, _ = pct(cpu[20:])
            print(f"{lat.name:>8} {len(g.pairs):>6} {label:>16} {p50:9.1f} {p99:9.1f} {mx:9.1f} {c50:9.1f} "
                  f"{c99:9.1f} {c99 / max(1, len(g.pairs)):12.3f} {verdicts}")
    lat = square(3)
    with tempfile.TemporaryDirectory() as tmp:
        for fsync in (True, False):
            from modboat_verify.runtime.audit import AuditLog

            log = AuditLog(Path(tmp) / f"a{fsync}.jsonl", fsync=fsync)
            g = Guard(lat, audit_log=log)
            ts = []
            for c in controller_commands(lat, count + 20, seed=1):
                t0 = time.perf_counter()
                g.check(c)
                ts.append(time.perf_counter() - t0)
            log.close()
            p50, p99, mx = pct(ts[20:])
            print(f"{'3x3':>8} {len(g.pairs):>6} {'with audit log':>16} {p50:9.1f} {p99:9.1f} {mx:9.1f}   fsync={fsync}")


def bench_motor_models(count: int) -> None:
    """Guard.check on the 3 x 3 lattice under each motor model, repair mode (staging included)."""
    print("guard.check, 3 x 3, controller walk, repair mode, per motor model (us, wall clock)")
    lat = square(3)
    cmds = controller_commands(lat, count + 20, seed=3)
    for model in ("synchronized", "equal-speed", "independent"):
        g = Guard(lat, transition=model, mode="repair")
        ts, verdicts = [], {}
        for c in cmds:
            t0 = time.perf_counter()
            d = g.check(c)
            ts.append(time.perf_counter() - t0)
            key = d.verdict + (" (staged)" if d.reasons and d.reasons[0].startswith("staged") else "")
            verdicts[key] = verdicts.get(key, 0) + 1
        p50, p99, mx = pct(ts[20:])
        print(f"{model:>14} p50 {p50:8.1f} p99 {p99:8.1f} max {mx:8.1f} {verdicts}")


def _spawn_proxy(tmp: Path, boat_socks, fsync: bool):
    import subprocess
    import sys

    cfg = tmp / "3x3.txt"
    cfg.write_text("###\n###\n###\n")
    bt = tmp / "boats.toml"
    bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{s.getsockname()[1]}"\n' for i, s in boat_socks.items()))
    argv = [sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg), "--boats", str(bt),
            "--listen", "127.0.0.1:0", "--audit-log", str(tmp / "audit.jsonl"), "--watchdog-periods", "100"]
    if not fsync:
        argv.append("--no-fsync")
    p = subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    for line in p.stderr:
        if "listening on" in line:
            port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
            threading.Thread(target=lambda: [None for _ in p.stderr], daemon=True).start()
            return p, port
    raise RuntimeError("the proxy did not start")


def bench_proxy(count: int, rate_hz: float) -> None:
    """The proxy runs as its own process (``modboat-verify guard serve``), as in the tank; one thread
    here receives for all nine boats, the main thread sends at a fixed rate."""
    import select
    import signal

    print(f"\nproxy round trip on loopback, 3x3, {rate_hz:g} commands/s, proxy in its own process:")
    print("controller send -> the last of the 9 boats has its message (us)")
    lat = square(3)
    cmds = [json.dumps(c).encode() for c in controller_commands(lat, count, seed=7)]
    for fsync in (False, True):
        with tempfile.TemporaryDirectory() as tmp:
            socks = {i: socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for i in lat.ids}
            for s in socks.values():
                s.bind(("127.0.0.1", 0))
                s.setblocking(False)
            proc, port = _spawn_proxy(Path(tmp), socks, fsync)
            arrivals: dict[int, list[float]] = {}
            running = [True]

            def receive():
                while running[0]:
                    r, _, _ = select.select(list(socks.values()), [], [], 0.1)
                    now = time.perf_counter()
                    for s in r:
                        try:
                            data = s.recv(4096)
                        except BlockingIOError:
                            continue
                        arrivals.setdefault(json.loads(data)["cycle"], []).append(now)

            th = threading.Thread(target=receive, daemon=True)
            th.start()
            ctl = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sent = {}
            t_next = time.perf_counter() + 0.2
            for k, data in enumerate(cmds, start=1):
                while (left := t_next - time.perf_counter()) > 0:
                    time.sleep(left)
                sent[k] = time.perf_counter()
                ctl.sendto(data, ("127.0.0.1", port))
                t_next += 1.0 / rate_hz
            time.sleep(0.5)
            proc.send_signal(signal.SIGTERM)
            proc.wait(10)
            running[0] = False
            th.join(1)
            # cycle 0 is the plain stop sent before the guard is ready, cycle 1 the guard's start-up stop
            rt = [max(arrivals[k + 1]) - sent[k] for k in sent if len(arrivals.get(k + 1, ())) == lat.n]
            p50, p99, mx = pct(rt)
            print(f"  audit fsync={fsync!s:5}: p50 {p50:8.1f}  p99 {p99:8.1f}  max {mx:8.1f}  "
                  f"({len(rt)} of {len(sent)} commands complete)")


def bench_handle(count: int) -> None:
    """The proxy's own work per datagram (decode, check, audit write without fsync, nine sends)."""
    from modboat_verify.runtime.audit import AuditLog
    from modboat_verify.runtime.proxy import GuardProxy

    lat = square(3)
    with tempfile.TemporaryDirectory() as tmp:
        sinks = {i: socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for i in lat.ids}
        for s in sinks.values():
            s.bind(("127.0.0.1", 0))
        log = AuditLog(Path(tmp) / "a.jsonl", fsync=False)
        px = GuardProxy(Guard(lat, audit_log=log), {i: s.getsockname() for i, s in sinks.items()})
        ts, cpu = [], []
        for c in controller_commands(lat, count, seed=3):
            data = json.dumps(c).encode()
            c0 = time.thread_time()
            t0 = time.perf_counter()
            px.handle(data, ("127.0.0.1", 1))
            ts.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
            for s in sinks.values():
                s.recv(4096)
        px.close()
        for s in sinks.values():
            s.close()
    p50, p99, mx = pct(ts[20:])
    c50, c99, _ = pct(cpu[20:])
    print(f"\nproxy work per datagram, 3x3, in-process, no fsync (us): wall p50 {p50:.1f} p99 {p99:.1f}; "
          f"cpu p50 {c50:.1f} p99 {c99:.1f}")


# ---------------------------------------------------------------------------------------------- the proxy's goals
_FLOOD = """
import socket, sys, time
src, port, rate, dur, payload = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), sys.argv[5].encode()
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind((src, 0))
n, t0 = 0, time.monotonic()
while time.monotonic() - t0 < dur:
    for _ in range(20):
        try:
            s.sendto(payload, ("127.0.0.1", port))
            n += 1
        except OSError:
            pass
    ahead = n / rate - (time.monotonic() - t0)
    if ahead > 0:
        time.sleep(ahead)
print(n / (time.monotonic() - t0))
"""


class _Rig:
    """``guard serve`` (3 x 3) in its own process with ``--reply``; this process plays the nine boats and the
    controller (one receiving thread).  Commands carry ``seq``; replies map each seq to its cycle."""

    NICE = 0  # niceness of the proxy process (--proxy-nice); a deployment gives the proxy priority

    def __init__(self, tmp: Path, *extra: str, fsync: bool = True):
        import select
        import subprocess
        import sys

        self.lat = square(3)
        self.tmp = tmp
        self.socks = {i: socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for i in self.lat.ids}
        for s in self.socks.values():
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
        self.ctl = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.ctl.bind(("127.0.0.1", 0))
        self.ctl.setblocking(False)
        cfg = tmp / "3x3.txt"
        cfg.write_text("###\n###\n###\n")
        bt = tmp / "boats.toml"
        bt.write_text("[boats]\n" + "".join(f'{i} = "127.0.0.1:{s.getsockname()[1]}"\n' for i, s in self.socks.items()))
        self.log = tmp / "audit.jsonl"
        argv = [sys.executable, "-m", "modboat_verify", "guard", "serve", "--config", str(cfg), "--boats", str(bt),
                "--listen", "127.0.0.1:0", "--audit-log", str(self.log), "--watchdog-periods", "100", "--reply",
                *extra]
        if not fsync:
            argv.append("--no-fsync")
        nice = self.NICE
        self.proc = subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                                     preexec_fn=(lambda: os.setpriority(os.PRIO_PROCESS, 0, nice)) if nice else None)
        self.port = None
        for line in self.proc.stderr:
            if "listening on" in line:
                self.port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
                break
        if self.port is None:
            raise RuntimeError("the proxy did not start")
        threading.Thread(target=lambda: [None for _ in self.proc.stderr], daemon=True).start()
        self.arrivals: dict[int, list[float]] = {}
        self.replies: dict[int, dict] = {}
        self.sent: dict[int, float] = {}
        self._run = True
        all_socks = [*self.socks.values(), self.ctl]

        def receive():
            while self._run:
                r, _, _ = select.select(all_socks, [], [], 0.1)
                now = time.perf_counter()
                for s in r:
                    while True:
                        try:
                            data = s.recv(65536)
                        except BlockingIOError:
                            break
                        m = json.loads(data)
                        if s is self.ctl:
                            if "seq" in m:
                                self.replies[m["seq"]] = m
                        else:
                            self.arrivals.setdefault(m["cycle"], []).append(now)

        self.th = threading.Thread(target=receive, daemon=True)
        self.th.start()
        self.cmds = [json.loads(json.dumps(c)) for c in controller_commands(self.lat, 500, seed=11)]

    def send_at(self, rate_hz: float, seconds: float) -> None:
        addr = ("127.0.0.1", self.port)
        t_next = time.perf_counter() + 0.2
        for k in range(int(rate_hz * seconds)):
            while (left := t_next - time.perf_counter()) > 0:
                time.sleep(left)
            c = dict(self.cmds[k % len(self.cmds)])
            c["seq"] = k
            self.sent[k] = time.perf_counter()
            self.ctl.sendto(json.dumps(c).encode(), addr)
            t_next += 1.0 / rate_hz

    def delivered(self) -> list[float]:
        """Send -> last boat latency (s) of every command whose message reached all nine boats."""
        out = []
        for k, t in self.sent.items():
            r = self.replies.get(k)
            if r and r["verdict"] == "pass" and len(self.arrivals.get(r["cycle"], ())) == self.lat.n:
                out.append(max(self.arrivals[r["cycle"]]) - t)
        return out

    def rss_kb(self) -> int:
        for line in open(f"/proc/{self.proc.pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        return -1

    def close(self) -> dict:
        import signal

        time.sleep(0.5)
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(20)
        self._run = False
        self.th.join(1)
        from modboat_verify.runtime.audit import summarize

        return summarize(self.log)


def _ms(x: float) -> str:
    return f"{x * 1e3:.2f} ms"


def bench_goals(quick: bool, only=None) -> list[tuple[str, str, str]]:
    """The proxy's reliability goals; returns the rows of the table."""
    import subprocess
    import sys

    rows = []
    # 1. 100 valid commands/s with fsync, 30 s: every one delivered, p99 <= 15 ms
    if only is None or 1 in only:
        dur = 5.0 if quick else 30.0
        with tempfile.TemporaryDirectory() as tmp:
            rig = _Rig(Path(tmp), fsync=True)
            rig.send_at(100.0, dur)
            lat = rig.delivered()
            rig.close()
            p = np.percentile(lat, [50, 99]) if lat else [math.nan] * 2
            rows.append((f"100/s, fsync, {dur:g} s", "all delivered, p99 <= 15 ms",
                         f"{len(lat)} of {len(rig.sent)} delivered, p50 {_ms(p[0])}, p99 {_ms(p[1])}"))
    # 2. 1000/s without fsync: none released older than the freshness bound; superseded counted in the log
    if only is None or 2 in only:
        dur = 3.0 if quick else 10.0
        with tempfile.TemporaryDirectory() as tmp:
            rig = _Rig(Path(tmp), fsync=False)
            rig.send_at(1000.0, dur)
            time.sleep(0.5)
            waited = [r["waited_s"] for r in rig.replies.values()]
            ages = [min(rig.arrivals[r["cycle"]]) - rig.sent[k] for k, r in rig.replies.items() if r["cycle"] in rig.arrivals]
            s = rig.close()
            d = s["dropped"]
            sup, stale = d.get("superseded by a newer command", 0), d.get("stale", 0)
            decided = len(rig.replies)
            rows.append((f"1000/s, no fsync, {dur:g} s", "none older than the bound (150 ms); superseded counted",
                         f"{decided} decided, {sup} superseded and {stale} stale in the log "
                         f"(sum {decided + sup + stale} of {len(rig.sent)} sent); longest wait before a decision "
                         f"{_ms(max(waited))}, send -> first boat max {_ms(max(ages))}"))
    # 3. valid 10/s under 10k/s foreign garbage plus 10k/s allowed-host garbage: >= 99 % delivered, p99 <= 20 ms
    if only is None or 3 in only:
        dur = 5.0 if quick else 20.0
        with tempfile.TemporaryDirectory() as tmp:
            rig = _Rig(Path(tmp), fsync=True)
            floods = [subprocess.Popen([sys.executable, "-c", _FLOOD, src, str(rig.port), "10000", str(dur + 1), payload],
                                       stdout=subprocess.PIPE, text=True)
                      for src, payload in (("127.0.0.2", "foreign datagram"), ("127.0.0.1", "{garbage"))]
            time.sleep(0.5)
            rig.send_at(10.0, dur)
            rates = [float(f.communicate()[0] or "nan") for f in floods]
            lat = rig.delivered()
            s = rig.close()
            p = np.percentile(lat, [50, 99]) if lat else [math.nan] * 2
            agg = s["events"].get("dropped", 0)
            rows.append((f"10/s under floods, fsync, {dur:g} s", ">= 99 % delivered, p99 <= 20 ms",
                         f"{len(lat)} of {len(rig.sent)} delivered ({100 * len(lat) / len(rig.sent):.1f} %), "
                         f"p50 {_ms(p[0])}, p99 {_ms(p[1])}; floods sent {rates[0]:.0f}/s foreign + {rates[1]:.0f}/s "
                         f"garbage; {agg} aggregate drop records; of the valid commands "
                         f"{s['dropped'].get('stale', 0)} stale, {s['dropped'].get('superseded by a newer command', 0)} "
                         f"superseded, {len(rig.sent) - len(rig.replies)} without a reply"))
    # 4. memory at 100/s: flat (slope of the resident set over the second half of the run)
    if only is None or 4 in only:
        dur = 20.0 if quick else 180.0
        with tempfile.TemporaryDirectory() as tmp:
            rig = _Rig(Path(tmp), fsync=False)
            samples = []
            th = threading.Thread(target=rig.send_at, args=(100.0, dur), daemon=True)
            t0 = time.monotonic()
            th.start()
            while th.is_alive():
                samples.append((time.monotonic() - t0, rig.rss_kb()))
                time.sleep(1.0)
            rig.close()
            t = np.array([x for x, _ in samples])
            m = np.array([y for _, y in samples], dtype=float)
            half = t >= t[-1] / 2
            slope = np.polyfit(t[half], m[half], 1)[0] * 60.0 if half.sum() >= 3 else math.nan
            rows.append((f"memory at 100/s, {dur:g} s", "flat",
                         f"RSS {m[0] / 1024:.1f} -> {m[-1] / 1024:.1f} MB; slope over the second half "
                         f"{slope:+.1f} kB/min ({len(rig.sent)} commands)"))
    print(f"\nproxy goals (3 x 3, guard serve in its own process at niceness {_Rig.NICE}, loopback, --reply; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores):")
    w = max(len(r[0]) for r in rows)
    for what, goal, got in rows:
        print(f"  {what:<{w}} | goal: {goal}\n  {'':<{w}} | measured: {got}")
    return rows


def bench_decision(quick: bool) -> list[tuple[str, str, str]]:
    """Decision time with the stop plan (goal: p99 <= 200 us for 3 x 3), 3 x 3 and the paper's L.

    The controller's random walk, every command new (the plan memo never hits); the first 50 decisions
    are not counted.  Wall clock, and the calling thread's CPU time, which leaves out time slices lost to
    other processes.  The plan's search is timed around ``Guard._plan_from``; the one-step stop it tries
    first is checked in the same kernel call as the command itself, so that share is not in it.
    """
    rows = []
    for lat in (square(3), Lattice.from_file("L")):
        t0 = time.perf_counter()
        g = Guard(lat)
        built = time.perf_counter() - t0
        cmds = controller_commands(lat, 400 if quick else 2000, seed=5)
        for c in cmds[:50]:
            g.check(c)
        plan_from, spent = g._plan_from, [0.0]

        def timed(triple, plan_from=plan_from, spent=spent):
            t = time.perf_counter()
            try:
                return plan_from(triple)
            finally:
                spent[0] += time.perf_counter() - t

        g._plan_from = timed
        ts, tp, tc, verdicts = [], [], [], {}
        for c in cmds[50:]:
            spent[0] = 0.0
            c0 = time.thread_time()
            t0 = time.perf_counter()
            d = g.check(c)
            ts.append(time.perf_counter() - t0)
            tc.append(time.thread_time() - c0)
            tp.append(spent[0])
            verdicts[d.verdict] = verdicts.get(d.verdict, 0) + 1
        p50, p99, _ = pct(ts)
        c50, c99, _ = pct(tc)
        q50, q99, _ = pct(tp)
        goal = "p99 <= 200 us" if lat.n == 9 else "(the 3 x 3 goal, for comparison)"
        rows.append((f"decision with the stop plan, {lat.name}, controller walk", goal,
                     f"CPU p50 {c50:.1f} us, p99 {c99:.1f} us; wall p50 {p50:.1f} us, p99 {p99:.1f} us (of which "
                     f"the plan's search past the one-step stop p50 {q50:.1f} us, p99 {q99:.1f} us); {len(ts)} "
                     f"commands {verdicts}, design's "
                     f"{g.transition} motors; guard built in {built:.1f} s"))
    return rows


def _print_rows(title: str, rows) -> None:
    print(f"\n{title} (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores):")
    w = max(len(r[0]) for r in rows)
    for what, goal, got in rows:
        print(f"  {what:<{w}} | goal: {goal}\n  {'':<{w}} | measured: {got}")


def bench_assurance(quick: bool) -> list[tuple[str, str, str]]:
    """The run-time assurance goals of the stop plans (see the module docstring); returns the rows."""
    import resource
    import signal
    import subprocess
    import sys

    from modboat_verify.runtime.audit import last_released

    rows = bench_decision(quick)
    lat = square(3)
    # 2. random commands: nothing released without a stop plan
    n = 2000 if quick else 10_000
    rng = np.random.default_rng(7)
    lattices = [Lattice.from_file("L"), lat]
    released = without = passed = 0
    t0 = time.perf_counter()
    for lt in lattices:
        for mode in ("reject", "repair"):
            gg = Guard(lt, mode=mode)
            walk = controller_commands(lt, n // 8, seed=int(rng.integers(1 << 30)))
            for k in range(n // 4):
                if k % 2:
                    c = walk[k // 2]
                else:
                    c = {"period_s": 1.5, "boats": [{"id": i, "phi0": float(rng.choice([0.0, math.pi])),
                                                     "amplitude": float(rng.uniform(0, 2.5))} for i in lt.ids]}
                d = gg.check(c)
                if d.verdict in ("pass", "repaired"):
                    passed += 1
                if d.released is not None:
                    released += 1
                    plan = gg.stop_plan
                    if plan is None or len(plan) > gg.stop_steps or any(
                            b["amplitude"] != 0.0 for b in plan[-1]["boats"]):
                        without += 1
    rows.append((f"{n} random commands (L and 3 x 3, reject and repair)", "none released without a stop plan",
                 f"{without} of {released} released states without a plan ({passed} passed or repaired; "
                 f"{time.perf_counter() - t0:.1f} s)"))
    # 3. watchdog and SIGTERM under floods
    dur = 8.0 if quick else 12.0
    with tempfile.TemporaryDirectory() as tmp:
        rig = _Rig(Path(tmp), "--watchdog-periods", "1", fsync=True)
        arr = ("[" + ",".join(["0.123456789012345"] * 3800) + "]")
        arr = arr[:arr.rfind(",", 0, 64000)] + "]"
        floods = [subprocess.Popen([sys.executable, "-c", _FLOOD, src, str(rig.port), str(rate), str(dur + 3), payload],
                                   stdout=subprocess.PIPE, text=True)
                  for src, rate, payload in (("127.0.0.2", 20000, "foreign datagram"), ("127.0.0.1", 20000, "{garbage"),
                                             ("127.0.0.1", 300, arr))]
        time.sleep(1.0)
        addr = ("127.0.0.1", rig.port)
        # the watchdog under the floods: the boats' messages (at rest: the hold, every K T) must keep coming,
        # each within K T + 100 ms of the one before
        t_w0 = time.perf_counter()
        time.sleep(4 * 1.5 + 0.2)
        firing = sorted(max(ts) for cyc, ts in list(rig.arrivals.items()) if len(ts) == rig.lat.n and
                        min(ts) >= t_w0)
        gaps = np.diff(firing) if len(firing) >= 2 else np.array([math.nan])
        wd = float(np.max(gaps)) - 1.5
        k = 0
        r1 = None
        while r1 is None and k < 40:
            c = dict(rig.cmds[1], seq=k)
            rig.ctl.sendto(json.dumps(c).encode(), addr)
            time.sleep(0.3)
            r1 = rig.replies.get(k)
            k += 1
        cyc1 = r1["cycle"] if r1 else 10**9
        t_kill = time.perf_counter()
        rig.proc.send_signal(signal.SIGTERM)
        end = time.perf_counter() + 3
        first = math.nan
        while time.perf_counter() < end:
            later = sorted(k for k, ts in list(rig.arrivals.items()) if k > cyc1 and len(ts) == rig.lat.n
                           and min(ts) >= t_kill)
            if later:
                first = min(rig.arrivals[later[0]]) - t_kill
                break
            time.sleep(0.001)
        rig.proc.wait(30)
        rates = []
        for f in floods:
            try:
                rates.append(float(f.communicate(timeout=dur + 10)[0] or "nan"))
            except Exception:  # noqa: BLE001
                f.kill()
                rates.append(math.nan)
        rig._run = False
        rows.append(("watchdog under floods (K = 1, T = 1.5 s)", "each firing <= K T + 100 ms after the last",
                     f"longest interval K T + {wd * 1e3:.0f} ms over {len(firing)} firings"))
        rows.append(("SIGTERM under floods", "first stop-plan command within 100 ms",
                     f"{first * 1e3:.0f} ms (floods: {rates[0]:.0f}/s foreign, {rates[1]:.0f}/s allowed-host "
                     f"garbage, {rates[2]:.0f}/s 64 kB arrays; the valid command "
                     f"{'passed' if r1 else 'NOT decided'})"))
    # 4. start-up: the last two released commands of a 100,000-record log, from its end
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long.jsonl"
        c = controller_commands(lat, 1, seed=1)[0]
        line = json.dumps({"type": "decision", "released": "output", "output": c, "reasons": []}) + "\n"
        with open(path, "w") as fh:
            fh.write(json.dumps({"type": "open", "ids": list(lat.ids)}) + "\n")
            fh.write(line * 100_000)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t0 = time.perf_counter()
        got = last_released(path, lat.ids, 2)
        t = time.perf_counter() - t0
        rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        rows.append(("start-up: last released commands of a 100,000-record log",
                     "< 1 s, flat memory",
                     f"{t * 1e3:.1f} ms ({path.stat().st_size / 1e6:.0f} MB file, {len(got)} commands found; peak "
                     f"RSS grew {max(0, rss1 - rss0)} kB)"))
    _print_rows("run-time assurance goals", rows)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer commands, shorter runs (for a smoke run)")
    ap.add_argument("--goals-only", action="store_true", help="only the proxy's reliability goals")
    ap.add_argument("--goal", type=int, action="append", choices=(1, 2, 3, 4), help="only this goal (repeatable)")
    ap.add_argument("--proxy-nice", type=int, default=0, metavar="N",
                    help="run the proxy at niceness N (negative: priority over other load; needs root)")
    ap.add_argument("--assurance", action="store_true", help="only the run-time assurance goals (stop plans)")
    ap.add_argument("--decision", action="store_true",
                    help="only the decision time with the stop plan (3 x 3 and L; a short form of --assurance)")
    args = ap.parse_args()
    _Rig.NICE = args.proxy_nice
    if args.decision:
        _print_rows("decision time with the stop plan", bench_decision(args.quick))
        return
    if args.assurance:
        bench_assurance(args.quick)
        return
    if args.goals_only:
        bench_goals(args.quick, args.goal)
        return
    count = 200 if args.quick else 1000
    t0 = time.perf_counter()
    Guard(square(3))
    print(f"guard construction (fields from the disk cache, cell table): {time.perf_counter() - t0:.2f} s\n")
    bench_check([3, 10, 20, 30], count)
    bench_motor_models(count)
    bench_handle(count)
    bench_proxy(200 if args.quick else 1000, 100.0)
    bench_goals(args.quick)
    bench_assurance(args.quick)


if __name__ == "__main__":
    main()
