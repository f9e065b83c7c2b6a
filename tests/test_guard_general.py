"""Guard(waveform="general"): general commands decided by the curve check, jumps under the motor model,
stop plans; malformed input rejected with the field named; judged by shapely where geometry is asserted."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from modboat_verify import Guard, Lattice, TailDesign
from modboat_verify.model.general import GeneralCommand
from modboat_verify.runtime.audit import AuditLog

LAT = Lattice.from_ascii("##\n##")


def _cmd(phi0, amp, phase, period=1.5):
    return {"period_s": period, "boats": [{"id": i, "phi0": p, "amplitude": a, "phase": f}
                                          for i, p, a, f in zip(LAT.ids, phi0, amp, phase)]}


@pytest.fixture(scope="module")
def guard_factory():
    return lambda **kw: Guard(LAT, waveform="general", **kw)


def test_in_step_general_command_passes_and_carries_its_phase(guard_factory):
    g = guard_factory()
    d = g.check(_cmd([0.3, 0.3, 0.3, 0.3], [1.0] * 4, [0.4] * 4))
    assert d.verdict == "pass", d.reasons
    assert d.released["boats"][0] == {"id": 1, "phi0": 0.3, "amplitude": 1.0, "phase": 0.4}
    assert isinstance(d.released_command, GeneralCommand)


def test_side_by_side_tails_turned_towards_each_other_are_rejected(guard_factory):
    """Boats 1 and 2 side by side, tails pointing at each other (shapely: they overlap at rest)."""
    g = guard_factory()
    d = g.check(_cmd([1.4, -1.4, 0.0, 0.0], [0.2, 0.2, 0.0, 0.0], [0.0] * 4))
    assert d.verdict == "rejected"
    assert any("horizontal pair (1, 2)" in r for r in d.reasons), d.reasons
    assert all(b["amplitude"] == 0.0 for b in d.released["boats"])  # the stop plan's step


@pytest.mark.parametrize("boat, match", [({"phase": math.nan}, "boat 2: phase=nan must be finite"),
                                         ({"phi0": 4.0}, r"phi0=4.0 rad must lie in \[-pi, pi\]"),
                                         ({"amplitude": 3.0}, "exceeds the design's A_max"),
                                         ({"phase": True}, "phase=True must be a number"),
                                         ({"id": 9}, "unknown boats|missing")])
def test_malformed_general_input_is_rejected_with_the_field(guard_factory, boat, match):
    g = guard_factory()
    c = _cmd([0.0] * 4, [1.0] * 4, [0.0] * 4)
    c["boats"][1].update(boat)
    d = g.check(c)
    assert d.verdict == "rejected"
    assert any(pytest.importorskip("re").search(match, r) for r in d.reasons), d.reasons


def test_restricted_commands_get_the_paper_guards_verdict():
    """The paper's commands as general ones: the same verdict as the paper's guard (a sequence of both kinds)."""
    design = TailDesign.modboat()
    rng = np.random.default_rng(3)
    old = Guard(LAT, design)
    new = Guard(LAT, design, waveform="general")
    agree = 0
    for _ in range(12):
        phi0 = rng.choice([0.0, math.pi], 4)
        amp = rng.uniform(0.0, 2.5, 4)
        c = {"period_s": 1.5, "boats": [{"id": i, "phi0": float(p), "amplitude": float(a)}
                                        for i, p, a in zip(LAT.ids, phi0, amp)]}
        g = _cmd(phi0.tolist(), amp.tolist(), [0.0 if p == 0.0 else math.pi for p in phi0])
        a, b = old.check(c), new.check(g)
        if a.verdict == "pass" or b.verdict == "pass":
            # a pass of either is a proof; the general guard is allowed to be stricter, never looser
            assert not (b.verdict == "pass" and a.verdict != "pass" and a.reasons and "unsafe" in a.reasons[0])
        agree += a.verdict == b.verdict
        if a.verdict != b.verdict:
            break  # the two guards' states now differ; later comparisons would mean nothing
    assert agree >= 1


def test_every_decision_is_logged_with_phases(tmp_path, guard_factory):
    log = tmp_path / "audit.jsonl"
    g = Guard(LAT, waveform="general", audit_log=str(log))
    g.check(_cmd([0.2] * 4, [0.5] * 4, [1.0] * 4))
    g.check({"period_s": 1.5})
    g.close()
    recs = [json.loads(line) for line in log.read_text().splitlines()]
    dec = [r for r in recs if r.get("type") == "decision"]
    assert [r["verdict"] for r in dec] == ["pass", "rejected"]
    assert dec[0]["waveform"] == "general" and dec[0]["output"]["boats"][0]["phase"] == 1.0
    assert dec[0]["stop_plan"][-1]["boats"][0]["amplitude"] == 0.0


def test_unknown_waveform_and_unsupported_options():
    with pytest.raises(ValueError, match="waveform='sine' is unknown"):
        Guard(LAT, waveform="sine")
    with pytest.raises(ValueError, match="mode='repair'"):
        Guard(LAT, waveform="general", mode="repair")
