"""Hypothesis integration: type strategies, reprs that read as the call, the public names."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from modboat_verify import BoatCommand, CycleCommand, Lattice, TailDesign
from modboat_verify.testing import strategies as S


@pytest.mark.parametrize(
    ("make", "text"),
    [
        (lambda: S.lattices(max_boats=6), "lattices(max_boats=6)"),
        (lambda: S.lattices(min_boats=2, max_boats=5, min_columns=2), "lattices(min_boats=2, max_boats=5, min_columns=2)"),
        (lambda: S.designs(profiles=("tent",)), "designs(profiles=('tent',))"),
        (lambda: S.setpoints(max_length=5), "setpoints(max_length=5)"),
        (lambda: S.wrenches(adversarial=False), "wrenches(adversarial=False)"),
        (lambda: S.cycle_commands(), "cycle_commands()"),
    ],
)
def test_reprs_read_as_the_call(make, text):
    """Catches reprs such as ``_lattice()`` or ``CompositeStrategy(...)`` that do not say what drew an example."""
    assert repr(make()) == text


def test_bad_arguments_raise_at_the_call_not_at_the_first_draw():
    with pytest.raises(InvalidArgument, match="max_boats=0"):
        S.lattices(max_boats=0)
    with pytest.raises(InvalidArgument, match="lattice="):
        S.cycle_commands("L")


def test_public_names():
    assert {"lattices", "wrenches", "designs", "commands", "cycle_commands", "setpoints"} <= set(S.__all__)
    assert all(hasattr(S, n) for n in S.__all__)


@settings(max_examples=40, deadline=None)
@given(st.from_type(TailDesign))
def test_from_type_tail_design_is_valid(d):
    """Catches ``from_type(TailDesign)`` inferring from the constructor (it built invalid designs)."""
    assert isinstance(d, TailDesign) and d.r_min > 0
    sections = {k: v for k, v in d.to_dict().items() if k not in ("name", "sha256")}
    again = TailDesign.from_dict(sections, name=d.name)  # the validation of a design file accepts it
    assert again.r_max == pytest.approx(d.r_max)


@settings(max_examples=40, deadline=None)
@given(st.from_type(Lattice))
def test_from_type_lattice_is_a_valid_lattice(lat):
    """Catches ``from_type(Lattice)`` raising; the ASCII picture round-trips through the parser."""
    assert 1 <= lat.n <= 6
    again = Lattice.from_ascii(lat.to_ascii())
    assert sorted(again.canonical_cells()) == sorted(lat.canonical_cells())


@settings(max_examples=40, deadline=None)
@given(st.from_type(CycleCommand), st.from_type(BoatCommand))
def test_from_type_commands_parse_back(cmd, boat):
    paper = TailDesign.modboat()
    again = CycleCommand.from_dict(cmd.to_dict(), design=paper)
    assert again == cmd
    assert boat.phi0 in (0.0, math.pi) and 0.0 <= boat.amplitude <= paper.amplitude_max


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_valid_commands_use_the_designs_admissible_periods(data):
    """Catches well-formed commands drawn with a period the design rejects."""
    paper = TailDesign.modboat()
    lat = data.draw(S.lattices(max_boats=4))
    d = data.draw(S.commands(lat, valid=True))
    assert paper.period_min_s <= d["period_s"] <= paper.period_max_s
    CycleCommand.from_dict(d, design=paper, lattice=lat)
