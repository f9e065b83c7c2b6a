"""Certification: every safety claim of the paper, machine-checked for one design (docs/conventions.md §5).

:func:`certify` runs the proof obligations of :mod:`modboat_verify.proof.obligations`
(H, V, A, B, D, K, X, R) and a sweep of the controller's reachable commands
over configurations (the paper's by default, every fixed polyomino up to
``max_boats`` on request), and returns a :class:`Certificate`.

What is proven and what is sampled
----------------------------------
- H, V, D, X and B are region checks (:func:`~modboat_verify.kernel.checker.region_min`):
  a ``safe`` answer is a proof over the continuum of angles, from kernel
  samples, the kernel error bound and the Lipschitz constant ``r_max`` per
  angle.  Their regions contain every pair motion the controller can command
  in any configuration: a horizontal (or diagonal) pair's boats choose
  centrelines and amplitudes in ``[0, A_max]`` freely (H), a column pair
  shares its centreline (A) and its amplitude ratio lies between 1 and the
  wake ratio (V), and every cycle-boundary jump starts and ends at boundary
  points of those sets (X).  That containment is what lets a configuration-free
  proof cover every configuration; the certificate says so.
- The configuration sweep is **sampled**: wrenches over the range the
  actuators allow (and beyond it, where amplitudes saturate) →
  :func:`~modboat_verify.model.allocation.allocate` → the controller's amplitudes →
  every neighbour pair's cycle and cycle-boundary jumps.  It reports how close
  real commands come, per pair kind and configuration, and gives concrete
  counterexamples (configuration, wrenches, commands, angles, clearance) for
  hazards the region checks find under the other motor model.
- A (column sign sharing) is sampled over adversarial wrenches, in floating
  point as the allocation code computes it.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DesignError, LatticeError
from ..kernel.checker import TRANSITIONS, PairChecker, clearance_field
from ..kernel.clearance import _check_margin, kernel_error_bound
from ..model.design import TailDesign
from ..model.lattice import PAPER_CONFIGS, POLYOMINO_COUNTS, Lattice, fixed_polyominoes
from .executor import Executor
from .gamma import obligation_b
from .obligations import _other_model, obligation_a, obligation_d, obligation_h, obligation_k, obligation_r, obligation_v, obligation_x
from .results import Finding, OBLIGATION_IDS, PAPER_GAMMA_MAX, _reference
from .tolerances import timing_tolerances

if TYPE_CHECKING:  # annotations only
    from .executor import Executor
from .certificate import Certificate, _jsonable
from .configurations import (
    _KINDS,
    NAMED_SWEEP,
    POLYOMINO_SWEEP,
    SweepSettings,
    refine_entry,
    sweep_configuration,
)

__all__ = ['certify']
_PI = math.pi


# ---------------------------------------------------------------------- inputs
def _check_design_arg(design) -> TailDesign:
    if design is None:
        return TailDesign.modboat()
    if isinstance(design, TailDesign):
        return design
    if isinstance(design, (str, bytes)) or hasattr(design, "__fspath__"):
        return TailDesign.from_toml(design)
    raise DesignError(f"design={design!r} must be a TailDesign, a design file path or None")


def _check_table(name: str, values, design: TailDesign) -> list[float] | None:
    if values is None:
        return None
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise DesignError(f"{name}={values!r} must be a list of numbers")
    vals = list(values)
    if not vals:
        raise DesignError(f"{name}=[] must list at least one value")
    for i, v in enumerate(vals):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v) or v <= 0:
            raise DesignError(f"{name}[{i}]={v!r} must be a positive finite number")
    return [float(v) for v in vals]


def _configurations(configurations, design: TailDesign) -> list[Lattice]:
    if configurations is None:
        configurations = PAPER_CONFIGS
    if isinstance(configurations, (str, Lattice)):
        configurations = [configurations]
    out = []
    for c in configurations:
        if isinstance(c, Lattice):
            out.append(c)
        elif isinstance(c, str) or hasattr(c, "__fspath__"):
            out.append(Lattice.from_file(c, design=design))
        else:
            raise LatticeError(f"configurations contains {c!r}; expected names, paths or Lattice objects")
    return out


# ---------------------------------------------------------------------- certify
def certify(
    design: TailDesign | str | None = None,
    *,
    gammas: Iterable[float] | None = None,
    alphas: Iterable[float] | None = None,
    margin: float = 0.0,
    configurations: Iterable[str | Lattice] | None = None,
    max_boats: int | None = None,
    transition: str | None = None,
    tol: float = 1e-6,
    precision: float = 1e-4,
    progress: Callable[[str], None] | None = None,
    named_sweep: SweepSettings | None = None,
    polyomino_sweep: SweepSettings | None = None,
    on_step: Callable[[int, int], None] | None = None,
    hints: bool = False,
    hint_margin: float = 1e-3,
    hint_seconds: float | None = None,
    executor: Executor | None = None,
    tolerance_precision_s: float = 1e-3,
) -> Certificate:
    """Check every claim of docs/conventions.md §5 for a design and return a :class:`Certificate`.

    Parameters
    ----------
    design : TailDesign, path or None
        Default the paper's design (embedded).
    gammas, alphas : sequence of float, optional
        Replace the design's wake tables ``gamma(k)``, ``alpha(k)``, k = 1, 2, ...
    margin : float, m
        Clearance that counts as safe (safe means clearance > margin).
    configurations : iterable of str, path or Lattice, optional
        Default: the paper's configurations (:data:`~modboat_verify.model.lattice.PAPER_CONFIGS`).
    max_boats : int, optional
        Also sweep every fixed polyomino of 1..max_boats cells (those at least
        two columns wide; all are counted in ``by_size``).
    transition : {"synchronized", "equal-speed", "independent", "phase-locked"} or None
        Motor model of the verdict for cycle-boundary jumps; None (default):
        the design's declaration, ``independent`` where it declares none.
        Claim X is checked under every model either way.  Under
        ``phase-locked`` the verdict also needs H and V to hold at the
        declared clock offset (the tolerances below).
    tolerance_precision_s : float, s
        Bracket width of the timing-tolerance bisections
        (:func:`~modboat_verify.proof.tolerances.timing_tolerances`), run when
        the verdict's model is ``phase-locked``; ``tolerances`` is None
        otherwise.
    tol : float, m
        Refinement tolerance of the H, V, D, R region checks.
    precision : float
        Bracket width of the gamma_max bisection.
    progress : callable, optional
        Called with one-line progress messages during long sweeps.
    named_sweep, polyomino_sweep : SweepSettings, optional
        Sampling density of the configuration sweep.
    hints : bool
        For each obligation that fails or holds with less than
        ``hint_margin`` (m) left, find the nearest safe change along each
        parameter that matters (:func:`~modboat_verify.design_tools.hints.design_hints`).
        Off by default here, so that a certificate depends on its inputs only;
        ``modboat-verify certify`` turns it on with a time budget.
    hint_margin : float, m
    hint_seconds : float or None, s
        Time budget of the hint search (None: search to the end); hints the
        budget cut short say so.
    executor : Executor, optional
        Where the hints' checks and the polyomino sweep run
        (:func:`~modboat_verify.proof.executor.make_executor`); default this process.
    on_step : callable, optional
        Called as ``on_step(done, total)`` after each unit of work (the
        fields, each obligation, each configuration swept), e.g. to drive a
        progress bar.

    Returns
    -------
    Certificate

    Raises
    ------
    DesignError, LatticeError, ValueError
        Invalid inputs (the message names the field and value).

    Examples
    --------
    >>> cert = certify(configurations=["square"])      # doctest: +SKIP
    >>> cert.verdict, round(cert.gamma_max["capped"], 2)  # doctest: +SKIP
    ('safe', 2.76)
    """
    t_all = time.perf_counter()
    design = _check_design_arg(design)
    g = _check_table("gammas", gammas, design)
    a = _check_table("alphas", alphas, design)
    wake = {}
    if g is not None:
        wake["gamma"] = g
    if a is not None:
        wake["alpha"] = a
    if wake:
        design = design.replace(wake=wake)
    margin = _check_margin(margin)
    if transition is None:
        transition = design.assumed_motor_model
    if transition not in TRANSITIONS:
        raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
    if max_boats is not None and (isinstance(max_boats, bool) or not isinstance(max_boats, (int, np.integer))
                                  or not 1 <= max_boats <= 12):
        raise ValueError(f"max_boats={max_boats!r} must be an integer from 1 to 12")
    if hint_seconds is not None and (isinstance(hint_seconds, bool) or not isinstance(hint_seconds, (int, float))
                                     or not hint_seconds >= 0):
        raise ValueError(f"hint_seconds={hint_seconds!r} must be a time budget >= 0 (s), or None for none")
    named_sweep = named_sweep or NAMED_SWEEP
    polyomino_sweep = polyomino_sweep or POLYOMINO_SWEEP
    say = progress or (lambda msg: None)
    lattices = _configurations(configurations, design)
    timings: dict[str, float] = {}
    steps = [0, 1 + len(OBLIGATION_IDS) + len(lattices)]
    if max_boats is not None:
        steps[1] += sum(POLYOMINO_COUNTS[: int(max_boats)])  # max_boats <= 12: every count is tabled

    def step():
        steps[0] += 1
        if on_step is not None:
            on_step(steps[0], steps[1])

    t = time.perf_counter()
    say("building clearance fields")
    for kind in ("vertical", "horizontal", "diagonal-right", "diagonal-left"):
        clearance_field(design, kind)
    checker = PairChecker(design, margin=margin)
    timings["fields"] = time.perf_counter() - t
    step()

    results = {}
    for oid, fn in (
        ("H", lambda: obligation_h(design, margin=margin, tol=tol)),
        ("V", lambda: obligation_v(design, margin=margin, tol=tol)),
        ("D", lambda: obligation_d(design, margin=margin, tol=tol)),
        ("B", lambda: obligation_b(design, margin=margin, precision=precision)),
        ("K", lambda: obligation_k(design)),
    ):
        say(f"obligation {oid}")
        t = time.perf_counter()
        results[oid] = fn()
        timings[oid] = time.perf_counter() - t
        step()

    # configuration sweep (sampled)
    t = time.perf_counter()
    by_size: dict[str, int] = {}
    sweeps = []
    one_column = 0
    named_rows = []
    for lat in lattices:
        by_size[str(lat.n)] = by_size.get(str(lat.n), 0) + 1
        if not lat.controllable:
            one_column += 1
            named_rows.append({"name": lat.name, "ascii": lat.to_ascii(), "n_boats": lat.n, "swept": False,
                               "reason": "one column wide: not controllable"})
            step()
            continue
        say(f"sweeping configuration {lat.label!r}")
        s = sweep_configuration(lat, design, checker, settings=named_sweep, transition=transition)
        sweeps.append(s)
        named_rows.append(_named_row(lat, s))
        step()
    n_certified = len(sweeps)
    if max_boats is not None:
        poly, by_size, poly_one_column, n_swept = _polyomino_sweep(
            design, margin, int(max_boats), polyomino_sweep, transition, executor, step, say)
        sweeps += poly
        one_column += poly_one_column
        n_certified += n_swept
    timings["configurations"] = time.perf_counter() - t

    def counterexample(model):
        best = None
        if model == transition:
            key = "jump"
        elif model == _other_model(transition):
            key = "jump_other"
        else:
            return None  # the sweep samples the declared model and the one it is contrasted with
        for s in sweeps:
            for kind, e in s["kinds"].items():
                v = e.get(key)
                if v and v["unsafe"] and (best is None or v["lower_bound_m"] < best[0]["lower_bound_m"]):
                    best = (v, s)
        if best is None:
            return None
        v = refine_entry(design, best[0], margin)
        best = {**v["counterexample"], "clearance_m": v["least_found_m"]}
        if best is not None:
            best["clearance_reference_m"] = _reference(design, best["pair"][0], best["phi_a_rad"], best["phi_b_rad"])
        return best

    for oid, fn in (
        ("X", lambda: obligation_x(design, margin=margin, transition=transition, counterexample=counterexample)),
        ("R", lambda: obligation_r(design, margin=margin, tol=tol)),
        ("A", lambda: obligation_a(design, [*(lat for lat in lattices if lat.controllable),
                                                *_sample_polyominoes(max_boats, design)])),
    ):
        say(f"obligation {oid}")
        t = time.perf_counter()
        results[oid] = fn()
        timings[oid] = time.perf_counter() - t
        step()

    tolerances = None
    if transition == "phase-locked":
        say("timing tolerances")
        t = time.perf_counter()
        tolerances = timing_tolerances(design, margin=margin, precision_s=tolerance_precision_s)
        timings["tolerances"] = time.perf_counter() - t
    obligations = tuple(results[o] for o in OBLIGATION_IDS)
    findings = [f for o in obligations for f in o.findings]
    tolerance_ok = True
    if transition == "phase-locked":
        # X at the declared skews is obligation X; H and V at the declared clock offset are the tolerance's
        tolerance_ok = bool(tolerances and tolerances["clock_offset_s"]["declared_within"]
                            and tolerances["start_skew_s"]["declared_within"])
        if not tolerance_ok:
            findings.append(Finding("tolerances", "the declared start skew or clock offset exceeds what the design "
                                                  "is proven to tolerate", tolerances))
    worst = _worst(sweeps, design, margin)
    sweep_unsafe = sum(s["unsafe"]["cycle"] + s["unsafe"]["jump"] for s in sweeps)
    if sweep_unsafe:
        w = min((e for k in worst.values() if k for e in (k["cycle"], k["jump"]) if e["least_found_m"] is not None),
                key=lambda e: e["least_found_m"])
        findings.append(Finding("sweep", f"{sweep_unsafe} sampled pair motions reach clearance <= margin under "
                                             f"the declared model; least {w['least_found_m'] * 1000:.3f} mm", w))
    verdict_ok = all(o.holds for o in obligations if o.safety) and sweep_unsafe == 0 and tolerance_ok
    conf = {
        "by_size": by_size,
        "enumerated_polyominoes_up_to": max_boats,
        "certified": n_certified,
        "one_column": one_column,
        "commands": int(sum(s["commands"] for s in sweeps)),
        "sampled": {
            "what": ("wrench samples -> allocate -> controller amplitudes (wake_rule 'amplitude', wake_direction "
                     "'forward') -> each neighbour pair's cycle segment and cycle-boundary jumps (reverse the "
                     "wrench, safe stop, start from a stop, next and random other sample)"),
            "named": named_sweep.to_dict(),
            "polyominoes": polyomino_sweep.to_dict() if max_boats is not None else None,
            "statement": ("sampled, not a proof; every sampled pair motion lies inside the H/V/X regions, which "
                          "are proven for the continuum and cover every reachable command"),
        },
        "unsafe_sampled": {"cycle": int(sum(s["unsafe"]["cycle"] for s in sweeps)),
                           "jump": int(sum(s["unsafe"]["jump"] for s in sweeps)),
                           "jump_other_model": int(sum(s["unsafe"]["jump_other"] for s in sweeps))},
        "worst": worst,
        "named": named_rows,
    }
    b = results["B"].details
    gmax = {"uncapped": b["gamma_max"]["uncapped"], "capped": b["gamma_max"]["capped"],
            "uncapped_reverse": b["gamma_max"]["uncapped_reverse"], "precision": precision,
            "uncapped_bracket": b["uncapped"]["bracket"], "capped_bracket": b["capped"]["bracket"],
            "paper": PAPER_GAMMA_MAX}
    rigour = {
        "lipschitz_m_per_rad": design.r_max,
        "kernel_error_m": kernel_error_bound(design),
        "region_tol_m": tol,
        "proven": [o.id for o in obligations if o.proven and o.min_clearance_m is not None] + ["B"],
        "sampled": ["A", "configurations"],
        "statement": ("A region check is a proof for the continuum of angles: the true clearance is at least the "
                      "kernel sample minus kernel_error_m minus lipschitz_m_per_rad times the L1 angle distance to "
                      "the sample, refined until that bound exceeds the margin. Sampled results are evidence only."),
    }
    t = time.perf_counter()
    hint_rows = _hints(design, results, margin, transition, hint_margin, hint_seconds, executor, say) if hints else []
    timings["hints"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_all
    return Certificate(
        verdict="safe" if verdict_ok else "unsafe",
        design=design,
        margin_m=margin,
        transition=transition,
        obligations=obligations,
        findings=tuple(findings),
        configurations=_jsonable(conf),
        gamma_max=gmax,
        rigour=rigour,
        timings_s=timings,
        hints=tuple(hint_rows),
        tolerances=_jsonable(tolerances) if tolerances is not None else None,
    )


def _polyomino_sweep(design, margin, max_boats, settings, transition, executor, step, say):
    """Every fixed polyomino of 1..max_boats cells, in chunks on the executor (see :func:`sweep_polyomino_chunk`).

    Returns the chunks' summaries (each shaped like a configuration's sweep, so
    the worst entries and counterexamples are picked as for named
    configurations), the count by size, the one-column count and the number swept.
    """
    from .configurations import pack_polyominoes, sweep_polyomino_chunk
    from .executor import SerialExecutor

    ex = executor or SerialExecutor()
    by_size, tasks = {}, []
    base = {"design": design.to_sections(), "name": design.name, "margin_m": margin,
            "settings": settings.to_dict(), "transition": transition}
    for n in range(1, max_boats + 1):
        count = 0
        for packed in pack_polyominoes(n, _CHUNK):
            tasks.append({**base, "packed_cells": packed})
            count += len(packed["cells"]) // (2 * n)
        by_size[str(n)] = count
    say(f"polyominoes: {sum(by_size.values())} in {len(tasks)} chunks on {ex.name}")

    def done(i, r):
        for _ in range(r["swept"] + r["one_column"]):
            step()

    chunks = ex.map(sweep_polyomino_chunk, tasks, done=done)
    out = []
    for c in chunks:
        out += c["sweeps"]
    return out, by_size, sum(c["one_column"] for c in chunks), sum(c["swept"] for c in chunks)


_CHUNK = 400  # polyominoes per task: large enough to share pair motions, small enough to spread over workers


def _sample_polyominoes(max_boats, design, per_size: int = 40) -> list[Lattice]:
    """A deterministic subset of polyominoes (every k-th) for claim A's allocation check."""
    if max_boats is None:
        return []
    out = []
    for n in range(2, int(max_boats) + 1):
        # every step-th of the enumeration, streamed (max_boats <= 12: the counts are tabled)
        step = max(1, POLYOMINO_COUNTS[n - 1] // per_size)
        for cells in itertools.islice(fixed_polyominoes(n), 0, None, step):
            lat = Lattice.from_cells(cells, design=design)
            if lat.controllable:
                out.append(lat)
    return out


def _named_row(lat: Lattice, s: dict) -> dict:
    row = {"name": lat.name, "ascii": lat.to_ascii(), "n_boats": lat.n, "swept": True, "commands": s["commands"],
           "unsafe": s["unsafe"], "least_clearance_m": {}}
    for kind, e in s["kinds"].items():
        row["least_clearance_m"][kind] = {m: e[m]["least_found_m"] for m in ("cycle", "jump", "jump_other")}
    return row


def _worst(sweeps: list[dict], design: TailDesign, margin: float) -> dict:
    """Per pair kind and motion, the configuration with the least sampled clearance (refined if it was not)."""
    out = {}
    for kind in _KINDS:
        best = {}
        for motion in ("cycle", "jump", "jump_other"):
            cand = None
            for s in sweeps:
                e = s["kinds"].get(kind, {}).get(motion)
                if e is None:
                    continue
                if cand is None or e["lower_bound_m"] < cand[0]["lower_bound_m"]:
                    cand = (e, s)
            if cand is None:
                best[motion] = None
                continue
            e, s = cand
            refine_entry(design, e, margin)
            best[motion] = {**e, "configuration": s["name"]}
        out[kind] = best if best.get("cycle") else None
    return out


def _hints(design, results, margin, transition, hint_margin, hint_seconds, executor, say) -> list[dict]:
    """What to change, for the obligations that fail or hold with little margin (see :mod:`.hints`)."""
    from ..design_tools.hints import design_hints

    if isinstance(hint_margin, bool) or not isinstance(hint_margin, (int, float)) or not hint_margin >= 0:
        raise ValueError(f"hint_margin={hint_margin!r} must be a length >= 0 (m)")
    budget = "" if hint_seconds is None else f" (time budget {hint_seconds:g} s)"
    say(f"hints: bisecting the parameters of obligations that fail or hold with little margin{budget}")
    return design_hints(design, results, margin=margin, transition=transition, small_margin=float(hint_margin),
                        executor=executor, seconds=hint_seconds)
