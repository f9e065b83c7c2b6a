"""Fuzz campaigns: seeded, time-budgeted searches for counterexamples, shrunk and replayable.

A campaign runs one *target* — a property of one part of the suite — for a
time budget.  Built-in targets:

``allocation``
    Random lattices and adversarial wrenches (column-zeroing, at the actuator
    limits, subnormal, signed zeros) through :func:`~modboat_verify.model.allocation.allocate`:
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
    :class:`~modboat_verify.runtime.guard.Guard`.  Every command the guard lets out
    (pass, repaired, or its safe stop) is checked independently by dense
    sampling of the clearance kernel over the cycle and over the jump from
    the previous cycle, each sampled collision confirmed by the shapely
    reference; malformed input must be rejected; decisions must be
    deterministic.
``controller``
    Random lattices, setpoint sequences and observations through
    :class:`~modboat_verify.model.controller.CollectiveController`: every command
    must parse as a valid :class:`~modboat_verify.model.command.CycleCommand` for
    the lattice and design, and boats of one column must share a centreline.
``general``
    Episodes of general waveform commands (random centrelines, amplitudes
    and phases, near-paper ones, malformed ones) and sampled trajectories
    through ``Guard(..., waveform="general")``: every released command is
    sampled over its cycle at the allowed clock offsets and over its jump,
    every trajectory called safe along its samples' straight motion, each
    sampled contact confirmed by the shapely reference; malformed input must
    be rejected.
``all``
    Every registered target, the budget split evenly.

Search.  Each target draws examples with a NumPy generator seeded from the
campaign seed and the target's name, in batches (the kernel and guard oracles
are vectorised over a batch); a short Hypothesis phase first runs the
target's public strategies (:mod:`modboat_verify.testing.strategies`) with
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
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import ModboatVerifyError
from ..model.design import TailDesign
from .campaign import (
    _REGISTRY,
    COUNTEREXAMPLE_FORMAT,
    Context,
    Invalid,
    Target,
    Violation,
    _target_rng,
    register_target,
    target_module,
    target_names,
)
from .shrink import _canonical, decode_json, encode_json, shrink

from . import targets as _targets  # noqa: F401  (registers the built-in targets)

# register_target, Target, Violation, Context and Invalid are defined in .campaign; they are importable
# from here too, the module that runs the campaigns (``modboat_verify.testing.fuzz.register_target``).
__all__ = ['Counterexample', 'CampaignResult', 'ReplayResult', 'run_campaign', 'replay', 'load_counterexample']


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
                # the module to import (--plugin) before replaying a target from outside the package
                "plugin": target_module(self.target),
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
    out: str | Path | None = None,
    db: str | Path | None = None,
    design: TailDesign | None = None,
    margin: float = 0.0,
    transition: str | None = None,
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
        Wall-clock budget of the whole campaign, split evenly between
        targets.  A target's one-time start-up (such as building the guard's
        clearance fields) counts against it; time a target leaves unused, or
        overruns, passes to the later ones, each of which still searches for
        at least a fifth of an even share.  Shrinking each counterexample may
        take up to ``shrink_seconds`` more.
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
    from ..kernel.checker import TRANSITIONS
    from ..kernel.clearance import _check_margin

    design = TailDesign.modboat() if design is None else design
    if not isinstance(design, TailDesign):
        raise ValueError(f"design={design!r} must be a TailDesign")
    if transition is None:
        transition = design.assumed_motor_model  # one default everywhere: the design's declaration
    if transition not in TRANSITIONS:
        raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
    margin = _check_margin(margin)
    if not (0.0 <= hypothesis_share < 1.0):
        raise ValueError(f"hypothesis_share={hypothesis_share!r} must be in [0, 1)")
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
        # This target's slot: an even share of what is left; its start-up is paid from it.
        slot = max(seconds - spent, 0.0) / (len(chosen) - i)
        try:
            tgt = factory(ctx)
            tgt.prepare()
        except ImportError as exc:
            skipped[name] = f"not available: {exc}"
            continue
        startup = time.monotonic() - t_prep
        # Unused time of earlier targets passes on to later ones; an overrun (a slow start-up) is never
        # made up by cutting a target's search below a fifth of an even share.
        budget = max(slot - startup, share / 5.0)
        stats = _run_target(tgt, name, ctx, budget, database, hypothesis_share, shrink_cap, progress, batch)
        spent += startup + stats["elapsed_s"] - stats["shrink_s"]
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
    shrink_spent = [0.0]  # shrinking is paid on top of the search budget, not out of it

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

        ts = time.monotonic()
        small, checks = shrink(ex, fails, target=tgt, deadline=ts + shrink_cap)
        final = _safe_check(tgt, small) or v
        shrink_spent[0] += time.monotonic() - ts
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
    while time.monotonic() < deadline + shrink_spent[0]:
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
            left = deadline + shrink_spent[0] - time.monotonic()
            # About a quarter second per batch, never more than a tenth of what is left.
            size = int(max(1, min(cap, 0.25 / max(per_example, 1e-7), 0.1 * left / max(per_example, 1e-7))))
    report(True)
    return {"examples": examples, "elapsed_s": time.monotonic() - t0, "shrink_s": shrink_spent[0], "budget_s": budget,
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


def replay(path_or_record: str | Path | dict, *, hooks: dict | None = None) -> ReplayResult:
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
        plugin = rec.get("plugin")
        file = rec.get("file") if isinstance(path_or_record, dict) else str(path_or_record)
        file = file if isinstance(file, str) and file else "FILE"
        where = (f"; the module {plugin!r} defines it: import it first "
                 f"(modboat-verify replay --plugin {plugin} {file})" if isinstance(plugin, str) and plugin else
                 f"; import the module that registers it first (modboat-verify replay --plugin MODULE {file})")
        raise ModboatVerifyError(f"counterexample target={name!r} is not registered (known: {', '.join(names)})"
                                 + where)
    c = rec["context"]
    design = TailDesign.from_dict(c["design"], name=c.get("design_name", "replay"))
    ctx = Context(design=design, seed=int(rec.get("seed", c.get("seed", 0))), max_boats=int(c.get("max_boats", 6)),
                  margin=float(c.get("margin_m", 0.0)), transition=c.get("transition"),
                  hooks=dict(hooks or {}))
    tgt = _REGISTRY[name][0](ctx)
    v = _safe_check(tgt, rec["input"])
    reproduced = v is not None and v.property == rec["property"]
    return ReplayResult(reproduced=reproduced, recorded=rec, violation=v)
