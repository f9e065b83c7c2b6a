"""Certification: every safety claim of the paper, machine-checked for one design (SPEC §5).

:func:`certify` runs the proof obligations of :mod:`modboat_verify.obligations`
(H, V, A, B, D, K, X, R) and a sweep of the controller's reachable commands
over configurations (the paper's by default, every fixed polyomino up to
``max_boats`` on request), and returns a :class:`Certificate`.

What is proven and what is sampled
----------------------------------
- H, V, D, X and B are region checks (:func:`~modboat_verify.checker.region_min`):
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
  :func:`~modboat_verify.allocation.allocate` → the controller's amplitudes →
  every neighbour pair's cycle and cycle-boundary jumps.  It reports how close
  real commands come, per pair kind and configuration, and gives concrete
  counterexamples (configuration, wrenches, commands, angles, clearance) for
  hazards the region checks find under the other motor model.
- A (column sign sharing) is sampled over adversarial wrenches, in floating
  point as the allocation code computes it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from . import __version__
from .allocation import allocate
from .checker import PairChecker, clearance_field, region_min
from .clearance import _check_margin, kernel_error_bound
from .controller import amplitudes_for_forces
from .design import TailDesign
from .errors import DesignError, LatticeError
from .lattice import PAPER_CONFIGS, Lattice, fixed_polyominoes
from . import obligations as _ob

__all__ = ["Certificate", "certify", "SCHEMA_VERSION", "sweep_configuration", "refine_entry", "SweepSettings", "format_summary"]

SCHEMA_VERSION = "modboat-verify.certificate/1"
_PI = math.pi
_KINDS = ("vertical", "horizontal", "diagonal-right", "diagonal-left")


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """How densely the configuration sweep samples the controller's commands.

    Attributes
    ----------
    directions : int
        Wrench directions, evenly spaced on the ellipse ``(F_ref cos t, tau_ref sin t)``.
    magnitudes : tuple of float
        Multiples of the reference wrench per direction; values above 1 drive
        most boats into saturation (amplitude ``A_max``).
    random_jumps : int
        Extra cycle-boundary jumps per command to a seeded random other command.
    seed : int
    report_tol : float, m
        Precision of the per-region lower bounds (decided against the margin
        exactly; bounds brought within this of the best the field gives).
    """

    directions: int = 24
    magnitudes: tuple[float, ...] = (0.1, 0.35, 0.7, 1.0, 1.5, 4.0)
    random_jumps: int = 1
    seed: int = 0
    report_tol: float = 1e-3

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


NAMED_SWEEP = SweepSettings()
POLYOMINO_SWEEP = SweepSettings(directions=12, magnitudes=(0.2, 0.7, 1.5, 4.0), random_jumps=0)


# ---------------------------------------------------------------------- certificate
@dataclasses.dataclass(frozen=True)
class Certificate:
    """The outcome of :func:`certify`.

    Attributes
    ----------
    verdict : {"safe", "unsafe"}
        ``safe`` when every safety obligation (H, V, A, B, D, X) holds and the
        sweep found no contact under the declared motor model.
    design : TailDesign
    margin_m : float
    transition : str
    obligations : tuple of ObligationResult
    findings : tuple of Finding
    configurations : dict
        ``by_size``, ``certified``, ``worst`` per pair kind, ``named`` rows.
    gamma_max : dict
        ``uncapped`` and ``capped`` (None: no contact up to the search limit).
    timings_s : dict
    """

    verdict: str
    design: TailDesign
    margin_m: float
    transition: str
    obligations: tuple
    findings: tuple
    configurations: dict
    gamma_max: dict
    rigour: dict
    timings_s: dict

    @property
    def safe(self) -> bool:
        return self.verdict == "safe"

    def obligation(self, oid: str):
        """The :class:`~modboat_verify.obligations.ObligationResult` with this id."""
        for o in self.obligations:
            if o.id == oid:
                return o
        raise KeyError(f"no obligation {oid!r}; have {[o.id for o in self.obligations]}")

    def to_dict(self, *, timings: bool = True) -> dict:
        """JSON-ready certificate in the versioned schema of ``proofs/schema.md``.

        Parameters
        ----------
        timings : bool
            Include wall-clock timings (leave them out to compare certificates).
        """
        out = {
            "schema": SCHEMA_VERSION,
            "tool_version": __version__,
            "verdict": self.verdict,
            "design": self.design.to_dict(),
            "margin_m": self.margin_m,
            "transition": self.transition,
            "gamma_max": self.gamma_max,
            "rigour": self.rigour,
            "obligations": [o.to_dict(timings=timings) for o in self.obligations],
            "findings": [f.to_dict() for f in self.findings],
            "configurations": self.configurations,
        }
        if timings:
            out["timings_s"] = {k: round(v, 3) for k, v in self.timings_s.items()}
        return _jsonable(out)

    def to_json(self, *, timings: bool = True, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(timings=timings), indent=indent, allow_nan=False)

    def summary(self) -> str:
        """A readable plain-text certificate (lengths in mm, angles in rad)."""
        return format_summary(self)


def _jsonable(obj):
    """Replace non-finite floats by strings / None and numpy scalars by Python ones, recursively."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    return obj


def _mm(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, str):
        return v
    return f"{v * 1000:.3f} mm"


def format_summary(cert: Certificate) -> str:
    """Plain-text rendering of a certificate (what ``modboat-verify certify`` prints)."""
    d = cert.design
    lines = [
        f"modboat-verify {__version__} certificate for design {d.name!r} (sha256 {d.content_hash()[:12]})",
        f"verdict: {cert.verdict.upper()}   margin {cert.margin_m * 1000:g} mm   motors at cycle changes: "
        f"{cert.transition}",
        f"rigour: Lipschitz {d.r_max * 1000:.1f} mm/rad per angle, kernel error <= "
        f"{kernel_error_bound(d) * 1e6:.3f} um; region checks are proofs over the continuum, the configuration "
        "sweep is sampled",
        "",
        "obligations:",
    ]
    for o in cert.obligations:
        tag = "holds" if o.holds else ("FAILS" if o.safety else "fails (finding)")
        how = "proof" if o.proven else "sampled"
        extra = ""
        if o.min_clearance_m is not None:
            extra = f"  min clearance {_mm(o.min_clearance_m)} (certified lower bound)"
            if o.witness:
                extra += f" at ({o.witness['phi_a_rad']:.3f}, {o.witness['phi_b_rad']:.3f}) rad"
        if o.id == "B":
            g = cert.gamma_max
            cap = "none" if g["capped"] is None else f"{g['capped']:.4f}"
            unc = "none" if g["uncapped"] is None else f"{g['uncapped']:.4f}"
            extra = (f"  gamma_max uncapped {unc}, capped {cap} (+-{g['precision']:g}); largest ratio in use "
                     f"{o.details['largest_ratio_in_use']:.4f}; paper ~1.9")
        if o.id == "A":
            extra = f"  {o.details['allocations_checked']} allocations, bitwise per column"
        lines.append(f"  {o.id}  {tag:<16} [{how}]{extra}")
    conf = cert.configurations
    lines += ["", f"configurations: {conf['certified']} swept ({conf['commands']} commands, sampled), "
                  f"{conf['one_column']} one-column skipped; by size {conf['by_size']}"]
    for kind, w in conf["worst"].items():
        if w is None:
            continue
        lines.append(
            f"  {kind:<15} least clearance cycle {_mm(w['cycle']['least_found_m'])} ({w['cycle']['configuration']}), "
            f"jump {_mm(w['jump']['least_found_m'])} ({w['jump']['configuration']})"
        )
    if cert.findings:
        lines += ["", f"findings ({len(cert.findings)}):"]
        for f in cert.findings:
            lines.append(f"  [{f.id}] {f.message}")
    lines.append("")
    lines.append("timings: " + ", ".join(f"{k} {v:.1f} s" for k, v in cert.timings_s.items()))
    return "\n".join(lines)


# ---------------------------------------------------------------------- sweep
def _wrenches(lattice: Lattice, design: TailDesign, settings: SweepSettings) -> np.ndarray:
    """Sampled wrenches (F N, tau N m): an ellipse of directions x magnitudes, column-zero lines, and zero."""
    f_ref = design.thrust_slope * (design.amplitude_max - design.amplitude_deadzone)
    x = np.asarray(lattice.x, dtype=float)
    big_f = lattice.n * f_ref
    big_t = f_ref * float(np.sum(np.abs(x)))
    th = 2.0 * _PI * np.arange(settings.directions) / settings.directions
    out = [np.zeros(2)]
    for s in settings.magnitudes:
        out.extend(np.column_stack([s * big_f * np.cos(th), s * big_t * np.sin(th)]))
    n = float(lattice.n)
    sx = math.fsum(float(v) for v in x)
    sxx = math.fsum(float(v) * float(v) for v in x)
    for x0 in sorted(set(x.tolist())):
        # force line through zero at this column: that column stops while the others swim
        for c in (f_ref / lattice.pitch, -f_ref / lattice.pitch):
            a = -c * x0
            out.append(np.array([n * a + sx * c, sx * a + sxx * c]))
    return np.array(out, dtype=float)


def _pair_index(lattice: Lattice, kinds: Sequence[str]):
    rows = [(k, lattice.index_of(a), lattice.index_of(b)) for k, a, b in lattice.pairs() if k in kinds]
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), []
    kc = np.array([_KINDS.index(k) for k, _, _ in rows], dtype=np.int64)
    ia = np.array([r[1] for r in rows], dtype=np.int64)
    ib = np.array([r[2] for r in rows], dtype=np.int64)
    return kc, ia, ib, rows


def _batch(checker: PairChecker, kinds: np.ndarray, regions: np.ndarray, report_tol: float):
    """Check regions, each distinct (kind, region) once."""
    if len(kinds) == 0:
        return None
    key = np.concatenate([kinds[:, None].astype(float), regions.reshape(len(kinds), -1)], axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = np.asarray(inv).reshape(-1)
    res = checker.check(uniq[:, 0].astype(np.int64), uniq[:, 1:].reshape(len(uniq), -1, 2),
                        tol=math.inf, report_tol=report_tol)
    return res, inv


def sweep_configuration(lattice: Lattice, design: TailDesign, checker: PairChecker, *,
                        settings: SweepSettings | None = None, transition: str = "synchronized",
                        refine: bool = True) -> dict:
    """Sample the controller's commands on one configuration and check every neighbour pair's motion.

    Parameters
    ----------
    lattice : Lattice
        At least two columns wide.
    design : TailDesign
    checker : PairChecker
        For this design and the certificate's margin.
    settings : SweepSettings, optional
    transition : {"synchronized", "independent"}
        The declared motor model; jumps are also checked under the other one.
    refine : bool
        Re-check the worst region of each pair kind and motion with a tight
        tolerance, for its least clearance and the angles where it occurs
        (see :func:`refine_entry`); without it only lower bounds are reported.

    Returns
    -------
    dict
        ``commands`` (number), and per pair kind and motion (``cycle``, ``jump``
        under the declared model, ``jump_other``): the least clearance found,
        its certified lower bound, the number of unsafe regions and a concrete
        counterexample for the least one.

    Examples
    --------
    >>> d = TailDesign.modboat()
    >>> s = sweep_configuration(Lattice.from_file("square"), d, PairChecker(d))
    >>> s["unsafe"]["cycle"], s["unsafe"]["jump"]
    (0, 0)
    """
    settings = settings or NAMED_SWEEP
    if transition not in ("synchronized", "independent"):
        raise ValueError(f"transition={transition!r} is unknown; use 'synchronized' or 'independent'")
    lattice.check_controllable()
    other = "independent" if transition == "synchronized" else "synchronized"
    kinds = _KINDS if not checker.diagonal["holds"] else ("vertical", "horizontal")
    kc, ia, ib, rows = _pair_index(lattice, kinds)
    wr = _wrenches(lattice, design, settings)
    m = len(wr)
    phi0 = np.empty((m, lattice.n))
    amp = np.empty((m, lattice.n))
    for i, w in enumerate(wr):
        phi0[i], amp[i] = amplitudes_for_forces(lattice, design, allocate(lattice, w))
    sign = np.where(phi0 == 0.0, 1.0, -1.0)
    bnd = phi0 + amp * sign  # cycle-boundary angles (cos(wt) = 1)
    low = phi0 - amp * sign  # half-cycle angles (cos(wt) = -1)
    out = {"name": lattice.name or lattice.to_ascii(), "ascii": lattice.to_ascii(), "n_boats": lattice.n,
           "commands": m, "pairs": len(rows), "unsafe": {"cycle": 0, "jump": 0, "jump_other": 0}, "kinds": {}}
    if not rows:
        return out
    npair = len(rows)

    # cycles: segment from the cos(wt) = -1 point to the boundary point, per command and pair
    cyc = np.empty((m, npair, 2, 2))
    cyc[:, :, 0, 0] = low[:, ia]
    cyc[:, :, 0, 1] = low[:, ib]
    cyc[:, :, 1, 0] = bnd[:, ia]
    cyc[:, :, 1, 1] = bnd[:, ib]

    # jumps: (from, to) command pairs; "stop" rows are commands with amplitude 0 on the same centrelines
    rng = np.random.default_rng(settings.seed + lattice.n)
    neg = _negation_index(wr)
    jf, jt, jlabel = [], [], []
    stop = phi0  # boundary angle of a stopped boat is its centreline
    starts = {"cmd": bnd, "stop": stop}
    for i in range(m):
        for (fa, fi), (ta, ti), lab in (
            (("cmd", i), ("cmd", neg[i]), "reverse the wrench"),
            (("cmd", i), ("stop", i), "safe stop"),
            (("stop", neg[i]), ("cmd", i), "start from a stop"),
            (("cmd", i), ("cmd", (i + 1) % m), "next sample"),
            *((("cmd", i), ("cmd", int(j)), "random") for j in rng.integers(0, m, settings.random_jumps)),
        ):
            jf.append((fa, fi))
            jt.append((ta, ti))
            jlabel.append(lab)
    nj = len(jf)
    pa = np.empty((nj, npair))
    pb = np.empty((nj, npair))
    qa = np.empty((nj, npair))
    qb = np.empty((nj, npair))
    for r, ((fa, fi), (ta, ti)) in enumerate(zip(jf, jt)):
        pa[r], pb[r] = starts[fa][fi, ia], starts[fa][fi, ib]
        qa[r], qb[r] = starts[ta][ti, ia], starts[ta][ti, ib]
    seg = np.stack([np.stack([pa, pb], -1), np.stack([qa, qb], -1)], axis=2)  # (nj, npair, 2, 2)
    x0, x1 = np.minimum(pa, qa), np.maximum(pa, qa)
    y0, y1 = np.minimum(pb, qb), np.maximum(pb, qb)
    box = np.stack([np.stack([x0, y0], -1), np.stack([x1, y0], -1), np.stack([x1, y1], -1),
                    np.stack([x0, y1], -1)], axis=2)  # (nj, npair, 4, 2)
    jump_regions = {"synchronized": seg, "independent": box}

    def describe_cmd(src, idx):
        if src == "stop":
            return {"wrench": None, "stop_after_wrench": [float(v) for v in wr[idx]],
                    "boats": [{"id": b, "phi0": float(phi0[idx, k]), "amplitude": 0.0} for k, b in enumerate(lattice.ids)]}
        return {"wrench": [float(v) for v in wr[idx]],
                "boats": [{"id": b, "phi0": float(phi0[idx, k]), "amplitude": float(amp[idx, k])}
                          for k, b in enumerate(lattice.ids)]}

    for motion, regions, nrep in (("cycle", cyc, m), ("jump", jump_regions[transition], nj),
                                  ("jump_other", jump_regions[other], nj)):
        kk = np.broadcast_to(kc, (nrep, npair)).reshape(-1)
        reg = regions.reshape(nrep * npair, regions.shape[2], 2)
        br, inv = _batch(checker, kk, reg, settings.report_tol)
        lb = br.lower_bound[inv]
        lf = br.least_found[inv]
        st = br.status[inv]
        out["unsafe"][motion] = int(np.sum(st != "safe"))
        for code in np.unique(kc):
            sel = np.nonzero(kk == code)[0]
            j = sel[np.argmin(lb[sel])]
            rep, p = divmod(int(j), npair)
            kind, a_id, b_id = rows[p][0], lattice.ids[rows[p][1]], lattice.ids[rows[p][2]]
            ce = {"configuration": out["name"], "ascii": out["ascii"], "pair": [kind, a_id, b_id],
                  "region_rad": reg[j].tolist()}
            if motion == "cycle":
                ce["command"] = describe_cmd("cmd", rep)
            else:
                (fa, fi), (ta, ti) = jf[rep], jt[rep]
                ce["jump"] = jlabel[rep]
                ce["transition"] = transition if motion == "jump" else other
                ce["from"] = describe_cmd(fa, fi)
                ce["to"] = describe_cmd(ta, ti)
            entry = out["kinds"].setdefault(kind, {})
            entry[motion] = {
                "lower_bound_m": float(lb[j]),
                "least_found_m": None,
                "unsafe": int(np.sum(st[sel] != "safe")),
                "counterexample": ce,
            }
            if refine:
                refine_entry(design, entry[motion], checker.margin)
    return out


def refine_entry(design: TailDesign, entry: dict, margin: float, tol: float = 1e-6) -> dict:
    """Bracket the least clearance of a sweep entry's worst region tightly; add angles and the kernel value.

    Sets ``least_found_m``, ``lower_bound_m`` (tight) and the counterexample's
    ``phi_a_rad``, ``phi_b_rad`` and ``clearance_m`` in place; returns ``entry``.
    """
    ce = entry["counterexample"]
    if "phi_a_rad" in ce:
        return entry
    kind = ce["pair"][0]
    res = region_min(design, kind, np.asarray(ce["region_rad"]), margin=margin, tol=tol)
    entry["least_found_m"] = float(res.least_found)
    entry["lower_bound_m"] = float(res.lower_bound)
    ce["phi_a_rad"], ce["phi_b_rad"] = (float(v) for v in res.witness)
    ce["clearance_m"] = float(res.least_found)
    return entry


def _negation_index(wr: np.ndarray) -> np.ndarray:
    """For each sampled wrench, the index of its negation among the samples (itself if absent)."""
    idx = {tuple(w.tolist()): i for i, w in enumerate(wr)}
    out = np.arange(len(wr))
    for i, w in enumerate(wr):
        j = idx.get(tuple((-w).tolist()))
        if j is not None:
            out[i] = j
    return out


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
    design=None,
    *,
    gammas=None,
    alphas=None,
    margin: float = 0.0,
    configurations=None,
    max_boats: int | None = None,
    transition: str = "synchronized",
    tol: float = 1e-6,
    precision: float = 1e-4,
    progress: Callable[[str], None] | None = None,
    named_sweep: SweepSettings | None = None,
    polyomino_sweep: SweepSettings | None = None,
) -> Certificate:
    """Check every claim of SPEC §5 for a design and return a :class:`Certificate`.

    Parameters
    ----------
    design : TailDesign, path or None
        Default the paper's design (embedded).
    gammas, alphas : sequence of float, optional
        Replace the design's wake tables ``gamma(k)``, ``alpha(k)``, k = 1, 2, ...
    margin : float, m
        Clearance that counts as safe (safe means clearance > margin).
    configurations : iterable of str, path or Lattice, optional
        Default: the paper's configurations (:data:`~modboat_verify.lattice.PAPER_CONFIGS`).
    max_boats : int, optional
        Also sweep every fixed polyomino of 1..max_boats cells (those at least
        two columns wide; all are counted in ``by_size``).
    transition : {"synchronized", "independent"}
        Declared motor model for cycle-boundary jumps (SPEC §5 X).
    tol : float, m
        Refinement tolerance of the H, V, D, R region checks.
    precision : float
        Bracket width of the gamma_max bisection.
    progress : callable, optional
        Called with one-line progress messages during long sweeps.
    named_sweep, polyomino_sweep : SweepSettings, optional
        Sampling density of the configuration sweep.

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
    if transition not in ("synchronized", "independent"):
        raise ValueError(f"transition={transition!r} is unknown; use 'synchronized' or 'independent'")
    if max_boats is not None and (isinstance(max_boats, bool) or not isinstance(max_boats, (int, np.integer))
                                  or not 1 <= max_boats <= 10):
        raise ValueError(f"max_boats={max_boats!r} must be an integer from 1 to 10")
    named_sweep = named_sweep or NAMED_SWEEP
    polyomino_sweep = polyomino_sweep or POLYOMINO_SWEEP
    say = progress or (lambda msg: None)
    lattices = _configurations(configurations, design)
    timings: dict[str, float] = {}

    t = time.perf_counter()
    say("building clearance fields")
    for kind in ("vertical", "horizontal", "diagonal-right", "diagonal-left"):
        clearance_field(design, kind)
    checker = PairChecker(design, margin=margin)
    timings["fields"] = time.perf_counter() - t

    results = {}
    for oid, fn in (
        ("H", lambda: _ob.obligation_h(design, margin=margin, tol=tol)),
        ("V", lambda: _ob.obligation_v(design, margin=margin, tol=tol)),
        ("D", lambda: _ob.obligation_d(design, margin=margin, tol=tol)),
        ("B", lambda: _ob.obligation_b(design, margin=margin, precision=precision)),
        ("K", lambda: _ob.obligation_k(design)),
    ):
        say(f"obligation {oid}")
        t = time.perf_counter()
        results[oid] = fn()
        timings[oid] = time.perf_counter() - t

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
            continue
        say(f"sweeping configuration {lat.name or lat.to_ascii()!r}")
        s = sweep_configuration(lat, design, checker, settings=named_sweep, transition=transition)
        sweeps.append(s)
        named_rows.append(_named_row(lat, s))
    poly_lattices = []
    if max_boats is not None:
        by_size = {}
        n_done = 0
        for n in range(1, int(max_boats) + 1):
            count = 0
            for cells in fixed_polyominoes(n):
                count += 1
                lat = Lattice.from_cells(cells, design=design)
                if not lat.controllable:
                    one_column += 1
                    continue
                # lower bounds only: the worst entries are refined once the sweep is done (see _worst)
                s = sweep_configuration(lat, design, checker, settings=polyomino_sweep, transition=transition,
                                        refine=False)
                sweeps.append(s)
                n_done += 1
                if n_done % 250 == 0:
                    say(f"polyominoes: {n_done} swept (size {n})")
            by_size[str(n)] = count
            poly_lattices.append(n)
    timings["configurations"] = time.perf_counter() - t

    def counterexample(model):
        best = None
        key = "jump" if model == transition else "jump_other"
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
            best["clearance_reference_m"] = _ob._reference(design, best["pair"][0], best["phi_a_rad"], best["phi_b_rad"])
        return best

    for oid, fn in (
        ("X", lambda: _ob.obligation_x(design, margin=margin, transition=transition, counterexample=counterexample)),
        ("R", lambda: _ob.obligation_r(design, margin=margin, tol=tol)),
        ("A", lambda: _ob.obligation_a(design, [*(lat for lat in lattices if lat.controllable),
                                                *_sample_polyominoes(max_boats, design)])),
    ):
        say(f"obligation {oid}")
        t = time.perf_counter()
        results[oid] = fn()
        timings[oid] = time.perf_counter() - t

    obligations = tuple(results[o] for o in _ob.OBLIGATION_IDS)
    findings = [f for o in obligations for f in o.findings]
    worst = _worst(sweeps, design, margin)
    sweep_unsafe = sum(s["unsafe"]["cycle"] + s["unsafe"]["jump"] for s in sweeps)
    if sweep_unsafe:
        w = min((e for k in worst.values() if k for e in (k["cycle"], k["jump"]) if e["least_found_m"] is not None),
                key=lambda e: e["least_found_m"])
        findings.append(_ob.Finding("sweep", f"{sweep_unsafe} sampled pair motions reach clearance <= margin under "
                                             f"the declared model; least {w['least_found_m'] * 1000:.3f} mm", w))
    verdict_ok = all(o.holds for o in obligations if o.safety) and sweep_unsafe == 0
    conf = {
        "by_size": by_size,
        "enumerated_polyominoes_up_to": max_boats,
        "certified": len(sweeps),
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
            "paper": _ob.PAPER_GAMMA_MAX}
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
    )


def _sample_polyominoes(max_boats, design, per_size: int = 40) -> list[Lattice]:
    """A deterministic subset of polyominoes (every k-th) for claim A's allocation check."""
    if max_boats is None:
        return []
    out = []
    for n in range(2, int(max_boats) + 1):
        polys = list(fixed_polyominoes(n))
        step = max(1, len(polys) // per_size)
        for cells in polys[::step]:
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
