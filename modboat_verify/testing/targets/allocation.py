"""The ``allocation`` fuzz target: ``P f = b``, one sign per column, equal column forces."""

from __future__ import annotations

import math

import numpy as np

from ..campaign import (
    Invalid,
    Target,
    Violation,
    _drop_cell_candidates,
    _err_text,
    _lattice,
    _random_cells,
)

__all__ = ['AllocationTarget']


# ====================================================================== allocation
class AllocationTarget(Target):
    """``allocate(lattice, wrench)``: ``P f = b``, one sign per column, bitwise-equal column forces."""

    name = "allocation"
    description = "P f = b, column sign sharing (claim A in floats), equal column forces"
    batch_size = 256

    def __init__(self, ctx):
        super().__init__(ctx)
        from ...model.allocation import allocate

        self.allocate = ctx.hook("allocate", allocate)
        d = ctx.design
        self.f_max = d.thrust_slope * (d.amplitude_max - d.amplitude_deadzone)
        self._pool: list = []

    # -- drawing
    def _pool_lattices(self, rng):
        if not self._pool or rng.random() < 0.02:
            self._pool = []
            for _ in range(32):
                n = int(rng.integers(2, self.ctx.max_boats + 1))
                cells = _random_cells(rng, n)
                self._pool.append((cells, _lattice(cells, self.ctx.design)))
        return self._pool

    def _wrench(self, rng, lat):
        x = [float(v) for v in lat.x]
        n = float(lat.n)
        fr = 1.5 * lat.n * self.f_max
        arm = float(np.sum(np.abs(lat.x))) or lat.pitch
        tr = 1.5 * arm * self.f_max
        kind = rng.random()
        if kind < 0.45:
            # A column's force set to zero, computed naively the way a user would (rounding left in).
            xc = x[int(rng.integers(lat.n))]
            c = float(rng.uniform(1e-6, 1.0)) * (1.0 if rng.random() < 0.5 else -1.0) * self.f_max / lat.pitch
            a = -c * xc
            sx = sum(x)
            sxx = sum(v * v for v in x)
            return [n * a + sx * c, sx * a + sxx * c]
        if kind < 0.55:
            specials = [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (5e-324, 0.0), (0.0, -5e-324), (self.f_max, 0.0),
                        (-self.f_max, 0.0), (0.0, 0.1 * self.f_max), (1e-300, -1e-300)]
            return list(specials[int(rng.integers(len(specials)))])
        if kind < 0.7:
            # Pure torque about a boat: f_i = 0 exactly for x_i = x_c in exact arithmetic.
            return [float(rng.uniform(-fr, fr)) * 1e-3, float(rng.uniform(-tr, tr))]
        return [float(rng.uniform(-fr, fr)), float(rng.uniform(-tr, tr))]

    def draw(self, rng):
        pool = self._pool_lattices(rng)
        cells, lat = pool[int(rng.integers(len(pool)))]
        return {"cells": cells, "wrench": self._wrench(rng, lat)}

    def strategy(self):

        from ..strategies import lattices, wrenches

        def pack(lat):
            cells = [[int(c), int(r)] for c, r in lat.cells]
            return wrenches(lat, design=self.ctx.design).map(lambda w: {"cells": cells, "wrench": [float(v) for v in w]})

        return lattices(min_boats=2, max_boats=self.ctx.max_boats, min_columns=2, design=self.ctx.design).flatmap(pack)

    def shrink_candidates(self, example):
        for cells in _drop_cell_candidates(example["cells"]):
            yield {**example, "cells": cells}

    # -- checking
    def check(self, example):
        lat = _lattice(example["cells"], self.ctx.design)
        if lat.width_x < 2:
            raise Invalid("one column wide")
        w = example["wrench"]
        if not (isinstance(w, list) and len(w) == 2 and all(isinstance(v, (int, float)) for v in w)):
            raise Invalid(f"wrench={w!r}")
        b = np.array([float(w[0]), float(w[1])])
        if not np.all(np.isfinite(b)):
            raise Invalid("non-finite wrench")
        try:
            f = np.asarray(self.allocate(lat, b), dtype=float)
        except ValueError as exc:
            if "too large" in str(exc):
                raise Invalid(str(exc)) from None
            return Violation("allocation-raised", f"allocate raised {_err_text(exc)} for a finite wrench", 1.0,
                             "count", {"wrench": w})
        if f.shape != (lat.n,) or not np.all(np.isfinite(f)):
            return Violation("allocation-shape", f"allocate returned {f.tolist()!r} for {lat.n} boats", 1.0, "count",
                             {"forces_n": f.tolist()})
        # Claim A: a column's boats on one side of zero (centreline 0 iff f >= 0, as the controller decides).
        for col in lat.columns:
            idx = [lat.index_of(bid) for bid in col]
            fc = f[idx]
            fwd = fc >= 0.0
            if fwd.any() and not fwd.all():
                spread = float(fc.max() - fc.min())
                return Violation(
                    "column-sign-sharing",
                    f"boats {list(col)} of one column get forces {fc.tolist()!r} N of opposite signs "
                    f"(one swims forward, one in reverse)",
                    spread, "N", {"column": list(col), "forces_n": fc.tolist()},
                )
        # P f = b to rounding.
        x = np.asarray(lat.x, dtype=float)
        pf = np.array([math.fsum(f.tolist()), math.fsum((x * f).tolist())])
        scale = np.array([np.sum(np.abs(f)), np.sum(np.abs(x * f))]) + np.abs(b)
        res = np.abs(pf - b)
        tol = 1e-12 * scale + 1e-300
        if np.any(res > tol):
            k = int(np.argmax(res / tol))
            return Violation(
                "P-f-equals-b",
                f"P f = {pf.tolist()!r} differs from b = {b.tolist()!r} by {res.tolist()!r} (tolerance {tol.tolist()!r})",
                float(res[k]), "N" if k == 0 else "N m", {"pf": pf.tolist(), "b": b.tolist(), "forces_n": f.tolist()},
            )
        for col in lat.columns:
            idx = [lat.index_of(bid) for bid in col]
            bits = {np.float64(v).tobytes() for v in f[idx]}
            if len(bits) > 1:
                fc = f[idx]
                return Violation(
                    "column-force-equality",
                    f"boats {list(col)} of one column (equal x) get different forces {fc.tolist()!r} N",
                    float(fc.max() - fc.min()), "N", {"column": list(col), "forces_n": fc.tolist()},
                )
        return None
