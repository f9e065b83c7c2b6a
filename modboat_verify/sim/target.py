"""The ``closed-loop`` fuzz target: the whole stack over time, registered with :mod:`modboat_verify.testing.fuzz`.

An example is a random lattice (2..``max_boats`` boats, at least two
columns), a tail design from a small pool near the safety boundary (the
paper's; a tent with a longer tip; the paper's tail with a wake table whose
``gamma`` approaches ``gamma_max``), a random sequence of set points (each
loop on or off, velocities up to 8 cm/s, any yaw), a run length and a seed.
:meth:`ClosedLoopTarget.check` runs the simulator with the real guard and the
noisy tank plant, and reports

``contact``
    the independent monitor recorded a tail contact (the guard let a
    colliding motion through, or the simulator's motor model disagrees with
    the guard's declared one) — a safety failure;
``guard-intervention``
    the guard did not pass one of our own controller's commands unchanged —
    either a real hazard of the controller or a false alarm of the guard;
    both are findings, shrunk like any counterexample.

The design pool is small on purpose: the guard builds its clearance fields
once per design and process (cached on disk afterwards).
"""

from __future__ import annotations

import math

from ..errors import show_value
from ..testing.campaign import (
    Invalid,
    Target,
    Violation,
    _drop_cell_candidates,
    _lattice,
    _random_cells,
    register_target,
)

__all__ = ['ClosedLoopTarget', 'DESIGN_POOL', 'register']

#: ``(label, changes for TailDesign.replace)``; index 0 is the paper's design (shrinking goes there).
DESIGN_POOL = (
    ("paper", {}),
    ("longer tip (r_p = 18 mm)", {"tail": {"r_p": 0.018}}),
    ("wake gamma 1.8 (near gamma_max)", {"wake": {"alpha": [1.0, 0.555, 0.5], "gamma": [1.0, 1.8, 1.11]}}),
)


class ClosedLoopTarget(Target):
    """Controller → guard → boats → tank → tracker; the monitor must never see a contact."""

    name = "closed-loop"
    description = "closed-loop runs: no tail contact ever; guard interventions on our controller are findings"

    def __init__(self, ctx):
        super().__init__(ctx)
        from ..model.controller import CollectiveController
        from ..runtime.guard import Guard

        # Hooks (see modboat_verify.testing.fuzz): plant a broken controller or guard to see the target catch it.
        self.controller_factory = ctx.hook("controller_factory", CollectiveController)
        # No certified-cell table (cell_rad=None): a run issues a few dozen commands, and the table costs
        # seconds per design and set of pair kinds, which made the target overrun its share of a budget.
        # Every cycle is then checked exactly; the decisions are the same.
        self.guard_factory = ctx.hook(
            "closed_loop_guard_factory",
            lambda lat, d, margin, transition: Guard(lat, d, margin=margin, transition=transition, field_n=256,
                                                     cell_rad=None),
        )
        self._designs: dict[int, object] = {}

    def prepare(self):
        from ..kernel.checker import PairChecker

        PairChecker(self.ctx.design, margin=self.ctx.margin, field_n=256)  # compiles the kernels, builds the fields

    def _design(self, i):
        if not isinstance(i, int) or not 0 <= i < len(DESIGN_POOL):
            raise Invalid(f"design index {show_value(i)} is not in the pool")
        d = self._designs.get(i)
        if d is None:
            d = self.ctx.design.replace(**DESIGN_POOL[i][1]) if DESIGN_POOL[i][1] else self.ctx.design
            self._designs[i] = d
        return d

    def draw(self, rng):
        n = int(rng.integers(2, self.ctx.max_boats + 1))
        steps = []
        t = 0.0
        for _ in range(int(rng.integers(1, 4))):
            v = None if rng.random() < 0.25 else float(rng.choice([0.0, 0.04, 0.06, rng.uniform(-0.03, 0.08)]))
            th = None if rng.random() < 0.2 else float(rng.choice([0.0, math.pi / 2, math.pi, rng.uniform(-math.pi, math.pi)]))
            steps.append([t, v, th])
            t += float(rng.uniform(3.0, 12.0))
        return {
            "cells": _random_cells(rng, n),
            "design": int(rng.integers(len(DESIGN_POOL))),
            "setpoints": steps,
            "seconds": float(min(t + 3.0, 30.0)),
            "seed": int(rng.integers(0, 2**31)),
        }

    def check(self, example):
        from ..errors import ModboatVerifyError
        from ..model.controller import Setpoint
        from .plant import MotionCapture, Plant
        from .simulator import Simulator, setpoint_schedule

        try:
            d = self._design(example["design"])
            lat = _lattice(example["cells"], d)
            if lat.width_x < 2:
                raise Invalid("one column: not controllable")
            steps = []
            for t, v, th in example["setpoints"]:
                steps.append((float(t), Setpoint(v, th)))
            steps.sort(key=lambda s: s[0])
            seconds = float(example["seconds"])
            if not 0.0 < seconds <= 60.0:
                raise Invalid(f"seconds={show_value(seconds)} out of range")
            seed = int(example["seed"])
            if seed < 0:
                raise Invalid("negative seed")
            guard = self.guard_factory(lat, d, self.ctx.margin, self.ctx.transition)
            sim = Simulator(lat, d, controller=self.controller_factory(lat, d), guard=guard, plant=Plant.tank(),
                            mocap=MotionCapture.optitrack(), seed=seed, margin=self.ctx.margin)
            res = sim.run(setpoint_schedule(steps), seconds)
        except (KeyError, TypeError, ValueError, ModboatVerifyError) as exc:
            raise Invalid(f"example outside the domain: {exc}") from None
        if res.contacts:
            c = max(res.contacts, key=lambda c: c.depth_m)
            return Violation(
                "contact",
                f"the monitor saw {len(res.contacts)} tail contact(s); deepest {1000 * c.depth_m:.2f} mm between "
                f"boats {c.boat_a} and {c.boat_b} ({c.kind}) at t = {c.t_deepest_s:.3f} s, "
                f"phi = ({c.phi_a:.4f}, {c.phi_b:.4f}) rad",
                float(c.depth_m), "m",
                {"contacts": [x.to_dict() for x in res.contacts[:10]], "design": DESIGN_POOL[example["design"]][0]},
            )
        if res.interventions:
            first = res.interventions[0]
            return Violation(
                "guard-intervention",
                f"the guard answered {show_value(first.verdict)} to our controller's command at t = {first.time_s:.2f} s "
                f"({len(res.interventions)} of {len(res.decisions)} cycles): {first.reason}",
                float(len(res.interventions)), "cycles",
                {"first": first.to_dict(), "design": DESIGN_POOL[example["design"]][0]},
            )
        return None

    def shrink_candidates(self, example):
        cells = example.get("cells", [])
        if len(cells) > 2:
            for smaller in _drop_cell_candidates(cells):
                yield {**example, "cells": smaller}
        sps = example.get("setpoints", [])
        if len(sps) > 1:
            for i in range(len(sps)):
                yield {**example, "setpoints": sps[:i] + sps[i + 1:]}
        if example.get("seconds", 0) > 6.0:
            yield {**example, "seconds": max(6.0, example["seconds"] / 2)}


def register() -> None:
    """Register the ``closed-loop`` target with the fuzz engine (idempotent)."""
    register_target("closed-loop", ClosedLoopTarget, description=ClosedLoopTarget.description)


register()
