"""Design-space sweeps: the rigorous obligations checked over a grid of design or table parameters.

A sweep varies one or two parameters (:mod:`.parameters`: ``r_p``,
``theta_w``, ``r_t``, ``A_max``, ``knot[i].r``, ``gamma(k)``, ``alpha(k)``,
``margin`` ...) over ``lo:hi:n`` grids, and at every grid point runs the same
region checks as ``certify`` (by default H, V, D and X; B on request), with
a smaller clearance field and a budget of kernel evaluations per point
(:mod:`.sweep_point`).  Each point's verdict is a proof over the continuum of
motor angles for that one design: ``safe`` when every chosen obligation
holds, ``unsafe`` when one fails (with a witness), ``undecided`` when the
budget ran out before one was proved or refuted, ``invalid`` when the
parameters do not make an admissible design.

A 1-D sweep also locates each change of verdict by bisection with the same
checker, to a stated tolerance ("largest safe r_p = R m +- 1e-05 m").

Points run on an executor (:mod:`.executor`: local processes, or a Dask
cluster); each finished point is appended to ``points.jsonl`` in the output
directory, so an interrupted sweep resumes where it stopped.  A point's
result depends on its inputs only, so the results are the same bit for bit on
every executor.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

from ..errors import DesignError
from ..model.design import TailDesign
from ..proof.executor import Executor, SerialExecutor
from .parameters import Parameter, check_parameter, parameter_value
from .sweep_point import POINT_EVALUATIONS, SWEEP_FIELD_N, evaluate_point

__all__ = ["Axis", "parse_axis", "evaluate_point", "run_sweep", "SweepResult", "SWEEP_OBLIGATIONS",
           "DEFAULT_BOUNDARY_TOL"]

SCHEMA = "modboat-verify.sweep/2"
SWEEP_OBLIGATIONS = ("H", "V", "D", "X", "B")
VERDICTS = ("safe", "unsafe", "undecided", "invalid")
#: default bisection tolerance of a boundary, per unit of the varied parameter
DEFAULT_BOUNDARY_TOL = {"m": 1e-5, "mm": 1e-2, "rad": 1e-4, "-": 1e-4}
_MAX_POINTS = 100_000


# ---------------------------------------------------------------------- axes
@dataclasses.dataclass(frozen=True)
class Axis:
    """One varied parameter and its grid values (``n`` evenly spaced values from ``lo`` to ``hi``)."""

    parameter: Parameter
    lo: float
    hi: float
    n: int

    @property
    def values(self) -> tuple[float, ...]:
        if self.n == 1:
            return (self.lo,)
        # one expression per value, the same on every machine
        return tuple(self.lo + (self.hi - self.lo) * i / (self.n - 1) for i in range(self.n))

    def to_dict(self) -> dict:
        return {"parameter": str(self.parameter), "unit": self.parameter.unit, "lo": self.lo, "hi": self.hi,
                "n": self.n}


def parse_axis(text) -> Axis:
    """Parse ``NAME=lo:hi:n`` (``--vary``) into an :class:`Axis`.

    Raises
    ------
    DesignError
        Malformed text, an unknown parameter, non-finite bounds, ``lo >= hi``
        with ``n > 1``, or ``n`` outside 1..1000.

    Examples
    --------
    >>> a = parse_axis("r_p=0.010:0.016:4")
    >>> str(a.parameter), a.values
    ('r_p', (0.01, 0.012, 0.014, 0.016))
    """
    if not isinstance(text, str) or "=" not in text:
        raise DesignError(f"--vary {text!r} must be NAME=lo:hi:n, e.g. r_p=0.010:0.025:16")
    name, _, rng = text.partition("=")
    p = check_parameter(name)
    parts = rng.split(":")
    if len(parts) != 3:
        raise DesignError(f"--vary {text!r}: the range must be lo:hi:n (three fields), got {rng!r}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise DesignError(f"--vary {text!r}: lo={parts[0]!r} and hi={parts[1]!r} must be numbers ({p.unit})") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise DesignError(f"--vary {text!r}: lo={lo!r} and hi={hi!r} must be finite")
    s = parts[2].strip()
    if not s.isdigit() or len(s) > 4:
        raise DesignError(f"--vary {text!r}: n={parts[2]!r} must be an integer from 1 to 1000")
    n = int(s)
    if not 1 <= n <= 1000:
        raise DesignError(f"--vary {text!r}: n={n} must be from 1 to 1000")
    if n > 1 and not lo < hi:
        raise DesignError(f"--vary {text!r}: lo={lo!r} must be below hi={hi!r}")
    _check_axis_unit(text, p, lo, hi, parts[2].strip())
    return Axis(p, lo, hi, n)


def _check_axis_unit(text: str, p, lo: float, hi: float, n: str) -> None:
    """Refuse a range that is surely in the wrong unit (mm typed as m, degrees as rad), with the likely fix."""
    big = max(abs(lo), abs(hi))
    if p.unit == "m" and big > 1.0:
        raise DesignError(f"--vary {text!r}: {p} is in m, and {lo:g} .. {hi:g} m is beyond a metre (did you mean "
                          f"{p}={lo / 1000:g}:{hi / 1000:g}:{n}, from mm?)")
    if p.unit == "mm" and big > 1000.0:
        raise DesignError(f"--vary {text!r}: {p} is in mm, and {lo:g} .. {hi:g} mm is beyond a metre")
    if p.unit == "rad" and big > 2.0 * math.pi:
        raise DesignError(f"--vary {text!r}: {p} is in rad, and {lo:g} .. {hi:g} rad is beyond 2 pi (did you mean "
                          f"{p}={math.radians(lo):.6g}:{math.radians(hi):.6g}:{n}, from degrees?)")


# ---------------------------------------------------------------------- one point
def _check_obligations(obligations) -> tuple[str, ...]:
    if obligations is None:
        return ("H", "V", "D", "X")
    if isinstance(obligations, str):
        obligations = [o for o in obligations.replace(",", " ").split() if o]
    obs = tuple(dict.fromkeys(str(o).upper() for o in obligations))
    bad = [o for o in obs if o not in SWEEP_OBLIGATIONS]
    if bad or not obs:
        raise ValueError(f"obligations={list(obligations)!r}: choose from {list(SWEEP_OBLIGATIONS)}")
    return obs


# ---------------------------------------------------------------------- store
def _key(values: dict) -> str:
    return json.dumps({k: float(v).hex() for k, v in sorted(values.items())}, sort_keys=True)


class _Store:
    """Finished points of one sweep, one JSON line each in ``DIR/points.jsonl`` (a torn last line is ignored)."""

    def __init__(self, out: Path | None, spec: dict, fresh: bool):
        self.done: dict[str, dict] = {}
        self.path = None
        if out is None:
            return
        out.mkdir(parents=True, exist_ok=True)
        spec_path = out / "sweep.json"
        self.path = out / "points.jsonl"
        if fresh:
            for p in (spec_path, self.path):
                if p.exists():
                    p.unlink()
        if spec_path.exists():
            try:
                old = json.loads(spec_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
            if old is not None and old != spec:
                raise ValueError(f"{out} holds a different sweep (its sweep.json does not match these settings); "
                                 "use another --out DIR, or --fresh to start this one over")
        tmp = spec_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(spec, indent=1, sort_keys=True), encoding="utf-8")
        os.replace(tmp, spec_path)
        if self.path.exists():
            with open(self.path, encoding="utf-8") as fh:
                for line in fh:
                    try:
                        rec = json.loads(line)
                        self.done[rec["key"]] = rec["result"]
                    except (ValueError, KeyError, TypeError):
                        continue  # a line torn by a crash: that point runs again

    def add(self, key: str, result: dict) -> None:
        self.done[key] = result
        if self.path is None:
            return
        line = json.dumps({"key": key, "result": result}, allow_nan=False) + "\n"
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())


# ---------------------------------------------------------------------- sweep
def _motors_of(spec: dict) -> str:
    """A sweep spec's motor model in words with the base design's tolerances; the bare name without a design."""
    try:
        return TailDesign.from_dict(spec["design"]).motor_summary(spec["transition"])
    except (KeyError, TypeError, ValueError, DesignError):
        return repr(spec.get("transition"))


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """A finished sweep: its settings, every point (grid order), and the 1-D boundaries.

    Attributes
    ----------
    spec : dict
        Base design, margin, axes, obligations, tolerances, motor model.
    axes : tuple of Axis
    points : list of dict
        :func:`evaluate_point` results, row-major over the axes (first axis slowest).
    boundaries : list of dict
        1-D sweeps: each change of verdict between neighbouring grid values,
        bisected: ``safe_value``, ``unsafe_value``, ``tolerance``,
        ``direction`` (``"max"``: largest safe value, ``"min"``: least),
        ``unsafe`` (what happens just past it).
    executor : str
    reused : int
        Points read back from the output directory instead of computed.
    """

    spec: dict
    axes: tuple
    points: list
    boundaries: list
    executor: str
    reused: int

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "spec": self.spec, "executor": self.executor, "points": self.points,
                "boundaries": self.boundaries}

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def counts(self) -> dict:
        c = dict.fromkeys(VERDICTS, 0)
        for p in self.points:
            c[p["verdict"]] += 1
        return c

    def motors(self) -> str:
        """The motor model of claim X in words, with the base design's tolerances (``TailDesign.motor_summary``)."""
        return _motors_of(self.spec)

    def summary(self) -> str:
        """Plain-text summary: counts, least margin, boundaries (mm and the parameters' own units)."""
        c = self.counts()
        names = " x ".join(f"{a.parameter} {a.lo:g}..{a.hi:g} {a.parameter.unit} ({a.n})" for a in self.axes)
        lines = [f"sweep of {names}: {len(self.points)} points, obligations {' '.join(self.spec['obligations'])}, "
                 f"margin {self.spec['margin_m'] * 1000:g} mm, motors {self.motors()}",
                 f"  safe {c['safe']}, unsafe {c['unsafe']}, undecided {c['undecided']} (budget "
                 f"{self.spec['max_evaluations']:,} kernel evaluations per point), invalid design {c['invalid']}"]
        invalid = [p for p in self.points if p["verdict"] == "invalid"]
        if invalid:
            # the first point's reason in full, so that a sweep of invalid designs says why (results.json has all)
            first = invalid[0]
            where = _where(first["values"])
            more = f" (and {len(invalid) - 1} more point{'s' if len(invalid) > 2 else ''})" if len(invalid) > 1 else ""
            lines.append(f"  not a design at {where}{more}: {first.get('reason') or 'no reason recorded'}")
        safe = [p for p in self.points if p["verdict"] == "safe"]
        if safe:
            best = max(safe, key=lambda p: p["least_margin_m"] if p["least_margin_m"] is not None else -math.inf)
            if best["least_margin_m"] is not None:
                where = _where(best["values"])
                lines.append(f"  largest margin left {best['least_margin_m'] * 1000:.3f} mm at {where}")
        for b in self.boundaries:
            word = "largest" if b["direction"] == "max" else "least"
            u = "" if b["unit"] == "-" else f" {b['unit']}"
            lines.append(f"  {word} safe {b['parameter']} = {b['safe_value']:.8g}{u} +- {b['tolerance']:g}{u} "
                         f"(safe there; past it, at {b['unsafe_value']:.8g}{u}: {b['unsafe']})")
        return "\n".join(lines)


def _where(values: dict) -> str:
    """``"r_p = 0.015 m, gamma(2) = 1.49"``: parameter values with their units."""
    out = []
    for k, v in values.items():
        unit = check_parameter(k).unit
        out.append(f"{k} = {v:.6g}" + ("" if unit == "-" else f" {unit}"))
    return ", ".join(out)


def _spec(design, margin, axes, obligations, tol, transition, boundary_tol, max_evaluations) -> dict:
    return {"schema": SCHEMA, "design": design.to_sections(), "design_name": design.name,
            "design_sha256": design.content_hash(), "margin_m": margin, "axes": [a.to_dict() for a in axes],
            "obligations": list(obligations), "tol_m": tol, "transition": transition,
            "boundary_tol": boundary_tol, "max_evaluations": max_evaluations, "field_n": SWEEP_FIELD_N}


def _unsafe_text(p: dict) -> str:
    if p["verdict"] == "invalid":
        return "not an admissible design: " + p["reason"].split(" (")[0]
    if p["verdict"] == "undecided":
        return "undecided within the evaluation budget: " + " ".join(p["undecided"])
    return "fails " + " ".join(p["failed"])


def run_sweep(design: TailDesign | None = None, axes: Sequence[Axis | str] = (), *, margin: float = 0.0,
              obligations: Sequence[str] | None = None, tol: float = 1e-4,
              transition: str | None = None, boundary_tol: float | None = None,
              out: str | os.PathLike[str] | None = None,
              executor: Executor | None = None, progress: bool | str = False, fresh: bool = False,
              max_evaluations: int = POINT_EVALUATIONS) -> SweepResult:
    """Run a design-space sweep over one or two axes.

    Parameters
    ----------
    design : TailDesign or None
        The base design (default the paper's); unvaried values stay as designed.
    axes : sequence of Axis or str
        One or two axes (``"r_p=0.010:0.025:16"`` strings are parsed).
    margin : float, m
    obligations : sequence of str, optional
        Default ``("H", "V", "D", "X")``; ``"B"`` may be added.
    tol : float, m
        Refinement tolerance of the region checks (the verdict is decided
        against the margin exactly; ``tol`` bounds how far the reported lower
        bound may sit below the least clearance found).
    transition : {"synchronized", "equal-speed", "independent", "phase-locked"} or None
        Motor model of X; None: the design's declaration (as certify).
    boundary_tol : float, optional
        Bisection tolerance of 1-D boundaries, in the parameter's unit
        (default :data:`DEFAULT_BOUNDARY_TOL` for its unit).
    out : path, optional
        Directory for ``sweep.json`` and ``points.jsonl`` (resumable).
    executor : Executor, optional
        Default :class:`~modboat_verify.proof.executor.SerialExecutor`.
    progress : bool or str
        Draw a progress bar with an ETA on stderr.
    fresh : bool
        Discard points stored in ``out`` and start over.
    max_evaluations : int
        Budget of kernel evaluations per point (:data:`~.sweep_point.POINT_EVALUATIONS`
        by default); a point that spends it before every obligation is
        decided is ``undecided``, never ``safe``.

    Returns
    -------
    SweepResult

    Examples
    --------
    >>> r = run_sweep(axes=["r_p=0.012:0.018:2"], obligations="D")   # doctest: +SKIP
    >>> r.counts()                                                   # doctest: +SKIP
    {'safe': 2, 'unsafe': 0, 'invalid': 0}
    """
    from ..kernel.clearance import _check_design, _check_margin

    design = _check_design(design)
    margin = _check_margin(margin)
    axes = tuple(parse_axis(a) if isinstance(a, str) else a for a in axes)
    if not 1 <= len(axes) <= 2 or not all(isinstance(a, Axis) for a in axes):
        raise ValueError(f"axes={axes!r}: give one or two axes (--vary NAME=lo:hi:n)")
    if len(axes) == 2 and axes[0].parameter == axes[1].parameter:
        raise ValueError(f"both axes vary {axes[0].parameter!r}; vary two different parameters")
    for a in axes:
        parameter_value(design, margin, a.parameter)  # applicable to this design (raises otherwise)
    obligations = _check_obligations(obligations)
    if not (isinstance(tol, (int, float)) and not isinstance(tol, bool) and 0 < tol < 1):
        raise ValueError(f"tol={tol!r} must be a length in (0, 1) m")
    from ..kernel.checker import TRANSITIONS

    if transition is None:
        transition = design.assumed_motor_model  # one default everywhere: the design's declaration
    if transition not in TRANSITIONS:
        raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
    if len(axes) == 1:
        btol = DEFAULT_BOUNDARY_TOL[axes[0].parameter.unit] if boundary_tol is None else boundary_tol
        if isinstance(btol, bool) or not isinstance(btol, (int, float)) or not (btol > 0 and math.isfinite(btol)):
            raise ValueError(f"boundary_tol={boundary_tol!r} must be a positive number ({axes[0].parameter.unit})")
        btol = float(btol)
    else:
        btol = None
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int) or not \
            1 <= max_evaluations <= 10**10:
        raise ValueError(f"max_evaluations={max_evaluations!r} must be an integer from 1 to 1e10 "
                         "(kernel evaluations per point)")
    n_points = math.prod(a.n for a in axes)
    if n_points > _MAX_POINTS:
        raise ValueError(f"the grid has {n_points} points; at most {_MAX_POINTS}")
    spec = _spec(design, margin, axes, obligations, float(tol), transition, btol, max_evaluations)
    store = _Store(Path(out) if out is not None else None, spec, fresh)
    ex = executor or SerialExecutor()

    grid = [dict(zip([str(a.parameter) for a in axes], vals)) for vals in _product([a.values for a in axes])]
    base_task = {"design": spec["design"], "name": design.name, "margin_m": margin, "obligations": list(obligations),
                 "tol_m": float(tol), "transition": transition, "max_evaluations": max_evaluations,
                 "field_n": SWEEP_FIELD_N}
    todo = [g for g in grid if _key(g) not in store.done]
    reused = len(grid) - len(todo)
    tasks = [{**base_task, "values": g} for g in todo]
    ex.map(evaluate_point, tasks, progress=progress, done=lambda i, r: store.add(_key(todo[i]), r))
    points = [store.done[_key(g)] for g in grid]
    boundaries = []
    if len(axes) == 1:
        boundaries = _boundaries(axes[0], points, btol, base_task, store, ex)
    return SweepResult(spec=spec, axes=axes, points=points, boundaries=boundaries, executor=ex.name, reused=reused)


def _product(lists):
    if len(lists) == 1:
        return [(v,) for v in lists[0]]
    return [(u, v) for u in lists[0] for v in lists[1]]


def _boundaries(axis: Axis, points: list, btol: float, base_task: dict, store: _Store, ex: Executor) -> list:
    """Bisect every change of verdict between neighbouring grid values (all brackets advance together)."""
    name = str(axis.parameter)
    vals = axis.values
    brackets = []
    for i in range(len(vals) - 1):
        sa, sb = points[i]["verdict"] == "safe", points[i + 1]["verdict"] == "safe"
        if sa != sb:
            safe_i, bad_i = (i, i + 1) if sa else (i + 1, i)
            brackets.append({"safe": vals[safe_i], "bad": vals[bad_i], "bad_point": points[bad_i]})
    while True:
        active = [b for b in brackets if abs(b["bad"] - b["safe"]) > btol]
        if not active:
            break
        for b in active:
            m = 0.5 * (b["safe"] + b["bad"])
            if m in (b["safe"], b["bad"]):
                b["stuck"] = True  # no float between them: as tight as it gets
        active = [b for b in active if not b.get("stuck")]
        if not active:
            break
        mids = [0.5 * (b["safe"] + b["bad"]) for b in active]
        todo = [m for m in dict.fromkeys(mids) if _key({name: m}) not in store.done]
        ex.map(evaluate_point, [{**base_task, "values": {name: m}} for m in todo],
               done=lambda i, r: store.add(_key({name: todo[i]}), r))
        for b, m in zip(active, mids):
            p = store.done[_key({name: m})]
            if p["verdict"] == "safe":
                b["safe"] = m
            else:
                b["bad"], b["bad_point"] = m, p
    out = []
    for b in brackets:
        out.append({"parameter": name, "unit": axis.parameter.unit, "safe_value": b["safe"],
                    "unsafe_value": b["bad"], "width": abs(b["bad"] - b["safe"]), "tolerance": btol,
                    "direction": "max" if b["bad"] > b["safe"] else "min", "unsafe": _unsafe_text(b["bad_point"]),
                    "unsafe_verdict": b["bad_point"]["verdict"]})
    return out
