"""UDP proxy: controller → guard → boats.

The controller sends one JSON command per UDP datagram (the dict form of
:class:`~modboat_verify.model.command.CycleCommand`) to the proxy's listening
address.  For each datagram the proxy

1. drops it, with a logged reason, if the sender's host is not on the
   allowlist, if it is larger than ``max_bytes``, or if it is not UTF-8 JSON;
2. otherwise asks the :class:`~modboat_verify.runtime.guard.Guard` (which writes the
   audit record before answering);
3. sends each boat its own message — by default the JSON object of
   :func:`format_boat_message` — at the address ``BOATS.toml`` gives for its id.

A watchdog releases the safe stop when no valid command (one that passed or
was repaired) has arrived for ``watchdog_periods`` periods of the last
released command, and again every ``watchdog_periods`` periods while the
silence lasts (UDP may lose a datagram).  SIGINT and SIGTERM release the safe
stop and close the audit log cleanly.

In observe mode (``Guard(observe=True)``) the proxy forwards the controller's
command unchanged whenever it parses, and never originates a stop: the
watchdog and shutdown are logged as what *would* have been sent.

Per-boat message (UTF-8 JSON, one datagram, keys in this order)::

    {"id": 3, "session": "5f1c2a9e", "cycle": 17, "period_s": 1.5, "phi0": 0.0, "amplitude": 1.2}

``session`` is random per proxy run and ``cycle`` increases by one per
decision within it; firmware should apply a message at its next cycle
boundary and ignore one whose ``cycle`` is not larger than the last applied
of the same session (UDP may reorder).  Replace :func:`format_boat_message`
(``formatter=`` or ``--formatter module:function``) for other firmware.

``BOATS.toml``::

    [boats]
    1 = "192.168.4.11:5005"
    2 = "192.168.4.12:5005"
"""

from __future__ import annotations

import importlib
import json
import logging
import math
import secrets
import select
import signal
import socket
import threading
import time
import tomllib
from pathlib import Path

__all__ = ['format_boat_message', 'load_boats', 'parse_address', 'load_formatter', 'GuardProxy', 'DEFAULT_MAX_BYTES']

log = logging.getLogger("modboat_verify.runtime.proxy")

#: datagrams above this many bytes are dropped (a 30 x 30 command is about 50 kB)
DEFAULT_MAX_BYTES = 65_000


def format_boat_message(boat: dict, *, period_s: float, cycle: int, session: str) -> bytes:
    """The default per-boat message: one UTF-8 JSON object (see the module docstring).

    Parameters
    ----------
    boat : dict
        ``{"id": int, "phi0": float (rad, 0 or pi), "amplitude": float (rad)}``.
    period_s : float, s
    cycle : int
        The guard's decision number.
    session : str
        Random per proxy run.

    Examples
    --------
    >>> format_boat_message({"id": 3, "phi0": 0.0, "amplitude": 1.2}, period_s=1.5, cycle=17, session="ab")
    b'{"id":3,"session":"ab","cycle":17,"period_s":1.5,"phi0":0.0,"amplitude":1.2}'
    """
    # repr of a finite float is valid JSON and round-trips exactly; the guard only releases finite values
    return (
        f'{{"id":{int(boat["id"])},"session":{json.dumps(str(session))},"cycle":{int(cycle)},'
        f'"period_s":{float(period_s)!r},"phi0":{float(boat["phi0"])!r},"amplitude":{float(boat["amplitude"])!r}}}'
    ).encode("utf-8")


def parse_address(text, *, what: str = "address") -> tuple[str, int]:
    """``"host:port"`` → ``(host, port)``; the port must be in 0..65535.

    Raises
    ------
    ValueError
        Not of that form (the message names ``what`` and the value).

    Examples
    --------
    >>> parse_address("127.0.0.1:9000")
    ('127.0.0.1', 9000)
    """
    if not isinstance(text, str) or ":" not in text:
        raise ValueError(f"{what}={text!r} must be 'host:port'")
    host, _, port = text.rpartition(":")
    host = host.strip("[]")
    try:
        p = int(port)
    except ValueError:
        raise ValueError(f"{what}={text!r}: port {port!r} is not an integer") from None
    if not host or not 0 <= p <= 65535:
        raise ValueError(f"{what}={text!r} must be 'host:port' with port in 0..65535")
    return host, p


def load_boats(path, lattice) -> dict[int, tuple[str, int]]:
    """Read ``BOATS.toml``: the UDP address of every boat of ``lattice``.

    Raises
    ------
    ValueError
        Unreadable file, bad TOML, a missing ``[boats]`` table, an id that is
        not an integer, a bad address, or boats missing from / unknown to the
        lattice (the message names them).

    Examples
    --------
    >>> import tempfile, os
    >>> from modboat_verify import Lattice
    >>> p = os.path.join(tempfile.mkdtemp(), "boats.toml")
    >>> _ = open(p, "w").write('[boats]\\n1 = "127.0.0.1:7001"\\n2 = "127.0.0.1:7002"\\n')
    >>> load_boats(p, Lattice.from_ascii("##"))[2]
    ('127.0.0.1', 7002)
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"boats file {str(p)!r} cannot be read: {exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"boats file {str(p)!r} is not valid TOML: {exc}") from None
    table = data.get("boats")
    extra = [k for k in data if k != "boats"]
    if extra:
        raise ValueError(f"boats file {str(p)!r}: unknown table or key {extra[0]!r}; only [boats] is allowed")
    if not isinstance(table, dict):
        raise ValueError(f"boats file {str(p)!r} needs a [boats] table of id = \"host:port\"")
    out: dict[int, tuple[str, int]] = {}
    for key, value in table.items():
        try:
            bid = int(key)
        except ValueError:
            raise ValueError(f"boats file {str(p)!r}: boat id {key!r} is not an integer") from None
        if bid in out:
            raise ValueError(f"boats file {str(p)!r}: boat id {bid} appears twice")
        out[bid] = parse_address(value, what=f"boats.{key}")
    missing = sorted(set(lattice.ids) - set(out))
    unknown = sorted(set(out) - set(lattice.ids))
    if missing:
        raise ValueError(f"boats file {str(p)!r} has no address for boats {missing}")
    if unknown:
        raise ValueError(f"boats file {str(p)!r} names boats {unknown} that are not in the configuration")
    return out


def load_formatter(spec: str):
    """``"module:function"`` → the function (a replacement for :func:`format_boat_message`).

    Raises
    ------
    ValueError
        Not of that form, or the module or function cannot be found.
    """
    if not isinstance(spec, str) or ":" not in spec:
        raise ValueError(f"formatter={spec!r} must be 'module:function'")
    mod, _, fn = spec.partition(":")
    try:
        f = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"formatter={spec!r} cannot be loaded: {exc}") from None
    if not callable(f):
        raise ValueError(f"formatter={spec!r} is not callable")
    return f


class GuardProxy:
    """A UDP proxy that releases only what its :class:`~modboat_verify.runtime.guard.Guard` decides.

    Parameters
    ----------
    guard : Guard
    boats : dict of int -> (str, int)
        Each boat's UDP address (see :func:`load_boats`).
    listen : (str, int)
        Where commands arrive; port 0 picks a free port (see :attr:`address`).
    allow : iterable of str
        Sender hosts (IP addresses or names, resolved once) whose datagrams are heard.
    watchdog_periods : float
        Stop after this many periods without a valid command (> 0).
    max_bytes : int
        Larger datagrams are dropped.
    formatter : callable
        ``formatter(boat_dict, period_s=, cycle=, session=) -> bytes``.

    Examples
    --------
    >>> from modboat_verify import Lattice
    >>> from modboat_verify.runtime.guard import Guard
    >>> lat = Lattice.from_ascii("##")
    >>> with GuardProxy(Guard(lat), {1: ("127.0.0.1", 9), 2: ("127.0.0.1", 9)}) as px:
    ...     px.address[0]
    '127.0.0.1'
    """

    def __init__(self, guard, boats, *, listen=("127.0.0.1", 0), allow=("127.0.0.1",), watchdog_periods=3.0,
                 max_bytes: int = DEFAULT_MAX_BYTES, formatter=format_boat_message):
        missing = sorted(set(guard.lattice.ids) - set(boats))
        if missing:
            raise ValueError(f"boats has no address for boats {missing}")
        if not (isinstance(watchdog_periods, (int, float)) and not isinstance(watchdog_periods, bool)
                and math.isfinite(watchdog_periods) and watchdog_periods > 0):
            raise ValueError(f"watchdog_periods={watchdog_periods!r} must be a positive number of periods")
        if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or not 64 <= max_bytes <= 65507:
            raise ValueError(f"max_bytes={max_bytes!r} must be an integer in 64..65507")
        if not callable(formatter):
            raise TypeError(f"formatter={formatter!r} must be callable")
        self.guard = guard
        self.boats = {int(k): (str(h), int(p)) for k, (h, p) in boats.items()}
        self.watchdog_periods = float(watchdog_periods)
        self.max_bytes = max_bytes
        self.formatter = formatter
        self.session = secrets.token_hex(4)
        self.allow = self._resolve(allow)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(tuple(listen))
        self.out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop_reason = None
        self._closed = False
        self._lock = threading.Lock()
        self.stats = {"received": 0, "decisions": 0, "dropped": 0, "watchdog": 0, "sent": 0, "send_errors": 0}

    @staticmethod
    def _resolve(allow) -> frozenset:
        hosts = set()
        for h in allow:
            try:
                hosts.update(info[4][0] for info in socket.getaddrinfo(h, None, socket.AF_INET))
            except socket.gaierror as exc:
                raise ValueError(f"allow host {h!r} cannot be resolved: {exc}") from None
        if not hosts:
            raise ValueError("the sender allowlist is empty: nothing would be heard")
        return frozenset(hosts)

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)`` commands are received at."""
        return self.sock.getsockname()

    # ------------------------------------------------------------------ release
    def _release(self, decision) -> None:
        rel = decision.released
        if rel is None:
            return
        period = rel["period_s"]
        for boat in rel["boats"]:
            addr = self.boats[boat["id"]]
            try:
                msg = self.formatter(boat, period_s=period, cycle=decision.cycle, session=self.session)
                self.out.sendto(msg, addr)
                self.stats["sent"] += 1
            except Exception as exc:  # noqa: BLE001 — one unreachable boat must not stop the others
                self.stats["send_errors"] += 1
                log.error("send to boat %s at %s:%s failed: %s", boat["id"], addr[0], addr[1], exc)

    def _drop(self, reason: str, sender, data: bytes) -> None:
        self.stats["dropped"] += 1
        log.warning("dropped datagram from %s:%s (%d bytes): %s", sender[0], sender[1], len(data), reason)
        self.guard.event("dropped", reason=reason, sender=f"{sender[0]}:{sender[1]}", bytes=len(data),
                         head=data[:64].decode("utf-8", errors="replace"))

    def handle(self, data: bytes, sender) -> object:
        """Process one datagram; returns the Decision, or None when it was dropped."""
        self.stats["received"] += 1
        if sender[0] not in self.allow:
            self._drop("sender not on the allowlist", sender, data)
            return None
        if len(data) > self.max_bytes:
            self._drop(f"oversized: {len(data)} bytes > max {self.max_bytes}", sender, data)
            return None
        try:
            obj = json.loads(data.decode("utf-8"))
        except UnicodeDecodeError as exc:
            self._drop(f"not UTF-8: {exc}", sender, data)
            return None
        except json.JSONDecodeError as exc:
            self._drop(f"not JSON: {exc}", sender, data)
            return None
        decision = self.guard.check(obj)
        self.stats["decisions"] += 1
        self._release(decision)
        if decision.verdict != "pass":
            log.warning("cycle %d %s: %s", decision.cycle, decision.verdict, "; ".join(decision.reasons[:2]))
        return decision

    def _watchdog(self) -> None:
        self.stats["watchdog"] += 1
        reason = f"watchdog: no valid command for {self.watchdog_periods:g} periods"
        if self.guard.observe:
            log.warning("%s (observe mode: the safe stop is NOT sent)", reason)
            self.guard.event("watchdog", detail="observe mode: stop not sent")
            return
        log.warning("%s: releasing the safe stop", reason)
        self._release(self.guard.safe_stop(reason, origin="watchdog"))

    # ------------------------------------------------------------------ loop
    def shutdown(self, reason: str = "shutdown") -> None:
        """Ask :meth:`serve` to release the safe stop and return (thread- and signal-safe)."""
        self._stop_reason = reason
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass

    def serve(self, *, install_signals: bool = False, ready=None) -> None:
        """Run until :meth:`shutdown` (or SIGINT/SIGTERM with ``install_signals``).

        On the way out the safe stop is released (not in observe mode) and the
        guard's audit log is closed.
        """
        old = {}
        if install_signals:
            for sig in (signal.SIGINT, signal.SIGTERM):
                old[sig] = signal.signal(sig, lambda s, f: self.shutdown(f"signal {signal.Signals(s).name}"))
        try:
            if ready is not None:
                ready()
            deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
            while self._stop_reason is None:
                timeout = max(0.0, deadline - time.monotonic())
                r, _, _ = select.select([self.sock, self._wake_r], [], [], timeout)
                if self._stop_reason is not None:
                    break
                if not r:
                    self._watchdog()
                    deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
                    continue
                if self.sock in r:
                    data, sender = self.sock.recvfrom(65536)
                    d = self.handle(data, sender)
                    if d is not None and d.verdict in ("pass", "repaired"):
                        deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
        finally:
            self._finish(self._stop_reason or "serve loop ended")
            for sig, h in old.items():
                signal.signal(sig, h)

    def _finish(self, reason: str) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
        try:
            if self.guard.observe:
                log.warning("%s (observe mode: the safe stop is NOT sent)", reason)
                self.guard.event("shutdown", reason=reason, detail="observe mode: stop not sent")
            else:
                log.warning("%s: releasing the safe stop", reason)
                self._release(self.guard.safe_stop(reason, origin="shutdown"))
        finally:
            self.guard.close()
            for s in (self.sock, self.out, self._wake_r, self._wake_w):
                s.close()

    def close(self) -> None:
        """Release the safe stop (unless observing), close the log and the sockets, if :meth:`serve` did not."""
        self._finish("proxy closed")

    def __enter__(self) -> "GuardProxy":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def run_in_thread(self) -> threading.Thread:
        """Start :meth:`serve` in a daemon thread (for tests and embedding); returns the thread."""
        ev = threading.Event()
        t = threading.Thread(target=self.serve, kwargs={"ready": ev.set}, daemon=True, name="guard-proxy")
        t.start()
        ev.wait(5.0)
        return t

