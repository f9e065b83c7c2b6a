"""Stop plans: a short sequence of proven commands from a state to every boat at amplitude 0.

Recoverability is part of safety (docs/conventions.md §6): the guard passes
or repairs a command only if, from the state it leads to, a *stop plan*
exists — at most ``K`` cycle commands, each proven by the guard's own check
(cycle motion and cycle-boundary jump, every pair, under the declared motor
model) from the state the one before leaves, the last with every amplitude
0.  Every stop the guard releases (rejection, watchdog, signal, shutdown,
start-up) is the next command of the plan stored with the state; a stop plan
is never "repeat the last command" and never an unchecked stop.

:func:`plan_stop` searches, in this order, and returns the first plan found
(fewest commands first within each family):

1. *Uniform ramps* of ``k = 1 .. K`` commands (``first`` of them tried first): on the state's own
   centrelines, amplitudes ``A (1 - j/k)`` for ``j = 1 .. k``.  Under
   ``independent`` motors a one-step stop jumps over the whole rectangle
   between the boundary angles and the centrelines; ramps cut it into
   ``k`` smaller rectangles along its diagonal.
2. *Greedy per boat* (at most ``K`` commands): at each command, every boat
   in turn (largest amplitude first) takes the lowest of ``0``, a quarter,
   half and three quarters of its present amplitude that keeps the command
   proven; a command that lowers nobody ends the search.

A state whose amplitudes are all 0 has the one-command plan *hold*: the same
centrelines, amplitude 0 (its jump has length zero).  The first command of a
plan may have to hold from several starting states (after a resume from a
log, each boat in either of the last two released states): it is checked
from every one of them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plan_stop", "DEFAULT_STOP_STEPS"]

#: K, the most commands in a stop plan (``Guard(stop_steps=...)``, ``guard serve --stop-steps``)
DEFAULT_STOP_STEPS = 4

_LEVELS = (0.0, 0.25, 0.5, 0.75)


def _proven(safe, phi0, amp, starts) -> bool:
    for b in starts:
        if not safe(phi0, amp, b):
            return False
    return True


def plan_stop(safe, boundary, state, starts, max_steps: int = DEFAULT_STOP_STEPS, *, first: int = 1,
              one_step: bool | None = None):
    """A proven stop plan from ``state``; a list of ``(period_s, phi0, amplitude)`` triples, or None.

    Parameters
    ----------
    safe : callable
        ``safe(phi0, amp, prev_boundary) -> bool``: the guard's full check
        (cycle and jump, every pair) of one command from boundary angles
        ``prev_boundary`` (rad).
    boundary : callable
        ``boundary(phi0, amp) -> ndarray``: a command's cycle-boundary angles, rad.
    state : (float, ndarray, ndarray)
        ``(period_s, phi0, amplitude)`` the boats execute (the plan keeps the
        period and the centrelines).
    starts : sequence of ndarray, rad
        Boundary angles the first command must be proven from (at least one).
    max_steps : int
        K, the most commands in the plan (>= 1).
    first : int
        The ramp tried first (then the others, fewest commands first).
    one_step : bool or None
        Whether the one-step stop (every amplitude 0 at once; at rest, the
        hold) is proven from ``starts``, when the caller has already checked
        it with ``safe`` (None: check it here).

    Returns
    -------
    list or None
        Commands in the order they are to be released; the last has every
        amplitude 0.  None when no plan of at most ``max_steps`` commands is
        found by the two searches above.

    Examples
    --------
    >>> import numpy as np
    >>> always = lambda phi0, amp, b: True
    >>> plan = plan_stop(always, lambda p, a: p + a * np.cos(p), (1.5, np.zeros(2), np.ones(2)), [np.ones(2)])
    >>> [p[2].tolist() for p in plan]
    [[0.0, 0.0]]
    """
    period, phi0, amp = state
    phi0 = np.asarray(phi0, dtype=float)
    amp = np.asarray(amp, dtype=float)
    starts = list(starts)
    if not starts:
        raise ValueError("starts must hold at least one boundary-angle vector")
    zero = np.zeros(amp.shape)
    moving = bool(amp.any())

    def stops_at_once() -> bool:  # the one-step stop (at rest: the hold)
        return _proven(safe, phi0, zero, starts) if one_step is None else bool(one_step)

    if (first == 1 or not moving) and stops_at_once():
        return [(period, phi0.copy(), zero)]  # the common case
    if not moving:
        return None
    # 1. uniform ramps, fewest commands first
    ramps = [first] + [k for k in range(1, max_steps + 1) if k != first] if 1 <= first <= max_steps else \
        list(range(1, max_steps + 1))
    for k in ramps:
        if k == 1:
            if first != 1 and stops_at_once():  # (with first == 1 it was tried above)
                return [(period, phi0.copy(), zero)]
            continue
        plan, cur = [], starts
        for j in range(1, k + 1):
            a = zero.copy() if j == k else amp * (1.0 - j / k)
            if not _proven(safe, phi0, a, cur):
                plan = None
                break
            plan.append((period, phi0.copy(), a))
            cur = [boundary(phi0, a)]
        if plan is not None:
            return plan
    # 2. greedy per boat, largest amplitude first
    order = sorted(range(len(amp)), key=lambda i: -amp[i])
    plan, cur_amp, cur = [], amp.copy(), starts
    for _ in range(max_steps):
        trial = cur_amp.copy()  # each lowering below is checked, and undone when not proven
        lowered = False
        for i in order:
            if trial[i] == 0.0:
                continue
            for lv in _LEVELS:
                a_i = lv * cur_amp[i]
                if a_i >= trial[i]:
                    break
                old = trial[i]
                trial[i] = a_i
                if _proven(safe, phi0, trial, cur):
                    lowered = True
                    break
                trial[i] = old
        if not lowered:
            return None
        plan.append((period, phi0.copy(), trial))
        if not np.any(trial):
            return plan
        cur_amp, cur = trial, [boundary(phi0, trial)]
    return None
