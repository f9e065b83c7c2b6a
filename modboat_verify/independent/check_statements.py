"""What a certificate states beyond its leaves, re-derived by the checker or listed as not checked.

A reader of a certificate relies on more than the leaves: the verdict, each
obligation's ``holds``, the least clearances, the ``gamma_max`` figures, the
margin, the timing tolerances (:mod:`.check_tolerances`), the motor model and
where it came from.
:func:`check_statements` goes through each of them.  Every statement ends in
one of three rows of :attr:`ProofCheck.statements`:

``re-derived``
    the checker computed it itself and it agrees (a disagreement is a problem);
``bounded``
    the checker proves a weaker form (a least clearance of at least its own
    bound; the certificate's figure above that is not checked);
``not checked``
    the checker has no way to re-derive it (sampled results, timings, text).

A verdict that does not follow from the obligations fails, and so does an
obligation that is missing or stated twice.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from .check_outline import polygon_distance
from .check_tolerances import check_tolerances

__all__ = ["OBLIGATIONS", "SAFETY", "check_statements"]

#: the certificate's obligations, in its order, and which of them the verdict rests on
OBLIGATIONS = ("H", "V", "A", "B", "D", "K", "X", "R")
SAFETY = ("H", "V", "A", "B", "D", "X")
_TOL = 1e-9  # m


def _num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_statements(cert: dict, d, summary: dict, need: dict, margin: float, transition: str, kerr: float,
                     outline, lipschitz_claim) -> tuple[list[str], list[dict]]:
    """Re-derive the certificate's statements; ``(problems, statements)``.

    Parameters
    ----------
    cert : dict
        The certificate.
    d : DesignReading
        The design, read by the checker from the certificate's hashed sections.
    summary : dict
        Per obligation, what the leaves established (:func:`check_proof`'s ``obligations``).
    need : dict
        The regions the checker rebuilt, per obligation.
    margin : float, m
    transition : str
    kerr : float, m
        The kernel's stated error (only to judge the kernel's stated values).
    outline : OwnOutline
    lipschitz_claim : float or None
        ``rigour.lipschitz_m_per_rad`` as stated.
    """
    problems: list[str] = []
    rows: list[dict] = []
    err = 2.0 * outline.chord_error + 1e-12

    def row(statement, status, detail=""):
        rows.append({"statement": statement, "status": status, "detail": detail})

    obls = [o for o in cert.get("obligations", []) if isinstance(o, dict)]
    by_id: dict = {}
    for o in obls:
        by_id.setdefault(o.get("id"), []).append(o)
    for oid in OBLIGATIONS:
        n = len(by_id.get(oid, []))
        if n != 1:
            problems.append(f"obligation {oid} is stated {n} times; a certificate states each of "
                            f"{list(OBLIGATIONS)} once")
    extra = sorted(str(k) for k in by_id if k not in OBLIGATIONS)
    if extra:
        problems.append(f"the certificate states obligations unknown to the checker: {extra}")
    one = {oid: v[0] for oid, v in by_id.items() if len(v) == 1}

    # ---------------------------------------------------------------- the timing tolerances (phase-locked)
    t_problems, t_rows, t_figs = check_tolerances(cert, d, summary, margin, transition, outline)
    problems += t_problems
    tol_ok = t_figs["declared_within"]  # None: the verdict's model rests on no tolerance

    # ---------------------------------------------------------------- the verdict
    holds = {oid: one[oid].get("holds") for oid in one}
    for oid, h in holds.items():
        if not isinstance(h, bool):
            problems.append(f"obligation {oid}: holds={h!r} must be true or false")
    for oid in OBLIGATIONS:
        o = one.get(oid)
        if o is not None and o.get("safety") is not (oid in SAFETY):
            problems.append(f"obligation {oid}: safety={o.get('safety')!r}, but the verdict "
                            f"{'rests' if oid in SAFETY else 'does not rest'} on it")
    sweep = [f for f in cert.get("findings", []) if isinstance(f, dict) and f.get("id") == "sweep"]
    derived = "safe" if all(holds.get(o) is True for o in SAFETY) and not sweep and tol_ok is not False \
        else "unsafe"
    if cert.get("verdict") != derived:
        why = [o for o in SAFETY if holds.get(o) is not True]
        problems.append(f"the verdict {cert.get('verdict')!r} does not follow from the obligations: "
                        f"{'every safety obligation holds' if not why else 'not holding: ' + ', '.join(why)}"
                        f"{', and the sampled sweep found contacts' if sweep else ''}"
                        f"{', and the declared skews are not within the tolerances the checker proves' if tol_ok is False else ''}"
                        f", so it is {derived!r}")
    row("verdict", "re-derived", f"{derived}: safe exactly when {', '.join(SAFETY)} hold and the sampled sweep "
        "found no contact" + ("" if tol_ok is None else ", and (phase-locked motors) the declared start skew and "
                              "clock offset are within the tolerances the checker proves (H and V at the declared "
                              "clock offset rest on them)")
        + " (A and the sweep are sampled: their part is not checked)")

    # ---------------------------------------------------------------- each obligation
    for oid in OBLIGATIONS:
        o = one.get(oid)
        if o is None:
            continue
        s = summary.get(oid, {})
        h = o.get("holds")
        bnd = o.get("bound") if isinstance(o.get("bound"), dict) else {}
        if "margin_m" in bnd and bnd["margin_m"] != margin:
            problems.append(f"obligation {oid}: its margin {bnd['margin_m']!r} m is not the certificate's "
                            f"{margin!r} m")
        if oid == "A":
            row("A holds", "not checked", "sampled allocations (the checker runs no allocation code)")
            continue
        if oid == "K":
            problems += _check_k(o, d, row)
            continue
        if h is True:
            st = s.get("status")
            row(f"{oid} holds", "re-derived" if st in ("verified", "bound") else "failed",
                "every rebuilt region covered by leaves that close" if st == "verified"
                else "the disc bound" if st == "bound" else str(st))
        elif h is False:
            problems += _check_failure(o, oid, d, need, margin, outline, err, row)
        problems += _check_least(o, oid, d, s, need, margin, kerr, outline, err, row)

    # ---------------------------------------------------------------- motor model, X by model
    x = one.get("X")
    if x is not None:
        det = x.get("details") if isinstance(x.get("details"), dict) else {}
        if det.get("transition", transition) != transition:
            problems.append(f"X: its details are for motor model {det.get('transition')!r}, the verdict's is "
                            f"{transition!r}")
        xbm = cert.get("x_by_model")
        if isinstance(xbm, dict):
            mine = xbm.get(transition)
            if not isinstance(mine, dict) or mine.get("holds") is not x.get("holds"):
                problems.append(f"x_by_model[{transition!r}] does not state what obligation X states "
                                f"(holds={x.get('holds')!r})")
            others = sorted(m for m in xbm if m != transition)
            if others:
                row("x_by_model for other motor models", "not checked",
                    f"{', '.join(others)}: the proof holds leaves for the verdict's model only")

    # ---------------------------------------------------------------- gamma_max, the timing tolerances
    problems += _check_gamma(cert, one.get("B"), row)
    rows += t_rows

    # ---------------------------------------------------------------- rigour, tolerances
    rig = cert.get("rigour") if isinstance(cert.get("rigour"), dict) else {}
    if rig.get("lipschitz_m_per_rad") != d.r_max:
        problems.append(f"rigour: the stated Lipschitz constant {rig.get('lipschitz_m_per_rad')!r} m/rad is not "
                        f"the design's largest radius {d.r_max!r} m")
    else:
        row("rigour.lipschitz_m_per_rad", "re-derived", f"r_max = {d.r_max * 1e3:g} mm from the design")
    if lipschitz_claim is not None and lipschitz_claim != d.r_max:
        problems.append(f"the proof's r_max {lipschitz_claim!r} m is not the design's {d.r_max!r} m")
    if rig.get("kernel_error_m") != kerr:
        problems.append(f"rigour: the stated kernel error {rig.get('kernel_error_m')!r} m is not the proof's "
                        f"{kerr!r} m")
    row("rigour.kernel_error_m", "not checked",
        f"{kerr * 1e6:.4f} um: the checker relies on its own error ({err * 1e6:.4f} um); the kernel's bound only "
        "judges the kernel's stated values")
    proven = rig.get("proven")
    want = [oid for oid in OBLIGATIONS if one.get(oid, {}).get("proven") is True and oid != "K"]
    if isinstance(proven, list) and sorted(proven) != sorted(want):
        problems.append(f"rigour: proven={proven!r} but the obligations marked proven are {want}")
    row("search tolerances (region_tol_m, each obligation's tol_m, B's precision)", "not checked",
        "they say how close the search brought its bracket, which the checker bounds itself")
    row("margin", "re-derived", f"{margin * 1e3:g} mm, the same in the certificate, the proof and every "
        "obligation's bound")
    for key in ("configurations", "findings", "hints", "timings_s"):
        if key in cert:
            row(key, "not checked", "sampled, text or timing")
    return problems, rows


def _check_k(o, d, row) -> list[str]:
    bnd = o.get("bound") if isinstance(o.get("bound"), dict) else {}
    tol = bnd.get("relative_tolerance")
    if not _num(tol) or tol < 0:
        return [f"K: relative_tolerance={tol!r} must be a number >= 0"]
    kmax = max(len(d.alpha), len(d.gamma)) + 1
    ok = True
    for k in range(2, kmax + 1):
        g = d.gamma[min(k, len(d.gamma)) - 1]
        a = d.alpha[min(k - 1, len(d.alpha)) - 1] / d.alpha[min(k, len(d.alpha)) - 1]
        ok = ok and abs(g - a) / a <= tol
    row("K holds", "re-derived", f"gamma(k) against alpha(k-1)/alpha(k), k = 2..{kmax}, relative tolerance {tol:g} "
        "(the tolerance as stated)")
    if o.get("holds") is not ok:
        return [f"K: the certificate says holds={o.get('holds')!r}; the wake tables give {ok}"]
    return []


def _inside(need, oid, kind, pt) -> bool:
    p = shapely.Point(float(pt[0]), float(pt[1]))
    return any(k == kind and g.buffer(1e-9).covers(p) for k, _, g in need.get(oid) or ())


def _check_failure(o, oid, d, need, margin, outline, err, row) -> list[str]:
    """A claim stated as failing: its witness, if it lies in a rebuilt region, is confirmed a contact."""
    w = o.get("witness") if isinstance(o.get("witness"), dict) else None
    if oid == "B" or w is None or not need.get(oid):
        row(f"{oid} fails", "not checked", "no witness in a region the checker rebuilds")
        return []
    kind, a, b = w.get("pair"), w.get("phi_a_rad"), w.get("phi_b_rad")
    if kind not in ("vertical", "horizontal", "diagonal-right", "diagonal-left") or not (_num(a) and _num(b)):
        row(f"{oid} fails", "not checked", "the witness names no pair and angles the checker reads")
        return []
    if not _inside(need, oid, kind, (a, b)):
        row(f"{oid} fails", "not checked", f"the witness ({a:.6f}, {b:.6f}) rad lies in no region the checker "
            "rebuilds for the verdict's motor model")
        return []
    dist = float(polygon_distance(outline, d.offset(kind), [a], [b])[0])
    if dist <= margin + err + _TOL:
        row(f"{oid} fails", "re-derived", f"{kind} at ({a:.6f}, {b:.6f}) rad: the checker's clearance is at most "
            f"{dist * 1e3:.6f} mm, within its error of the margin")
    else:
        row(f"{oid} fails", "not checked", f"at the witness the checker finds {dist * 1e3:.6f} mm: no contact "
            "confirmed (a claim that fails is not a false safe)")
    return []


def _check_least(o, oid, d, s, need, margin, kerr, outline, err, row) -> list[str]:
    """The least clearance as a lower bound: above the checker's bound is 'bounded'; above a clearance found, wrong."""
    out = []
    lo = o.get("min_clearance_m")
    found = o.get("least_found_m")
    w = o.get("witness") if isinstance(o.get("witness"), dict) else None
    if lo is None:
        return out
    if not _num(lo):
        return [f"{oid}: min_clearance_m={lo!r} must be a number of metres"]
    if oid == "D" and s.get("status") == "bound":
        b = 2.0 * math.sqrt(2.0) * d.r_t - 2.0 * d.r_max
        if abs(lo - b) > _TOL:
            out.append(f"D: the stated least clearance {lo * 1e3:.6f} mm is not the disc bound {b * 1e3:.6f} mm")
        else:
            row("D least clearance", "re-derived", f"disc bound 2 sqrt(2) r_t - 2 r_max = {b * 1e3:.4f} mm")
        return out
    if _num(found) and lo > found + _TOL:
        out.append(f"{oid}: the stated least clearance {lo * 1e3:.6f} mm is above the clearance "
                   f"{found * 1e3:.6f} mm it states it found")
    if w is not None and w.get("pair") in ("vertical", "horizontal", "diagonal-right", "diagonal-left") \
            and _num(w.get("phi_a_rad")) and _num(w.get("phi_b_rad")):
        a, b, kind = w["phi_a_rad"], w["phi_b_rad"], w["pair"]
        dist = float(polygon_distance(outline, d.offset(kind), [a], [b])[0])
        if _inside(need, oid, kind, (a, b)):
            if lo > dist + _TOL:
                out.append(f"{oid}: the stated least clearance {lo * 1e3:.6f} mm is above the checker's clearance "
                           f"{dist * 1e3:.6f} mm at the stated witness ({a:.6f}, {b:.6f}) rad, which lies in a "
                           "rebuilt region: it is no lower bound")
        apart = w.get("clearance_m", 0) > 0 and dist > err  # overlapping: the kernel states a depth, we 0
        if _num(w.get("clearance_m")) and apart and (w["clearance_m"] - dist < -err - _TOL
                                                     or w["clearance_m"] - dist > kerr + _TOL):
            out.append(f"{oid}: the witness's stated clearance {w['clearance_m'] * 1e3:.6f} mm is not within the "
                       f"stated errors of the checker's {dist * 1e3:.6f} mm there")
    lb = s.get("least_bound_m")
    # the least clearance at a leaf point that lies in a rebuilt region: an upper bound of the true least
    ub = next((c for kind, a, b, c in s.get("lowest", ()) if _inside(need, oid, kind, (a, b))), None)
    if ub is not None and lo > ub + _TOL:
        out.append(f"{oid}: the stated least clearance {lo * 1e3:.6f} mm is above the checker's clearance "
                   f"{ub * 1e3:.6f} mm at a leaf point inside one of its regions: it is no lower bound")
    if lb is None:
        row(f"{oid} least clearance", "not checked", "no leaves of this obligation were checked")
    elif lo <= lb + _TOL:
        row(f"{oid} least clearance", "re-derived", f"{lo * 1e3:.4f} mm is at most the checker's own bound "
            f"{lb * 1e3:.4f} mm")
    else:
        row(f"{oid} least clearance", "bounded", f"stated {lo * 1e3:.4f} mm; the checker proves at least "
            f"{lb * 1e3:.4f} mm (its least bound over a leaf) and finds no point below the stated figure "
            f"(least at a leaf point in a region {'none' if ub is None else format(ub * 1e3, '.4f') + ' mm'}); "
            "between the two it is not checked")
    return out


def _check_gamma(cert, b, row) -> list[str]:
    out = []
    gm = cert.get("gamma_max")
    det = b.get("details") if isinstance(b, dict) and isinstance(b.get("details"), dict) else {}
    if not isinstance(gm, dict):
        return ["gamma_max is missing"] if b is not None else []
    for case in ("capped", "uncapped", "uncapped_reverse"):
        c = det.get(case)
        if not isinstance(c, dict):
            if gm.get(case) is not None:
                out.append(f"gamma_max.{case}={gm.get(case)!r} is stated but B states no {case} bracket")
            continue
        br = c.get("bracket")
        if not isinstance(br, list) or len(br) != 2:
            continue  # b_brackets names it
        want = br[0] if br[1] is not None else None  # a bracket with no contact end states no gamma_max
        for where, v in ((f"gamma_max.{case}", gm.get(case)), (f"B details.{case}.gamma_max", c.get("gamma_max")),
                         (f"B details.gamma_max.{case}", (det.get("gamma_max") or {}).get(case))):
            if v != want and not (v is None and want is None):
                out.append(f"{where}={v!r} is not the safe end of B's {case} bracket {br!r} (the end the proof's "
                           f"leaves cover){'' if want is not None else ', which has no contact end'}")
        if f"{case}_bracket" in gm and gm[f"{case}_bracket"] != br:
            out.append(f"gamma_max.{case}_bracket={gm[f'{case}_bracket']!r} is not B's bracket {br!r}")
        prec = c.get("precision")
        if br[1] is not None and br[0] is not None and _num(prec) and not br[1] - br[0] <= prec * (1 + 1e-9):
            out.append(f"B {case}: the bracket {br!r} is wider than its stated precision {prec!r}")
    row("gamma_max (uncapped, capped, reverse) and their brackets", "re-derived",
        "each figure is the safe end of B's bracket, whose regions the leaves cover and whose contact end the "
        "checker confirms on its own polygons (one marked undecided is reported, not required)")
    if "paper" in gm:
        row("gamma_max.paper", "not checked", "the paper's figure, quoted")
    return out
