"""One cycle's command: the value that travels from the controller to the guard and the boats.

A :class:`CycleCommand` is one shared period and, per boat id, a centreline
``phi0`` (exactly ``0.0`` or ``math.pi``) and an amplitude ``A`` (rad) — the
parameters of the paper's waveform (eq. "waveformNew") for one cycle.  JSON
form::

    {"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 1.2}, ...]}

Validation is strict, because the guard must reject malformed input with a
precise reason rather than pass it on (docs/conventions.md §6): every error is a
:class:`~modboat_verify.errors.CommandError` naming the boat, the field and
the value.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import CommandError

if TYPE_CHECKING:  # annotations only
    from .design import TailDesign
    from .lattice import Lattice

__all__ = ['BoatCommand', 'CycleCommand', 'check_command', 'check_phi0', 'screen_input', 'PHI0_TOLERANCE',
           'MAX_INPUT_DEPTH', 'MAX_INPUT_NODES']

#: phi0 within this of 0 or pi (rad) is snapped to exactly 0.0 / math.pi; anything else is rejected.
PHI0_TOLERANCE = 1e-9

#: a command is three containers deep (object, boats list, boat object); deeper input is rejected unread
MAX_INPUT_DEPTH = 8
#: more values than this (a 30 x 30 command has about 3,600) is rejected unread
MAX_INPUT_NODES = 200_000
_FLOAT_BITS = 1024  # an integer of more bits than this has no float value

_PAPER_PERIOD_S = 1.5  # Sec. III: T = 1.5 s
_TOP_FIELDS = ("period_s", "boats")
_BOAT_FIELDS = ("id", "phi0", "amplitude")


def _is_real(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _where(boat_id) -> str:
    return "command" if boat_id is None else f"boat {_short(boat_id)}"


def check_phi0(phi0, *, boat_id=None) -> float:
    """Return ``phi0`` snapped to exactly ``0.0`` or ``math.pi``.

    Values within :data:`PHI0_TOLERANCE` of ``0``, ``pi`` or ``-pi`` (the same
    direction) are accepted; anything else is not one of the two centrelines
    that Theorem 1 allows (Assumption "Forward/Reverse").

    Raises
    ------
    CommandError
        Not a real number, not finite, or not in {0, pi}.

    Examples
    --------
    >>> check_phi0(3.14159265359) == math.pi
    True
    """
    where = _where(boat_id)
    if not _is_real(phi0):
        raise CommandError(f"{where}: phi0={_short(phi0)} must be a number (0 or pi rad), not {type(phi0).__name__}")
    v = _as_float(phi0, f"{where}: phi0")
    if not math.isfinite(v):
        raise CommandError(f"{where}: phi0={v!r} must be finite (0 or pi rad)")
    if abs(v) <= PHI0_TOLERANCE:
        return 0.0
    if abs(abs(v) - math.pi) <= PHI0_TOLERANCE:
        return math.pi
    raise CommandError(f"{where}: phi0={v!r} rad must be 0 or pi (within {PHI0_TOLERANCE:g} rad)")


def _check_amplitude(amplitude, *, boat_id, a_max=None) -> float:
    where = _where(boat_id)
    if not _is_real(amplitude):
        raise CommandError(
            f"{where}: amplitude={_short(amplitude)} must be a number (rad), not {type(amplitude).__name__}"
        )
    v = _as_float(amplitude, f"{where}: amplitude")
    if not math.isfinite(v):
        raise CommandError(f"{where}: amplitude={v!r} must be finite (rad)")
    if v < 0.0:
        raise CommandError(f"{where}: amplitude={v!r} rad must be >= 0")
    if a_max is not None and v > a_max:
        raise CommandError(f"{where}: amplitude={v!r} rad exceeds the design's A_max={a_max!r} rad")
    return v + 0.0  # -0.0 -> 0.0: one bit pattern for "stopped"


def _check_id(boat_id, *, position) -> int:
    if isinstance(boat_id, (bool, np.bool_)) or not isinstance(boat_id, (int, np.integer)):
        raise CommandError(f"boats[{position}]: id={_short(boat_id)} must be an integer, not {type(boat_id).__name__}")
    if boat_id < 0:
        raise CommandError(f"boats[{position}]: id={_short(boat_id)} must be >= 0")
    return int(boat_id)


def _as_float(value, what: str) -> float:
    """``float(value)`` for a real number; an integer too large for a float is a CommandError."""
    try:
        return float(value)
    except OverflowError:
        bits = int(value).bit_length()
        raise CommandError(f"{what}: an integer of {bits} bits is too large for a float") from None


def _check_period(period_s) -> float:
    if not _is_real(period_s):
        raise CommandError(f"period_s={_short(period_s)} must be one positive number (s), not {type(period_s).__name__}")
    v = _as_float(period_s, "period_s")
    if not (math.isfinite(v) and v > 0.0):
        raise CommandError(f"period_s={v!r} must be a positive finite number (s)")
    return v


def _check_period_range(period_s: float, design) -> None:
    lo, hi = design.period_min_s, design.period_max_s
    if not lo <= period_s <= hi:
        raise CommandError(
            f"period_s={period_s!r} s is outside the design's admissible range [{lo!r}, {hi!r}] s"
        )


def _short(value, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters; never raises (huge integers, deep nesting)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
        return f"<integer of {value.bit_length()} bits>"
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 — a value's repr must never turn a rejection into a crash
        return f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def screen_input(value: object, *, max_depth: int = MAX_INPUT_DEPTH, max_nodes: int = MAX_INPUT_NODES) -> str | None:
    """Why ``value`` lies outside the domain of command input, or None when it lies inside.

    The walk is iterative and bounded (it never recurses and visits at most
    ``max_nodes`` values), so it answers for any value: nesting of any depth,
    integers of any size, cycles.  Inside the domain means: at most
    ``max_depth`` containers deep, at most ``max_nodes`` values, and every
    integer representable as a float.  Whether it is a valid command is then
    for :meth:`CycleCommand.from_dict` to say.

    Returns
    -------
    str or None
        The reason, naming where (``boats[0].amplitude``) and what.

    Examples
    --------
    >>> screen_input({"period_s": 1.5, "boats": []}) is None
    True
    >>> screen_input({"period_s": 10 ** 400, "boats": []})
    'period_s: an integer of 1329 bits is too large for a float'
    >>> screen_input([[[[[[[[[[]]]]]]]]]])
    'input nested deeper than 8 levels (at [0][0][0][0][0][0][0][0])'
    """
    stack = [(value, 0, "")]
    nodes = 0
    while stack:
        v, depth, where = stack.pop()
        nodes += 1
        if nodes > max_nodes:
            return f"input has more than {max_nodes} values"
        if isinstance(v, (dict, list, tuple)):
            if depth >= max_depth:
                return f"input nested deeper than {max_depth} levels (at {where or 'the top'})"
            if isinstance(v, dict):
                for k, item in v.items():
                    key = k if isinstance(k, str) else _short(k, 20)
                    stack.append((item, depth + 1, f"{where}.{key[:40]}" if where else key[:40]))
            else:
                for i, item in enumerate(v):
                    stack.append((item, depth + 1, f"{where}[{i}]"))
        elif isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > _FLOAT_BITS:
            return f"{where or 'input'}: an integer of {v.bit_length()} bits is too large for a float"
    return None


def _check_fields(data: Mapping, allowed: tuple[str, ...], where: str) -> None:
    extra = [k for k in data if k not in allowed]
    if extra:
        k = extra[0]
        close = difflib.get_close_matches(str(k), allowed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise CommandError(f"{where}: unknown field {_short(k)}{hint}; allowed: {', '.join(allowed)}")
    missing = [k for k in allowed if k not in data]
    if missing:
        raise CommandError(f"{where}: missing field {missing[0]!r}")


@dataclasses.dataclass(frozen=True)
class BoatCommand:
    """One boat's waveform parameters for one cycle.

    Attributes
    ----------
    id : int
    phi0 : float, rad
        Exactly ``0.0`` (forward) or ``math.pi`` (reverse).
    amplitude : float, rad
        ``>= 0``.

    Raises
    ------
    CommandError
        Wrong type, non-finite, phi0 not in {0, pi}, negative amplitude.
    """

    id: int
    phi0: float
    amplitude: float

    def __post_init__(self):
        if isinstance(self.id, (bool, np.bool_)) or not isinstance(self.id, (int, np.integer)) or self.id < 0:
            raise CommandError(f"boat id={_short(self.id)} must be a non-negative integer, not {type(self.id).__name__}")
        bid = int(self.id)
        object.__setattr__(self, "id", bid)
        object.__setattr__(self, "phi0", check_phi0(self.phi0, boat_id=bid))
        object.__setattr__(self, "amplitude", _check_amplitude(self.amplitude, boat_id=bid))

    def to_dict(self) -> dict:
        return {"id": self.id, "phi0": self.phi0, "amplitude": self.amplitude}


def _check_boats(boats, kind: type) -> tuple:
    """The boat commands as a tuple, each a ``kind`` and no id twice; a :class:`CommandError` names the culprit."""
    try:
        out = tuple(boats)
    except TypeError:
        raise CommandError(f"boats={_short(boats)} must be a list of boat commands") from None
    seen: set[int] = set()
    for i, b in enumerate(out):
        if not isinstance(b, kind):
            raise CommandError(f"boats[{i}]={_short(b)} must be a {kind.__name__}")
        if b.id in seen:
            raise CommandError(f"boats[{i}]: id={_short(b.id)} is duplicated; each boat appears once")
        seen.add(b.id)
    return out


@dataclasses.dataclass(frozen=True)
class CycleCommand:
    """The command for one cycle: a shared period and one :class:`BoatCommand` per boat.

    Parameters
    ----------
    period_s : float, s
        One positive finite period for all boats (Assumption "Phase Lock").
    boats : iterable of BoatCommand
        Unique ids; kept in the given order.

    Raises
    ------
    CommandError
        Bad period, duplicate ids, or an element that is not a BoatCommand.

    Examples
    --------
    >>> c = CycleCommand.from_json('{"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": 1.2}]}')
    >>> c.boats[0].amplitude, c.to_dict()["period_s"]
    (1.2, 1.5)
    """

    period_s: float
    boats: tuple[BoatCommand, ...]

    def __post_init__(self):
        object.__setattr__(self, "period_s", _check_period(self.period_s))
        object.__setattr__(self, "boats", _check_boats(self.boats, BoatCommand))

    # ------------------------------------------------------------------ views
    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(b.id for b in self.boats)

    @property
    def phi0(self) -> np.ndarray:
        """Centrelines (rad) in the command's boat order."""
        return np.array([b.phi0 for b in self.boats], dtype=float)

    @property
    def amplitudes(self) -> np.ndarray:
        """Amplitudes (rad) in the command's boat order."""
        return np.array([b.amplitude for b in self.boats], dtype=float)

    @property
    def omega(self) -> float:
        """Angular frequency ``2 pi / period_s`` (rad/s)."""
        return 2.0 * math.pi / self.period_s

    def boat(self, boat_id: int) -> BoatCommand:
        """The command of one boat.

        Raises
        ------
        CommandError
            Unknown id.
        """
        for b in self.boats:
            if b.id == boat_id:
                return b
        raise CommandError(f"boat id={_short(boat_id)} is not in the command (ids {list(self.ids)})")

    def ordered(self, ids: Iterable[int]) -> "CycleCommand":
        """The same command with its boats in the order of ``ids`` (e.g. a lattice's boat order)."""
        return CycleCommand(self.period_s, tuple(self.boat(i) for i in ids))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_arrays(cls, ids: Iterable[int], phi0: Iterable[float], amplitudes: Iterable[float],
                    period_s: float) -> "CycleCommand":
        """Build from parallel sequences of ids, centrelines (rad) and amplitudes (rad)."""
        ids = list(ids)
        phi0 = list(phi0)
        amplitudes = list(amplitudes)
        if not len(ids) == len(phi0) == len(amplitudes):
            raise CommandError(
                f"ids, phi0 and amplitudes have lengths {len(ids)}, {len(phi0)}, {len(amplitudes)}; they must match"
            )
        boats = []
        for i, (b, p, a) in enumerate(zip(ids, phi0, amplitudes)):
            bid = _check_id(b, position=i)
            boats.append(BoatCommand(bid, p, a))
        return cls(period_s, tuple(boats))

    @classmethod
    def stop(cls, ids: Iterable[int], previous: "CycleCommand | None" = None, *, period_s: float | None = None) -> "CycleCommand":
        """The safe stop (docs/conventions.md §6): every amplitude 0, each boat on its previous centreline.

        Parameters
        ----------
        ids : iterable of int
            The boats to stop, in the order wanted.
        previous : CycleCommand, optional
            The last cycle's command; a boat absent from it (or every boat
            before the first cycle) gets ``phi0 = 0``.
        period_s : float, s, optional
            Default: the previous command's period, else the paper's 1.5 s.

        Examples
        --------
        >>> prev = CycleCommand.from_arrays([1, 2], [0.0, math.pi], [1.0, 2.0], 1.5)
        >>> [b.phi0 for b in CycleCommand.stop([1, 2, 3], prev).boats] == [0.0, math.pi, 0.0]
        True
        """
        if period_s is None:
            period_s = previous.period_s if previous is not None else _PAPER_PERIOD_S
        prev = {b.id: b.phi0 for b in previous.boats} if previous is not None else {}
        boats = []
        for i, b in enumerate(ids):
            bid = _check_id(b, position=i)
            boats.append(BoatCommand(bid, prev.get(bid, 0.0), 0.0))
        return cls(period_s, tuple(boats))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, design: TailDesign | None = None,
                  lattice: Lattice | None = None) -> "CycleCommand":
        """Parse and validate the JSON-ready form.

        Parameters
        ----------
        data : dict
            ``{"period_s": float, "boats": [{"id": int, "phi0": float, "amplitude": float}, ...]}``;
            no other fields (a misspelt field is an error, not ignored).
        design : TailDesign, optional
            When given, amplitudes above its ``amplitude_max`` and periods outside
        ``[period_min_s, period_max_s]`` are rejected.
        lattice : Lattice, optional
            When given, the boats must be exactly the lattice's.

        Raises
        ------
        CommandError
            Names the boat, field and value.
        """
        if not isinstance(data, Mapping):
            raise CommandError(f"command={_short(data)} must be an object with fields period_s and boats")
        _check_fields(data, _TOP_FIELDS, "command")
        period = _check_period(data["period_s"])
        raw = data["boats"]
        if not isinstance(raw, (list, tuple)):
            raise CommandError(f"boats={_short(raw)} must be a list of boat objects")
        boats = []
        seen: dict[int, int] = {}
        for i, item in enumerate(raw):
            if not isinstance(item, Mapping):
                raise CommandError(f"boats[{i}]={_short(item)} must be an object with fields id, phi0, amplitude")
            bid_raw = item.get("id")
            label = f"boats[{i}]" if not _is_real(bid_raw) or isinstance(bid_raw, float) else f"boat {_short(bid_raw)}"
            _check_fields(item, _BOAT_FIELDS, label)
            bid = _check_id(bid_raw, position=i)
            if bid in seen:
                raise CommandError(f"boats[{i}]: id={_short(bid)} is duplicated (also boats[{seen[bid]}])")
            seen[bid] = i
            phi0 = check_phi0(item["phi0"], boat_id=bid)
            amp = _check_amplitude(item["amplitude"], boat_id=bid)
            boats.append(BoatCommand(bid, phi0, amp))
        cmd = cls(period, tuple(boats))
        return check_command(cmd, design=design, lattice=lattice)

    @classmethod
    def from_json(cls, text: str | bytes | bytearray, *, design: TailDesign | None = None,
                  lattice: Lattice | None = None) -> "CycleCommand":
        """Parse a JSON command; see :meth:`from_dict`.

        ``NaN`` and ``Infinity`` literals parse but are rejected as non-finite.
        """
        if isinstance(text, (bytes, bytearray)):
            try:
                text = text.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise CommandError(f"command is not UTF-8: {exc}") from None
        if not isinstance(text, str):
            raise CommandError(f"command={_short(text)} must be a JSON string")
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CommandError(f"command is not valid JSON: {exc}") from None
        return cls.from_dict(data, design=design, lattice=lattice)

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        return {"period_s": self.period_s, "boats": [b.to_dict() for b in self.boats]}

    def to_json(self, **kwargs: Any) -> str:
        """JSON text; floats round-trip exactly (``repr`` precision), non-finite never occurs."""
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)


def check_command(command: CycleCommand, *, design: TailDesign | None = None,
                  lattice: Lattice | None = None) -> CycleCommand:
    """Check a command against a design's amplitude cap and a lattice's boats; return it.

    Parameters
    ----------
    command : CycleCommand
    design : TailDesign, optional
        Amplitudes must be ``<= design.amplitude_max`` and the period must lie
        in ``[design.period_min_s, design.period_max_s]``.
    lattice : Lattice, optional
        The command must name exactly the lattice's boats.

    Raises
    ------
    CommandError
        The boat, field and value at fault, or the missing/unknown boats.
    """
    if not isinstance(command, CycleCommand):
        raise CommandError(f"command={_short(command)} must be a CycleCommand")
    if design is not None:
        _check_period_range(command.period_s, design)
        for b in command.boats:
            _check_amplitude(b.amplitude, boat_id=b.id, a_max=design.amplitude_max)
    if lattice is not None:
        have = set(command.ids)
        want = set(lattice.ids)
        missing = sorted(want - have)
        unknown = sorted(have - want)
        if missing:
            raise CommandError(f"boats missing from the command: {missing} (the configuration has {list(lattice.ids)})")
        if unknown:
            raise CommandError(f"unknown boats in the command: {_short(unknown)} (the configuration has {list(lattice.ids)})")
    return command
