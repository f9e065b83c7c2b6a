"""The certified timing tolerances, re-checked: the band regions rebuilt here and proven by the checker's own search.

Under phase-locked motors a certificate states (``tolerances``) how much
start skew and clock offset the design tolerates: for each, ``safe_up_to``
(a bisection's safe end, which the certificate calls a proof), ``unsafe_at``
(the first value it could not prove) and ``binding`` (the claim, pair and
witness there).  The proof file carries no leaves for them; the checker
proves them itself:

*Safe end.*  The band regions at ``safe_up_to`` (the other skew held at the
value the certificate states, which must be the declared one) are rebuilt
here from the design and the motor model, and their union per pair kind is
proven safe by :func:`~.check_search.prove_region` (boxes closed on the
checker's own polygons, finer polygons where the coarse ones cannot close).
For the start skew that is X's bands (the horizontal pair and a column at
every amplitude ratio in use); for the clock offset X's bands and the bands
of H and V.  D does not depend on timing: its disc bound, or its leaves over
every angle, hold at any offset.  Every band grows with each skew (its
widths ``s sigma + A_max (1 - cos(w_max delta))`` and ``A_max w_max delta``
do), so the proof at ``safe_up_to`` holds for every smaller value.

*Unsafe end.*  With ``binding.status == "unsafe"`` the witness must lie in a
band region of the binding claim, pair and ratio rebuilt at ``unsafe_at``,
and the checker's polygons must come within their error of touching there
(``proven``: their distance is at most the margin; ``within resolution``:
at most the margin plus ``2 e``).  The bands over-approximate the motor
paths: the witness shows that the proof cannot be made there, not a path
that touches.

*Arithmetic.*  The bracket no wider than ``precision_s``, the search caps,
``declared_within`` (declared skew at most ``safe_up_to``), the declared
skews, slew rate and shortest period the design's, and the claims each
tolerance covers.

The band regions follow the producer's model (``docs/model.md``): X's are
the equal-speed legs swept by the box of half-widths ``(s sigma + d, d)``,
``d = A_max (1 - cos(w_max delta))``, along the axis of the longer move,
cut to the box of the two boundary sets; H's are the squares of each
centreline pair and half-cycle with the triangle where the second boat is
already past its centreline (``|v| <= A_max e - |u|``, ``e = w_max delta``);
V's are the column fans swept along the rear boat's axis by ``A_max e`` and
cut to the angles the rear boat can hold in that half-cycle.
"""

from __future__ import annotations

import functools
import math

import shapely

from ..errors import ProofError
from .check_outline import own_outline, polygon_distance
from .check_angles import _PI, _fan, _jumps, _nm, _poly, jump_cases, phase_deviation
from .check_search import SEARCH_BUDGET, prove_region

__all__ = ["TOLERANCES", "check_tolerances", "band_regions", "horizontal_bands", "column_bands",
           "prove_bands"]

#: the tolerances a phase-locked certificate states: (key, claims the checker proves for it, the other skew)
TOLERANCES = (("start_skew_s", ("X",), "clock_offset_s"), ("clock_offset_s", ("H", "V", "D", "X"), "start_skew_s"))
_NAMES = {"start_skew_s": "start skew", "clock_offset_s": "clock offset"}
_TOL = 1e-9  # m, s: slack on comparisons of stated and recomputed values
_REL = 1e-12  # relative slack on stated figures re-derived by the same arithmetic


def horizontal_bands(d, clock_offset_s: float) -> list:
    """H's regions for a clock offset: ``(kind, label, geometry)``, two per centreline pair and half-cycle.

    With boat ``a`` the reference clock, boat ``b``'s ``c' = cos(w (t - delta))``
    is within ``e`` of ``c = cos(w t)``.  In the half where ``c`` has sign
    ``h``, ``(u, v) = (A_a c h, A_b c' h)`` lies in the square ``[0, A_max]^2``
    when ``c'`` has the same sign, else (then ``|c| < e``) in the triangle
    ``u >= 0, v <= 0, u - v <= A_max e``.  Needs ``e <= 1``.
    """
    e = phase_deviation(d, clock_offset_s)
    if e > 1.0:
        raise ProofError(f"clock_offset_s={clock_offset_s!r} is more than T_min / (2 pi): the bands assume "
                         "w_max delta <= 1")
    A = d.a_max
    out = []
    for pa in (0.0, _PI):
        for pb in (0.0, _PI):
            sa, sb = math.cos(pa), math.cos(pb)
            for h in (1.0, -1.0):
                for part, uv in (("square", [(0.0, 0.0), (A, 0.0), (A, A), (0.0, A)]),
                                 ("past the centreline", [(0.0, 0.0), (A * e, 0.0), (0.0, -A * e)])):
                    pts = [(pa + sa * h * u, pb + sb * h * v) for u, v in uv]
                    out.append(("horizontal", f"phi0=({_nm(pa)}, {_nm(pb)}), c={'+' if h > 0 else '-'}, {part}, "
                                              f"clock offset {clock_offset_s * 1e3:.4g} ms", _poly(pts)))
    return out


def column_bands(d, ratio: float, clock_offset_s: float) -> list:
    """V's regions of one ratio for a clock offset: each fan swept along the rear axis by ``A_max e``, cut.

    The rear boat's angle is ``phi0 + s A_b c'`` with ``c'`` within ``e`` of the
    front's ``c``; in the half where ``c`` has sign ``h``, ``c' h`` lies in
    ``[-min(e, 1), 1]``, which cuts the swept fan.
    """
    e = phase_deviation(d, clock_offset_s)
    A = d.a_max
    w = A * e + 1e-12  # rad: the sweep, grown so that rounding never moves a vertex inwards
    out = []
    for p0 in (0.0, _PI):
        s = math.cos(p0)
        for h in (1.0, -1.0):
            fan = [(p0 + s * h * u, p0 + s * h * v) for u, v in _fan(A, ratio)]  # (front, rear)
            swept = _poly([(x, y + j * w) for x, y in fan for j in (-1.0, 1.0)])
            ends = sorted((p0 + s * h * (-A * min(e, 1.0)), p0 + s * h * A))
            x0, _, x1, _ = swept.bounds
            cut = swept.intersection(shapely.box(x0 - 1.0, ends[0] - 1e-12, x1 + 1.0, ends[1] + 1e-12))
            out.append(("vertical", f"ratio {ratio:.6g}, phi0={_nm(p0)}, c={'+' if h > 0 else '-'}, clock offset "
                                    f"{clock_offset_s * 1e3:.4g} ms", cut))
    return out


def band_regions(d, claim: str, start_skew_s: float, clock_offset_s: float, *, kind: str | None = None,
                 ratio: float | None = None) -> list:
    """The band regions of one claim (``X``, ``H`` or ``V``) at the given skews: ``(kind, label, geometry)``.

    ``kind`` and ``ratio`` select one pair kind and one column ratio (a ratio
    in use, compared to 1e-12 relative); None: all.
    """
    ratios = d.ratios()
    if ratio is not None:
        ratios = [r for r in ratios if abs(r - ratio) <= _REL * max(1.0, abs(ratio))]
    if claim == "X":
        cases = [(k, r) for k, r in jump_cases(d) if (kind is None or k == kind)
                 and (k == "horizontal" or r in ratios)]
        return _jumps(d, "phase-locked", skews=(start_skew_s, clock_offset_s), cases=cases) if cases else []
    if claim == "H":
        return horizontal_bands(d, clock_offset_s) if kind in (None, "horizontal") else []
    if claim == "V":
        return [g for r in ratios for g in column_bands(d, r, clock_offset_s)] if kind in (None, "vertical") else []
    raise ProofError(f"claim {claim!r} has no band regions (X, H and V have)")


@functools.lru_cache(maxsize=32)
def prove_bands(d, claims: tuple, start_skew_s: float, clock_offset_s: float, margin: float, n: int) -> dict:
    """Prove the union of the claims' band regions safe, per pair kind, with the checker's own search.

    Returns
    -------
    dict
        Per pair kind: ``status`` (``proven``, ``contact``, ``undecided``),
        ``regions``, ``evaluations``, ``least_bound_m`` and, for a contact,
        ``witness`` and ``clearance_m``.  Cached: a design reading is hashable.
    """
    outline = own_outline(d.knots, n=n)
    finer = (own_outline(d.knots, n=4 * n),)
    regions: dict = {}
    for claim in claims:
        for kind, _, g in band_regions(d, claim, start_skew_s, clock_offset_s):
            if not g.is_empty:
                regions.setdefault(kind, []).append(g)
    out = {}
    for kind, geoms in sorted(regions.items()):
        union = shapely.union_all(geoms)
        shapely.prepare(union)
        status, fig = prove_region(d, outline, kind, union, margin, budget=SEARCH_BUDGET, finer=finer)
        out[kind] = {"status": status, "regions": len(geoms), **fig}
    return out


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _same(a, b) -> bool:
    return _num(a) and _num(b) and abs(a - b) <= _REL * max(1.0, abs(a), abs(b))


def check_tolerances(cert: dict, d, summary: dict, margin: float, transition: str, outline) -> tuple:
    """Re-check the certificate's ``tolerances``: ``(problems, statements, figures)``.

    ``figures["declared_within"]`` is True when both declared skews are at
    most the safe ends the checker proved, False when not (or when it could
    not prove them), None when the certificate's model is not phase-locked
    (the verdict then rests on no tolerance).

    Parameters
    ----------
    cert : dict
    d : DesignReading
    summary : dict
        Per obligation, what the leaves established (D's status is used).
    margin : float, m
    transition : str
    outline : OwnOutline
        The checker's polygons (finer ones are made here where needed).
    """
    problems: list[str] = []
    rows: list[dict] = []
    figs: dict = {"declared_within": None}

    def row(statement, status, detail=""):
        rows.append({"statement": statement, "status": status, "detail": detail})

    tol = cert.get("tolerances")
    if transition != "phase-locked":
        if tol is not None:
            row("tolerances", "not checked", f"the verdict's motor model is {transition!r}: no timing tolerances "
                "rest on it")
        return problems, rows, figs
    figs["declared_within"] = False
    if not isinstance(tol, dict):
        problems.append("the motor model is phase-locked, but the certificate states no timing tolerances: H, V "
                        "and X at the declared skews rest on them")
        return problems, rows, figs
    if d.skews is None:
        problems.append("the motor model is phase-locked, but the design declares no phase-locked [motors]")
        return problems, rows, figs
    rate, sig0, del0, t_min = d.skews
    # what the tolerances are about: the design's motors
    head = []
    for key, want in (("model", "phase-locked"), ("slew_rate_rad_per_s", rate), ("period_min_s", t_min)):
        got = tol.get(key)
        if not (got == want or (isinstance(want, float) and _same(got, want))):
            head.append(f"tolerances.{key}={got!r} is not the design's {want!r}")
    dec = tol.get("declared") if isinstance(tol.get("declared"), dict) else {}
    for key, want in (("start_skew_s", sig0), ("clock_offset_s", del0)):
        if not _same(dec.get(key), want):
            head.append(f"tolerances.declared.{key}={dec.get(key)!r} is not the design's declared {want!r} s")
    prec = tol.get("precision_s")
    if not (_num(prec) and prec > 0):
        head.append(f"tolerances.precision_s={prec!r} must be a positive time in s")
        prec = None
    problems += head
    if not head:
        row("tolerances: model, slew rate, shortest period, declared skews", "re-derived",
            f"the design's phase-locked motors: {rate:g} rad/s, periods >= {t_min:g} s, declared start skew "
            f"{sig0 * 1e3:g} ms and clock offset {del0 * 1e3:g} ms")
    caps = {"start_skew_s": min(1.0, (2.0 * d.a_max + _PI) / rate), "clock_offset_s": t_min / (2.0 * _PI)}
    declared = {"start_skew_s": sig0, "clock_offset_s": del0}
    within_all = not head
    for key, claims, other in TOLERANCES:
        t = tol.get(key)
        name = f"tolerances.{key}"
        if not isinstance(t, dict):
            problems.append(f"{name} is missing")
            within_all = False
            continue
        p, within = _check_one(d, t, key, claims, other, declared, caps[key], prec, margin, summary, outline, row,
                               figs)
        problems += [f"{name}: {x}" for x in p]
        within_all = within_all and within and not p
    figs["declared_within"] = bool(within_all)
    for key in ("hints", "statement", "seconds"):
        if key in tol:
            row(f"tolerances.{key}", "not checked", "text or timing")
    row("tolerances: bisection steps, binding region labels", "not checked",
        "how the search went; the checker proves the safe end and confirms the witness in its own regions")
    return problems, rows, figs


def _check_one(d, t, key, claims, other, declared, cap, prec, margin, summary, outline, row, figs):
    """One tolerance: ``(problems, declared within)``; statements go to ``row``."""
    problems: list[str] = []
    label = _NAMES[key]
    safe, bad, held = t.get("safe_up_to"), t.get("unsafe_at"), t.get(other)
    for what, v in (("safe_up_to", safe), ("unsafe_at", bad)):
        if v is not None and not (_num(v) and 0 <= v <= cap * (1 + _REL)):
            problems.append(f"{what}={v!r} must be null or a time in [0, {cap:.6g}] s (the search range)")
    if problems:
        return problems, False
    if list(t.get("claims") or ()) != list(claims):
        problems.append(f"claims={t.get('claims')!r}; the checker re-derives this tolerance for {list(claims)}")
    if not _same(held, declared[other]):
        problems.append(f"{other}={held!r} (held fixed) is not the declared {declared[other]!r} s")
        held = declared[other]
    if not _same(t.get("search_up_to"), cap):
        problems.append(f"search_up_to={t.get('search_up_to')!r} is not the search range {cap!r} s the checker "
                        "derives")
    if safe is not None and bad is not None:
        if not bad > safe:
            problems.append(f"unsafe_at={bad!r} s is not above safe_up_to={safe!r} s")
        elif prec is not None and not bad - safe <= prec * (1 + 1e-9):
            problems.append(f"the bracket [{safe!r}, {bad!r}] s is wider than its precision {prec!r} s")
    if bad is None and safe is not None and not _same(safe, cap):
        problems.append(f"unsafe_at is null (nothing unsafe found), but safe_up_to={safe!r} s is not the end of "
                        f"the search range {cap!r} s")
    if safe is None and bad != 0.0:
        problems.append(f"safe_up_to is null (unsafe even at 0), but unsafe_at={bad!r} s is not 0")
    skews = (lambda v: (v, held)) if key == "start_skew_s" else (lambda v: (held, v))

    # the safe end, proven here
    if safe is not None:
        try:
            res = prove_bands(d, tuple(c for c in claims if c != "D"), *skews(float(safe)), float(margin),
                              outline.n_vertices)
        except ProofError as exc:
            res = None
            problems.append(f"safe_up_to={safe!r} s: {exc}")
        if res is not None:
            bad_kinds = {k: r for k, r in res.items() if r["status"] != "proven"}
            evals = sum(r["evaluations"] for r in res.values())
            least = min((r["least_bound_m"] for r in res.values() if r["least_bound_m"] is not None),
                        default=None)
            figs[key] = {"safe_up_to": safe, "evaluations": evals, "least_bound_m": least,
                         "regions": sum(r["regions"] for r in res.values())}
            for k, r in bad_kinds.items():
                if r["status"] == "contact":
                    w = r["witness"]
                    problems.append(f"safe_up_to={safe * 1e3:.4g} ms: the checker finds a contact in its {k} band "
                                    f"regions of {'/'.join(claims)} at ({w[0]:.6f}, {w[1]:.6f}) rad (clearance at "
                                    f"most {r['clearance_m'] * 1e3:.6f} mm): it is no safe end")
                else:
                    problems.append(f"safe_up_to={safe * 1e3:.4g} ms: the checker's own search could not prove its "
                                    f"{k} band regions of {'/'.join(claims)} within {r['evaluations']} boxes")
            if not bad_kinds:
                d_note = ""
                if "D" in claims:
                    ds = summary.get("D", {}).get("status")
                    d_note = ("; D at any timing: " + ("the disc bound" if ds == "bound" else "its leaves cover "
                                                       "every angle" if ds == "verified" else
                                                       f"not re-derived (D is {ds!r} here, and the verdict rests "
                                                       "on D itself)"))
                row(f"tolerances.{key}.safe_up_to", "re-derived",
                    f"{'/'.join(c for c in claims if c != 'D')} at {label} {safe * 1e3:.4g} ms ({_NAMES[other]} "
                    f"{held * 1e3:g} ms): the checker's own band regions ({figs[key]['regions']}) proven by its own "
                    f"search, {evals} boxes, least bound {least * 1e6 if least is not None else float('nan'):.3f} um"
                    f"{d_note}; every band grows with the skew, so every smaller value is proven too")
    # the unsafe end: the witness
    b = t.get("binding")
    if bad is not None:
        problems += _check_witness(d, b, key, claims, skews(float(bad)), bad, margin, outline, row)
    elif b is not None:
        problems.append(f"binding={b!r} is stated with no unsafe_at")
    within = safe is not None and declared[key] <= safe and not problems
    if t.get("declared_within") is not within and not problems:
        problems.append(f"declared_within={t.get('declared_within')!r}, but the declared {label} "
                        f"{declared[key] * 1e3:g} ms is {'at most' if within else 'above'} the proven safe end")
    if not problems:
        row(f"tolerances.{key}.declared_within", "re-derived",
            f"declared {declared[key] * 1e3:g} ms {'<=' if within else '>'} {safe * 1e3 if safe is not None else 0:.4g} ms"
            if safe is not None else "nothing is safe: the declared value is not within")
        if safe is not None and bad is not None:
            row(f"tolerances.{key} bracket", "re-derived", f"[{safe * 1e3:.4g}, {bad * 1e3:.4g}] ms, no wider than "
                f"its precision {prec * 1e3 if prec else float('nan'):g} ms")
    return problems, within


def _check_witness(d, b, key, claims, skews, bad, margin, outline, row) -> list[str]:
    """The binding case at ``unsafe_at``: the witness in a rebuilt band region of its claim, pair and ratio."""
    if not isinstance(b, dict):
        return [f"unsafe_at={bad!r} s states no binding case"]
    claim, kind, ratio, w = b.get("claim"), b.get("pair"), b.get("ratio"), b.get("witness_rad")
    out = []
    if claim not in claims or claim == "D":
        return [f"binding claim {claim!r} is not one of the claims {list(claims)} this tolerance's regions are of"]
    if kind not in ("horizontal", "vertical"):
        return [f"binding pair {kind!r} has no band regions (horizontal and vertical have)"]
    if (claim == "H" and kind != "horizontal") or (claim == "V" and kind != "vertical"):
        return [f"binding pair {kind!r} is not a pair of claim {claim}"]
    if kind == "vertical":
        if not _num(ratio) or not any(abs(r - ratio) <= _REL * max(1.0, ratio) for r in d.ratios()):
            return [f"binding ratio {ratio!r} is not an amplitude ratio in use ({d.ratios()!r}, read here from the "
                    "wake tables)"]
    elif ratio is not None:
        out.append(f"binding ratio {ratio!r} is stated for a horizontal pair")
    if not (isinstance(w, list) and len(w) == 2 and all(_num(x) for x in w)):
        return out + [f"binding witness_rad={w!r} must be two finite angles"]
    if b.get("status") != "unsafe":
        row(f"tolerances.{key}.unsafe_at", "not checked",
            f"the search stopped undecided at {bad * 1e3:.4g} ms ({b.get('status')!r}): no contact is stated")
        return out
    if not (_num(b.get("witness_clearance_m")) and b["witness_clearance_m"] <= margin + _TOL):
        out.append(f"binding witness_clearance_m={b.get('witness_clearance_m')!r} is no contact (above the margin "
                   f"{margin!r} m) though its status is 'unsafe'")
    try:
        regs = band_regions(d, claim, *skews, kind=kind, ratio=ratio if kind == "vertical" else None)
    except ProofError as exc:
        return out + [f"unsafe_at={bad!r} s: {exc}"]
    pt = shapely.Point(float(w[0]), float(w[1]))
    inside = any(g.buffer(1e-9).covers(pt) for _, _, g in regs)
    if not inside:
        return out + [f"the binding witness ({w[0]:.6f}, {w[1]:.6f}) rad lies in no {claim} {kind} band region"
                      f"{'' if kind == 'horizontal' else f' of ratio {ratio:.6g}'} the checker rebuilds at "
                      f"{bad * 1e3:.4g} ms"]
    off = d.offset(kind)
    dist = float(polygon_distance(outline, off, [w[0]], [w[1]])[0])
    err = 2.0 * outline.chord_error + 1e-12
    if dist > margin:  # finer polygons: a smaller error
        fine = own_outline(d.knots, n=4 * outline.n_vertices)
        f_dist = float(polygon_distance(fine, off, [w[0]], [w[1]])[0])
        if f_dist - (2.0 * fine.chord_error + 1e-12) < dist - err:
            dist, err = f_dist, 2.0 * fine.chord_error + 1e-12
    status = "proven" if dist <= margin else "within resolution" if dist <= margin + err + _TOL else None
    if status is None:
        return out + [f"the binding witness ({w[0]:.6f}, {w[1]:.6f}) rad at {bad * 1e3:.4g} ms is no contact: the "
                      f"checker's {kind} clearance there is at most {dist * 1e3:.6f} mm, above the margin "
                      f"{margin * 1e3:g} mm plus its error {err * 1e3:.6f} mm"]
    row(f"tolerances.{key}.unsafe_at and binding", "re-derived",
        f"{claim} {kind}{'' if kind == 'horizontal' else f' ratio {ratio:.6g}'} at {bad * 1e3:.4g} ms: the witness "
        f"({w[0]:.6f}, {w[1]:.6f}) rad lies in the checker's band region and its polygons touch there ({status}: "
        f"clearance at most {dist * 1e3:.6f} mm); the bands cover every path, so the proof cannot be made there "
        "(a contact of a band, not shown to be one of a path)")
    return out
