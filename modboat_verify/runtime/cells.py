"""The guard's certified cells: tables that settle most cycles and cycle changes by inclusion (internal).

The shared checker proves, once per design, margin and pair kind, lower bounds
of the clearance over regions that contain what the guard checks:

- *cycle cells* (:func:`_cell_table`): the polygons that contain every cycle
  whose two amplitudes lie in one cell of side ``cell_rad`` (the segments of
  in-phase motors, or the hexagons of phase-locked ones);
- *leg cells* (:func:`_legs`): cells of side ``cell_rad`` of boundary-angle
  space, grown by the box the motor model sweeps a leg with; a cycle change
  is settled when every cell its path passes through is proven.

:class:`~.guard.Guard` settles what a table proves without a region check,
and checks anything else exactly.  The verdicts are those of the checker
without the tables (docs/guard.md, "Speed").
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


def _build_cell_table(checker: PairChecker, kinds, cell_rad: float, ptol: float, max_evaluations: int,
                      band_e: float = 0.0):
    """Certified lower bounds of every amplitude cell's cycle polygons.

    ``band_e == 0``: the cycle segments' polygons (:func:`_guard_kernels.cell_regions`);
    ``0 < band_e <= 2``: the phase-locked cycle hexagons' (:func:`_guard_kernels.banded_cell_regions`);
    beyond 2 no cell is certified.
    """
    a_max = checker.design.amplitude_max
    q = int(math.ceil(a_max / cell_rad))
    table = np.full((len(checker.kinds), 4, q, q), -math.inf)  # one row per kind the guard's kernel may name
    kinds = np.array(sorted(kinds), dtype=np.int64)
    if len(kinds) == 0 or not 0.0 <= band_e <= 2.0:
        return table, q
    rows = len(kinds) * 4 * q * q * 2
    kind_rows = np.zeros(rows, dtype=np.int64)
    if band_e == 0.0:
        rxs, rys = np.zeros((rows, 4)), np.zeros((rows, 4))
        nvs = np.full(rows, 4, dtype=np.int64)
        _guard_kernels.cell_regions(kinds, q, cell_rad, rxs, rys, kind_rows)
    else:
        rxs, rys = np.zeros((rows, 8)), np.zeros((rows, 8))
        nvs = np.zeros(rows, dtype=np.int64)
        _guard_kernels.banded_cell_regions(kinds, q, cell_rad, float(band_e), rxs, rys, nvs, kind_rows,
                                           np.empty(48), np.empty(48), np.empty(20, dtype=np.int64))
    lb = np.full(rows, -math.inf)
    ok = nvs > 0
    if np.any(ok):
        res = checker.check(kind_rows[ok], np.stack([rxs[ok], rys[ok]], axis=2), nvs[ok], tol=math.inf,
                            report_tol=ptol, max_evaluations=max_evaluations)
        lb[ok] = np.where(res.status == "safe", res.lower_bound, -math.inf)
    lb = lb.reshape(len(kinds), 4, q, q, 2).min(axis=4)
    # A cycle's rounded end points (pi -/+ A) lie within a few float steps of the rounded cell polygons,
    # not always inside them: allow r_max times that distance (L1, rad).
    table[kinds] = lb - checker.design.r_max * _CELL_ROUNDING_RAD
    return table, q


_CELL_ROUNDING_RAD = 2.0**-40


def _leg_table(checker: PairChecker, kinds, cell_rad: float, ptol: float, max_evaluations: int, model: int,
               band):
    """The leg table of one model and band (see :func:`_guard_kernels.leg_cell_regions`), and its geometry.

    ``table[kind, orient, i, j]``: the certified lower bound over cell
    ``(i, j)`` grown by the band box of orientation ``orient`` (``-inf`` where
    not proven, NaN for kinds and orientations not built).  The cells of
    side ``cell_rad`` cover every boundary angle a command can have
    (``[0, pi]`` for ``phi0`` 0 or pi) with four cells to spare on each side;
    geometry ``(origin, h, 1/h, n)`` (rad, rad, 1/rad, cells per axis).
    """
    n = int(math.ceil(math.pi / cell_rad)) + 8
    origin = -4.0 * cell_rad
    geo = np.array([origin, cell_rad, 1.0 / cell_rad, float(n)])
    table = np.full((len(checker.kinds), 2, n, n), math.nan)
    kinds = sorted(kinds)
    if kinds:
        orients = (0, 1) if model == 3 else (0,)
        ks, os_, ii, jj = (a.ravel() for a in np.meshgrid(kinds, orients, np.arange(n), np.arange(n), indexing="ij"))
        boxes = np.array([_guard_kernels.leg_cell_regions(model, band, o, origin, cell_rad, i, j)
                          for o, i, j in zip(os_.tolist(), ii.tolist(), jj.tolist())])
        x0, x1, y0, y1 = boxes.T
        reg = np.stack([np.c_[x0, x1, x1, x0], np.c_[y0, y0, y1, y1]], axis=2)
        res = checker.check(ks, reg, tol=math.inf, report_tol=ptol, max_evaluations=max_evaluations)
        table[ks, os_, ii, jj] = np.where(res.status == "safe", res.lower_bound, -math.inf)
    return table, geo


_TABLES: dict = {}


def _table_key(checker, kinds, cell_rad, ptol, max_evaluations):
    return (checker.design.content_hash(), checker.margin, checker.kinds, tuple(sorted(kinds)), cell_rad, ptol,
            max_evaluations, tuple(f.n for f in checker.fields.values()))


def _cell_table(checker, kinds, cell_rad, ptol, max_evaluations, band_e: float = 0.0):
    key = ("cycle", float(band_e), *_table_key(checker, kinds, cell_rad, ptol, max_evaluations))
    hit = _TABLES.get(key)
    if hit is None:
        hit = _TABLES[key] = _build_cell_table(checker, kinds, cell_rad, ptol, max_evaluations, band_e)
    return hit


def _legs(checker, kinds, cell_rad, ptol, max_evaluations, model: int, band):
    """:func:`_leg_table`, memoised per design, margin, kinds, cells, motor model and band."""
    key = ("legs", int(model), tuple(float(b) for b in band[:2]) if model == 3 else (),
           *_table_key(checker, kinds, cell_rad, ptol, max_evaluations))
    hit = _TABLES.get(key)
    if hit is None:
        hit = _TABLES[key] = _leg_table(checker, kinds, cell_rad, ptol, max_evaluations, model, band)
    return hit
