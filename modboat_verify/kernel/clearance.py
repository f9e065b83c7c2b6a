"""Signed clearance of two docked Modboats' bottom bodies: the suite's one geometric question.

``signed_clearance(design, pair, phi_a, phi_b)`` answers, in metres, how far
apart the two outlines are at motor angles ``phi_a`` and ``phi_b`` (docs/conventions.md §3):
the Euclidean distance when they are apart, and minus a penetration depth when
they overlap.  ``collides`` is the fast yes/no form used on hot paths and
``collision_map`` the paper's collision-space picture.

What the negative values mean.  Each outline is the union of a few convex
sectors (:mod:`modboat_verify.kernel.outline`); when the outlines overlap the value is
``-max`` over overlapping sector pairs of their penetration depth (the length
of the shortest translation that separates the two sectors).  It is therefore
a lower bound on the translation that separates the whole outlines, zero
exactly at first contact, and Lipschitz like the distance.

Error bound.  The kernel computes on inscribed polygons, so when apart
``true <= value <= true + kernel_error_bound(design)`` (up to the GJK
tolerance, included in the bound).  A value is reproducible to about 1e-11 m:
where the search starts depends on the batch (the previous pair's direction,
or, for batches of ``WARM_TABLE_MIN_PAIRS`` or more, the offset's warm-start
table), and it stops once its two bounds agree to 1e-12 m (1e-11 m for depths).  The clearance is Lipschitz in
``(phi_a, phi_b)`` with constant ``r_max`` per angle: turning one outline by
``d`` rad moves each of its points by at most ``r_max * d``.  Together they
turn samples into proofs: for any angles within ``(da, db)`` of a sample,
``true >= value - kernel_error_bound - r_max * (|da| + |db|)``.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import numbers
import threading

import numpy as np
from numpy.typing import ArrayLike

from ..kernel import _kernels
from ..model.design import TailDesign
from ..model.lattice import kind_offset
from .outline import outline_table

__all__ = ['PAIRS', 'pair_offset', 'signed_clearance', 'collides', 'collision_map', 'CollisionMap', 'kernel_error_bound', 'lipschitz_constant']

#: Neighbour pairs (docs/conventions.md §3): offset of the second boat's centre from the first's, in pitches (2 r_t).
PAIRS = {
    "vertical": (0.0, -1.0),  # (front, rear)
    "horizontal": (1.0, 0.0),  # (left, right)
    "diagonal-right": (1.0, -1.0),  # (front-left, rear-right)
    "diagonal-left": (-1.0, -1.0),  # (front-right, rear-left)
}


def _check_design(design) -> TailDesign:
    if design is None:
        return TailDesign.modboat()
    if not isinstance(design, TailDesign):
        raise TypeError(f"design={design!r} must be a TailDesign (or None for the paper's design)")
    return design


def pair_offset(design: TailDesign | None, pair: str | tuple[float, float]) -> tuple[float, float]:
    """Centre offset ``(dx, dy)`` in metres of the second boat from the first.

    Parameters
    ----------
    design : TailDesign or None
    pair : str or (float, float)
        A name from :data:`PAIRS` or an explicit offset in metres.

    Raises
    ------
    ValueError
        Unknown pair name, or an offset that is not two finite numbers with
        non-zero length.

    Examples
    --------
    >>> pair_offset(None, "vertical")
    (0.0, -0.1524)
    """
    design = _check_design(design)
    if isinstance(pair, str):
        if pair in PAIRS:
            ux, uy = PAIRS[pair]
        else:  # a pair kind beyond the four neighbours, named by its cell offset ("offset(+2,-1)")
            try:
                ux, uy = (float(v) for v in kind_offset(pair))
            except ValueError:
                raise ValueError(f"pair={pair!r} is unknown; use one of {sorted(PAIRS)}, a kind 'offset(+DC,-DR)' "
                                 "or an offset (dx, dy) in m") from None
        return (ux * design.pitch + 0.0, uy * design.pitch + 0.0)
    try:
        dx, dy = pair
    except (TypeError, ValueError):
        raise ValueError(f"pair={pair!r} must be a pair name or an offset (dx, dy) in m") from None
    for name, v in (("dx", dx), ("dy", dy)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ValueError(f"pair offset {name}={v!r} must be a finite number of metres")
    if math.hypot(dx, dy) == 0.0:
        raise ValueError(f"pair offset {(dx, dy)!r} puts both boats at one centre")
    return float(dx), float(dy)


def _angles(name: str, value) -> np.ndarray:
    if isinstance(value, (bool, str, bytes)):
        raise ValueError(f"{name}={value!r} must be an angle in rad, not a {type(value).__name__}")
    if isinstance(value, np.ndarray) and value.dtype.kind not in "fiu":
        raise ValueError(f"{name} has dtype {value.dtype}; angles must be real numbers in rad")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a number or array of angles in rad") from None
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0]
        raise ValueError(f"{name} contains {bad!r}; angles must be finite (rad)")
    return arr


def _flat_angles(phi_a, phi_b):
    """Checked, broadcast, flattened float64 copies of both angle arguments, and their shape."""
    a = _angles("phi_a", phi_a)
    b = _angles("phi_b", phi_b)
    try:
        a2, b2 = np.broadcast_arrays(a, b)
    except ValueError:
        raise ValueError(f"phi_a shape {a.shape} and phi_b shape {b.shape} do not broadcast") from None
    fa = np.ascontiguousarray(a2, dtype=float).ravel()
    fb = np.ascontiguousarray(b2, dtype=float).ravel()
    return fa, fb, a2.shape


def _check_margin(margin) -> float:
    if isinstance(margin, bool) or not isinstance(margin, numbers.Real) or not math.isfinite(margin) or margin < 0:
        raise ValueError(f"margin={margin!r} must be a finite length >= 0 in m")
    return float(margin)


def _table_args(design: TailDesign):
    t = outline_table(design)
    return t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, t.sup


#: batches of at least this many pairs build their offset's warm-start table (kept in memory, see
#: :func:`_warm_table`); smaller batches use a table that already exists, else GJK's plain start
WARM_TABLE_MIN_PAIRS = 4096
_WARM_KEEP = 16  # warm-start tables kept in memory (least recently used dropped); about 170 kB each
_WARM: collections.OrderedDict = collections.OrderedDict()
_WARM_LOCK = threading.Lock()


def _warm_table(design: TailDesign, dx: float, dy: float, build: bool):
    """The warm-start table ``(wk, wu, supc)`` of one design and offset (m), or None when not built and not ``build``.

    ``_kernels._WARM_GRID`` squared nodes over the two tips' angles from the line of centres; at
    each, the sector pair that decides the clearance and GJK's final direction (see
    ``_kernels.warm_table``).  Built deterministically (about 16,000 clearance evaluations), so the
    same on any number of threads.  The table only chooses where the search starts, never what it
    may conclude.  ``supc`` are the outline's coarse support samples (``_kernels.coarse_support``).
    """
    key = (design, dx, dy)
    with _WARM_LOCK:
        tab = _WARM.get(key)
        if tab is not None:
            _WARM.move_to_end(key)
            return tab
        if not build:
            return None
        g = _kernels._WARM_GRID
        wk = np.empty(g * g, dtype=np.int16)
        wu = np.empty((g * g, 2), dtype=np.float32)  # a start direction: single precision is plenty
        args = _table_args(design)
        _kernels.warm_table(*args, dx, dy, g, wk, wu)
        supc = np.empty((len(args[5]) - 1, _kernels._COARSE_SAMPLES))
        _kernels.coarse_support(args[0], args[1], args[5], supc)
        # the kernels never write them; left writable so that every caller, the compiled batch path
        # included, shares one compiled form of the kernels (numba compiles read-only arrays apart)
        _WARM[key] = (wk, wu, supc)
        while len(_WARM) > _WARM_KEEP:
            _WARM.popitem(last=False)
        return wk, wu, supc


def signed_clearance(
    design: TailDesign | None, pair: str | tuple[float, float], phi_a: ArrayLike, phi_b: ArrayLike
) -> float | np.ndarray:
    """Signed clearance (m) between two neighbours' bottom bodies.

    Parameters
    ----------
    design : TailDesign or None
        None means the paper's design.
    pair : str or (float, float)
        ``"vertical"``, ``"horizontal"``, ``"diagonal-right"``, ``"diagonal-left"``
        (docs/conventions.md §3), or the second boat's centre offset from the first in m.
    phi_a, phi_b : float or ndarray, rad
        Motor angles of the first and second boat (broadcast together).

    Returns
    -------
    float or ndarray, m
        Distance between the outlines when apart; minus the largest
        sector-pair penetration depth when they overlap.  A float for
        scalar inputs, else an array of the broadcast shape.

    Raises
    ------
    ValueError
        Non-finite angles, unknown pair, bad offset.

    Examples
    --------
    >>> c = signed_clearance(None, "vertical", 0.0, 0.0)   # both tips rearward
    >>> round(c * 1000, 1)   # mm
    39.4
    """
    design = _check_design(design)
    dx, dy = pair_offset(design, pair)
    fa, fb, shape = _flat_angles(phi_a, phi_b)
    out = np.empty(fa.shape[0])
    tab = _warm_table(design, dx, dy, fa.shape[0] >= WARM_TABLE_MIN_PAIRS)
    if tab is not None:
        vx, vy, pq, bk, sc, sec, bc, _ = _table_args(design)
        _kernels.clearance_many_warm(vx, vy, pq, bk, sc, sec, bc, tab[2], dx, dy, tab[0], tab[1], fa, fb, out)
    else:
        _kernels.clearance_many(*_table_args(design), dx, dy, fa, fb, out)
    if not shape:
        return float(out[0])
    return out.reshape(shape)


def collides(
    design: TailDesign | None, pair: str | tuple[float, float], phi_a: ArrayLike, phi_b: ArrayLike, *,
    margin: float = 0.0,
) -> bool | np.ndarray:
    """Whether the kernel's clearance is at most ``margin`` (the fast yes/no form).

    Same answer as ``signed_clearance(...) <= margin`` except within the GJK
    tolerance (about 1e-11 m) of the margin, where the two may stop at
    slightly different bounds; it stops as soon as the question is decided.  It does not add :func:`kernel_error_bound`: rigorous callers
    (the checker behind certificates and the guard) add it to the margin.

    Parameters
    ----------
    design, pair, phi_a, phi_b
        As for :func:`signed_clearance`.
    margin : float, m
        Required clearance, >= 0.

    Returns
    -------
    bool or ndarray of bool

    Examples
    --------
    >>> collides(None, "vertical", 0.0, 0.0)
    False
    >>> collides(None, "vertical", 0.0, math.pi)   # front tip rearward, rear tip forward
    True
    """
    design = _check_design(design)
    dx, dy = pair_offset(design, pair)
    m = _check_margin(margin)
    fa, fb, shape = _flat_angles(phi_a, phi_b)
    out = np.empty(fa.shape[0], dtype=np.bool_)
    _kernels.collides_many(*_table_args(design), dx, dy, fa, fb, m, out)
    if not shape:
        return bool(out[0])
    return out.reshape(shape)


@dataclasses.dataclass(frozen=True, eq=False)
class CollisionMap:
    """Clearance over an n x n grid of motor angles (the paper's collision-space figure).

    Attributes
    ----------
    phi : ndarray (n,), rad
        Grid angles in (-pi, pi]: ``phi[k] = -pi + 2 pi (k + 1) / n``.
    clearance : ndarray (n, n), m
        ``clearance[i, j]`` at ``phi_a = phi[i]``, ``phi_b = phi[j]``.
    pair : str or tuple
    margin : float, m
    design : TailDesign
    """

    phi: np.ndarray
    clearance: np.ndarray
    pair: object
    margin: float
    design: TailDesign

    @property
    def contact(self) -> np.ndarray:
        """Boolean grid: clearance <= margin."""
        return self.clearance <= self.margin

    @property
    def fraction_in_contact(self) -> float:
        return float(np.mean(self.contact))

    def extent(self) -> dict:
        """Ranges of phi_a and phi_b (rad) over the grid points in contact, or None if none are."""
        c = self.contact
        if not c.any():
            return {"phi_a": None, "phi_b": None}
        ia = np.where(c.any(axis=1))[0]
        ib = np.where(c.any(axis=0))[0]
        return {
            "phi_a": (float(self.phi[ia.min()]), float(self.phi[ia.max()])),
            "phi_b": (float(self.phi[ib.min()]), float(self.phi[ib.max()])),
        }

    def summary(self) -> dict:
        i, j = np.unravel_index(int(np.argmin(self.clearance)), self.clearance.shape)
        return {
            "pair": self.pair if isinstance(self.pair, str) else list(self.pair),
            "n": int(len(self.phi)),
            "margin_m": self.margin,
            "fraction_in_contact": self.fraction_in_contact,
            "contact_extent_rad": self.extent(),
            "min_clearance_m": float(self.clearance[i, j]),
            "min_at_rad": [float(self.phi[i]), float(self.phi[j])],
            "max_clearance_m": float(self.clearance.max()),
        }


def collision_map(design: TailDesign | None, pair: str, n: int = 512, *, margin: float = 0.0) -> CollisionMap:
    """Signed clearance over an ``n x n`` grid of ``(phi_a, phi_b)`` in (-pi, pi]^2.

    Parameters
    ----------
    design : TailDesign or None
    pair : str or (float, float)
    n : int
        Grid points per axis, 2..8192.
    margin : float, m
        Contact means clearance <= margin (for ``contact`` and the summary).

    Examples
    --------
    >>> m = collision_map(None, "vertical", n=64)
    >>> 0.0 < m.fraction_in_contact < 0.5
    True
    """
    design = _check_design(design)
    dx, dy = pair_offset(design, pair)
    mg = _check_margin(margin)
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or not 2 <= n <= 8192:
        raise ValueError(f"n={n!r} must be an integer in [2, 8192]")
    n = int(n)
    phi = _map_angles(n)
    out = _grid(design, dx, dy, phi)
    return CollisionMap(phi=phi, clearance=out, pair=pair, margin=mg, design=design)


def _map_angles(n: int) -> np.ndarray:
    """The map's grid ``-pi + 2 pi (k + 1) / n``, computed as ``pi (2 k + 2 - n) / n``.

    The integer numerator makes the rounding symmetric: ``-phi[k]`` equals
    ``phi[n - k - 2]`` bit for bit, the last node is pi exactly and, for even
    ``n``, node ``n/2 - 1`` is 0 exactly (``-pi + ...`` misses both by a float
    step), so the mirrored half of :func:`_grid` holds values at the very grid angles.
    """
    return math.pi * (2.0 * np.arange(1, n + 1) - n) / n


def _mirror_symmetric(design: TailDesign) -> bool:
    """Whether the outline is symmetric about the tip axis, r(delta) = r(-delta)."""
    d = np.array([k[0] for k in design.knots])
    return bool(np.allclose(design.radius(-d), design.radius(d), rtol=0.0, atol=1e-15))


def _grid(design: TailDesign, dx: float, dy: float, phi: np.ndarray) -> np.ndarray:
    """Clearance on phi x phi, using the mirror symmetry of a symmetric outline where it applies.

    Reflecting the scene in the y axis maps a boat at motor angle phi to -phi
    and the offset (dx, dy) to (-dx, dy).  For a symmetric outline this gives
    ``c(a, b) = c(-a, -b)`` for vertical offsets (dx = 0), so half the rows
    determine the rest; on this grid ``-phi[k] == phi[(n - k - 2) % n]`` exactly (:func:`_map_angles`).
    """
    n = len(phi)
    out = np.empty((n, n))
    args = _table_args(design)
    if dx == 0.0 and n % 2 == 0 and n >= 4 and _mirror_symmetric(design):
        mirror = (n - np.arange(n) - 2) % n
        rows = np.r_[np.arange(n // 2), n - 1]
        part = np.empty((len(rows), n))
        _kernels.clearance_grid(*args, dx, dy, np.ascontiguousarray(phi[rows]), phi, part)
        out[rows] = part
        rest = np.arange(n // 2 - 1)  # rows whose mirrors n-2 .. n/2 are not computed
        out[mirror[rest]] = part[rest][:, mirror]
        return out
    _kernels.clearance_grid(*args, dx, dy, phi, phi, out)
    return out


def kernel_error_bound(design: TailDesign | None = None) -> float:
    """Bound (m) on |kernel clearance - true clearance| for this design's outline.

    Twice the polygons' chord error (one per outline) plus the GJK tolerance
    and a rounding allowance of 1e-11 m.  When the outlines are apart the
    kernel never under-reports by more than that: ``true <= value + 2e-11``.
    The bound is stated for motor angles within +-1024 rad: farther out, one
    float step of the angle itself (1.2e-10 rad at 1e6 rad) outgrows the slack
    of the support samples that order the sector pairs.
    """
    design = _check_design(design)
    t = outline_table(design)
    return 2.0 * t.chord_error + _kernels._GJK_TOL + 1e-11


def lipschitz_constant(design: TailDesign | None = None) -> float:
    """Lipschitz constant (m/rad) of the clearance in each motor angle: ``r_max``."""
    return _check_design(design).r_max
