"""Runtime guard latency: ``Guard.check`` (warm) by lattice size, and the UDP proxy round trip.

Targets (issue 5): ``check`` p99 <= 50 us for 3 x 3, <= 5 ms for 30 x 30, linear in the number of
pairs; proxy round trip on loopback <= 1 ms p99 at 100 commands/s.

Run: ``python benchmarks/bench_guard.py [--quick]``.  Prints a table; timings are wall clock on
this machine, so other load shows up in the tails.
"""

from __future__ import annotations

import argparse
import json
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
        g = Guard(lat)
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
            rt = [max(arrivals[k]) - sent[k] for k in sent if len(arrivals.get(k, ())) == lat.n]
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer commands (for a smoke run)")
    args = ap.parse_args()
    count = 200 if args.quick else 1000
    t0 = time.perf_counter()
    Guard(square(3))
    print(f"guard construction (fields from the disk cache, cell table): {time.perf_counter() - t0:.2f} s\n")
    bench_check([3, 10, 20, 30], count)
    bench_handle(count)
    bench_proxy(200 if args.quick else 1000, 100.0)


if __name__ == "__main__":
    main()
