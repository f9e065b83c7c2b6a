"""Staged cycle changes: proven intermediate commands when one jump cannot be proven safe.

A cycle change moves every motor from its last angle to the next cycle's
start angle.  Under a motor model that does not keep the motors together
(``independent`` timing above all) one jump may visit angles where tails
touch — a column reversing its centreline is the typical case — although
the target command's own cycle is safe.  :func:`plan_stages` looks for a
short sequence of commands, each proven by the guard's own check from the
state the one before leaves, that ends with the target.  The guard releases
the first and plans again at the next cycle (docs/guard.md, "Staged cycle
changes").
"""

from __future__ import annotations

import numpy as np

__all__ = ['plan_stages']


def plan_stages(assess, boundary, previous, previous_boundary, target, order, max_stages: int):
    """Proven intermediate commands from the present state to ``target``; ``[(triple, assessment), ...]`` or None.

    Greedy, one stage per cycle: every boat, in ``order`` (front boats first),
    takes the first of its levels — the target command, half the target
    amplitude, a stop on the target centreline, a stop on its present
    centreline — that keeps the whole command proven from the state before
    the stage; a stage that moves nobody ends the search.

    Parameters
    ----------
    assess : callable
        ``assess(phi0, amp, prev_boundary) -> assessment`` with a ``safe``
        attribute: the guard's full check (cycle and jump, every pair).
    boundary : callable
        ``boundary(phi0, amp) -> ndarray``: cycle-boundary angles, rad.
    previous : (float, ndarray, ndarray)
        The released ``(period_s, phi0, amplitude)`` the boats execute.
    previous_boundary : ndarray, rad
        Their boundary angles.
    target : (float, ndarray, ndarray)
        The controller's command.
    order : sequence of int
        Boat indices in the order they are tried.
    max_stages : int
        Most commands in the plan, the target included.

    Returns
    -------
    list or None
        The plan; its last entry is ``target`` itself.  None when no plan of
        at most ``max_stages`` commands is found.
    """
    period, tphi0, tamp = target
    cur_phi0, cur_amp = previous[1].copy(), previous[2].copy()
    cur_b = np.array(previous_boundary, dtype=float)
    steps = []
    for stage in range(max_stages):
        if stage > 0:
            a = assess(tphi0, tamp, cur_b)
            if a.safe:
                steps.append((target, a))
                return steps
        if stage == max_stages - 1:
            return None
        phi0, amp = cur_phi0.copy(), cur_amp.copy()
        last = None
        for k in order:
            if phi0[k] == tphi0[k] and amp[k] == tamp[k]:
                continue
            for lp, la in ((tphi0[k], tamp[k]), (tphi0[k], 0.5 * tamp[k]), (tphi0[k], 0.0), (cur_phi0[k], 0.0)):
                if lp == cur_phi0[k] and la == cur_amp[k]:
                    break  # the boat's present command: nothing left to try
                p0, a0 = phi0[k], amp[k]
                phi0[k], amp[k] = lp, la
                a = assess(phi0, amp, cur_b)
                if a.safe:
                    last = a
                    break
                phi0[k], amp[k] = p0, a0
        if last is None:
            return None
        if np.array_equal(phi0, tphi0) and np.array_equal(amp, tamp):
            steps.append((target, last))
            return steps
        steps.append(((period, phi0, amp), last))
        cur_phi0, cur_amp = phi0, amp
        cur_b = boundary(phi0, amp)
    return None
