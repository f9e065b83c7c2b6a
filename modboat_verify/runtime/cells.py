"""The guard's certified amplitude cells: a table that settles most cycles by inclusion (internal).

The shared checker proves, once per design, margin and pair kind, a lower
bound of the clearance over the polygons that contain every cycle whose two
amplitudes lie in one cell of side ``cell_rad``; :class:`~.guard.Guard` then
settles a cycle inside a certified cell without a region check, and checks
any other exactly.  The verdicts are those of the checker without the table.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernel.checker import PairChecker
from . import _guard_kernels

__all__: list[str] = []


class _Assessment:
    """Checker output for one command against one previous state (internal).

    ``cyc`` and ``tr`` are (P, 4) arrays over all lattice pairs: status code,
    clearance (m), witness angles (rad).
    """

    __slots__ = ("cyc", "tr", "safe")

    def __init__(self, cyc, tr, safe):
        self.cyc = cyc
        self.tr = tr
        self.safe = safe


def _build_cell_table(checker: PairChecker, kinds, cell_rad: float, ptol: float, max_evaluations: int):
    """Certified lower bounds of every amplitude cell's cycle polygons (see :func:`_guard_kernels.cell_regions`)."""
    a_max = checker.design.amplitude_max
    q = int(math.ceil(a_max / cell_rad))
    table = np.full((len(checker.kinds), 4, q, q), -math.inf)  # one row per kind the guard's kernel may name
    kinds = np.array(sorted(kinds), dtype=np.int64)
    if len(kinds) == 0:
        return table, q
    rows = len(kinds) * 4 * q * q * 2
    rxs = np.zeros((rows, 4))
    rys = np.zeros((rows, 4))
    kind_rows = np.zeros(rows, dtype=np.int64)
    _guard_kernels.cell_regions(kinds, q, cell_rad, rxs, rys, kind_rows)
    res = checker.check(kind_rows, np.stack([rxs, rys], axis=2), tol=math.inf, report_tol=ptol,
                        max_evaluations=max_evaluations)
    lb = np.where(res.status == "safe", res.lower_bound, -math.inf).reshape(len(kinds), 4, q, q, 2).min(axis=4)
    # A cycle's rounded end points (pi -/+ A) lie within a few float steps of the rounded cell polygons,
    # not always inside them: allow r_max times that distance (L1, rad).
    table[kinds] = lb - checker.design.r_max * _CELL_ROUNDING_RAD
    return table, q


_CELL_ROUNDING_RAD = 2.0**-40


_TABLES: dict = {}


def _cell_table(checker, kinds, cell_rad, ptol, max_evaluations):
    key = (checker.design.content_hash(), checker.margin, checker.kinds, tuple(sorted(kinds)), cell_rad, ptol,
           max_evaluations,
           tuple(f.n for f in checker.fields.values()))
    hit = _TABLES.get(key)
    if hit is None:
        hit = _TABLES[key] = _build_cell_table(checker, kinds, cell_rad, ptol, max_evaluations)
    return hit

