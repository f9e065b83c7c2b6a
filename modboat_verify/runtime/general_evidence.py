"""Leaf evidence of the general waveform's decisions and sampled trajectories, for ``Guard(..., proofs=True)``.

A general cycle's proof is a cover of its parameter rectangle: every boat
follows ``phi_i(theta) = phi0_i + A_i cos(theta + phase_i)``, ``theta = w t``
over one turn, and under the ``phase-locked`` motor model boat ``b``'s clock
may run up to ``delta`` off boat ``a``'s, so the pair visits
``(phi_a(theta), phi_b(theta + d))`` for every ``|d| <= e = w delta``
(docs/general.md).  :func:`cover_curve` covers ``[0, 2 pi] x [-e, e]`` with
boxes of ``(theta, d)`` closed by kernel samples, breadth first (the kernel
alone, no clearance-field cells: every leaf has a point and a value an
independent checker can recompute):

- at the box's centre ``(theta_m, d_m)`` the kernel's clearance ``value`` is
  evaluated at the curve's point ``(phi_a(theta_m), phi_b(theta_m + d_m))``;
- over a box of half-widths ``(h, h_d)`` boat ``a``'s argument moves at most
  ``h`` and boat ``b``'s at most ``h + h_d``, so each angle stays within
  ``A min(s, |sin x_m| s + s^2 / 2)`` of its centre value (``s`` the
  argument's half-width);
- the box's ``bound`` is ``value - eps - allowance - r_max (dev_a + dev_b) -
  rounding``; a box closes when its bound exceeds the margin, and is split
  otherwise (along ``d`` when ``h_d > h``).

Leaf rows (``"modboat-verify.general-proof/2"``):
``[theta_0, theta_1, d_0, d_1, value_m, bound_m]`` (rad, rad, rad, rad, m, m);
without a clock offset ``d_0 = d_1 = 0``.  A decision's ``"proof"`` holds
``format``, ``offset_rad`` (``e`` of the command's period), ``kernel_error_m``
and ``pairs``: ``{"pair": index into the guard's pairs, "leaves": rows}`` for
every pair its disc bound does not settle.  ``"stop_plan_proof"`` holds one
such entry per command of the stop plan.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernel.clearance import kernel_error_bound, signed_clearance
from ..kernel.evidence import DEFAULT_ALLOWANCE

__all__ = ["GENERAL_PROOF_FORMAT", "cover_curve", "cycle_proof", "plan_proof", "offset_rad"]

#: the format of a general decision's ``"proof"`` entry (the independent checker names it too)
GENERAL_PROOF_FORMAT = "modboat-verify.general-proof/2"

_TWO_PI = 2.0 * math.pi
_SEEDS = 32
_MIN_H = 1e-9  # rad: a box of half-width below this that still does not close is not provable here
_ROUND_ABS = 1e-12  # rad per unit of amplitude: rounding of the curve's points (as the checker allows)
_EDGES = np.linspace(0.0, _TWO_PI, _SEEDS + 1)  # the seeds' ends in w t (the last exactly 2 pi as a float)


def offset_rad(clock_offset_s: float, period_s: float) -> float:
    """``e = w delta`` (rad of ``w t``, at most ``2 pi``) of a clock offset at a command's period."""
    return min(_TWO_PI / float(period_s) * float(clock_offset_s), _TWO_PI)


def _deviation(amp, x, s):
    return amp * np.minimum(s, np.abs(np.sin(x)) * s + 0.5 * s * s)


def cover_curve(design, offset, wa, wb, e: float, margin: float, *, allowance: float = DEFAULT_ALLOWANCE,
                max_evaluations: int = 200_000) -> tuple[bool, np.ndarray]:
    """Cover one pair's general cycle, clock offsets ``|d| <= e`` included, with closed ``(theta, d)`` boxes.

    Parameters
    ----------
    design : TailDesign
    offset : (float, float), m
        The second boat's centre offset from the first.
    wa, wb : (float, float, float), rad
        ``(phi0, amplitude, phase)`` of each boat.
    e : float, rad
        Largest clock offset of boat ``b`` against boat ``a``, in ``w t`` (0: in step).
    margin : float, m
    allowance : float, m
        Extra slack per leaf left for an independent checker.
    max_evaluations : int
        Kernel evaluations before giving up.

    Returns
    -------
    (bool, ndarray (k, 6))
        Whether the cover closed (no contact, within the budget), and its
        leaves ``[theta_0, theta_1, d_0, d_1, value_m, bound_m]``.
    """
    err = kernel_error_bound(design)
    r_max = float(design.r_max)
    rnd = r_max * (wa[1] + wb[1] + 2.0) * _ROUND_ABS
    if wa[1] == 0.0 and wb[1] == 0.0 and e == 0.0:
        rows = np.array([[0.0, _TWO_PI, 0.0, 0.0]])
    else:
        rows = np.c_[_EDGES[:-1], _EDGES[1:], np.full(_SEEDS, -e), np.full(_SEEDS, e)]
    kept = []
    used = 0
    while len(rows):
        if used + len(rows) > max_evaluations:
            return False, np.zeros((0, 6))
        tm = 0.5 * (rows[:, 0] + rows[:, 1])
        sm = 0.5 * (rows[:, 2] + rows[:, 3])
        h = np.maximum(rows[:, 1] - tm, tm - rows[:, 0])
        hd = np.maximum(rows[:, 3] - sm, sm - rows[:, 2])
        xa, xb = tm + wa[2], tm + sm + wb[2]
        pa = wa[0] + wa[1] * np.cos(xa)
        pb = wb[0] + wb[1] * np.cos(xb)
        val = np.asarray(signed_clearance(design, offset, pa, pb), dtype=float).reshape(-1)
        used += len(rows)
        if np.any(val <= margin):  # a point of the curve at an admissible offset in contact: no proof
            return False, np.zeros((0, 6))
        bound = val - err - allowance - r_max * (_deviation(wa[1], xa, h) + _deviation(wb[1], xb, h + hd)) - rnd
        ok = bound > margin
        if ok.any():
            kept.append(np.c_[rows[ok], val[ok], bound[ok]])
        rest, h, hd = rows[~ok], h[~ok], hd[~ok]
        if not len(rest):
            break
        if np.any(np.maximum(h, hd) < _MIN_H) or (wa[1] == 0.0 and wb[1] == 0.0 and e == 0.0):
            return False, np.zeros((0, 6))
        by_d = hd > h
        t0, t1, d0, d1 = rest.T
        tmid, dmid = 0.5 * (t0 + t1), 0.5 * (d0 + d1)
        rows = np.vstack([
            np.c_[t0, tmid, d0, d1][~by_d], np.c_[tmid, t1, d0, d1][~by_d],
            np.c_[t0, t1, d0, dmid][by_d], np.c_[t0, t1, dmid, d1][by_d]])
    leaves = np.vstack(kept) if kept else np.zeros((0, 6))
    return True, leaves[np.lexsort((leaves[:, 2], leaves[:, 0]))]


def cycle_proof(cycles, state) -> tuple[bool, dict]:
    """The ``"proof"`` entry of a general command ``state = (period_s, phi0, amp, phase)``.

    ``cycles`` is the guard's :class:`~.general.GeneralCycles` (its guard's
    design, pairs, margin, motor model and settled pairs are used; the clock
    offset is the design's ``clock_offset_s`` under ``phase-locked`` motors).  Returns whether
    every pair's cover closed, and the entry.
    """
    g = cycles.guard
    period, phi0, amp, phase = state
    delta = float(g.design.clock_offset_s or 0.0) if g.transition == "phase-locked" else 0.0
    e = offset_rad(delta, period)
    out, ok = [], True
    for r in range(len(g.pairs)):  # the guard's pairs, in its order (the open record's ``proofs.pairs``)
        if g._settled[r]:
            continue
        a, b = int(g._ia[r]), int(g._ib[r])
        dx, dy = g.checker.offsets[g._codes[r]]
        closed, rows = cover_curve(g.design, (float(dx), float(dy)),
                                   (float(phi0[a]), float(amp[a]), float(phase[a])),
                                   (float(phi0[b]), float(amp[b]), float(phase[b])), e, g.margin)
        ok = ok and closed
        out.append({"pair": r, "leaves": rows.tolist()})
    return ok, {"format": GENERAL_PROOF_FORMAT, "offset_rad": e, "kernel_error_m": kernel_error_bound(g.design),
                "pairs": out}


def _key(s):
    return (float(s[0]), s[1].tobytes(), s[2].tobytes(), s[3].tobytes())


def plan_proof(cycles, plan) -> tuple[bool, list]:
    """One :func:`cycle_proof` entry per command of a stop plan (memoised per plan; a repeated command repeats it)."""
    memo = cycles.__dict__.setdefault("_plan_proofs", {})
    key = tuple(_key(s) for s in plan)
    hit = memo.get(key)
    if hit is None:
        entries, ok = [], True
        for step in plan:
            closed, entry = cycle_proof(cycles, step)
            ok = ok and closed
            entries.append(entry)
        hit = (ok, entries)
        if len(memo) > 256:
            memo.clear()
        memo[key] = hit
    return hit
