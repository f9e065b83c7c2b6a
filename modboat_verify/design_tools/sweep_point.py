"""One point of a design-space sweep: the obligations of one design, proved as certify proves them, cheaply.

A sweep checks hundreds of designs, each once, so what ``certify`` spends to
make one design fast to query many times (a 1024 x 1024 clearance field per
pair kind, about a million kernel evaluations) is mostly waste there.  A sweep
point checks the same regions with the same branch and bound
(:func:`~modboat_verify.proof.regions._check_regions` over
:func:`~modboat_verify.kernel.checker.region_min`), changed in three ways
that keep every ``safe`` a proof:

- the search starts from a :data:`SWEEP_FIELD_N` x :data:`SWEEP_FIELD_N`
  field (65,536 evaluations instead of about a million); a coarser field only
  means the search refines further before it decides, and every cell bound
  still carries the kernel error bound and the Lipschitz allowance
  ``r_max * h``;
- claim X is checked under the sweep's motor model only (``certify`` also
  reports the other two);
- the point has a budget of kernel evaluations (:data:`POINT_EVALUATIONS`,
  shared by its regions in the order H, V, D, X).  A region met after the
  budget is spent is not searched and a region whose search runs out of it
  is not decided: the obligation is then ``undecided``, and so is the point
  unless another obligation has a witness.  A budget never gives ``safe``:
  ``region_min`` says ``safe`` only when its lower bound exceeds the margin
  over boxes that cover the whole region.

Claim B (``gamma_max``) is a bisection of its own (:func:`~modboat_verify.proof.gamma.obligation_b`):
it runs as in ``certify``, bounded by its precision and its per-step budget,
not by the point's budget.
"""

from __future__ import annotations

import contextlib
import math
import os

from ..errors import DesignError
from ..kernel.checker import diagonal_bound
from ..kernel.clearance import signed_clearance
from ..model.design import TailDesign
from .parameters import apply_parameters
from ..proof.regions import (
    EvaluationBudget,
    _check_regions,
    _hull,
    _ratio_cases,
    column_regions,
    horizontal_regions,
    transition_regions,
)
from ..proof.results import _PI

__all__ = ["evaluate_point", "SWEEP_FIELD_N", "POINT_EVALUATIONS", "REGION_EVALUATIONS", "POINT_OBLIGATIONS"]

POINT_OBLIGATIONS = ("H", "V", "D", "X", "B")
#: nodes per axis of the clearance field a sweep point's searches start from
SWEEP_FIELD_N = 256
#: default budget of kernel evaluations per point, over all its regions (the field's own 65,536 not counted)
POINT_EVALUATIONS = 4_000_000
#: at most this many per region (as in certify)
REGION_EVALUATIONS = 400_000
#: each region is searched with this cap first, and with REGION_EVALUATIONS only if that did not decide it
FIRST_EVALUATIONS = 40_000


def _row(design: TailDesign, holds: bool, lb: float, worst, results, margin: float) -> dict:
    """An obligation's row: holds / undecided, the certified lower bound, the least value found, a witness."""
    statuses = [res.status for _, res in results]
    failed = "unsafe" in statuses
    row = {"holds": bool(holds)}
    if not holds and not failed:
        row["undecided"] = True
    if math.isfinite(lb):
        row["lower_bound_m"] = float(lb)
        row["margin_left_m"] = float(lb) - margin
    reg, res = worst
    if math.isfinite(res.least_found):
        row["least_found_m"] = float(res.least_found)
    if failed:
        kind = reg["pair"]
        row["witness"] = {"pair": kind, "phi_a_rad": float(res.witness[0]), "phi_b_rad": float(res.witness[1])}
        row["witness"]["clearance_m"] = float(signed_clearance(design, kind, *res.witness))
        row["witness"]["region"] = reg["label"]
    return row


def _combine(parts):
    """Join (holds, lb, worst, results) of several checks of one obligation; each result tagged with its kind."""
    holds = all(p[0] for p in parts)
    lb = min(p[1] for p in parts)
    worst = min((p[2] for p in parts), key=lambda t: t[1].least_found)
    results = [r for p in parts for r in p[3]]
    return holds, lb, worst, results


def _has_witness(part) -> bool:
    return any(res.status == "unsafe" for _, res in part[3])


def _tagged(kind: str, regions: list[dict]) -> list[dict]:
    return [{**r, "pair": kind} for r in regions]


def check_obligation(oid: str, design: TailDesign, *, margin: float, tol: float, transition: str,
                     budget: EvaluationBudget, field_n: int = SWEEP_FIELD_N, memo: dict | None = None,
                     decide_only: bool = False) -> dict:
    """One obligation (H, V, D or X) of one design, as a sweep point checks it; see the module docstring.

    ``memo`` (a dict kept for one design) shares searches of identical regions
    between obligations; ``decide_only`` answers holds / fails / undecided
    only (searches stop at the first witness, no bounds are tightened: what
    the hints need).
    """
    if decide_only:
        tol = math.inf
    kw = {"margin": margin, "tol": tol, "field_n": field_n, "budget": budget, "max_evaluations": REGION_EVALUATIONS,
          "memo": memo, "first_evaluations": FIRST_EVALUATIONS, "stop_at_witness": decide_only}
    if oid == "H":
        parts = [_check_regions(design, "horizontal", _tagged("horizontal", horizontal_regions(design)), **kw)]
    elif oid == "V":
        parts = []
        for case in _ratio_cases(design):
            regs = column_regions(design, case["ratio"], phi0=0.0) + column_regions(design, case["ratio"], phi0=_PI)
            parts.append(_check_regions(design, "vertical", _tagged("vertical", regs), **kw))
            if decide_only and _has_witness(parts[-1]):
                break
    elif oid == "X":
        kw["tol"] = max(tol, 1e-5)  # as certify's X
        parts = []
        for kind, ratio in [("horizontal", 1.0)] + [("vertical", c["ratio"]) for c in _ratio_cases(design)]:
            regs = transition_regions(design, kind=kind, transition=transition, ratio=ratio)
            parts.append(_check_regions(design, kind, _tagged(kind, regs), **kw))
            if decide_only and _has_witness(parts[-1]):
                break
    elif oid == "D":
        db = diagonal_bound(design, margin=margin)
        if db["holds"]:
            # each outline lies in its disc of radius r_max: exact, no search
            return {"holds": True, "lower_bound_m": db["bound_m"], "margin_left_m": db["bound_m"] - margin,
                    "method": "bound"}
        square = [{"label": "all angles [-pi, pi]^2",
                   "vertices": _hull([(-_PI, -_PI), (_PI, -_PI), (_PI, _PI), (-_PI, _PI)])}]
        parts = [_check_regions(design, kind, _tagged(kind, square), **{**kw, "max_evaluations": 1_000_000})
                 for kind in ("diagonal-right", "diagonal-left")]
    else:
        raise ValueError(f"obligation {oid!r}: a sweep point checks H, V, D, X (and B)")
    holds, lb, worst, results = _combine(parts)
    return _row(design, holds, lb, worst, results, margin)


def _b_row(design: TailDesign, margin: float) -> dict:
    from ..proof.gamma import obligation_b

    res = obligation_b(design, margin=margin, precision=1e-4)
    row = {"holds": bool(res.holds)}
    if res.min_clearance_m is not None and math.isfinite(res.min_clearance_m):
        row["lower_bound_m"] = float(res.min_clearance_m)
        row["margin_left_m"] = float(res.min_clearance_m) - margin
    if res.least_found_m is not None and math.isfinite(res.least_found_m):
        row["least_found_m"] = float(res.least_found_m)
    if not res.holds and res.witness and "phi_a_rad" in res.witness:
        row["witness"] = {k: res.witness[k] for k in ("pair", "phi_a_rad", "phi_b_rad") if k in res.witness}
    g = res.details["gamma_max"]
    row["gamma_max_capped"] = g["capped"]
    row["gamma_max_uncapped"] = g["uncapped"]
    row["largest_ratio_in_use"] = float(res.details["largest_ratio_in_use"])
    return row


@contextlib.contextmanager
def _no_disk_cache():
    """Each sweep point is a new design: keep its clearance fields in memory, not in the disk cache."""
    old = os.environ.get("MODBOAT_VERIFY_CACHE")
    os.environ["MODBOAT_VERIFY_CACHE"] = ""
    try:
        yield
    finally:
        if old is None:
            del os.environ["MODBOAT_VERIFY_CACHE"]
        else:
            os.environ["MODBOAT_VERIFY_CACHE"] = old


def evaluate_point(task: dict) -> dict:
    """Check one grid point: the design with the point's parameter values, each chosen obligation.

    Parameters
    ----------
    task : dict
        ``design`` (design-file sections), ``name``, ``margin_m``, ``values``
        (parameter -> value), ``obligations``, ``tol_m``, ``transition``;
        optionally ``max_evaluations`` (the point's budget, default
        :data:`POINT_EVALUATIONS`), ``field_n`` (default :data:`SWEEP_FIELD_N`)
        and ``decide_only`` (verdicts only: searches stop at the first
        witness and bounds are not tightened; what hints need).

    Returns
    -------
    dict
        ``values``, ``verdict`` (``safe``: every obligation proved;
        ``unsafe``: one has a witness, a point where the kernel finds clearance
        <= margin; ``undecided``: none has a witness but one was not proved
        within the budget; ``invalid``: the values make no admissible design),
        ``reason`` (for ``invalid``), ``least_margin_m`` (the least certified
        lower bound of the clearance minus the margin, over the obligations
        with a finite one; None for ``invalid``), ``failed`` (ids with a
        witness), ``undecided`` (ids not decided), ``evaluations`` (kernel
        evaluations spent from the budget) and ``obligations`` (per id:
        ``holds``, ``undecided`` when so, ``lower_bound_m``, ``least_found_m``,
        ``margin_left_m``, ``witness``).  No timings: the same inputs give
        the same dict on every machine.
    """
    base = TailDesign.from_dict(task["design"], name=task.get("name", "custom"))
    values = {k: float(v) for k, v in task["values"].items()}
    out = {"values": values}
    try:
        design, margin = apply_parameters(base, float(task["margin_m"]), values)
    except DesignError as exc:
        return {**out, "verdict": "invalid", "reason": str(exc), "least_margin_m": None, "failed": [],
                "undecided": [], "evaluations": 0, "obligations": {}}
    budget = EvaluationBudget(int(task.get("max_evaluations", POINT_EVALUATIONS)))
    field_n = int(task.get("field_n", SWEEP_FIELD_N))
    tol = float(task["tol_m"])
    decide_only = bool(task.get("decide_only", False))
    rows = {}
    memo: dict = {}
    with _no_disk_cache():
        for oid in task["obligations"]:
            if oid == "B":
                rows[oid] = _b_row(design, margin)
            else:
                rows[oid] = check_obligation(oid, design, margin=margin, tol=tol, transition=task["transition"],
                                             budget=budget, field_n=field_n, memo=memo,
                                             decide_only=decide_only)
    left = [r["margin_left_m"] for r in rows.values() if "margin_left_m" in r]
    undecided = [o for o, r in rows.items() if r.get("undecided")]
    failed = [o for o, r in rows.items() if not r["holds"] and not r.get("undecided")]
    verdict = "unsafe" if failed else "undecided" if undecided else "safe"
    return {**out, "verdict": verdict, "reason": None, "least_margin_m": min(left) if left else None,
            "failed": failed, "undecided": undecided, "evaluations": budget.spent, "obligations": rows}
