"""Compile (or load from numba's cache) every kernel before anything is timed."""

from __future__ import annotations

import numpy as np

from ..model.design import TailDesign
from .clearance import collides, collision_map, signed_clearance

__all__ = ['warmup', 'WARMUP_PARTS']

#: The two halves of :func:`warmup`, of about equal compile time: the pairwise kernels (clearance,
#: collision, maps and the warm-started batches), and the searches over regions and curves.
WARMUP_PARTS = ("clearance", "search")


def warmup(part: str | None = None) -> None:
    """Compile (or load from numba's cache) every kernel, so later calls are not timed with compilation.

    Parameters
    ----------
    part : {"clearance", "search"} or None
        One half of the kernels (:data:`WARMUP_PARTS`), so that two processes can fill numba's cache
        side by side; None compiles both.

    Raises
    ------
    ValueError
        An unknown ``part``.
    """
    if part is not None and part not in WARMUP_PARTS:
        raise ValueError(f"part={part!r}: expected one of {', '.join(WARMUP_PARTS)} or None")
    d = TailDesign.modboat()
    if part in (None, "clearance"):
        signed_clearance(d, "vertical", np.array([0.0, 3.0]), np.array([0.0, 0.1]))
        collides(d, "horizontal", np.array([0.0, 3.0]), np.array([0.0, 0.1]))
        collision_map(d, "vertical", n=4)
        # the warm-started batch path, on a 4 x 4 table
        from . import _kernels
        from .clearance import _table_args

        args = _table_args(d)
        wk = np.empty(16, dtype=np.int16)
        wu = np.empty((16, 2), dtype=np.float32)
        _kernels.warm_table(*args, 0.0, -d.pitch, 4, wk, wu)
        supc = np.empty((len(args[5]) - 1, _kernels._COARSE_SAMPLES))
        _kernels.coarse_support(args[0], args[1], args[5], supc)
        _kernels.clearance_many_warm(*args[:7], supc, 0.0, -d.pitch, wk, wu, np.array([0.0, 3.0]),
                                     np.array([0.0, 0.1]), np.empty(2))
    if part in (None, "search"):
        from ..kernel import checker, curve

        checker.region_min(d, "vertical", [(0.0, 0.0), (0.1, 0.1)], field=False, tol=1e-3)
        pc = checker.PairChecker(d, field_n=None)
        pc.check(["vertical"], [[(0.0, 0.0), (0.1, 0.1)]], tol=1e-3)
        curve.curve_min(d, "vertical", (0.0, 0.1, 0.0), (0.0, 0.1, 0.5), field=False)
        cc = curve.CurveChecker(pc, [("vertical", 0, 1)])
        cc.check(np.zeros(2), np.full(2, 0.1), np.zeros(2), 1.5)
        cc.leaves(np.zeros(2), np.full(2, 0.1), np.zeros(2), 1.5, max_leaves=64)
