"""Hints: what to change when an obligation fails or holds with little margin.

For each such obligation and each parameter that matters to it, the nearest
value along that parameter (others held as designed) at which the verdict
changes is found with the same rigorous checker as the certificate: a scan
outwards from the design's value in both directions, then bisection between
the last value with the design's verdict and the first with the other one.
Both ends of each bracket are checked, so a hint says "H holds at r_p =
0.0153 m and fails at 0.0154 m"; it does not claim the verdict for values it
did not check.

Each value tried is one design checked as a sweep point checks it
(:mod:`.sweep_point`), for its verdict only: searches stop at the first
witness, within a budget of :data:`HINT_EVALUATIONS` kernel evaluations per
value (a value the budget does not decide is neither side of a bracket).
The search as a whole may have a time budget (``seconds``): the values
nearest the design are tried first, no value is started once it is spent (a
value already started is finished, at most :data:`HINT_EVALUATIONS`
evaluations), a search cut short says so, and a bracket found but not
bisected to its tolerance is reported at the width reached, both ends
checked.
"""

from __future__ import annotations

import math
import time

from ..model.design import TailDesign
from ..proof.executor import Executor, SerialExecutor
from .parameters import admissible_range, check_parameter, parameter_value
from .sweep import DEFAULT_BOUNDARY_TOL
from .sweep_point import evaluate_point

__all__ = ["design_hints", "HINT_OBLIGATIONS", "HINT_EVALUATIONS", "format_hint"]

HINT_OBLIGATIONS = ("H", "V", "D", "X", "B")
#: kernel evaluations per value tried (a design whose clearance sits at the margin over a whole region,
#: such as the round tail r_p = 0 at margin 0, is undecided after it rather than searched for ever)
HINT_EVALUATIONS = 500_000
_SCAN = (1 / 16, 1 / 4, 1.0)  # scan distances as fractions of the way to the admissible bound


def _parameters_for(oid: str, design: TailDesign) -> list[str]:
    if design.profile == "tent":
        shape = ["r_p", "theta_w"]
    else:
        tip = max(range(len(design.knots)), key=lambda i: design.knots[i][1])
        shape = [f"knot[{tip}].r"]
    if oid == "D":
        return shape + ["r_t"]
    out = shape + ["A_max"]
    if oid in ("V", "B"):
        out += [f"gamma({k})" for k in range(2, len(design.gamma) + 1)]
    return out


def _needs_hint(res, margin: float, small: float) -> bool:
    if not res.holds:
        return True
    return res.min_clearance_m is not None and math.isfinite(res.min_clearance_m) and \
        res.min_clearance_m - margin < small


def _candidates(design: TailDesign, margin: float, p: str) -> list[tuple[int, float]]:
    """The scan's values of one parameter, each with its rank (0: the nearest step of :data:`_SCAN`)."""
    v0 = parameter_value(design, margin, p)
    lo, hi, _ = admissible_range(design, p)
    out = []
    for bound in (lo, hi):
        if math.isinf(bound):
            bound = v0 + math.copysign(max(abs(v0), 1e-3), bound)
        span = bound - v0
        for rank, f in enumerate(_SCAN):
            # stop short of an open bound: the design there is degenerate, not merely different
            v = v0 + span * f * (1.0 - 1e-6 if f == 1.0 else 1.0)
            if v != v0:
                out.append((rank, v))
    return out


def _task(design, margin, oids, transition, tol, values) -> dict:
    return {"design": design.to_sections(), "name": design.name, "margin_m": margin, "values": values,
            "obligations": list(oids), "tol_m": tol, "transition": transition, "decide_only": True,
            "max_evaluations": HINT_EVALUATIONS}


def _holds(point: dict | None, oid: str) -> bool | None:
    """The obligation's verdict at a value tried; None: not tried, not a design, or not decided."""
    if point is None or point["verdict"] == "invalid":
        return None
    row = point["obligations"][oid]
    if row.get("undecided"):
        return None
    return bool(row["holds"])


def design_hints(design: TailDesign, results: dict, *, margin: float = 0.0, transition: str = "synchronized",
                 small_margin: float = 1e-3, tol: float = 1e-5, executor: Executor | None = None,
                 parameters=None, seconds: float | None = None) -> list[dict]:
    """Hints for every obligation of ``results`` that fails or holds with less than ``small_margin`` left.

    Parameters
    ----------
    design : TailDesign
    results : dict
        Obligation id -> ObligationResult (as certify computed them).
    margin : float, m
    transition : str
    small_margin : float, m
        An obligation that holds with less margin left than this gets hints too.
    tol : float, m
        Region-check tolerance of the checks behind the hints.
    executor : Executor, optional
        Where the checks run (default this process).
    parameters : sequence of str, optional
        Only these parameters (default: those that matter to each obligation:
        the tail's shape, A_max, gamma(k) for V and B, r_t for D).
    seconds : float, optional
        Time budget of the search (None: search to the end).  No new value is
        tried once it is spent; what was found so far is reported, and each
        hint says whether the budget cut it short (``cut_short``).

    Returns
    -------
    list of dict
        Per obligation and parameter: ``obligation``, ``parameter``, ``unit``,
        ``value`` (as designed), ``holds`` (as designed), ``checked_values``,
        ``cut_short``, and, where a change of verdict was found,
        ``holds_at``, ``fails_at``, ``tolerance`` (the bracket's width when
        the budget stopped it sooner), ``direction`` (``"<="``, ``">="``) and
        ``message``; margin hints have ``parameter = "margin"`` and
        ``largest_margin_m``; a claim X that fails under the declared motor
        model but holds under another has ``parameter = "motors"`` and
        ``holds_with``.
    """
    if seconds is not None and (isinstance(seconds, bool) or not isinstance(seconds, (int, float))
                                or not seconds >= 0):
        raise ValueError(f"seconds={seconds!r} must be a time budget >= 0 (s), or None for none")
    deadline = None if seconds is None or math.isinf(seconds) else time.monotonic() + float(seconds)
    ex = executor or SerialExecutor()
    todo = [(oid, r) for oid, r in results.items() if oid in HINT_OBLIGATIONS and _needs_hint(r, margin, small_margin)]
    hints: list[dict] = []
    for oid, res in todo:
        if res.min_clearance_m is not None and math.isfinite(res.min_clearance_m):
            if res.holds:
                spare = res.min_clearance_m * 1000
                msg = (f"{oid} holds with {spare:.3f} mm to spare (its certified least clearance): a required "
                       f"margin (--margin-mm) up to {spare:.3f} mm keeps the proof, a larger one does not")
            else:
                found = res.least_found_m * 1000
                gap = (f"the tails overlap by {-found:.3f} mm" if found < 0 else
                       f"the tails come within {found:.3f} mm, inside the {margin * 1000:g} mm margin")
                msg = (f"{oid} fails as designed ({gap} at the witness), so no margin makes it hold: the "
                       "design must change (the hints below say which change would)")
            hints.append({"obligation": oid, "parameter": "margin", "unit": "m", "holds": bool(res.holds),
                          "largest_margin_m": float(res.min_clearance_m) if res.holds else None, "message": msg})
        if oid == "X" and not res.holds:
            hints.extend(_motor_hint(res, transition))
    # one search per parameter: every obligation that needs a hint is checked at each value tried, so the
    # obligations that share a boundary (X contains H's regions) share its checks
    by_param: dict[str, list[str]] = {}
    for oid, _res in todo:
        for p in _parameters_for(oid, design):
            if parameters is not None and p not in parameters:
                continue
            by_param.setdefault(p, []).append(oid)
    cache: dict[tuple[str, float], dict] = {}
    out_of_time = [False]

    def run(requests) -> bool:
        """Check (parameter, value) pairs not yet checked, a few at a time, while the time budget lasts."""
        new = list(dict.fromkeys(r for r in requests if r not in cache))
        step = max(1, int(getattr(ex, "workers", 1)))
        for i in range(0, len(new), step):
            if deadline is not None and time.monotonic() >= deadline:
                out_of_time[0] = True
                return False
            chunk = new[i:i + step]
            pts = ex.map(evaluate_point, [_task(design, margin, by_param[p], transition, tol, {p: v}) for p, v in chunk])
            cache.update(zip(chunk, pts))
        return True

    ranked = {p: _candidates(design, margin, p) for p in by_param}
    cands = {p: [v for _rank, v in rv] for p, rv in ranked.items()}
    # nearest values first, every parameter in turn, so a search cut short has looked near the design everywhere
    run([(p, v) for rank in range(len(_SCAN)) for p, rv in ranked.items() for r, v in rv if r == rank])
    brackets = []
    for p, oids in by_param.items():
        v0 = parameter_value(design, margin, p)
        for oid in oids:
            h0 = bool(results[oid].holds)
            scan = [(v, _holds(cache[(p, v)], oid)) for v in cands[p] if (p, v) in cache]
            b_open = [v for v in cands[p] if (p, v) in cache and cache[(p, v)]["verdict"] != "invalid"
                      and _holds(cache[(p, v)], oid) is None]
            b = {"obligation": oid, "parameter": p, "value": v0, "holds": h0, "scan": scan, "found": False,
                 "cut_short": len(scan) < len(cands[p]), "undecided": b_open}
            brackets.append(b)
            flips = [(abs(v - v0), v) for v, h in scan if h is not None and h != h0]
            if not flips:
                continue
            far = min(flips)[1]
            # the farthest checked value short of it, on its side, with the design's verdict (else the design)
            same = [v for v, h in scan if h == h0 and (v - v0) * (far - v0) > 0 and abs(v - v0) < abs(far - v0)]
            near = max(same, key=lambda v: abs(v - v0)) if same else v0
            # a hint needs about four significant digits, not the sweep's boundary precision
            tol_p = max(DEFAULT_BOUNDARY_TOL[check_parameter(p).unit], 1e-3 * abs(v0))
            b.update(found=True, same=near, other=far, tol=tol_p)
    while True:
        active = [b for b in brackets if b["found"] and not b.get("stuck") and abs(b["other"] - b["same"]) > b["tol"]
                  and 0.5 * (b["same"] + b["other"]) not in (b["same"], b["other"])]
        if not active:
            break
        if not run([(b["parameter"], 0.5 * (b["same"] + b["other"])) for b in active]):
            for b in active:
                b["cut_short"] = True
            break
        for b in active:
            m = 0.5 * (b["same"] + b["other"])
            # the admissible values of one parameter form an interval, so every midpoint is a design
            h = _holds(cache[(b["parameter"], m)], b["obligation"])
            if h is None:
                b["stuck"] = m  # not decided within its budget: the bracket stays as checked
            elif h == b["holds"]:
                b["same"] = m
            else:
                b["other"] = m
    rows = [_hint_row(design, b, seconds if out_of_time[0] else None) for b in brackets]
    _others_at_repairs(design, results, margin, transition, tol, ex, brackets, rows, cache, by_param, deadline)
    hints.extend(rows)
    return hints


def _others_at_repairs(design, results, margin, transition, tol, ex, brackets, rows, cache, by_param,
                       deadline) -> None:
    """For each hint that makes a failing claim hold: do the other failing claims hold at that value too?

    A change of one parameter that repairs one claim can leave another failing
    (a search over two parameters where one is not enough); the hint says so
    in the same sentence, from a check of those claims at the hint's value.
    """
    failing = [oid for oid, r in results.items() if oid in HINT_OBLIGATIONS and not r.holds]
    for b, row in zip(brackets, rows):
        if not b.get("found") or b["holds"]:
            continue
        p, value = b["parameter"], row["holds_at"]
        others = [o for o in failing if o != b["obligation"]]
        if not others:
            continue
        point = cache.get((p, value))
        have = {o: _holds(point, o) for o in others if point is not None and o in point.get("obligations", {})}
        missing = [o for o in others if o not in have]
        if missing and (deadline is None or time.monotonic() < deadline):
            (extra,) = ex.map(evaluate_point, [_task(design, margin, missing, transition, tol, {p: value})])
            have.update({o: _holds(extra, o) for o in missing})
        row["others_at_value"] = {o: ("holds" if h else "fails" if h is False else "not checked")
                                  for o in others for h in [have.get(o)]}
        still = [o for o, v in row["others_at_value"].items() if v == "fails"]
        fixed = [o for o, v in row["others_at_value"].items() if v == "holds"]
        unknown = [o for o, v in row["others_at_value"].items() if v == "not checked"]
        unit = "" if row["unit"] == "-" else f" {row['unit']}"
        parts = []
        if still:
            parts.append(f"{' and '.join(still)} still fail{'s' if len(still) == 1 else ''}, so this change alone "
                         "is not enough: another parameter (or, for X, the motors) must change too")
        if fixed:
            parts.append(f"{' and '.join(fixed)} hold{'s' if len(fixed) == 1 else ''} too")
        if unknown:
            parts.append(f"{' and '.join(unknown)} {'was' if len(unknown) == 1 else 'were'} not checked (the time "
                         "budget ran out)")
        row["message"] += f". At {p} = {value:.6g}{unit}, " + "; ".join(parts)


def _motor_hint(res, transition: str) -> list[dict]:
    """X fails under the declared motor model: the models under which it holds, from the certificate's own checks."""
    models = (res.details or {}).get("models") or {}
    ok = [m for m, v in models.items() if m != transition and v.get("holds")]
    if not ok:
        return []
    least = min(models[m]["lower_bound_m"] for m in ok)
    names = " and ".join(f"'{m}'" for m in ok)
    msg = (f"X holds under the {names} motor model{'s' if len(ok) > 1 else ''} (least clearance "
           f"{least * 1000:.3f} mm, certified above): declare {'it' if len(ok) == 1 else 'one'} in the design file "
           f"([motors] model) if the boats' motors slew so; otherwise the guard in repair mode stages the cycle changes '{transition}' motors "
           "cannot make safely")
    return [{"obligation": "X", "parameter": "motors", "unit": "-", "value": transition, "holds": False,
             "holds_with": ok, "message": msg}]


def _context(design: TailDesign, p: str) -> str:
    if design.profile == "tent" and p in ("r_p", "theta_w", "r_t", "A_max") or p.startswith("gamma"):
        others = [("r_p", design.r_p, "m"), ("theta_w", design.theta_w, "rad")] if design.profile == "tent" else []
        return ", ".join(f"{n} = {v:g} {u}" for n, v, u in others if n != p)
    return ""


def _hint_row(design: TailDesign, b: dict, seconds: float | None = None) -> dict:
    """A hint's row and message; ``seconds``: the time budget, when it ran out before the search ended."""
    p = check_parameter(b["parameter"])
    unit = "" if p.unit == "-" else f" {p.unit}"
    cut = bool(b.get("cut_short"))
    row = {"obligation": b["obligation"], "parameter": str(p), "unit": p.unit, "value": b["value"],
           "holds": b["holds"], "checked_values": len(b.get("scan", ())), "cut_short": cut}
    ctx = _context(design, str(p))
    at = f" at {ctx}" if ctx else ""
    budget = f"the time budget ({seconds:g} s, --hints-seconds)" if seconds is not None else "the time budget"
    if not b.get("found"):
        lo, hi, _ = admissible_range(design, p)
        n = row["checked_values"]
        if cut and n == 0:
            row["message"] = (f"{b['obligation']}: {p} was not searched: {budget} ran out first")
            return row
        open_ = b.get("undecided", [])
        decided = n - len(open_)
        still = "still holds" if b["holds"] else "still fails"
        verdict = "hold" if b["holds"] else "fail"
        where = (f"all {n} values tried" if not open_ else f"the {decided} values decided of the {n} tried")
        # "at every value tried", never "whatever the value": the clearance need not be monotone in a parameter
        row["message"] = (f"{b['obligation']} {still} at every {p} tried ({p} changed alone): {where} in its "
                          f"admissible range "
                          f"{lo:.6g} .. {hi:.6g}{unit} ({b['value']:.6g}{unit} as designed{at.replace(' at ', ', with ')}) "
                          f"{verdict}"
                          + (f"; {', '.join(f'{v:.6g}' for v in open_)}{unit} was not decided within "
                             f"{HINT_EVALUATIONS:,} kernel evaluations" if open_ else "")
                          + (f"; {budget} ran out before the others" if cut else ""))
        return row
    holds_at, fails_at = (b["same"], b["other"]) if b["holds"] else (b["other"], b["same"])
    direction = "<=" if holds_at < fails_at else ">="
    width = abs(b["other"] - b["same"])
    row.update(holds_at=holds_at, fails_at=fails_at, tolerance=max(b["tol"], width), direction=direction)
    verb = "holds" if b["holds"] else "would hold"
    if cut:
        how = f"bisection stopped at a bracket {width:.2g}{unit} wide when {budget} ran out"
    elif b.get("stuck") is not None:
        how = (f"bisection stopped at a bracket {width:.2g}{unit} wide: {b['stuck']:.6g}{unit} was not decided "
               "within the evaluation budget")
    else:
        how = f"bisected to {b['tol']:.2g}{unit}"
    row["message"] = (f"{b['obligation']} {verb} for {p} {direction} {holds_at:.6g}{unit}{at} (checked: it holds at "
                      f"{holds_at:.6g}{unit} and fails at {fails_at:.6g}{unit}, {how}; {b['value']:.6g}{unit} as "
                      "designed)")
    return row


def format_hint(h: dict) -> str:
    """One line of text for a hint."""
    return h["message"]
