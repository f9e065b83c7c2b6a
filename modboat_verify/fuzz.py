"""Fuzz campaigns: seeded, time-budgeted searches for counterexamples, shrunk and replayable.

A campaign runs one *target* — a property of one part of the suite — for a
time budget.  Built-in targets:

``allocation``
    Random lattices and adversarial wrenches (column-zeroing, at the actuator
    limits, subnormal, signed zeros) through :func:`~modboat_verify.allocation.allocate`:
    ``P f = b`` to rounding, boats of one column on one side of zero (claim A
    in floating point), and bitwise-equal forces within a column.
``kernel``
    The clearance kernel against the shapely reference (on a subsample, many
    of them at the contact boundary) and two metamorphic relations: swapping
    the boats mirrors the offset; turning both boats and the offset by one
    angle changes nothing.
``guard``
    Episodes of cycle commands (well-formed, malformed, and ones that flip
    centrelines or jump amplitudes between cycles) through a fresh
    :class:`~modboat_verify.guard.Guard`.  Every command the guard lets out
    (pass, repaired, or its safe stop) is checked independently by dense
    sampling of the clearance kernel over the cycle and over the jump from
    the previous cycle, each sampled collision confirmed by the shapely
    reference; malformed input must be rejected; decisions must be
    deterministic.
``controller``
    Random lattices, setpoint sequences and observations through
    :class:`~modboat_verify.controller.CollectiveController`: every command
    must parse as a valid :class:`~modboat_verify.command.CycleCommand` for
    the lattice and design, and boats of one column must share a centreline.
``all``
    Every registered target, the budget split evenly.

Search.  Each target draws examples with a NumPy generator seeded from the
campaign seed and the target's name, in batches (the kernel and guard oracles
are vectorised over a batch); a short Hypothesis phase first runs the
target's public strategies (:mod:`modboat_verify.strategies`) with
Hypothesis's example database, so failures a CI cache kept are tried first.
Every counterexample is shrunk greedily (delete list items, replace numbers
by simpler ones: 0, integers, fewer significant digits) while it still
violates the same property, and written as a JSON file that :func:`replay`
re-runs deterministically.

Extending.  ``register_target(name, factory)`` adds a target: ``factory(ctx)``
gets a :class:`Context` and returns a :class:`Target`.  Targets receive
substitute implementations through ``ctx.hooks`` (``allocate``,
``clearance``, ``guard_factory``, ``controller_factory``), which is how the
planted-bug tests check that campaigns have teeth.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import random as _random
import time
import zlib
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from .design import TailDesign
from .errors import ModboatVerifyError

__all__ = [
    "COUNTEREXAMPLE_FORMAT",
    "Violation",
    "Invalid",
    "Context",
    "Target",
    "Counterexample",
    "CampaignResult",
    "ReplayResult",
    "register_target",
    "target_names",
    "run_campaign",
    "shrink",
    "replay",
    "load_counterexample",
    "encode_json",
    "decode_json",
    "PLUGIN_MODULES",
]

COUNTEREXAMPLE_FORMAT = "modboat-verify/counterexample-1"

#: Modules imported (if present) before targets are listed, so that they can register their own.
PLUGIN_MODULES: tuple[str, ...] = ("modboat_verify.sim", "modboat_verify.simulator")


# ====================================================================== values
@dataclasses.dataclass(frozen=True)
class Violation:
    """What an example broke.

    Attributes
    ----------
    property : str
        Short name of the property (e.g. ``"column-sign-sharing"``).
    message : str
        One sentence: what was violated, with the values.
    amount : float
        By how much (in ``unit``); positive.
    unit : str
    details : dict
        JSON-ready specifics (boats, angles, clearances).
    """

    property: str
    message: str
    amount: float
    unit: str
    details: dict = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "property": self.property,
            "message": self.message,
            "amount": self.amount,
            "unit": self.unit,
            "details": self.details,
        }


class Invalid(Exception):
    """Raised by :meth:`Target.check` for an example outside the target's domain (e.g. while shrinking)."""


@dataclasses.dataclass
class Context:
    """What every target of one campaign shares.

    Attributes
    ----------
    design : TailDesign
    seed : int
    max_boats : int
    margin : float, m
        Clearance required by the guard and by the guard oracle.
    transition : {"synchronized", "independent"}
        Motor model of the cycle-boundary jump (SPEC §5 X).
    hooks : dict
        Substitute implementations by name (see the module docstring).
    """

    design: TailDesign
    seed: int
    max_boats: int = 6
    margin: float = 0.0
    transition: str = "synchronized"
    hooks: dict = dataclasses.field(default_factory=dict)

    def hook(self, name: str, default):
        return self.hooks.get(name, default)

    def to_dict(self) -> dict:
        return {
            "design_name": self.design.name,
            "design": self.design.to_sections(),
            "seed": self.seed,
            "max_boats": self.max_boats,
            "margin_m": self.margin,
            "transition": self.transition,
            "hooks": {k: _qualname(v) for k, v in sorted(self.hooks.items())},
        }


def _qualname(fn) -> str:
    mod = getattr(fn, "__module__", None) or "?"
    name = getattr(fn, "__qualname__", None) or type(fn).__name__
    return f"{mod}:{name}"


class Target:
    """A property to fuzz.  Subclass and register with :func:`register_target`.

    Subclasses implement :meth:`draw` and :meth:`check`; they may override
    :meth:`draw_batch` / :meth:`check_batch` to vectorise, :meth:`strategy`
    to take part in the Hypothesis phase, and :meth:`shrink_candidates` /
    :meth:`simpler_values` to shrink structure the generic shrinker cannot see.
    Examples are JSON-ready dicts (numbers, strings, lists, dicts; non-finite
    floats allowed) and :meth:`check` must be a deterministic function of the
    example and the context.
    """

    name = "target"
    description = ""

    def __init__(self, ctx: Context):
        self.ctx = ctx

    def prepare(self) -> None:
        """One-time start-up (compilation, cached fields), run before the target's budget starts."""

    def draw(self, rng: np.random.Generator) -> dict:
        raise NotImplementedError

    def draw_batch(self, rng: np.random.Generator, n: int) -> list:
        return [self.draw(rng) for _ in range(n)]

    def check(self, example) -> Violation | None:
        raise NotImplementedError

    def check_batch(self, examples: list) -> list:
        out = []
        for ex in examples:
            try:
                out.append(self.check(ex))
            except Invalid:
                out.append(None)
        return out

    def strategy(self):
        """A Hypothesis strategy of examples, or None to skip the Hypothesis phase."""
        return None

    def shrink_candidates(self, example) -> Iterable:
        """Structure-aware smaller versions of ``example``, tried before the generic passes."""
        return ()

    def simpler_values(self, path: tuple, value) -> list | None:
        """Candidates for one number at ``path`` (None: the generic ones)."""
        return None


_REGISTRY: dict[str, tuple[Callable[[Context], Target], str]] = {}


def register_target(name: str, factory: Callable[[Context], Target], *, description: str = "") -> None:
    """Add (or replace) a campaign target.

    Parameters
    ----------
    name : str
        Used by ``modboat-verify fuzz --target NAME``; not ``"all"``.
    factory : callable
        ``factory(ctx: Context) -> Target``; a :class:`Target` subclass works.
    description : str

    Examples
    --------
    >>> class Even(Target):
    ...     name = "even"
    ...     def draw(self, rng): return {"n": int(rng.integers(0, 10)) * 2}
    ...     def check(self, ex): return None if ex["n"] % 2 == 0 else Violation("even", "odd", 1.0, "count")
    >>> register_target("even", Even)
    >>> "even" in target_names()
    True
    """
    if not isinstance(name, str) or not name or name == "all" or not name.replace("-", "").isalnum():
        raise ValueError(f"target name={name!r} must be a non-empty word (letters, digits, '-') other than 'all'")
    if not callable(factory):
        raise ValueError(f"factory={factory!r} must be callable: factory(ctx) -> Target")
    _REGISTRY[name] = (factory, description)


def _load_plugins() -> None:
    import importlib

    for mod in PLUGIN_MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise


def target_names() -> tuple[str, ...]:
    """Registered target names, built-in ones first."""
    _load_plugins()
    return tuple(_REGISTRY)


# ====================================================================== JSON
def encode_json(value):
    """A JSON-ready copy of ``value`` in which non-finite floats become ``{"$float": "nan"|"inf"|"-inf"}``."""
    if isinstance(value, float) and not math.isfinite(value):
        return {"$float": "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")}
    if isinstance(value, (np.floating,)):
        return encode_json(float(value))
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.ndarray):
        return encode_json(value.tolist())
    if isinstance(value, dict):
        return {str(k): encode_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [encode_json(v) for v in value]
    return value


def decode_json(value):
    """Inverse of :func:`encode_json`."""
    if isinstance(value, dict):
        if set(value) == {"$float"}:
            return float(value["$float"])
        return {k: decode_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [decode_json(v) for v in value]
    return value


def _canonical(example) -> str:
    return json.dumps(encode_json(example), sort_keys=True, separators=(",", ":"), allow_nan=False)


# ====================================================================== shrinking
def _num_cost(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return 0.0
    if isinstance(v, float) and not math.isfinite(v):
        return 30.0
    if v == 0:
        return 0.0
    if float(v).is_integer():
        return 1.0 + math.log10(abs(v) + 1.0) + (0.5 if v < 0 else 0.0)
    digits = len(repr(abs(float(v))).replace(".", "").replace("e", "").lstrip("0-"))
    return 2.0 + min(digits, 17) + math.log10(abs(v) + 1.0) + (0.5 if v < 0 else 0.0)


def _cost(x) -> tuple:
    """Shrink order: fewer leaves first, then simpler numbers (Hypothesis-like)."""
    leaves = 0
    numeric = 0.0
    stack = [x]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list):
            leaves += 1
            stack.extend(v)
        else:
            leaves += 1
            numeric += _num_cost(v)
    return (leaves, round(numeric, 9))


def _generic_simpler(v) -> list:
    if isinstance(v, bool):
        return []
    if isinstance(v, int):
        out = [0]
        if v < 0:
            out.append(-v)
        h = v
        while abs(h) > 1:
            h = int(h / 2)
            out.append(h)
        return out
    if isinstance(v, float):
        if not math.isfinite(v):
            return [0.0]
        if v == 0.0:
            return [0.0] if math.copysign(1.0, v) < 0 else []
        out = [0.0]
        if v < 0:
            out.append(-v)
        for s in range(1, 16):
            r = float(f"{v:.{s}g}")
            if r != v:
                out.append(r)
        if abs(v) >= 1:
            out.append(float(math.trunc(v)))
        # Step the leading digits toward zero (0.9 -> 0.8 -> ...), as an integer shrinker would.
        e = math.floor(math.log10(abs(v)))
        for sig in (1, 2, 3):
            unit = 10.0 ** (e - sig + 1)
            r = float(f"{v - math.copysign(unit, v):.{sig + 1}g}")
            if r != v and (r == 0 or math.copysign(1.0, r) == math.copysign(1.0, v)):
                out.append(r)
        h = v
        for _ in range(6):
            h /= 2.0
            out.append(h)
        return out
    return []


def _paths(x, prefix=()):
    """Every (path, container-kind) in x: numbers and lists."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(x, list):
        yield prefix, "list"
        for i, v in enumerate(x):
            yield from _paths(v, prefix + (i,))
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield prefix, "number"


def _get(x, path):
    for p in path:
        x = x[p]
    return x


def _set(x, path, value):
    y = json.loads(json.dumps(encode_json(x)))
    y = decode_json(y)
    if not path:
        return value
    c = y
    for p in path[:-1]:
        c = c[p]
    c[path[-1]] = value
    return y


def shrink(example, fails: Callable[[object], bool], *, target: Target | None = None, max_checks: int = 3000,
           deadline: float | None = None) -> tuple[object, int]:
    """Greedily shrink ``example`` while ``fails(candidate)`` stays true.

    Parameters
    ----------
    example : JSON-ready value
        Must fail.
    fails : callable
        True when a candidate still shows the same violation.
    target : Target, optional
        Supplies structure-aware candidates and per-field simplifications.
    max_checks : int
        Most calls of ``fails``.
    deadline : float, optional
        ``time.monotonic()`` after which shrinking stops.

    Returns
    -------
    (example, checks)
        The smallest failing example found (by leaves, then number
        simplicity) and the number of checks spent.

    Examples
    --------
    >>> shrink({"xs": [5.25, 3.0, 7.0]}, lambda e: sum(e["xs"]) > 6)[0]
    {'xs': [7.0]}
    """
    best = example
    best_cost = _cost(best)
    checks = 0

    def out_of_budget():
        return checks >= max_checks or (deadline is not None and time.monotonic() > deadline)

    def attempt(cand) -> bool:
        nonlocal best, best_cost, checks
        c = _cost(cand)
        if c >= best_cost:
            return False
        checks += 1
        try:
            ok = bool(fails(cand))
        except Invalid:
            ok = False
        if ok:
            best, best_cost = cand, c
        return ok

    improved = True
    while improved and not out_of_budget():
        improved = False
        if target is not None:
            for cand in target.shrink_candidates(best):
                if out_of_budget():
                    break
                if attempt(cand):
                    improved = True
                    break
            if improved:
                continue
        # Lists: delete chunks, largest first.
        for path, kind in list(_paths(best)):
            if kind != "list" or out_of_budget():
                continue
            try:
                lst = _get(best, path)
            except (KeyError, IndexError, TypeError):
                continue
            size = len(lst) // 2
            while size >= 1 and not out_of_budget():
                i = 0
                while i + size <= len(lst) and not out_of_budget():
                    cand = _set(best, path, lst[:i] + lst[i + size:])
                    if attempt(cand):
                        improved = True
                        lst = _get(best, path)
                    else:
                        i += size
                size //= 2
        # Numbers: simpler values.
        for path, kind in list(_paths(best)):
            if kind != "number" or out_of_budget():
                continue
            try:
                v = _get(best, path)
            except (KeyError, IndexError, TypeError):
                continue
            cands = target.simpler_values(path, v) if target is not None else None
            if cands is None:
                cands = _generic_simpler(v)
            for s in cands:
                if out_of_budget():
                    break
                if s == v and type(s) is type(v):
                    continue
                if attempt(_set(best, path, s)):
                    improved = True
                    break
    return best, checks


# ====================================================================== results
@dataclasses.dataclass
class Counterexample:
    """A shrunk counterexample of one target.

    ``input`` is the exact (shrunk) example; ``original`` the one first
    found; ``path`` the JSON file written for it (if any).
    """

    target: str
    violation: Violation
    input: object
    original: object
    shrink_checks: int
    context: Context
    found_by: str
    path: str | None = None

    def to_dict(self) -> dict:
        return encode_json(
            {
                "format": COUNTEREXAMPLE_FORMAT,
                "target": self.target,
                "seed": self.context.seed,
                "property": self.violation.property,
                "message": self.violation.message,
                "violated_by": self.violation.amount,
                "unit": self.violation.unit,
                "details": self.violation.details,
                "input": self.input,
                "original_input": self.original,
                "shrink_checks": self.shrink_checks,
                "found_by": self.found_by,
                "context": self.context.to_dict(),
                "file": self.path,
            }
        )


@dataclasses.dataclass
class CampaignResult:
    """The outcome of :func:`run_campaign`."""

    seed: int
    target: str
    seconds: float
    examples: int
    counterexamples: list
    per_target: dict
    elapsed: float
    skipped: dict

    @property
    def found(self) -> bool:
        return bool(self.counterexamples)

    def to_dict(self) -> dict:
        return encode_json(
            {
                "seed": self.seed,
                "target": self.target,
                "seconds": self.seconds,
                "elapsed_s": self.elapsed,
                "examples": self.examples,
                "per_target": self.per_target,
                "skipped": self.skipped,
                "counterexamples": [c.to_dict() for c in self.counterexamples],
            }
        )


# ====================================================================== engine
def _check_seconds(seconds) -> float:
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not (0 < seconds < math.inf):
        raise ValueError(f"seconds={seconds!r} must be a positive finite number of seconds")
    return float(seconds)


def _target_rng(seed: int, name: str) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def _db_key(name: str, ctx: Context) -> bytes:
    return f"modboat-verify:{name}:{ctx.design.content_hash()[:16]}:{ctx.margin!r}:{ctx.transition}".encode()


def _open_db(db):
    if db is None:
        return None
    from hypothesis.database import DirectoryBasedExampleDatabase

    Path(db).mkdir(parents=True, exist_ok=True)
    return DirectoryBasedExampleDatabase(str(db))


def run_campaign(
    target: str = "all",
    *,
    seconds: float = 10.0,
    seed: int | None = None,
    max_boats: int = 6,
    out=None,
    db=None,
    design: TailDesign | None = None,
    margin: float = 0.0,
    transition: str = "synchronized",
    hooks: dict | None = None,
    progress: Callable[[dict], None] | None = None,
    hypothesis_share: float = 0.15,
    shrink_seconds: float | None = None,
    batch: int | None = None,
) -> CampaignResult:
    """Search for counterexamples for ``seconds`` and return them shrunk.

    Parameters
    ----------
    target : str
        A registered target name or ``"all"`` (the budget split evenly).
    seconds : float, s
        Search budget, split evenly between targets (one-time start-up, such
        as building the guard's clearance fields, is not counted; shrinking
        each counterexample may take up to ``shrink_seconds`` more).
    seed : int, optional
        Default: drawn from the OS; always recorded in the result.
    max_boats : int
        Largest lattice drawn (>= 2).
    out : path, optional
        Directory for one JSON file per counterexample (created).
    db : path, optional
        Hypothesis example database directory; counterexamples found are
        saved there and re-tried first by later campaigns.
    design : TailDesign, optional
        Default the paper's.
    margin : float, m
    transition : {"synchronized", "independent"}
    hooks : dict, optional
        Substitute implementations (``allocate``, ``clearance``,
        ``guard_factory``, ``controller_factory``, ...).
    progress : callable, optional
        Called about four times a second with a dict (target, examples,
        counterexamples, elapsed_s).
    hypothesis_share : float
        Fraction of each target's budget given to the Hypothesis phase.
    shrink_seconds : float, optional
        Cap per counterexample; default ``max(2, seconds / 2)``.
    batch : int, optional
        Examples per vectorised batch (default: the target's choice).

    Returns
    -------
    CampaignResult

    Raises
    ------
    ValueError
        Unknown target, bad seconds, seed or max_boats.

    Examples
    --------
    >>> r = run_campaign("allocation", seconds=0.5, seed=1)
    >>> r.seed, r.examples > 0, r.counterexamples
    (1, True, [])
    """
    seconds = _check_seconds(seconds)
    names = target_names()
    if target == "all":
        chosen = list(names)
    elif target in names:
        chosen = [target]
    else:
        raise ValueError(f"target={target!r} is unknown; choose one of {', '.join(names)} or all")
    if seed is None:
        seed = int.from_bytes(os.urandom(4), "little")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} must be a non-negative integer")
    if isinstance(max_boats, bool) or not isinstance(max_boats, (int, np.integer)) or max_boats < 2:
        raise ValueError(f"max_boats={max_boats!r} must be an integer >= 2 (control needs two columns)")
    from .checker import TRANSITIONS
    from .clearance import _check_margin

    if transition not in TRANSITIONS:
        raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
    margin = _check_margin(margin)
    if not (0.0 <= hypothesis_share < 1.0):
        raise ValueError(f"hypothesis_share={hypothesis_share!r} must be in [0, 1)")
    design = TailDesign.modboat() if design is None else design
    if not isinstance(design, TailDesign):
        raise ValueError(f"design={design!r} must be a TailDesign")
    ctx = Context(design=design, seed=int(seed), max_boats=int(max_boats), margin=margin,
                  transition=transition, hooks=dict(hooks or {}))
    shrink_cap = max(2.0, seconds / 2.0) if shrink_seconds is None else float(shrink_seconds)
    outdir = Path(out) if out is not None else None
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
    database = _open_db(db)

    t_start = time.monotonic()
    found: list[Counterexample] = []
    per_target: dict[str, dict] = {}
    skipped: dict[str, str] = {}
    share = seconds / len(chosen)
    spent = 0.0
    for i, name in enumerate(chosen):
        factory, _ = _REGISTRY[name]
        t_prep = time.monotonic()
        try:
            tgt = factory(ctx)
            tgt.prepare()
        except ImportError as exc:
            skipped[name] = f"not available: {exc}"
            continue
        startup = time.monotonic() - t_prep
        # Unused time of earlier targets passes on to later ones; an overrun is never made up by
        # cutting a later target below a third of its share.
        remaining = seconds - spent
        budget = max(remaining / (len(chosen) - i), share / 3.0)
        stats = _run_target(tgt, name, ctx, budget, database, hypothesis_share, shrink_cap, progress, batch)
        spent += stats["elapsed_s"]
        stats["startup_s"] = startup
        per_target[name] = {k: v for k, v in stats.items() if k != "found"}
        for cx in stats["found"]:
            if outdir is not None:
                cx.path = str(_write_counterexample(outdir, cx))
            found.append(cx)
    elapsed = time.monotonic() - t_start
    return CampaignResult(
        seed=int(seed),
        target=target,
        seconds=seconds,
        examples=int(sum(s["examples"] for s in per_target.values())),
        counterexamples=found,
        per_target=per_target,
        elapsed=elapsed,
        skipped=skipped,
    )


def _write_counterexample(outdir: Path, cx: Counterexample) -> Path:
    h = hashlib.sha256(_canonical(cx.input).encode()).hexdigest()[:12]
    path = outdir / f"{cx.target}-{cx.violation.property}-{h}.json"
    cx.path = str(path)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(cx.to_dict(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def _safe_check(tgt: Target, ex) -> Violation | None:
    try:
        return tgt.check(ex)
    except Invalid:
        return None


def _run_target(tgt, name, ctx, budget, database, hyp_share, shrink_cap, progress, batch) -> dict:
    t0 = time.monotonic()
    deadline = t0 + budget
    examples = 0
    seen_props: set[str] = set()
    found: list[Counterexample] = []
    last_progress = [0.0]

    def report(force=False):
        if progress is None:
            return
        now = time.monotonic()
        if force or now - last_progress[0] >= 0.25:
            last_progress[0] = now
            progress({"target": name, "examples": examples, "counterexamples": len(found), "elapsed_s": now - t0,
                      "budget_s": budget})

    def record(ex, v: Violation, how: str):
        if v.property in seen_props:
            return
        seen_props.add(v.property)

        def fails(c):
            w = tgt.check(c)
            return w is not None and w.property == v.property

        small, checks = shrink(ex, fails, target=tgt, deadline=time.monotonic() + shrink_cap)
        final = _safe_check(tgt, small) or v
        found.append(Counterexample(name, final, small, ex, checks, ctx, how))
        if database is not None:
            database.save(_db_key(name, ctx), _canonical(small).encode())

    # 1. What the example database kept from earlier campaigns.
    if database is not None:
        for blob in list(database.fetch(_db_key(name, ctx))):
            try:
                ex = decode_json(json.loads(blob.decode()))
            except (UnicodeDecodeError, json.JSONDecodeError):
                continue
            examples += 1
            v = _safe_check(tgt, ex)
            if v is not None:
                record(ex, v, "example-database")
            else:
                database.delete(_db_key(name, ctx), blob)  # fixed: do not retry forever

    # 2. Hypothesis over the public strategies.
    strat = tgt.strategy()
    if strat is not None and hyp_share > 0 and time.monotonic() < deadline:
        n = _hypothesis_phase(tgt, name, ctx, strat, t0 + budget * hyp_share, database, record)
        examples += n
    report(True)

    # 3. Vectorised random search for the rest of the budget.
    rng = _target_rng(ctx.seed, name)
    cap = batch or getattr(tgt, "batch_size", 64)
    size = 1 if batch is None else batch  # grow from 1 so that a slow target cannot overrun by a whole batch
    while time.monotonic() < deadline:
        tb = time.monotonic()
        exs = tgt.draw_batch(rng, size)
        res = tgt.check_batch(exs)
        examples += len(exs)
        for ex, v in zip(exs, res):
            if v is not None:
                record(ex, v, "random-search")
        report()
        if batch is None:
            per_example = (time.monotonic() - tb) / max(len(exs), 1)
            left = deadline - time.monotonic()
            # About a quarter second per batch, never more than a tenth of what is left.
            size = int(max(1, min(cap, 0.25 / max(per_example, 1e-7), 0.1 * left / max(per_example, 1e-7))))
    report(True)
    return {"examples": examples, "elapsed_s": time.monotonic() - t0, "budget_s": budget,
            "properties_violated": sorted(seen_props), "found": found}


def _hypothesis_phase(tgt, name, ctx, strat, stop_at, database, record) -> int:
    """Run ``find`` in chunks sized from the measured cost per example, until ``stop_at``.

    Hypothesis has no time budget of its own, so each chunk's ``max_examples``
    is what the remaining time allows; the first chunk also replays what the
    example database holds for this target.
    """
    from hypothesis import HealthCheck, Phase, find, settings
    from hypothesis.errors import NoSuchExample

    count = [0]
    key = _db_key(name, ctx) + b":hypothesis"

    def condition(ex):
        count[0] += 1
        return _safe_check(tgt, ex) is not None

    chunk, size, per_example = 0, 4, None
    while time.monotonic() < stop_at:
        t0, n0 = time.monotonic(), count[0]
        s = settings(
            max_examples=size,
            deadline=None,
            database=database,
            suppress_health_check=list(HealthCheck),
            phases=[Phase.reuse, Phase.generate, Phase.shrink] if chunk == 0 else [Phase.generate, Phase.shrink],
        )
        try:
            ex = find(strat, condition, settings=s, random=_random.Random(ctx.seed * 1_000_003 + chunk),
                      database_key=key)
        except NoSuchExample:
            ex = None
        except Exception:  # noqa: BLE001 - a strategy failure must not abort the campaign
            return count[0]
        if ex is not None:
            v = _safe_check(tgt, ex)
            if v is not None:
                record(ex, v, "hypothesis")
            return count[0]
        done = max(count[0] - n0, 1)
        per_example = (time.monotonic() - t0) / done
        chunk += 1
        size = int(max(1, min(2000, (stop_at - time.monotonic()) / max(per_example, 1e-6))))
        if stop_at - time.monotonic() < per_example:
            break
    return count[0]


# ====================================================================== replay
@dataclasses.dataclass
class ReplayResult:
    """Outcome of :func:`replay`: ``reproduced`` is True when the recorded property still fails."""

    reproduced: bool
    recorded: dict
    violation: Violation | None

    def to_dict(self) -> dict:
        return encode_json(
            {
                "reproduced": self.reproduced,
                "target": self.recorded.get("target"),
                "property": self.recorded.get("property"),
                "recorded_violated_by": self.recorded.get("violated_by"),
                "violation": self.violation.to_dict() if self.violation else None,
            }
        )


def load_counterexample(path) -> dict:
    """Read and validate a counterexample file written by a campaign.

    Raises
    ------
    ModboatVerifyError
        Unreadable, not JSON, or not a counterexample of a known format.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ModboatVerifyError(f"counterexample file {str(p)!r} cannot be read: {exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModboatVerifyError(f"counterexample file {str(p)!r} is not JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != COUNTEREXAMPLE_FORMAT:
        raise ModboatVerifyError(
            f"{str(p)!r} is not a counterexample file (format={data.get('format') if isinstance(data, dict) else None!r}, "
            f"expected {COUNTEREXAMPLE_FORMAT!r})"
        )
    for key in ("target", "property", "input", "context"):
        if key not in data:
            raise ModboatVerifyError(f"counterexample file {str(p)!r} lacks field {key!r}")
    return decode_json(data)


def replay(path_or_record, *, hooks: dict | None = None) -> ReplayResult:
    """Re-run a counterexample deterministically against the current code.

    Parameters
    ----------
    path_or_record : path or dict
        A file written by a campaign, or its loaded content.
    hooks : dict, optional
        Substitute implementations (the file only names the ones the
        campaign used; by default the package's own run).

    Returns
    -------
    ReplayResult
    """
    rec = path_or_record if isinstance(path_or_record, dict) else load_counterexample(path_or_record)
    name = rec["target"]
    names = target_names()
    if name not in names:
        raise ModboatVerifyError(f"counterexample target={name!r} is not registered (known: {', '.join(names)})")
    c = rec["context"]
    design = TailDesign.from_dict(c["design"], name=c.get("design_name", "replay"))
    ctx = Context(design=design, seed=int(rec.get("seed", c.get("seed", 0))), max_boats=int(c.get("max_boats", 6)),
                  margin=float(c.get("margin_m", 0.0)), transition=c.get("transition", "synchronized"),
                  hooks=dict(hooks or {}))
    tgt = _REGISTRY[name][0](ctx)
    v = _safe_check(tgt, rec["input"])
    reproduced = v is not None and v.property == rec["property"]
    return ReplayResult(reproduced=reproduced, recorded=rec, violation=v)


# ====================================================================== shared helpers
_LATTICE_CACHE: dict = {}


def _lattice(cells, design: TailDesign):
    """A cached Lattice from JSON cells; Invalid for anything a Lattice refuses."""
    from .errors import LatticeError
    from .lattice import Lattice

    try:
        key = (tuple((int(c), int(r)) for c, r in cells), design.r_t, design.mass, design.inertia)
    except (TypeError, ValueError):
        raise Invalid(f"cells={cells!r} are not (col, row) pairs") from None
    lat = _LATTICE_CACHE.get(key)
    if lat is None:
        try:
            lat = Lattice.from_cells(list(key[0]), design=design)
        except LatticeError as exc:
            raise Invalid(str(exc)) from None
        if len(_LATTICE_CACHE) > 4096:
            _LATTICE_CACHE.clear()
        _LATTICE_CACHE[key] = lat
    return lat


def _random_cells(rng: np.random.Generator, n: int, min_columns: int = 2) -> list:
    """A random 4-connected polyomino of n cells at least min_columns wide (growth from a seed cell)."""
    for _ in range(100):
        cells = [(0, 0)]
        occ = {(0, 0)}
        while len(cells) < n:
            c, r = cells[int(rng.integers(len(cells)))]
            dc, dr = ((1, 0), (-1, 0), (0, 1), (0, -1))[int(rng.integers(4))]
            nb = (c + dc, r + dr)
            if nb not in occ:
                occ.add(nb)
                cells.append(nb)
        if len({c for c, _ in cells}) >= min_columns:
            c0 = min(c for c, _ in cells)
            r0 = min(r for _, r in cells)
            return [[c - c0, r - r0] for c, r in cells]
    return [[i, 0] for i in range(n)]


def _drop_cell_candidates(cells) -> Iterable[list]:
    for i in range(len(cells)):
        yield cells[:i] + cells[i + 1:]


def _err_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


from . import _fuzz_targets  # noqa: E402,F401  (registers the built-in targets)
