"""Configurations of docked Modboats on the square lattice (docs/conventions.md §2, paper Sec. II).

A :class:`Lattice` is an immutable set of boat cells ``(col, row)``: ``col``
grows with +x (starboard), ``row`` grows with +y (forward).  Boats are ordered
row-major from the front-left (front row first, left to right inside a row)
and numbered 1..N unless ids are given.  Positions ``x``, ``y`` are in the
configuration frame S (origin at the centre of mass), the pitch is ``2 r_t``.

The ASCII format (docs/conventions.md §2): one text line per lattice row, the first line is
the front-most row, ``#`` is a boat and ``.`` is empty.  Blank lines before and
after the picture are ignored, short lines are padded with ``.``, and an
optional line ``ids: 5 4 3 2 1`` (anywhere) names the boats in boat order.

:func:`fixed_polyominoes` enumerates every fixed polyomino of ``n`` cells
(Redelmeier's algorithm), which ``certify`` uses to cover all configurations
up to a size.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Iterator
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ControlError, LatticeError

if TYPE_CHECKING:  # annotations only: the model's design module
    from .design import TailDesign

__all__ = ['Lattice', 'NEIGHBOUR_KINDS', 'offset_kind', 'kind_offset', 'kinds_within', 'PAPER_CONFIGS', 'FIGURE_CONFIGS', 'config_names', 'fixed_polyominoes', 'POLYOMINO_COUNTS']

# The paper's values (docs/conventions.md §4, Table "Mass and inertia" N = 1; Table "Tail parameters").
_PAPER_R_T = 0.0762  # m
_PAPER_MASS = 0.66  # kg
_PAPER_INERTIA = 0.00205  # kg m^2

#: Neighbour kinds with the second boat's cell offset (dcol, drow) from the first's (docs/conventions.md §3).
NEIGHBOUR_KINDS: dict[str, tuple[int, int]] = {
    "vertical": (0, -1),  # (front, rear)
    "horizontal": (1, 0),  # (left, right)
    "diagonal-right": (1, -1),  # (front-left, rear-right)
    "diagonal-left": (-1, -1),  # (front-right, rear-left)
}



def offset_kind(dc: int, dr: int) -> str:
    """The name of the pair kind whose second boat sits ``(dc, dr)`` cells from the first: ``"offset(+2,-1)"``.

    The four neighbour kinds keep their names (``offset_kind(0, -1) == "vertical"``).
    Any other pair of boats whose outlines can reach each other (centres
    closer than ``2 r_max`` plus the margin) is a kind of its own, named by
    its cell offset, oriented like the named kinds: the second boat is behind
    the first (``dr < 0``), or beside it to the right (``dr == 0``, ``dc > 0``).

    Raises
    ------
    ValueError
        Offsets that are not integers, ``(0, 0)``, or not in that orientation.
    """
    for name, v in (("dc", dc), ("dr", dr)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name}={v!r} must be an integer number of cells")
    dc, dr = int(dc), int(dr)
    if not (dr < 0 or (dr == 0 and dc > 0)):
        raise ValueError(f"offset ({dc}, {dr}) must point behind (dr < 0) or to the right (dr = 0, dc > 0)")
    for kind, off in NEIGHBOUR_KINDS.items():
        if off == (dc, dr):
            return kind
    return f"offset({dc:+d},{dr:+d})"


def kind_offset(kind: str) -> tuple[int, int]:
    """The cell offset ``(dc, dr)`` of a pair kind's name (the inverse of :func:`offset_kind`).

    Raises
    ------
    ValueError
        A name that is neither a neighbour kind nor ``offset(+DC,-DR)`` in canonical form.
    """
    if kind in NEIGHBOUR_KINDS:
        return NEIGHBOUR_KINDS[kind]
    if isinstance(kind, str) and kind.startswith("offset(") and kind.endswith(")"):
        parts = kind[7:-1].split(",")
        if len(parts) == 2:
            try:
                dc, dr = int(parts[0]), int(parts[1])
            except ValueError:
                dc = dr = None
            if dc is not None and _offset_kind_or_none(dc, dr) == kind:
                return dc, dr
    raise ValueError(f"pair kind {kind!r} is unknown; use one of {sorted(NEIGHBOUR_KINDS)} or 'offset(+DC,-DR)' "
                     "with integer cell offsets")


def _offset_kind_or_none(dc: int, dr: int) -> str | None:
    try:
        return offset_kind(dc, dr)
    except ValueError:
        return None


def kinds_within(reach_cells: float) -> tuple[str, ...]:
    """Every pair kind whose centres are closer than ``reach_cells`` pitches, beyond the four neighbour kinds.

    Parameters
    ----------
    reach_cells : float
        The reach in pitches (``(2 r_max + margin) / (2 r_t)`` for outlines of largest radius ``r_max``).
    """
    if isinstance(reach_cells, bool) or not isinstance(reach_cells, (int, float)) or not math.isfinite(reach_cells):
        raise ValueError(f"reach_cells={reach_cells!r} must be a finite number of pitches")
    m = int(math.floor(reach_cells))
    out = []
    for dr in range(0, -m - 1, -1):
        for dc in range(-m, m + 1):
            k = _offset_kind_or_none(dc, dr)
            if k is not None and k not in NEIGHBOUR_KINDS and math.hypot(dc, dr) < reach_cells:
                out.append(k)
    return tuple(out)


#: The configurations of the paper's tables and drag figure (certify's default sweep), embedded as
#: ``modboat_verify/data/configs/<name>.txt``.
PAPER_CONFIGS = (
    "parallel-2",
    "parallel-3",
    "parallel-4",
    "parallel-5",
    "square",
    "T",
    "P",
    "U",
    "L",
    "3L",
    "4S",
    "4LT",
    "4LW",
)
#: Embedded configurations beyond the tables: the six-boat raft of the paper's Figs. 1 and 6.
FIGURE_CONFIGS = ("six",)

#: Number of fixed polyominoes with n cells (OEIS A001168), n = 1..12 (691,277 in all).
POLYOMINO_COUNTS = (1, 2, 6, 19, 63, 216, 760, 2725, 9910, 36446, 135268, 505861)


def config_names() -> tuple[str, ...]:
    """Names of the embedded configurations, sorted as shipped (see ``geometry/configs/README.md``)."""
    files = resources.files("modboat_verify").joinpath("data", "configs")
    found = sorted(p.name[:-4] for p in files.iterdir() if p.name.endswith(".txt"))
    return tuple(found)


def _components(cells: set[tuple[int, int]]) -> list[list[tuple[int, int]]]:
    """4-connected components, each sorted, ordered by their first cell."""
    todo = set(cells)
    comps = []
    while todo:
        start = min(todo)
        todo.discard(start)
        stack, comp = [start], [start]
        while stack:
            c, r = stack.pop()
            for n in ((c + 1, r), (c - 1, r), (c, r + 1), (c, r - 1)):
                if n in todo:
                    todo.discard(n)
                    stack.append(n)
                    comp.append(n)
        comps.append(sorted(comp))
    return sorted(comps)


class Lattice:
    """An immutable configuration of docked boats.

    Build one with :meth:`from_ascii`, :meth:`from_file` or :meth:`from_cells`.

    Parameters
    ----------
    cells : iterable of (int, int)
        Boat cells ``(col, row)``, any order; row grows forward (+y).
    ids : iterable of int, optional
        Boat ids in boat order (row-major from the front-left); default 1..N.
    design : TailDesign, optional
        Source of the pitch ``2 r_t`` and one boat's mass and inertia; default
        the paper's (``r_t = 0.0762 m``, ``0.66 kg``, ``2.05 g m^2``).
    name : str, optional

    Attributes
    ----------
    ids : tuple of int
    cells : ndarray of int, shape (N, 2)
        ``(col, row)`` in boat order.
    x, y : ndarray of float, shape (N,), m
        Boat centres in the COM frame S (+x starboard, +y forward).
    pitch : float, m
    mass : float, kg
    inertia : float, kg m^2
        Yaw inertia about the COM (parallel-axis theorem).
    width_x, width_y : int
        Boats across x (number of distinct columns spanned) and along y.
    vertical, horizontal, diagonal_right, diagonal_left : tuple of (int, int)
        Neighbour pairs as boat ids, named as in docs/conventions.md §3.
    columns : tuple of tuple of int
        Boat ids sharing a column (equal x), left to right, each front to rear.
    k : tuple of int
        Per boat, 1 + the number of boats contiguously ahead in its column.
    k_rear : tuple of int
        Per boat, 1 + the number of boats contiguously behind in its column
        (the wake order of a boat swimming in reverse).

    Raises
    ------
    LatticeError
        Empty, duplicate cells, not 4-connected, or bad ids.

    Examples
    --------
    >>> lat = Lattice.from_ascii("#.\\n#.\\n#.\\n##")
    >>> lat.ids, lat.k
    ((1, 2, 3, 4, 5), (1, 2, 3, 4, 1))
    >>> lat.vertical
    ((1, 2), (2, 3), (3, 4))
    """

    __slots__ = (
        "_cells",
        "_ids",
        "_x",
        "_y",
        "pitch",
        "mass",
        "inertia",
        "boat_mass",
        "boat_inertia",
        "width_x",
        "width_y",
        "vertical",
        "horizontal",
        "diagonal_right",
        "diagonal_left",
        "columns",
        "k",
        "k_rear",
        "name",
        "_index",
        "_frozen",
    )

    def __init__(self, cells: Iterable, *, ids: Iterable | None = None, design: TailDesign | None = None,
                 name: str = "") -> None:
        try:
            raw = [tuple(c) for c in cells]
        except TypeError:
            raise LatticeError(f"cells={cells!r} must be an iterable of (col, row) pairs") from None
        norm: list[tuple[int, int]] = []
        for i, c in enumerate(raw):
            if len(c) != 2 or not all(
                isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in c
            ):
                raise LatticeError(f"cells[{i}]={c!r} must be a pair of integers (col, row)")
            norm.append((int(c[0]), int(c[1])))
        if not norm:
            raise LatticeError("the configuration is empty: it needs at least one boat")
        seen: dict[tuple[int, int], int] = {}
        for i, c in enumerate(norm):
            if c in seen:
                raise LatticeError(f"duplicate cell (col, row)={c} at cells[{seen[c]}] and cells[{i}]")
            seen[c] = i
        comps = _components(set(norm))
        if len(comps) > 1:
            pieces = "; ".join(f"piece {j + 1}: {', '.join(map(str, p))}" for j, p in enumerate(comps))
            raise LatticeError(f"the configuration is not 4-connected: {len(comps)} pieces ({pieces})")

        # Boat order: front row first (largest row), left to right.
        order = sorted(norm, key=lambda c: (-c[1], c[0]))
        n = len(order)
        if ids is None:
            id_t = tuple(range(1, n + 1))
        else:
            id_t = tuple(ids)
            if len(id_t) != n:
                raise LatticeError(f"ids={list(id_t)!r} has {len(id_t)} entries for {n} boats")
            for i, b in enumerate(id_t):
                if isinstance(b, (bool, np.bool_)) or not isinstance(b, (int, np.integer)) or b < 0:
                    raise LatticeError(f"ids[{i}]={b!r} must be a non-negative integer")
            id_t = tuple(int(b) for b in id_t)
            if len(set(id_t)) != n:
                dup = sorted({b for b in id_t if id_t.count(b) > 1})
                raise LatticeError(f"ids={list(id_t)!r} repeat boat id(s) {dup}")

        if design is None:
            r_t, m1, i1 = _PAPER_R_T, _PAPER_MASS, _PAPER_INERTIA
        else:
            r_t, m1, i1 = design.r_t, design.mass, design.inertia
        pitch = 2.0 * r_t
        cells_arr = np.array(order, dtype=np.int64).reshape(n, 2)
        # x_i is computed from the integer column offset by one expression, so boats in one
        # column get bitwise-equal x (Appendix A's argument needs equal x, not nearly equal).
        # The mean is exact rational; computing it as fsum/n and subtracting per column keeps it so.
        col_mean = math.fsum(int(c) for c in cells_arr[:, 0]) / n
        row_mean = math.fsum(int(r) for r in cells_arr[:, 1]) / n
        x = (cells_arr[:, 0].astype(float) - col_mean) * pitch
        y = (cells_arr[:, 1].astype(float) - row_mean) * pitch
        x.setflags(write=False)
        y.setflags(write=False)
        cells_arr.setflags(write=False)

        index = {c: i for i, c in enumerate(order)}
        pairs: dict[str, list[tuple[int, int]]] = {k: [] for k in NEIGHBOUR_KINDS}
        for i, (c, r) in enumerate(order):
            for kind, (dc, dr) in NEIGHBOUR_KINDS.items():
                j = index.get((c + dc, r + dr))
                if j is not None:
                    pairs[kind].append((id_t[i], id_t[j]))

        cols: dict[int, list[int]] = {}
        for i, (c, _r) in enumerate(order):
            cols.setdefault(c, []).append(i)  # already front to rear
        k_ahead, k_behind = [0] * n, [0] * n
        for i, (c, r) in enumerate(order):
            a = 1
            while (c, r + a) in index:
                a += 1
            b = 1
            while (c, r - b) in index:
                b += 1
            k_ahead[i], k_behind[i] = a, b

        self._cells = cells_arr
        self._ids = id_t
        self._x = x
        self._y = y
        self.pitch = pitch
        self.boat_mass = m1
        self.boat_inertia = i1
        self.mass = n * m1
        # Parallel-axis theorem about the COM (paper Sec. II-B).
        self.inertia = n * i1 + m1 * math.fsum(float(v) for v in x * x + y * y)
        self.width_x = int(cells_arr[:, 0].max() - cells_arr[:, 0].min() + 1)
        self.width_y = int(cells_arr[:, 1].max() - cells_arr[:, 1].min() + 1)
        self.vertical = tuple(pairs["vertical"])
        self.horizontal = tuple(pairs["horizontal"])
        self.diagonal_right = tuple(pairs["diagonal-right"])
        self.diagonal_left = tuple(pairs["diagonal-left"])
        self.columns = tuple(tuple(id_t[i] for i in cols[c]) for c in sorted(cols))
        self.k = tuple(k_ahead)
        self.k_rear = tuple(k_behind)
        self.name = str(name)
        self._index = {b: i for i, b in enumerate(id_t)}
        self._frozen = True

    # ------------------------------------------------------------------ immutability
    def __setattr__(self, key, value):
        if getattr(self, "_frozen", False):
            raise AttributeError(f"Lattice is immutable; cannot set {key!r}")
        object.__setattr__(self, key, value)

    def __delattr__(self, key):
        raise AttributeError(f"Lattice is immutable; cannot delete {key!r}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_cells(cls, cells: Iterable, *, ids: Iterable | None = None, design: TailDesign | None = None,
                   name: str = "") -> "Lattice":
        """A lattice from ``(col, row)`` cells (row grows forward); see :class:`Lattice`.

        Examples
        --------
        >>> Lattice.from_cells([(0, 0), (1, 0)]).horizontal
        ((1, 2),)
        """
        return cls(cells, ids=ids, design=design, name=name)

    @classmethod
    def from_ascii(cls, text: str, *, ids: Iterable | None = None, design: TailDesign | None = None,
                   name: str = "") -> "Lattice":
        """Parse the docs/conventions.md §2 ASCII format (first line is the front row, ``#`` boat, ``.`` empty).

        Raises
        ------
        LatticeError
            Not a string, empty, an unknown character (with line and column,
            1-based), a malformed ``ids:`` line, or an invalid shape.

        Examples
        --------
        >>> Lattice.from_ascii("##\\n##").cells.tolist()
        [[0, 1], [1, 1], [0, 0], [1, 0]]
        """
        if not isinstance(text, str):
            raise LatticeError(f"text={text!r} must be a string")
        lines = text.splitlines()
        file_ids = None
        picture: list[tuple[int, str]] = []  # (1-based line number, content)
        for lineno, line in enumerate(lines, start=1):
            s = line.rstrip()
            if s.lstrip().lower().startswith("ids:"):
                if file_ids is not None:
                    raise LatticeError(f"line {lineno}: a second 'ids:' line")
                body = s.split(":", 1)[1].split()
                try:
                    file_ids = [int(v) for v in body]
                except ValueError:
                    raise LatticeError(f"line {lineno}: ids line {s!r} must list integers") from None
                continue
            picture.append((lineno, s))
        while picture and not picture[0][1]:
            picture.pop(0)
        while picture and not picture[-1][1]:
            picture.pop()
        if not picture:
            raise LatticeError("the configuration is empty: no '#' cells in the text")
        h = len(picture)
        cells = []
        for li, (lineno, s) in enumerate(picture):
            for ci, ch in enumerate(s):
                if ch == "#":
                    cells.append((ci, h - 1 - li))
                elif ch != ".":
                    raise LatticeError(
                        f"line {lineno}, column {ci + 1}: unknown character {ch!r} (use '#' for a boat, '.' for empty)"
                    )
        if not cells:
            raise LatticeError("the configuration is empty: no '#' cells in the text")
        if ids is not None and file_ids is not None:
            raise LatticeError("ids given both in the text ('ids:' line) and as an argument")
        return cls(cells, ids=ids if ids is not None else file_ids, design=design, name=name)

    @classmethod
    def from_file(cls, path_or_name: str | os.PathLike[str], *, design: TailDesign | None = None) -> "Lattice":
        """Read a configuration file, or one of the embedded configurations by name.

        Parameters
        ----------
        path_or_name : str or path-like
            A path to a docs/conventions.md §2 text file, or an embedded name such as ``"L"``
            or ``"parallel-3"`` (see :func:`config_names`).  An existing file
            wins over an embedded name.

        Raises
        ------
        LatticeError
            Neither a readable file nor a known name, or invalid content.

        Examples
        --------
        >>> Lattice.from_file("parallel-3").width_x
        3
        """
        p = Path(path_or_name)
        if p.is_file():
            try:
                text = p.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise LatticeError(f"configuration file {str(p)!r} cannot be read: {exc}") from None
            return cls.from_ascii(text, design=design, name=p.stem)
        name = str(path_or_name)
        res = resources.files("modboat_verify").joinpath("data", "configs", f"{name}.txt")
        if "/" not in name and "\\" not in name and res.is_file():
            return cls.from_ascii(res.read_text(encoding="utf-8"), design=design, name=name)
        raise LatticeError(
            f"configuration {name!r} is neither a file nor an embedded name; known names: {', '.join(config_names())}"
        )

    # ------------------------------------------------------------------ views
    @property
    def ids(self) -> tuple[int, ...]:
        return self._ids

    @property
    def cells(self) -> np.ndarray:
        return self._cells

    @property
    def x(self) -> np.ndarray:
        return self._x

    @property
    def y(self) -> np.ndarray:
        return self._y

    @property
    def n(self) -> int:
        """Number of boats."""
        return len(self._ids)

    def __len__(self) -> int:
        return len(self._ids)

    def index_of(self, boat_id: int) -> int:
        """Position of ``boat_id`` in boat order.

        Raises
        ------
        LatticeError
            Unknown id.
        """
        try:
            return self._index[boat_id]
        except (KeyError, TypeError):
            raise LatticeError(f"boat id={boat_id!r} is not in this configuration (ids {list(self._ids)})") from None

    def pairs(self) -> tuple[tuple[str, int, int], ...]:
        """All neighbour pairs as ``(kind, id_a, id_b)``.

        ``kind`` is one of ``"vertical"``, ``"horizontal"``, ``"diagonal-right"``,
        ``"diagonal-left"`` — the names ``signed_clearance(design, pair, ...)`` takes —
        and ``(id_a, id_b)`` is ordered as docs/conventions.md §3 names it (front/rear, left/right).
        """
        out = []
        for kind, attr in (
            ("vertical", self.vertical),
            ("horizontal", self.horizontal),
            ("diagonal-right", self.diagonal_right),
            ("diagonal-left", self.diagonal_left),
        ):
            out.extend((kind, a, b) for a, b in attr)
        return tuple(out)

    def pairs_within(self, reach: float) -> tuple[tuple[str, int, int], ...]:
        """Every pair of boats whose centres are closer than ``reach`` (m), as ``(kind, id_a, id_b)``.

        The neighbour pairs of :meth:`pairs` first, in their order, then every
        other pair within reach, its kind named by :func:`offset_kind` (the
        second boat behind the first, or to its right).  Boats whose outlines
        can touch are exactly those closer than ``2 r_max`` (plus the margin):
        a guard or a certificate that checks fewer pairs misses contacts of
        long tails.

        Raises
        ------
        ValueError
            ``reach`` not a finite length >= 0.
        """
        if isinstance(reach, bool) or not isinstance(reach, (int, float)) or not math.isfinite(reach) or reach < 0:
            raise ValueError(f"reach={reach!r} must be a finite length >= 0 in m")
        out = list(self.pairs())
        kinds = kinds_within(reach / self.pitch)
        if kinds:
            at = {(int(c), int(r)): self._ids[i] for i, (c, r) in enumerate(self._cells)}
            for kind in kinds:
                dc, dr = kind_offset(kind)
                for (c, r), a in at.items():
                    b = at.get((c + dc, r + dr))
                    if b is not None:
                        out.append((kind, a, b))
        return tuple(out)

    @property
    def controllable(self) -> bool:
        """True when the lattice spans at least two columns (paper Sec. II footnote)."""
        return self.width_x >= 2

    def check_controllable(self) -> "Lattice":
        """Return self if the configuration can be controlled, else raise.

        The structural matrix ``P`` has rank 2 only with two distinct ``x_i``
        (paper Sec. II, footnote on controllability).

        Raises
        ------
        ControlError
            A single-column configuration.
        """
        if self.width_x < 2:
            raise ControlError(
                f"configuration {self.label!r} is one column wide (width_x=1): all boats share "
                "x, so the structural matrix P has rank 1 and no yaw torque can be allocated; "
                "control needs at least two columns"
            )
        return self

    @property
    def label(self) -> str:
        """A one-line name: the configuration's name, else its picture with rows joined by ``/``.

        Examples
        --------
        >>> Lattice.from_cells([(0, 0), (0, 1), (0, 2), (1, 0)]).label
        '#./#./##'
        """
        return self.name or self.to_ascii().replace("\n", "/")

    def to_ascii(self) -> str:
        """The docs/conventions.md §2 picture (front row first), without an ids line.

        Examples
        --------
        >>> print(Lattice.from_cells([(0, 0), (0, 1), (1, 0)]).to_ascii())
        #.
        ##
        """
        c0, r0 = self._cells.min(axis=0)
        occ = {(int(c) - c0, int(r) - r0) for c, r in self._cells}
        rows = []
        for r in range(self.width_y - 1, -1, -1):
            rows.append("".join("#" if (c, r) in occ else "." for c in range(self.width_x)))
        return "\n".join(rows)

    def canonical_cells(self) -> tuple[tuple[int, int], ...]:
        """Cells translated to min col = min row = 0, in boat order."""
        c0, r0 = self._cells.min(axis=0)
        return tuple((int(c - c0), int(r - r0)) for c, r in self._cells)

    def to_dict(self) -> dict:
        """JSON-ready description (SI units)."""
        return {
            "name": self.name,
            "ascii": self.to_ascii(),
            "ids": list(self._ids),
            "cells": self._cells.tolist(),
            "x_m": self._x.tolist(),
            "y_m": self._y.tolist(),
            "pitch_m": self.pitch,
            "mass_kg": self.mass,
            "inertia_kg_m2": self.inertia,
            "width_x": self.width_x,
            "width_y": self.width_y,
            "columns": [list(c) for c in self.columns],
            "k": list(self.k),
            "k_rear": list(self.k_rear),
            "pairs": [list(p) for p in self.pairs()],
        }

    def __eq__(self, other) -> bool:
        if not isinstance(other, Lattice):
            return NotImplemented
        return (
            self.canonical_cells() == other.canonical_cells()
            and self._ids == other._ids
            and self.pitch == other.pitch
            and self.boat_mass == other.boat_mass
            and self.boat_inertia == other.boat_inertia
        )

    def __hash__(self) -> int:
        return hash((self.canonical_cells(), self._ids, self.pitch))

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Lattice({label}{self.to_ascii()!r}, ids={list(self._ids)})"


# ---------------------------------------------------------------------- polyominoes
def fixed_polyominoes(n: int) -> Iterator[tuple[tuple[int, int], ...]]:
    """Every fixed polyomino of ``n`` cells, each exactly once (Redelmeier 1981).

    Parameters
    ----------
    n : int
        Number of cells, >= 1.

    Yields
    ------
    tuple of (int, int)
        The cells ``(col, row)``, translated so that min col = min row = 0,
        sorted.  Wrap with :meth:`Lattice.from_cells` for a configuration.

    Raises
    ------
    ValueError
        ``n`` not a positive integer.

    Notes
    -----
    Redelmeier's algorithm grows polyominoes from the origin cell inside the
    half-plane ``row > 0 or (row == 0 and col >= 0)``, so the origin is the
    lowest-leftmost cell of each and no polyomino is produced twice; no
    canonicalisation or hashing is needed.  Counts are OEIS A001168
    (:data:`POLYOMINO_COUNTS`).

    Examples
    --------
    >>> [sum(1 for _ in fixed_polyominoes(k)) for k in range(1, 6)]
    [1, 2, 6, 19, 63]
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n={n!r} must be a positive integer")
    n = int(n)

    def allowed(c):
        return c[1] > 0 or (c[1] == 0 and c[0] >= 0)

    poly: list[tuple[int, int]] = []
    seen = {(0, 0)}  # cells ever added to the untried set on the current path

    def recurse(untried: list[tuple[int, int]]):
        untried = list(untried)
        while untried:
            cell = untried.pop()
            poly.append(cell)
            if len(poly) == n:
                c0 = min(c for c, _ in poly)
                yield tuple(sorted((c - c0, r) for c, r in poly))
            else:
                new = []
                cx, cy = cell
                for nb in ((cx + 1, cy), (cx - 1, cy), (cx, cy + 1), (cx, cy - 1)):
                    if allowed(nb) and nb not in seen:
                        new.append(nb)
                for nb in new:
                    seen.add(nb)
                yield from recurse(untried + new)
                for nb in new:
                    seen.discard(nb)
            poly.pop()

    yield from recurse([(0, 0)])
