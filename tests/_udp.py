"""Test helper: a boat's UDP endpoint on loopback, for the proxy tests (real sockets, no stand-ins)."""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time


class FakeBoat:
    """A boat's UDP listener in a thread: records every datagram (decoded JSON) with its arrival time."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.got = []
        self._run = True
        self.t = threading.Thread(target=self._loop, daemon=True)
        self.t.start()

    @property
    def address(self):
        return self.sock.getsockname()

    def _loop(self):
        while self._run:
            try:
                data, _ = self.sock.recvfrom(65536)
            except (socket.timeout, OSError):
                continue
            self.got.append((time.monotonic(), json.loads(data)))

    def amps(self):
        return [m["amplitude"] for _, m in self.got]

    def close(self):
        self._run = False
        self.t.join(1)
        self.sock.close()


@contextlib.contextmanager
def fake_boats(ids):
    """One :class:`FakeBoat` per boat id, closed afterwards."""
    bs = {i: FakeBoat() for i in ids}
    try:
        yield bs
    finally:
        for b in bs.values():
            b.close()


@contextlib.contextmanager
def controller_socket(timeout=None):
    """The controller's UDP socket on loopback (an ephemeral port)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(timeout)
    try:
        yield s
    finally:
        s.close()


def wait_for(pred, timeout=5.0):
    """Poll ``pred`` until it holds or ``timeout`` s pass; its last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.005)
    return pred()
