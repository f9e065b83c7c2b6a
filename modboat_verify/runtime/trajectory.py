"""Sampled trajectories: a time series of motor angles per boat with a stated rate bound (as an MPC sends).

Between two samples ``(t_k, phi_k)`` and ``(t_{k+1}, phi_{k+1})`` a motor that
passes through both and never turns faster than ``rate`` (rad/s) stays, at
time ``t_k + s``, within ``[max(phi_k - rate s, phi_{k+1} - rate (dt - s)),
min(phi_k + rate s, phi_{k+1} + rate (dt - s))]``; over a sub-interval
``[s0, s1]`` that is one interval per boat, so the pair stays in the box they
span.  Under ``phase-locked`` motors each boat runs its series by its own
clock, up to the design's ``clock_offset_s`` off the others', so the second
boat of each pair is widened by ``rate clock_offset_s`` on each side.
:func:`check_trajectory` proves every such box of every pair within reach
safe with the shared region checker, halving per pair the time intervals
whose boxes it cannot prove (at most ``depth`` times), and proves the jump
from the guard's present state to the first sample under the declared motor
model (the general waveform's regions).  Samples that a motor within the
rate bound cannot follow are rejected.

With an audit log each check is written as a ``"trajectory"`` record; with
``proofs=True`` a safe one carries, per pair, its proven time pieces
``[k, s0, s1, bound_m]`` (``"modboat-verify.trajectory-proof/1"``), which
``audit --check`` re-proves (docs/general.md).  A safe trajectory whose
record cannot be written is returned ``undecided``.

Verdicts: ``safe`` (every box and the jump proven), ``unsafe`` (a sample
itself has kernel clearance ``<= margin``: a real witness), ``undecided``
(neither; a guard treats it as unsafe).  The check releases nothing: it
answers whether the trajectory may be sent.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import time

import numpy as np

from ..errors import CommandError
from ..kernel.checker import SAFE, UNSAFE
from .audit import AuditError, jsonable

__all__ = ["TrajectoryResult", "check_trajectory", "TRAJECTORY_PROOF_FORMAT"]

#: the format of a trajectory record's ``"proof"`` entry (the independent checker names it too)
TRAJECTORY_PROOF_FORMAT = "modboat-verify.trajectory-proof/1"


@dataclasses.dataclass(frozen=True)
class TrajectoryResult:
    """Verdict of a sampled trajectory.

    Attributes
    ----------
    status : {"safe", "unsafe", "undecided"}
    reasons : tuple of str
        What failed (pair, time interval, bound), empty when safe.
    lower_bound : float, m
        Least certified lower bound over every box (``-inf`` when not every box was proven).
    boxes : int
        Regions checked.
    """

    status: str
    reasons: tuple
    lower_bound: float
    boxes: int

    @property
    def safe(self) -> bool:
        return self.status == SAFE


def _ranges(p0, p1, rate, dt, s0, s1):
    lo = np.maximum(p0 - rate * s1, p1 - rate * (dt - s0))
    hi = np.minimum(p0 + rate * s1, p1 + rate * (dt - s0))
    pad = 1e-12 * (1.0 + np.abs(p0) + np.abs(p1))  # rounding of the bounds above
    return lo - pad, hi + pad


def check_trajectory(guard, times, angles, rate_bound: float, *, depth: int = 8) -> TrajectoryResult:
    """Prove a sampled trajectory safe for every pair of ``guard``'s configuration.

    Parameters
    ----------
    guard : Guard
    times : array-like (m,), s
        Strictly increasing sample times, ``m >= 1``.
    angles : array-like (m, n), rad
        Motor angles per sample, one column per boat in the lattice's boat order.
    rate_bound : float, rad/s
        The most any motor turns per second between samples (positive, finite).
    depth : int
        Most halvings of a sample interval whose box is not proven.

    Raises
    ------
    CommandError
        Malformed input (shape, non-finite values, non-increasing times,
        samples farther apart than the rate bound allows), naming the field and the value.
    """
    n = len(guard.lattice.ids)
    try:
        t = np.asarray(times, dtype=float)
        phi = np.asarray(angles, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CommandError(f"times and angles must be arrays of numbers ({exc})") from None
    if t.ndim != 1 or t.size < 1:
        raise CommandError(f"times of shape {t.shape} must be one row of at least one sample time (s)")
    if phi.shape != (t.size, n):
        raise CommandError(f"angles of shape {phi.shape} must be ({t.size}, {n}): one row per sample, "
                           f"one column per boat {list(guard.lattice.ids)}")
    if not np.all(np.isfinite(t)):
        raise CommandError(f"times[{int(np.argmin(np.isfinite(t)))}] is not finite")
    if not np.all(np.isfinite(phi)):
        k, b = np.argwhere(~np.isfinite(phi))[0]
        raise CommandError(f"angles[{k}][{b}] (boat {guard.lattice.ids[b]}) = {float(phi[k, b])!r} is not finite")
    if np.any(np.abs(phi) > 64.0):
        k, b = np.argwhere(np.abs(phi) > 64.0)[0]
        raise CommandError(f"angles[{k}][{b}] = {float(phi[k, b])!r} rad lies beyond +-64 rad")
    if isinstance(rate_bound, bool) or not isinstance(rate_bound, numbers.Real) or not (
            math.isfinite(rate_bound) and rate_bound > 0):
        raise CommandError(f"rate_bound={rate_bound!r} must be a positive finite rate (rad/s)")
    if isinstance(depth, bool) or not isinstance(depth, numbers.Integral) or not 0 <= depth <= 30:
        raise CommandError(f"depth={depth!r} must be an integer in [0, 30]")
    rate = float(rate_bound)
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise CommandError(f"times[{k + 1}]={float(t[k + 1])!r} s must be later than times[{k}]={float(t[k])!r} s")
    step = np.abs(np.diff(phi, axis=0))
    over = step > rate * dt[:, None] * (1.0 + 1e-12)
    if np.any(over):
        k, b = np.argwhere(over)[0]
        raise CommandError(f"boat {guard.lattice.ids[b]} moves {float(step[k, b])!r} rad between samples {k} and {k + 1} "
                           f"({float(dt[k])!r} s): more than rate_bound={rate!r} rad/s allows")
    index = {b: i for i, b in enumerate(guard.lattice.ids)}
    pairs = [(k, index[a], index[b], a, b) for k, a, b in guard.pairs]
    checker = guard.checker
    reasons = []
    # the clock offset of phase-locked motors: boat b runs its series up to ``delta`` off boat a's clock
    widen = rate * clock_offset(guard)
    # the jump from the present state to the first sample, under the declared motor model (the general
    # waveform's regions: the paper guard's, with the band of general phases under phase-locked motors)
    start = _present_boundary(guard)
    ok, _ = _jump(guard, start, phi[0])
    if not ok:
        reasons.append(f"the jump from the present state to the first sample is not proven under "
                       f"{guard.transition} motors")
    # the samples themselves: points (a witness there is real)
    kinds = [k for _ in range(t.size) for k, *_ in pairs]
    pts = np.array([[[phi[s, a], phi[s, b]]] for s in range(t.size) for _, a, b, _, _ in pairs]).reshape(-1, 1, 2)
    res = checker.check(kinds, pts, stop_at_witness=False) if kinds else None
    unsafe = False
    least = math.inf
    boxes = len(kinds)
    if res is not None:
        least = float(np.min(res.lower_bound))
        for i in np.nonzero(res.status != SAFE)[0]:
            s, p = divmod(int(i), len(pairs))
            k, _, _, a, b = pairs[p]
            unsafe = unsafe or res.status[i] == UNSAFE
            reasons.append(f"{k} pair ({a}, {b}) at sample {s} (t = {float(t[s])!r} s): {res.status[i]} "
                           f"(clearance {res.least_found[i]:.6g} m)")
    # between samples: per pair, the box of each time piece, halved where not proven
    leaves: dict = {p: [] for p in range(len(pairs)) if not guard._settled[p]}
    work = [(k, 0.0, float(dt[k]), 0, p) for k in range(dt.size) for p in leaves]
    while work and not unsafe:
        regs = []
        for (k, s0, s1, dep, p) in work:
            _, a, b, _, _ = pairs[p]
            regs.append(trajectory_box(phi[k, a], phi[k + 1, a], phi[k, b], phi[k + 1, b], rate, float(dt[k]),
                                       s0, s1, widen))
        res = checker.check([pairs[p][0] for *_, p in work], np.array(regs))
        boxes += len(work)
        least = min(least, float(np.min(res.lower_bound)))
        nxt = []
        for i, (k, s0, s1, dep, p) in enumerate(work):
            if res.status[i] == SAFE:
                leaves[p].append([k, s0, s1, float(res.lower_bound[i])])
                continue
            if dep >= depth:
                kind, _, _, a, b = pairs[p]
                reasons.append(f"{kind} pair ({a}, {b}) between samples {k} and {k + 1} "
                               f"(t in [{float(t[k] + s0)!r}, {float(t[k] + s1)!r}] s): not proven at the rate bound")
                continue
            sm = 0.5 * (s0 + s1)
            nxt += [(k, s0, sm, dep + 1, p), (k, sm, s1, dep + 1, p)]
        work = nxt
    status = SAFE if not reasons else (UNSAFE if unsafe else "undecided")
    if guard.audit_log is not None:
        rec = {"type": "trajectory", "time_unix_s": time.time(), "after_cycle": guard.cycle, "status": status,
               "reasons": list(reasons), "times": t.tolist(), "angles": phi.tolist(), "rate_bound_rad_per_s": rate,
               "clock_offset_s": clock_offset(guard), "transition": guard.transition, "start": start.tolist(),
               "depth": int(depth)}
        if guard.proofs and status == SAFE:
            rec["proof"] = {"format": TRAJECTORY_PROOF_FORMAT, "pairs": [
                {"pair": p, "leaves": rows} for p, rows in leaves.items()]}
        try:
            guard.audit_log.write(jsonable(rec))
        except AuditError as exc:
            if status == SAFE:  # no trajectory may be sent without its record: fail closed
                status = "undecided"
                reasons.append(f"the trajectory's record could not be written ({exc}): not passed")
    return TrajectoryResult(status=status, reasons=tuple(reasons),
                            lower_bound=least if status == SAFE else -math.inf, boxes=boxes)


def clock_offset(guard) -> float:
    """s: the clock offset a trajectory is checked under (the design's ``clock_offset_s`` for phase-locked motors)."""
    if guard.transition != "phase-locked":
        return 0.0
    return float(guard.design.clock_offset_s or 0.0)


def trajectory_box(pa0, pa1, pb0, pb1, rate, dt, s0, s1, widen) -> list:
    """Vertices of the box that holds a pair over ``[s0, s1]`` of a sample interval of ``dt`` s (rad).

    Each motor lies in ``[max(p0 - rate s, p1 - rate (dt - s)), min(p0 + rate s, p1 + rate (dt - s))]`` at
    ``s``; over ``[s0, s1]`` in the union of those, and boat b, whose clock may run up to ``delta`` off boat
    a's, ``widen = rate delta`` farther on each side.
    """
    lo, hi = _ranges(np.array([pa0, pb0]), np.array([pa1, pb1]), rate, dt, s0, s1)
    lo[1] -= widen
    hi[1] += widen
    return [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]


def _present_boundary(guard) -> np.ndarray:
    if guard._general is not None:
        return guard._general.boundary(guard._general.state)
    return np.asarray(guard.previous_boundary, dtype=float)


def _jump(guard, start, end):
    """Every pair's jump from ``start`` to ``end`` (boundary angles) proven as the general waveform proves it."""
    from . import _general_kernels, _guard_kernels
    from .general import clock_args

    p = len(guard.pairs)
    skew, x, amp, phase = clock_args(guard.design, guard.transition, len(start))
    lb = np.empty(p)
    ok = _general_kernels.jumps(guard._kargs, guard._codes, guard._ia, guard._ib, guard._settled,
                                np.ascontiguousarray(start, dtype=float), np.ascontiguousarray(end, dtype=float),
                                _guard_kernels.MODEL_CODES[guard.transition], skew, x, amp, phase, guard.margin,
                                int(guard.max_evaluations), np.zeros(2 * p, dtype=np.int64), np.zeros((2 * p, 8)),
                                np.zeros((2 * p, 8)), np.zeros(2 * p, dtype=np.int64), np.zeros(2 * p, dtype=np.int64),
                                np.zeros((2 * p, 7)), lb)
    return bool(ok), lb
