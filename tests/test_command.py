"""CycleCommand: validation names boat, field and value; JSON round trip; safe stop."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from modboat_verify import BoatCommand, CommandError, CycleCommand, Lattice, TailDesign, check_command

GOOD = {"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 1.2}, {"id": 2, "phi0": math.pi, "amplitude": 0.0}]}


def _with(boat=None, **top):
    d = json.loads(json.dumps(GOOD))
    d.update(top)
    if boat is not None:
        d["boats"][1].update(boat)
    return d


def test_good_command_parses():
    c = CycleCommand.from_dict(GOOD)
    assert c.ids == (1, 2) and c.period_s == 1.5
    assert c.boat(2).phi0 == math.pi
    assert c.omega == pytest.approx(2 * math.pi / 1.5)


@pytest.mark.parametrize(
    "data, match",
    [
        (_with(period_s=float("nan")), "period_s=nan"),
        (_with(period_s=0.0), "period_s=0.0 must be a positive"),
        (_with(period_s=-1), "period_s=-1.0"),
        (_with(period_s=float("inf")), "period_s=inf"),
        (_with(period_s=True), "period_s=True must be one positive number"),
        (_with(period_s=[1.5]), r"period_s=\[1.5\]"),
        (_with(period_s="1.5"), "period_s='1.5'"),
        (_with({"amplitude": float("nan")}), "boat 2: amplitude=nan"),
        (_with({"amplitude": float("inf")}), "boat 2: amplitude=inf"),
        (_with({"amplitude": -0.1}), r"boat 2: amplitude=-0.1 rad must be >= 0"),
        (_with({"amplitude": True}), "boat 2: amplitude=True must be a number"),
        (_with({"amplitude": "1"}), "boat 2: amplitude='1'"),
        (_with({"phi0": 1.0}), r"boat 2: phi0=1.0 rad must be 0 or pi"),
        (_with({"phi0": math.pi + 1e-6}), "boat 2: phi0="),
        (_with({"phi0": False}), "boat 2: phi0=False must be a number"),
        (_with({"phi0": None}), "boat 2: phi0=None"),
        (_with({"id": 1}), r"boats\[1\]: id=1 is duplicated"),
        (_with({"id": True}), r"boats\[1\]: id=True must be an integer"),
        (_with({"id": 2.0}), r"boats\[1\]: id=2.0 must be an integer"),
        (_with({"id": -3}), r"id=-3 must be >= 0"),
        (_with({"amplitdue": 1.0}), r"boat 2: unknown field 'amplitdue' \(did you mean 'amplitude'\?\)"),
        (_with(perod_s=1.5), r"unknown field 'perod_s' \(did you mean 'period_s'\?\)"),
        ({"boats": []}, "missing field 'period_s'"),
        ({"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0}]}, "boat 1: missing field 'amplitude'"),
        ({"period_s": 1.5, "boats": {"id": 1}}, "boats=.* must be a list"),
        ({"period_s": 1.5, "boats": [3]}, r"boats\[0\]=3 must be an object"),
        ([1, 2], "must be an object"),
    ],
)
def test_validation_names_field_and_value(data, match):
    with pytest.raises(CommandError, match=match):
        CycleCommand.from_dict(data)


def test_phi0_is_normalised_exactly():
    c = CycleCommand.from_dict(_with({"phi0": -math.pi + 1e-10}))
    assert c.boat(2).phi0 == math.pi
    c = CycleCommand.from_dict(_with({"phi0": -5e-10}))
    assert c.boat(2).phi0 == 0.0 and math.copysign(1.0, c.boat(2).phi0) == 1.0
    assert BoatCommand(1, 3.141592653589, 0.0).phi0 == math.pi


def test_design_and_lattice_checks():
    d = TailDesign.modboat()
    with pytest.raises(CommandError, match=r"boat 2: amplitude=2.6 rad exceeds the design's A_max=2.5"):
        CycleCommand.from_dict(_with({"amplitude": 2.6}), design=d)
    assert CycleCommand.from_dict(_with({"amplitude": 2.5}), design=d).boat(2).amplitude == 2.5
    lat3 = Lattice.from_file("parallel-3")
    with pytest.raises(CommandError, match=r"boats missing from the command: \[3\]"):
        CycleCommand.from_dict(GOOD, lattice=lat3)
    lat1 = Lattice.from_ascii("#")
    with pytest.raises(CommandError, match=r"unknown boats in the command: \[2\]"):
        CycleCommand.from_dict(GOOD, lattice=lat1)
    assert check_command(CycleCommand.from_dict(GOOD), lattice=Lattice.from_file("parallel-2"), design=d)


def test_json_errors():
    with pytest.raises(CommandError, match="not valid JSON"):
        CycleCommand.from_json("{")
    with pytest.raises(CommandError, match="amplitude=nan"):
        CycleCommand.from_json('{"period_s": 1.5, "boats": [{"id": 1, "phi0": 0, "amplitude": NaN}]}')
    with pytest.raises(CommandError, match="must be a JSON string"):
        CycleCommand.from_json(5)
    assert CycleCommand.from_json(json.dumps(GOOD).encode()) == CycleCommand.from_dict(GOOD)


def test_constructor_validates_too():
    with pytest.raises(CommandError, match="period_s"):
        CycleCommand(float("nan"), ())
    with pytest.raises(CommandError, match="duplicated"):
        CycleCommand(1.5, (BoatCommand(1, 0.0, 0.0), BoatCommand(1, 0.0, 1.0)))
    with pytest.raises(CommandError, match="must be a BoatCommand"):
        CycleCommand(1.5, ({"id": 1},))
    with pytest.raises(CommandError, match="boat 4: amplitude=-1.0"):
        BoatCommand(4, 0.0, -1.0)
    with pytest.raises(CommandError, match="id=True"):
        BoatCommand(True, 0.0, 0.0)


def test_safe_stop():
    prev = CycleCommand.from_arrays([1, 2, 3], [0.0, math.pi, math.pi], [1.0, 2.0, 0.5], 2.0)
    s = CycleCommand.stop([3, 1, 2, 4], prev)
    assert s.ids == (3, 1, 2, 4)
    assert [b.phi0 for b in s.boats] == [math.pi, 0.0, math.pi, 0.0]
    assert all(b.amplitude == 0.0 for b in s.boats)
    assert s.period_s == 2.0
    first = CycleCommand.stop([1, 2])
    assert [b.phi0 for b in first.boats] == [0.0, 0.0] and first.period_s == 1.5


commands = st.lists(
    st.tuples(st.sampled_from([0.0, math.pi]), st.floats(0.0, 2.5)), min_size=1, max_size=8
).flatmap(
    lambda bs: st.permutations(list(range(1, len(bs) + 1))).flatmap(
        lambda ids: st.floats(0.1, 10.0).map(
            lambda T: CycleCommand.from_arrays(ids, [b[0] for b in bs], [b[1] for b in bs], T)
        )
    )
)


@given(commands)
def test_json_round_trip_is_exact(c):
    """Catches lossy float formatting or reordering in serialisation."""
    back = CycleCommand.from_json(c.to_json())
    assert back == c
    assert back.to_dict() == c.to_dict()
    assert CycleCommand.from_dict(c.to_dict()) == c


@given(commands)
def test_centrelines_are_exactly_zero_or_pi(c):
    assert all(b.phi0 in (0.0, math.pi) for b in c.boats)
