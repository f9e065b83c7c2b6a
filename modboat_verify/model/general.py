"""General cycle commands: any centreline, amplitude and phase offset per boat, one shared period.

The paper restricts every boat to ``phi0 in {0, pi}`` and no phase offset
(Assumptions "Forward/Reverse" and "Phase Lock") so that its collision proof
stays tractable.  A controller that makes a raft holonomic (the paper's future
work, Sec. VIII) needs every boat's centreline, amplitude and phase free.  A
:class:`GeneralCommand` is one cycle of such waveforms:

    phi_i(t) = phi0_i + A_i cos(w t + phase_i),   w = 2 pi / period_s,   t in [0, period_s)

JSON form::

    {"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.7, "amplitude": 1.2, "phase": 0.5}, ...]}

The paper's waveform ``phi0 + A cos(w t) cos(phi0)`` with ``phi0 in {0, pi}``
is exactly the case ``phase = 0`` (``phi0 = 0``) and ``phase = pi``
(``phi0 = pi``: ``cos(w t + pi) = -cos(w t)``), with the same motor angles at
every instant (:meth:`GeneralCommand.from_cycle_command`).

Centrelines are motor angles, not directions: ``phi0`` lies in the closed
interval ``[-pi, pi]``.  ``-pi`` and ``pi`` point the tail the same way, but a
motor moving from ``0`` to either turns the direct way between the unwrapped
angles (through ``-pi/2`` or ``+pi/2``), so both are admitted, and the paper's
reverse centreline ``pi`` maps onto itself (docs/general.md).  Phases lie in
``[-2 pi, 2 pi]`` (one turn either way; farther values only lose precision in
``cos(w t + phase)``).

Validation is as strict as for :class:`~modboat_verify.model.command.CycleCommand`:
every error is a :class:`~modboat_verify.errors.CommandError` naming the boat,
the field and the value.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import CommandError
from .command import (
    CycleCommand,
    _as_float,
    _check_amplitude,
    _check_boats,
    _check_fields,
    _check_id,
    _check_period,
    _check_period_range,
    _is_real,
    _short,
    _where,
    screen_input,
)

if TYPE_CHECKING:  # annotations only
    from .design import TailDesign
    from .lattice import Lattice

__all__ = ["GeneralBoatCommand", "GeneralCommand", "check_general_command", "PHASE_LIMIT"]

#: largest |phase| (rad) a general command may carry: one turn either way
PHASE_LIMIT = 2.0 * math.pi

_TOP_FIELDS = ("period_s", "boats")
_BOAT_FIELDS = ("id", "phi0", "amplitude", "phase")


def _check_real(value, field: str, boat_id, unit: str = "rad") -> float:
    where = _where(boat_id)
    if not _is_real(value):
        raise CommandError(f"{where}: {field}={_short(value)} must be a number ({unit}), not {type(value).__name__}")
    v = _as_float(value, f"{where}: {field}")
    if not math.isfinite(v):
        raise CommandError(f"{where}: {field}={v!r} must be finite ({unit})")
    return v + 0.0  # -0.0 -> 0.0


def _check_general_phi0(phi0, *, boat_id=None) -> float:
    v = _check_real(phi0, "phi0", boat_id)
    if not -math.pi <= v <= math.pi:
        raise CommandError(f"{_where(boat_id)}: phi0={v!r} rad must lie in [-pi, pi]")
    return v


def _check_phase(phase, *, boat_id=None) -> float:
    v = _check_real(phase, "phase", boat_id)
    if not -PHASE_LIMIT <= v <= PHASE_LIMIT:
        raise CommandError(f"{_where(boat_id)}: phase={v!r} rad must lie in [-2 pi, 2 pi]")
    return v


@dataclasses.dataclass(frozen=True)
class GeneralBoatCommand:
    """One boat's general waveform for one cycle: ``phi0 + amplitude cos(w t + phase)``.

    Attributes
    ----------
    id : int
    phi0 : float, rad
        Centreline, a motor angle in ``[-pi, pi]``.
    amplitude : float, rad
        ``>= 0``.
    phase : float, rad
        Phase offset in ``[-2 pi, 2 pi]``.

    Raises
    ------
    CommandError
        Wrong type, non-finite or out-of-range value (names the boat, field and value).
    """

    id: int
    phi0: float
    amplitude: float
    phase: float = 0.0

    def __post_init__(self):
        if isinstance(self.id, (bool, np.bool_)) or not isinstance(self.id, (int, np.integer)) or self.id < 0:
            raise CommandError(f"boat id={_short(self.id)} must be a non-negative integer, not {type(self.id).__name__}")
        bid = int(self.id)
        object.__setattr__(self, "id", bid)
        object.__setattr__(self, "phi0", _check_general_phi0(self.phi0, boat_id=bid))
        object.__setattr__(self, "amplitude", _check_amplitude(self.amplitude, boat_id=bid))
        object.__setattr__(self, "phase", _check_phase(self.phase, boat_id=bid))

    @property
    def boundary(self) -> float:
        """The motor angle at the cycle boundary ``t = 0`` (and ``t = period_s``), rad."""
        return self.phi0 + self.amplitude * math.cos(self.phase)

    def to_dict(self) -> dict:
        return {"id": self.id, "phi0": self.phi0, "amplitude": self.amplitude, "phase": self.phase}


@dataclasses.dataclass(frozen=True)
class GeneralCommand:
    """One cycle of general waveforms: a shared period and one :class:`GeneralBoatCommand` per boat.

    Parameters
    ----------
    period_s : float, s
        One positive finite period for all boats.
    boats : iterable of GeneralBoatCommand
        Unique ids; kept in the given order.

    Raises
    ------
    CommandError
        Bad period, duplicate ids, or an element that is not a GeneralBoatCommand.

    Examples
    --------
    >>> c = GeneralCommand.from_json('{"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.7, "amplitude": 1.2, '
    ...                              '"phase": 0.5}]}')
    >>> c.boats[0].phase, round(float(c.angles(0.0)[0]), 6)
    (0.5, 1.753099)
    """

    period_s: float
    boats: tuple[GeneralBoatCommand, ...]

    def __post_init__(self):
        object.__setattr__(self, "period_s", _check_period(self.period_s))
        object.__setattr__(self, "boats", _check_boats(self.boats, GeneralBoatCommand))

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
    def phases(self) -> np.ndarray:
        """Phase offsets (rad) in the command's boat order."""
        return np.array([b.phase for b in self.boats], dtype=float)

    @property
    def omega(self) -> float:
        """Angular frequency ``2 pi / period_s`` (rad/s)."""
        return 2.0 * math.pi / self.period_s

    @property
    def boundary(self) -> np.ndarray:
        """Motor angles at the cycle boundary (``t = 0``), rad, in the command's boat order."""
        return self.phi0 + self.amplitudes * np.cos(self.phases)

    def angles(self, t: float | np.ndarray) -> np.ndarray:
        """Motor angles ``phi0 + A cos(w t + phase)`` at time(s) ``t`` (s); shape ``(n_boats,) + shape(t)``."""
        t = np.asarray(t, dtype=float)
        ph = self.omega * t[..., None] + self.phases
        out = self.phi0 + self.amplitudes * np.cos(ph)
        return np.moveaxis(out, -1, 0)

    def boat(self, boat_id: int) -> GeneralBoatCommand:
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

    def ordered(self, ids: Iterable[int]) -> "GeneralCommand":
        """The same command with its boats in the order of ``ids`` (e.g. a lattice's boat order)."""
        return GeneralCommand(self.period_s, tuple(self.boat(i) for i in ids))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_arrays(cls, ids: Iterable[int], phi0: Iterable[float], amplitudes: Iterable[float],
                    phases: Iterable[float], period_s: float) -> "GeneralCommand":
        """Build from parallel sequences of ids, centrelines, amplitudes and phases (rad)."""
        ids, phi0, amplitudes, phases = list(ids), list(phi0), list(amplitudes), list(phases)
        if not len(ids) == len(phi0) == len(amplitudes) == len(phases):
            raise CommandError(f"ids, phi0, amplitudes and phases have lengths {len(ids)}, {len(phi0)}, "
                               f"{len(amplitudes)}, {len(phases)}; they must match")
        boats = [GeneralBoatCommand(_check_id(b, position=i), p, a, f)
                 for i, (b, p, a, f) in enumerate(zip(ids, phi0, amplitudes, phases))]
        return cls(period_s, tuple(boats))

    @classmethod
    def from_cycle_command(cls, command: CycleCommand) -> "GeneralCommand":
        """The paper's restricted command as a general one, with the same motor angles at every instant.

        ``phi0 = 0``: phase 0.  ``phi0 = pi``: phase ``pi``, since
        ``pi + A cos(w t + pi) = pi - A cos(w t) = pi + A cos(w t) cos(pi)``.

        Examples
        --------
        >>> c = CycleCommand.from_arrays([1, 2], [0.0, math.pi], [1.0, 2.0], 1.5)
        >>> [b.phase for b in GeneralCommand.from_cycle_command(c).boats] == [0.0, math.pi]
        True
        """
        if not isinstance(command, CycleCommand):
            raise CommandError(f"command={_short(command)} must be a CycleCommand")
        return cls(command.period_s, tuple(
            GeneralBoatCommand(b.id, b.phi0, b.amplitude, 0.0 if b.phi0 == 0.0 else math.pi) for b in command.boats))

    @classmethod
    def stop(cls, ids: Iterable[int], previous: "GeneralCommand | None" = None, *,
             period_s: float | None = None) -> "GeneralCommand":
        """Every amplitude 0, each boat on its previous centreline (0 for a boat not in ``previous``)."""
        if period_s is None:
            period_s = previous.period_s if previous is not None else 1.5
        prev = {b.id: b.phi0 for b in previous.boats} if previous is not None else {}
        return cls(period_s, tuple(GeneralBoatCommand(_check_id(b, position=i), prev.get(b, 0.0), 0.0, 0.0)
                                   for i, b in enumerate(ids)))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, design: TailDesign | None = None,
                  lattice: Lattice | None = None) -> "GeneralCommand":
        """Parse and validate the JSON-ready form.

        Parameters
        ----------
        data : dict
            ``{"period_s": float, "boats": [{"id": int, "phi0": float, "amplitude": float,
            "phase": float}, ...]}``; no other fields, none missing (a misspelt field is an error).
        design : TailDesign, optional
            When given, amplitudes above its ``amplitude_max`` and periods
            outside ``[period_min_s, period_max_s]`` are rejected.
        lattice : Lattice, optional
            When given, the boats must be exactly the lattice's.

        Raises
        ------
        CommandError
            Names the boat, field and value; input outside the domain of
            command input (nesting, size, huge integers: :func:`screen_input`)
            is rejected unread.
        """
        why = screen_input(data)
        if why is not None:
            raise CommandError(why)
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
                raise CommandError(f"boats[{i}]={_short(item)} must be an object with fields "
                                   f"{', '.join(_BOAT_FIELDS)}")
            bid_raw = item.get("id")
            label = f"boats[{i}]" if not _is_real(bid_raw) or isinstance(bid_raw, float) else f"boat {_short(bid_raw)}"
            _check_fields(item, _BOAT_FIELDS, label)
            bid = _check_id(bid_raw, position=i)
            if bid in seen:
                raise CommandError(f"boats[{i}]: id={_short(bid)} is duplicated (also boats[{seen[bid]}])")
            seen[bid] = i
            boats.append(GeneralBoatCommand(bid, _check_general_phi0(item["phi0"], boat_id=bid),
                                            _check_amplitude(item["amplitude"], boat_id=bid),
                                            _check_phase(item["phase"], boat_id=bid)))
        return check_general_command(cls(period, tuple(boats)), design=design, lattice=lattice)

    @classmethod
    def from_json(cls, text: str | bytes | bytearray, *, design: TailDesign | None = None,
                  lattice: Lattice | None = None) -> "GeneralCommand":
        """Parse a JSON general command; see :meth:`from_dict` (``NaN``/``Infinity`` are rejected as non-finite)."""
        if isinstance(text, (bytes, bytearray)):
            try:
                text = text.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise CommandError(f"command is not UTF-8: {exc}") from None
        if not isinstance(text, str):
            raise CommandError(f"command={_short(text)} must be a JSON string")
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise CommandError(f"command is not valid JSON: {type(exc).__name__}: {str(exc)[:200]}") from None
        return cls.from_dict(data, design=design, lattice=lattice)

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        return {"period_s": self.period_s, "boats": [b.to_dict() for b in self.boats]}

    def to_json(self, **kwargs: Any) -> str:
        """JSON text; floats round-trip exactly."""
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)


def check_general_command(command: GeneralCommand, *, design: TailDesign | None = None,
                          lattice: Lattice | None = None) -> GeneralCommand:
    """Check a general command against a design's amplitude cap and period range and a lattice's boats.

    Raises
    ------
    CommandError
        The boat, field and value at fault, or the missing/unknown boats.
    """
    if not isinstance(command, GeneralCommand):
        raise CommandError(f"command={_short(command)} must be a GeneralCommand")
    if design is not None:
        _check_period_range(command.period_s, design)
        for b in command.boats:
            _check_amplitude(b.amplitude, boat_id=b.id, a_max=design.amplitude_max)
    if lattice is not None:
        have, want = set(command.ids), set(lattice.ids)
        missing, unknown = sorted(want - have), sorted(have - want)
        if missing:
            raise CommandError(f"boats missing from the command: {missing} (the configuration has {list(lattice.ids)})")
        if unknown:
            raise CommandError(f"unknown boats in the command: {_short(unknown)} "
                               f"(the configuration has {list(lattice.ids)})")
    return command
