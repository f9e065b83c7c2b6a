"""The general waveform's repair (``Guard(..., waveform="general", mode="repair")``, docs/general.md).

A general command that fails (its cycle, its cycle change or its stop plan
not proven) is repaired by scaling amplitudes down, never by moving a
centreline or a phase: a smaller amplitude keeps each boat's motion inside
the band it swept about the same centreline, which is what a controller
asked for, only shorter.

1. The *offending boats* are the boats of every pair whose cycle or change
   failed (every boat when only the stop plan failed).  Their amplitudes are
   set to 0; while that still fails, the set grows by the boats of the pairs
   that fail then, at most ``repair_rounds`` times, and last to every boat.
   If even every offending amplitude at 0 fails (the centrelines themselves
   are not reachable from the present state), there is no repair: the
   command is rejected.
2. One common factor ``s`` of the offending boats' amplitudes is then
   chosen: safety need not be monotone in ``s``, so ``s`` is scanned down
   from 1 in sixteenths to the first factor that passes, and bisected
   between it and the one above for ``repair_steps - 4`` (at least 4) more
   halvings.
3. Every trial is the full check of a pass (every pair's cycle under the
   declared motor model and its clock offset, the change from the present
   state, a stop plan); with ``proofs=True`` the chosen command's leaves and
   its stop plan's are found as for a pass, or there is no repair.
"""

from __future__ import annotations

import numpy as np

__all__ = ["repair_general"]


def _failing_boats(cycles, rows, tr) -> set[int]:
    """Boat indices of the pairs whose cycle (status 1 or 2) or change (bound not above the margin) failed."""
    out: set[int] = set()
    margin = cycles.guard.margin
    for r, (_, a, b) in enumerate(cycles.curves.pairs):
        st = int(rows[r, 0])
        if st in (1, 2) or not tr[r] > margin:
            out.update((a, b))
    return out


def _trial(cycles, state):
    """``(plan or None, rows, tr)``: the full check of ``state`` from the present state (a plan means a pass)."""
    ok_c, rows = cycles.cycle(state)
    ok_t, tr = cycles.jump(cycles.boundary(cycles.state), cycles.boundary(state))
    if not (ok_c and ok_t):
        return None, rows, tr
    return cycles._stop_plan(state), rows, tr


def repair_general(cycles, cmd, rows, tr):
    """Repair a failed general command ``cmd = (period, phi0, amp, phase)``; None when no repair is found.

    Parameters
    ----------
    cycles : GeneralCycles
    cmd : tuple
        The parsed command (lattice order).
    rows, tr : ndarray
        Its cycle rows and per-pair change bounds, as :meth:`GeneralCycles.check` found them.

    Returns
    -------
    (state, plan, leaves, changes, rows, tr) or None
        The repaired command, its stop plan, its evidence (None without
        ``proofs``), the changes in words, and its cycle rows and change bounds.
    """
    g = cycles.guard
    period, phi0, amp, phase = cmd
    n = len(amp)
    mask = np.zeros(n, dtype=bool)
    mask[list(_failing_boats(cycles, rows, tr))] = True
    if not mask.any():
        mask[:] = True  # only the stop plan failed: every boat's amplitude is scaled

    def state(s):
        return (period, phi0.copy(), np.where(mask, amp * s, amp), phase.copy())

    for _ in range(g.repair_rounds + 1):
        plan, r0, t0 = _trial(cycles, state(0.0))
        if plan is not None:
            break
        more = _failing_boats(cycles, r0, t0)
        if mask.all():
            return None
        if more - set(np.nonzero(mask)[0].tolist()):
            mask[list(more)] = True
        else:
            mask[:] = True
    else:
        return None
    best = (0.0, plan, r0, t0)
    lo = hi = 0.0
    for j in range(1, 17):  # scan down from 1 in sixteenths: safety need not be monotone in the factor
        s = 1.0 - j / 16.0
        if s == 0.0:
            lo, hi = 0.0, 1.0 / 16.0
            break
        plan, r, t = _trial(cycles, state(s))
        if plan is not None:
            best, lo, hi = (s, plan, r, t), s, s + 1.0 / 16.0
            break
    for _ in range(max(4, g.repair_steps - 4)):
        mid = 0.5 * (lo + hi)
        plan, r, t = _trial(cycles, state(mid))
        if plan is not None:
            best, lo = (mid, plan, r, t), mid
        else:
            hi = mid
    s, plan, r, t = best
    fixed = state(s)
    leaves = None
    if g.proofs:
        leaves = cycles._evidence(fixed)
        if leaves is None or not cycles._plan_evidence(plan, leaves):
            return None
    ids = cycles.ids
    changes = [f"amplitudes of boats {[ids[k] for k in np.nonzero(mask)[0]]} scaled by {s:.6f} (largest common "
               f"factor found with a proven cycle, cycle change and stop plan; centrelines and phases kept)"]
    changes += [f"boat {ids[k]}: amplitude {amp[k]:.6f} -> {fixed[2][k]:.6f} rad"
                for k in np.nonzero(mask)[0] if amp[k] != fixed[2][k]]
    return fixed, plan, leaves, changes, r, t
