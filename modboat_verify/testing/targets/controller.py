"""The ``controller`` fuzz target: every command of the collective controller is a valid cycle command."""

from __future__ import annotations

import math

from ..campaign import (
    Invalid,
    Target,
    Violation,
    _drop_cell_candidates,
    _err_text,
    _lattice,
    _random_cells,
)

__all__ = ['ControllerTarget']


# ====================================================================== controller
class ControllerTarget(Target):
    """The collective controller: every command parses as a valid CycleCommand; columns share phi0."""

    name = "controller"
    description = "controller commands parse as valid CycleCommands; one centreline per column"
    batch_size = 16

    def __init__(self, ctx):
        super().__init__(ctx)
        from ...model.controller import CollectiveController

        self.factory = ctx.hook("controller_factory", lambda lat, design: CollectiveController(lat, design))

    def draw(self, rng):
        n = int(rng.integers(2, self.ctx.max_boats + 1))
        cells = _random_cells(rng, n)
        steps = int(rng.integers(1, 12))
        sp, obs = [], []
        v = float(rng.uniform(-0.3, 0.3))
        th = float(rng.uniform(-math.pi, math.pi))
        for _ in range(steps):
            r = rng.random()
            if r < 0.2:
                v = -v
            elif r < 0.4:
                v = float(rng.choice([0.0, 0.3, -0.3, float(rng.uniform(-0.3, 0.3))]))
            elif r < 0.55:
                th = float(rng.choice([math.pi, -math.pi, 0.0, float(rng.uniform(-math.pi, math.pi))]))
            vv = None if rng.random() < 0.1 else v
            tt = None if rng.random() < 0.1 else th
            if vv is None and tt is None:
                vv = v
            sp.append([vv, tt])
            obs.append([float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-math.pi, math.pi)),
                        float(rng.uniform(-1.5, 1.5))])
        return {"cells": cells, "setpoints": sp, "observations": obs}

    def strategy(self):
        from hypothesis import strategies as st

        from ..strategies import lattices, setpoints

        finite = {"allow_nan": False, "allow_infinity": False}
        ob = st.lists(st.tuples(st.floats(-0.3, 0.3, **finite), st.floats(-math.pi, math.pi, **finite),
                                st.floats(-1.5, 1.5, **finite)), min_size=12, max_size=12)
        return st.builds(
            lambda lat, sps, obs: {
                "cells": [[int(c), int(r)] for c, r in lat.cells],
                "setpoints": [[s.v_d, s.theta_des] for s in sps],
                "observations": [list(o) for o in obs[: len(sps)]],
            },
            lattices(min_boats=2, max_boats=self.ctx.max_boats, min_columns=2, design=self.ctx.design),
            setpoints(max_length=12), ob,
        )

    def shrink_candidates(self, example):
        for cells in _drop_cell_candidates(example["cells"]):
            yield {**example, "cells": cells}
        n = len(example["setpoints"])
        for i in range(n):  # one cycle fewer: drop a setpoint and its observation together
            yield {**example, "setpoints": example["setpoints"][:i] + example["setpoints"][i + 1:],
                   "observations": example["observations"][:i] + example["observations"][i + 1:]}

    def check(self, example):
        from ...errors import CommandError
        from ...model.command import CycleCommand
        from ...model.controller import Observation, Setpoint

        lat = _lattice(example["cells"], self.ctx.design)
        if lat.width_x < 2:
            raise Invalid("one column wide")
        sps, obs = example["setpoints"], example["observations"]
        if not isinstance(sps, list) or not isinstance(obs, list) or len(sps) != len(obs) or not sps:
            raise Invalid("setpoints and observations must be equal, non-empty lists")
        try:
            ctl = self.factory(lat, self.ctx.design)
            seq = [(Setpoint(*s), Observation(o[0], o[1], o[2], j * self.ctx.design.period_s))
                   for j, (s, o) in enumerate(zip(sps, obs))]
        except (TypeError, ValueError, IndexError) as exc:
            raise Invalid(str(exc)) from None
        for j, (s, o) in enumerate(seq):
            try:
                cmd = ctl.step(o, s)
            except Exception as exc:  # noqa: BLE001 - any exception on finite, plausible input is a finding
                return Violation("controller-raised", f"cycle {j}: the controller raised {_err_text(exc)}",
                                 1.0, "count", {"cycle": j})
            if not isinstance(cmd, CycleCommand):
                return Violation("command-type", f"cycle {j}: the controller returned {type(cmd).__name__}, not a "
                                 "CycleCommand", 1.0, "count", {"cycle": j})
            try:
                parsed = CycleCommand.from_dict(cmd.to_dict(), design=self.ctx.design, lattice=lat)
            except CommandError as exc:
                over = max((b.amplitude - self.ctx.design.amplitude_max for b in cmd.boats), default=0.0)
                return Violation("command-invalid", f"cycle {j}: the controller's command does not parse: {exc}",
                                 float(over) if over > 0 else 1.0, "rad" if over > 0 else "count",
                                 {"cycle": j, "command": cmd.to_dict()})
            phi = {b.id: b.phi0 for b in parsed.boats}
            for col in lat.columns:
                vals = {phi[b] for b in col}
                if len(vals) > 1:
                    return Violation("column-centreline", f"cycle {j}: boats {list(col)} of one column get "
                                     f"centrelines {[phi[b] for b in col]!r} rad", 1.0, "count",
                                     {"cycle": j, "column": list(col), "command": cmd.to_dict()})
        return None
