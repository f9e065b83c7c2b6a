"""The guard's general waveform: commands of any centreline, amplitude and phase offset (docs/general.md).

``Guard(..., waveform="general")`` hands every command to a
:class:`GeneralCycles`, which decides it as follows; the paper's restricted
commands (``waveform="paper"``, the default) are untouched.

``pass``
    For every pair within reach (:meth:`~modboat_verify.model.lattice.Lattice.pairs_within`,
    as for the paper's commands):

    1. the cycle: the closed curve ``(phi_a(t), phi_b(t))`` of the two
       waveforms is proven to keep the clearance above the margin at every
       instant (:class:`~modboat_verify.kernel.curve.CurveChecker`), with the
       declared clock offset between boats when the motors are ``phase-locked``;
    2. the cycle change: the jump from the previous cycle's boundary angles
       (``phi0 + A cos(phase)`` of each boat) to this cycle's is proven under
       the declared motor model, by the paper guard's own regions (the
       segment, rectangle, equal-speed triangles or their legs swept by the
       band box, :mod:`._general_kernels`).  For
       ``phase-locked`` motors the band about the equal-speed path is widened
       for general phases: a boat whose clock runs up to ``delta`` late is
       still on the cycle it leaves, and one whose clock runs early is
       already on the cycle it enters, ``w t`` up to ``x = w delta`` from the
       boundary; a general waveform is not at a turning point there, so the
       boat stands up to ``A_max min(w_max delta, 2)`` from its boundary angle
       ``phi0 + A cos(phase)`` (:func:`clock_args`, the design-wide bound of
       :func:`._general_kernels.clock_term`), where the paper's commands, at
       ``cos(w t) = 1``, have only ``A (1 - cos(w delta))``; the start skew's
       ``slew_rate start_skew_s`` is added along the longer move;
    3. recoverability: a stop plan exists from the new state: a ramp of at
       most ``stop_steps`` commands with the same centrelines and phases and
       amplitudes ``A (K - k) / K``, the last at amplitude 0, each cycle and
       each jump proven as in 1 and 2.

``rejected``
    Malformed input (:class:`~modboat_verify.model.general.GeneralCommand`
    names the field and the value), a pair that is not proven, or no stop
    plan.  The next command of the stop plan proven from the present state
    is released instead.

``repaired`` (``mode="repair"``)
    A command that fails for a pair or its stop plan (never malformed input)
    with the offending boats' amplitudes scaled down by one common factor,
    centrelines and phases kept, every trial a full check as above
    (:mod:`.general_repair`); no repair found: ``rejected``.

Every decision is written to the guard's audit log before it is returned;
when the record cannot be written the next stop is released instead
(``logged=False``).  With ``proofs=True`` a pass also carries the leaves of
its cycle and of every command of its stop plan, boxes of ``(w t, clock
offset)`` under ``phase-locked`` motors (:mod:`.general_evidence`), which
``audit --check`` re-proves; a pass without them is rejected.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Mapping

import numpy as np

from ..errors import CommandError
from ..kernel.curve import CurveChecker
from ..model.command import CycleCommand
from ..model.general import GeneralCommand
from . import _general_kernels, _guard_kernels, general_evidence, general_repair
from .general_evidence import GENERAL_PROOF_FORMAT  # the format of a decision's "proof" entry
from .audit import AuditError, jsonable
from .decision import Decision

__all__ = ["GeneralCycles", "GeneralDecision", "WAVEFORMS", "GENERAL_PROOF_FORMAT"]


#: the waveforms a guard decides: the paper's restricted commands, or general ones
WAVEFORMS = ("paper", "general")

_STATUS = {0: "safe", 1: "unsafe", 2: "undecided"}


class GeneralDecision(Decision):
    """A :class:`~modboat_verify.runtime.decision.Decision` whose commands carry each boat's phase."""

    __slots__ = ()

    @staticmethod
    def _as_dict(ids, state) -> dict:
        period, phi0, amp, phase = state
        return {"period_s": period, "boats": [
            {"id": i, "phi0": p, "amplitude": a, "phase": f}
            for i, p, a, f in zip(ids, phi0.tolist(), amp.tolist(), phase.tolist())]}

    @property
    def released_command(self) -> GeneralCommand | None:
        """:attr:`released` as a :class:`~modboat_verify.model.general.GeneralCommand` (None if nothing)."""
        if self._rel is None:
            return None
        period, phi0, amp, phase = self._rel
        return GeneralCommand.from_arrays(self._ids, phi0.tolist(), amp.tolist(), phase.tolist(), period)


def general_band(design, transition: str) -> tuple[float, float] | None:
    """``(long, short)`` half-widths (rad) of the phase-locked band for any general phases of the design's
    amplitudes and periods (``A_max w_max delta`` for the clock); None otherwise."""
    if transition != "phase-locked":
        return None
    w_max = 2.0 * math.pi / design.period_min_s
    d = design.amplitude_max * min(2.0, w_max * float(design.clock_offset_s))
    return design.slew_rate * float(design.start_skew_s) + d, d


def clock_args(design, transition: str, n: int):
    """``(skew, x, amp, phase)`` for :func:`._general_kernels.jumps`: the band of :func:`general_band` for all
    ``n`` boats.

    Every boat gets the design-wide clock term, ``clock_term(A_max, pi/2, w_max delta) = A_max min(w_max delta,
    2)``: it bounds a late boat still on the cycle it leaves and an early boat already on the cycle it enters,
    whatever their amplitudes, phases and periods.  (A term from each boat's own cycles is tighter, but must
    cover both the cycle left and the cycle entered, and the independent checker rebuilds the design-wide band.)
    """
    if transition != "phase-locked":
        return 0.0, 0.0, np.zeros(n), np.zeros(n)
    skew = float(design.slew_rate) * float(design.start_skew_s or 0.0)
    x = 2.0 * math.pi / float(design.period_min_s) * float(design.clock_offset_s or 0.0)
    return skew, x, np.full(n, float(design.amplitude_max)), np.full(n, 0.5 * math.pi)


class GeneralCycles:
    """The general-waveform decisions of one :class:`~modboat_verify.runtime.guard.Guard` (see the module docstring).

    Parameters
    ----------
    guard : Guard
        Its lattice, design, margin, motor model, checker, pairs, budget and audit log are used.
    initial : GeneralCommand, CycleCommand, dict or None
        The command the boats are executing when the guard starts (None: at rest).
    """

    def __init__(self, guard, initial=None):
        self.guard = guard
        self.design = guard.design
        self.ids = guard.lattice.ids
        self.n = len(self.ids)
        index = {b: i for i, b in enumerate(self.ids)}
        self.pairs = guard.pairs
        clock = float(self.design.clock_offset_s or 0.0) if guard.transition == "phase-locked" else 0.0
        self.curves = CurveChecker(guard.checker, [(k, index[a], index[b]) for k, a, b in self.pairs],
                                   clock_offset_s=clock)
        p = len(self.pairs)
        self._kbuf = np.zeros(2 * p, dtype=np.int64)
        self._rxbuf = np.zeros((2 * p, 8))
        self._rybuf = np.zeros((2 * p, 8))
        self._nvbuf = np.zeros(2 * p, dtype=np.int64)
        self._rowmap = np.zeros(2 * p, dtype=np.int64)
        self._rbuf = np.zeros((2 * p, 7))
        zeros = np.zeros(self.n)
        self.state = (float(self.design.period_s), zeros, zeros.copy(), zeros.copy())
        if initial is not None:
            self.state = self.parse(initial)
        plan = self._stop_plan(self.state)
        if plan is None:
            raise ValueError("no stop plan is proven from the initial state of the general waveform")
        self._advance(self.state, plan, stop_step=False)

    # ------------------------------------------------------------------ parsing
    def parse(self, command) -> tuple:
        """``(period_s, phi0, amp, phase)`` in lattice order; CommandError for anything malformed."""
        if isinstance(command, CycleCommand):
            command = GeneralCommand.from_cycle_command(command)
        if isinstance(command, GeneralCommand):
            from ..model.general import check_general_command
            cmd = check_general_command(command, design=self.design, lattice=self.guard.lattice)
        elif isinstance(command, Mapping):
            cmd = GeneralCommand.from_dict(command, design=self.design, lattice=self.guard.lattice)
        elif isinstance(command, (str, bytes, bytearray)):
            cmd = GeneralCommand.from_json(command, design=self.design, lattice=self.guard.lattice)
        else:
            raise CommandError(f"command of type {type(command).__name__} must be a general command object")
        cmd = cmd.ordered(self.ids)
        return (cmd.period_s, cmd.phi0, cmd.amplitudes, cmd.phases)

    @staticmethod
    def boundary(state) -> np.ndarray:
        _, phi0, amp, phase = state
        return phi0 + amp * np.cos(phase)

    # ------------------------------------------------------------------ the checks
    def cycle(self, state, max_evaluations=None):
        """Per-pair rows of the cycle check (:meth:`CurveChecker.check`), stopping at the first contact."""
        period, phi0, amp, phase = state
        return self.curves.check(phi0, amp, phase, period, stop_at_witness=True,
                                 max_evaluations=max_evaluations or self.guard.max_evaluations)

    def jump(self, start: np.ndarray, end: np.ndarray, max_evaluations=None):
        """Whether every pair's jump from boundary angles ``start`` to ``end`` is proven; least bound per pair.

        Under ``phase-locked`` motors every boat gets the design-wide clock
        term (:func:`clock_args`), the band the independent checker rebuilds.
        """
        g = self.guard
        lb = np.empty(len(self.pairs))
        skew, x, amp, phase = clock_args(self.design, g.transition, len(self.boundary(self.state)))
        ok = _general_kernels.jumps(g._kargs, g._codes, g._ia, g._ib, g._settled,
                                    np.ascontiguousarray(start, dtype=float), np.ascontiguousarray(end, dtype=float),
                                    _guard_kernels.MODEL_CODES[g.transition], skew, x,
                                    np.ascontiguousarray(amp, dtype=float), np.ascontiguousarray(phase, dtype=float),
                                    g.margin,
                                    int(max_evaluations or g.max_evaluations), self._kbuf, self._rxbuf, self._rybuf,
                                    self._nvbuf, self._rowmap, self._rbuf, lb)
        return bool(ok), lb

    def _stop_plan(self, state):
        """The shortest proven amplitude ramp to a stop from ``state`` (at most ``stop_steps`` commands), or None."""
        period, phi0, amp, phase = state
        for k in range(1, self.guard.stop_steps + 1):
            plan, prev = [], self.boundary(state)
            for j in range(1, k + 1):
                step = (period, phi0.copy(), amp * ((k - j) / k), phase.copy())
                nxt = self.boundary(step)
                if not self.cycle(step)[0] or not self.jump(prev, nxt)[0]:
                    break
                plan.append(step)
                prev = nxt
            else:
                return plan
        return None

    # ------------------------------------------------------------------ decisions
    def check(self, command, *, received=None) -> GeneralDecision:
        """Decide one general command (see the module docstring); never raises for bad input."""
        t0 = time.perf_counter()
        g = self.guard
        g._received = received if isinstance(received, str) else None  # recorded as input_received
        record_input = command.to_dict() if isinstance(command, (GeneralCommand, CycleCommand)) else command
        nanp = np.full(len(self.pairs), math.nan)
        try:
            try:
                cmd = self.parse(command)
            except CommandError as exc:
                if not isinstance(record_input, (dict, list, str, int, float, type(None))):
                    record_input = f"<input not recorded: {type(record_input).__name__}>"
                return self._reject([f"malformed command: {exc}"], record_input, nanp, nanp, t0)
            ok_c, rows = self.cycle(cmd)
            ok_t, tr = self.jump(self.boundary(self.state), self.boundary(cmd))
            cyc = rows[:, 1].copy()
            reasons = self._failures(rows, tr, ok_t)
            leaves = None
            if not reasons and g.proofs:
                # the evidence: a kernel-only proof (no field cells) whose leaves the independent checker re-checks
                leaves = self._evidence(cmd)
                if leaves is None:
                    reasons = ["the cycle is proven with the clearance field, but no kernel-only proof with leaves "
                               "for the audit log was found within the budget"]
            if not reasons:
                plan = self._stop_plan(cmd)
                if plan is None:
                    reasons = [f"no stop plan: no amplitude ramp of at most {g.stop_steps} proven commands ends "
                               f"at amplitude 0 from the state this command leads to (under {g.transition} motors)"]
                elif leaves is not None and not self._plan_evidence(plan, leaves):
                    reasons = ["the stop plan is proven with the clearance field, but no kernel-only proof with "
                               "leaves for the audit log was found within the budget"]
                else:
                    return self._finish("pass", [], cmd, cmd, cyc, tr, cyc, tr, record_input, t0, plan,
                                        leaves=leaves)
            if g.observe:
                return self._finish("rejected", reasons, self._next_stop()[0], cmd, nanp, nanp, cyc, tr,
                                    record_input, t0, None)
            if g.mode == "repair":  # amplitudes scaled down, every trial a full check (:mod:`.general_repair`)
                fixed = general_repair.repair_general(self, cmd, rows, tr)
                if fixed is not None:
                    state, plan, leaves, changes, r_rows, r_tr = fixed
                    return self._finish("repaired", reasons, state, state, r_rows[:, 1].copy(), r_tr, cyc, tr,
                                        record_input, t0, plan, leaves=leaves, changes=changes)
            return self._reject(reasons, record_input, cyc, tr, t0)
        except Exception as exc:  # noqa: BLE001 — any internal error ends in a safe stop, never fail open
            try:
                tb = traceback.format_exception_only(type(exc), exc)[-1].strip()[:500]
            except Exception:  # noqa: BLE001
                tb = type(exc).__name__
            reasons = [f"internal error in the guard ({tb}); safe stop released"]
            try:
                return self._reject(reasons, "<input not recorded: internal error>", nanp, nanp, t0)
            except Exception as exc2:  # noqa: BLE001 — even the record failed: the stored plan's step, unlogged
                return self.plain_stop(reasons + [f"and the stop's record failed ({type(exc2).__name__})"], t0)

    def safe_stop(self, reason: str, *, origin: str = "guard") -> GeneralDecision:
        """Release the next command of the stop plan (verdict ``"stopped"``)."""
        t0 = time.perf_counter()
        nanp = np.full(len(self.pairs), math.nan)
        stop, rest = self._next_stop()
        rel = None if self.guard.observe else stop
        return self._finish("stopped", [str(reason)], stop, rel, nanp, nanp, nanp, nanp, None, t0, rest,
                            origin=str(origin))

    def _failures(self, rows, tr, ok_t) -> list[str]:
        out = []
        unchecked = int(np.sum(rows[:, 0] == 3))
        for r, (k, a, b) in enumerate(self.pairs):
            st = int(rows[r, 0])
            if st != 0 and st != 3:
                what = f"{k} pair ({a}, {b}): cycle {_STATUS[st]}"
                if st == 1:
                    what += (f" (clearance {rows[r, 2]:.6g} m at w t = {rows[r, 3]:.6g} rad, "
                             f"angles ({rows[r, 4]:.6g}, {rows[r, 5]:.6g}) rad)")
                out.append(what)
        if unchecked:
            out.append(f"{unchecked} other pairs not checked (the check stops at the first pair not proven)")
        if not ok_t:
            for r, (k, a, b) in enumerate(self.pairs):
                if not tr[r] > self.guard.margin:
                    out.append(f"{k} pair ({a}, {b}): the cycle change is not proven under "
                               f"{self.guard.transition} motors (lower bound {tr[r]:.6g} m)")
            if not any("cycle change" in x for x in out):  # never a pass on an unproven change
                out.append(f"the cycle change is not proven under {self.guard.transition} motors")
        return out

    # ------------------------------------------------------------------ evidence (proofs=True)
    def _evidence(self, state) -> dict | None:
        """``{"proof": ...}``: the leaves of ``state``'s cycle (:mod:`.general_evidence`); None if none closed."""
        ok, entry = general_evidence.cycle_proof(self, state)
        return {"proof": entry} if ok else None

    def _plan_evidence(self, plan, leaves: dict) -> bool:
        """Add the leaves of every stop plan command to ``leaves`` (``"stop_plan_proof"``); False if one failed."""
        ok, entries = general_evidence.plan_proof(self, plan)
        leaves["stop_plan_proof"] = entries
        return ok

    def _next_stop(self):
        plan = self.plan
        if plan:
            return plan[0], (plan[1:] or [plan[0]])
        period, phi0, _, phase = self.state  # no plan (observe mode only): the one-step stop
        return (period, phi0.copy(), np.zeros(self.n), phase.copy()), None

    def _reject(self, reasons, record_input, in_cyc, in_tr, t0) -> GeneralDecision:
        stop, rest = self._next_stop()
        reasons = list(reasons) + ["stop plan step released"]
        nanp = np.full(len(self.pairs), math.nan)
        rel = None if self.guard.observe else stop
        return self._finish("rejected", reasons, stop, rel, nanp, nanp, in_cyc, in_tr, record_input, t0, rest)

    def _finish(self, verdict, reasons, out, rel, cyc, tr, in_cyc, in_tr, record_input, t0, plan,
                origin="controller", leaves=None, changes=()) -> GeneralDecision:
        g = self.guard
        d = GeneralDecision(verdict=verdict, reasons=reasons, changes=list(changes), pairs=self.pairs, ids=self.ids,
                            out=out, rel=rel, cycle_clear=cyc, trans_clear=tr, in_cycle=in_cyc, in_trans=in_tr,
                            check_time_s=time.perf_counter() - t0, cycle=g._cycle + 1, observe=g.observe,
                            input=record_input, origin=origin)
        if g.audit_log is not None:
            try:
                rec = d.to_record()
                rec["waveform"] = "general"
                rec["motors"] = g._motors
                if rel is not None:
                    rec["stop_plan"] = None if plan is None else [GeneralDecision._as_dict(self.ids, s) for s in plan]
                if leaves is not None:  # the evidence (general_evidence): the cycle's and the stop plan's leaves
                    rec["proof"] = leaves["proof"]
                    rec["stop_plan_proof"] = leaves.get("stop_plan_proof")
                g._limit_input(rec)  # the input as received; rejected floods recorded by size and head only
                rec["latency_s"] = time.perf_counter() - t0
                g.audit_log.write(jsonable(rec))
                d.logged = True
            except AuditError as exc:
                if verdict in ("pass", "repaired") or rel is not None and rel is not out:
                    # no motion command without its record: release the next stop instead, unlogged
                    stop, plan = self._next_stop()
                    d = GeneralDecision(verdict="rejected", reasons=list(reasons) + [
                        f"the decision's record could not be written ({exc}); stop plan step released unlogged"],
                        changes=[], pairs=self.pairs, ids=self.ids, out=stop, rel=stop, cycle_clear=cyc,
                        trans_clear=tr, in_cycle=in_cyc, in_trans=in_tr,
                        check_time_s=time.perf_counter() - t0, cycle=g._cycle + 1, observe=g.observe,
                        input=record_input, origin=origin)
                    rel = stop
                d.logged = False
        g._cycle += 1
        if d._rel is not None:
            self._advance(d._rel, plan, stop_step=verdict in ("rejected", "stopped"))
        return d

    def _advance(self, state, plan, *, stop_step: bool) -> None:
        """The state becomes ``state``; the guard's own view of it (period, boundary, stopping) follows."""
        self.state = state
        self.plan = plan if plan is not None else self._stop_plan(state)
        g = self.guard
        g._prev = (state[0], state[1], state[2])  # the paper view: period, centrelines, amplitudes
        g._prev_boundary = self.boundary(state)
        g._stop_done = g._stop_done + 1 if stop_step and np.any(state[2]) else 0

    def stop_plan(self) -> list | None:
        """The proven stop plan from the present state, dict form with phases (None: none proven)."""
        return None if self.plan is None else [GeneralDecision._as_dict(self.ids, s) for s in self.plan]

    def plain_stop(self, reasons, t0) -> GeneralDecision:
        """Last resort: the stored plan's next command, unlogged and not re-checked (it was proven when stored)."""
        g = self.guard
        stop, rest = self._next_stop()
        nanp = np.full(len(self.pairs), math.nan)
        d = GeneralDecision(verdict="rejected", reasons=list(reasons) + ["stop plan step released unlogged"],
                            changes=[], pairs=self.pairs, ids=self.ids, out=stop, rel=None if g.observe else stop,
                            cycle_clear=nanp, trans_clear=nanp, in_cycle=nanp, in_trans=nanp,
                            check_time_s=time.perf_counter() - t0, cycle=g._cycle + 1, observe=g.observe,
                            input="<input not recorded: internal error>")
        d.logged = False if g.audit_log is not None else None
        g._cycle += 1
        if not g.observe:
            self._advance(stop, rest, stop_step=True)
        return d
