"""The one checker behind certificates and the runtime guard.

Every safety question the suite asks reduces to: *over this set of motor
angles of one neighbour pair, is the clearance always above the margin, and
what is its least value?*  The sets that occur are convex polygons in the
``(phi_a, phi_b)`` plane (docs/conventions.md §5):

- one cycle of the waveform (phase-locked, ``phi0 in {0, pi}``) is the
  segment from ``phi0 - A cos(phi0)`` to ``phi0 + A cos(phi0)`` in each angle,
  traversed back and forth (:func:`cycle_region`);
- a cycle-boundary jump under the ``synchronized`` motor model (every motor
  slews linearly over the same interval) is the segment between the two
  boundary points; under ``equal-speed`` (every motor at the same maximum
  rate, all starting together) it is the diagonal segment to the corner where
  the shorter move ends, then the segment along the other axis; under
  ``independent`` (any timing) it is the rectangle they span
  (:func:`transition_path`);
- under ``phase-locked`` (equal-speed with a start skew and a clock offset)
  it is the equal-speed path widened into a band (:mod:`.bands`);
- the claims of the paper are unions of such sets (rectangles for H, fans of
  segments for V, lines for B).

:func:`region_min` brackets the least clearance over a region rigorously (see
:mod:`modboat_verify.kernel._region`): the lower bound holds for the continuum, with
the kernel's error bound and the Lipschitz constant ``r_max`` per angle
(docs/conventions.md §3) accounted for.  A :class:`ClearanceField` (a min-pyramid of cell
lower bounds on a periodic grid) makes most decisions without evaluating the
kernel at all; it is built once per design and pair kind, cached in memory
and on disk.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import numbers
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ..kernel import _kernels, _region
from ..kernel import cache as _cache
from ..model.design import MOTOR_MODELS, TailDesign
from .clearance import (
    PAIRS,
    _check_design,
    _check_margin,
    kernel_error_bound,
    pair_offset,
)
from ..model.lattice import kinds_within
from .outline import outline_table

__all__ = ['SAFE', 'UNSAFE', 'UNDECIDED', 'RegionResult', 'ClearanceField', 'clearance_field', 'region_min', 'cycle_region', 'transition_region', 'transition_path', 'equal_speed_corner', 'TRANSITIONS', 'diagonal_bound', 'reach_kinds', 'REACH_SLACK', 'PairChecker', 'BatchResult', 'KIND_CODES', 'ANGLE_LIMIT']

SAFE = "safe"
UNSAFE = "unsafe"
UNDECIDED = "undecided"
_STATUS = {_region.SAFE: SAFE, _region.UNSAFE: UNSAFE, _region.UNDECIDED: UNDECIDED}
TRANSITIONS = MOTOR_MODELS

#: kinds whose field is the axial / diagonal field turned by a quarter turn (exact rotation symmetry)
_BASE_KIND = {
    "horizontal": ("horizontal", 0),
    "vertical": ("horizontal", 1),  # vertical(a, b) = horizontal(a + pi/2, b + pi/2)
    "diagonal-right": ("diagonal-right", 0),
    "diagonal-left": ("diagonal-right", 1),  # diagonal-left(a, b) = diagonal-right(a + pi/2, b + pi/2)
}
_KERNEL_VERSION = "gjk-sectors-5-warm"  # bump with every change of the kernel: cached fields are keyed by it


@dataclasses.dataclass(frozen=True)
class RegionResult:
    """Bracket of the least clearance over a region of angle space.

    Attributes
    ----------
    status : {"safe", "unsafe", "undecided"}
        ``safe``: the true clearance exceeds the margin everywhere in the
        region (a proof for the continuum).  ``unsafe``: the kernel finds
        clearance <= margin at ``witness``.  ``undecided``: neither within
        the budget (treat as unsafe).
    lower_bound : float, m
        Certified: the true clearance is >= this everywhere in the region
        (``-inf`` when the search stopped at the first witness).
    least_found : float, m
        Least kernel clearance found at a point of the region (the true value
        there is within the kernel error bound of it).
    witness : (float, float), rad
        Where ``least_found`` occurs.
    evaluations, boxes : int
        Kernel evaluations and boxes visited (cost).
    """

    status: str
    lower_bound: float
    least_found: float
    witness: tuple[float, float]
    evaluations: int
    boxes: int

    @property
    def safe(self) -> bool:
        return self.status == SAFE


class ClearanceField:
    """Min-pyramid of rigorous cell lower bounds of one pair kind's clearance on a periodic grid.

    The grid has ``n`` nodes per axis at ``-pi + k 2 pi / n``.  A cell's
    level-0 bound is its least corner sample minus the kernel error bound
    minus ``r_max * h`` (every point of a cell is within L1 distance ``h`` of
    a corner); level ``k`` holds minima of 2 x 2 blocks of level ``k - 1``.
    """

    def __init__(self, design: TailDesign, kind: str, samples: np.ndarray):
        n = samples.shape[0]
        self.design = design
        self.kind = kind
        self.n = n
        self.samples = samples
        eps = kernel_error_bound(design)
        h = 2.0 * math.pi / n
        lev0 = np.empty((n, n))
        _region.cell_lower_bounds(samples, eps, design.r_max, h, lev0)
        levels = [lev0]
        while levels[-1].shape[0] > 8:
            a = levels[-1]
            m = a.shape[0] // 2
            levels.append(a.reshape(m, 2, m, 2).min(axis=(1, 3)))
        self.pyr = np.concatenate([lv.ravel() for lv in levels])
        self.pyr_off = np.cumsum([0] + [lv.size for lv in levels]).astype(np.int64)
        self.min_lower_bound = float(levels[-1].min())


def _cache_dir() -> Path | None:
    return _cache.cache_dir()


def _geometry_key(design: TailDesign) -> str:
    """Hash of what a pair's clearance depends on: the outline's knots and the lattice pitch.

    Two designs that differ only in their wake tables, waveform, motors or
    margin have the same clearance fields, so they share them (in memory and
    on disk).
    """
    kd, kr = design.knot_arrays()
    h = hashlib.sha256()
    for a in (kd, kr):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(float(design.pitch).hex().encode())
    return h.hexdigest()


_SAMPLES: dict[tuple[str, str, int], np.ndarray] = {}  # recently built grids, read-only, oldest first
_SAMPLES_MAX = 8


def _grid_samples(design: TailDesign, kind: str, n: int) -> np.ndarray:
    geo = _geometry_key(design)
    key = hashlib.sha256(f"{geo}|{kind}|{n}|{_KERNEL_VERSION}".encode()).hexdigest()[:24]
    cache = _cache_dir()
    path = cache / f"field-{key}.npy" if cache else None
    mem = (geo, kind, n)
    arr = _SAMPLES.pop(mem, None)
    if arr is not None:
        _SAMPLES[mem] = arr  # now the most recent
        if path is not None and path.exists():
            _cache.touch(path)
        return arr
    if path is not None and path.exists():
        try:
            arr = np.load(path, allow_pickle=False)
            if arr.shape == (n, n) and arr.dtype == np.float64:
                _cache.touch(path)  # recently used: the last to be pruned
                return _remember(mem, arr)
        except (OSError, ValueError):
            pass  # a torn or foreign file: recompute
    t = outline_table(design)
    dx, dy = pair_offset(design, kind)
    phi = -math.pi + 2.0 * math.pi * np.arange(n) / n
    out = np.empty((n, n))
    _kernels.clearance_grid(t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, t.sup, dx, dy, phi, phi, out)
    if path is not None:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        try:
            with open(tmp, "wb") as fh:
                np.save(fh, out)
            os.replace(tmp, path)
            _cache.prune(cache, keep=path)  # keep the directory within MODBOAT_VERIFY_CACHE_MAX_MB
        except (OSError, ValueError):
            pass
    return _remember(mem, out)


def _remember(mem: tuple, arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)  # shared by every design with this outline
    _SAMPLES[mem] = arr
    while len(_SAMPLES) > _SAMPLES_MAX:
        del _SAMPLES[next(iter(_SAMPLES))]
    return arr


@functools.lru_cache(maxsize=16)
def _field(design: TailDesign, kind: str, n: int) -> ClearanceField:
    base, quarter = _BASE_KIND[kind]
    if quarter:
        s = _field(design, base, n).samples
        return ClearanceField(design, kind, np.roll(s, (-(n // 4), -(n // 4)), axis=(0, 1)))
    return ClearanceField(design, kind, _grid_samples(design, kind, n))


def clearance_field(design=None, kind: str = "vertical", n: int = 1024) -> ClearanceField:
    """The (cached) :class:`ClearanceField` of a design and pair kind.

    Parameters
    ----------
    design : TailDesign or None
    kind : str
        One of the four pair names.
    n : int
        Grid nodes per axis; a power of two >= 16 (the pyramid halves it).
        1024 costs about a million kernel evaluations once per outline
        (designs that differ only in wake tables, waveform, motors or margin
        share them; the samples are cached in memory and under ``$MODBOAT_VERIFY_CACHE``, default
        ``~/.cache/modboat-verify``, at most ``$MODBOAT_VERIFY_CACHE_MAX_MB``,
        default 256 MB; set it empty to disable; see :mod:`.cache`).
    """
    design = _check_design(design)
    if kind not in PAIRS:
        raise ValueError(f"kind={kind!r} is unknown; use one of {sorted(PAIRS)}")
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 16 or n & (n - 1):
        raise ValueError(f"n={n!r} must be a power of two >= 16")
    return _field(design, kind, int(n))


def _region_arrays(region) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(region, dtype=float)
    if pts.ndim == 1 and pts.shape == (2,):
        pts = pts[None, :]
    if pts.ndim != 2 or pts.shape[1] != 2 or not 1 <= pts.shape[0] <= 8:
        raise ValueError(f"region={region!r} must be 1 to 8 (phi_a, phi_b) vertices of a convex polygon, rad")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"region={region!r} has non-finite angles")
    _check_angle_range("region", pts)
    return np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])


#: largest |angle| (rad) a region may reach: beyond it box corners lose the precision the bounds assume
ANGLE_LIMIT = _region._ANGLE_LIMIT


def _check_angle_range(name: str, pts: np.ndarray) -> None:
    if pts.size and np.max(np.abs(pts)) > ANGLE_LIMIT:
        bad = float(pts.flat[int(np.argmax(np.abs(pts)))])
        raise ValueError(f"{name} has the angle {bad!r} rad; unwrapped motor angles must lie within "
                         f"+-{ANGLE_LIMIT:g} rad")


def region_min(
    design,
    pair,
    region,
    *,
    margin: float = 0.0,
    tol: float = 1e-6,
    stop_at_witness: bool = False,
    field: ClearanceField | bool | None = True,
    max_evaluations: int = 200_000,
    report_tol: float | None = None,
) -> RegionResult:
    """Rigorously bracket the least clearance of a pair over a convex region of angle space.

    Parameters
    ----------
    design : TailDesign or None
    pair : str or (float, float)
        A pair name or an explicit offset (m); a field is used only for names.
    region : array-like (k, 2), rad
        1 to 8 points in unwrapped ``(phi_a, phi_b)``, each within
        ``+-ANGLE_LIMIT``; the region is their closed convex hull (a segment
        for two points, a point for one; zero-area hulls are allowed and the
        order of the points does not matter).  No point of it is missed: the
        search's boxes cover its bounding box with outward rounding.
    margin : float, m
        Clearance that counts as safe: safe means clearance > margin.
    tol : float, m
        Refine until the lower bound is within ``tol`` of the least value found.
    stop_at_witness : bool
        Return at the first point with clearance <= margin (fast rejection).
    field : ClearanceField, True, False or None
        True: the cached default field of the pair kind; False/None: none.
    max_evaluations : int
        Kernel-evaluation budget; exhausting it undecided gives ``undecided``.
    report_tol : float or None, m
        With a field: refine its cells (no kernel work) until the lower bound
        is within this of the best the field can give; default ``min(tol, 0.5 mm)``.

    Returns
    -------
    RegionResult
        ``boxes >= 1`` for every region: an answer always rests on bounds of
        boxes that meet the region.  A search that met none would be an
        internal error and is reported ``undecided`` with lower bound ``-inf``.

    Examples
    --------
    >>> r = region_min(None, "vertical", [(0.0, 0.0), (0.5, 0.5)], field=False)
    >>> r.status, r.lower_bound > 0.03
    ('safe', True)
    """
    design = _check_design(design)
    dx, dy = pair_offset(design, pair)
    margin = _check_margin(margin)
    if not (isinstance(tol, numbers.Real) and tol > 0 and not math.isnan(tol)):
        raise ValueError(f"tol={tol!r} must be a positive length in m (inf allowed)")
    rx, ry = _region_arrays(region)
    if field is True:
        field = clearance_field(design, pair) if isinstance(pair, str) and pair in PAIRS else None
    elif field is False:
        field = None
    elif field is not None and not isinstance(field, ClearanceField):
        raise TypeError(f"field={field!r} must be a ClearanceField, True, False or None")
    if field is not None and (field.design != design or not isinstance(pair, str) or field.kind != pair):
        raise ValueError(f"field for {field.kind!r} does not match pair={pair!r} and this design")
    ptol = min(float(tol), 5e-4) if report_tol is None else float(report_tol)
    return _region_min_raw(
        design, dx, dy, field, rx, ry, margin, float(tol), ptol, bool(stop_at_witness), int(max_evaluations)
    )


def _region_min_raw(design, dx, dy, field, rx, ry, margin, tol, ptol, stop_at_witness, max_evaluations) -> RegionResult:
    """Unchecked core of :func:`region_min` (callers have validated everything)."""
    t = outline_table(design)
    eps = kernel_error_bound(design)
    if field is None:
        pyr, off, n = _EMPTY_PYR, _EMPTY_OFF, 0
    else:
        pyr, off, n = field.pyr, field.pyr_off, field.n
    out = np.empty(7)
    _region.region_min(
        t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, t.sup, dx, dy, eps, design.r_max, pyr, off, n,
        rx, ry, len(rx), margin, tol, ptol, stop_at_witness, max_evaluations, out,
    )
    return RegionResult(
        status=_STATUS[int(out[0])],
        lower_bound=float(out[1]),
        least_found=float(out[2]),
        witness=(float(out[3]), float(out[4])),
        evaluations=int(out[5]),
        boxes=int(out[6]),
    )


_EMPTY_PYR = np.zeros(1)
_EMPTY_OFF = np.zeros(2, dtype=np.int64)


def cycle_region(phi0_a: float, amp_a: float, phi0_b: float, amp_b: float) -> np.ndarray:
    """The angles one cycle visits: a segment through ``(phi0_a, phi0_b)`` (phase lock, docs/conventions.md §4).

    ``phi_i(t) = phi0_i + A_i cos(wt) cos(phi0_i)``; as ``cos(wt)`` runs over
    [-1, 1] the pair moves along the segment from the ``cos(wt) = -1`` end to
    the ``cos(wt) = 1`` end (the cycle boundary) and back.

    Returns
    -------
    ndarray (2, 2), rad
        Rows: the ``cos(wt) = -1`` point, the boundary point.
    """
    ca = math.cos(phi0_a)
    cb = math.cos(phi0_b)
    return np.array(
        [[phi0_a - amp_a * ca, phi0_b - amp_b * cb], [phi0_a + amp_a * ca, phi0_b + amp_b * cb]],
        dtype=float,
    )


def transition_region(start, end, transition: str = "synchronized") -> np.ndarray:
    """The one convex region a cycle-boundary jump visits, for the models whose path is one region.

    ``synchronized``: both motors slew linearly over the same interval, so the
    pair moves along the segment.  ``independent``: each motor moves
    monotonically at its own timing, so any point of the spanned rectangle may
    be visited.  Angles are unwrapped motor angles; a motor moves the direct
    way between them, never around the other side.  For ``equal-speed`` (two
    segments) use :func:`transition_path`.
    """
    (a0, b0), (a1, b1) = start, end
    if transition == "synchronized":
        return np.array([[a0, b0], [a1, b1]], dtype=float)
    if transition == "independent":
        xa, xb = min(a0, a1), max(a0, a1)
        ya, yb = min(b0, b1), max(b0, b1)
        return np.array([[xa, ya], [xb, ya], [xb, yb], [xa, yb]], dtype=float)
    if transition == "equal-speed":
        raise ValueError("transition='equal-speed' visits two segments; use transition_path(start, end, 'equal-speed')")
    raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")


def equal_speed_corner(start: Iterable[float], end: Iterable[float]) -> tuple[float, float]:
    """Where an equal-speed jump turns: both motors have moved ``min(|da|, |db|)`` rad.

    Both motors start together and slew at the same rate towards their
    targets, so the pair moves along a diagonal (slope +-1) until the motor
    with the shorter move arrives, then along the other axis.  The arriving
    coordinate is the target's exactly; the other is rounded (at most two
    roundings, see :func:`transition_path` for how the checker covers them).

    Examples
    --------
    >>> equal_speed_corner((0.0, 1.75), (1.72, 2.09))
    (0.33999999999999986, 2.09)
    """
    (a0, b0), (a1, b1) = start, end
    da = a1 - a0
    db = b1 - b0
    if abs(da) <= abs(db):
        return (float(a1), float(b0 + math.copysign(abs(da), db)))
    return (float(a0 + math.copysign(abs(db), da)), float(b1))


def _corner_slack(v: float) -> float:
    # The corner's rounded coordinate has two roundings (|error| <= 2 ulp); allow 4 ulp of max(|v|, 8 rad).
    # ulp(v) <= |v| 2**-52, so this is at least 4 ulp(v). The guard's kernel uses the same formula.
    return 4.0 * max(abs(v), 8.0) * 2.0**-52


def transition_path(start: Iterable[float], end: Iterable[float], transition: str = "synchronized", *,
                    band: tuple[float, float] | None = None) -> list[np.ndarray]:
    """Convex regions that together contain every angle a cycle-boundary jump visits.

    Parameters
    ----------
    start, end : (float, float), rad
        The pair's angles at the end of one cycle and at the start of the next.
    transition : {"synchronized", "equal-speed", "independent", "phase-locked"}
        The motor model (see :data:`~modboat_verify.model.design.MOTOR_MODELS`).
    band : (float, float) or None, rad
        ``phase-locked`` only: the half-widths ``(long, short)`` of the band
        about the equal-speed path (:func:`~modboat_verify.kernel.bands.skew_widths`).

    Returns
    -------
    list of ndarray (k, 2), rad
        ``synchronized``: one segment.  ``independent``: one rectangle.
        ``equal-speed``: two thin triangles, ``start -> corner`` and
        ``corner -> end`` (:func:`equal_speed_corner`), each widened at the
        corner by four units in the last place along the rounded coordinate,
        so that they contain the exact path whatever the rounding of the
        corner (a point or a segment when the jump is along one axis or
        diagonal).  ``phase-locked``: the two equal-speed triangles swept by
        the box of half-widths ``band`` (long along the motor with the longer
        move), cut to the box the jump spans grown by ``band[1]`` on every side
        (a boat on a late clock starts its change up to that far short of its
        boundary angle; :mod:`modboat_verify.kernel.bands`); at most 7 vertices
        each.

    Examples
    --------
    >>> [r.shape for r in transition_path((0.0, 1.75), (1.72, 2.09), "equal-speed")]
    [(3, 2), (3, 2)]
    """
    (a0, b0), (a1, b1) = (float(v) for v in start), (float(v) for v in end)
    if transition == "phase-locked":
        if band is None:
            raise ValueError("transition='phase-locked' needs band=(long, short) half-widths in rad")
        from .bands import clip_to_box, minkowski_box
        long_w, short_w = (float(v) for v in band)
        wa, wb = (short_w, long_w) if abs(a1 - a0) <= abs(b1 - b0) else (long_w, short_w)
        # A boat whose clock runs late is still on its old cycle, up to ``short_w`` short of its boundary angle,
        # when the others start; its own change then starts from there. That point can lie outside the box the
        # jump spans (a growing amplitude), so the box is widened by ``short_w`` on every side.
        e = _corner_slack(max(abs(a0), abs(a1), abs(b0), abs(b1)) + short_w) + short_w
        box = (min(a0, a1) - e, min(b0, b1) - e, max(a0, a1) + e, max(b0, b1) + e)
        return [clip_to_box(minkowski_box(t, wa, wb), box) for t in transition_path((a0, b0), (a1, b1), "equal-speed")]
    if transition != "equal-speed":
        return [transition_region((a0, b0), (a1, b1), transition)]
    ca, cb = equal_speed_corner((a0, b0), (a1, b1))
    if abs(a1 - a0) <= abs(b1 - b0):
        e = _corner_slack(cb)
        lo, hi = (ca, cb - e), (ca, cb + e)
    else:
        e = _corner_slack(ca)
        lo, hi = (ca - e, cb), (ca + e, cb)
    return [_ccw([(a0, b0), lo, hi]), _ccw([lo, hi, (a1, b1)])]


def _ccw(tri) -> np.ndarray:
    """A triangle's vertices counter-clockwise (any order is a valid degenerate triangle)."""
    (x0, y0), (x1, y1), (x2, y2) = tri
    if (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0) < 0:
        tri = [tri[0], tri[2], tri[1]]
    return np.array(tri, dtype=float)


def diagonal_bound(design=None, *, margin: float = 0.0) -> dict:
    """The simple bound that settles diagonal pairs: ``2 sqrt(2) r_t - 2 r_max`` (docs/conventions.md §5 D).

    Each outline lies in the disc of radius ``r_max`` about its centre, and
    diagonal centres are ``2 sqrt(2) r_t`` apart, so the clearance is at least
    the returned ``bound_m`` at every pair of angles.
    """
    design = _check_design(design)
    margin = _check_margin(margin)
    b = 2.0 * math.sqrt(2.0) * design.r_t - 2.0 * design.r_max
    return {"bound_m": b, "holds": b > margin, "margin_left_m": b - margin}


#: relative widening of the reach, so that a pair exactly at ``2 r_max + margin`` (bound = margin) is checked
REACH_SLACK = 1e-9


def reach_kinds(design=None, *, margin: float = 0.0) -> dict:
    """Pair kinds beyond the four neighbour kinds whose boats' outlines can come within the margin.

    A kind's centres are ``|offset|`` apart; each outline lies in its disc of
    radius ``r_max``, so the kind is settled by its disc bound
    ``|offset| - 2 r_max`` when that exceeds the margin.  Returned: every
    kind (named by :func:`~modboat_verify.model.lattice.offset_kind`) not
    farther than ``2 r_max + margin`` (widened by :data:`REACH_SLACK`), with
    its disc bound in m; those whose bound does not exceed the margin need a
    check over all angles.

    Examples
    --------
    >>> reach_kinds()  # the paper's tail reaches no farther than the diagonal neighbours
    {}
    """
    design = _check_design(design)
    margin = _check_margin(margin)
    out = {}
    for k in kinds_within((2.0 * design.r_max + margin) * (1.0 + REACH_SLACK) / design.pitch):
        out[k] = math.hypot(*pair_offset(design, k)) - 2.0 * design.r_max
    return out


#: integer codes of the pair kinds in batched checks
KIND_CODES = {"vertical": 0, "horizontal": 1, "diagonal-right": 2, "diagonal-left": 3}
_KINDS = tuple(KIND_CODES)


@dataclasses.dataclass(frozen=True, eq=False)
class BatchResult:
    """Results of :meth:`PairChecker.check`, one entry per region (arrays of equal length).

    ``status`` holds the strings ``"safe"``, ``"unsafe"``, ``"undecided"``;
    the other fields are as in :class:`RegionResult` (float arrays, m and rad).
    """

    status: np.ndarray
    lower_bound: np.ndarray
    least_found: np.ndarray
    witness: np.ndarray  # (m, 2)
    evaluations: np.ndarray
    #: boxes of the search that met each region (0 only for diagonal pairs settled by the diagonal bound)
    boxes: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.status)

    @property
    def all_safe(self) -> bool:
        return bool(np.all(self.status == SAFE))


@functools.lru_cache(maxsize=16)
def _joined_pyramids(design: TailDesign, kinds: tuple, n):
    """The fields of ``kinds`` concatenated for the batched kernel.

    Cached because they are large (tens of MB at n = 1024) and every guard
    needs the same ones; the arrays are shared, so nothing may write to them.
    """
    chunks, offs, ns = [], [], []
    base = 0
    nlev = 2
    for k in _KINDS:
        if k not in kinds:
            ns.append(0)
            offs.append(None)
            continue
        f = clearance_field(design, k, n)
        chunks.append(f.pyr)
        offs.append(f.pyr_off + base)
        base += len(f.pyr)
        ns.append(f.n)
        nlev = len(f.pyr_off)
    pyr = np.concatenate(chunks) if chunks else np.zeros(1)
    pyr_offs = np.array([o if o is not None else np.zeros(nlev, dtype=np.int64) for o in offs], dtype=np.int64)
    return pyr, pyr_offs, np.array(ns, dtype=np.int64)


class PairChecker:
    """Batched rigorous checks of many neighbour-pair regions for one design and margin.

    This is the object the guard holds: the kernel tables, one
    :class:`ClearanceField` per pair kind that needs one, and the diagonal
    bound.  Diagonal regions are settled by :func:`diagonal_bound` when it
    exceeds the margin (no kernel work); otherwise like the other kinds.

    Parameters
    ----------
    design : TailDesign or None
    margin : float, m
    field_n : int or None
        Grid size of the fields (power of two); None for no fields (slower
        queries, no start-up cost).
    """

    def __init__(self, design=None, *, margin: float = 0.0, field_n: int | None = 1024, kinds=()):
        self.design = _check_design(design)
        self.margin = _check_margin(margin)
        d = self.design
        self.eps = kernel_error_bound(d)
        self.table = outline_table(d)
        self.diagonal = diagonal_bound(d, margin=self.margin)
        extra = []
        for k in kinds:
            if k not in KIND_CODES and k not in extra:
                pair_offset(d, k)  # a name it does not know is a ValueError
                extra.append(k)
        #: every pair kind this checker answers for: the four neighbour kinds (codes 0-3, :data:`KIND_CODES`),
        #: then the ``kinds`` beyond them (pairs within reach of long tails, :func:`~modboat_verify.model.lattice.offset_kind`)
        self.kinds = _KINDS + tuple(extra)
        self.codes = {k: i for i, k in enumerate(self.kinds)}
        self.offsets = np.array([pair_offset(d, k) for k in self.kinds], dtype=float)
        # the disc bound per kind: |offset| - 2 r_max (never used for the side-by-side and column kinds)
        disc = [math.hypot(*o) - 2.0 * d.r_max for o in self.offsets]
        self.disc_bound = np.array([-math.inf, -math.inf, self.diagonal["bound_m"], self.diagonal["bound_m"],
                                    *disc[4:]], dtype=float)
        self.settled = self.disc_bound > self.margin
        need = tuple(k for k in _KINDS if not (k.startswith("diagonal") and self.diagonal["holds"]))
        if field_n is None:
            need = ()
        self.fields = {k: clearance_field(d, k, field_n) for k in need}
        self._pyr, self._pyr_offs, self._pyr_ns = _joined_pyramids(d, need, field_n)
        if extra:  # kinds beyond the four have no field: the search runs on the kernel alone
            self._pyr_offs = np.vstack([self._pyr_offs, np.zeros((len(extra), self._pyr_offs.shape[1]),
                                                                  dtype=np.int64)])
            self._pyr_ns = np.concatenate([self._pyr_ns, np.zeros(len(extra), dtype=np.int64)])


    def check(self, kinds, regions, nverts=None, *, tol: float = math.inf, stop_at_witness: bool = False,
              max_evaluations: int = 20_000, report_tol: float = 1e-3) -> BatchResult:
        """Bracket the least clearance over each region.

        Parameters
        ----------
        kinds : sequence of str or int
            Pair kind of each region (names or :data:`KIND_CODES`).
        regions : ndarray (m, k, 2), rad
            Convex polygons, ``k <= 8`` vertices each, in unwrapped angles
            within ``+-ANGLE_LIMIT`` (each region is the convex hull of its
            vertices, as for :func:`region_min`).
        nverts : ndarray (m,) of int or None
            Vertices used per region (default: all ``k``).
        tol, stop_at_witness, max_evaluations, report_tol
            As for :func:`region_min`; ``tol=inf`` only decides against the margin
            (with a field, the bound is still brought within ``report_tol`` of
            the field's best at no kernel cost).
        """
        try:
            if isinstance(kinds, np.ndarray) and kinds.ndim == 1 and kinds.dtype.kind in "iu":
                codes = kinds.astype(np.int64)  # codes already: no Python per region
            else:
                codes = np.array([self.codes[k] if isinstance(k, str) else int(k) for k in kinds], dtype=np.int64)
        except KeyError as exc:
            raise ValueError(f"pair kind {exc.args[0]!r} is not one this checker was built for "
                             f"({list(self.kinds)}; pass kinds=... to PairChecker)") from None
        if len(codes) and (codes.min() < 0 or codes.max() >= len(self.kinds)):
            raise ValueError(f"pair kind codes must lie in [0, {len(self.kinds)})")
        reg = np.asarray(regions, dtype=float)
        if reg.ndim != 3 or reg.shape[2] != 2 or reg.shape[1] > 8 or reg.shape[0] != len(codes):
            raise ValueError(f"regions of shape {reg.shape} must be (m, k<=8, 2) with m={len(codes)}")
        if not np.all(np.isfinite(reg)):
            raise ValueError("regions contain non-finite angles")
        m = len(codes)
        nv = np.full(m, reg.shape[1], dtype=np.int64) if nverts is None else np.asarray(nverts, dtype=np.int64)
        if nv.shape != (m,) or np.any(nv < 1) or np.any(nv > reg.shape[1]):
            raise ValueError(f"nverts={nverts!r} must give 1 to {reg.shape[1]} vertices for each of the {m} regions")
        for r in range(m) if m and np.max(np.abs(reg)) > ANGLE_LIMIT else ():
            _check_angle_range(f"regions[{r}]", reg[r, :nv[r]])
        rxs = np.ascontiguousarray(reg[:, :, 0])
        rys = np.ascontiguousarray(reg[:, :, 1])
        out = np.empty((m, 7))
        diag = self.settled[codes]  # diagonal and farther pairs the disc bound settles
        work = ~diag
        if work.any():
            idx = np.nonzero(work)[0]
            sub = np.empty((len(idx), 7))
            t = self.table
            _region.batch_region_min(
                t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, t.sup, self.offsets, self.eps, self.design.r_max,
                self._pyr, self._pyr_offs, self._pyr_ns, codes[idx], rxs[idx], rys[idx], nv[idx],
                self.margin, float(tol), float(report_tol), bool(stop_at_witness), int(max_evaluations), sub,
            )
            out[idx] = sub
        if diag.any():
            out[diag] = (_region.SAFE, 0.0, np.nan, np.nan, np.nan, 0, 0)
            out[diag, 1] = self.disc_bound[codes[diag]]
        names = np.array([SAFE, UNSAFE, UNDECIDED], dtype=object)
        return BatchResult(
            status=names[out[:, 0].astype(int)],
            lower_bound=out[:, 1].copy(),
            least_found=out[:, 2].copy(),
            witness=out[:, 3:5].copy(),
            evaluations=out[:, 5].astype(np.int64),
            boxes=out[:, 6].astype(np.int64),
        )
