"""The proof obligations of docs/conventions.md §5 (H, V, A, B, D, K, X, R), one function per claim.

Each function states one of the paper's safety claims (or a question the paper
leaves open) as a question about sets of motor angles of one neighbour pair,
hands those sets to the one checker (:func:`~modboat_verify.kernel.checker.region_min`),
and returns an :class:`ObligationResult`: whether the claim holds, the least
clearance with the bound that makes it a proof, where it occurs, and the
findings (things the paper does not say) with concrete counterexamples.

The sets (all convex polygons in ``(phi_a, phi_b)``, unwrapped, rad):

- **H** (horizontal pair, any ``phi0`` of each boat, any amplitudes in
  ``[0, A_max]``): phase lock puts the pair at
  ``(phi0_a + s_a A_a c, phi0_b + s_b A_b c)`` with ``s = cos(phi0)`` and
  ``c = cos(wt)`` in ``[-1, 1]``.  Over all amplitudes this is the two
  "same-sign" quadrant squares of side ``A_max`` at ``(phi0_a, phi0_b)``
  (:func:`horizontal_regions`).
- **V** (column pair, shared ``phi0``): front amplitude ``a``, rear ``b``
  with ``b / a`` between 1 and the wake ratio ``r``, both clipped to
  ``A_max``.  The union of the cycle segments is a fan: the triangle
  ``(0, 0), (A/r, A), (A, A)`` (for ``r >= 1``) and its mirror, about
  ``(phi0, phi0)`` (:func:`column_regions`).  It contains every motion of
  the paper's amplitude rule and of the ``thrust`` rule (whose ratio varies
  in ``[1, r]``).
- **B**: the paper's construction (a line through the centreline point
  ``(0, 0)`` whose slope grows from 0) and the capped fan; ``gamma_max`` is the
  least slope at which the union of lines (a wedge, convex) or the fan
  first touches, by bisection (:func:`gamma_max`).
- **X**: at a cycle boundary each boat sits at ``phi0 + A cos(phi0)``; the
  jump to the next cycle's start goes along the segment (``synchronized``),
  diagonally then along one axis (``equal-speed``) or anywhere in the
  spanned rectangle (``independent``); over all reachable boundary points
  that is the convex hull, a few hulls per piece of the jump set, or the
  bounding box of two boundary sets (:func:`transition_regions`).

Soundness: ``region_min`` returns ``safe`` only when its lower bound (kernel
samples minus the kernel error bound minus ``r_max`` times the distance to a
sample, docs/conventions.md §3) exceeds the margin everywhere in the region; a ``safe``
result is a proof for the continuum of angles.  A witness is a point where the
kernel finds clearance ``<= margin``; every witness reported here is also
re-evaluated with the independent shapely reference.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterable

import numpy as np

from ..kernel.checker import TRANSITIONS, diagonal_bound, reach_kinds, region_min
from ..kernel.clearance import _check_design, _check_margin, signed_clearance
from ..model.allocation import allocate
from ..model.controller import amplitudes_for_forces
from ..model.design import TailDesign
from ..model.lattice import Lattice
from .gamma import _fan_safe, _first_contact
from .regions import (
    _check_regions,
    _hull,
    _ratio_cases,
    _region_rows,
    column_regions,
    horizontal_regions,
    transition_regions,
    wake_ratios,
)
from .results import (
    _PI,
    Finding,
    ObligationResult,
    _bound,
    _check_tol,
    _num,
    _reference,
    _witness,
)

__all__ = ['obligation_h', 'obligation_v', 'obligation_a', 'obligation_d', 'obligation_k', 'obligation_x', 'obligation_r']


def _motion_h(reg: dict, a: float, b: float) -> dict:
    """Read a point of a horizontal region as amplitudes and phase of one cycle."""
    p0a, p0b = reg["phi0"]
    sa, sb = math.cos(p0a), math.cos(p0b)
    u, v = (a - p0a) * sa, (b - p0b) * sb
    return {
        "phi0_rad": [p0a, p0b],
        "amplitudes_rad": [abs(u), abs(v)],
        "cos_wt": 1.0 if reg["half"] > 0 else -1.0,
        "reading": "the pair reaches these angles with these amplitudes at the given cos(wt) (1: cycle boundary)",
    }


def obligation_h(design=None, *, margin: float = 0.0, tol: float = 1e-6) -> ObligationResult:
    """Claim H (Thm 1, horizontal): side-by-side neighbours never touch.

    Checks the eight regions of :func:`horizontal_regions` (every centreline
    choice, every amplitude pair in ``[0, A_max]``, the whole cycle).

    Parameters
    ----------
    design : TailDesign or None
    margin : float, m
    tol : float, m
        The reported lower bound is within ``tol`` of the least value found.

    Examples
    --------
    >>> r = obligation_h(tol=1e-4)
    >>> r.holds, round(r.least_found_m * 1000, 1)
    (True, 4.9)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    regs = horizontal_regions(design)
    holds, lb, (wreg, wres), results = _check_regions(design, "horizontal", regs, margin=margin, tol=tol)
    a, b = wres.witness
    return ObligationResult(
        id="H",
        claim=(
            "Side-by-side (horizontal) neighbours never touch while phase-locked with phi0 in {0, pi}, for every "
            f"choice of centrelines and every amplitudes in [0, {design.amplitude_max:g}] rad, over the whole cycle."
        ),
        holds=holds,
        safety=True,
        proven=True,
        min_clearance_m=lb,
        least_found_m=wres.least_found,
        witness=_witness(design, "horizontal", wres, wreg["label"], _motion_h(wreg, a, b)),
        method="region_min (branch and bound) over 8 squares: 4 centreline pairs x 2 half-cycles",
        bound=_bound(design, margin, tol, lb),
        details={"regions": _region_rows(results)},
        seconds=time.perf_counter() - t0,
    )


def obligation_v(design=None, *, margin: float = 0.0, tol: float = 1e-6, front_larger_reverse: bool = False,
                 obligation_id: str = "V") -> ObligationResult:
    """Claim V (Thm 1, vertical): column neighbours never touch, given the design's gamma values.

    For every ratio the pair can have — each tabulated ``gamma(k)`` and each
    controller ratio ``alpha(k-1)/alpha(k)`` — and both shared centrelines,
    checks the fan of :func:`column_regions`.

    Parameters
    ----------
    design : TailDesign or None
    margin, tol : float, m
    front_larger_reverse : bool
        Use the reversed wake ordering for ``phi0 = pi`` (claim R).
    obligation_id : str
        Label of the result (``"V"``; :func:`obligation_r` reuses this check).

    Examples
    --------
    >>> r = obligation_v(tol=1e-4)
    >>> r.holds, round(r.least_found_m * 1000, 1)
    (True, 17.6)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    rows = []
    all_results = []
    holds = True
    for case in _ratio_cases(design):
        regs = column_regions(design, case["ratio"], phi0=0.0)
        regs += column_regions(design, case["ratio"], phi0=_PI, front_larger=front_larger_reverse)
        h, lb, (wreg, wres), results = _check_regions(design, "vertical", regs, margin=margin, tol=tol)
        holds &= h
        all_results.extend((reg, res, case) for reg, res in results)
        rows.append(
            {
                "ratio": case["ratio"],
                "sources": case["sources"],
                "holds": h,
                "lower_bound_m": _num(lb),
                "least_found_m": _num(wres.least_found),
                "witness_rad": list(wres.witness),
            }
        )
    reg, res, case = min(all_results, key=lambda t: t[1].least_found)
    lb = min(t[1].lower_bound for t in all_results)
    p0 = reg["phi0"][0]
    u, v = (res.witness[0] - p0) * math.cos(p0), (res.witness[1] - p0) * math.cos(p0)
    extra = {
        "phi0_rad": p0,
        "amplitudes_rad": {"front": abs(u), "rear": abs(v)},
        "ratio": case["ratio"],
        "sources": case["sources"],
        "cos_wt": 1.0 if reg["half"] > 0 else -1.0,
    }
    where = "reverse columns with the front boat's amplitude the larger" if front_larger_reverse else "the paper's ordering"
    return ObligationResult(
        id=obligation_id,
        claim=(
            "Column (vertical) neighbours, sharing phi0, never touch when the rear amplitude is up to gamma times "
            f"the front one (both capped at {design.amplitude_max:g} rad), for every tabulated gamma(k) and every "
            f"ratio alpha(k-1)/alpha(k) the controller produces ({where})."
        ),
        holds=holds,
        safety=obligation_id == "V",
        proven=True,
        min_clearance_m=lb,
        least_found_m=res.least_found,
        witness=_witness(design, "vertical", res, reg["label"], extra),
        method="region_min over the fan (2 triangles per centreline) for each distinct ratio",
        bound=_bound(design, margin, tol, lb),
        details={"ratios": rows},
        seconds=time.perf_counter() - t0,
    )


def obligation_d(design=None, *, margin: float = 0.0, tol: float = 1e-6) -> ObligationResult:
    """Claim D: diagonal neighbours cannot touch, at any angles.

    The bound ``2 sqrt(2) r_t - 2 r_max`` settles it when it exceeds the
    margin; otherwise both diagonal kinds are checked over the whole torus
    ``[-pi, pi]^2``.

    Examples
    --------
    >>> r = obligation_d()
    >>> r.holds, r.method.startswith("bound")
    (True, True)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    db = diagonal_bound(design, margin=margin)
    # boats farther apart than the four neighbour kinds whose tails still reach (centres closer than
    # 2 r_max + margin): each offset a kind of its own, settled by its disc bound or checked over all angles
    far = reach_kinds(design, margin=margin)
    far_open = [k for k, b in far.items() if not b > margin]
    claim = "Diagonal neighbours cannot touch at any pair of motor angles."
    if far:
        claim = ("Diagonal neighbours, and every farther pair of boats within reach of the tails "
                 f"({', '.join(far)}), cannot touch at any pair of motor angles.")
    if db["holds"] and not far_open:
        return ObligationResult(
            id="D", claim=claim, holds=True, safety=True, proven=True,
            min_clearance_m=db["bound_m"], least_found_m=None, witness=None,
            method="bound: 2 sqrt(2) r_t - 2 r_max (each outline lies in its disc of radius r_max)",
            bound={**_bound(design, margin, math.inf, db["bound_m"]), "statement": "exact: discs of radius r_max apart"},
            details={"diagonal_bound_m": db["bound_m"], **({"farther_kinds": far} if far else {})},
            seconds=time.perf_counter() - t0,
        )
    square = {"label": "all angles [-pi, pi]^2", "vertices": _hull([(-_PI, -_PI), (_PI, -_PI), (_PI, _PI), (-_PI, _PI)])}
    results = []
    for kind in (() if db["holds"] else ("diagonal-right", "diagonal-left")) + tuple(far_open):
        res = region_min(design, kind, square["vertices"], margin=margin, tol=tol, max_evaluations=1_000_000)
        results.append((kind, res))
    kind, res = min(results, key=lambda t: t[1].least_found)
    lb = min(r.lower_bound for _, r in results)
    holds = all(r.status == "safe" for _, r in results)
    return ObligationResult(
        id="D", claim=claim, holds=holds, safety=True, proven=True,
        min_clearance_m=lb, least_found_m=res.least_found,
        witness=_witness(design, kind, res, square["label"]),
        method=("region_min over the whole torus for "
                + ", ".join(k for k, _ in results) + " (their disc bounds did not settle them)"),
        bound=_bound(design, margin, tol, lb),
        details={"diagonal_bound_m": db["bound_m"], **({"farther_kinds": far} if far else {}),
                 "kinds": [{"pair": k, "status": r.status, "lower_bound_m": _num(r.lower_bound),
                            "least_found_m": _num(r.least_found), "witness_rad": list(r.witness)} for k, r in results]},
        seconds=time.perf_counter() - t0,
    )


def obligation_k(design=None, *, rel_tol: float = 0.01) -> ObligationResult:
    """Claim K: the wake tables agree, ``gamma(k) = alpha(k-1) / alpha(k)`` within ``rel_tol``.

    Examples
    --------
    >>> r = obligation_k()
    >>> r.holds, [round(f.data["relative_difference"], 3) for f in r.findings]
    (False, [0.073, 0.07])
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    if isinstance(rel_tol, bool) or not isinstance(rel_tol, (int, float)) or not rel_tol >= 0:
        raise ValueError(f"rel_tol={rel_tol!r} must be a number >= 0")
    rows, findings = [], []
    n_table = max(len(design.alpha), len(design.gamma))
    for w in wake_ratios(design):
        rel = abs(w["gamma_table"] - w["alpha_ratio"]) / w["alpha_ratio"]
        ok = rel <= rel_tol
        rows.append({**w, "relative_difference": rel, "agrees": ok, "beyond_table": w["k"] > n_table})
        if not ok:
            beyond = " (beyond the table, by the hold-last rule)" if w["k"] > n_table else ""
            findings.append(
                Finding(
                    "K",
                    f"gamma({w['k']}) = {w['gamma_table']:g}{beyond} but alpha({w['k'] - 1})/alpha({w['k']}) = "
                    f"{w['alpha_ratio']:.4f}: they differ by {rel * 100:.1f} %. The controller scales amplitudes by "
                    "1/alpha, so the ratio it produces is the alpha ratio; V is checked for both.",
                    {"k": w["k"], "gamma_table": w["gamma_table"], "alpha_ratio": w["alpha_ratio"],
                     "relative_difference": rel},
                )
            )
    return ObligationResult(
        id="K",
        claim="The wake compensation factors are the ratios of the thrust proportions: gamma(k) = alpha(k-1)/alpha(k).",
        holds=not findings, safety=False, proven=True,
        min_clearance_m=None, least_found_m=None, witness=None,
        method=f"arithmetic on the design's tables, relative tolerance {rel_tol:g}",
        bound={"relative_tolerance": rel_tol},
        details={"table": rows},
        findings=tuple(findings),
        seconds=time.perf_counter() - t0,
    )


def _adversarial_wrenches(lattice: Lattice, design: TailDesign, n_random: int, rng) -> list[np.ndarray]:
    """Wrenches that stress equal-force bits: random scales, and ones that zero or nearly zero a column's force."""
    f_ref = design.thrust_slope * (design.amplitude_max - design.amplitude_deadzone)
    xs = sorted({float(v) for v in lattice.x})
    n = float(lattice.n)
    sx = math.fsum(lattice.x)
    sxx = math.fsum(float(v) * float(v) for v in lattice.x)
    out = []
    for e in (-300, -12, -3, 0, 3, 100):
        for _ in range(max(1, n_random // 6)):
            out.append(rng.standard_normal(2) * f_ref * 10.0**e)
    for x0 in xs:
        # the force line through zero at this column: f(x) = c (x - x0); wrench b = P P^T (a, c)
        for c in (1.0, -1.0, 1e-3, 0.37):
            a = -c * x0
            out.append(np.array([n * a + sx * c, sx * a + sxx * c]))
            out.append(np.array([n * a + sx * c, np.nextafter(sx * a + sxx * c, np.inf)]))
    out.append(np.array([0.0, 0.0]))
    out.append(np.array([-0.0, 0.0]))
    out.append(np.array([5e-324, -5e-324]))
    return out


def obligation_a(design=None, lattices: Iterable[Lattice] | None = None, *, n_random: int = 60,
                 seed: int = 0) -> ObligationResult:
    """Claim A (App. A): equal ``x_i`` gives equal ``f_i`` — in floating point, as the allocation code computes it.

    For every lattice, over adversarial wrenches (random at scales from
    1e-300 to 1e100 of the actuator force, wrenches that put a column's force
    exactly at zero or one ulp off it, signed zeros, subnormals), checks that
    the boats of each column get bitwise-identical forces and the same
    centreline.  Sampled, not proven: the proof is the code's structure (one
    expression ``a + c x_i`` per boat with the column's one float ``x``).

    Examples
    --------
    >>> obligation_a(lattices=[Lattice.from_file("L")], n_random=12).holds
    True
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    if lattices is None:
        from ..model.lattice import PAPER_CONFIGS
        lattices = [Lattice.from_file(n, design=design) for n in PAPER_CONFIGS]
    rng = np.random.default_rng(seed)
    checked = 0
    n_lat = 0
    witness = None
    for lat in lattices:
        if not isinstance(lat, Lattice):
            raise ValueError(f"lattices contains {lat!r}; expected Lattice objects")
        if not lat.controllable:
            continue
        n_lat += 1
        cols = [np.array([lat.index_of(b) for b in col]) for col in lat.columns if len(col) > 1]
        if not cols:
            continue
        for w in _adversarial_wrenches(lat, design, n_random, rng):
            try:
                f = allocate(lat, w)
            except ValueError:
                continue  # a wrench whose forces overflow is refused, never allocated
            phi0, _ = amplitudes_for_forces(lat, design, f)
            checked += 1
            bits = f.view(np.int64)
            for idx in cols:
                if len(set(bits[idx].tolist())) > 1 or len(set(phi0[idx].tolist())) > 1:
                    witness = {"configuration": lat.label, "ascii": lat.to_ascii(),
                               "wrench": [float(w[0]), float(w[1])],
                               "column_ids": [lat.ids[i] for i in idx],
                               "forces_n": [float(v) for v in f[idx]], "phi0_rad": [float(v) for v in phi0[idx]]}
                    break
            if witness:
                break
        if witness:
            break
    holds = witness is None
    findings = ()
    if not holds:
        findings = (Finding("A", "boats of one column got different force bits or centrelines", witness),)
    return ObligationResult(
        id="A",
        claim="Boats with equal x (one column) get equal forces, hence equal phi0, for every wrench, as computed.",
        holds=holds, safety=True, proven=False,
        min_clearance_m=None, least_found_m=None, witness=witness,
        method=(f"sampled: {checked} (configuration, wrench) allocations over {n_lat} configurations, bitwise "
                f"comparison per column (seed {seed})"),
        bound={"statement": "sampled; the argument is allocate()'s single expression a + c*x_i per boat"},
        details={"allocations_checked": checked, "configurations": n_lat, "seed": seed},
        findings=findings,
        seconds=time.perf_counter() - t0,
    )


def _x_cases(design: TailDesign, transition: str, margin: float, tol: float, front_larger_reverse: bool = False):
    rows, worst = [], None
    holds = True
    lb_min = math.inf
    cases = [("horizontal", None)] + [("vertical", c) for c in _ratio_cases(design)]
    for kind, case in cases:
        ratio = 1.0 if case is None else case["ratio"]
        regs = transition_regions(design, kind=kind, transition=transition, ratio=ratio,
                                  front_larger_reverse=front_larger_reverse)
        h, lb, (wreg, wres), results = _check_regions(design, kind, regs, margin=margin, tol=tol)
        holds &= h
        lb_min = min(lb_min, lb)
        for reg, res in results:
            if worst is None or res.least_found < worst[2].least_found:
                worst = (kind, reg, res, case)
        rows.append({"pair": kind, "ratio": None if case is None else ratio,
                     "sources": None if case is None else case["sources"], "holds": h,
                     "lower_bound_m": _num(lb), "least_found_m": _num(wres.least_found),
                     "regions": _region_rows(results)})
    return holds, lb_min, worst, rows


def _other_model(transition: str) -> str:
    """The model a certificate contrasts with the declared one (``details.other_model``)."""
    return "synchronized" if transition != "synchronized" else "independent"


def obligation_x(design=None, *, margin: float = 0.0, transition: str | None = None, tol: float = 1e-5,
                 counterexample=None) -> ObligationResult:
    """Claim X (beyond the paper): cycle-boundary jumps are collision-free under the declared motor model.

    Checks :func:`transition_regions` for horizontal pairs and for column
    pairs at every ratio in use, under every motor model of
    :data:`~modboat_verify.model.design.MOTOR_MODELS`; the verdict is the
    one under ``transition``, a hazard under another model is a finding.
    Diagonal pairs are covered by D.

    Parameters
    ----------
    design : TailDesign or None
    margin, tol : float, m
    transition : {"synchronized", "equal-speed", "independent", "phase-locked"} or None
        The model assumed for the verdict (``phase-locked`` at the design's
        declared skews); None: the design's declaration
        (``independent`` where it declares none).
    counterexample : callable or None
        ``counterexample(model) -> dict or None``: a concrete reachable jump
        (configuration, commands, angles, clearance) to attach to a hazard;
        :func:`~modboat_verify.proof.certification.certify` passes one from its sweep.

    Returns
    -------
    ObligationResult
        ``details["models"]`` holds, per model, ``holds``, ``lower_bound_m``,
        ``least_found_m``, the witness angles and region, and the cases.

    Examples
    --------
    >>> r = obligation_x(tol=1e-3)
    >>> r.holds, r.details["transition"], {m: v["holds"] for m, v in r.details["models"].items()}
    (True, 'phase-locked', {'synchronized': True, 'equal-speed': True, 'independent': False, 'phase-locked': True})
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    if transition is None:
        transition = design.assumed_motor_model
    if transition not in TRANSITIONS:
        raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
    if transition == "phase-locked" and design.start_skew_s is None:
        raise ValueError("transition='phase-locked' needs a design that declares [motors] start_skew_s and "
                         "clock_offset_s")
    # phase-locked is checked at the design's declared skews, so only where the design declares them
    models_checked = [m for m in TRANSITIONS if m != "phase-locked" or design.start_skew_s is not None]
    # the models the verdict does not rest on are contrasts: their bounds to within 0.1 mm are enough
    per = {m: _x_cases(design, m, margin, tol if m == transition else max(tol, 1e-4)) for m in models_checked}
    holds, lb, worst, rows = per[transition]
    kind, reg, res, case = worst
    findings = []
    models = {}
    for m in models_checked:
        m_holds, m_lb, (mk, mreg, mres, _), m_rows = per[m]
        models[m] = {"holds": m_holds, "lower_bound_m": _num(m_lb), "least_found_m": _num(mres.least_found),
                     "pair": mk, "region": mreg["label"],
                     "witness_rad": [float(mres.witness[0]), float(mres.witness[1])], "cases": m_rows}
        if m_holds or m == transition:
            continue
        data = {"transition": m, "pair": mk, "region": mreg["label"],
                "phi_a_rad": mres.witness[0], "phi_b_rad": mres.witness[1],
                "clearance_m": float(signed_clearance(design, mk, *mres.witness)),
                "clearance_reference_m": _reference(design, mk, *mres.witness)}
        concrete = ""
        if counterexample is not None:
            ce = counterexample(m)
            if ce:
                data["counterexample"] = ce
                concrete = (f" Reached by the controller: configuration {ce['configuration']!r}, pair "
                            f"{ce['pair'][0]} {ce['pair'][1]}-{ce['pair'][2]}, jump '{ce.get('jump')}', clearance "
                            f"{ce['clearance_m'] * 1000:.2f} mm at ({ce['phi_a_rad']:.3f}, {ce['phi_b_rad']:.3f}) rad.")
        where = ("a point of a region that covers the paths" if m in ("equal-speed", "phase-locked") else "angles")
        findings.append(
            Finding(
                "X",
                f"Under the '{m}' motor model a cycle-boundary jump can make {mk} neighbours touch "
                f"({mreg['label']}; least clearance {mres.least_found * 1000:.2f} mm at {where} "
                f"({mres.witness[0]:.3f}, {mres.witness[1]:.3f}) rad).{concrete} The paper's proof covers only "
                "motion within a cycle; the jump between cycles depends on how the motors slew.",
                data,
            )
        )
    if not holds:
        data = {"transition": transition, "pair": kind, "region": reg["label"],
                "phi_a_rad": res.witness[0], "phi_b_rad": res.witness[1]}
        if counterexample is not None:
            ce = counterexample(transition)
            if ce:
                data["counterexample"] = ce
        findings.append(Finding("X", f"Under the declared '{transition}' model a cycle-boundary jump can make "
                                     f"{kind} neighbours touch ({reg['label']}; least clearance "
                                     f"{res.least_found * 1000:.2f} mm). In repair mode the guard stages such "
                                     "jumps through proven intermediate commands.", data))
    other = _other_model(transition)
    o_holds, o_lb, _, o_rows = per[other]
    return ObligationResult(
        id="X",
        claim=(f"The jump from one cycle's end to the next cycle's start never makes neighbours touch, for any "
               f"reachable pair of consecutive commands, with motors '{transition}'."),
        holds=holds, safety=True, proven=True,
        min_clearance_m=lb, least_found_m=res.least_found,
        witness=_witness(design, kind, res, reg["label"], {"transition": transition}),
        method=("region_min over convex hulls (synchronized), the two segment hulls of each piece (equal-speed), "
                "those hulls widened into bands by the declared skews (phase-locked) or bounding boxes "
                "(independent) of pairs of cycle-boundary sets, horizontal and column pairs, every ratio in use, "
                "under every motor model"),
        bound=_bound(design, margin, tol, lb),
        details={"transition": transition, "cases": rows, "models": models,
                 "other_model": {"transition": other, "holds": o_holds, "lower_bound_m": _num(o_lb), "cases": o_rows}},
        findings=tuple(findings),
        seconds=time.perf_counter() - t0,
    )


def obligation_r(design=None, *, margin: float = 0.0, tol: float = 1e-6) -> ObligationResult:
    """Claim R (beyond the paper): reverse swimming and the wake order.

    The paper counts ``k`` from the front of the column even when a column
    swims in reverse (``phi0 = pi``), though the wake of a boat swimming
    backwards trails forward.  If ``gamma`` follows the direction of travel
    (controller ``wake_direction="travel"``) the front boat of a reverse
    column gets the larger amplitude.  This re-runs V (and the jumps of X
    under the synchronized model) with that ordering.

    Examples
    --------
    >>> r = obligation_r(tol=1e-4)
    >>> r.holds
    True
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    v = obligation_v(design, margin=margin, tol=tol, front_larger_reverse=True, obligation_id="R")
    xh, xlb, xworst, xrows = _x_cases(design, "synchronized", margin, max(tol, 1e-5), front_larger_reverse=True)
    # first contact of reverse columns alone with the reversed ordering (forward columns are V's business)
    g_rev = _first_contact(
        lambda lo, hi: _fan_safe(design, lo, hi, design.amplitude_max, margin, (_PI,), True), 1.0, 64.0, 1e-4
    )[0]
    holds = v.holds and xh
    msg = (
        "In reverse (phi0 = pi) the paper still boosts the rear boats of a column, although a boat swimming "
        "backwards leaves its wake ahead of it, so it is the front boat that swims in the wake. "
    )
    if holds:
        msg += (f"If gamma follows the direction of travel, V still holds: least clearance "
                f"{v.min_clearance_m * 1000:.2f} mm (certified), and synchronized jumps stay safe "
                f"({xlb * 1000:.2f} mm).")
    else:
        msg += "If gamma follows the direction of travel, neighbours can touch: " + _r_failing_case(design, v, xh, xworst)
    if g_rev is not None:
        msg += f" With that ordering a reverse column first touches at ratio {g_rev:.4f}."
    witness, lb, least = v.witness, v.min_clearance_m, v.least_found_m
    # R's least clearance is over all its regions, the jumps included: when the jumps come closer than the
    # fans (or fail while the fans hold) the witness is the jump's
    if xworst is not None and ((v.holds and not xh) or (v.holds == xh and xlb < lb)):
        kind, reg, res, _case = xworst
        witness = _witness(design, kind, res, reg["label"], {"transition": "synchronized"})
        lb, least = min(lb, xlb), min(least, res.least_found)
    finding = Finding("R", msg, {"v_travel_holds": v.holds, "v_travel_min_clearance_m": v.min_clearance_m,
                                 "x_travel_synchronized_holds": xh, "x_travel_min_clearance_m": xlb,
                                 "gamma_max_reverse_travel": g_rev, "witness": witness})
    return dataclasses.replace(
        v,
        min_clearance_m=lb,
        least_found_m=least,
        witness=witness,
        claim=("With the wake order following the direction of travel (front boat boosted in reverse columns), "
               "column neighbours still never touch, within a cycle and across synchronized jumps."),
        holds=holds,
        safety=False,
        method=v.method + "; plus X's synchronized jump regions with the reversed ordering",
        details={**v.details, "x_synchronized": {"holds": xh, "lower_bound_m": _num(xlb), "cases": xrows},
                 "gamma_max_reverse_travel": g_rev},
        findings=(finding,),
        seconds=time.perf_counter() - t0,
    )


def _r_failing_case(design: TailDesign, v: ObligationResult, xh: bool, xworst) -> str:
    """The failing case of claim R in words: pair, region, angles and clearance."""
    if not v.holds:
        w = v.witness
        return (f"within a cycle, {w['pair']} neighbours ({w['region']}) reach clearance "
                f"{w['clearance_m'] * 1000:.2f} mm at angles ({w['phi_a_rad']:.3f}, {w['phi_b_rad']:.3f}) rad.")
    kind, reg, res, _case = xworst
    c = float(signed_clearance(design, kind, *res.witness))
    return (f"V still holds (least clearance {v.min_clearance_m * 1000:.2f} mm), but a synchronized cycle-boundary "
            f"jump of {kind} neighbours ({reg['label']}) reaches clearance {c * 1000:.2f} mm at angles "
            f"({res.witness[0]:.3f}, {res.witness[1]:.3f}) rad.")
