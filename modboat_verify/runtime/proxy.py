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

Every stop is the guard's stored stop plan (:mod:`~modboat_verify.runtime.stop_plan`),
executed one command per cycle: the proxy sends its next command one period
(plus :data:`PLAN_SPACING`) after the one before, so that the firmware, which
applies the newest message at its next cycle boundary, never skips one (a
command it applies twice repeats a proven cycle from its own boundary).  A
watchdog starts the plan when no valid command (one that passed or was
repaired) has arrived for ``watchdog_periods`` periods of the last released
command, and sends the hold (amplitude 0, jump of length zero) again every
``watchdog_periods`` periods while the silence lasts; nothing else resets it.
A rejected command releases the plan's next command and the proxy carries on
with the rest.  SIGINT and SIGTERM send the whole plan, one command per cycle,
then close the audit log cleanly.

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
    resolve_address,
    stop_messages,
)

if TYPE_CHECKING:  # annotations only
    from .decision import Decision
    from .guard import Guard

__all__ = ['format_boat_message', 'load_boats', 'parse_address', 'load_formatter', 'AllowList', 'GuardProxy',
           'DEFAULT_MAX_BYTES', 'stop_messages']

log = logging.getLogger("modboat_verify.runtime.proxy")

#: each command of a stop plan is sent this many periods after the one before (> 1: never skipped)
PLAN_SPACING = 1.05

#: s: the most time one wake-up spends reading datagrams before the watchdog, signals and decisions get a turn
DRAIN_BUDGET_S = 0.02

#: datagrams above this many bytes are dropped (a 30 x 30 command is about 50 kB)
DEFAULT_MAX_BYTES = 65_000
# the kernel's receive time stamp of each datagram (Linux: SO_TIMESTAMPNS = 35, not exported by Python)
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform.startswith("linux") else None)
_MAX_SEQ = 2**63
#: How far ``seq`` (within one ``epoch``) or ``epoch`` may jump ahead of the last accepted, and the largest first
#: ``seq`` of an epoch: one absurd value never locks the controller out.  A controller that restarts its
#: sequence sends a larger ``epoch`` (e.g. its start count) with ``seq`` from 0.
SEQ_WINDOW = 2**32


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
        # Every address is resolved once, here: a send never waits for a name server, and a name that does
        # not resolve is an error at start, not a boat left unserved.
        listen_family, listen_addr = resolve_address(tuple(listen), what="listen")
        self.boats = {k: resolve_address(a, what=f"boat {k}")[1] for k, a in self.boats.items()}
        self._boat_families = {k: socket.AF_INET6 if len(a) == 4 else socket.AF_INET for k, a in self.boats.items()}
        for k, a in self.boats.items():
            if listen_addr[1] != 0 and a[:2] == listen_addr[:2]:
                raise ValueError(f"boat {k}'s address {a[0]}:{a[1]} is the proxy's own --listen address")
        self._boat_addrs = {a[:2] for a in self.boats.values()}
        self.sock = socket.socket(listen_family, socket.SOCK_DGRAM)
        try:  # room for bursts (the kernel caps it at net.core.rmem_max)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        except OSError:
            pass
        self.sock.bind(listen_addr)
        self.sock.setblocking(False)
        bound = self.sock.getsockname()
        for k, a in self.boats.items():
            if a[:2] == bound[:2]:
                self.sock.close()
                raise ValueError(f"boat {k}'s address {a[0]}:{a[1]} is the proxy's own listening address")
        self._kernel_stamps = False
        if _SO_TIMESTAMPNS is not None:
            try:
                _keep_stamping()
                self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self._kernel_stamps = True
            except OSError:
                pass
        self.out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.out6 = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM) if (
            socket.AF_INET6 in self._boat_families.values() or listen_family == socket.AF_INET6) else None
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop_reason = None
        self._closed = False
        self._lock = threading.Lock()
        self._last_seq = None
        self._drops = DropCounts()
        self._next_summary = 0.0
        self._deadline = math.inf
        self._plan_next = math.inf  # when the stop plan's next command is due (inf: no plan in progress)
        self._plan_origin = "watchdog"
        self._last_stop_release = -math.inf
        self._screen_received = None
        self._held = None  # (best, time held): a command waiting for the stop plan's next command to be due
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
                self._sock_for(addr).sendto(msg, addr)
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
        """The guard's own stop failed: its stored plan's next command, straight to the boats, unlogged.

        The plan was proven when it was stored; nothing unchecked is sent
        unless no plan is stored at all (observe mode).
        """
        try:
            d = self.guard._plain_stop([why], time.perf_counter())
            self._release(d)
            log.error("stop plan's next command sent to every boat without a record: %s", why)
        except Exception as exc:  # noqa: BLE001 — the last resort: amplitude 0 on the previous centrelines
            prev = self.guard.previous
            phi0 = {b["id"]: b["phi0"] for b in prev["boats"]}
            for addr, msg in stop_messages(self.boats, phi0, period_s=prev["period_s"], cycle=self.guard.cycle + 1,
                                           session=self.session):
                try:
                    self._sock_for(addr).sendto(msg, addr)
                    self.stats["sent"] += 1
                except OSError:
                    self.stats["send_errors"] += 1
            log.error("plain stop sent to every boat: %s (%s)", why, exc)

    def _stop(self, reason: str, origin: str) -> None:
        """Release the stop plan's next command (logged) and schedule the rest; never raises."""
        if self.guard.observe:
            log.warning("%s (observe mode: the stop plan is NOT sent)", reason)
            self.guard.event(origin, detail=f"observe mode: stop not sent: {reason}")
            return
        try:
            d = self.guard.safe_stop(reason, origin=origin)
            self._release(d)
            log.warning("%s: sent %s", reason, d.reasons[-1] if d.reasons else "the stop")
        except Exception as exc:  # noqa: BLE001
            self._plain_stop(f"{reason}; the guard's stop failed ({type(exc).__name__}: {exc})")
        self._after_stop(origin)

    def _after_stop(self, origin: str) -> None:
        """A stop plan's command went out: the next one is due one spaced period later, if any is left."""
        now = time.monotonic()
        self._last_stop_release = now
        if self.guard.stopping:
            self._plan_origin = origin
            self._plan_next = now + PLAN_SPACING * self.guard.period_s
        else:
            self._plan_next = math.inf

    def _plan_due(self) -> None:
        self._stop(f"{self._plan_origin}: continuing the stop plan", self._plan_origin)

    def _sock_for(self, addr):
        return self.out6 if len(addr) == 4 else self.out

    def _send_reply(self, decision, sender, seq, waited_s: float, request_bytes: int = 65507) -> None:
        """One datagram to the controller: never to a boat's address, never larger than the request."""
        if sender[:2] in self._boat_addrs or sender not in self.allow:
            log.warning("no reply to %s:%s: not a controller address", sender[0], sender[1])
            return
        base = {"cycle": decision.cycle, "verdict": decision.verdict}
        if seq is not None:
            if seq[0]:
                base["epoch"] = seq[0]
            base["seq"] = seq[1]
        reasons = [r[:300] for r in decision.reasons[:8]]
        waited = {"waited_s": round(waited_s, 6)}
        # fewer reasons until it fits in the request's size; then without waited_s; at the least cycle, verdict, seq
        tries = [dict(base, reasons=reasons[:k], **waited) for k in range(len(reasons), -1, -1)] + [base]
        for rec in tries:
            data = json.dumps(rec).encode("utf-8")
            if len(data) <= request_bytes:
                break
        if len(data) > request_bytes:
            return  # not even the verdict fits: an amplifier is worse than no reply
        try:
            self.sock.sendto(data, sender)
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
        self._screen_received = None
        lossy: list = []

        def pairs(items):
            d = dict(items)
            if len(d) != len(items):
                lossy.append("duplicate keys")
            return d

        def constant(name):
            lossy.append(name)
            return float(name.replace("Infinity", "inf"))

        try:
            text = data.decode("utf-8")
            if not text[:64].lstrip().startswith("{"):  # not an object: not parsed (64 kB arrays cost ms each)
                drops.add("not a JSON object", sender, data, "does not begin with '{'")
                return None
            obj = json.loads(text, object_pairs_hook=pairs, parse_constant=constant)
        except UnicodeDecodeError as exc:
            drops.add("not UTF-8", sender, data, str(exc))
            return None
        except Exception as exc:  # noqa: BLE001 — JSONDecodeError, RecursionError, int digit limit ...
            drops.add("not JSON", sender, data, f"{type(exc).__name__}: {exc}")
            return None
        if not isinstance(obj, dict):
            drops.add("not a JSON object", sender, data, type(obj).__name__)
            return None
        if lossy:  # the parsed object does not say everything the text held: the log keeps the text
            self._screen_received = text
        return obj

    def _take_seq(self, obj: dict, sender, data, newest_seq):
        """Pop ``seq`` and ``epoch``; ``(ok, (epoch, seq))``; see :data:`SEQ_WINDOW` for what is accepted."""
        if "seq" not in obj:
            if "epoch" in obj:
                obj.pop("epoch")
                self._drops.add("bad seq", sender, data, "epoch without seq")
                return False, None
            return True, None
        seq = obj.pop("seq")
        epoch = obj.pop("epoch", 0)
        for name, v in (("seq", seq), ("epoch", epoch)):
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < _MAX_SEQ:
                self._drops.add("bad seq", sender, data, f"{name} must be an integer in 0..2**63-1")
                return False, None
        seen = [x for x in (self._last_seq, newest_seq) if x is not None]
        last = max(seen) if seen else None
        key = (epoch, seq)
        if last is None:
            if seq >= SEQ_WINDOW:
                self._drops.add("seq beyond the window", sender, data,
                                f"the first seq of an epoch must be < {SEQ_WINDOW}; got {seq}")
                return False, None
            return True, key
        if key <= last:
            self._drops.add("replayed or reordered (seq)", sender, data, f"(epoch, seq) {key} <= last {last}")
            return False, None
        if (epoch == last[0] and seq > last[1] + SEQ_WINDOW) or (epoch > last[0] and (
                epoch > last[0] + SEQ_WINDOW or seq >= SEQ_WINDOW)):
            self._drops.add("seq beyond the window", sender, data,
                            f"(epoch, seq) {key} jumps more than {SEQ_WINDOW} beyond the last {last}")
            return False, None
        return True, key

    def _drain(self):
        """Read every waiting datagram; the newest JSON object, its sender, seq and age (or None)."""
        best = None
        t_end = time.monotonic() + DRAIN_BUDGET_S
        for _ in range(self.max_drain):
            if self._stop_reason is not None or time.monotonic() >= min(self._deadline, self._plan_next, t_end):
                break  # bounded work: checked between datagrams, whatever they are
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
            best = (obj, sender, seq, age, time.monotonic(), len(data), self._screen_received)
            if self._stop_reason is not None or time.monotonic() >= min(self._deadline, self._plan_next, t_end):
                break  # bounded work: a signal, the watchdog or the stop plan's next command is due
        return best

    def _decide(self, best, held_s: float = 0.0) -> None:
        obj, sender, seq, age0, t_read, nbytes, received = best
        age = age0 + (time.monotonic() - t_read) - held_s  # the wait for a stop plan's pace is not staleness
        bound = self._freshness()
        if age > bound:
            self._drops.add("stale", sender, None, f"waited {age * 1e3:.1f} ms > freshness bound {bound * 1e3:.1f} ms")
            return
        if seq is not None:
            self._last_seq = seq
        d = self.guard.check(obj) if received is None else self.guard.check(obj, received=received)
        self.stats["decisions"] += 1
        self._release(d)
        if self.reply:
            self._send_reply(d, sender, seq, age, nbytes)
        if d.logged is False:
            log.error("cycle %d: audit record not written (disk full?); released the safe stop; retrying the write",
                      d.cycle)
        if d.verdict in ("pass", "repaired"):
            self._deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
            self._plan_next = math.inf  # the controller is back: its command has a plan of its own
        else:
            log.warning("cycle %d %s: %s; sent %s", d.cycle, d.verdict, "; ".join(d.reasons[:2]),
                        d.reasons[-1] if d.reasons else "the stop")
            if d.released is not None and not self.guard.observe:
                self._after_stop("rejected")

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
        d = (self.guard.check(obj) if self._screen_received is None
             else self.guard.check(obj, received=self._screen_received))
        self.stats["decisions"] += 1
        self._release(d)
        if self.reply:
            self._send_reply(d, sender, seq, 0.0, len(data))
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
        if self._plan_next < math.inf:  # a plan in progress goes on at its own pace (never a command skipped)
            self.guard.event("watchdog", detail=f"{reason}; the stop plan in progress continues")
            return
        self._stop(reason, "watchdog")

    def _contain(self, exc: BaseException) -> None:
        """An exception escaped the handling of datagrams: log it, release the stop, keep serving."""
        self.stats["contained"] += 1
        log.error("error while handling datagrams (contained; releasing the safe stop):\n%s",
                  "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))[-4000:])
        if self._plan_next < math.inf:
            return  # a plan in progress goes on at its own pace
        self._stop(f"proxy error ({type(exc).__name__}: {str(exc)[:300]})", "contained")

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
        if now >= self._plan_next:
            held, self._held = self._held, None
            if held is not None:  # the controller's newest command, decided when the plan's next command is due
                self._decide(held[0], held_s=now - held[1])
            else:
                self._plan_due()
        if now >= self._deadline:
            self._watchdog()
            self._deadline = time.monotonic() + self.watchdog_periods * self.guard.period_s
        wake = min(self._deadline, self._plan_next)
        if self._drops or (self.guard.audit_log is not None and self.guard.audit_log.pending):
            wake = min(wake, self._next_summary)
        timeout = max(0.0, wake - time.monotonic())
        r, _, _ = select.select([self.sock, self._wake_r], [], [], timeout)
        if self._stop_reason is not None:
            return
        if self.sock in r:
            best = self._drain()
            if best is not None:
                if self._plan_next < math.inf and time.monotonic() < self._plan_next:
                    # A stop plan in progress sets the pace: what is released next waits until its command is
                    # due, so that the firmware never skips one.  The newest command waits there (latest wins).
                    if self._held is not None:
                        self._drops.add("superseded by a newer command", self._held[0][1])
                    self._held = (best, time.monotonic())
                else:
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
            self._run_plan(reason, "shutdown")
        finally:
            try:
                self.guard.close()
            except Exception as exc:  # noqa: BLE001 — a full disk at close: the stop is out already
                log.error("closing the audit log failed: %s", exc)
            for s in (self.sock, self.out, self.out6, self._wake_r, self._wake_w):
                if s is None:
                    continue
                s.close()

    def _run_plan(self, reason: str, origin: str) -> None:
        """Send the whole stop plan, one command per spaced period, before returning (shutdown)."""
        if self.guard.observe:
            self._stop(reason, origin)
            return
        if self._plan_next < math.inf:  # part-way through a plan: its next command when it is due
            time.sleep(max(0.0, self._plan_next - time.monotonic()))
        self._stop(reason, origin)
        for _ in range(self.guard.stop_steps + 1):
            if self._plan_next == math.inf:
                break
            time.sleep(max(0.0, self._plan_next - time.monotonic()))
            self._stop(f"{reason}: continuing the stop plan", origin)

    def close(self) -> None:
        """Send the stop plan (unless observing), close the log and the sockets, if :meth:`serve` did not."""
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
