"""The audit log: durable before release, append-only, torn lines tolerated, summaries right."""

from __future__ import annotations

import json
import math
import os

import pytest

from modboat_verify import Lattice
from modboat_verify.runtime.audit import AuditError, AuditLog, format_summary, jsonable, read_audit, summarize
from modboat_verify.cli import main
from modboat_verify.runtime.guard import Guard

PI = math.pi


def cmd(amps, phis=None):
    phis = phis or [0.0] * len(amps)
    return {"period_s": 1.5, "boats": [{"id": i + 1, "phi0": p, "amplitude": a}
                                       for i, (p, a) in enumerate(zip(phis, amps))]}


def test_roundtrip_and_append_only(tmp_path):
    p = tmp_path / "a.jsonl"
    with AuditLog(p) as log:
        log.write({"type": "event", "event": "one"})
    with AuditLog(p) as log:  # re-open appends, never truncates
        log.write({"type": "event", "event": "two"})
    recs = read_audit(p).records
    assert [r.get("event") for r in recs if r["type"] == "event"] == ["one", "two"]
    assert [r["type"] for r in recs] == ["event", "close", "event", "close"]


def test_every_record_is_fsynced_unless_disabled(tmp_path, monkeypatch):
    calls = []
    for name in ("fsync", "fdatasync"):  # fdatasync where the system has it, else fsync
        if hasattr(os, name):
            monkeypatch.setattr(os, name, lambda fd, real=getattr(os, name): (calls.append(fd), real(fd)))
    with AuditLog(tmp_path / "a.jsonl") as log:
        log.write({"type": "event"})
        log.write({"type": "event"})
        assert len(calls) == 2
    calls.clear()
    with AuditLog(tmp_path / "b.jsonl", fsync=False) as log:
        log.write({"type": "event"})
    assert calls == []


def test_record_is_on_disk_when_check_returns(tmp_path):
    p = tmp_path / "g.jsonl"
    g = Guard(Lattice.from_ascii("##"), audit_log=p)
    for k in range(3):
        d = g.check(cmd([1.0, 1.0]) if k != 1 else cmd([1.0, 1.0], [0.0, 0.5]))
        assert d.logged is True
        # read through a separate descriptor, before anything else happens: the record is there
        last = read_audit(p).decisions[-1]
        assert last["cycle"] == d.cycle and last["verdict"] == d.verdict and last["output"] == d.command
    g.close()
    c = read_audit(p)
    assert c.records[0]["type"] == "open" and c.records[-1]["type"] == "close"
    rej = c.decisions[1]
    assert rej["verdict"] == "rejected" and "phi0=0.5" in rej["reasons"][0]
    assert rej["input"]["boats"][1]["phi0"] == 0.5  # the input is recorded as received
    assert rej["least_input_clearance_m"] is None  # malformed: nothing computed (NaN -> null)
    assert isinstance(c.decisions[0]["least_cycle_clearance_m"], float)


def test_torn_last_line_tolerated_and_reported(tmp_path):
    p = tmp_path / "t.jsonl"
    good = [{"type": "decision", "cycle": i, "verdict": "pass"} for i in (1, 2)]
    text = "".join(json.dumps(r) + "\n" for r in good)
    p.write_text(text + '{"type": "decision", "cyc')
    c = read_audit(p)
    assert c.records == good and c.torn == {"line": 3, "text": '{"type": "decision", "cyc'} and c.corrupt == []
    # a complete object without its newline is still torn (records are written with their newline)
    p.write_text(text + json.dumps({"type": "event"}))
    c = read_audit(p)
    assert len(c.records) == 2 and c.torn["line"] == 3
    assert "torn last line 3" in format_summary(summarize(p))


def test_reopen_after_torn_line_truncates_it_and_reports_it(tmp_path):
    p = tmp_path / "t.jsonl"
    head = '{"type": "event", "event": "a"}\n'
    p.write_text(head + '{"type": "deci')
    with AuditLog(p) as log:
        assert log.truncated == {"offset": len(head), "bytes": 14, "text": '{"type": "deci'}
        log.write({"type": "event", "event": "b"})
    c = read_audit(p)
    assert [r.get("event") for r in c.records] == ["a", "torn_tail_truncated", "b", None]
    assert c.torn is None and c.corrupt == []
    assert c.records[1]["text"] == '{"type": "deci' and c.records[1]["bytes"] == 14
    text = format_summary(summarize(p))
    assert "torn record of 14 bytes cut at byte" in text


def test_a_log_of_one_torn_line_is_cut_to_empty(tmp_path):
    p = tmp_path / "t.jsonl"
    p.write_bytes(b'{"type": "open", "ids": [1, 2], "no newline ever')
    with AuditLog(p) as log:
        assert log.truncated["offset"] == 0
    c = read_audit(p)
    assert [r["type"] for r in c.records] == ["event", "close"] and c.torn is None


class FailingDisk:
    """An ``os.write`` stand-in: writes part of a record, then fails with ENOSPC, while ``full`` is set."""

    def __init__(self):
        self.full = False
        self.calls = 0

    def __call__(self, fd, data):
        import errno

        self.calls += 1
        if self.full:
            half = max(1, len(data) // 2)
            os.write(fd, bytes(data[:half]))
            raise OSError(errno.ENOSPC, "No space left on device")
        return os.write(fd, data)


def test_disk_full_mid_record_never_leaves_a_torn_record(tmp_path):
    disk = FailingDisk()
    p = tmp_path / "full.jsonl"
    log = AuditLog(p, writer=disk)
    log.write({"type": "event", "event": "before"})
    disk.full = True
    with pytest.raises(AuditError, match="No space left"):
        log.write({"type": "decision", "cycle": 1, "verdict": "pass", "pad": "x" * 500})
    assert p.read_bytes().endswith(b"\n") and read_audit(p).torn is None
    assert log.write_or_defer({"type": "event", "event": "while full"}) is False and log.pending == 1
    assert read_audit(p).torn is None
    disk.full = False
    log.write({"type": "event", "event": "after"})
    log.close()
    c = read_audit(p)
    assert [r.get("event") for r in c.records] == ["before", "while full", "after", None]
    assert c.torn is None and c.corrupt == []


def test_records_that_json_cannot_encode_are_still_written(tmp_path):
    p = tmp_path / "enc.jsonl"
    deep = []
    for _ in range(5000):
        deep = [deep]
    import threading

    def write():  # in a thread of its own: the encoder's RecursionError stays out of the test runner's thread
        with AuditLog(p) as log:
            log.write({"type": "event", "deep": deep, "big": 10 ** 5000, "nan": math.nan})

    t = threading.Thread(target=write)
    t.start()
    t.join()
    r = read_audit(p).records[0]
    assert "nested deeper" in json.dumps(r["deep"]) and "bits" in r["big"] and r["nan"] is None


def test_write_failure_releases_only_a_stop(tmp_path, monkeypatch):
    g = Guard(Lattice.from_ascii("##"), audit_log=tmp_path / "x.jsonl")
    g.check(cmd([1.0, 1.0], [PI, PI]))

    def fail(record):
        raise AuditError("disk full (planted)")

    monkeypatch.setattr(g.audit_log, "write", fail)
    d = g.check(cmd([1.2, 1.2], [PI, PI]))
    assert d.logged is False and d.verdict == "rejected"
    assert d.command == cmd([0.0, 0.0], [PI, PI]) and d.released == d.command
    assert any("audit record not written" in r for r in d.reasons)


def test_closed_log_refuses_writes(tmp_path):
    log = AuditLog(tmp_path / "c.jsonl")
    log.close()
    with pytest.raises(AuditError, match="closed"):
        log.write({"type": "event"})
    with pytest.raises(AuditError, match="cannot be opened"):
        AuditLog(tmp_path / "no" / "such" / "dir.jsonl")


def test_jsonable_replaces_non_finite():
    assert jsonable({"a": [float("nan"), -math.inf, 1.5], "b": (1, "x")}) == {"a": [None, None, 1.5], "b": [1, "x"]}


def _synthetic(tmp_path):
    # Hand-written log with known answers (not produced by the guard).
    recs = [{"type": "open"}]
    lat = [5e-6, 1e-5, 2e-5, 3e-5, 4e-5, 5e-5, 6e-5, 7e-5, 8e-5, 9e-4]
    verdicts = ["pass"] * 6 + ["rejected", "repaired", "stopped", "pass"]
    least = [0.020, 0.015, 0.018, 0.030, 0.011, 0.019, 0.012, 0.016, 0.033, 0.025]
    for i in range(10):
        recs.append({"type": "decision", "cycle": i + 1, "verdict": verdicts[i], "check_time_s": lat[i],
                     "latency_s": lat[i] * 2, "least_cycle_clearance_m": least[i],
                     "least_cycle_pair": ["vertical", 1, 2], "least_transition_clearance_m": least[i] + 0.001,
                     "least_input_clearance_m": -0.004 if verdicts[i] == "rejected" else least[i],
                     "reasons": ["r"] if verdicts[i] != "pass" else []})
    recs.append({"type": "event", "event": "dropped"})
    recs.append({"type": "event", "event": "dropped"})
    p = tmp_path / "s.jsonl"
    p.write_text("".join(json.dumps(r) + "\n" for r in recs))
    return p


def test_summary_counts_and_percentiles(tmp_path):
    s = summarize(_synthetic(tmp_path))
    assert s["decisions"] == 10
    assert s["by_verdict"] == {"pass": 7, "rejected": 1, "repaired": 1, "stopped": 1}
    assert s["interventions"] == 3
    assert s["least_cycle_clearance_m"] == 0.011 and s["where"]["least_cycle_clearance_m"]["cycle"] == 5
    assert s["least_input_clearance_m"] == -0.004
    # nearest rank over 10 values: p50 is the 5th, p90 the 9th, p99 the 10th
    assert s["check_time_s"] == {"p50": 4e-5, "p90": 8e-5, "p99": 9e-4, "max": 9e-4}
    assert s["events"] == {"dropped": 2}
    assert s["clean_close"] is False  # an open and no close


def test_audit_cli_text_and_json(tmp_path, capsys):
    p = _synthetic(tmp_path)
    assert main(["audit", str(p)]) == 0
    out = capsys.readouterr().out
    assert "decisions: 10" in out and "rejected: 1" in out and "11.000 mm" in out and "p99 900.0 us" in out
    assert main(["audit", str(p), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["by_verdict"]["pass"] == 7
    assert main(["audit", str(tmp_path / "missing.jsonl")]) == 2
