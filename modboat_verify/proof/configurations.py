"""The configuration sweep: every command the controller can give a lattice, checked pair by pair."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from ..kernel.checker import TRANSITIONS, PairChecker, region_min
from ..model.allocation import allocate_many
from ..model.controller import amplitudes_for_forces
from ..model.design import TailDesign
from ..model.lattice import Lattice
from .results import _PI

__all__ = ['sweep_configuration', 'refine_entry', 'SweepSettings', 'sweep_polyomino_chunk']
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


class _Batch:
    """Per-region results of one batch (status strings, lower bounds and least values found, m)."""

    __slots__ = ("status", "lower_bound", "least_found")

    def __init__(self, status, lower_bound, least_found):
        self.status, self.lower_bound, self.least_found = status, lower_bound, least_found


_STATUS_NAMES = np.array(["safe", "unsafe", "undecided"], dtype=object)
_STATUS_CODE = {"safe": 0, "unsafe": 1, "undecided": 2}
_HASH_MUL = np.uint64(0x9E3779B97F4A7C15)


def _row_hashes(rows: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each row's bits (rows of float64; equal rows, equal hashes; the converse is checked)."""
    u = np.ascontiguousarray(rows).view(np.uint64)
    h = np.full(len(u), np.uint64(0xCBF29CE484222325))
    with np.errstate(over="ignore"):
        for j in range(u.shape[1]):
            h = (h ^ u[:, j]) * _HASH_MUL
            h ^= h >> np.uint64(29)
    return h


def _unique_rows(key: np.ndarray):
    """``(unique rows, inverse, their hashes)``, exact: a hash collision falls back to sorting the rows."""
    h = _row_hashes(key)
    hu, first, inv = np.unique(h, return_index=True, return_inverse=True)
    inv = np.asarray(inv).reshape(-1)
    uniq = key[first]
    if not np.array_equal(uniq[inv], key):  # two different rows share a hash
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        return uniq, np.asarray(inv).reshape(-1), _row_hashes(uniq)
    return uniq, inv, hu


class _HashIndex:
    """64-bit hash -> slot, a batch at a time: an open-addressing table in numpy arrays (linear probing).

    Each hash is added at most once.  The table is kept at most half full, so
    a lookup or an insertion takes a probe or two per hash, with no Python
    per row.
    """

    def __init__(self, capacity: int = 1 << 12):
        self.keys = np.zeros(capacity, dtype=np.uint64)
        self.slots = np.full(capacity, -1, dtype=np.int64)  # -1: empty
        self.mask = np.uint64(capacity - 1)
        self.n = 0

    def _start(self, h: np.ndarray) -> np.ndarray:
        return (h & self.mask).astype(np.int64)

    def get(self, h: np.ndarray) -> np.ndarray:
        """The slot of each hash, -1 where it was never added."""
        out = np.full(len(h), -1, dtype=np.int64)
        todo = np.arange(len(h))
        pos = self._start(h)
        last = int(self.mask)
        while len(todo):
            s = self.slots[pos]
            found = (s >= 0) & (self.keys[pos] == h[todo])
            out[todo[found]] = s[found]
            more = (s >= 0) & ~found
            todo, pos = todo[more], (pos[more] + 1) & last
        return out

    def add(self, h: np.ndarray, slots: np.ndarray) -> None:
        """Add hashes not added before (distinct among themselves) with their slots."""
        if 2 * (self.n + len(h)) > len(self.keys):
            cap = len(self.keys)
            while 2 * (self.n + len(h)) > cap:
                cap *= 2
            used = self.slots >= 0
            old_h, old_s = self.keys[used], self.slots[used]
            self.keys = np.zeros(cap, dtype=np.uint64)
            self.slots = np.full(cap, -1, dtype=np.int64)
            self.mask = np.uint64(cap - 1)
            self.n = 0
            self._insert(old_h, old_s)
        self._insert(h, slots)

    def _insert(self, h: np.ndarray, slots: np.ndarray) -> None:
        todo = np.arange(len(h))
        pos = self._start(h)
        last = int(self.mask)
        while len(todo):
            free = self.slots[pos] < 0
            fp, fi = pos[free], todo[free]
            # several hashes may probe the same free cell: the first of each takes it, the others move on
            _, first = np.unique(fp, return_index=True)
            self.keys[fp[first]] = h[fi[first]]
            self.slots[fp[first]] = slots[fi[first]]
            placed = np.zeros(len(todo), dtype=bool)
            placed[np.nonzero(free)[0][first]] = True
            todo, pos = todo[~placed], (pos[~placed] + 1) & last
        self.n += len(h)


class _MotionMemo:
    """Pair motions already checked for one design, margin and settings: exact rows, found by their hash.

    A region's result depends on the region, the design and the margin only,
    so a result read back here is the result checking the region again would
    give, bit for bit.  A hash shared by two different rows is never taken for
    a match: the rows themselves are compared.
    """

    def __init__(self, max_rows: int = 4_000_000):
        self.max_rows = max_rows
        self.tables: dict[int, list] = {}  # row width -> [index, rows, status codes, lower bounds, least found, n]
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def results(self, uniq: np.ndarray, hashes: np.ndarray, check) -> tuple:
        """Status codes, lower bounds and least values found for distinct rows; ``check(rows)`` for the new ones."""
        if self.size > self.max_rows:
            self.tables.clear()  # keep memory bounded
            self.size = 0
        width = uniq.shape[1]
        t = self.tables.get(width)
        if t is None:
            t = self.tables[width] = [_HashIndex(), np.empty((1024, width)), np.empty(1024, np.int8),
                                      np.empty(1024), np.empty(1024), 0]
        slots = t[0].get(hashes)
        hit = slots >= 0
        if hit.any():
            same = np.all(t[1][slots[hit]] == uniq[hit], axis=1)
            if not same.all():
                slots[np.nonzero(hit)[0][~same]] = -2  # a colliding hash: check the row, do not store it
                hit = slots >= 0
        m = len(uniq)
        st = np.empty(m, np.int8)
        lb = np.empty(m)
        lf = np.empty(m)
        st[hit], lb[hit], lf[hit] = t[2][slots[hit]], t[3][slots[hit]], t[4][slots[hit]]
        miss = np.nonzero(~hit)[0]
        if len(miss):
            st[miss], lb[miss], lf[miss] = check(uniq[miss])
            new = miss[slots[miss] == -1]
            new = new[np.unique(hashes[new], return_index=True)[1]]  # one row per hash
            if len(new):
                n0 = t[5]
                n1 = n0 + len(new)
                if n1 > len(t[1]):
                    cap = max(n1, 2 * len(t[1]))
                    for q in (1, 2, 3, 4):
                        grown = np.empty((cap,) + t[q].shape[1:], dtype=t[q].dtype)
                        grown[:n0] = t[q][:n0]
                        t[q] = grown
                t[1][n0:n1], t[2][n0:n1], t[3][n0:n1], t[4][n0:n1] = uniq[new], st[new], lb[new], lf[new]
                t[0].add(hashes[new], np.arange(n0, n1, dtype=np.int64))
                t[5] = n1
                self.size += len(new)
        return st, lb, lf


def _batch(checker: PairChecker, kinds: np.ndarray, regions: np.ndarray, report_tol: float,
           memo: _MotionMemo | None = None):
    """Check regions, each distinct (kind, region) once, and each once per ``memo`` (pair motions already checked).

    A region's result depends on the region, the design and the margin only, so
    reusing a memoised result gives the same bits as checking it again.
    """
    if len(kinds) == 0:
        return None
    # + 0.0 turns -0.0 into 0.0: rows equal as numbers are equal as bits
    key = np.concatenate([kinds[:, None].astype(float), regions.reshape(len(kinds), -1)], axis=1) + 0.0
    uniq, inv, hashes = _unique_rows(key)

    def check(rows):
        res = checker.check(rows[:, 0].astype(np.int64), rows[:, 1:].reshape(len(rows), -1, 2),
                            tol=math.inf, report_tol=report_tol)
        codes = np.array([_STATUS_CODE[v] for v in res.status], dtype=np.int8)
        return codes, res.lower_bound, res.least_found

    st, lb, lf = check(uniq) if memo is None else memo.results(uniq, hashes, check)
    return _Batch(_STATUS_NAMES[st], lb, lf), inv


def sweep_configuration(lattice: Lattice, design: TailDesign, checker: PairChecker, *,
                        settings: SweepSettings | None = None, transition: str = "synchronized",
                        refine: bool = True, memo: _MotionMemo | None = None) -> dict:
    """Sample the controller's commands on one configuration and check every neighbour pair's motion.

    Parameters
    ----------
    lattice : Lattice
        At least two columns wide.
    design : TailDesign
    checker : PairChecker
        For this design and the certificate's margin.
    settings : SweepSettings, optional
    transition : {"synchronized", "equal-speed", "independent"}
        The declared motor model; jumps are also checked under the model it
        is contrasted with (``synchronized``, or ``independent`` when the
        declared one is ``synchronized``).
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
    if transition not in TRANSITIONS:
        raise ValueError(f"transition={transition!r} is unknown; use one of {list(TRANSITIONS)}")
    lattice.check_controllable()
    other = "synchronized" if transition != "synchronized" else "independent"
    kinds = _KINDS if not checker.diagonal["holds"] else ("vertical", "horizontal")
    kc, ia, ib, rows = _pair_index(lattice, kinds)
    wr = _wrenches(lattice, design, settings)
    m = len(wr)
    # row i: the controller's command for wrench i, the same bits as allocate() and amplitudes_for_forces() on it
    phi0, amp = amplitudes_for_forces(lattice, design, allocate_many(lattice, wr))
    sign = np.where(phi0 == 0.0, 1.0, -1.0)
    bnd = phi0 + amp * sign  # cycle-boundary angles (cos(wt) = 1)
    low = phi0 - amp * sign  # half-cycle angles (cos(wt) = -1)
    out = {"name": lattice.label, "ascii": lattice.to_ascii(), "n_boats": lattice.n,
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
    stop = phi0  # boundary angle of a stopped boat is its centreline
    # boundary angles of every command, then of every stop: row i of `both` is command i, row m + i its stop
    both = np.concatenate([bnd, stop])
    # per command i, in this order: reverse the wrench, safe stop, start from a stop, next sample, random others
    i = np.arange(m)
    cols_from = [i, i, m + neg, i, *([i] * settings.random_jumps)]
    cols_to = [neg, m + i, i, (i + 1) % m]
    jlabels = ["reverse the wrench", "safe stop", "start from a stop", "next sample"]
    if settings.random_jumps:
        # one draw per command, in command order (the seeded sequence the sweep has always used)
        rand = np.array([rng.integers(0, m, settings.random_jumps) for _ in range(m)], dtype=np.int64)
        cols_to += [rand[:, q] for q in range(settings.random_jumps)]
        jlabels += ["random"] * settings.random_jumps
    f_row = np.stack(cols_from, axis=1).reshape(-1)  # jump r = command r // per, kind r % per
    t_row = np.stack(cols_to, axis=1).reshape(-1)
    per = len(jlabels)
    pa, pb = both[f_row][:, ia], both[f_row][:, ib]
    qa, qb = both[t_row][:, ia], both[t_row][:, ib]
    seg = np.stack([np.stack([pa, pb], -1), np.stack([qa, qb], -1)], axis=2)  # (nj, npair, 2, 2)
    x0, x1 = np.minimum(pa, qa), np.maximum(pa, qa)
    y0, y1 = np.minimum(pb, qb), np.maximum(pb, qb)
    box = np.stack([np.stack([x0, y0], -1), np.stack([x1, y0], -1), np.stack([x1, y1], -1),
                    np.stack([x0, y1], -1)], axis=2)  # (nj, npair, 4, 2)
    jump_regions = {"synchronized": seg, "independent": box}
    if "equal-speed" in (transition, other):
        # two triangles per jump (transition_path), stacked as rows 2 r and 2 r + 1 of jump r
        jump_regions["equal-speed"] = _equal_speed_triangles(pa, pb, qa, qb)
    if "phase-locked" in (transition, other):
        jump_regions["phase-locked"] = _phase_locked_bands(design, pa, pb, qa, qb)

    def describe_cmd(src, idx):
        if src == "stop":
            return {"wrench": None, "stop_after_wrench": [float(v) for v in wr[idx]],
                    "boats": [{"id": b, "phi0": float(phi0[idx, k]), "amplitude": 0.0} for k, b in enumerate(lattice.ids)]}
        return {"wrench": [float(v) for v in wr[idx]],
                "boats": [{"id": b, "phi0": float(phi0[idx, k]), "amplitude": float(amp[idx, k])}
                          for k, b in enumerate(lattice.ids)]}

    for motion, model in (("cycle", None), ("jump", transition), ("jump_other", other)):
        regions = cyc if model is None else jump_regions[model]
        nrep = regions.shape[0]
        per_jump = 2 if model in ("equal-speed", "phase-locked") else 1
        kk = np.broadcast_to(kc, (nrep, npair)).reshape(-1)
        reg = regions.reshape(nrep * npair, regions.shape[2], 2)
        br, inv = _batch(checker, kk, reg, settings.report_tol, memo)
        lb = br.lower_bound[inv]
        st = br.status[inv]
        out["unsafe"][motion] = int(np.sum(st != "safe"))
        for code in np.unique(kc):
            sel = np.nonzero(kk == code)[0]
            j = sel[np.argmin(lb[sel])]
            rep, p = divmod(int(j), npair)
            rep //= per_jump
            kind, a_id, b_id = rows[p][0], lattice.ids[rows[p][1]], lattice.ids[rows[p][2]]
            ce = {"configuration": out["name"], "ascii": out["ascii"], "pair": [kind, a_id, b_id],
                  "region_rad": reg[j].tolist()}
            if motion == "cycle":
                ce["command"] = describe_cmd("cmd", rep)
            else:
                fr, tr = int(f_row[rep]), int(t_row[rep])
                (fa, fi), (ta, ti) = ("stop" if fr >= m else "cmd", fr % m), ("stop" if tr >= m else "cmd", tr % m)
                ce["jump"] = jlabels[rep % per]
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


def _equal_speed_triangles(pa, pb, qa, qb) -> np.ndarray:
    """:func:`~modboat_verify.kernel.checker.transition_path` ('equal-speed') for arrays of jumps.

    Returns (2 nj, npair, 3, 2): rows ``2 r`` and ``2 r + 1`` are jump ``r``'s
    two corner-widened triangles (the same corner and widening as the scalar
    function; vertex order does not matter to the region kernel's triangles).
    """
    da, db = qa - pa, qb - pb
    a_first = np.abs(da) <= np.abs(db)
    ca = np.where(a_first, qa, pa + np.copysign(np.abs(db), da))
    cb = np.where(a_first, pb + np.copysign(np.abs(da), db), qb)
    e = 4.0 * np.maximum(np.abs(np.where(a_first, cb, ca)), 8.0) * 2.0**-52
    lo = np.stack([np.where(a_first, ca, ca - e), np.where(a_first, cb - e, cb)], -1)
    hi = np.stack([np.where(a_first, ca, ca + e), np.where(a_first, cb + e, cb)], -1)
    p = np.stack([pa, pb], -1)
    q = np.stack([qa, qb], -1)
    nj, npair = pa.shape
    out = np.empty((nj, 2, npair, 3, 2))
    out[:, 0] = np.stack([p, lo, hi], axis=2)
    out[:, 1] = np.stack([lo, hi, q], axis=2)
    return out.reshape(2 * nj, npair, 3, 2)


def _phase_locked_bands(design: TailDesign, pa, pb, qa, qb) -> np.ndarray:
    """:func:`~modboat_verify.kernel.checker.transition_path` ('phase-locked') for arrays of jumps.

    Returns (2 nj, npair, 8, 2) like :func:`_equal_speed_triangles` (each
    band padded to 8 vertices by repeating its last one; the hull is the same).
    Jumps that repeat are built once.
    """
    from ..kernel.bands import skew_widths
    from ..kernel.checker import transition_path

    band = skew_widths(design, design.start_skew_s or 0.0, design.clock_offset_s or 0.0)
    nj, npair = pa.shape
    out = np.empty((nj, 2, npair, 8, 2))
    seen: dict = {}
    for r in range(nj):
        for k in range(npair):
            key = (pa[r, k], pb[r, k], qa[r, k], qb[r, k])
            got = seen.get(key)
            if got is None:
                got = []
                for poly in transition_path((key[0], key[1]), (key[2], key[3]), "phase-locked", band=band):
                    pad = np.empty((8, 2))
                    pad[: len(poly)] = poly
                    pad[len(poly):] = poly[-1]
                    got.append(pad)
                seen[key] = got
            out[r, 0, k], out[r, 1, k] = got
    return out.reshape(2 * nj, npair, 8, 2)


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


_MEMOS: dict = {}  # per process: pair motions already checked, per (design, margin, settings, transition)


def sweep_polyomino_chunk(task: dict) -> dict:
    """Sweep a chunk of polyominoes (lower bounds only) and reduce it to what the certificate keeps.

    Parameters
    ----------
    task : dict
        ``design`` (sections), ``name``, ``margin_m``, ``settings`` (a
        :class:`SweepSettings` as a dict), ``transition``, ``cells`` (a list of
        polyominoes, each a list of ``[col, row]``).

    Returns
    -------
    dict
        ``swept`` and ``one_column`` counts, and ``sweeps``: one summary with
        the chunk's command and unsafe counts, plus, per pair kind and motion,
        the configuration with the least lower bound (and the least among
        those with an unsafe region), each shaped like a
        :func:`sweep_configuration` result.  Pair motions are memoised across
        the chunks a process runs; the memo never changes a result.
    """
    design = TailDesign.from_dict(task["design"], name=task.get("name", "custom"))
    margin = float(task["margin_m"])
    st = dict(task["settings"])
    st["magnitudes"] = tuple(st["magnitudes"])
    settings = SweepSettings(**st)
    key = (design.content_hash(), margin, repr(sorted(st.items())), task["transition"])
    if key not in _MEMOS:
        _MEMOS.clear()  # one design at a time: keep memory bounded
        _MEMOS[key] = (_MotionMemo(), PairChecker(design, margin=margin))
    memo, checker = _MEMOS[key]
    total = {"name": "", "ascii": "", "n_boats": 0, "commands": 0, "pairs": 0,
             "unsafe": {"cycle": 0, "jump": 0, "jump_other": 0}, "kinds": {}}
    best: dict = {}
    swept = one_column = 0
    for cells in task["cells"]:
        lat = Lattice.from_cells([tuple(c) for c in cells], design=design)
        if not lat.controllable:
            one_column += 1
            continue
        s = sweep_configuration(lat, design, checker, settings=settings, transition=task["transition"],
                                refine=False, memo=memo)
        swept += 1
        total["commands"] += s["commands"]
        for m in total["unsafe"]:
            total["unsafe"][m] += s["unsafe"][m]
        for kind, motions in s["kinds"].items():
            for motion, e in motions.items():
                for which, ok in (("least", True), ("least_unsafe", e["unsafe"] > 0)):
                    k = (kind, motion, which)
                    if ok and (k not in best or e["lower_bound_m"] < best[k][0]["lower_bound_m"]):
                        best[k] = (e, s)
    sweeps = [total]
    for (kind, motion, _which), (e, s) in best.items():
        sweeps.append({"name": s["name"], "ascii": s["ascii"], "n_boats": s["n_boats"], "commands": 0, "pairs": 0,
                       "unsafe": {"cycle": 0, "jump": 0, "jump_other": 0}, "kinds": {kind: {motion: e}}})
    return {"swept": swept, "one_column": one_column, "sweeps": sweeps}
