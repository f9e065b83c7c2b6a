"""What an obligation returns: its result, its findings, and the checks and witnesses every obligation shares."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..kernel.clearance import kernel_error_bound, signed_clearance
from ..model.design import TailDesign

__all__ = ['Finding', 'ObligationResult', 'OBLIGATION_IDS']

OBLIGATION_IDS = ("H", "V", "A", "B", "D", "K", "X", "R")
PAPER_GAMMA_MAX = 1.9  # App. B: "a collision occurs at gamma_max ~ 1.9"
_PI = math.pi


# ---------------------------------------------------------------------- result types
@dataclasses.dataclass(frozen=True)
class Finding:
    """Something the paper does not state, with the data that shows it.

    Attributes
    ----------
    id : str
        The obligation it belongs to (``"K"``, ``"X"``, ...).
    message : str
        One or two sentences in plain words.
    data : dict
        JSON-ready evidence (SI units, the unit in each key): a counterexample
        with configuration, commands, angles and clearance where there is one.
    """

    id: str
    message: str
    data: dict = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"id": self.id, "message": self.message, **self.data}


@dataclasses.dataclass(frozen=True)
class ObligationResult:
    """The outcome of one proof obligation.

    Attributes
    ----------
    id : str
        One of :data:`OBLIGATION_IDS`.
    claim : str
        The claim in our words.
    holds : bool
        Whether the claim holds for this design (and margin).
    safety : bool
        True when a failure means the design is unsafe under the declared
        assumptions (H, V, A, B, D, X); False for claims about consistency or
        an alternative assumption (K, R), whose failures are findings only.
    proven : bool
        True when ``holds`` is established for the continuum (region checks);
        False when it rests on samples (A) or on arithmetic over tables (K).
    min_clearance_m : float or None
        Certified lower bound of the least clearance over the obligation's
        regions (the true clearance is at least this everywhere), m.
    least_found_m : float or None
        Least clearance the kernel found at a point of those regions, m.
    witness : dict or None
        Where ``least_found_m`` occurs (pair kind, angles, the motion it
        belongs to, kernel and shapely-reference clearance there).
    method : str
    bound : dict
        What makes the result a proof: Lipschitz constant (m/rad), kernel
        error bound (m), refinement tolerance (m), margin and margin left (m).
    details : dict
        Per-region or per-value results.
    findings : tuple of Finding
    seconds : float
    """

    id: str
    claim: str
    holds: bool
    safety: bool
    proven: bool
    min_clearance_m: float | None
    least_found_m: float | None
    witness: dict | None
    method: str
    bound: dict
    details: dict
    findings: tuple[Finding, ...] = ()
    seconds: float = 0.0

    def to_dict(self, *, timings: bool = True) -> dict:
        out = {
            "id": self.id,
            "claim": self.claim,
            "holds": self.holds,
            "safety": self.safety,
            "proven": self.proven,
            "min_clearance_m": _num(self.min_clearance_m),
            "least_found_m": _num(self.least_found_m),
            "witness": self.witness,
            "method": self.method,
            "bound": self.bound,
            "details": self.details,
            "findings": [f.to_dict() for f in self.findings],
        }
        if timings:
            out["seconds"] = round(self.seconds, 3)
        return out


def _num(v):
    """JSON-safe float: None for None/nan, floats otherwise (inf as a string)."""
    if v is None:
        return None
    v = float(v)
    if math.isnan(v):
        return None
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


# ---------------------------------------------------------------------- small helpers
def _check_tol(tol) -> float:
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0 or math.isnan(tol):
        raise ValueError(f"tol={tol!r} must be a positive length in m")
    return float(tol)


def _check_amax(design: TailDesign, a_max) -> float:
    if a_max is None:
        return design.amplitude_max
    if isinstance(a_max, bool) or not isinstance(a_max, (int, float)) or not 0 < a_max <= _PI:
        raise ValueError(f"a_max={a_max!r} must be an amplitude in (0, pi] rad")
    return float(a_max)


def _check_ratio(ratio) -> float:
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float, np.floating)):
        raise ValueError(f"ratio={ratio!r} must be a positive number (rear / front amplitude)")
    r = float(ratio)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"ratio={r!r} must be a positive finite number (rear / front amplitude)")
    return r


def _bound(design: TailDesign, margin: float, tol: float, lower: float | None) -> dict:
    left = None if lower is None or not math.isfinite(lower) else lower - margin
    return {
        "lipschitz_m_per_rad": design.r_max,
        "kernel_error_m": kernel_error_bound(design),
        "tol_m": tol if math.isfinite(tol) else None,
        "margin_m": margin,
        "margin_left_m": left,
        "statement": (
            "the true clearance is >= min_clearance_m at every angle pair of every region: kernel samples "
            "minus kernel_error_m minus lipschitz_m_per_rad times the L1 angle distance to a sample"
        ),
    }


def _reference(design: TailDesign, kind: str, a: float, b: float) -> float | None:
    """Shapely-reference clearance at a witness (None if shapely is unavailable)."""
    try:
        from ..kernel.reference import reference_clearance
    except ImportError:  # pragma: no cover - shapely is a dependency
        return None
    return float(reference_clearance(design, kind, a, b))


def _witness(design: TailDesign, kind: str, res, label: str, extra: dict | None = None, *, reference: bool = True) -> dict:
    a, b = res.witness
    w = {
        "pair": kind,
        "region": label,
        "phi_a_rad": float(a),
        "phi_b_rad": float(b),
        "clearance_m": float(signed_clearance(design, kind, a, b)),
    }
    if reference:
        w["clearance_reference_m"] = _reference(design, kind, a, b)
    if extra:
        w.update(extra)
    return w
