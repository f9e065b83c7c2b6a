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
    that fails the check, a command from whose end no stop plan exists
    (``"no stop plan: ..."``), or any internal error.  The next command of the
    *stop plan* stored with the present state is released instead
    (:mod:`.stop_plan`): never a repeat of a moving command, never an
    unchecked stop.

Recoverability is part of safety: a command passes (or a repair is released)
only if a stop plan exists from the state it leads to — at most
``stop_steps`` commands (default 4), each proven like any command from the
boundary the one before leaves, the last with every amplitude 0.  The plan is
computed with the decision, logged with it (``stop_plan``, and its leaves in
``stop_plan_proof`` with ``proofs=True``) and re-proven by ``audit --check``;
:attr:`Guard.stop_plan` is what the next stops will release, one per call of
:meth:`Guard.safe_stop` or per rejected command.

The guard's state advances only with what it releases: a rejected command
never becomes "the previous cycle".  With ``observe=True`` (report only) the
guard decides and logs exactly as usual, but what is released — and so the
state — is the controller's own command whenever it parses.

When an :class:`~modboat_verify.runtime.audit.AuditLog` is attached, each decision's
record is on disk before :meth:`Guard.check` returns; if it cannot be written,
the decision becomes the safe stop (``logged=False``): no motion command is
ever released without its record.

Speed: the checker's fields are built (or loaded from the disk cache) once at
construction, with two tables of certified bounds (:mod:`.cells`): amplitude
cells that hold every cycle of a cell (the hexagons of phase-locked motors
included), and cells of boundary-angle space, grown by the motor model's band,
that every cycle change runs through (a stop plan's long jumps to the
centrelines among them).  Each check is then one numba call: table lookups,
and the shared batched region kernel for whatever no table settles.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import time
import traceback
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import CommandError
from ..kernel.checker import KIND_CODES, REACH_SLACK, TRANSITIONS, PairChecker
from ..kernel.clearance import _check_margin
from ..kernel.clearance import _table_args
from ..model.command import CycleCommand
from ..model.design import TailDesign
from ..model.lattice import Lattice
from ..runtime import _guard_kernels
from ._parse import CommandParser, OutsideDomain
from .audit import AuditError, AuditLog, jsonable
from .evidence import check_proofs_flag, guard_evidence, open_evidence, plan_evidence
from .cells import _Assessment, _cell_table, _legs
from .decision import _SAFE, MODES, Decision
from .remedies import Remedies
from .general import WAVEFORMS, GeneralCycles
from .stop_plan import DEFAULT_STOP_STEPS, plan_stop
from .trajectory import TrajectoryResult, check_trajectory

__all__ = ['Guard']

#: rejected commands per second whose input is recorded whole; beyond it only the size and a head (no 13 MB logs)
REJECTED_FULL_RECORDS_PER_S = 10

#: kernel budget per region for the checks of a stop plan's commands (a plan not found within it is looked for
#: with more commands; undecided is never safe)
_PLAN_EVALUATIONS = 100

#: kernel budget per cell of the leg table (:mod:`.cells`; a cell not proven within it is checked exactly)
_LEG_EVALUATIONS = 2000

_COMPUTE = object()  # "find the stop plan from the released command" (see Guard._finish)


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
    waveform : {"paper", "general"}
        ``"general"``: commands of any centreline, amplitude and phase offset
        (:class:`~modboat_verify.model.general.GeneralCommand`), decided by
        :mod:`modboat_verify.runtime.general` (docs/general.md); its repair scales
        amplitudes only; no ``uncertain`` states; with ``proofs=True`` each pass or
        repair logs the leaves of its cycle and of its stop plan (clock offsets included).
    stop_steps : int
        K, the most commands in a stop plan (>= 1; default 4): a command is
        passed or repaired only if a proven plan of at most K commands takes
        every boat to amplitude 0 from the state it leads to.
    field_n : int
        Grid of the checker's clearance fields (built once, cached on disk).
    cell_rad : float or None, rad
        Cell of the certified-cell tables (a power of two; None: no tables,
        every cycle and cycle change is checked exactly): amplitude cells for
        the cycles, and cells of boundary-angle space for the cycle changes
        (the stop plans' among them; :mod:`.cells`).  The tables are built
        once per design, margin, motor model and cell size (a few seconds; in
        memory, shared by guards).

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
        stop_steps: int = DEFAULT_STOP_STEPS,
        waveform: str = "paper",
    ) -> None:
        if waveform not in WAVEFORMS:
            raise ValueError(f"waveform={waveform!r} is unknown; use one of {list(WAVEFORMS)}")
        if waveform == "general" and (uncertain or (proofs and initial is not None)):
            raise ValueError("waveform='general' takes no uncertain=, or initial= with proofs=True (docs/general.md)")
        initial_general, initial = (initial, None) if waveform == "general" else (None, initial)
        self._general = None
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
                            ("repair_rounds", repair_rounds, 1), ("max_stages", max_stages, 1),
                            ("stop_steps", stop_steps, 1)):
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
        self.stop_steps = int(stop_steps)
        # every pair whose outlines can reach each other: centres closer than 2 r_max plus the margin (long
        # tails reach past the four neighbour kinds: each farther offset is a kind of its own)
        self.pairs = lattice.pairs_within((2.0 * design.r_max + _check_margin(margin)) * (1.0 + REACH_SLACK))
        extra = tuple(dict.fromkeys(k for k, _, _ in self.pairs if k not in KIND_CODES))
        self.checker = PairChecker(design, margin=margin, field_n=field_n, kinds=extra)
        self.margin = self.checker.margin
        self._ids = lattice.ids
        self._index = {b: i for i, b in enumerate(self._ids)}
        n = len(self._ids)

        p = len(self.pairs)
        self._codes = np.array([self.checker.codes[k] for k, _, _ in self.pairs], dtype=np.int64)
        self._ia = np.array([self._index[a] for _, a, _ in self.pairs], dtype=np.int64)
        self._ib = np.array([self._index[b] for _, _, b in self.pairs], dtype=np.int64)
        self._settled = self.checker.settled[self._codes]  # pairs the disc bound settles (no kernel work)
        self._pair_boats = [(self._index[a], self._index[b]) for _, a, b in self.pairs]
        self._diag_value = np.ascontiguousarray(self.checker.disc_bound[self._codes])
        # Leading arguments of the batched kernel, as PairChecker.check passes them (the outline
        # tables in the kernel module's own order, then offsets, error bound, Lipschitz constant, fields).
        self._kargs = (*_table_args(design), self.checker.offsets, self.checker.eps,
                       self.design.r_max, self.checker._pyr, self.checker._pyr_offs, self.checker._pyr_ns)
        self._model = _guard_kernels.MODEL_CODES[transition]
        self._band = _guard_band(design, transition)
        self._tables(cell_rad)
        self._kbuf = np.zeros(3 * p, dtype=np.int64)
        self._rxbuf = np.zeros((3 * p, 8))
        self._rybuf = np.zeros((3 * p, 8))
        self._nvbuf = np.zeros(3 * p, dtype=np.int64)
        self._rbuf = np.zeros((3 * p, 7))
        self._rowmap = np.zeros(3 * p, dtype=np.int64)
        self._dcyc, self._dtr = np.empty((p, 4)), np.empty((p, 4))  # scratch of decision-only checks
        self._stop_b = np.empty(len(lattice.ids))
        self._stop_hint = None  # (phi0 bytes, amplitude bytes, one-step stop proven) of the last command checked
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
        self._plan_memo: dict = {}
        self._planned: set = set()  # (phi0 bytes, amplitude bytes) of the memo's states
        self._proven_stops: dict = {}  # centrelines -> amplitude vectors whose one-step stop is proven
        # The stop plan from the present state (proven from every state the boats may be in), and how much
        # of it has been released: every stop the guard releases is the next command of this plan.
        self._stop_plan = None
        for state in [self._prev, *(self._parse(u) for u in uncertain)]:  # ramps from each possible state
            self._stop_plan = plan_stop(self._decides_safe, self._boundary, state,
                                        [self._prev_boundary, *self._uncertain], self.stop_steps)
            if self._stop_plan is not None:
                break
        self._stop_done = 0
        self._received = None
        self._full_since, self._full_count = -math.inf, 0
        if self.audit_log is not None:
            self.audit_log.write(self._open_record(initial is not None))
        # Compile or load the kernel and touch every buffer once, so the first real check is warm.
        self._assess(self._prev[1], self._prev[2])
        self.waveform = waveform
        self._general = GeneralCycles(self, initial_general) if waveform == "general" else None

    def _tables(self, cell_rad) -> None:
        """The certified-cell tables (:mod:`.cells`): the cycles' amplitude cells and the cycle changes' leg cells."""
        if cell_rad is None:  # q == 0 turns both off in the kernel
            self._table, self._q, self._inv_h = np.full((4, 4, 1, 1), -math.inf), 0, 1.0
            self._ltab, self._lgeo = np.full((4, 2, 1, 1), -math.inf), np.array([0.0, 1.0, 1.0, 1.0])
            return
        kinds = {int(c) for c, s in zip(self._codes, self._settled) if not s and c < len(KIND_CODES)}
        band_e = float(self._band[2]) if self.transition == "phase-locked" else 0.0
        self._table, self._q = _cell_table(self.checker, kinds, cell_rad, 1e-3, self.max_evaluations, band_e)
        self._inv_h = 1.0 / cell_rad
        self._ltab, self._lgeo = _legs(self.checker, kinds, cell_rad, 1e-3, _LEG_EVALUATIONS, self._model,
                                       self._band)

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
    def stop_plan(self) -> list | None:
        """The proven stop plan from the present state, dict form (None: none proven; see :mod:`.stop_plan`).

        Its commands are what the next stops release, one per cycle; the
        last has every amplitude 0.  At rest it is one command: hold.
        """
        if self._general is not None:
            return self._general.stop_plan()
        if self._stop_plan is None:
            return None
        return [Decision._as_dict(self._ids, t) for t in self._stop_plan]

    @property
    def stopping(self) -> bool:
        """True while the boats are part-way through a stop plan (some amplitude is not yet 0)."""
        return bool(np.any(self._prev[2])) and self._stop_done > 0

    @property
    def at_rest(self) -> bool:
        """True when the last released command has every amplitude 0 (and no other state is possible)."""
        return not np.any(self._prev[2]) and not self._uncertain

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
            "stop_steps": self.stop_steps,
            "stop_plan": self.stop_plan,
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
    def _decides_safe(self, phi0, amp, prev_boundary) -> bool:
        """The full check (cycle and jump, every pair) from ``prev_boundary``, decision only."""
        return self._run(phi0, amp, prev_boundary, math.inf, min(self.max_evaluations, _PLAN_EVALUATIONS),
                         self._dcyc, self._dtr)

    def _plan_from(self, triple):
        """The proven stop plan from the state ``triple`` leads to (memoised), or None."""
        key = (triple[0], triple[1].tobytes(), triple[2].tobytes())
        hit = self._plan_memo.get(key, False)
        if hit is False:
            hit = self._dominated_stop(triple)
            hint, self._stop_hint = self._stop_hint, None
            if hit is None:
                # the one-step stop from this state may have been checked with the command itself (see _assess)
                known = hint[2] if hint is not None and hint[0] == key[1] and hint[1] == key[2] else None
                hit = plan_stop(self._decides_safe, self._boundary, triple, [self._boundary(triple[1], triple[2])],
                                self.stop_steps, one_step=known)
                if hit is not None and len(hit) == 1 and self.transition == "independent":
                    self._remember_stop(triple)
            if len(self._plan_memo) >= 4096:
                self._plan_memo.clear()
                self._planned.clear()
            self._plan_memo[key] = hit
            self._planned.add(key[1:])
        return hit

    def _dominated_stop(self, triple):
        """The one-step stop, proven by containment, when a proven one dominates it (``independent`` only).

        Under ``independent`` motors the one-step stop of a pair is checked on
        the rectangle spanned by its boundary angles ``phi0 + cos(phi0) A``
        and its centrelines ``phi0``, and its cycle is the corner ``phi0``.
        With the same centrelines and every amplitude at most the amplitudes
        of a stop already proven, each rectangle lies inside a proven one, so
        the stop is proven without a kernel call.  (Not so for the segment of
        ``synchronized`` or the triangle of ``equal-speed`` motors.)
        """
        if self.transition != "independent":
            return None
        period, phi0, amp = triple
        for big in self._proven_stops.get(phi0.tobytes(), ()):
            if bool(np.all(amp <= big)):
                return [(period, phi0.copy(), np.zeros(self._n))]
        return None

    def _remember_stop(self, triple) -> None:
        _, phi0, amp = triple
        kept = [b for b in self._proven_stops.get(phi0.tobytes(), []) if not bool(np.all(b <= amp))]
        self._proven_stops[phi0.tobytes()] = ([amp.copy()] + kept)[:32]

    def _assess(self, phi0, amp, prev_boundary=None, report_tol=None, max_evaluations=None) -> _Assessment:
        p = len(self.pairs)
        cyc = np.empty((p, 4))
        tr = np.empty((p, 4))
        state = (phi0.tobytes(), amp.tobytes())
        if prev_boundary is None and report_tol is None and max_evaluations is None and state not in self._planned:
            # A command checked from the present state: when it is safe, the same kernel call checks its one-step
            # stop as the stop plan's search checks it first (see _plan_from, which takes the answer).
            r = _guard_kernels.assess_and_stop(
                self._kargs, self._table, self._q, self._inv_h, self._codes, self._ia, self._ib, self._settled,
                self._diag_value, phi0, amp, self._prev_boundary, self._model, self.margin, self.report_tol,
                self.max_evaluations, self._kbuf, self._rxbuf, self._rybuf, self._nvbuf, self._rbuf, self._rowmap,
                cyc, tr, self._band, self._ltab, self._lgeo, min(self.max_evaluations, _PLAN_EVALUATIONS),
                self._stop_b, self._dcyc, self._dtr)
            self._stop_hint = (*state, r == 2)
            return _Assessment(cyc, tr, r > 0)
        safe = self._run(phi0, amp, self._prev_boundary if prev_boundary is None else prev_boundary,
                         self.report_tol if report_tol is None else report_tol,
                         self.max_evaluations if max_evaluations is None else max_evaluations, cyc, tr)
        return _Assessment(cyc, tr, safe)

    def _run(self, phi0, amp, prevb, report_tol, max_evaluations, cyc, tr) -> bool:
        """One call of the guard's kernel (:func:`_guard_kernels.assess`) into ``cyc``, ``tr``; True when safe."""
        return bool(_guard_kernels.assess(
            self._kargs, self._table, self._q, self._inv_h, self._codes, self._ia, self._ib, self._settled,
            self._diag_value, phi0, amp, prevb, self._model, self.margin, report_tol, max_evaluations,
            self._kbuf, self._rxbuf, self._rybuf, self._nvbuf, self._rbuf, self._rowmap, cyc, tr, self._band,
            self._ltab, self._lgeo,
        ))

    def check(self, command: CycleCommand | Mapping, *, received: str | None = None) -> Decision:
        """Decide one cycle's command: pass, repair or reject (releasing the safe stop).

        Parameters
        ----------
        command : CycleCommand or dict
            ``{"period_s": float, "boats": [{"id": int, "phi0": 0 or pi, "amplitude": float}, ...]}``
            naming every boat of the lattice exactly once.
        received : str or None
            The text the command was parsed from, when the parsed object does
            not say everything it held (NaN, duplicate keys): recorded as
            ``input_received`` (rate-limited for rejected commands, see
            :data:`REJECTED_FULL_RECORDS_PER_S`).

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
        if self._general is not None:
            return self._general.check(command, received=received)
        t0 = time.perf_counter()
        record_input = command
        self._received = received if isinstance(received, str) else None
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
                stop, a, rest, done = self._next_stop(reasons)
                nan = np.full(len(self.pairs), math.nan)
                return self._finish("rejected", reasons, [], stop, stop, a, nan, nan,
                                    "<input not recorded: internal error>", t0, plan=rest, stop_done=done)
            except Exception as exc2:  # noqa: BLE001 — even the record failed: the stored plan's step, unlogged
                return self._plain_stop(reasons + [f"and the stop's record failed ({type(exc2).__name__})"], t0)

    def _plain_stop(self, reasons, t0) -> Decision:
        """Last resort of :meth:`check`: the stored plan's next command, unlogged and not re-checked.

        The plan was proven when it was stored; only without one (observe
        mode) is it the one-step stop on the previous centrelines.
        """
        if self._general is not None:
            return self._general.plain_stop(reasons, t0)
        plan = self._stop_plan
        if plan:
            stop, rest, done = plan[0], (plan[1:] or [plan[0]]), self._stop_done + 1
            reasons = reasons + [f"stop plan {done}/{self._stop_done + len(plan)} released unlogged"]
        else:
            period, prev_phi0, _ = self._prev
            stop, rest, done = (period, prev_phi0.copy(), np.zeros(self._n)), None, 0
            reasons = reasons + ["no stop plan is proven from this state; the one-step stop released unlogged"]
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
            self._advance(stop, rest, done)
        else:
            d._rel = None
        return d

    def _decide(self, command, record_input, t0) -> Decision:
        try:
            cmd = self._parse(command)
        except CommandError as exc:
            nanp = np.full(len(self.pairs), math.nan)
            if isinstance(exc, OutsideDomain):
                record_input = f"<input not recorded: {exc}>"
            reasons = [f"malformed command: {exc}"]
            stop, a, rest, done = self._next_stop(reasons)
            return self._finish("rejected", reasons, [], stop, None if self.observe else stop, a, nanp, nanp,
                                record_input, t0, plan=rest, stop_done=done)
        a = self._assess(cmd[1], cmd[2])
        in_cyc, in_tr = a.cyc[:, 1], a.tr[:, 1]
        staged, self._plan = self._plan, None
        if self._uncertain and not self.observe:
            return self._decide_uncertain(cmd, a, record_input, t0)
        if a.safe:
            plan = self._plan_from(cmd)
            if plan is not None:
                reasons = []
                if staged is not None and np.array_equal(staged[0], cmd[1]):
                    reasons = [f"staged {staged[1] + 1}/{staged[1] + 1}: the controller's command is reached"]
                return self._finish("pass", reasons, [], cmd, cmd, a, in_cyc, in_tr, record_input, t0, plan=plan)
            reasons, boats = [self._no_plan_reason()], set(range(self._n))
        else:
            reasons, boats = self._failures(a)
        if self.mode == "repair":
            if not self.observe and self.max_stages > 1 and bool(np.all(a.cyc[:, 0] == _SAFE)) and not a.safe:
                steps = self._stage_plan(cmd)
                plan = self._plan_from(steps[0][0]) if steps is not None else None
                if plan is not None:
                    done = staged[1] if staged is not None and np.array_equal(staged[0], cmd[1]) else 0
                    out, sa = steps[0]
                    k, n = done + 1, done + len(steps)
                    self._plan = (cmd[1].copy(), k)
                    reasons = [f"staged {k}/{n}: the jump to the controller's command is not proven under "
                               f"{self.transition} motors; releasing a proven intermediate command"] + reasons
                    return self._finish("repaired", reasons, self._describe_stage(out, cmd), out, out, sa,
                                        in_cyc, in_tr, record_input, t0, plan=plan)
            fixed = self._repair_recoverable(cmd, boats)
            if fixed is not None:
                out, fa, changes, plan = fixed
                return self._finish("repaired", reasons, changes, out, cmd if self.observe else out, fa,
                                    in_cyc, in_tr, record_input, t0, plan=plan if not self.observe else _COMPUTE)
            reasons.append("no repair found (scaling the offending amplitudes to 0 does not make the command safe "
                           "with a stop plan)")
        stop, sa, rest, done = self._next_stop(reasons)
        if self.observe:
            return self._finish("rejected", reasons, [], stop, cmd, sa, in_cyc, in_tr, record_input, t0)
        return self._finish("rejected", reasons, [], stop, stop, sa, in_cyc, in_tr, record_input, t0, plan=rest,
                            stop_done=done)

    def _no_plan_reason(self) -> str:
        return (f"no stop plan: no sequence of at most {self.stop_steps} proven commands ends with every amplitude "
                f"0 from the state this command leads to (under {self.transition} motors)")

    def _decide_uncertain(self, cmd, a, record_input, t0) -> Decision:
        """The first decision after a resume: pass only what is proven from every possible state."""
        in_cyc, in_tr = a.cyc[:, 1], a.tr[:, 1]
        reasons = self._failures(a)[0] if not a.safe else self._uncertain_failures(cmd[1], cmd[2])
        plan = None
        if not reasons:
            plan = self._plan_from(cmd)
            if plan is None:
                reasons = [self._no_plan_reason()]
        if not reasons:
            return self._finish("pass", [], [], cmd, cmd, a, in_cyc, in_tr, record_input, t0, plan=plan)
        reasons.append("no repair after a resume: releasing the stop plan proven from every possible state")
        stop, sa, rest, done = self._next_stop(reasons)
        return self._finish("rejected", reasons, [], stop, stop, sa, in_cyc, in_tr, record_input, t0, plan=rest,
                            stop_done=done)

    def check_trajectory(self, times: Sequence[float] | np.ndarray, angles: Sequence[Sequence[float]] | np.ndarray,
                         rate_bound: float, *, depth: int = 8) -> TrajectoryResult:
        """Prove a sampled trajectory (angles per boat at ``times``, motors within ``rate_bound`` rad/s) safe.

        See :func:`modboat_verify.runtime.trajectory.check_trajectory`; nothing is released.
        """
        return check_trajectory(self, times, angles, rate_bound, depth=depth)

    def safe_stop(self, reason: str, *, origin: str = "guard") -> Decision:
        """Release the next command of the stop plan on the guard's own initiative; verdict ``"stopped"``.

        Called by the watchdog, on a signal, at shutdown and at start-up; one
        call releases one cycle's command (``"stop plan k/n"`` in the reasons),
        so a caller stops the boats by calling it once per cycle until
        :attr:`at_rest`.  In observe mode the stop is decided and logged but
        not released (the state does not change).

        Examples
        --------
        >>> from modboat_verify import Lattice
        >>> Guard(Lattice.from_ascii("##")).safe_stop("operator").command["boats"][0]["amplitude"]
        0.0
        """
        if self._general is not None:
            return self._general.safe_stop(reason, origin=origin)
        t0 = time.perf_counter()
        reasons = [str(reason)]
        stop, a, rest, done = self._next_stop(reasons)
        nanp = np.full(len(self.pairs), math.nan)
        if self.observe:
            return self._finish("stopped", reasons, [], stop, None, a, nanp, nanp, None, t0, origin=str(origin))
        return self._finish("stopped", reasons, [], stop, stop, a, nanp, nanp, None, t0, origin=str(origin),
                            plan=rest, stop_done=done)

    def _advance(self, rel, plan, stop_done) -> None:
        """The state becomes ``rel``; ``plan`` is the stop plan from it (``_COMPUTE``: find one)."""
        self._prev = rel
        self._prev_boundary = self._boundary(rel[1], rel[2])
        self._uncertain = []  # what is released was proven from every possible state; it settles the state
        if plan is _COMPUTE:
            plan = self._plan_from(rel)
        self._stop_plan = plan
        self._stop_done = stop_done if rel[2].any() else 0

    def _finish(self, verdict, reasons, changes, out, rel, a, in_cyc, in_tr, record_input, t0,
                origin="controller", plan=None, stop_done=0) -> Decision:
        if plan is None and rel is not None:
            plan = _COMPUTE
        if plan is _COMPUTE and rel is not None:
            plan = self._plan_from(rel)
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
                rec = d.to_record()
                rec["motors"] = self._motors
                if rel is not None:
                    rec["stop_plan"] = None if plan is None else [Decision._as_dict(self._ids, t) for t in plan]
                if self.proofs and d._rel is not None:
                    rec["proof"] = guard_evidence(self, d._rel)
                    if plan is not None:
                        rec["stop_plan_proof"] = plan_evidence(self, d._rel, plan)
                self._limit_input(rec)
                if self.audit_log.last_write_s is not None:
                    rec["previous_write_s"] = self.audit_log.last_write_s  # see audit.summarize: latency_s
                rec["latency_s"] = time.perf_counter() - t0
                self.audit_log.write(rec)
                d.logged = True
            except AuditError as exc:
                d, plan, stop_done = self._unlogged_stop(d, exc, t0)
        self._cycle += 1
        if d._rel is not None:
            self._advance(d._rel, plan, stop_done)
        return d

    def _limit_input(self, rec: dict) -> None:
        """The input as received; for rejected commands beyond the rate limit, only its size and head."""
        received, self._received = getattr(self, "_received", None), None
        if received is not None:
            rec["input_received"] = received
        if rec.get("verdict") != "rejected" or rec.get("origin") != "controller":
            return
        now = time.monotonic()
        if now - self._full_since >= 1.0:
            self._full_since, self._full_count = now, 0
        self._full_count += 1
        if self._full_count <= REJECTED_FULL_RECORDS_PER_S:
            return
        text = received if received is not None else json.dumps(jsonable(rec.get("input")))
        rec["input"] = (f"<input not recorded: more than {REJECTED_FULL_RECORDS_PER_S} rejected commands this "
                        f"second; {len(text)} characters, beginning {text[:120]!r}>")
        rec.pop("input_received", None)

    def _next_stop(self, reasons: list):
        """The next command of the stored stop plan: ``(triple, assessment, plan after it, commands done)``.

        Appends ``"stop plan k/n: ..."`` to ``reasons``.  Only where no plan
        is proven from the present state (observe mode; a resume from a state
        no plan is proven from) is it the one-step stop on the previous
        centrelines, checked, with a reason that says so.
        """
        plan = self._stop_plan
        if not plan:
            period, prev_phi0, _ = self._prev
            stop = (period, prev_phi0.copy(), np.zeros(self._n))
            try:
                a = self._assess(stop[1], stop[2])
            except Exception as exc:  # noqa: BLE001 — never fail open: the plain stop is still the least motion
                reasons.append(f"no stop plan is proven from this state, and the one-step stop could not be "
                               f"checked ({type(exc).__name__}: {exc}); released unproven")
                return stop, None, _COMPUTE, 0
            unsure = self._uncertain_failures(stop[1], stop[2]) if a.safe else []
            if a.safe and not unsure:
                reasons.append("no stop plan is stored for this state; the one-step stop is proven and released")
            elif a.safe:
                reasons.append("no stop plan is proven from every state the boats may be in; the one-step stop is "
                               "released UNPROVEN from one of them: " + unsure[0])
            else:
                r, _ = self._failures(a)
                reasons.append("no stop plan is proven from this state; the one-step stop is released UNPROVEN: "
                               + "; ".join(r[:2]))
            return stop, a, _COMPUTE, 0
        stop = plan[0]
        k, n = self._stop_done + 1, self._stop_done + len(plan)
        a = self._assess(stop[1], stop[2])  # for the reported clearances; proven when the plan was made
        amps = ", ".join(f"{x:.3f}" for x in stop[2].tolist())
        if not np.any(self._prev[2]):
            what = "hold: every boat already at amplitude 0"
        elif k == n:
            what = "every boat to amplitude 0"
        else:
            what = f"amplitudes [{amps}] rad"
        reasons.append(f"stop plan {k}/{n} released ({what})")
        rest = plan[1:] or [(stop[0], stop[1], stop[2])]
        return stop, a, rest, k

    def _unlogged_stop(self, d: Decision, exc: Exception, t0):
        """The record could not be written: only the stop plan's next command may go out without one."""
        reasons = list(d.reasons) + [f"audit record not written ({exc}); releasing the stop plan instead"]
        # the state has not advanced: a decision that was itself a stop goes out as the same command
        stop, a, rest, done = self._next_stop(reasons)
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
            rec = s.to_record(latency_s=time.perf_counter() - t0)
            rec["stop_plan"] = None if rest is _COMPUTE or rest is None else \
                [Decision._as_dict(self._ids, t) for t in rest]
            self.audit_log.write_or_defer(rec)
        except Exception:  # noqa: BLE001 — a closed log: the stop still goes out
            pass
        return s, rest, done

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
