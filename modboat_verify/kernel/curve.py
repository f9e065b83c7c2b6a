"""The rigorous check of one cycle of general waveforms: a closed curve in each pair's collision space.

Under a general command (:mod:`modboat_verify.model.general`) each boat
follows ``phi_i(t) = phi0_i + A_i cos(w t + phase_i)``, so a neighbour pair
traces the closed curve ``(phi_a(t), phi_b(t))``, ``t in [0, T)``, not the
segment of the paper's phase-locked commands (:func:`~.checker.cycle_region`).
:func:`curve_min` brackets the least clearance along it by branch and bound
over ``t`` (:mod:`._curve`): between samples ``|dphi_i/dt| <= A_i w``, so over
an interval of half-width ``h`` (in ``w t``) each angle moves at most
``A_i h``; with the kernel's error bound ``eps`` and its Lipschitz constant
``r_max`` per angle (docs/conventions.md §3),

    clearance(t) >= sample - eps - r_max (A_a h + A_b h),

tightened near the turning points of the waveform by the second-order bound
``|cos(x + s) - cos x| <= |sin x| |s| + s^2 / 2``, and by the clearance
field's certified cell bounds (:class:`~.checker.ClearanceField`) where they
are higher.  Intervals that cannot be proven are split, down to a minimum
width; a sample with kernel clearance ``<= margin`` is a witness, with its
time.

A bounded clock offset between the two boats (the phase-locked motor model's
``clock_offset_s``, docs/model.md) is covered too: the pair then visits
``(phi_a(t_a), phi_b(t_b))`` for every ``|t_b - t_a| <= delta``, and the
search runs over boxes of the two boats' times, clipped to that band and
split along the one whose angle moves more.  Where the search needs only
whether the clearance exceeds a threshold, the kernel's yes/no form stands in
for its value (docs/general.md, "Quick decisions"); no bound depends on it.

:class:`CurveChecker` checks every pair of a raft in one numba call (the
guard's general waveform, :mod:`modboat_verify.runtime.general`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

from ..model.design import TailDesign
from . import _curve

from .checker import ANGLE_LIMIT, SAFE, UNDECIDED, UNSAFE, ClearanceField, PairChecker, clearance_field
from .clearance import PAIRS, _check_design, _check_margin, _table_args, kernel_error_bound, pair_offset

__all__ = ["CurveResult", "curve_min", "CurveChecker"]

#: m: with a clock offset, the default resolution: a box whose sampled clearance is within this much (plus
#: the kernel's error bound) of the margin is not split further, and its pair is ``undecided`` (docs/general.md)
OFFSET_RESOLUTION = 1e-4


def _check_resolution(resolution, delta) -> float:
    if resolution is None:
        return OFFSET_RESOLUTION if delta > 0.0 else 0.0
    if isinstance(resolution, bool) or not isinstance(resolution, numbers.Real) or not (
            math.isfinite(resolution) and resolution >= 0.0):
        raise ValueError(f"resolution={resolution!r} must be a finite number >= 0 (m) or None")
    return float(resolution)

_STATUS = {0: SAFE, 1: UNSAFE, 2: UNDECIDED, 3: "unchecked"}


@dataclasses.dataclass(frozen=True)
class CurveResult:
    """Bracket of the least clearance of one pair along one general cycle.

    Attributes
    ----------
    status : {"safe", "unsafe", "undecided"}
        ``safe``: clearance > margin at every instant of the cycle (a proof
        for the continuum of ``t``).  ``unsafe``: the kernel finds clearance
        ``<= margin`` at ``witness_t``.  ``undecided``: neither within the
        budget (treat as unsafe).
    lower_bound : float, m
        Certified lower bound of the clearance along the whole cycle.
    least_found : float, m
        Least kernel clearance at a sampled instant whose value was computed
        (``inf`` when the field decided every interval without a kernel call,
        or quick decisions every sample).
    witness_t : float, s
        The instant of ``least_found`` in ``[0, period_s)``.
    witness : (float, float), rad
        ``(phi_a, phi_b)`` at ``witness_t``.
    evaluations, intervals : int
        Kernel evaluations and time intervals visited.
    """

    status: str
    lower_bound: float
    least_found: float
    witness_t: float
    witness: tuple[float, float]
    evaluations: int
    intervals: int

    @property
    def safe(self) -> bool:
        return self.status == SAFE


def _check_waveform(name, wf) -> tuple[float, float, float]:
    try:
        p, a, f = wf
    except (TypeError, ValueError):
        raise ValueError(f"{name}={wf!r} must be (phi0, amplitude, phase) in rad") from None
    out = []
    for field, v in (("phi0", p), ("amplitude", a), ("phase", f)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ValueError(f"{name}: {field}={v!r} must be a finite number (rad)")
        out.append(float(v))
    if out[1] < 0:
        raise ValueError(f"{name}: amplitude={out[1]!r} must be >= 0 (rad)")
    if abs(out[0]) + out[1] > ANGLE_LIMIT:
        raise ValueError(f"{name}: |phi0| + amplitude = {abs(out[0]) + out[1]!r} rad exceeds +-{ANGLE_LIMIT:g} rad")
    return out[0], out[1], out[2]


def _check_nonneg(name, v, unit) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (v >= 0) or math.isnan(v):
        raise ValueError(f"{name}={v!r} must be a number >= 0 ({unit})")
    return float(v)


def _check_period(period_s) -> float:
    if isinstance(period_s, bool) or not isinstance(period_s, numbers.Real) or not (
            math.isfinite(period_s) and period_s > 0):
        raise ValueError(f"period_s={period_s!r} must be a positive finite time (s)")
    return float(period_s)


def curve_min(design: TailDesign | None, pair: str | tuple[float, float], waveform_a: tuple[float, float, float],
              waveform_b: tuple[float, float, float], *, period_s: float = 1.5, margin: float = 0.0,
              clock_offset_s: float = 0.0, tol: float = math.inf, stop_at_witness: bool = False,
              field: ClearanceField | bool | None = True, max_evaluations: int = 200_000,
              resolution: float | None = None) -> CurveResult:
    """Rigorously bracket the least clearance of a pair along one cycle of general waveforms.

    Parameters
    ----------
    design : TailDesign or None
    pair : str or (float, float)
        A pair name or an explicit offset (m); a field is used only for names.
    waveform_a, waveform_b : (float, float, float), rad
        ``(phi0, amplitude, phase)`` of each boat: ``phi0 + A cos(w t + phase)``.
    period_s : float, s
        The shared period (sets the time of the witness and the clock offset's effect).
    margin : float, m
        Safe means clearance > margin at every instant.
    clock_offset_s : float, s
        Largest offset between the two boats' waveform clocks (0: exactly in step).
    tol : float, m
        Refine until the lower bound is within ``tol`` of the least value
        found (``inf``: only decide against the margin).
    stop_at_witness : bool
        Return at the first instant with clearance ``<= margin`` (``unsafe``),
        or at the first piece of the cycle that cannot be proven
        (``undecided``, lower bound ``-inf``).
    field : ClearanceField, True, False or None
        True: the cached default field of the pair kind; False/None: kernel only.
    max_evaluations : int
        Kernel budget; exhausting it undecided gives ``undecided``.
    resolution : float or None, m
        A piece of the cycle whose sampled clearance is within ``resolution``
        (plus the kernel's error bound) of the margin is not split further:
        its pair is ``undecided`` unless a witness turns up.  None: 0.1 mm
        with a clock offset (where such pieces cost a two-dimensional search),
        0 without.

    Returns
    -------
    CurveResult

    Raises
    ------
    ValueError
        Any argument out of its domain (the message names it).

    Examples
    --------
    >>> r = curve_min(None, "horizontal", (0.0, 1.0, 0.0), (0.0, 1.0, 0.0))
    >>> r.status, r.lower_bound > 0.0
    ('safe', True)
    >>> curve_min(None, "horizontal", (1.2, 0.3, 0.0), (-1.2, 0.3, 0.0)).status
    'unsafe'
    """
    design = _check_design(design)
    dx, dy = pair_offset(design, pair)
    margin = _check_margin(margin)
    pa, aa, fa = _check_waveform("waveform_a", waveform_a)
    pb, ab, fb = _check_waveform("waveform_b", waveform_b)
    period_s = _check_period(period_s)
    delta = _check_nonneg("clock_offset_s", clock_offset_s, "s")
    if not math.isfinite(delta):
        raise ValueError(f"clock_offset_s={clock_offset_s!r} must be finite (s)")
    tol = _check_nonneg("tol", tol, "m; inf allowed")
    res = _check_resolution(resolution, delta)
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, numbers.Integral) or max_evaluations < 1:
        raise ValueError(f"max_evaluations={max_evaluations!r} must be an integer >= 1")
    if field is True:
        field = clearance_field(design, pair) if isinstance(pair, str) and pair in PAIRS else None
    elif field is False:
        field = None
    elif field is not None and not isinstance(field, ClearanceField):
        raise TypeError(f"field={field!r} must be a ClearanceField, True, False or None")
    if field is not None and (field.design != design or not isinstance(pair, str) or field.kind != pair):
        raise ValueError(f"field for {field.kind!r} does not match pair={pair!r} and this design")
    if field is None:
        pyr, off, n = np.zeros(1), np.zeros(2, dtype=np.int64), 0
    else:
        pyr, off, n = field.pyr, field.pyr_off, field.n
    w = 2.0 * math.pi / period_s
    e = min(w * delta, 2.0 * math.pi)
    out = np.empty(9)
    _curve.curve_min(*_table_args(design), dx, dy, kernel_error_bound(design), design.r_max, pyr, off, n,
                     pa, aa, fa, pb, ab, fb, e, margin, res, tol, bool(stop_at_witness), int(max_evaluations), out,
                     np.empty((0, 2)))
    return _result(out, w)


def _result(row, w) -> CurveResult:
    return CurveResult(status=_STATUS[int(row[0])], lower_bound=float(row[1]), least_found=float(row[2]),
                       witness_t=float(row[3]) / w, witness=(float(row[4]), float(row[5])),
                       evaluations=int(row[6]), intervals=int(row[7]))


class CurveChecker:
    """Every pair of a raft checked along one general cycle, in one numba call.

    Parameters
    ----------
    checker : PairChecker
        The design's batched region checker (its fields, offsets and disc bounds are shared).
    pairs : sequence of (kind, int, int)
        ``(kind, index_a, index_b)`` with boat *indices* into the arrays
        :meth:`check` takes (e.g. a lattice's ``pairs_within``, mapped to indices).
    clock_offset_s : float, s
        Largest offset between two boats' waveform clocks.
    resolution : float or None, m
        As for :func:`curve_min` (None: 0.1 mm with a clock offset, 0 without).
    """

    def __init__(self, checker: PairChecker, pairs, *, clock_offset_s: float = 0.0,
                 resolution: float | None = None):
        if not isinstance(checker, PairChecker):
            raise TypeError(f"checker={checker!r} must be a PairChecker")
        self.checker = checker
        self.pairs = tuple(pairs)
        self.clock_offset_s = _check_nonneg("clock_offset_s", clock_offset_s, "s")
        if not math.isfinite(self.clock_offset_s):
            raise ValueError(f"clock_offset_s={clock_offset_s!r} must be finite (s)")
        self.resolution = _check_resolution(resolution, self.clock_offset_s)
        self._codes = np.array([checker.codes[k] for k, _, _ in self.pairs], dtype=np.int64)
        self._ia = np.array([a for _, a, _ in self.pairs], dtype=np.int64)
        self._ib = np.array([b for _, _, b in self.pairs], dtype=np.int64)
        self._settled = np.ascontiguousarray(checker.settled[self._codes]) if len(self.pairs) else np.zeros(0, bool)
        self._value = np.ascontiguousarray(checker.disc_bound[self._codes]) if len(self.pairs) else np.zeros(0)
        self._kargs = (*_table_args(checker.design), checker.offsets, checker.eps, checker.design.r_max,
                       checker._pyr, checker._pyr_offs, checker._pyr_ns)

    def check(self, phi0, amp, phase, period_s: float, *, tol: float = math.inf, stop_at_witness: bool = False,
              max_evaluations: int = 20_000) -> tuple[bool, np.ndarray]:
        """Whether every pair is proven safe, and the per-pair rows.

        Parameters
        ----------
        phi0, amp, phase : ndarray (n,), rad
            Per boat, in the order of the indices of ``pairs`` (finite; the caller validated them).
        period_s : float, s

        Returns
        -------
        (bool, ndarray (p, 9))
            Rows: status code (0 safe, 1 unsafe, 2 undecided, 3 not checked:
            with ``stop_at_witness``, the pairs after the first one not
            proven; such a search ends at its first contact or at its first
            piece that cannot be proven, and its lower bound is ``-inf``),
            lower bound (m), least found (m), witness ``w t`` (rad), witness
            angles (rad), evaluations, intervals, 0.
        """
        out = np.empty((len(self.pairs), 9))
        w = 2.0 * math.pi / float(period_s)
        e = min(w * self.clock_offset_s, 2.0 * math.pi)
        ok = _curve.batch_curve_min(*self._kargs, self._codes, self._settled, self._value, self._ia, self._ib,
                                    np.ascontiguousarray(phi0, dtype=float), np.ascontiguousarray(amp, dtype=float),
                                    np.ascontiguousarray(phase, dtype=float), e, self.checker.margin, self.resolution,
                                    float(tol),
                                    bool(stop_at_witness), int(max_evaluations), out)
        return bool(ok), out

    def leaves(self, phi0, amp, phase, period_s: float, *, max_leaves: int = 100_000,
               max_evaluations: int = 200_000) -> tuple[bool, list]:
        """A kernel-only proof of every pair's cycle (no field cells), with its leaves for the audit log.

        Returns
        -------
        (bool, list)
            Whether every pair is proven, and per pair ``None`` (settled by its
            disc bound) or an array ``(k, 2)`` of the ``w t`` intervals (rad) of
            its leaves, which together cover ``[0, 2 pi)``.  A pair whose leaves
            did not fit in ``max_leaves`` is not proven.
        """
        c = self.checker
        if self.clock_offset_s:
            raise ValueError("leaves are recorded for clock_offset_s = 0 only (one parameter, w t)")
        e = 0.0
        t = _table_args(c.design)
        ok, out_leaves = True, []
        for r, (k, a, b) in enumerate(self.pairs):
            if self._settled[r]:
                out_leaves.append(None)
                continue
            dx, dy = c.offsets[self._codes[r]]
            row = np.empty(9)
            buf = np.empty((max_leaves, 2))
            _curve.curve_min(*t, float(dx), float(dy), c.eps, c.design.r_max, np.zeros(1), np.zeros(2, dtype=np.int64),
                             0, float(phi0[a]), float(amp[a]), float(phase[a]), float(phi0[b]), float(amp[b]),
                             float(phase[b]), e, c.margin, 0.0, math.inf, False, int(max_evaluations), row, buf)
            n = int(row[8])
            ok = ok and row[0] == 0 and n >= 0
            out_leaves.append(buf[:max(n, 0)].copy())
        return ok, out_leaves

    def results(self, rows: np.ndarray, period_s: float) -> list[CurveResult]:
        """The rows of :meth:`check` as :class:`CurveResult` objects."""
        w = 2.0 * math.pi / float(period_s)
        return [_result(r, w) for r in rows]



