"""What a fuzz target is: the target interface, its context, violations, and the registry of targets."""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Callable, Iterable

import numpy as np

from ..model.design import TailDesign

__all__ = ['COUNTEREXAMPLE_FORMAT', 'Violation', 'Invalid', 'Context', 'Target', 'register_target', 'target_names', 'target_module', 'PLUGIN_MODULES', 'ENTRY_POINT_GROUP']

COUNTEREXAMPLE_FORMAT = "modboat-verify/counterexample-1"

#: Modules imported (if present) before targets are listed, so that they can register their own.
PLUGIN_MODULES: tuple[str, ...] = ("modboat_verify.sim",)

#: entry-point group through which other packages add fuzz targets: ``name = "package.module:TargetClass"``
ENTRY_POINT_GROUP = "modboat_verify.fuzz_targets"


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
    transition : {"synchronized", "equal-speed", "independent", "phase-locked"} or None
        Motor model of the cycle-boundary jump (docs/conventions.md §5 X);
        None (default): the design's declared model.
    hooks : dict
        Substitute implementations by name (see the module docstring).
    """

    design: TailDesign
    seed: int
    max_boats: int = 6
    margin: float = 0.0
    transition: str | None = None
    hooks: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.transition is None:
            self.transition = self.design.assumed_motor_model  # one default everywhere: the design's declaration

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
            "motors": self.design.motor_summary(self.transition),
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
        """One-time start-up (compilation, cached fields), run before the search; its time counts against the target's share."""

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


def target_module(name: str) -> str | None:
    """The importable module that defines target ``name``'s factory, when it lies outside this package.

    ``None`` for the built-in targets, for factories defined in ``__main__``
    and for unknown names.  A counterexample of such a target records it, so
    that its replay command can import it (``--plugin MODULE``).
    """
    entry = _REGISTRY.get(name)
    if entry is None:
        return None
    mod = getattr(entry[0], "__module__", None)
    if not isinstance(mod, str) or not mod or mod == "__main__" or mod.split(".")[0] == "modboat_verify":
        return None
    return mod


def _load_plugins() -> None:
    """Import the modules that register targets, then the targets other packages declare as entry points."""
    import importlib
    from importlib import metadata

    for mod in PLUGIN_MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _REGISTRY:
            continue
        factory = ep.load()
        description = getattr(factory, "description", "") or ""
        register_target(ep.name, factory, description=str(description))


def target_names() -> tuple[str, ...]:
    """Registered target names, built-in ones first."""
    _load_plugins()
    return tuple(_REGISTRY)


def _target_rng(seed: int, name: str) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


# ====================================================================== shared helpers
_LATTICE_CACHE: dict = {}


def _lattice(cells, design: TailDesign):
    """A cached Lattice from JSON cells; Invalid for anything a Lattice refuses."""
    from ..errors import LatticeError
    from ..model.lattice import Lattice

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
