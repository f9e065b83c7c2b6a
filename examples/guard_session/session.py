"""A guard session against loopback boats: the proxy between a controller and four fake boats.

What it does, with real UDP sockets on 127.0.0.1:

1. starts four fake boats (UDP listeners) and writes their addresses to ``boats.toml``;
2. starts ``modboat-verify guard serve`` for the ``square`` raft with ``--reply`` and an audit log,
   and waits for ``guard proxy listening on HOST:PORT``;
3. plays the controller: a safe command (passed to every boat), a malformed one (NaN amplitude:
   rejected, the boats get the safe stop), then full amplitude from rest, a change the paper's
   design cannot make in one jump with motors nobody coordinates: in repair mode the guard stages
   it through proven intermediate commands (``repaired``, reason ``staged k/n``) until the
   controller's own command passes; then back to rest the same way;
4. stops the proxy with SIGINT (it sends the stop and closes the log) and summarises the audit log
   with ``modboat-verify audit``.

Run: ``python session.py [WORKDIR]`` (default a temporary directory).  Exit 0 when every answer was as
expected; 1 otherwise.
"""

from __future__ import annotations

import json
import math
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path


class Boat:
    """A fake boat: a UDP listener that keeps every message the proxy sends it."""

    def __init__(self, boat_id: int):
        self.id = boat_id
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.got: list[dict] = []
        self._run = True
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    @property
    def address(self) -> str:
        host, port = self.sock.getsockname()
        return f"{host}:{port}"

    def _loop(self) -> None:
        while self._run:
            try:
                data, _ = self.sock.recvfrom(65536)
            except (TimeoutError, OSError):
                continue
            self.got.append(json.loads(data))

    def close(self) -> None:
        self._run = False
        self._thread.join(1.0)
        self.sock.close()


def wait_for(predicate, seconds: float, what: str) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.01)
    raise SystemExit(f"guard_session: timed out waiting for {what}")


def main(workdir: Path) -> int:
    workdir.mkdir(parents=True, exist_ok=True)
    boats = {i: Boat(i) for i in (1, 2, 3, 4)}  # the square raft: boats 1 2 in front, 3 4 behind
    (workdir / "boats.toml").write_text("[boats]\n" + "".join(f'{i} = "{b.address}"\n' for i, b in boats.items()))
    audit = workdir / "audit.jsonl"
    proxy = subprocess.Popen(
        ["modboat-verify", "guard", "serve", "--config", "square", "--boats", str(workdir / "boats.toml"),
         "--listen", "127.0.0.1:0", "--audit-log", str(audit), "--reply", "--no-fsync", "--watchdog-periods", "20", "--mode", "repair"],
        stderr=subprocess.PIPE, text=True)
    ctl = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ctl.bind(("127.0.0.1", 0))
    ctl.settimeout(10.0)
    failures = []
    try:
        listen = None
        for line in proxy.stderr:  # the proxy says where it listens once its checker is ready
            print("proxy:", line.rstrip())
            if line.startswith("guard proxy listening on "):
                host, port = line.split()[4].split(":")
                listen = (host, int(port))
                break
        if listen is None:
            raise SystemExit("guard_session: the proxy exited before it listened")
        threading.Thread(target=lambda: [print("proxy:", ln.rstrip()) for ln in proxy.stderr], daemon=True).start()

        def send(note: str, command: dict) -> tuple[str, list[float]]:
            """Send one command as the controller; the verdict, and the amplitudes the boats got (rad)."""
            before = {i: len(b.got) for i, b in boats.items()}
            ctl.sendto(json.dumps(command).encode(), listen)  # the guard refuses unknown fields: send only these
            reply = json.loads(ctl.recvfrom(65536)[0])
            wait_for(lambda: all(len(b.got) > before[i] for i, b in boats.items()), 5.0, "the boats' messages")
            got = [boats[i].got[-1]["amplitude"] for i in sorted(boats)]
            print(f"controller: {note}: {reply['verdict']}; boats 1-4 got amplitudes {[round(a, 3) for a in got]} rad"
                  + (f"\n    ({reply['reasons'][0][:110]}...)" if reply.get("reasons") else ""))
            return reply["verdict"], got

        def expect(what: str, ok: bool) -> None:
            if not ok:
                failures.append(what)

        seq = iter(range(1, 1000))

        def command(phi0: float, amplitude: float) -> dict:
            return {"seq": next(seq), "period_s": 1.5,
                    "boats": [{"id": i, "phi0": phi0, "amplitude": amplitude} for i in sorted(boats)]}

        def until_pass(note: str, phi0: float, amplitude: float) -> None:
            """Send the same command each cycle, as a controller does, until the guard lets it out unchanged."""
            for k in range(6):
                verdict, got = send(f"{note} (cycle {k + 1})", command(phi0, amplitude))
                if verdict == "pass":
                    expect(f"{note}: passed but the boats got {got}", got == [amplitude] * 4)
                    return
                expect(f"{note}: {verdict}, expected repaired (staged) on the way", verdict == "repaired")
            failures.append(f"{note}: never passed in 6 cycles")

        verdict, got = send("forward at 1.0 rad", command(0.0, 1.0))
        expect("a safe command was not passed unchanged", verdict == "pass" and got == [1.0] * 4)
        bad = command(0.0, 1.0)
        bad["boats"][2]["amplitude"] = math.nan  # json.dumps writes NaN, which the guard refuses
        verdict, got = send("amplitude NaN", bad)
        expect("a malformed command was not replaced by the stop", verdict == "rejected" and got == [0.0] * 4)
        # from rest to full amplitude at once: with motors nobody coordinates ('independent', the paper's
        # design) a rear motor that leads makes column neighbours touch, so the guard stages the change
        until_pass("forward at 2.5 rad", 0.0, 2.5)
        until_pass("back to rest", 0.0, 0.0)
    finally:
        if proxy.poll() is None:
            proxy.send_signal(signal.SIGINT)  # the proxy sends the safe stop and closes the log
            try:
                rc = proxy.wait(15.0)
            except subprocess.TimeoutExpired:
                proxy.kill()
                rc = proxy.wait()
            if rc != 0:
                failures.append(f"the proxy exited with {rc} on SIGINT")
        ctl.close()
        for b in boats.values():
            b.close()
    if any(b.got and b.got[-1]["amplitude"] != 0.0 for b in boats.values()):
        failures.append("a boat's last message after SIGINT is not the stop")
    summary = subprocess.run(["modboat-verify", "audit", str(audit)], capture_output=True, text=True)
    print(summary.stdout.rstrip())
    if summary.returncode != 0:
        failures.append(f"modboat-verify audit exited {summary.returncode}: {summary.stderr.strip()}")
    for f in failures:
        print("guard_session: FAILED:", f, file=sys.stderr)
    print("guard_session: " + ("every answer as expected" if not failures else f"{len(failures)} failure(s)"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="guard-session-"))))
