"""The guard's answer to one cycle's command."""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence

import numpy as np

from ..kernel import _region
from ..model.command import CycleCommand

__all__ = ['Decision', 'VERDICTS', 'MODES']

#: verdicts of :meth:`Guard.check`, plus ``"stopped"`` for stops the guard originates (:meth:`Guard.safe_stop`)
VERDICTS = ("pass", "repaired", "rejected", "stopped")
MODES = ("reject", "repair")

_SAFE = _region.SAFE
_UNSAFE = _region.UNSAFE
_MAX_REASONS = 8  # failing regions listed by name; the rest are counted

#: a command as the guard holds it: ``(period_s, phi0, amplitude)``, the arrays in lattice order
_Triple = tuple[float, np.ndarray, np.ndarray]


class Decision:
    """The guard's answer to one cycle's command.

    Attributes
    ----------
    verdict : {"pass", "repaired", "rejected", "stopped"}
    command : dict
        What may be sent, in the command's dict form (boats in lattice order).
    released : dict or None
        What the guard's state advanced with: ``command``, except in observe
        mode, where it is the controller's own command (None if it did not parse).
    reasons : tuple of str
        Why the verdict, precise and human-readable (empty for a clean pass).
    changes : tuple of str
        For ``repaired``: what was changed, boat by boat.
    pairs : tuple of (str, int, int)
        The lattice's neighbour pairs; the clearance arrays follow this order.
    cycle_clearance_m, transition_clearance_m : ndarray (P,), m
        Per pair, for ``command``: over the whole cycle, and over the jump from
        the previous cycle's boundary.  A certified lower bound where the pair
        is safe; where it is not, the clearance at the witness found.
    input_cycle_clearance_m, input_transition_clearance_m : ndarray (P,), m
        The same for the command as submitted (NaN when it was malformed).
    check_time_s : float, s
        Wall time of the decision (not including the audit write).
    cycle : int
        1 for the first decision of this guard, then 2, 3, ...
    logged : bool or None
        True when the audit record was written, None without an audit log,
        False when writing failed (the decision is then a safe stop).
    observe : bool
    input : object
        The command as submitted (dict form if it was a CycleCommand).
    """

    __slots__ = (
        "verdict", "reasons", "changes", "pairs", "cycle_clearance_m", "transition_clearance_m",
        "input_cycle_clearance_m", "input_transition_clearance_m", "check_time_s", "cycle", "logged",
        "observe", "input", "_out", "_rel", "_ids", "_cmd_dict", "_rel_dict", "origin",
    )

    def __init__(self, *, verdict: str, reasons: Iterable[str], changes: Iterable[str],
                 pairs: Sequence[tuple[str, int, int]], ids: Sequence[int], out: _Triple, rel: _Triple | None,
                 cycle_clear: np.ndarray, trans_clear: np.ndarray, in_cycle: np.ndarray, in_trans: np.ndarray,
                 check_time_s: float, cycle: int, observe: bool, input: object, origin: str = "controller") -> None:
        self.verdict = verdict
        self.reasons = tuple(reasons)
        self.changes = tuple(changes)
        self.pairs = pairs
        self._ids = ids
        self._out = out  # (period_s, phi0 array, amplitude array) in lattice order
        self._rel = rel  # same, or None
        self.cycle_clearance_m = cycle_clear
        self.transition_clearance_m = trans_clear
        self.input_cycle_clearance_m = in_cycle
        self.input_transition_clearance_m = in_trans
        self.check_time_s = check_time_s
        self.cycle = cycle
        self.observe = observe
        self.input = input
        self.logged: bool | None = None
        self.origin = origin
        self._cmd_dict: dict | None = None
        self._rel_dict: dict | None = None

    @staticmethod
    def _as_dict(ids, triple) -> dict:
        period, phi0, amp = triple
        return {
            "period_s": period,
            "boats": [{"id": i, "phi0": p, "amplitude": a} for i, p, a in zip(ids, phi0.tolist(), amp.tolist())],
        }

    @property
    def command(self) -> dict:
        if self._cmd_dict is None:
            self._cmd_dict = self._as_dict(self._ids, self._out)
        return self._cmd_dict

    @property
    def released(self) -> dict | None:
        if self._rel is None:
            return None
        if self._rel is self._out:
            return self.command
        if self._rel_dict is None:
            self._rel_dict = self._as_dict(self._ids, self._rel)
        return self._rel_dict

    @property
    def released_command(self) -> CycleCommand | None:
        """:attr:`released` as a :class:`~modboat_verify.command.CycleCommand` (None if nothing)."""
        if self._rel is None:
            return None
        period, phi0, amp = self._rel
        return CycleCommand.from_arrays(self._ids, phi0.tolist(), amp.tolist(), period)

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    @staticmethod
    def _least(values, pairs):
        vals = values.tolist()
        best, k = math.inf, -1
        for i, v in enumerate(vals):
            if v < best:  # NaN never compares below
                best, k = v, i
        if k < 0:
            return math.nan, None
        return best, list(pairs[k])

    def least_clearance(self) -> dict:
        """Least clearance over all pairs, for ``command`` and for the input.

        Returns
        -------
        dict
            ``cycle_m``, ``cycle_pair``, ``transition_m``, ``transition_pair``
            (what may be sent) and ``input_m``, ``input_pair`` (the least of
            the submitted command's cycle and jump; NaN when malformed).
        """
        c, cp = self._least(self.cycle_clearance_m, self.pairs)
        t, tp = self._least(self.transition_clearance_m, self.pairs)
        if self.input_cycle_clearance_m is self.cycle_clearance_m:
            i, ip = (c, cp) if c <= t else (t, tp)
        else:
            i, ip = self._least(np.fmin(self.input_cycle_clearance_m, self.input_transition_clearance_m), self.pairs)
        return {"cycle_m": c, "cycle_pair": cp, "transition_m": t, "transition_pair": tp, "input_m": i, "input_pair": ip}

    def clearances(self) -> dict:
        """Per pair ``(kind, id_a, id_b)``: ``{"cycle_m": ..., "transition_m": ...}`` for ``command``."""
        c = self.cycle_clearance_m.tolist()
        t = self.transition_clearance_m.tolist()
        return {p: {"cycle_m": c[k], "transition_m": t[k]} for k, p in enumerate(self.pairs)}

    def to_record(self, latency_s: float | None = None) -> dict:
        """The audit-log record of this decision (see :mod:`modboat_verify.audit`).

        The input is recorded as received; if it holds NaN or other values JSON
        cannot carry, :meth:`AuditLog.write` records them as ``null`` / ``repr``.
        """
        least = self.least_clearance()
        rec = {
            "type": "decision",
            "cycle": self.cycle,
            "time_unix_s": time.time(),
            "origin": self.origin,
            "verdict": self.verdict,
            "observe": self.observe,
            "input": self.input,
            "output": self.command,
            "released": self.released if self._rel is not self._out else "output",
            "reasons": list(self.reasons),
            "changes": list(self.changes),
            "least_cycle_clearance_m": least["cycle_m"],
            "least_cycle_pair": least["cycle_pair"],
            "least_transition_clearance_m": least["transition_m"],
            "least_transition_pair": least["transition_pair"],
            "least_input_clearance_m": least["input_m"],
            "least_input_pair": least["input_pair"],
            "check_time_s": self.check_time_s,
        }
        if latency_s is not None:
            rec["latency_s"] = latency_s
        for k in ("least_cycle_clearance_m", "least_transition_clearance_m", "least_input_clearance_m"):
            if not math.isfinite(rec[k]):
                rec[k] = None  # JSON has no NaN; a non-finite input is made plain by AuditLog.write
        return rec

    def __repr__(self) -> str:
        why = f", reasons={list(self.reasons[:2])!r}" if self.reasons else ""
        return f"Decision(cycle={self.cycle}, verdict={self.verdict!r}{why}, check_time_s={self.check_time_s:.2e})"
