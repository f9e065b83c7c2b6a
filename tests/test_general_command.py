"""GeneralCommand: strict validation naming boat, field and value; JSON round trip; the paper's commands map exactly."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from modboat_verify import CommandError, CycleCommand, Lattice, TailDesign
from modboat_verify.model.general import GeneralBoatCommand, GeneralCommand

GOOD = {"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.7, "amplitude": 1.2, "phase": 0.5},
                                   {"id": 2, "phi0": -math.pi, "amplitude": 0.0, "phase": 0.0}]}


def _with(boat=None, **top):
    d = json.loads(json.dumps(GOOD))
    d.update(top)
    if boat is not None:
        d["boats"][1].update(boat)
    return d


def test_good_command_parses_and_round_trips():
    c = GeneralCommand.from_dict(GOOD)
    assert c.ids == (1, 2) and c.period_s == 1.5
    assert c.boat(1).phase == 0.5 and c.boat(2).phi0 == -math.pi
    assert GeneralCommand.from_json(c.to_json()) == c
    # the waveform, evaluated by hand
    t = 0.37
    assert c.angles(t)[0] == pytest.approx(0.7 + 1.2 * math.cos(2 * math.pi / 1.5 * t + 0.5), abs=1e-15)
    assert c.boundary[0] == pytest.approx(0.7 + 1.2 * math.cos(0.5), abs=1e-15)


@pytest.mark.parametrize(
    "data, match",
    [
        (_with(period_s=float("nan")), "period_s=nan"),
        (_with(period_s=True), "period_s=True must be one positive number"),
        (_with(period_s=10 ** 400), "too large for a float"),
        (_with({"phi0": float("nan")}), "boat 2: phi0=nan must be finite"),
        (_with({"phi0": float("inf")}), "boat 2: phi0=inf must be finite"),
        (_with({"phi0": 3.2}), r"boat 2: phi0=3.2 rad must lie in \[-pi, pi\]"),
        (_with({"phi0": -math.pi - 1e-15}), "must lie in"),
        (_with({"phi0": True}), "boat 2: phi0=True must be a number"),
        (_with({"phi0": "0.7"}), "phi0='0.7' must be a number"),
        (_with({"amplitude": -0.1}), "boat 2: amplitude=-0.1 rad must be >= 0"),
        (_with({"amplitude": 1e308 * 10}), "amplitude=inf must be finite"),
        (_with({"amplitude": False}), "amplitude=False must be a number"),
        (_with({"phase": float("nan")}), "boat 2: phase=nan must be finite"),
        (_with({"phase": 7.0}), r"boat 2: phase=7.0 rad must lie in \[-2 pi, 2 pi\]"),
        (_with({"phase": None}), "phase=None must be a number"),
        (_with({"phase": 2 ** 2000}), "phase: an integer of 2001 bits is too large"),
        (_with({"phse": 0.0}), "did you mean 'phase'"),
        (_with({"id": 1}), "id=1 is duplicated"),
        (_with({"id": True}), "id=True must be an integer"),
        (_with({"id": -3}), "id=-3 must be >= 0"),
        ({"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 1.0}]}, "missing field 'phase'"),
        ({"period_s": 1.5, "boats": "x"}, "boats='x' must be a list"),
        ([1, 2], "must be an object"),
        ({"period_s": 1.5, "boats": [[[[[[[[[[]]]]]]]]]]}, "nested deeper"),
    ],
)
def test_bad_input_names_field_and_value(data, match):
    with pytest.raises(CommandError, match=match):
        GeneralCommand.from_dict(data)


def test_design_and_lattice_checks():
    lat = Lattice.from_ascii("##")
    d = TailDesign.modboat()
    GeneralCommand.from_dict(GOOD, design=d, lattice=lat)
    with pytest.raises(CommandError, match="exceeds the design's A_max"):
        GeneralCommand.from_dict(_with({"amplitude": 2.6}), design=d)
    with pytest.raises(CommandError, match=r"period_s=0.5 s is outside"):
        GeneralCommand.from_dict(_with(period_s=0.5), design=d)
    with pytest.raises(CommandError, match=r"unknown boats in the command: \[7\]"):
        GeneralCommand.from_dict({"period_s": 1.5, "boats": GOOD["boats"] + [dict(GOOD["boats"][0], id=7)]},
                                 lattice=lat)
    with pytest.raises(CommandError, match=r"boats missing from the command: \[2\]"):
        GeneralCommand.from_dict({"period_s": 1.5, "boats": GOOD["boats"][:1]}, lattice=lat)


@pytest.mark.parametrize("text, match", [("{", "not valid JSON"), (b"\xff", "not UTF-8"),
                                          ('{"period_s": NaN, "boats": []}', "period_s=nan"),
                                          ("[" * 100_000 + "]" * 100_000, "not valid JSON|nested deeper")])
def test_bad_json(text, match):
    with pytest.raises(CommandError, match=match):
        GeneralCommand.from_json(text)


def test_objects_check_their_fields():
    with pytest.raises(CommandError, match="boat 3: phase=inf must be finite"):
        GeneralBoatCommand(3, 0.0, 1.0, math.inf)
    with pytest.raises(CommandError, match="must be a GeneralBoatCommand"):
        GeneralCommand(1.5, ("x",))
    with pytest.raises(CommandError, match="duplicated"):
        GeneralCommand(1.5, (GeneralBoatCommand(1, 0.0, 1.0), GeneralBoatCommand(1, 0.0, 1.0)))


@given(
    phi0=st.lists(st.sampled_from([0.0, math.pi]), min_size=1, max_size=6),
    amp=st.floats(0.0, 2.5),
    t=st.floats(0.0, 1.5),
)
def test_restricted_commands_map_exactly(phi0, amp, t):
    """Same motor angles at every instant as the paper's phi0 + A cos(wt) cos(phi0) (catches a wrong phase)."""
    n = len(phi0)
    c = CycleCommand.from_arrays(range(1, n + 1), phi0, [amp] * n, 1.5)
    g = GeneralCommand.from_cycle_command(c)
    w = 2 * math.pi / 1.5
    want = np.array([p + amp * math.cos(w * t) * math.cos(p) for p in phi0])
    assert np.allclose(g.angles(t), want, atol=1e-12)
    assert np.allclose(g.boundary, [p + amp * math.cos(p) for p in phi0], atol=1e-15)
    assert g.phi0.tolist() == list(phi0)


def test_stop_keeps_centrelines():
    g = GeneralCommand.from_dict(GOOD)
    s = GeneralCommand.stop([1, 2, 3], g)
    assert [(b.phi0, b.amplitude, b.phase) for b in s.boats] == [(0.7, 0.0, 0.0), (-math.pi, 0.0, 0.0), (0.0, 0.0, 0.0)]
