"""Compile (or load from numba's cache) every kernel before anything is timed."""

from __future__ import annotations

import numpy as np

from ..model.design import TailDesign
from .clearance import collides, collision_map, signed_clearance

__all__ = ['warmup']


def warmup() -> None:
    """Compile (or load from numba's cache) every kernel, so later calls are not timed with compilation."""
    d = TailDesign.modboat()
    signed_clearance(d, "vertical", np.array([0.0, 3.0]), np.array([0.0, 0.1]))
    collides(d, "horizontal", np.array([0.0, 3.0]), np.array([0.0, 0.1]))
    collision_map(d, "vertical", n=4)
    from ..kernel import checker

    checker.region_min(d, "vertical", [(0.0, 0.0), (0.1, 0.1)], field=False, tol=1e-3)
    checker.PairChecker(d, field_n=None).check(["vertical"], [[(0.0, 0.0), (0.1, 0.1)]], tol=1e-3)
    from ..kernel import curve

    curve.curve_min(d, "vertical", (0.0, 0.1, 0.0), (0.0, 0.1, 0.5), field=False)
    pc = checker.PairChecker(d, field_n=None)
    curve.CurveChecker(pc, [("vertical", 0, 1)]).check(np.zeros(2), np.full(2, 0.1), np.zeros(2), 1.5)
    curve.CurveChecker(pc, [("vertical", 0, 1)]).leaves(np.zeros(2), np.full(2, 0.1), np.zeros(2), 1.5, max_leaves=64)
