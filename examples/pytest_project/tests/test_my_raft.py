"""A lab's tests of its own raft code, with the fixtures of modboat-verify's pytest plugin.

The fixtures ``modboat_design`` and ``modboat_lattice`` are session-scoped (a
design and a lattice never change), so Hypothesis tests may take them.
``modboat_guard`` is function-scoped on purpose: a guard remembers the
previous cycle's command, so two examples must not share one.  Under
``@given``, Hypothesis runs many examples in one call of the test and refuses
a function-scoped fixture (health check ``function_scoped_fixture``): make a
fresh guard per example from the session fixtures instead, as below.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from modboat_verify import Guard


def my_command(lattice, surge: float, amplitude: float) -> dict:
    """The lab's controller, reduced to its output: one cycle's command for every boat (rad, s)."""
    phi0 = 0.0 if surge >= 0 else 3.141592653589793
    return {"period_s": 1.5, "boats": [{"id": i, "phi0": phi0, "amplitude": amplitude} for i in lattice.ids]}


def test_one_command_with_the_guard_fixture(modboat_guard, modboat_lattice):
    """Without @given the function-scoped guard fixture is the simplest: one fresh guard for this test."""
    decision = modboat_guard.check(my_command(modboat_lattice, 0.05, 1.0))
    assert decision.verdict == "pass", decision.reasons


@settings(max_examples=20, deadline=None)
@given(surge=st.floats(-0.1, 0.1), amplitude=st.floats(0.0, 2.5))
def test_every_command_is_let_out_or_stopped(modboat_design, modboat_lattice, surge, amplitude):
    """Under @given: session fixtures as arguments, and a fresh guard made in the body for each example."""
    with Guard(modboat_lattice, modboat_design) as guard:
        decision = guard.check(my_command(modboat_lattice, surge, amplitude))
    assert decision.verdict in ("pass", "repaired", "rejected")
    # what may be sent to the boats (a dict, boats in lattice order): never beyond the amplitude cap
    assert all(0.0 <= b["amplitude"] <= modboat_design.amplitude_max for b in decision.command["boats"])


@settings(max_examples=10, deadline=None)
@given(amplitude=st.floats(2.6, 10.0))
def test_an_amplitude_beyond_the_cap_is_never_let_out(modboat_design, modboat_lattice, amplitude):
    with Guard(modboat_lattice, modboat_design) as guard:
        decision = guard.check(my_command(modboat_lattice, 0.05, amplitude))
    assert decision.verdict == "rejected"
