"""UDP proxy: controller → guard → boats.

The controller sends one JSON command per UDP datagram (the dict form of
:class:`~modboat_verify.model.command.CycleCommand`, optionally with a
monotone integer ``seq``) to the proxy's listening address.  Each time the
socket is readable the proxy reads every datagram waiting and

1. counts and drops, before parsing, datagrams from senders not on the allow
   list (``host`` or ``host:port`` entries), and datagrams larger than
   ``max_bytes``;
2. counts and drops datagrams that are not UTF-8 JSON objects (bad bytes,
   nesting the parser refuses, 5000-digit numbers, arrays, ...) and
   commands whose ``seq`` is not larger than the last one seen (replays,
   reordering);
3. keeps only the newest JSON object (latest wins; the older ones are
   counted as *superseded*) and, unless it waited longer than the freshness
   bound (default one tenth of the period; then it is counted as *stale*),
   asks the :class:`~modboat_verify.runtime.guard.Guard`, which writes the
   audit record before answering;
4. sends each boat its own message — by default the JSON object of
   :func:`format_boat_message` — at the address ``BOATS.toml`` gives for its
   id, and with ``reply=True`` the controller one datagram with the verdict.

Counts of dropped datagrams go to the audit log as one aggregate ``event``
record (``"event": "dropped"``) at most once a second, never one record per
datagram.  Any exception while handling datagrams is caught in the loop: it
becomes a logged safe stop and the proxy keeps serving.

A watchdog releases the safe stop when no valid command (one that passed or
was repaired) has arrived for ``watchdog_periods`` periods of the last
released command, and again every ``watchdog_periods`` periods while the
silence lasts; nothing else resets it.  SIGINT and SIGTERM release the safe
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

Reply to the controller (``reply=True``), one datagram per decision::

    {"cycle": 17, "verdict": "rejected", "reasons": ["..."], "waited_s": 0.0003, "seq": 42}

``waited_s`` is how long the command waited between its arrival (the
kernel's receive time stamp) and the start of its decision.

``BOATS.toml``::

    [boats]
    1 = "192.168.4.11:5005"
    2 = "192.168.4.12:5005"
"""

from __future__ import annotations

import json
import logging
import math
import secrets
import select
import signal
import socket
import struct
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING

from ._proxy_io import (
    AllowList,
    DropCounts,
    format_boat_message,
    load_boats,
    load_formatter,
    parse_address,
    stop_messages,
)

if TYPE_CHECKING:  # annotations only
    from .decision import Decision
    from .guard import Guard

__all__ = ['format_boat_message', 'load_boats', 'parse_address', 'load_formatter', 'AllowList', 'GuardProxy',
           'DEFAULT_MAX_BYTES', 'stop_messages']

log = logging.getLogger("modboat_verify.runtime.proxy")

#: datagrams above this many bytes are dropped (a 30 x 30 command is about 50 kB)
DEFAULT_MAX_BYTES = 65_000
# the kernel's receive time stamp of each datagram (Linux: SO_TIMESTAMPNS = 35, not exported by Python)
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform.startswith("linux") else None)
_MAX_SEQ = 2**63


_STAMPER: list = []


def _keep_stamping() -> None:
    """Keep one time-stamping socket open for the life of the process.

    Linux turns receive time stamps on for the whole host only after a
    deferred work item runs; until then (on a loaded machine, for a while)
    datagrams are stamped when read, not when they arrived.  One socket that
    keeps stamping on means a new proxy's stamps are arrival times at once.
    """
    if not _STAMPER:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        _STAMPER.append(s)


if _SO_TIMESTAMPNS is not None:  # as early as possible: the host-wide switch takes effect asynchronously
    try:
        _keep_stamping()
    except OSError:
        pass


def _positive(name, v, *, allow_none=False):
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}={v!r} must be a positive finite number")
    return float(v)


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
        Senders that are heard: ``"host"`` (any port) or ``"host:port"``
        (names resolved once).
    watchdog_periods : float
        Stop after this many periods without a valid command (> 0).
    max_bytes : int
        Larger datagrams are dropped.
    formatter : callable
        ``formatter(boat_dict, period_s=, cycle=, session=) -> bytes``.
    freshness_s : float or None, s
        A command that waited longer than this since it arrived is not
        decided (counted as stale).  None: one tenth of the period of the
        last released command.
    reply : bool
        Send the controller one datagram per decision (see the module docstring).
    summary_interval_s : float, s
        Aggregate records of dropped datagrams are written at most this often.
    session : str or None
        The session id of the boat messages (random by default).
    max_drain : int
        At most this many datagrams are read per wake-up before deciding.

    Examples
    --------
    >>> from modboat_verify import Lattice
    >>> from modboat_verify.runtime.guard import Guard
    >>> lat = Lattice.from_ascii("##")
    >>> with GuardProxy(Guard(lat), {1: ("127.0.0.1", 9), 2: ("127.0.0.1", 9)}) as px:
    ...     px.address[0]
    '127.0.0.1'
    """

    def __init__(self, guard: Guard, boats: Mapping[int, tuple[str, int]], *,
                 listen: tuple[str, int] = ("127.0.0.1", 0), allow: str | Iterable[str] = ("127.0.0.1",),
                 watchdog_periods: float = 3.0, max_bytes: int = DEFAULT_MAX_BYTES,
                 formatter: Callable[..., bytes] = format_boat_message, freshness_s: float | None = None,
                 reply: bool = False, summary_interval_s: float = 1.0, session: str | None = None,
                 max_drain: int = 4096) -> None:
        missing = sorted(set(guard.lattice.ids) - set(boats))
        if missing:
            raise ValueError(f"boats has no address for boats {missing}")
        self.watchdog_periods = _positive("watchdog_periods", watchdog_periods)
        if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or not 64 <= max_bytes <= 65507:
            raise ValueError(f"max_bytes={max_bytes!r} must be an integer in 64..65507")
        if not callable(formatter):
            raise TypeError(f"formatter={formatter!r} must be callable")
        if not isinstance(reply, bool):
            raise TypeError(f"reply={reply!r} must be True or False")
        if isinstance(max_drain, bool) or not isinstance(max_drain, int) or max_drain < 1:
            raise ValueError(f"max_drain={max_drain!r} must be an integer >= 1")
        if session is not None and (not isinstance(session, str) or not session):
            raise ValueError(f"session={session!r} must be a non-empty string")
        self.freshness_s = _positive("freshness_s", freshness_s, allow_none=True)
        self.summary_interval_s = _positive("summary_interval_s", summary_interval_s)
        self.guard = guard
        self.boats = {int(k): (str(h), int(p)) for k, (h, p) in boats.items()}
        self.max_bytes = max_bytes
        self.formatter = formatter
        self.reply = reply
        self.max_drain = max_drain
        self.session = session or secrets.token_hex(4)
        self.allow = AllowList(allow)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:  # room for bursts (the kernel caps it at net.core.rmem_max)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        except OSError:
            pass
        self.sock.bind(tuple(listen))
        self.sock.setblocking(False)
        self._kernel_stamps = False
        if _SO_TIMESTAMPNS is not None:
            try:
                _keep_stamping()
                self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self._kernel_stamps = True
            except OSError:
                pass
        self.out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop_reason = None
        self._closed = False
        self._lock = threading.Lock()
        self._last_seq = None
        self._drops = DropCounts()
        self._next_summary = 0.0
        self._deadline = math.inf
        self.stats = {"received": 0, "decisions": 0, "dropped": 0, "watchdog": 0, "sent": 0, "send_errors": 0,
                      "contained": 0}

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)`` commands are received at."""
        return self.sock.getsockname()

    @property
    def drop_totals(self) -> dict:
        """Datagrams not decided since the start, by reason (foreign, not JSON, superseded, stale, ...)."""
        return dict(self._drops.total)

    def _freshness(self) -> float:
        return self.freshness_s if self.freshness_s is not None else self.guard.period_s / 10.0

    # ------------------------------------------------------------------ release
    def _release(self, decision) -> None:
        rel = decision.released
        if rel is None:
            return
        period = rel["period_s"]
        first = last = None
        for boat in rel["boats"]:
            addr = self.boats[boat["id"]]
            try:
                msg = self.formatter(boat, period_s=period, cycle=decision.cycle, session=self.session)
                t = time.perf_counter()
                self.out.sendto(msg, addr)
                first = t if first is None else first
                last = t
                self.stats["sent"] += 1
            except Exception as exc:  # noqa: BLE001 — one unreachable boat must not stop the others
                self.stats["send_errors"] += 1
                log.error("send to boat %s at %s:%s failed: %s", boat["id"], addr[0], addr[1], exc)
        if first is not None:
            self._send_spread(decision.cycle, last - first)

    def _send_spread(self, cycle: int, spread: float) -> None:
        """Log the time between the first and the last send of a cycle (a lower bound of the start skew it causes).

        Warns when it exceeds a tenth of the design's declared ``[motors] start_skew_s``.
        """
        self.stats["send_spread_max_s"] = max(self.stats.get("send_spread_max_s", 0.0), spread)
        self.stats["send_spread_last_s"] = spread
        bound = self.guard.design.start_skew_s
        log.debug("cycle %d: sends to the boats spread over %.3f ms", cycle, spread * 1e3)
        if bound is not None and spread > bound / 10.0:
            self.stats["send_spread_warnings"] = self.stats.get("send_spread_warnings", 0) + 1
            log.warning("cycle %d: sends to the boats spread over %.3f ms, more than a tenth of the declared start "
                        "skew %.3f ms", cycle, spread * 1e3, bound * 1e3)

    def _plain_stop(self, why: str) -> None:
        """The unchecked stop, straight to the boats: for when even the guard's stop failed."""
        prev = self.guard.previous
        phi0 = {b["id"]: b["phi0"] for b in prev["boats"]}
        for addr, msg in stop_messages(self.boats, phi0, period_s=prev["period_s"], cycle=self.guard.cycle + 1,
                                       session=self.session):
            try:
                self.out.sendto(msg, addr)
                self.stats["sent"] += 1
            except OSError:
                self.stats["send_errors"] += 1
        log.error("plain stop sent to every boat: %s", why)

    def _stop(self, reason: str, origin: str) -> None:
        """Release the guard's safe stop (logged); never raises."""
        if self.guard.observe:
            log.warning("%s (observe mode: the safe stop is NOT sent)", reason)
            self.guard.event(origin, detail=f"observe mode: stop not sent: {reason}")
            return
        try:
            self._release(self.guard.safe_stop(reason, origin=origin))
        except Exception as exc:  # noqa: BLE001
            self._plain_stop(f"{reason}; the guard's stop failed ({type(exc).__name__}: {exc})")

    def _send_reply(self, decision, sender, seq, waited_s: float) -> None:
        rec = {"cycle": decision.cycle, "verdict": decision.verdict, "reasons": [r[:300] for r in decision.reasons[:8]],
               "waited_s": round(waited_s, 6)}
        if seq is not None:
            rec["seq"] = seq
        try:
            self.out.sendto(json.dumps(rec).encode("utf-8")[:65000], sender)
        except OSError as exc:
            log.warning("reply to %s:%s failed: %s", sender[0], sender[1], exc)

    # ------------------------------------------------------------------ receiving
    def _recv(self):
        """One waiting datagram as ``(data, sender, age_s)``, or None when none is waiting."""
        try:
            if self._kernel_stamps:
                data, anc, _flags, sender = self.sock.recvmsg(65536, 64)
                age = 0.0
                for level, kind, payload in anc:
                    if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(payload) >= 16:
                        sec, nsec = struct.unpack("qq", payload[:16])
                        age = max(0.0, time.time() - (sec + nsec * 1e-9))
                return data, sender, age
            data, sender = self.sock.recvfrom(65536)
            return data, sender, 0.0
        except (BlockingIOError, InterruptedError):
            return None

    def _screen(self, data: bytes, sender):
        """The JSON object of an allowed datagram, or None after counting why it was dropped."""
        drops = self._drops
        if sender not in self.allow:
            drops.add("foreign sender", sender, data)
            return None
        if len(data) > self.max_bytes:
            drops.add("oversized", sender, data, f"{len(data)} bytes > max {self.max_bytes}")
            return None
        try:
            obj = json.loads(data.decode("utf-8"))
        except UnicodeDecodeError as exc:
            drops.add("not UTF-8", sender, data, str(exc))
            return None
        except Exception as exc:  # noqa: BLE001 — JSONDecodeError, RecursionError, int digit limit ...
            drops.add("not JSON", sender, data, f"{type(exc).__name__}: {exc}")
            return None
        if not isinstance(obj, dict):
            drops.add("not a JSON object", sender, data, type(obj).__name__)
            return None
        return obj

    def _take_seq(self, obj: dict, sender, data, newest_seq):
        """Pop ``seq``; ``(ok, seq)``; a seq that is malformed or not above the last one drops the command."""
        if "seq" not in obj:
            return True, None
        seq = obj.pop("seq")
        if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq < _MAX_SEQ:
            self._drops.add("bad seq", sender, data, "seq must be an integer in 0..2**63-1")
            return False, None
        seen = [x for x in (self._last_seq, newest_seq) if x is not None]
        last = max(seen) if seen else None
        if last is not None and seq <= last:
            self._drops.add("replayed or reordered (seq)", sender, data, f"seq {seq} <= last {last}")
            return False, None
        return True, seq

    def _drain(self):
        """Read every waiting datagram; the newest JSON object, its sender, seq and age (or None)."""
        best = None
        for _ in range(self.max_drain):
            got = self._recv()
            if got is None:
                break
            data, sender, age = got
            self.stats["received"] += 1
            obj = self._screen(data, sender)
            if obj is None:
                continue
            ok, seq = self._take_seq(obj, sender, data, best[2] if best is not None else None)
            if not ok:
                continue
            if best is not None:
                self._drops.add("superseded by a newer command", best[1])
            best = (obj, sender, seq, age, time.monotonic())
        return best

    def _decide(self, best) -> None:
        obj, sender, seq, age0, t_read = best
        age = age0 + (time.monotonic() - t_read)
        bound = self._freshness()
        if age > bound:
            self._drops.add("stale", sender, None, f"waited {age * 1e3:.1f} ms > freshness bound {bound * 1e3:.1f} ms")
            return
        if seq is not None:
            self._last_seq = seq
        d = self.guard.check(obj)
        self.stats["decisions"] += 1
        self._release(d)
        if self.reply:
            self._send_reply(d, sender, seq, age)
        if d.logged is False:
            log.error("cycle %d: audit record not written (disk full?); released the safe stop; retrying the write",
                      d.cycle)
        if d.verdict in ("pass", "repaired"):
            self._deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
        else:
            log.warning("cycle %d %s: %s", d.cycle, d.verdict, "; ".join(r[:200] for r in d.reasons[:2]))

    def handle(self, data: bytes, sender: tuple[str, int]) -> Decision | None:
        """Process one datagram on its own (no queue); returns the Decision, or None when it was dropped."""
        self.stats["received"] += 1
        obj = self._screen(data, sender)
        if obj is None:
            self._summarize(force=True)
            return None
        ok, seq = self._take_seq(obj, sender, data, None)
        if not ok:
            self._summarize(force=True)
            return None
        if seq is not None:
            self._last_seq = seq
        d = self.guard.check(obj)
        self.stats["decisions"] += 1
        self._release(d)
        if self.reply:
            self._send_reply(d, sender, seq, 0.0)
        return d

    def _summarize(self, force: bool = False) -> None:
        now = time.monotonic()
        if not self._drops or (not force and now < self._next_summary):
            return
        counts, examples = self._drops.take()
        n = sum(counts.values())
        self.stats["dropped"] += n
        self._next_summary = now + self.summary_interval_s
        log.warning("not decided in the last %.1f s: %s", self.summary_interval_s,
                    ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        self.guard.event("dropped", counts=counts, examples=examples, sync=False)  # no flush per flood second

    def _watchdog(self) -> None:
        self.stats["watchdog"] += 1
        reason = f"watchdog: no valid command for {self.watchdog_periods:g} periods"
        if not self.guard.observe:
            log.warning("%s: releasing the safe stop", reason)
        self._stop(reason, "watchdog")

    def _contain(self, exc: BaseException) -> None:
        """An exception escaped the handling of datagrams: log it, release the stop, keep serving."""
        self.stats["contained"] += 1
        log.error("error while handling datagrams (contained; releasing the safe stop):\n%s",
                  "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))[-4000:])
        self._stop(f"proxy error ({type(exc).__name__}: {str(exc)[:300]}); safe stop released", "contained")

    # ------------------------------------------------------------------ loop
    def shutdown(self, reason: str = "shutdown") -> None:
        """Ask :meth:`serve` to release the safe stop and return (thread- and signal-safe)."""
        self._stop_reason = reason
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass

    def serve(self, *, install_signals: bool = False, ready: Callable[[], object] | None = None,
              start_stop: bool = False) -> None:
        """Run until :meth:`shutdown` (or SIGINT/SIGTERM with ``install_signals``).

        With ``start_stop`` the guard's safe stop is released first (a
        restarted proxy does not know what the boats were last told).  On the
        way out the safe stop is released (not in observe mode) and the
        guard's audit log is closed.
        """
        old = {}
        if install_signals:
            for sig in (signal.SIGINT, signal.SIGTERM):
                old[sig] = signal.signal(sig, lambda s, f: self.shutdown(f"signal {signal.Signals(s).name}"))
        try:
            if start_stop:
                self._stop("start-up: stop first, the boats' state is not known", "start-up")
            if ready is not None:
                ready()
            self._deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
            self._next_summary = time.monotonic() + self.summary_interval_s
            failing = 0
            while self._stop_reason is None:
                try:
                    self._step()
                    failing = 0
                except Exception as exc:  # noqa: BLE001 — crash containment: one bad moment never ends the proxy
                    self._contain(exc)
                    failing += 1
                    if failing > 1:  # the same failure again and again: no storm of stops, back off (<= 1 s)
                        self._wake_r.settimeout(min(1.0, 0.01 * 2.0 ** failing))
                        try:
                            self._wake_r.recv(1)
                        except OSError:
                            pass
        finally:
            self._finish(self._stop_reason or "serve loop ended")
            for sig, h in old.items():
                signal.signal(sig, h)

    def _step(self) -> None:
        now = time.monotonic()
        if now >= self._deadline:
            self._watchdog()
            self._deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
        wake = self._deadline
        if self._drops or (self.guard.audit_log is not None and self.guard.audit_log.pending):
            wake = min(wake, self._next_summary)
        timeout = max(0.0, wake - time.monotonic())
        r, _, _ = select.select([self.sock, self._wake_r], [], [], timeout)
        if self._stop_reason is not None:
            return
        if self.sock in r:
            best = self._drain()
            if best is not None:
                self._decide(best)
        if time.monotonic() >= self._next_summary:
            self._summarize()
            log_ = self.guard.audit_log
            if log_ is not None and log_.pending and not log_.retry():
                log.error("audit log %s: %d records wait for the disk; retrying", log_.path, log_.pending)
            self._next_summary = max(self._next_summary, time.monotonic() + self.summary_interval_s)

    def _finish(self, reason: str) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
        try:
            try:
                self._summarize(force=True)
            except Exception:  # noqa: BLE001
                pass
            if not self.guard.observe:
                log.warning("%s: releasing the safe stop", reason)
            self._stop(reason, "shutdown")
        finally:
            try:
                self.guard.close()
            except Exception as exc:  # noqa: BLE001 — a full disk at close: the stop is out already
                log.error("closing the audit log failed: %s", exc)
            for s in (self.sock, self.out, self._wake_r, self._wake_w):
                s.close()

    def close(self) -> None:
        """Release the safe stop (unless observing), close the log and the sockets, if :meth:`serve` did not."""
        self._finish("proxy closed")

    def __enter__(self) -> "GuardProxy":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def run_in_thread(self, **serve_kwargs: bool | Callable[[], object] | None) -> threading.Thread:
        """Start :meth:`serve` in a daemon thread (for tests and embedding); returns the thread."""
        ev = threading.Event()
        t = threading.Thread(target=self.serve, kwargs={"ready": ev.set, **serve_kwargs}, daemon=True,
                             name="guard-proxy")
        t.start()
        ev.wait(5.0)
        return t
