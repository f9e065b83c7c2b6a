"""A bounded input domain: any JSON value gets a verdict, and nothing outside the domain passes.

The judge of "valid" here is written out in this file (exact fields, types and
ranges, the design's admissible periods); the judge of "safe" is the shapely
reference sampled along the released motion.  Neither shares code with the
guard's parser or checker.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from modboat_verify import Lattice, TailDesign
from modboat_verify.errors import DesignError
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.model.command import MAX_INPUT_DEPTH, CycleCommand, screen_input
from modboat_verify.runtime.audit import AuditLog, read_audit
from modboat_verify.runtime.decision import VERDICTS
from modboat_verify.runtime.guard import Guard

PI = math.pi
DESIGN = TailDesign.modboat()
LAT = Lattice.from_ascii("#\n#")  # boats 1 (front) and 2 (rear): a vertical pair
ROOT = Path(__file__).resolve().parents[1]
REF_N = 720
REF_ERR = reference_error_bound(DESIGN, n=REF_N)

_TMP = tempfile.mkdtemp(prefix="modboat-domain-")
GUARD = Guard(LAT, audit_log=AuditLog(Path(_TMP) / "domain.jsonl", fsync=False))


def cmd(amps=(1.0, 1.0), phis=(0.0, 0.0), period=1.5):
    return {"period_s": period, "boats": [{"id": i + 1, "phi0": p, "amplitude": a}
                                          for i, (p, a) in enumerate(zip(phis, amps))]}


def independent_valid(value) -> bool:
    """What a valid command is, written out (the design's ranges, the lattice's boats, exact fields)."""
    if not isinstance(value, dict) or set(value) != {"period_s", "boats"}:
        return False

    def real(v):
        return isinstance(v, (int, float)) and not isinstance(v, bool) and (
            not isinstance(v, int) or abs(v) < 2 ** 1000)

    p = value["period_s"]
    if not real(p) or not DESIGN.period_min_s <= float(p) <= DESIGN.period_max_s:
        return False
    boats = value["boats"]
    if not isinstance(boats, list) or len(boats) != 2:
        return False
    ids = []
    for b in boats:
        if not isinstance(b, dict) or set(b) != {"id", "phi0", "amplitude"}:
            return False
        if not isinstance(b["id"], int) or isinstance(b["id"], bool):
            return False
        ids.append(b["id"])
        if not real(b["phi0"]) or not real(b["amplitude"]):
            return False
        ph, a = float(b["phi0"]), float(b["amplitude"])
        if not (abs(ph) <= 1e-9 or abs(abs(ph) - PI) <= 1e-9) or not 0.0 <= a <= DESIGN.amplitude_max:
            return False
    return sorted(ids) == [1, 2]


def reference_least(released, prev_boundary) -> float:
    """Least reference clearance (m) over the released cycle and the straight cycle change, sampled."""
    by = {b["id"]: b for b in released["boats"]}
    phi0 = np.array([by[1]["phi0"], by[2]["phi0"]])
    amp = np.array([by[1]["amplitude"], by[2]["amplitude"]])
    s = np.cos(phi0)
    lo, hi = phi0 - amp * s, phi0 + amp * s
    pts = [lo + (hi - lo) * t for t in np.linspace(0, 1, 9)]
    pts += [prev_boundary + (hi - prev_boundary) * t for t in np.linspace(0, 1, 9)]
    return min(reference_clearance(DESIGN, "vertical", float(a), float(b), n=REF_N) for a, b in pts)


# ------------------------------------------------------------------------------------------- strategies
scalars = (st.none() | st.booleans() | st.floats(allow_nan=True, allow_infinity=True)
           | st.integers() | st.integers(min_value=10 ** 300, max_value=10 ** 400) | st.text(max_size=8))
json_values = st.recursive(
    scalars,
    lambda children: st.lists(children, max_size=4) | st.dictionaries(
        st.sampled_from(["period_s", "boats", "id", "phi0", "amplitude", "seq", "x"]) | st.text(max_size=4),
        children, max_size=4),
    max_leaves=30,
)
periods = st.sampled_from([1.5, 1.0, 3.0, 0.001, 1e-300, 1e-320, 5e-324, 1e10, 1e308, 0.0, -1.5,
                           math.nextafter(1.0, 0.0), math.nextafter(3.0, 9.0), 10 ** 400, 2, 3, 4, 1,
                           math.inf, math.nan, "1.5", None, [1.5]]) | st.floats()


@st.composite
def near_commands(draw):
    """Valid commands with one or two fields replaced by arbitrary JSON or a boundary period."""
    c = cmd(draw(st.tuples(st.floats(0, 2.5), st.floats(0, 2.5))), draw(st.tuples(*[st.sampled_from([0.0, PI])] * 2)),
            draw(periods))
    for _ in range(draw(st.integers(0, 2))):
        where = draw(st.sampled_from(["period_s", "boats", "b.id", "b.phi0", "b.amplitude", "b", "extra"]))
        v = draw(json_values)
        if where in ("period_s", "boats"):
            c[where] = v
        elif where == "extra":
            c[draw(st.text(max_size=3))] = v
        elif isinstance(c["boats"], list) and c["boats"] and isinstance(c["boats"][0], dict):
            k = draw(st.integers(0, len(c["boats"]) - 1))
            if where == "b":
                c["boats"][k] = v
            elif isinstance(c["boats"][k], dict):
                c["boats"][k][where[2:]] = v
    return c


def _judge(value):
    prev = GUARD.previous_boundary
    d = GUARD.check(value)  # must never raise
    assert d.verdict in VERDICTS and d.verdict != "stopped"
    if d.verdict in ("pass", "repaired"):
        assert independent_valid(value), (d.verdict, value)
        assert reference_least(d.released, prev) > -REF_ERR
    else:
        assert d.command["boats"][0]["amplitude"] == 0.0 or d.reasons  # the stop, or a held command, with why
    p = d.command["period_s"]
    assert DESIGN.period_min_s <= p <= DESIGN.period_max_s  # what goes out is always in the domain
    return d


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(json_values)
def test_any_json_value_gets_a_verdict(value):
    # Catches: Guard.check raising (RecursionError, ValueError on int digits, OverflowError) for any input.
    _judge(value)


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(near_commands())
def test_near_commands_pass_only_when_valid_and_safe(value):
    # Catches: a period outside the design's range, a huge integer or a misplaced value that passes.
    _judge(value)


@pytest.mark.parametrize("period", [1e-320, 1e308, 0.001, 1e10, 1e-300, 5e-324, math.nextafter(1.0, 0.0),
                                    math.nextafter(3.0, 9.0), 10 ** 400, 10 ** 5000, 0.5, 3.5],
                         ids=lambda p: f"int{p.bit_length()}bits" if isinstance(p, int) else repr(p))
def test_period_outside_the_design_range_is_rejected_naming_value_and_range(period):
    g = Guard(LAT)
    d = g.check(cmd(period=period))
    assert d.verdict == "rejected" and d.command["period_s"] == 1.5
    r = d.reasons[0]
    if isinstance(period, int):
        assert "too large for a float" in r and "period_s" in r
    else:
        assert f"period_s={period!r}" in r and "[1.0, 3.0] s" in r


@pytest.mark.parametrize("period", [1.0, 3.0, 1.5, 2, 2.25])
def test_periods_inside_the_range_pass_and_set_the_period(period):
    g = Guard(LAT)
    d = g.check(cmd(period=period))
    assert d.verdict == "pass" and d.command["period_s"] == float(period) and g.period_s == float(period)


def _nest(depth, inner=1.0):
    v = inner
    for _ in range(depth):
        v = [v]
    return v


@pytest.mark.parametrize("depth", [MAX_INPUT_DEPTH, 50, 1000, 100_000])
def test_nesting_of_any_depth_is_an_input_error_and_the_record_is_written(depth, tmp_path):
    log = tmp_path / "deep.jsonl"
    g = Guard(LAT, audit_log=log)
    for value in (_nest(depth), cmd(amps=(_nest(depth), 1.0)), {"period_s": _nest(depth), "boats": []}):
        d = g.check(value)
        assert d.verdict == "rejected" and d.logged is True
        assert "nested deeper than" in d.reasons[0] or "must be" in d.reasons[0]
    g.close()
    c = read_audit(log)
    assert c.torn is None and c.corrupt == [] and len(c.decisions) == 3


@pytest.mark.parametrize("field", ["period_s", "id", "phi0", "amplitude"])
def test_integers_too_large_for_a_float_are_input_errors(field, tmp_path):
    g = Guard(LAT, audit_log=tmp_path / "big.jsonl")
    c = cmd()
    big = 10 ** 5000
    if field == "period_s":
        c["period_s"] = big
    else:
        c["boats"][1][field] = big
    d = g.check(c)
    assert d.verdict == "rejected" and d.logged is True
    assert "too large for a float" in d.reasons[0] and "bits" in d.reasons[0]
    assert "internal error" not in d.reasons[0]


def test_json_text_with_huge_numbers_and_deep_nesting_parses_to_a_rejection():
    g = Guard(LAT)
    for text in ('{"period_s": 1e400, "boats": []}', '{"period_s": -1e400, "boats": []}'):
        assert g.check(json.loads(text)).verdict == "rejected"


def test_screen_input_answers_for_cycles_and_huge_values():
    a = []
    a.append(a)  # a list that contains itself: the walk is bounded by depth
    assert "nested deeper" in screen_input(a)
    assert screen_input({"boats": [{"amplitude": 2 ** 2000}]}) == \
        "boats[0].amplitude: an integer of 2001 bits is too large for a float"
    assert screen_input(list(range(300_000))).startswith("input has more than")
    assert screen_input(cmd()) is None


def test_command_validators_word_huge_values_without_raising():
    from modboat_verify.errors import CommandError

    with pytest.raises(CommandError, match="too large for a float"):
        CycleCommand.from_dict(cmd(amps=(10 ** 400, 1.0)))
    with pytest.raises(CommandError, match="unknown boats"):
        c = cmd()
        c["boats"].append({"id": 10 ** 5000, "phi0": 0.0, "amplitude": 1.0})
        CycleCommand.from_dict(c, lattice=LAT)


# --------------------------------------------------------------------------------------- the design's range
def test_design_period_range_defaults_validation_and_round_trip(tmp_path):
    d = TailDesign.modboat()
    assert (d.period_min_s, d.period_s, d.period_max_s) == (1.0, 1.5, 3.0)
    wf = d.to_sections()["waveform"]
    assert (wf["period_min_s"], wf["period_max_s"]) == (1.0, 3.0)
    assert TailDesign.from_dict(d.to_sections(), name=d.name) == d
    narrow = d.replace(waveform={"period_min_s": 1.4, "period_max_s": 1.6})
    assert TailDesign.from_dict(narrow.to_sections()) .period_max_s == 1.6
    assert Guard(LAT, narrow).check(cmd(period=2.0)).verdict == "rejected"
    for bad, word in (({"period_min_s": 2.0}, "period_s=1.5 s must lie in"),
                      ({"period_max_s": 1.2}, "period_s=1.5 s must lie in"),
                      ({"period_min_s": 0.0}, "period_min_s=0.0 must be > 0"),
                      ({"period_max_s": math.inf}, "period_max_s=inf must be finite"),
                      ({"period_min_s": "1"}, "period_min_s='1' must be a number")):
        with pytest.raises(DesignError, match=word.replace("[", r"\[")):
            d.replace(waveform=bad)


def test_packaged_design_file_is_the_paper_design_and_matches_geometry():
    packaged = ROOT / "modboat_verify" / "data" / "modboat.toml"
    assert packaged.read_text() == (ROOT / "geometry" / "modboat.toml").read_text()
    assert TailDesign.from_toml(packaged) == TailDesign.modboat()
