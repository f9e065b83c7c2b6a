"""Measurement files: motion-capture logs and thrust-stand tables (CSV), read strictly, written plainly.

Both formats are comma-separated text with one header line naming the
columns; columns are found by name (any order), columns this module does not
know are ignored, blank lines and lines starting with ``#`` are skipped (a
``#`` line is a comment: where the data came from).  Every error names the
file, the line (1-based, as an editor counts) and the column.

Motion-capture log (``t_s,x_m,y_m,yaw_rad``)
    One rigid raft in the world frame: time (s, strictly increasing),
    position of the raft's reference point (m) and yaw (rad, +y of the raft
    along +y of the world at yaw 0, counter-clockwise positive; wrapped or
    unwrapped, both are read).  At least 10 rows, at most 1 MHz, at most
    1e6 s long.  An optional column ``amplitude_rad`` holds the commanded
    amplitude of a steady-swimming test (one value for the whole log).

Thrust-stand table (``case,amplitude_rad,thrust_n``)
    ``case`` is ``baseline`` (one boat alone, not docked to the others) or
    ``k`` = 1, 2, ... (the front ``k`` boats of a docked column actuated, all
    at the same amplitude); ``amplitude_rad`` the waveform amplitude (rad);
    ``thrust_n`` the mean thrust the stand read (N).  Needs the baseline and
    the cases ``1..K`` without gaps, each with at least 2 rows.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from pathlib import Path

import numpy as np

from ..errors import DataError, show_value

__all__ = ["MOCAP_COLUMNS", "THRUST_COLUMNS", "AMPLITUDE_COLUMN", "MocapLog", "ThrustTable", "read_mocap_csv", "write_mocap_csv",
           "read_thrust_csv", "write_thrust_csv"]

MOCAP_COLUMNS = ("t_s", "x_m", "y_m", "yaw_rad")
THRUST_COLUMNS = ("case", "amplitude_rad", "thrust_n")
#: optional column of a motion-capture log: the commanded amplitude of a steady-swimming test (rad)
AMPLITUDE_COLUMN = "amplitude_rad"
_MIN_MOCAP_ROWS = 10
_MAX_CELL = 100  # characters: a 5000-digit number is not a measurement
_MIN_DT_S = 1e-6  # s: the fastest tracker we accept (1 MHz)
_MAX_SPAN_S = 1e6  # s


@dataclasses.dataclass(frozen=True)
class MocapLog:
    """A motion-capture log: times (s), world positions (m), yaw (rad, unwrapped on reading)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    source: str = ""
    #: the commanded amplitude (rad) of a steady-swimming test (column ``amplitude_rad``), None for an impulse test
    amplitude: float | None = None

    def __post_init__(self):
        if self.amplitude is not None:
            a = self.amplitude
            if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(float(a)) or float(a) < 0:
                raise DataError(f"{self.source or 'log'}: amplitude_rad={show_value(a)} must be a finite amplitude "
                                f">= 0 (rad)")
            object.__setattr__(self, "amplitude", float(a))
        arrs = [np.asarray(getattr(self, f), dtype=float) for f in ("t", "x", "y", "yaw")]
        n = arrs[0].shape
        for f, a in zip(("t", "x", "y", "yaw"), arrs):
            if a.ndim != 1 or a.shape != n:
                raise DataError(f"{self.source or 'log'}: column {f} has shape {a.shape}; expected {n}")
            if not np.all(np.isfinite(a)):
                raise DataError(f"{self.source or 'log'}: column {f} holds a non-finite value")
            object.__setattr__(self, f, a)
        if n[0] < _MIN_MOCAP_ROWS:
            raise DataError(f"{self.source or 'log'}: {n[0]} samples; at least {_MIN_MOCAP_ROWS} are needed")
        bad = np.nonzero(np.diff(arrs[0]) <= 0)[0]
        if bad.size:
            i = int(bad[0])
            raise DataError(f"{self.source or 'log'}: t_s must increase strictly; sample {i + 2} "
                            f"(t_s={show_value(arrs[0][i + 1])}) follows t_s={show_value(arrs[0][i])}")
        d = np.diff(arrs[0])
        if d.min() < _MIN_DT_S:
            i = int(np.argmin(d))
            raise DataError(f"{self.source or 'log'}: samples {i + 1} and {i + 2} are {show_value(float(d[i]))} s apart; a tracker "
                            f"samples at most every {_MIN_DT_S} s")
        if arrs[0][-1] - arrs[0][0] > _MAX_SPAN_S:
            raise DataError(f"{self.source or 'log'}: the log spans {show_value(float(arrs[0][-1] - arrs[0][0]))} s; at most "
                            f"{_MAX_SPAN_S:g} s (one test, not a season)")
        object.__setattr__(self, "yaw", np.unwrap(arrs[3]))

    def __len__(self) -> int:
        return int(self.t.size)


@dataclasses.dataclass(frozen=True)
class ThrustTable:
    """Thrust-stand rows: ``case`` (0 = baseline, k = front k boats actuated), amplitude (rad), thrust (N)."""

    case: np.ndarray
    amplitude: np.ndarray
    thrust: np.ndarray
    source: str = ""

    @property
    def cases(self) -> tuple[int, ...]:
        """The docked cases ``1..K`` present."""
        return tuple(int(k) for k in np.unique(self.case) if k > 0)


def _rows(path, columns):
    """(line number, cells) of the data rows, and the header's column index; strict about structure."""
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: no such file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    header = None
    out = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        try:
            cells = next(csv.reader([line]))
        except csv.Error as exc:
            raise DataError(f"{p}:{lineno}: not CSV ({exc})") from None
        cells = [c.strip() for c in cells]
        if header is None:
            header = {}
            for j, name in enumerate(cells):
                if name in header:
                    raise DataError(f"{p}:{lineno}: column {show_value(name)} appears twice in the header")
                header[name] = j
            _need(p, header, columns)
            continue
        if len(cells) != len(header):
            raise DataError(f"{p}:{lineno}: {len(cells)} fields; the header has {len(header)}")
        out.append((lineno, cells))
    if header is None:
        raise DataError(f"{p}: empty file (no header line)")
    return p, header, out


def _need(p, header, columns):
    missing = [c for c in columns if c not in header]
    if missing:
        got = ",".join(header) or "(none)"
        raise DataError(f"{p}: header lacks column(s) {', '.join(missing)}; expected {','.join(columns)} "
                        f"(extra columns are allowed), got {got}")


def _float(p, lineno, col, cell) -> float:
    if len(cell) > _MAX_CELL:
        raise DataError(f"{p}:{lineno}: column {col}: a {len(cell)}-character value is not a number")
    try:
        v = float(cell)
    except ValueError:
        raise DataError(f"{p}:{lineno}: column {col}: {show_value(cell)} is not a number") from None
    if not math.isfinite(v):
        raise DataError(f"{p}:{lineno}: column {col}: {show_value(cell)} must be finite")
    return v


def read_mocap_csv(path: str | os.PathLike[str]) -> MocapLog:
    """Read a motion-capture log (``t_s,x_m,y_m,yaw_rad``, extra columns ignored).

    Raises
    ------
    DataError
        Missing file or columns, a cell that is not a finite number, times
        that do not increase strictly, fewer than 10 rows; the message names
        the file, the line and the column.

    Examples
    --------
    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "log.csv")
    >>> _ = write_mocap_csv(f, np.arange(12) / 120, np.zeros(12), np.arange(12) * 1e-3, np.zeros(12))
    >>> len(read_mocap_csv(f))
    12
    """
    p, header, rows = _rows(path, MOCAP_COLUMNS)
    data = {c: np.empty(len(rows)) for c in MOCAP_COLUMNS}
    prev_t = None
    for i, (lineno, cells) in enumerate(rows):
        for c in MOCAP_COLUMNS:
            data[c][i] = _float(p, lineno, c, cells[header[c]])
        t = data["t_s"][i]
        if prev_t is not None and not t > prev_t:
            raise DataError(f"{p}:{lineno}: column t_s: {show_value(t)} s does not follow {show_value(prev_t)} s (times must increase)")
        prev_t = t
    if len(rows) < _MIN_MOCAP_ROWS:
        raise DataError(f"{p}: {len(rows)} data rows; at least {_MIN_MOCAP_ROWS} are needed")
    amplitude = None
    if AMPLITUDE_COLUMN in header:
        for lineno, cells in rows:
            a = _float(p, lineno, AMPLITUDE_COLUMN, cells[header[AMPLITUDE_COLUMN]])
            if a < 0:
                raise DataError(f"{p}:{lineno}: column {AMPLITUDE_COLUMN}: {show_value(a)} rad must be >= 0")
            if amplitude is None:
                amplitude = a
            elif a != amplitude:
                raise DataError(f"{p}:{lineno}: column {AMPLITUDE_COLUMN}: {show_value(a)} rad differs from the "
                                f"first row's {show_value(amplitude)} rad; a steady-swimming log holds one amplitude")
    return MocapLog(data["t_s"], data["x_m"], data["y_m"], data["yaw_rad"], source=str(p), amplitude=amplitude)


def write_mocap_csv(path, t, x, y, yaw, *, comment: str = "", amplitude: float | None = None) -> Path:
    """Write a motion-capture log (``t_s,x_m,y_m,yaw_rad``); ``comment`` lines go first, prefixed ``#``.

    ``amplitude`` (rad): also write the column ``amplitude_rad`` (a steady-swimming test).
    """
    p = Path(path)
    cols = [np.asarray(a, dtype=float) for a in (t, x, y, yaw)]
    names = MOCAP_COLUMNS
    if amplitude is not None:
        cols.append(np.full(cols[0].shape, float(amplitude)))
        names = MOCAP_COLUMNS + (AMPLITUDE_COLUMN,)
    with p.open("w", encoding="utf-8", newline="") as fh:
        for line in comment.splitlines():
            fh.write(f"# {line}\n")
        fh.write(",".join(names) + "\n")
        for row in zip(*cols):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return p


def read_thrust_csv(path: str | os.PathLike[str]) -> ThrustTable:
    """Read a thrust-stand table (``case,amplitude_rad,thrust_n``, extra columns ignored).

    Raises
    ------
    DataError
        Missing columns, a bad case or number (file, line and column named),
        no baseline, cases not ``1..K`` without gaps, fewer than 2 rows in a
        case.
    """
    p, header, rows = _rows(path, THRUST_COLUMNS)
    case, amp, thr = [], [], []
    for lineno, cells in rows:
        c = cells[header["case"]].lower()
        if c == "baseline":
            k = 0
        else:
            try:
                k = int(c)
            except ValueError:
                raise DataError(f"{p}:{lineno}: column case: {show_value(cells[header['case']])} must be 'baseline' or a "
                                f"number of actuated boats 1, 2, ...") from None
            if not 1 <= k <= 100:
                raise DataError(f"{p}:{lineno}: column case: {k} boats; expected 1..100")
        case.append(k)
        amp.append(_float(p, lineno, "amplitude_rad", cells[header["amplitude_rad"]]))
        thr.append(_float(p, lineno, "thrust_n", cells[header["thrust_n"]]))
    case = np.array(case, dtype=int)
    counts = {int(k): int((case == k).sum()) for k in np.unique(case)}
    if 0 not in counts:
        raise DataError(f"{p}: no 'baseline' rows (one boat alone); the fit needs its slope and intercept")
    ks = sorted(k for k in counts if k > 0)
    if not ks:
        raise DataError(f"{p}: no docked cases (case 1, 2, ...)")
    if ks != list(range(1, ks[-1] + 1)):
        raise DataError(f"{p}: cases {ks} must run 1..K without gaps")
    for k, n in counts.items():
        if n < 2:
            raise DataError(f"{p}: case {'baseline' if k == 0 else k} has {n} row; at least 2 are needed")
    return ThrustTable(case, np.array(amp), np.array(thr), source=str(p))


def write_thrust_csv(path, case, amplitude, thrust, *, comment: str = "") -> Path:
    """Write a thrust-stand table; ``case`` 0 is written ``baseline``."""
    p = Path(path)
    with p.open("w", encoding="utf-8", newline="") as fh:
        for line in comment.splitlines():
            fh.write(f"# {line}\n")
        fh.write(",".join(THRUST_COLUMNS) + "\n")
        for k, a, f in zip(case, amplitude, thrust):
            fh.write(f"{'baseline' if int(k) == 0 else int(k)},{float(a)!r},{float(f)!r}\n")
    return p
