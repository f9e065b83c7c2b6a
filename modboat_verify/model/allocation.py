"""Drag by projection and the allocation of a wrench to module forces (paper Sec. II, App. A).

Data flow: a :class:`~modboat_verify.model.lattice.Lattice` and a wrench
``b = (F surge N, tau yaw N m)`` give module forces ``f = P+ b``
(paper eq. "forces"), with ``P = [1 ... 1; x_1 ... x_N]``.

Why not ``numpy.linalg.pinv(P) @ b``
------------------------------------
``P+ = P^T (P P^T)^-1`` makes ``f_i = a + c x_i`` with ``(a, c) = (P P^T)^-1 b``:
a line in ``x``.  Appendix A concludes that boats with equal ``x_i`` (every
column) get equal forces, hence the same centreline, which Theorem 1's
vertical case needs.  That holds in exact arithmetic for any formula, but in
floating point a general matrix product (``pinv`` goes through an SVD and
sums ``N`` rounded products per row) can give two boats of one column forces
that differ in the last bits — and for a wrench that makes the column's force
vanish, of *opposite sign*, so one boat swims forward and its neighbour in
reverse: exactly the collision the theorem excludes.  :func:`allocate`
therefore solves the 2×2 system once and evaluates ``a + c * x_i`` per boat
with the same float ``x_i`` for the whole column: equal inputs, one
expression, bitwise-equal outputs, for every wrench.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .lattice import Lattice

if TYPE_CHECKING:  # annotations only
    from .design import TailDesign

__all__ = ['DragCoefficients', 'drag_coefficients', 'drag_at_width', 'structural_matrix', 'allocate', 'allocate_many',
           'check_wrench']


@dataclasses.dataclass(frozen=True)
class DragCoefficients:
    """Drag coefficients of a configuration by projection (paper Sec. II-B).

    Attributes
    ----------
    c_l : float, kg/m
        Linear (surge) drag, from the parallel table at ``width_l``.
    c_r : float, kg m^2
        Rotational (yaw) drag, from the parallel table at ``width_r``.
    width_l, width_r : int
        ``width_x`` and ``max(width_x, width_y)``.
    c_l_extrapolated, c_r_extrapolated : bool
        True when the width lies beyond the design's table and the value comes
        from the extrapolation rule (see :func:`drag_at_width`).
    """

    c_l: float
    c_r: float
    width_l: int
    width_r: int
    c_l_extrapolated: bool
    c_r_extrapolated: bool

    @property
    def extrapolated(self) -> bool:
        """True if either coefficient is extrapolated beyond the measured table."""
        return self.c_l_extrapolated or self.c_r_extrapolated

    def to_dict(self) -> dict:
        return {
            "c_l_kg_per_m": self.c_l,
            "c_r_kg_m2": self.c_r,
            "width_l": self.width_l,
            "width_r": self.width_r,
            "c_l_extrapolated": self.c_l_extrapolated,
            "c_r_extrapolated": self.c_r_extrapolated,
            "extrapolated": self.extrapolated,
        }


def drag_at_width(table, width: int, *, degree: int) -> tuple[float, bool]:
    """Look up a parallel drag table at ``width`` boats, extrapolating beyond it.

    Parameters
    ----------
    table : sequence of float
        Values for widths 1, 2, ..., M (kg/m or kg m^2).
    width : int
        Boats across, >= 1.
    degree : {1, 2}
        Polynomial degree of the extrapolation (1 for ``C_L``, 2 for ``C_R``:
        the paper observes ``C_L`` roughly linear and ``C_R`` roughly
        quadratic in the width).

    Returns
    -------
    value : float
    extrapolated : bool

    Notes
    -----
    Beyond the table the value is the last measured one plus the growth of a
    least-squares polynomial fit over the whole table,
    ``C(n) = C(M) + p(n) - p(M)``: continuous at the table's edge, shaped
    like the fit, and never below ``C(M)`` (a fit that decreases beyond the
    table would otherwise make a bigger raft slip more easily).  With fewer
    than ``degree + 1`` points the fit is ``a n^degree`` through the origin.
    For the paper's tables: ``C_L(6) = 16.45 kg/m``, ``C_R(6) = 534.5 g m^2``.

    Examples
    --------
    >>> drag_at_width([2.48, 4.67, 7.00, 9.75, 13.7], 3, degree=1)
    (7.0, False)
    """
    if isinstance(width, bool) or not isinstance(width, (int, np.integer)) or width < 1:
        raise ValueError(f"width={width!r} must be an integer >= 1")
    if degree not in (1, 2):
        raise ValueError(f"degree={degree!r} must be 1 or 2")
    vals = [float(v) for v in table]
    m = len(vals)
    if width <= m:
        return vals[width - 1], False
    n = np.arange(1, m + 1, dtype=float)
    v = np.asarray(vals)
    if m >= degree + 1:
        coeffs = np.polyfit(n, v, degree)
        grow = float(np.polyval(coeffs, width) - np.polyval(coeffs, m))
    else:
        a = float(np.dot(n**degree, v) / np.dot(n**degree, n**degree))
        grow = a * (width**degree - m**degree)
    return vals[-1] + max(grow, 0.0), True


def drag_coefficients(lattice: Lattice, design: TailDesign | None = None) -> DragCoefficients:
    """``C_L`` at ``width_x`` and ``C_R`` at ``max(width_x, width_y)`` (paper Sec. II-B).

    Parameters
    ----------
    lattice : Lattice
    design : TailDesign, optional
        Source of the parallel drag tables; default the paper's.

    Returns
    -------
    DragCoefficients

    Examples
    --------
    >>> d = drag_coefficients(Lattice.from_file("L"))
    >>> d.c_l, round(d.c_r, 4), d.extrapolated
    (4.67, 0.107, False)
    """
    if design is None:
        from .design import TailDesign

        design = TailDesign.modboat()
    w_l = lattice.width_x
    w_r = max(lattice.width_x, lattice.width_y)
    c_l, e_l = drag_at_width(design.drag_c_l, w_l, degree=1)
    c_r, e_r = drag_at_width(design.drag_c_r, w_r, degree=2)
    return DragCoefficients(c_l=c_l, c_r=c_r, width_l=w_l, width_r=w_r, c_l_extrapolated=e_l, c_r_extrapolated=e_r)


def structural_matrix(lattice: Lattice) -> np.ndarray:
    """The structural matrix ``P = [1 ... 1; x_1 ... x_N]`` (paper eq. "structuralMatrix").

    Returns
    -------
    ndarray, shape (2, N)
        Row 0 ones, row 1 ``x_i`` in m, columns in boat order.
    """
    return np.vstack([np.ones(lattice.n), np.asarray(lattice.x, dtype=float)])


def check_wrench(wrench) -> np.ndarray:
    """Validate a wrench ``(F surge N, tau yaw N m)`` and return it as a float array of shape (2,).

    Raises
    ------
    ValueError
        Not two real numbers, or not finite (the message names the value).
    """
    if isinstance(wrench, (str, bytes)):
        raise ValueError(f"wrench={wrench!r} must be two numbers (surge force N, yaw torque N m)")
    try:
        w = np.asarray(wrench)
    except Exception:  # noqa: BLE001 - any conversion failure is a bad wrench
        raise ValueError(f"wrench={wrench!r} must be two numbers (surge force N, yaw torque N m)") from None
    if w.shape != (2,):
        raise ValueError(f"wrench={wrench!r} has shape {w.shape}; expected (2,): (surge force N, yaw torque N m)")
    if w.dtype == bool or not (np.issubdtype(w.dtype, np.integer) or np.issubdtype(w.dtype, np.floating)):
        raise ValueError(f"wrench={wrench!r} must be two real numbers, got dtype {w.dtype}")
    w = w.astype(float)
    for name, v in zip(("surge force", "yaw torque"), w.tolist()):
        if not math.isfinite(v):
            raise ValueError(f"wrench {name}={v!r} must be finite")
    return w


def _moments(lattice: Lattice) -> tuple[float, float, float, float]:
    """``n``, ``sum x``, ``sum x^2`` and ``det(P P^T)`` of a lattice."""
    x = lattice.x
    n = float(lattice.n)
    # fsum: the entries of P P^T exactly rounded, so the solve does not depend on boat order.
    sx = math.fsum(float(v) for v in x)
    sxx = math.fsum(float(v) * float(v) for v in x)
    return n, sx, sxx, n * sxx - sx * sx


def _line_coefficients(lattice: Lattice, w: np.ndarray) -> tuple[float, float]:
    """Solve ``(P P^T) (a, c) = b`` for the force line ``f(x) = a + c x``."""
    n, sx, sxx, det = _moments(lattice)
    f, tau = float(w[0]), float(w[1])
    a = (sxx * f - sx * tau) / det
    c = (n * tau - sx * f) / det
    return a, c


def allocate(lattice: Lattice, wrench: ArrayLike) -> np.ndarray:
    """Module forces for a wrench by the pseudo-inverse of ``P`` (paper eq. "forces").

    Parameters
    ----------
    lattice : Lattice
        At least two columns wide.
    wrench : sequence of 2 float
        ``(F, tau)``: surge force (N) and yaw torque (N m) about the COM.

    Returns
    -------
    ndarray, shape (N,), N
        ``f_i = a + c x_i`` in boat order, with ``P f = b`` to rounding.
        Boats with equal ``x`` get bitwise-identical forces for every wrench
        (see the module docstring for why this is not ``pinv(P) @ b``).

    Raises
    ------
    ControlError
        A one-column lattice.
    ValueError
        A wrench that is not two finite numbers.

    Examples
    --------
    >>> lat = Lattice.from_file("parallel-2")
    >>> allocate(lat, (0.02, 0.0)).tolist()
    [0.01, 0.01]
    """
    lattice.check_controllable()
    w = check_wrench(wrench)
    a, c = _line_coefficients(lattice, w)
    # One expression per boat from the boat's own x: equal x -> equal bits (App. A in floats).
    # Two elementwise ufuncs (no reduction, no fused multiply-add): each element is the
    # same IEEE operations on the same operands wherever it sits in the array.
    out = a + c * np.asarray(lattice.x, dtype=float)
    if not np.all(np.isfinite(out)):
        # A finite but enormous wrench can overflow the solve; never hand inf/nan to the boats.
        raise ValueError(f"wrench={w.tolist()!r} is too large: the module forces overflow float64")
    return out


def allocate_many(lattice: Lattice, wrenches: ArrayLike) -> np.ndarray:
    """:func:`allocate` for many wrenches at once: row ``i`` is ``allocate(lattice, wrenches[i])``, bit for bit.

    The same IEEE operations on the same operands as :func:`allocate`, one
    wrench per row (elementwise ufuncs, no reductions), so a sweep of
    commands can allocate a whole batch of wrenches in one call.

    Parameters
    ----------
    lattice : Lattice
        At least two columns wide.
    wrenches : array-like, shape (m, 2)
        Rows ``(F N, tau N m)``, finite.

    Returns
    -------
    ndarray, shape (m, N), N

    Raises
    ------
    ControlError
        A one-column lattice.
    ValueError
        Wrenches not of shape (m, 2), not finite, or so large that a force overflows.

    Examples
    --------
    >>> lat = Lattice.from_file("parallel-2")
    >>> allocate_many(lat, [(0.02, 0.0), (0.0, 0.0)]).tolist()
    [[0.01, 0.01], [0.0, 0.0]]
    """
    lattice.check_controllable()
    w = np.asarray(wrenches)
    if w.ndim != 2 or w.shape[1] != 2 or w.dtype == bool or not (
            np.issubdtype(w.dtype, np.integer) or np.issubdtype(w.dtype, np.floating)):
        raise ValueError(f"wrenches of shape {w.shape} and dtype {w.dtype} must be real numbers of shape (m, 2): "
                         "(surge force N, yaw torque N m) per row")
    w = w.astype(float)
    if not np.all(np.isfinite(w)):
        bad = int(np.nonzero(~np.all(np.isfinite(w), axis=1))[0][0])
        raise ValueError(f"wrenches[{bad}]={w[bad].tolist()!r} must be finite")
    n, sx, sxx, det = _moments(lattice)
    f, tau = w[:, 0], w[:, 1]
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below, as allocate() refuses it
        a = (sxx * f - sx * tau) / det
        c = (n * tau - sx * f) / det
        out = a[:, None] + c[:, None] * np.asarray(lattice.x, dtype=float)[None, :]
    if not np.all(np.isfinite(out)):
        bad = int(np.nonzero(~np.all(np.isfinite(out), axis=1))[0][0])
        raise ValueError(f"wrench={w[bad].tolist()!r} is too large: the module forces overflow float64")
    return out
