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
opened ``O_APPEND`` and then ``fsync(2)``-ed, and only then does the guard
return the decision, so a command is never released before its record is on
disk.  ``write`` alone already survives the *process* being killed (the data
is in the kernel's page cache); ``fsync`` is what survives a power cut or a
kernel crash.  ``fsync=False`` trades that for latency and is stated in the
``open`` record.

Reading after a crash: a last line without its newline, or one that is not
valid JSON, is a *torn* record (the writer died mid-line); :func:`read_audit`
keeps every complete record and reports the torn one.  Re-opening a log whose
last line is torn first terminates that line, so new records never merge into
it (the reader then reports it as a corrupt line, with its number).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from pathlib import Path

from ..errors import ModboatVerifyError

__all__ = ['AuditError', 'AuditLog', 'AuditContents', 'read_audit', 'summarize', 'format_summary', 'jsonable']


class AuditError(ModboatVerifyError, ValueError):
    """An audit log cannot be opened, written or read (names the file and the cause)."""


def jsonable(value):
    """``value`` with non-finite floats replaced by None and numpy scalars/arrays made plain.

    JSON has no NaN or infinity; a clearance that was not computed (NaN) or a
    bound of ``-inf`` is recorded as ``null``.

    Examples
    --------
    >>> jsonable({"a": float("nan"), "b": [1.0, float("inf")]})
    {'a': None, 'b': [1.0, None]}
    """
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    tolist = getattr(value, "tolist", None)  # numpy scalars and arrays
    if tolist is not None:
        return jsonable(tolist())
    return repr(value)


class AuditLog:
    """Append-only JSON-lines writer; every record is on disk when :meth:`write` returns.

    Parameters
    ----------
    path : str or path-like
        Created if absent; appended to if present (never truncated).
    fsync : bool
        ``fsync(2)`` after every record (default).  Without it a killed process
        still loses nothing, but a power cut may.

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

    def __init__(self, path, *, fsync: bool = True):
        if not isinstance(fsync, bool):
            raise TypeError(f"fsync={fsync!r} must be True or False")
        self.path = Path(path)
        self.fsync = fsync
        self.records_written = 0
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise AuditError(f"audit log {str(self.path)!r} cannot be opened for appending: {exc}") from None
        try:
            self._terminate_torn_tail()
        except OSError as exc:
            os.close(self._fd)
            raise AuditError(f"audit log {str(self.path)!r} cannot be read back: {exc}") from None

    def _terminate_torn_tail(self) -> None:
        size = os.fstat(self._fd).st_size
        if size == 0:
            return
        with open(self.path, "rb") as fh:
            fh.seek(size - 1)
            last = fh.read(1)
        if last != b"\n":
            # A writer died mid-record: end that line so our first record starts a line of its own.
            self._write_bytes(b"\n")

    @property
    def closed(self) -> bool:
        return self._fd is None

    def _write_bytes(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        if self.fsync:
            os.fsync(self._fd)

    def write(self, record: dict) -> None:
        """Append one record (a JSON object) and make it durable before returning.

        Raises
        ------
        AuditError
            The log is closed, or the write or fsync failed (disk full, I/O error).
        """
        if self._fd is None:
            raise AuditError(f"audit log {str(self.path)!r} is closed")
        try:
            line = json.dumps(record, allow_nan=False, separators=(",", ":"))
        except (TypeError, ValueError):
            line = json.dumps(jsonable(record), allow_nan=False, separators=(",", ":"))
        try:
            self._write_bytes(line.encode("utf-8") + b"\n")
        except OSError as exc:
            raise AuditError(f"audit log {str(self.path)!r} could not be written: {exc}") from None
        self.records_written += 1

    def close(self, record: dict | None = None) -> None:
        """Write a final ``close`` record (``record`` adds fields to it) and close the file; idempotent."""
        if self._fd is None:
            return
        try:
            closing = {"type": "close", "time_unix_s": time.time(), "records": self.records_written + 1}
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


def read_audit(path) -> AuditContents:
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


def summarize(path_or_contents) -> dict:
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
        ``events`` by kind, ``torn`` and ``corrupt`` lines, and the ``open`` /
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
    least = {
        "least_cycle_clearance_m": None,
        "least_transition_clearance_m": None,
        "least_input_clearance_m": None,
    }
    where: dict[str, dict] = {}
    observe = 0
    opens = closes = 0
    interventions = []
    for r in c.records:
        t = r.get("type")
        if t == "open":
            opens += 1
        elif t == "close":
            closes += 1
        elif t == "event":
            k = str(r.get("event"))
            events[k] = events.get(k, 0) + 1
        elif t == "decision":
            v = str(r.get("verdict"))
            by_verdict[v] = by_verdict.get(v, 0) + 1
            if r.get("observe"):
                observe += 1
            if v != "pass":
                interventions.append({"cycle": r.get("cycle"), "verdict": v, "reasons": (r.get("reasons") or [])[:3]})
            for key, src, pair_key in (
                ("least_cycle_clearance_m", "least_cycle_clearance_m", "least_cycle_pair"),
                ("least_transition_clearance_m", "least_transition_clearance_m", "least_transition_pair"),
                ("least_input_clearance_m", "least_input_clearance_m", "least_input_pair"),
            ):
                x = r.get(src)
                if isinstance(x, (int, float)) and (least[key] is None or x < least[key]):
                    least[key] = x
                    where[key] = {"cycle": r.get("cycle"), "pair": r.get(pair_key)}
            for lst, key in ((check_t, "check_time_s"), (lat_t, "latency_s")):
                x = r.get(key)
                if isinstance(x, (int, float)):
                    lst.append(float(x))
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
        why = "; ".join(it["reasons"]) if it["reasons"] else ""
        lines.append(f"  cycle {it['cycle']}: {it['verdict']}: {why[:160]}")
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
    if summary["torn"]:
        lines.append(f"torn last line {summary['torn']['line']} (writer stopped mid-record): ignored")
    for bad in summary["corrupt"]:
        lines.append(f"corrupt line {bad['line']}: ignored")
    if not summary["clean_close"]:
        lines.append("the log was not closed cleanly (no close record after the last open)")
    return "\n".join(lines)
