"""The guard's append-only audit log: one JSON line per decision, durable before release.

Format (JSON Lines, UTF-8, one object per line, ``\\n``-terminated):

- ``{"type": "open", ...}`` when a guard starts writing: the configuration,
  design hash, margin, motor model, mode, and the package version;
- ``{"type": "decision", "cycle": n, "verdict": ..., "input": ..., "output":
  ..., "released": ..., "reasons": [...], "least_cycle_clearance_m": ...,
  "least_cycle_pair": [kind, id_a, id_b], "least_transition_clearance_m":
  ..., "least_transition_pair": ..., "check_time_s": ..., "latency_s": ...,
  "time_unix_s": ...}`` for every decision (see :mod:`modboat_verify.runtime.guard`);
- ``{"type": "event", "event": ..., "detail": ...}`` for things that are not
  decisions (a dropped datagram, the watchdog firing, a shutdown);
- ``{"type": "close", ...}`` when the log is closed cleanly.

Durability: each record is written with a single ``write(2)`` on a file
opened ``O_APPEND`` and then ``fdatasync(2)``-ed (``fsync`` where there is
none: the data and the file size, not the time stamps), and only then does the guard
return the decision, so a command is never released before its record is on
disk.  ``write`` alone already survives the *process* being killed (the data
is in the kernel's page cache); ``fsync`` is what survives a power cut or a
kernel crash.  ``fsync=False`` trades that for latency and is stated in the
``open`` record.

Never a torn record: the writer keeps the offset just past its last complete
record.  Opening a log whose last line has no newline (a writer died
mid-record) truncates it there, and writes an ``event`` record
``torn_tail_truncated`` with the bytes cut, so the tear is still reported;
a write that fails part-way (disk full) is truncated back the same way before
anything else is appended.  :func:`read_audit` still tolerates a torn last line
written by something else, and reports it.

Disk full: a record that cannot be written raises :class:`AuditError` (the
guard then releases only the stop).  :meth:`AuditLog.write_or_defer` instead
keeps the record in memory and writes it, in order, before the next record
that succeeds, so a stop released while the disk was full still gets its
record once there is room again.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

from ..errors import ModboatVerifyError

def _sync(fd: int) -> None:
    """``fdatasync``: the data and the file size (all a reader needs), not the time stamps; else ``fsync``."""
    getattr(os, "fdatasync", os.fsync)(fd)


__all__ = ['AuditError', 'AuditLocked', 'AuditLog', 'last_released', 'AuditContents', 'read_audit', 'summarize', 'format_summary', 'jsonable']


class AuditError(ModboatVerifyError, ValueError):
    """An audit log cannot be opened, written or read (names the file and the cause)."""


class AuditLocked(AuditError):
    """Another writer holds the audit log's lock (a second ``guard serve`` on the same file)."""


def jsonable(value):
    """``value`` with non-finite floats replaced by None and numpy scalars/arrays made plain.

    JSON has no NaN or infinity; a clearance that was not computed (NaN) or a
    bound of ``-inf`` is recorded as ``null``.

    Examples
    --------
    >>> jsonable({"a": float("nan"), "b": [1.0, float("inf")]})
    {'a': None, 'b': [1.0, None]}
    """
    return _jsonable(value, 0)


_MAX_DEPTH = 32  # deeper values are recorded as a placeholder (a record is a few levels deep)
_MAX_INT_BITS = 4096  # larger integers are recorded by their size (JSON encoders refuse > 4300 digits)


def _jsonable(value, depth):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, int):
        return value if value.bit_length() <= _MAX_INT_BITS else f"<integer of {value.bit_length()} bits>"
    if isinstance(value, str):
        return value
    if depth >= _MAX_DEPTH and isinstance(value, (dict, list, tuple)):
        return f"<{type(value).__name__} nested deeper than {_MAX_DEPTH} levels>"
    if isinstance(value, dict):
        return {str(k)[:200]: _jsonable(v, depth + 1) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v, depth + 1) for v in value]
    tolist = getattr(value, "tolist", None)  # numpy scalars and arrays
    if tolist is not None:
        try:
            return _jsonable(tolist(), depth + 1)
        except Exception:  # noqa: BLE001
            pass
    try:
        return repr(value)[:200]
    except Exception:  # noqa: BLE001 — a value's repr must never keep a record from being written
        return f"<{type(value).__name__}>"


class AuditLog:
    """Append-only JSON-lines writer; every record is on disk when :meth:`write` returns.

    Parameters
    ----------
    path : str or path-like
        Created if absent; appended to if present (never truncated).
    fsync : bool
        ``fsync(2)`` after every record (default).  Without it a killed process
        still loses nothing, but a power cut may.
    writer : callable, optional
        Writes like ``os.write(fd, data) -> int`` (the default), e.g. a
        stand-in for a disk that fills up.

    Raises
    ------
    AuditError
        The file cannot be opened for appending.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "audit.jsonl")
    >>> with AuditLog(p) as log:
    ...     log.write({"type": "event", "event": "hello"})
    >>> [r["type"] for r in read_audit(p).records]
    ['event', 'close']
    """

    def __init__(self, path: str | os.PathLike[str], *, fsync: bool = True,
                 writer: Callable[[int, memoryview], int] | None = None) -> None:
        if not isinstance(fsync, bool):
            raise TypeError(f"fsync={fsync!r} must be True or False")
        if writer is not None and not callable(writer):
            raise TypeError(f"writer={writer!r} must be callable like os.write(fd, data) -> int")
        self.path = Path(path)
        self.fsync = fsync
        self.records_written = 0
        self.last_write_s = None
        self.write_errors = 0
        self.truncated = None  # the torn tail cut on open, if any: {"offset": int, "bytes": int, "text": str}
        self._os_write = writer if writer is not None else os.write
        self._pending: list[bytes] = []
        self.pending_dropped = 0
        try:
            self._fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise AuditError(f"audit log {str(self.path)!r} cannot be opened for appending: {exc}") from None
        self._fd_missing = False
        self._lock_or_refuse()
        try:
            self._good = self._truncate_torn_tail()
        except OSError as exc:
            os.close(self._fd)
            raise AuditError(f"audit log {str(self.path)!r} cannot be read back or truncated: {exc}") from None
        if self.truncated is not None:
            self.write_or_defer({"type": "event", "time_unix_s": time.time(), "event": "torn_tail_truncated",
                                 **self.truncated})

    def _lock_or_refuse(self) -> None:
        """One writer per log: an exclusive ``flock`` before anything is read back, cut or written."""
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(self._fd)
            self._fd = None
            raise AuditLocked(f"audit log {str(self.path)!r} is locked by another writer (another guard serve on "
                              f"the same log?): {exc}; nothing was written") from None
        st = os.fstat(self._fd)
        self._inode = (st.st_dev, st.st_ino)

    def replaced(self) -> bool:
        """True when the path no longer names the file this log writes (deleted, moved, replaced)."""
        if self._fd is None:
            return False
        try:
            st = os.stat(self.path)
        except OSError:
            return True
        return (st.st_dev, st.st_ino) != self._inode

    def reopen(self) -> None:
        """Open the path again after :meth:`replaced` (a new file, locked like the first).

        Raises
        ------
        AuditError
            It cannot be opened or is locked by another writer; this log stays
            closed for writing (every write fails, so the guard fails closed).
        """
        old, self._fd = self._fd, None
        if old is not None:
            try:
                os.close(old)
            except OSError:
                pass
        try:
            self._fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise AuditError(f"audit log {str(self.path)!r} cannot be opened again: {exc}") from None
        self._lock_or_refuse()
        try:
            self._good = self._truncate_torn_tail()
        except OSError as exc:
            raise AuditError(f"audit log {str(self.path)!r} cannot be read back: {exc}") from None

    #: at most this many records wait in memory while the disk is full (the oldest are kept)
    MAX_PENDING = 10_000

    def _truncate_torn_tail(self) -> int:
        """Cut a last line without its newline; return the offset past the last complete record."""
        size = os.fstat(self._fd).st_size
        if size == 0:
            return 0
        chunk = 1 << 16
        end = size
        with open(self.path, "rb") as fh:
            while end > 0:
                start = max(0, end - chunk)
                fh.seek(start)
                block = fh.read(end - start)
                k = block.rfind(b"\n")
                if k >= 0:
                    good = start + k + 1
                    break
                end = start
            else:
                good = 0
            if good < size:
                fh.seek(good)
                text = fh.read(min(size - good, 200)).decode("utf-8", errors="replace")
        if good < size:
            os.ftruncate(self._fd, good)
            self.truncated = {"offset": good, "bytes": size - good, "text": text}
        return good

    @property
    def closed(self) -> bool:
        return self._fd is None

    @property
    def pending(self) -> int:
        """Records waiting in memory for the disk (see :meth:`write_or_defer`)."""
        return len(self._pending)

    def _write_bytes(self, data: bytes, sync: bool = True) -> None:
        t0 = time.perf_counter()
        view = memoryview(data)
        try:
            while view:
                n = self._os_write(self._fd, view)
                view = view[n:]
            if self.fsync and sync:
                _sync(self._fd)
        except OSError:
            # Never leave a torn record: cut back to the end of the last complete one.
            try:
                os.ftruncate(self._fd, self._good)
            except OSError:
                pass
            raise
        self._good += len(data)
        self.last_write_s = time.perf_counter() - t0  # the write(2) and fsync of the last record, s

    def _encode(self, record) -> bytes:
        try:
            line = json.dumps(record, allow_nan=False, separators=(",", ":"))
        except Exception:  # noqa: BLE001 — NaN, numpy values, deep nesting, huge integers: make it plain
            line = json.dumps(jsonable(record), allow_nan=False, separators=(",", ":"))
        return line.encode("utf-8") + b"\n"

    def _flush_pending(self) -> None:
        while self._pending:
            self._write_bytes(self._pending[0])
            self._pending.pop(0)
            self.records_written += 1

    def write(self, record: dict) -> None:
        """Append one record (a JSON object) and make it durable before returning.

        Records deferred by :meth:`write_or_defer` are written first, in order.

        Raises
        ------
        AuditError
            The log is closed, or the write or fsync failed (disk full, I/O
            error); the file then ends at its last complete record.
        """
        if self._fd is None:
            raise AuditError(f"audit log {str(self.path)!r} is closed")
        self._follow_path()
        data = self._encode(record)
        try:
            self._flush_pending()
            self._write_bytes(data)
        except OSError as exc:
            self.write_errors += 1
            raise AuditError(f"audit log {str(self.path)!r} could not be written: {exc}") from None
        self.records_written += 1

    def write_or_defer(self, record: dict, *, sync: bool = True) -> bool:
        """Append ``record``, or keep it in memory for the next write that succeeds; True when written.

        For records that must not be lost but whose write must not stop
        anything (the record of a stop released while the disk is full,
        aggregate drop counts).  At most :attr:`MAX_PENDING` records wait;
        beyond that they are counted in :attr:`pending_dropped`.  With
        ``sync=False`` the record is written but not flushed: the next flushed
        record makes it durable (for records that gate nothing, such as drop
        counts, so a flood never costs a flush).
        """
        if self._fd is None:
            raise AuditError(f"audit log {str(self.path)!r} is closed")
        try:
            self._follow_path()
        except AuditError:
            self._defer(self._encode(record))
            return False
        data = self._encode(record)
        try:
            self._flush_pending()
            self._write_bytes(data, sync)
        except OSError:
            self._defer(data)
            return False
        self.records_written += 1
        return True

    def _defer(self, data: bytes) -> None:
        self.write_errors += 1
        if len(self._pending) < self.MAX_PENDING:
            self._pending.append(data)
        else:
            self.pending_dropped += 1

    def _follow_path(self) -> None:
        """A log deleted or replaced under the writer: reopen the path; AuditError (fail closed) until it can."""
        if self._fd_missing or self.replaced():
            try:
                if not self._fd_missing:
                    self._fd_missing = True
                self.reopen()
            except AuditError as exc:
                self._fd = self._fd if self._fd is not None else os.open(os.devnull, os.O_WRONLY)
                raise AuditError(f"audit log {str(self.path)!r} was deleted or replaced and cannot be reopened "
                                 f"({exc}); failing closed") from None
            self._fd_missing = False
            self._pending.insert(0, self._encode({"type": "event", "time_unix_s": time.time(),
                                                  "event": "log_replaced",
                                                  "detail": "the log file was deleted or replaced; reopened"}))

    def retry(self) -> bool:
        """Try to write the deferred records now; True when none is left."""
        if self._fd is None or not self._pending:
            return not self._pending
        try:
            self._flush_pending()
        except OSError:
            self.write_errors += 1
            return False
        return True

    def close(self, record: dict | None = None) -> None:
        """Write a final ``close`` record (``record`` adds fields to it) and close the file; idempotent."""
        if self._fd is None:
            return
        try:
            closing = {"type": "close", "time_unix_s": time.time(), "records": self.records_written + 1}
            if self.pending_dropped:
                closing["records_lost_disk_full"] = self.pending_dropped
            if record:
                closing.update(record)
            self.write(closing)
        finally:
            fd, self._fd = self._fd, None
            os.close(fd)

    def __enter__(self) -> "AuditLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # a forgotten log still releases its descriptor (no close record: it was not clean)
        fd = getattr(self, "_fd", None)
        if fd is not None:
            try:
                os.close(fd)
            except OSError:
                pass


@dataclasses.dataclass(frozen=True)
class AuditContents:
    """What :func:`read_audit` found.

    Attributes
    ----------
    records : list of dict
        Every complete record, in file order.
    torn : dict or None
        The torn last line (``{"line": n, "text": ...}``, text cut to 200
        characters), if the writer died mid-record.
    corrupt : list of dict
        Other lines that are not JSON objects (``{"line": n, "text": ...}``),
        e.g. a record torn by an earlier crash and then terminated on re-open.
    """

    records: list
    torn: dict | None
    corrupt: list

    @property
    def decisions(self) -> list:
        return [r for r in self.records if r.get("type") == "decision"]


def read_audit(path: str | Path) -> AuditContents:
    """Read an audit log, tolerating (and reporting) a torn last line.

    Raises
    ------
    AuditError
        The file cannot be read.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "a.jsonl")
    >>> _ = open(p, "w").write('{"type": "event"}\\n{"type": "deci')
    >>> c = read_audit(p)
    >>> len(c.records), c.torn["line"]
    (1, 2)
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise AuditError(f"audit log {str(p)!r} cannot be read: {exc}") from None
    lines = data.split(b"\n")
    ends_clean = data.endswith(b"\n") or not data
    if ends_clean:
        lines = lines[:-1]  # the empty piece after the final newline
    records, corrupt = [], []
    torn = None
    for i, raw in enumerate(lines):
        lineno = i + 1
        last = i == len(lines) - 1
        try:
            rec = json.loads(raw.decode("utf-8"))
            ok = isinstance(rec, dict)
        except (UnicodeDecodeError, json.JSONDecodeError):
            ok = False
        if ok and not (last and not ends_clean):
            records.append(rec)
            continue
        text = raw[:200].decode("utf-8", errors="replace")
        if last and not ends_clean:
            # No newline: the writer died mid-record.  Even a complete-looking object is not
            # trusted, because every record is written together with its newline.
            torn = {"line": lineno, "text": text}
        elif raw.strip():
            corrupt.append({"line": lineno, "text": text})
    return AuditContents(records=records, torn=torn, corrupt=corrupt)


def _lines_from_end(fh, chunk: int = 1 << 16, only: list | None = None):
    """The file's complete lines, last first, read block by block from its end (memory: one block).

    While ``only`` holds a byte string, only the lines that contain it are
    yielded, found by a search of each block rather than by splitting it.
    """
    fh.seek(0, os.SEEK_END)
    end = fh.tell()
    rest = b""
    while end > 0:
        start = max(0, end - chunk)
        fh.seek(start)
        block = fh.read(end - start) + rest
        end = start
        first = block.find(b"\n")
        if first < 0:
            rest = block  # one line longer than the block: it continues in the block before
        else:
            rest, body = block[:first], block[first + 1:]
            if only:
                needle = only[0]
                k = body.rfind(needle)
                while k >= 0:
                    a = body.rfind(b"\n", 0, k) + 1
                    b = body.find(b"\n", k)
                    yield body[a:b if b >= 0 else len(body)]
                    k = body.rfind(needle, 0, a) if a > 0 else -1
                    if not only:
                        break
            else:
                for line in reversed(body.split(b"\n")):
                    if line:
                        yield line
        if len(rest) > 64 << 20:
            raise AuditError("an audit log line longer than 64 MiB: not a guard's log")
    if rest and (not only or only[0] in rest):
        yield rest


def last_released(path: str | Path, ids, count: int = 2) -> list | None:
    """The last ``count`` commands a guard released for boats ``ids``, oldest first, read from the log's end.

    A session opened for other boats ends the search (what came before it is
    not this configuration's state).  Torn or corrupt lines are skipped.
    Time and memory do not grow with the log's length beyond the records
    read back.

    Returns
    -------
    list of dict or None
        None when the file does not exist (a fresh install: no boat has been
        commanded through this log); ``[]`` when it holds no released command
        for ``ids``.

    Raises
    ------
    AuditError
        The file exists but cannot be read.
    """
    ids = list(ids)
    found: list = []  # newest first, from sessions opened for ``ids``
    pending: list = []  # newest first, since the last open record seen (its session not yet known)
    try:
        fh = open(path, "rb")
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise AuditError(f"audit log {str(path)!r} cannot be read: {exc}") from None
    only: list = []
    with fh:
        for raw in _lines_from_end(fh, only=only):
            full = len(found) + len(pending) >= count
            if full and not only:
                only.append(b'"open"')  # enough commands: only the open record that says whose they are is wanted
            if full and b'"open"' not in raw:
                continue
            try:
                rec = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, ValueError, RecursionError):
                continue
            if not isinstance(rec, dict):
                continue
            if rec.get("type") == "open":
                if rec.get("ids") != ids:
                    return found[:count][::-1]  # what came after this open belongs to another configuration
                found += pending
                pending = []
                if len(found) >= count:
                    break
                continue
            if rec.get("type") == "decision" and not full:
                rel = rec.get("released")
                rel = rec.get("output") if rel == "output" else rel
                if isinstance(rel, dict):
                    pending.append(rel)
        else:
            found += pending  # the file's start: a log without an open record keeps what it holds
    return found[:count][::-1]


def _percentiles(values, qs=(50, 90, 99)) -> dict:
    if not values:
        return {}
    v = sorted(values)
    out = {}
    for q in qs:
        # nearest-rank percentile: the smallest value with at least q% of the data at or below it
        k = max(1, math.ceil(q / 100.0 * len(v)))
        out[f"p{q}"] = v[k - 1]
    out["max"] = v[-1]
    return out


def summarize(path_or_contents: str | Path | AuditContents) -> dict:
    """Summarise an audit log: decisions by verdict, interventions, least clearance, latency.

    Parameters
    ----------
    path_or_contents : str, path-like or AuditContents

    Returns
    -------
    dict
        ``decisions`` (count), ``by_verdict``, ``interventions`` (repaired,
        rejected and guard-originated stops), ``observe_mode_decisions``,
        ``least_cycle_clearance_m`` / ``least_transition_clearance_m`` (with
        the cycle and pair where they occur, over what was *released*),
        ``least_input_clearance_m`` (over what the controller asked for),
        ``check_time_s`` and ``latency_s`` percentiles (p50, p90, p99, max),
        ``events`` by kind, ``dropped`` (datagrams not decided, by reason, from
        the proxy's aggregate records), ``torn`` and ``corrupt`` lines,
        ``torn_truncated`` (torn tails cut on re-open), and the ``open`` /
        ``close`` records seen (a log without a final close was not shut
        down cleanly).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "a.jsonl")
    >>> _ = open(p, "w").write('{"type": "decision", "cycle": 1, "verdict": "pass", "check_time_s": 1e-5}\\n')
    >>> s = summarize(p)
    >>> s["decisions"], s["by_verdict"]
    (1, {'pass': 1})
    """
    c = path_or_contents if isinstance(path_or_contents, AuditContents) else read_audit(path_or_contents)
    by_verdict: dict[str, int] = {}
    events: dict[str, int] = {}
    check_t, lat_t = [], []
    lat_pending = None
    least = {
        "least_cycle_clearance_m": None,
        "least_transition_clearance_m": None,
        "least_input_clearance_m": None,
    }
    where: dict[str, dict] = {}
    observe = 0
    opens = closes = 0
    interventions = []
    truncated: list[dict] = []
    dropped: dict[str, int] = {}
    for r in c.records:
        t = r.get("type")
        if t == "open":
            opens += 1
        elif t == "close":
            closes += 1
        elif t == "event":
            k = str(r.get("event"))
            events[k] = events.get(k, 0) + 1
            if k == "torn_tail_truncated":
                truncated.append({"offset": r.get("offset"), "bytes": r.get("bytes"), "text": r.get("text")})
            elif k == "dropped" and isinstance(r.get("counts"), dict):
                for reason, n in r["counts"].items():
                    if isinstance(n, int):
                        dropped[str(reason)] = dropped.get(str(reason), 0) + n
        elif t == "decision":
            v = str(r.get("verdict"))
            by_verdict[v] = by_verdict.get(v, 0) + 1
            if r.get("observe"):
                observe += 1
            if v != "pass":
                interventions.append({"cycle": r.get("cycle"), "verdict": v, "origin": r.get("origin"),
                                      "reasons": [str(x) for x in (r.get("reasons") or [])]})
            for key, src, pair_key in (
                ("least_cycle_clearance_m", "least_cycle_clearance_m", "least_cycle_pair"),
                ("least_transition_clearance_m", "least_transition_clearance_m", "least_transition_pair"),
                ("least_input_clearance_m", "least_input_clearance_m", "least_input_pair"),
            ):
                x = r.get(src)
                if isinstance(x, (int, float)) and (least[key] is None or x < least[key]):
                    least[key] = x
                    where[key] = {"cycle": r.get("cycle"), "pair": r.get(pair_key)}
            x = r.get("check_time_s")
            if isinstance(x, (int, float)):
                check_t.append(float(x))
            # A record cannot hold the time of its own write: the next decision's record carries it
            # (previous_write_s), and the latency is the two added; the last decision's is its own alone.
            w = r.get("previous_write_s")
            if lat_pending is not None and isinstance(w, (int, float)):
                lat_t[-1] = lat_pending + float(w)
            x = r.get("latency_s")
            lat_pending = float(x) if isinstance(x, (int, float)) else None
            if lat_pending is not None:
                lat_t.append(lat_pending)
    n = sum(by_verdict.values())
    out = {
        "decisions": n,
        "by_verdict": by_verdict,
        "interventions": len(interventions),
        "first_interventions": interventions[:10],
        "observe_mode_decisions": observe,
        **least,
        "where": where,
        "check_time_s": _percentiles(check_t),
        "latency_s": _percentiles(lat_t),
        "events": events,
        "opens": opens,
        "closes": closes,
        "clean_close": opens > 0 and closes >= opens,
        "torn": c.torn,
        "torn_truncated": truncated,
        "dropped": dropped,
        "corrupt": c.corrupt,
    }
    return out


def _mm(x) -> str:
    return "n/a" if x is None else f"{x * 1e3:.3f} mm"


def _us(x) -> str:
    return f"{x * 1e6:.1f} us"


def format_summary(summary: dict) -> str:
    """Human-readable text of :func:`summarize`'s result (mm and microseconds, units printed)."""
    lines = [f"decisions: {summary['decisions']}"]
    for v in ("pass", "repaired", "rejected", "stopped"):
        if v in summary["by_verdict"]:
            lines.append(f"  {v}: {summary['by_verdict'][v]}")
    for v, k in summary["by_verdict"].items():
        if v not in ("pass", "repaired", "rejected", "stopped"):
            lines.append(f"  {v}: {k}")
    lines.append(f"interventions (repaired, rejected, stopped): {summary['interventions']}")
    for it in summary["first_interventions"]:
        why = "; ".join(it["reasons"]) if it["reasons"] else ""  # whole: a reason cut short may hide what was sent
        lines.append(f"  cycle {it['cycle']}: {it['verdict']}: {why}")
    if summary["observe_mode_decisions"]:
        lines.append(f"observe mode (report only, not enforced): {summary['observe_mode_decisions']} decisions")
    for key, label in (
        ("least_cycle_clearance_m", "least clearance released, over a cycle"),
        ("least_transition_clearance_m", "least clearance released, over a cycle change"),
        ("least_input_clearance_m", "least clearance asked for by the controller"),
    ):
        w = summary["where"].get(key)
        at = f" (cycle {w['cycle']}, pair {w['pair']})" if w else ""
        lines.append(f"{label}: {_mm(summary[key])}{at}")
    for key, label in (("check_time_s", "check time"), ("latency_s", "check + log latency")):
        p = summary[key]
        if p:
            lines.append(f"{label}: " + ", ".join(f"{k} {_us(v)}" for k, v in p.items()))
    if summary["events"]:
        lines.append("events: " + ", ".join(f"{k} {v}" for k, v in sorted(summary["events"].items())))
    if summary.get("dropped"):
        lines.append("datagrams not decided: " + ", ".join(f"{k} {v}" for k, v in sorted(summary["dropped"].items())))
    if summary["torn"]:
        lines.append(f"torn last line {summary['torn']['line']} (writer stopped mid-record): ignored")
    for t in summary.get("torn_truncated", []):
        lines.append(f"torn record of {t['bytes']} bytes cut at byte {t['offset']} when the log was re-opened "
                     f"(writer stopped mid-record): {str(t['text'])[:60]!r}")
    for bad in summary["corrupt"]:
        lines.append(f"corrupt line {bad['line']}: ignored")
    if not summary["clean_close"]:
        lines.append("the log was not closed cleanly (no close record after the last open)")
    return "\n".join(lines)
