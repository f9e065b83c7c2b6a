"""What the guard releases when a command fails: the reasons, the safe stop, scaled and staged repairs (internal).

:class:`Remedies` holds the methods of :class:`~.guard.Guard` that act on a
failed assessment; they use the guard's state (``_prev``, ``_assess``,
``pairs``, ...) and are documented with the guard.
"""

from __future__ import annotations

import numpy as np

from ..model.command import CycleCommand
from ._parse import boundary_combinations
from .cells import _Assessment
from .decision import _MAX_REASONS, _SAFE, _UNSAFE
from .staging import plan_stages

__all__: list[str] = []


class Remedies:
    """The guard's failure handling (mixed into :class:`~.guard.Guard`)."""

    def _failures(self, a: _Assessment) -> tuple[list[str], set[int]]:
        """Reasons for every failing region (the first few by name) and the boats involved."""
        reasons = []
        boats: set[int] = set()
        bad = 0
        for label, res in (("cycle motion", a.cyc), (f"cycle change ({self.transition} motors)", a.tr)):
            status, value, wit = res[:, 0], res[:, 1], res[:, 2:4]
            for j in np.nonzero(status != _SAFE)[0]:
                p = int(j)
                kind, ida, idb = self.pairs[p]
                boats.update(self._pair_boats[p])
                bad += 1
                if len(reasons) >= _MAX_REASONS:
                    continue
                if status[j] == _UNSAFE:
                    reasons.append(
                        f"{kind} pair ({ida}, {idb}): {label} reaches clearance {value[j] * 1e3:.3f} mm "
                        f"<= margin {self.margin * 1e3:.3f} mm at phi = ({wit[j, 0]:.4f}, {wit[j, 1]:.4f}) rad"
                    )
                else:
                    reasons.append(
                        f"{kind} pair ({ida}, {idb}): {label} not proven above margin {self.margin * 1e3:.3f} mm "
                        f"within {self.max_evaluations} evaluations (lower bound {value[j] * 1e3:.3f} mm); "
                        "failing closed"
                    )
        if bad > len(reasons):
            reasons.append(f"... and {bad - len(reasons)} more failing pair regions")
        return reasons, boats

    def _repair(self, cmd, boats: set[int]):
        """Scale the offending boats' amplitudes down; ``(triple, assessment, changes)`` or None."""
        period, phi0, amp = cmd
        mask = np.zeros(self._n, dtype=bool)
        mask[list(boats)] = True
        for _ in range(self.repair_rounds):
            trial = np.where(mask, 0.0, amp)
            a0 = self._assess(phi0, trial)
            if a0.safe:
                break
            _, more = self._failures(a0)
            if not more - set(np.nonzero(mask)[0].tolist()):
                return None
            mask[list(more)] = True
        else:
            return None
        lo, best_amp, best_a = 0.0, trial, a0
        hi = 1.0
        for _ in range(self.repair_steps):
            mid = 0.5 * (lo + hi)
            trial = np.where(mask, amp * mid, amp)
            a = self._assess(phi0, trial)
            if a.safe:
                lo, best_amp, best_a = mid, trial, a
            else:
                hi = mid
        changes = [f"amplitudes of boats {[self._ids[k] for k in np.nonzero(mask)[0]]} scaled by {lo:.6f} "
                   f"(largest safe common factor found by {self.repair_steps} bisection steps)"]
        for k in np.nonzero(mask)[0]:
            if amp[k] != best_amp[k]:
                changes.append(f"boat {self._ids[k]}: amplitude {amp[k]:.6f} -> {best_amp[k]:.6f} rad")
        return (period, phi0, best_amp), best_a, changes

    def _repair_recoverable(self, cmd, boats: set[int]):
        """A repair that is safe *and* has a stop plan: ``(triple, assessment, changes, plan)`` or None.

        The scaled repair first; when what it finds has no stop plan, the
        common factor of every boat's amplitude is bisected again with the
        plan's existence as part of the test (``repair_steps`` halvings).
        """
        fixed = self._repair(cmd, boats) if boats else None
        if fixed is not None:
            plan = self._plan_from(fixed[0])
            if plan is not None:
                return (*fixed, plan)
        period, phi0, amp = cmd

        def ok(s):
            trial = amp * s
            a = self._assess(phi0, trial)
            if not a.safe:
                return None
            plan = self._plan_from((period, phi0, trial))
            return None if plan is None else (trial, a, plan)

        # Safety with a plan need not be monotone in the factor: scan down from 1 in sixteenths, then bisect
        # between the first factor that works and the one above it (which did not).
        best, lo, hi = None, 0.0, 1.0
        for j in range(1, 17):
            s = 1.0 - j / 16.0
            best = ok(s)
            if best is not None:
                lo, hi = s, s + 1.0 / 16.0
                break
        if best is None:
            return None
        for _ in range(max(0, self.repair_steps - 4)):
            mid = 0.5 * (lo + hi)
            got = ok(mid)
            if got is not None:
                lo, best = mid, got
            else:
                hi = mid
        trial, a, plan = best
        changes = [f"amplitudes of every boat scaled by {lo:.6f} (largest common factor with a proven stop plan "
                   f"found by {self.repair_steps} bisection steps)"]
        changes += [f"boat {self._ids[k]}: amplitude {amp[k]:.6f} -> {trial[k]:.6f} rad"
                    for k in range(self._n) if amp[k] != trial[k]]
        return (period, phi0, trial), a, changes, plan

    def _stage_plan(self, cmd):
        """Proven intermediate commands from the present state to ``cmd`` (see :func:`.staging.plan_stages`)."""
        return plan_stages(self._assess, self._boundary, self._prev, self._prev_boundary, cmd, self._stage_order,
                           self.max_stages)

    def _describe_stage(self, out, target) -> list[str]:
        changes = []
        for k in range(self._n):
            p, a = out[1][k], out[2][k]
            if p != target[1][k] or a != target[2][k]:
                changes.append(f"boat {self._ids[k]}: phi0 {target[1][k]:.6f} -> {p:.6f} rad, "
                               f"amplitude {target[2][k]:.6f} -> {a:.6f} rad (intermediate)")
        return changes

    def _uncertain_boundaries(self, uncertain) -> list:
        """Boundary-angle vectors (lattice order) to check from besides the current one; see ``uncertain``."""
        if isinstance(uncertain, (dict, CycleCommand)) or not isinstance(uncertain, (list, tuple)):
            raise TypeError(f"uncertain={uncertain!r} must be a list of commands (CycleCommand or dict)")
        states = [self._prev_boundary]
        for u in uncertain:
            c = self._parse(u)
            b = self._boundary(c[1], c[2])
            if not any(np.array_equal(b, x) for x in states):
                states.append(b)
        return boundary_combinations(self.lattice.cells, self._prev_boundary, states)

    def _uncertain_failures(self, phi0, amp) -> list[str]:
        """Reasons why ``(phi0, amp)`` is not proven from one of the uncertain states ([] when it is)."""
        saved = self._prev_boundary
        try:
            for vec in self._uncertain:
                self._prev_boundary = vec
                a = self._assess(phi0, amp)
                if not a.safe:
                    r, _ = self._failures(a)
                    return ["the boats' state is uncertain (resumed from a log: each boat may be in either of the "
                            "last two released states); from one combination: " + r[0]]
        finally:
            self._prev_boundary = saved
        return []
