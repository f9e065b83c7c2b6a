"""Planted bugs that the fuzz campaigns must find within a short budget.

A campaign that finds none of these is not doing its job.  Each plant is
passed to the campaign as a substitute implementation (``hooks``), so the
package itself is never modified; each test also replays the shrunk
counterexample with the same plant, and with the real implementation, where
it must no longer fail.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from modboat_verify.model.allocation import check_wrench, structural_matrix
from modboat_verify.kernel.checker import PairChecker, cycle_region
from modboat_verify.kernel.clearance import signed_clearance
from modboat_verify.model.command import CycleCommand
from modboat_verify.errors import CommandError
from modboat_verify.testing.fuzz import replay, run_campaign

BUDGET_S = 4.0


def pinv_allocate(lattice, wrench):
    """Plant: the paper's formula through a general pseudo-inverse (SVD), not the per-column line."""
    return np.linalg.pinv(structural_matrix(lattice)) @ check_wrench(wrench)


def flipped_clearance(design, pair, phi_a, phi_b):
    """Plant: the tail direction flipped (psi = phi + pi/2 instead of phi - pi/2)."""
    return signed_clearance(design, pair, np.asarray(phi_a) + math.pi, np.asarray(phi_b) + math.pi)


class _PlantedGuard:
    """Parses like the real guard; decides by ``_safe``; releases the stop otherwise."""

    def __init__(self, lattice, design, *, margin=0.0, transition="synchronized"):
        self.lattice, self.design, self.margin = lattice, design, margin
        self.prev = None

    def check(self, command):
        try:
            cmd = CycleCommand.from_dict(command, design=self.design, lattice=self.lattice).ordered(self.lattice.ids)
        except CommandError:
            cmd = None
        if cmd is not None and self._safe(cmd):
            self.prev = cmd
            return types.SimpleNamespace(verdict="pass", command=cmd.to_dict())
        self.prev = CycleCommand.stop(self.lattice.ids, self.prev, period_s=self.design.period_s)
        return types.SimpleNamespace(verdict="rejected", command=self.prev.to_dict())


class RatioOnlyGuard(_PlantedGuard):
    """Plant: checks that no rear boat exceeds the paper's 1.9 x its front neighbour, and no geometry."""

    def _safe(self, cmd):
        amp = {b.id: b.amplitude for b in cmd.boats}
        return all(amp[rear] <= 1.9 * amp[front] for front, rear in self.lattice.vertical)


class NoTransitionGuard(_PlantedGuard):
    """Plant: checks every pair over the cycle with the real checker, but never the jump between cycles."""

    _checkers: dict = {}  # one checker per design and margin: building one copies the clearance fields

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        key = (self.design, self.margin)
        if key not in self._checkers:
            self._checkers[key] = PairChecker(self.design, margin=self.margin)
        self.checker = self._checkers[key]

    def _safe(self, cmd):
        idx = {b: i for i, b in enumerate(self.lattice.ids)}
        kinds, regions = [], []
        for kind, a, b in self.lattice.pairs():
            i, j = idx[a], idx[b]
            kinds.append(kind)
            regions.append(cycle_region(cmd.phi0[i], cmd.amplitudes[i], cmd.phi0[j], cmd.amplitudes[j]))
        return self.checker.check(kinds, np.array(regions), stop_at_witness=True).all_safe


def _campaign(target, hooks, seed, *, want: str | None = None, **kw):
    """Run a seeded campaign; the budget is wall-clock, so on a loaded machine it doubles (twice at most).

    ``want``: the property the plant must violate; otherwise any counterexample will do.
    """
    budget = BUDGET_S
    for _ in range(3):
        res = run_campaign(target, seconds=budget, seed=seed, hooks=hooks, shrink_seconds=5.0, **kw)
        props = {c.violation.property for c in res.counterexamples}
        if (want in props) if want else props:
            return res
        budget *= 2
    raise AssertionError(f"the {target} campaign (seed {seed}, up to {budget / 2:.0f} s) missed the planted bug "
                         f"{hooks}: found only {sorted(props)}, wanted {want or 'any'}")


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_campaign_finds_pinv_allocation(seed):
    res = _campaign("allocation", {"allocate": pinv_allocate}, seed, want="column-sign-sharing")
    props = {c.violation.property for c in res.counterexamples}
    assert "column-sign-sharing" in props, props
    cx = next(c for c in res.counterexamples if c.violation.property == "column-sign-sharing")
    forces = np.asarray(cx.violation.details["forces_n"])
    assert (forces >= 0).any() and (forces < 0).any()  # a real split, not a rounding of zero
    again = replay(cx.to_dict(), hooks={"allocate": pinv_allocate})
    assert again.reproduced and again.violation.to_dict() == replay(cx.to_dict(), hooks={"allocate": pinv_allocate}).violation.to_dict()
    assert not replay(cx.to_dict()).reproduced  # the package's allocate has no such bug


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_campaign_finds_flipped_tail_direction(seed):
    res = _campaign("kernel", {"clearance": flipped_clearance}, seed)
    cx = res.counterexamples[0]
    assert cx.violation.property.startswith("kernel-vs-reference"), cx.violation
    assert replay(cx.to_dict(), hooks={"clearance": flipped_clearance}).reproduced
    assert not replay(cx.to_dict()).reproduced


@pytest.mark.slow
@pytest.mark.parametrize("transition", ["synchronized", "independent"])
def test_campaign_finds_guard_that_checks_only_amplitude_ratios(transition):
    res = _campaign("guard", {"guard_factory": RatioOnlyGuard}, 0, transition=transition)
    cx = res.counterexamples[0]
    assert cx.violation.property in ("emitted-collision", "emitted-transition-collision"), cx.violation
    assert cx.violation.details["reference_clearance_m"] < 0  # confirmed by shapely, not only by the kernel
    assert replay(cx.to_dict(), hooks={"guard_factory": RatioOnlyGuard}).reproduced
    assert not replay(cx.to_dict()).reproduced  # the real guard refuses it


@pytest.mark.slow
@pytest.mark.parametrize("transition", ["synchronized", "independent"])
def test_campaign_finds_guard_that_ignores_cycle_transitions(transition):
    res = _campaign("guard", {"guard_factory": NoTransitionGuard}, 0, transition=transition)
    props = {c.violation.property for c in res.counterexamples}
    assert props == {"emitted-transition-collision"}, props  # every cycle itself was checked
    cx = res.counterexamples[0]
    assert replay(cx.to_dict(), hooks={"guard_factory": NoTransitionGuard}).reproduced
    assert not replay(cx.to_dict()).reproduced


def test_planted_guards_are_not_trivially_broken():
    """The plants must pass ordinary safe commands; otherwise 'finding' them would prove nothing."""
    from modboat_verify import Lattice, TailDesign

    lat, d = Lattice.from_file("L"), TailDesign.modboat()
    cmd = {"period_s": 1.5, "boats": [{"id": i, "phi0": 0.0, "amplitude": 0.5} for i in lat.ids]}
    for G in (RatioOnlyGuard, NoTransitionGuard):
        assert G(lat, d).check(cmd).verdict == "pass"
        assert G(lat, d).check({"period_s": 1.5, "boats": []}).verdict == "rejected"
