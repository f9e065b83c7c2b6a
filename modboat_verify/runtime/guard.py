"""The runtime guard: every outgoing cycle command is checked by the certificates' checker.

A :class:`Guard` holds one configuration, one tail design, a margin and a
declared motor model, and the state of the boats: the command released for
the previous cycle (rest — every boat at ``phi = 0`` — before the first).
:meth:`Guard.check` answers one cycle's command (docs/conventions.md §6) with a
:class:`Decision`:

``pass``
    For every neighbour pair of the lattice, (1) the whole cycle's motion —
    the segment :func:`~modboat_verify.kernel.checker.cycle_region` of the pair's
    two waveforms — and (2) the cycle-boundary jump from the previous cycle's
    boundary angles to this cycle's (:func:`~modboat_verify.kernel.checker.transition_path`
    under the declared motor model, docs/conventions.md §5 X) are
    proven to keep the clearance above the margin over the continuum
    (``status == "safe"`` of the shared checker; ``undecided`` fails closed).
    The motor model of the jump (:data:`~modboat_verify.model.design.MOTOR_MODELS`)
    is the one the design declares (``[motors] model``); a design that declares
    none is checked as ``independent``, the model that holds for motors nobody
    coordinates.  ``equal-speed`` jumps are checked on their two pieces
    (:func:`~modboat_verify.kernel.checker.transition_path`).
    Diagonal pairs are settled by :func:`~modboat_verify.kernel.checker.diagonal_bound`
    when it holds, and checked like the others when it does not.  The
    geometry of the command as given is judged, whatever produced it (a
    vertical pair with different centrelines is checked as such).
``repaired`` (``mode="repair"`` only)
    *Staged*: when the command's own cycle motion is proven safe but the jump
    to it from the boats' present state is not, the guard plans a short
    sequence of intermediate commands, each proven like any command from the
    state before it, that ends with the controller's command (at most
    ``max_stages`` commands in all).  Each stage moves the boats it can, front
    boats first: to their target command, to half its amplitude, to a stop on
    the target centreline, or to a stop on their present one.  The first
    intermediate command is released with the reason ``"staged k/n"``; the
    plan is re-made from the new state at every cycle (the controller's
    command may change), and counting continues while the target keeps its
    centrelines.  When the controller's command finally passes, its record
    says ``"staged n/n"``.  A column reversal under ``independent`` timing is
    the typical case: the front boat turns first, then the rear.

    *Scaled* (when no staging plan exists, or the cycle itself fails): the
    offending boats — those in a failing pair — have their amplitudes scaled by one common factor ``s`` in ``[0, 1)``, the largest that
    bisection (``repair_steps`` halvings, default 12, so within ``2**-12``)
    finds to make the whole command pass; ``Decision.changes`` says which
    boats changed and how.  If even ``s = 0`` fails, the set of boats grows by
    the boats of the pairs that still fail (at most ``repair_rounds`` times);
    a repair that cannot be found becomes a rejection.
``rejected``
    Malformed input (docs/conventions.md §6: missing or unknown boats, NaN/inf, wrong types,
    ``phi0`` not in {0, pi}, amplitude outside ``[0, A_max]``, a period
    outside the design's ``[period_min_s, period_max_s]``, duplicate ids,
    unknown fields; input nested deeper than a command, integers too large
    for a float — such input is not copied into the audit record), a command
    that fails the check, or any internal error.  The *safe stop* is released
    instead: amplitude 0, every boat on its previous cycle's centreline
    (``phi0 = 0`` before the first cycle), itself checked like any command.
    Should the stop fail its check (possible under ``independent``, where the
    slew from the previous boundary to the centreline sweeps a rectangle),
    the previous cycle's command is repeated instead when that passes — its
    motion was certified and its boundary jump has length zero — and if even
    that fails the stop is released with a reason that says so (nothing
    moves less).

The guard's state advances only with what it releases: a rejected command
never becomes "the previous cycle".  With ``observe=True`` (report only) the
guard decides and logs exactly as usual, but what is released — and so the
state — is the controller's own command whenever it parses.

When an :class:`~modboat_verify.runtime.audit.AuditLog` is attached, each decision's
record is on disk before :meth:`Guard.check` returns; if it cannot be written,
the decision becomes the safe stop (``logged=False``): no motion command is
ever released without its record.

Speed: the checker's fields are built (or loaded from the disk cache) once at
construction, with a table of certified amplitude cells (:mod:`.cells`); each
check is then one numba call of the shared batched region kernel.
"""

from __future__ import annotations

import math
import numbers
import os
import time
import traceback
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import CommandError
from ..kernel.checker import KIND_CODES, TRANSITIONS, PairChecker
from ..kernel.clearance import _table_args
from ..model.command import CycleCommand
from ..model.design import TailDesign
from ..model.lattice import Lattice
from ..runtime import _guard_kernels
from ._parse import CommandParser, OutsideDomain
from .audit import AuditError, AuditLog, jsonable
from .evidence import check_proofs_flag, guard_evidence, open_evidence
from .cells import _Assessment, _cell_table
from .decision import _SAFE, MODES, Decision
from .remedies import Remedies

__all__ = ['Guard']


def _guard_band(design: TailDesign, transition: str) -> np.ndarray:
    """``(long, short, e)`` of the phase-locked bands (:mod:`modboat_verify.kernel.bands`); zeros otherwise."""
    if transition != "phase-locked":
        return np.zeros(3)
    if design.start_skew_s is None or design.slew_rate is None:
        raise ValueError("transition='phase-locked' needs a design that declares [motors] slew_rate_rad_per_s, "
                         "start_skew_s and clock_offset_s")
    from ..kernel.bands import phase_deviation, skew_widths
    long_w, short_w = skew_widths(design, design.start_skew_s, design.clock_offset_s)
    return np.array([long_w, short_w, phase_deviation(design, design.clock_offset_s)])


class Guard(Remedies):
    """Check every cycle command of one configuration before it is released (docs/conventions.md §6).

    Parameters
    ----------
    lattice : Lattice
        The configuration; its pitch must be the design's ``2 r_t``.
    design : TailDesign or None
        Default: the paper's Modboat.
    margin : float, m
        Safe means clearance > margin for every pair, at every instant.
    transition : {"synchronized", "equal-speed", "independent", "phase-locked"} or None
        Motor model of the cycle-boundary jump.  None (default): the model
        the design declares, ``independent`` where it declares none
        (:attr:`TailDesign.assumed_motor_model`).  Giving a model overrides
        the declaration (to study what another firmware would allow).
    mode : {"reject", "repair"}
        What to do with a well-formed command that fails: release the safe
        stop, or first try the documented repair (see the module docstring).
    audit_log : AuditLog, str, path-like or None
        Where to record every decision; a path is opened (append, fsync) and
        closed by :meth:`close`.
    observe : bool
        Report only: decide and log, but release the controller's command.
    proofs : bool
        Log each released command's leaf evidence (:mod:`modboat_verify.runtime.evidence`)
        for ``modboat-verify audit --check LOG``; milliseconds per decision.
    initial : CycleCommand, dict or None
        The command the boats are executing when the guard starts (None: at rest).
    uncertain : sequence of CycleCommand or dict
        Commands the boats may be executing instead of ``initial``, each boat
        independently of the others (after a resume from a log: the command
        released before the last one, which may not have reached every boat).
        Until the guard releases something, every decision is also checked
        from every combination of these states and ``initial`` (per pair: each
        boat in any of them); what fails from one of them is rejected, and
        the stop it releases instead settles the state.
    report_tol : float, m
        How far the reported lower bounds may lie below the best the clearance
        field gives.  The default, 5 mm, keeps the reports informative (a pair
        that clears by 20 mm is not reported as clearing by 0.02 mm) at a few
        microseconds per check; ``inf`` reports whatever level of the field
        decided the pair (fastest).  Decisions are exact either way.
    max_evaluations : int
        Kernel budget per region; exhausting it is ``undecided``, which fails.
    repair_steps, repair_rounds : int
        Bisection halvings and set-growing rounds of the repair.
    max_stages : int
        Most commands in a staged transition, the controller's own included
        (``1`` disables staging).
    field_n : int
        Grid of the checker's clearance fields (built once, cached on disk).
    cell_rad : float or None, rad
        Amplitude cell of the certified-cell table (a power of two; None: no
        table, every cycle is checked exactly).  The table is built once per
        design, margin and cell size (in memory, shared by guards).

    Raises
    ------
    ValueError, TypeError
        Any parameter out of its domain (the message names it).

    Examples
    --------
    >>> from modboat_verify import Lattice
    >>> g = Guard(Lattice.from_ascii("##\\n##"))
    >>> d = g.check({"period_s": 1.5, "boats": [{"id": i, "phi0": 0.0, "amplitude": 1.0} for i in (1, 2, 3, 4)]})
    >>> d.verdict
    'pass'
    >>> g.check({"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 1.0}]}).verdict
    'rejected'
    """

    def __init__(
        self,
        lattice: Lattice,
        design: TailDesign | None = None,
        *,
        margin: float = 0.0,
        transition: str | None = None,
        mode: str = "reject",
        audit_log: AuditLog | str | os.PathLike[str] | None = None,
        observe: bool = False,
        initial: CycleCommand | Mapping[str, Any] | None = None,
        uncertain: Sequence[CycleCommand | Mapping[str, Any]] = (),
        report_tol: float = 5e-3,
        max_evaluations: int = 20_000,
        repair_steps: int = 12,
        repair_rounds: int = 3,
        max_stages: int = 4,
        field_n: int = 1024,
        cell_rad: float | None = 2.0**-5,
        proofs: bool = False,
    ) -> None:
        if not isinstance(lattice, Lattice):
            raise TypeError(f"lattice={lattice!r} must be a Lattice (see Lattice.from_file)")
        if design is None:
            design = TailDesign.modboat()
        if not isinstance(design, TailDesign):
            raise TypeError(f"design={design!r} must be a TailDesign or None")
        if abs(lattice.pitch - design.pitch) > 1e-12 * design.pitch:
            raise ValueError(
                f"lattice pitch {lattice.pitch!r} m does not match the design's 2 r_t = {design.pitch!r} m; "
                "build the lattice with the same design"
            )
        if transition is None:
            transition = design.assumed_motor_model
        if transition not in TRANSITIONS:
            raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
        if mode not in MODES:
            raise ValueError(f"mode={mode!r} is unknown; use one of {list(MODES)}")
        if not isinstance(observe, bool):
            raise TypeError(f"observe={observe!r} must be True or False")
        if cell_rad is not None and not (
            isinstance(cell_rad, float) and 0 < cell_rad <= 0.5 and math.frexp(cell_rad)[0] == 0.5
        ):
            raise ValueError(f"cell_rad={cell_rad!r} must be a power of two <= 0.5 rad (or None for no cell table)")
        if not (isinstance(report_tol, numbers.Real) and report_tol > 0):
            raise ValueError(f"report_tol={report_tol!r} must be a positive length in m (inf allowed)")
        for name, v, lo in (("max_evaluations", max_evaluations, 1), ("repair_steps", repair_steps, 1),
                            ("repair_rounds", repair_rounds, 1), ("max_stages", max_stages, 1)):
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
                raise ValueError(f"{name}={v!r} must be an integer >= {lo}")
        self.lattice = lattice
        self.design = design
        self.transition = transition
        self.mode = mode
        self.observe = observe
        self.report_tol = float(report_tol)
        self.max_evaluations = int(max_evaluations)
        self.repair_steps = int(repair_steps)
        self.repair_rounds = int(repair_rounds)
        self.max_stages = int(max_stages)
        self.checker = PairChecker(design, margin=margin, field_n=field_n)
        self.margin = self.checker.margin
        self.pairs = lattice.pairs()
        self._ids = lattice.ids
        self._index = {b: i for i, b in enumerate(self._ids)}
        n = len(self._ids)

        p = len(self.pairs)
        self._codes = np.array([KIND_CODES[k] for k, _, _ in self.pairs], dtype=np.int64)
        self._ia = np.array([self._index[a] for _, a, _ in self.pairs], dtype=np.int64)
        self._ib = np.array([self._index[b] for _, _, b in self.pairs], dtype=np.int64)
        self._settled = (self._codes >= 2) & bool(self.checker.diagonal["holds"])
        self._pair_boats = [(self._index[a], self._index[b]) for _, a, b in self.pairs]
        self._diag_value = float(self.checker.diagonal["bound_m"])
        # Leading arguments of the batched kernel, as PairChecker.check passes them (the outline
        # tables in the kernel module's own order, then offsets, error bound, Lipschitz constant, fields).
        self._kargs = (*_table_args(design), self.checker.offsets, self.checker.eps,
                       self.design.r_max, self.checker._pyr, self.checker._pyr_offs, self.checker._pyr_ns)
        if cell_rad is None:
            self._table, self._q, self._inv_h = np.full((4, 4, 1, 1), -math.inf), 0, 1.0
        else:
            kinds = {int(c) for c, s in zip(self._codes, self._settled) if not s}
            self._table, self._q = _cell_table(self.checker, kinds, cell_rad, 1e-3, self.max_evaluations)
            self._inv_h = 1.0 / cell_rad
        self._kbuf = np.zeros(3 * p, dtype=np.int64)
        self._rxbuf = np.zeros((3 * p, 8))
        self._rybuf = np.zeros((3 * p, 8))
        self._nvbuf = np.zeros(3 * p, dtype=np.int64)
        self._rbuf = np.zeros((3 * p, 7))
        self._rowmap = np.zeros(3 * p, dtype=np.int64)
        self._model = _guard_kernels.MODEL_CODES[transition]
        self._band = _guard_band(design, transition)
        if transition == "phase-locked" and proofs:
            raise ValueError("proofs=True records leaf evidence that check-audit re-checks for 'synchronized', "
                             "'equal-speed' and 'independent' only; give transition= one of those for evidence")
        self._motors = design.motor_summary(transition)  # logged with every decision
        # front boats first when staging (row grows forward), then left to right
        self._stage_order = sorted(range(n), key=lambda k: (-float(lattice.y[k]), float(lattice.x[k])))
        self._plan = None  # (target phi0 array, stages released so far) of a staged transition in progress
        self._n = n
        self._a_max = float(design.amplitude_max)
        self._parser = CommandParser(design, lattice)
        self._rest = (float(design.period_s), np.zeros(n), np.zeros(n))
        self._prev = self._rest
        self._prev_boundary = np.zeros(n)
        self._cycle = 0
        self._own_log = False
        self.proofs = check_proofs_flag(proofs)
        self.audit_log: AuditLog | None
        if audit_log is None or isinstance(audit_log, AuditLog):
            self.audit_log = audit_log
        else:
            self.audit_log = AuditLog(audit_log)
            self._own_log = True
        if initial is not None:
            cmd = self._parse(initial)
            self._prev = cmd
            self._prev_boundary = self._boundary(cmd[1], cmd[2])
        self._uncertain = self._uncertain_boundaries(uncertain)
        if self.audit_log is not None:
            self.audit_log.write(self._open_record(initial is not None))
        # Compile or load the kernel and touch every buffer once, so the first real check is warm.
        self._assess(self._prev[1], self._prev[2])

    # ------------------------------------------------------------------ state
    @property
    def cycle(self) -> int:
        """Decisions made so far (the next decision is cycle ``cycle + 1``)."""
        return self._cycle

    @property
    def previous(self) -> dict:
        """The command released for the previous cycle (the rest pose before the first), dict form."""
        return Decision._as_dict(self._ids, self._prev)

    @property
    def previous_boundary(self) -> np.ndarray:
        """Motor angles (rad) at the end of the previous cycle, lattice order (zeros at rest)."""
        return self._prev_boundary.copy()

    @property
    def period_s(self) -> float:
        """Period of the last released command (the design's before the first), s."""
        return self._prev[0]

    def _open_record(self, resumed: bool) -> dict:
        from .._version import __version__

        return {
            "type": "open",
            "time_unix_s": time.time(),
            "version": __version__,
            "configuration": self.lattice.name,
            "ascii": self.lattice.to_ascii(),
            "ids": list(self._ids),
            "design": self.design.name,
            "design_hash": self.design.content_hash(),
            "margin_m": self.margin,
            "transition": self.transition,
            "motors": self.design.motor_summary(self.transition),
            "mode": self.mode,
            "observe": self.observe,
            "fsync": self.audit_log.fsync,
            "initial": self.previous if resumed else "rest",
            **(open_evidence(self) if self.proofs else {}),
        }

    # ------------------------------------------------------------------ parsing
    def _parse(self, command):
        """Validated ``(period_s, phi0, amplitude)``; CommandError otherwise (see :class:`CommandParser`)."""
        return self._parser.parse(command)

    def _parse_fast(self, command):
        """The fast path alone: the parsed triple of a plainly valid command, else None."""
        return self._parser.parse_fast(command)

    @staticmethod
    def _boundary(phi0, amp):
        out = np.empty(len(phi0))
        _guard_kernels.boundary(phi0, amp, out)
        return out

    # ------------------------------------------------------------------ the check
    def _assess(self, phi0, amp, prev_boundary=None) -> _Assessment:
        p = len(self.pairs)
        cyc = np.empty((p, 4))
        tr = np.empty((p, 4))
        prevb = self._prev_boundary if prev_boundary is None else prev_boundary
        safe = _guard_kernels.assess(
            self._kargs, self._table, self._q, self._inv_h, self._codes, self._ia, self._ib, self._settled,
            self._diag_value, phi0, amp, prevb, self._model, self.margin, self.report_tol,
            self.max_evaluations, self._kbuf, self._rxbuf, self._rybuf, self._nvbuf, self._rbuf, self._rowmap,
            cyc, tr, self._band,
        )
        return _Assessment(cyc, tr, bool(safe))

    def check(self, command: CycleCommand | Mapping) -> Decision:
        """Decide one cycle's command: pass, repair or reject (releasing the safe stop).

        Parameters
        ----------
        command : CycleCommand or dict
            ``{"period_s": float, "boats": [{"id": int, "phi0": 0 or pi, "amplitude": float}, ...]}``
            naming every boat of the lattice exactly once.

        Returns
        -------
        Decision
            Never raises for bad input: malformed or unsafe commands and
            internal errors all end in a released safe stop.

        Examples
        --------
        >>> from modboat_verify import Lattice
        >>> g = Guard(Lattice.from_ascii("##"))
        >>> g.check({"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 1.0},
        ...                                     {"id": 2, "phi0": 0.5, "amplitude": 1.0}]}).reasons[0]
        'malformed command: boat 2: phi0=0.5 rad must be 0 or pi (within 1e-09 rad)'
        """
        t0 = time.perf_counter()
        record_input = command
        try:
            if isinstance(command, CycleCommand):
                record_input = command.to_dict()
            return self._decide(command, record_input, t0)
        except Exception as exc:  # noqa: BLE001 — any internal error ends in a safe stop, never fail open
            try:
                tb = traceback.format_exception_only(type(exc), exc)[-1].strip()[:500]
            except Exception:  # noqa: BLE001
                tb = type(exc).__name__
            reasons = [f"internal error in the guard ({tb}); safe stop released"]
            try:
                stop, a = self._safe_stop(reasons)
                nan = np.full(len(self.pairs), math.nan)
                return self._finish("rejected", reasons, [], stop, stop, a, nan, nan,
                                    "<input not recorded: internal error>", t0)
            except Exception as exc2:  # noqa: BLE001 — even the record failed: the plain stop, unlogged
                return self._plain_stop(reasons + [f"and the stop's record failed ({type(exc2).__name__})"], t0)

    def _plain_stop(self, reasons, t0) -> Decision:
        """Last resort of :meth:`check`: the unchecked stop (amplitude 0 on the previous centrelines), unlogged."""
        period, prev_phi0, _ = self._prev
        stop = (period, prev_phi0.copy(), np.zeros(self._n))
        nanp = np.full(len(self.pairs), math.nan)
        d = Decision(
            verdict="rejected", reasons=reasons, changes=[], pairs=self.pairs, ids=self._ids, out=stop, rel=stop,
            cycle_clear=nanp, trans_clear=nanp, in_cycle=nanp, in_trans=nanp,
            check_time_s=time.perf_counter() - t0, cycle=self._cycle + 1, observe=self.observe,
            input="<input not recorded: internal error>",
        )
        d.logged = False if self.audit_log is not None else None
        self._cycle += 1
        if not self.observe:
            self._prev = stop
            self._prev_boundary = self._boundary(stop[1], stop[2])
        else:
            d._rel = None
        return d

    def _decide(self, command, record_input, t0) -> Decision:
        nanp = np.full(len(self.pairs), math.nan)
        try:
            cmd = self._parse(command)
        except CommandError as exc:
            if isinstance(exc, OutsideDomain):
                record_input = f"<input not recorded: {exc}>"
            reasons = [f"malformed command: {exc}"]
            stop, a = self._safe_stop(reasons)
            return self._finish("rejected", reasons, [], stop, None if self.observe else stop, a, nanp, nanp,
                                record_input, t0)
        a = self._assess(cmd[1], cmd[2])
        in_cyc, in_tr = a.cyc[:, 1], a.tr[:, 1]
        plan, self._plan = self._plan, None
        if self._uncertain and not self.observe:
            return self._decide_uncertain(cmd, a, record_input, t0)
        if a.safe:
            reasons = []
            if plan is not None and np.array_equal(plan[0], cmd[1]):
                reasons = [f"staged {plan[1] + 1}/{plan[1] + 1}: the controller's command is reached"]
            return self._finish("pass", reasons, [], cmd, cmd, a, in_cyc, in_tr, record_input, t0)
        reasons, boats = self._failures(a)
        if self.mode == "repair":
            if not self.observe and self.max_stages > 1 and bool(np.all(a.cyc[:, 0] == _SAFE)):
                steps = self._stage_plan(cmd)
                if steps is not None:
                    done = plan[1] if plan is not None and np.array_equal(plan[0], cmd[1]) else 0
                    out, sa = steps[0]
                    k, n = done + 1, done + len(steps)
                    self._plan = (cmd[1].copy(), k)
                    reasons = [f"staged {k}/{n}: the jump to the controller's command is not proven under "
                               f"{self.transition} motors; releasing a proven intermediate command"] + reasons
                    return self._finish("repaired", reasons, self._describe_stage(out, cmd), out, out, sa,
                                        in_cyc, in_tr, record_input, t0)
            fixed = self._repair(cmd, boats)
            if fixed is not None:
                out, fa, changes = fixed
                return self._finish("repaired", reasons, changes, out, cmd if self.observe else out, fa,
                                    in_cyc, in_tr, record_input, t0)
            reasons.append("no repair found (scaling the offending amplitudes to 0 does not make the command safe)")
        stop, sa = self._safe_stop(reasons)
        return self._finish("rejected", reasons, [], stop, cmd if self.observe else stop, sa, in_cyc, in_tr,
                            record_input, t0)

    def _decide_uncertain(self, cmd, a, record_input, t0) -> Decision:
        """The first decision after a resume: pass only what is proven from every possible state."""
        in_cyc, in_tr = a.cyc[:, 1], a.tr[:, 1]
        reasons = self._failures(a)[0] if not a.safe else self._uncertain_failures(cmd[1], cmd[2])
        if not reasons:
            self._uncertain = []
            return self._finish("pass", [], [], cmd, cmd, a, in_cyc, in_tr, record_input, t0)
        reasons.append("no repair after a resume: staging through the safe stop")
        stop, sa = self._safe_stop(reasons)
        reasons.extend(self._uncertain_failures(stop[1], stop[2])[:1])
        self._uncertain = []  # the stop settles the state: every boat on its centreline, amplitude 0
        return self._finish("rejected", reasons, [], stop, stop, sa, in_cyc, in_tr, record_input, t0)

    def safe_stop(self, reason: str, *, origin: str = "guard") -> Decision:
        """Release the safe stop on the guard's own initiative (watchdog, shutdown); verdict ``"stopped"``.

        In observe mode the stop is decided and logged but not released (the
        state does not change).

        Examples
        --------
        >>> from modboat_verify import Lattice
        >>> Guard(Lattice.from_ascii("##")).safe_stop("operator").command["boats"][0]["amplitude"]
        0.0
        """
        t0 = time.perf_counter()
        reasons = [str(reason)]
        stop, a = self._safe_stop(reasons)
        if self._uncertain and not self.observe:
            reasons.extend(self._uncertain_failures(stop[1], stop[2])[:1])
            self._uncertain = []  # the stop settles the state
        nanp = np.full(len(self.pairs), math.nan)
        return self._finish("stopped", reasons, [], stop, None if self.observe else stop, a, nanp, nanp, None, t0,
                            origin=str(origin))

    def _finish(self, verdict, reasons, changes, out, rel, a, in_cyc, in_tr, record_input, t0,
                origin="controller") -> Decision:
        if a is None:
            cyc = tr = np.full(len(self.pairs), math.nan)
        elif verdict == "pass":
            cyc, tr = in_cyc, in_tr
        else:
            cyc, tr = a.cyc[:, 1], a.tr[:, 1]
        d = Decision(
            verdict=verdict, reasons=reasons, changes=changes, pairs=self.pairs, ids=self._ids, out=out, rel=rel,
            cycle_clear=cyc, trans_clear=tr, in_cycle=in_cyc, in_trans=in_tr,
            check_time_s=time.perf_counter() - t0, cycle=self._cycle + 1, observe=self.observe,
            input=record_input, origin=origin,
        )
        if self.audit_log is not None:
            try:
                rec = d.to_record(latency_s=time.perf_counter() - t0)
                rec["motors"] = self._motors
                if self.proofs and d._rel is not None:
                    rec["proof"] = guard_evidence(self, d._rel)
                self.audit_log.write(rec)
                d.logged = True
            except AuditError as exc:
                d = self._unlogged_stop(d, exc, t0)
        self._cycle += 1
        if d._rel is not None:
            self._prev = d._rel
            self._prev_boundary = self._boundary(d._rel[1], d._rel[2])
        return d

    def _unlogged_stop(self, d: Decision, exc: Exception, t0) -> Decision:
        """The record could not be written: only a stop may go out without one."""
        reasons = list(d.reasons) + [f"audit record not written ({exc}); releasing the safe stop instead"]
        stop, a = self._safe_stop(reasons)
        nanp = np.full(len(self.pairs), math.nan)
        cyc = tr = nanp
        if a is not None:
            cyc, tr = a.cyc[:, 1], a.tr[:, 1]
        s = Decision(
            verdict="rejected" if d.verdict != "stopped" else "stopped", reasons=reasons, changes=[],
            pairs=self.pairs, ids=self._ids, out=stop, rel=stop, cycle_clear=cyc, trans_clear=tr,
            in_cycle=d.input_cycle_clearance_m, in_trans=d.input_transition_clearance_m,
            check_time_s=time.perf_counter() - t0, cycle=d.cycle, observe=self.observe, input=d.input,
        )
        s.logged = False
        try:
            # Kept in memory and written before the next record that succeeds: the stop's record is not lost.
            self.audit_log.write_or_defer(s.to_record(latency_s=time.perf_counter() - t0))
        except Exception:  # noqa: BLE001 — a closed log: the stop still goes out
            pass
        return s

    # ------------------------------------------------------------------ lifetime
    def event(self, event: str, *, sync: bool = True, **detail: object) -> None:
        """Append a non-decision record (dropped datagrams, the watchdog) to the audit log, if any.

        Never raises for a full disk: the record is kept and written later
        (:meth:`AuditLog.write_or_defer`).  ``sync=False``: written, not
        flushed (the next decision's record flushes it).
        """
        if self.audit_log is not None:
            rec = {"type": "event", "time_unix_s": time.time(), "event": str(event), "cycle": self._cycle}
            rec.update(detail)
            # An event never stops anything: while the disk is full it waits in memory (see write_or_defer).
            self.audit_log.write_or_defer(jsonable(rec), sync=sync)

    def close(self) -> None:
        """Close the audit log if the guard opened it (idempotent)."""
        if self._own_log and self.audit_log is not None:
            self.audit_log.close({"decisions": self._cycle})

    def __enter__(self) -> "Guard":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
