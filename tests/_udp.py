"""Test helper: a boat's UDP endpoint on loopback, for the proxy tests (real sockets, no stand-ins)."""

from __future__ import annotations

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
