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
    """Per-region results of one batch, row by row (status codes of :data:`_STATUS_CODE`, lower bounds and least
    values found, m)."""

    __slots__ = ("status", "lower_bound", "least_found")

    def __init__(self, status, lower_bound, least_found):
        self.status, self.lower_bound, self.least_found = status, lower_bound, least_found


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
    a lookup or an insertion takes a probe or two per hash; the probes run
    compiled (:mod:`._hash_kernel`), one loop per batch.
    """

    def __init__(self, capacity: int = 1 << 12):
        self.keys = np.zeros(capacity, dtype=np.uint64)
        self.slots = np.full(capacity, -1, dtype=np.int64)  # -1: empty
        self.mask = np.uint64(capacity - 1)
        self.n = 0

    def get(self, h: np.ndarray) -> np.ndarray:
        """The slot of each hash, -1 where it was never added."""
        from ._hash_kernel import hash_get

        out = np.empty(len(h), dtype=np.int64)
        hash_get(self.keys, self.slots, self.mask, np.ascontiguousarray(h, dtype=np.uint64), out)
        return out

    def get_rows(self, h: np.ndarray, stored: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """As :meth:`get`, -2 where the row stored at the slot (``stored[slot]``) is not ``rows[i]``."""
        from ._hash_kernel import hash_get_rows

        out = np.empty(len(h), dtype=np.int64)
        hash_get_rows(self.keys, self.slots, self.mask, np.ascontiguousarray(h, dtype=np.uint64),
                      stored, np.ascontiguousarray(rows, dtype=float), out)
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
        from ._hash_kernel import hash_insert

        hash_insert(self.keys, self.slots, self.mask, np.ascontiguousarray(h, dtype=np.uint64),
                    np.ascontiguousarray(slots, dtype=np.int64))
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
        # (tag, row width) -> [index, rows, status codes, lower bounds, least found, n]
        self.tables: dict[tuple, list] = {}
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def results(self, rows: np.ndarray, hashes: np.ndarray, check, tag=None) -> tuple:
        """Status codes, lower bounds and least values found per row; ``check(rows)`` for distinct new ones.

        ``hashes`` are :func:`_row_hashes` of ``rows``.  ``tag`` names what the
        rows are (regions, or the parameters a region is built from); rows of
        different tags are never matched.
        """
        if self.size > self.max_rows:
            self.tables.clear()  # keep memory bounded
            self.size = 0
        width = rows.shape[1]
        t = self.tables.get((tag, width))
        if t is None:
            t = self.tables[(tag, width)] = [_HashIndex(), np.empty((1024, width)), np.empty(1024, np.int8),
                                             np.empty(1024), np.empty(1024), 0]
        # the slot of each row's hash, -2 where the stored row differs (a colliding hash: check the row, do not
        # store it), -1 where the hash is new
        slots = t[0].get_rows(hashes, t[1], rows)
        hit = slots >= 0
        m = len(rows)
        st = np.empty(m, np.int8)
        lb = np.empty(m)
        lf = np.empty(m)
        st[hit], lb[hit], lf[hit] = t[2][slots[hit]], t[3][slots[hit]], t[4][slots[hit]]
        miss = np.nonzero(~hit)[0]
        if len(miss):
            uniq, inv, uh = _unique_rows(rows[miss])
            ust, ulb, ulf = check(uniq)
            st[miss], lb[miss], lf[miss] = ust[inv], ulb[inv], ulf[inv]
            # store each distinct new row once (not those whose hash collides with a stored row)
            first = np.full(len(uniq), -1, dtype=np.int64)
            first[inv[::-1]] = miss[::-1]
            new = np.nonzero(slots[first] == -1)[0]
            new = new[np.unique(uh[new], return_index=True)[1]]  # one row per hash
            if len(new):
                n0 = t[5]
                n1 = n0 + len(new)
                if n1 > len(t[1]):
                    cap = max(n1, 2 * len(t[1]))
                    for q in (1, 2, 3, 4):
                        grown = np.empty((cap,) + t[q].shape[1:], dtype=t[q].dtype)
                        grown[:n0] = t[q][:n0]
                        t[q] = grown
                t[1][n0:n1], t[2][n0:n1], t[3][n0:n1], t[4][n0:n1] = uniq[new], ust[new], ulb[new], ulf[new]
                t[0].add(uh[new], np.arange(n0, n1, dtype=np.int64))
                t[5] = n1
                self.size += len(new)
        return st, lb, lf


def _batch(checker: PairChecker, kinds: np.ndarray, regions: np.ndarray, report_tol: float,
           memo: _MotionMemo | None = None, build=None, tag=None):
    """Check regions, each distinct (kind, region) once, and each once per ``memo`` (pair motions already checked).

    A region's result depends on the region, the design and the margin only, so
    reusing a memoised result gives the same bits as checking it again.  With
    ``build``, ``regions`` holds rows of parameters (n, w) instead, and
    ``build(rows)`` makes the regions (m, k, 2) of the distinct ones not yet
    memoised under ``tag`` (a deterministic function of its rows: equal rows,
    equal regions, so the same results).
    """
    if len(kinds) == 0:
        return None
    # + 0.0 turns -0.0 into 0.0: rows equal as numbers are equal as bits
    key = np.concatenate([kinds[:, None].astype(float), regions.reshape(len(kinds), -1)], axis=1) + 0.0

    def check(rows):
        reg = rows[:, 1:].reshape(len(rows), -1, 2) if build is None else build(rows[:, 1:])
        res = checker.check(rows[:, 0].astype(np.int64), reg, tol=math.inf, report_tol=report_tol)
        codes = np.full(len(rows), -1, dtype=np.int8)
        for name, code in _STATUS_CODE.items():
            codes[res.status == name] = code
        if np.any(codes < 0):
            raise ValueError(f"the region search returned a status outside {list(_STATUS_CODE)}")
        return codes, res.lower_bound, res.least_found

    if memo is None:
        uniq, inv, _ = _unique_rows(key)
        st, lb, lf = check(uniq)
        return _Batch(st[inv], lb[inv], lf[inv])
    return _Batch(*memo.results(key, _row_hashes(key), check, tag=tag))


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
    out, ctx, requests = _plan_sweep(lattice, design, checker, settings, transition)
    results = []
    for kk, reg, build, tag in requests:
        br = _batch(checker, kk, reg, settings.report_tol, memo, build=build, tag=tag)
        results.append((br.status, br.lower_bound))
    return _finish_sweep(out, ctx, results, refine, design, checker)


def _plan_sweep(lattice: Lattice, design: TailDesign, checker: PairChecker, settings: SweepSettings,
                transition: str):
    """The first half of :func:`sweep_configuration`: the regions to check.

    Returns ``(out, ctx, requests)``: the result without its pair kinds, what
    :func:`_finish_sweep` needs to name each region, and per motion (cycle,
    jump, jump_other) a request ``(kinds, rows, build, tag)`` for
    :func:`_batch` (``rows`` (n, w): the regions' vertices flattened, or with
    ``build`` the parameters they are built from).  ``requests`` is empty
    when the configuration has no pair to check.
    """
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
        return out, None, []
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
    jump_regions = {}
    if "synchronized" in (transition, other):
        seg = np.empty(pa.shape + (2, 2))  # (nj, npair, 2, 2)
        seg[:, :, 0, 0], seg[:, :, 0, 1], seg[:, :, 1, 0], seg[:, :, 1, 1] = pa, pb, qa, qb
        jump_regions["synchronized"] = seg
    if "independent" in (transition, other):
        x0, x1 = np.minimum(pa, qa), np.maximum(pa, qa)
        y0, y1 = np.minimum(pb, qb), np.maximum(pb, qb)
        jump_regions["independent"] = np.stack([np.stack([x0, y0], -1), np.stack([x1, y0], -1),
                                                np.stack([x1, y1], -1), np.stack([x0, y1], -1)],
                                               axis=2)  # (nj, npair, 4, 2)
    if "equal-speed" in (transition, other):
        # two triangles per jump (transition_path), stacked as rows 2 r and 2 r + 1 of jump r
        jump_regions["equal-speed"] = _equal_speed_triangles(pa, pb, qa, qb)
    if "phase-locked" in (transition, other):
        # the bands are built only for jumps not memoised yet: rows (pa, pb, qa, qb, t), t the band of the two
        jump_regions["phase-locked"] = _PhaseLockedRows(design, pa, pb, qa, qb)

    ctx = {"lattice": lattice, "transition": transition, "other": other, "kc": kc, "rows": rows,
           "npair": npair, "wr": wr, "phi0": phi0, "amp": amp, "f_row": f_row, "t_row": t_row,
           "jlabels": jlabels, "per": per, "m": m, "motions": []}
    requests = []
    for motion, model in (("cycle", None), ("jump", transition), ("jump_other", other)):
        regions = cyc if model is None else jump_regions[model]
        nrep = regions.shape[0]
        per_jump = 2 if model in ("equal-speed", "phase-locked") else 1
        kk = np.broadcast_to(kc, (nrep, npair)).reshape(-1)
        if isinstance(regions, _PhaseLockedRows):
            reg, build, tag = regions.rows, regions.build, regions.tag
        else:
            reg, build, tag = regions.reshape(nrep * npair, -1), None, None
        ctx["motions"].append((motion, kk, reg, build, per_jump))
        requests.append((kk, reg, build, tag))
    return out, ctx, requests


def _finish_sweep(out: dict, ctx, results, refine: bool, design: TailDesign, checker: PairChecker,
                  keep=None) -> dict:
    """The second half of :func:`sweep_configuration`: per motion, ``results`` (status codes, lower bounds) per region.

    ``keep(kind, motion, lower_bound, unsafe)``, when given, says whether an
    entry will be kept: the counterexample of one that will not is left out
    (None), as it is the one costly part of an entry.
    """
    if ctx is None:
        return out
    lattice, transition, other = ctx["lattice"], ctx["transition"], ctx["other"]
    kc, rows, npair, wr, phi0, amp = ctx["kc"], ctx["rows"], ctx["npair"], ctx["wr"], ctx["phi0"], ctx["amp"]
    f_row, t_row, jlabels, per, m = ctx["f_row"], ctx["t_row"], ctx["jlabels"], ctx["per"], ctx["m"]

    def describe_cmd(src, idx):
        if src == "stop":
            return {"wrench": None, "stop_after_wrench": [float(v) for v in wr[idx]],
                    "boats": [{"id": b, "phi0": float(phi0[idx, k]), "amplitude": 0.0} for k, b in enumerate(lattice.ids)]}
        return {"wrench": [float(v) for v in wr[idx]],
                "boats": [{"id": b, "phi0": float(phi0[idx, k]), "amplitude": float(amp[idx, k])}
                          for k, b in enumerate(lattice.ids)]}

    for (motion, kk, reg, build, per_jump), (st, lb) in zip(ctx["motions"], results):
        out["unsafe"][motion] = int(np.count_nonzero(st))  # code 0 is safe
        for code in np.unique(kc):
            sel = np.nonzero(kk == code)[0]
            j = sel[np.argmin(lb[sel])]
            rep, p = divmod(int(j), npair)
            rep //= per_jump
            kind, a_id, b_id = rows[p][0], lattice.ids[rows[p][1]], lattice.ids[rows[p][2]]
            n_unsafe = int(np.count_nonzero(st[sel]))
            if keep is not None and not keep(kind, motion, float(lb[j]), n_unsafe):
                out["kinds"].setdefault(kind, {})[motion] = {"lower_bound_m": float(lb[j]), "least_found_m": None,
                                                             "unsafe": n_unsafe, "counterexample": None}
                continue
            region = build(reg[j:j + 1])[0] if build is not None else reg[j].reshape(-1, 2)
            ce = {"configuration": out["name"], "ascii": out["ascii"], "pair": [kind, a_id, b_id],
                  "region_rad": region.tolist()}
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
                "unsafe": n_unsafe,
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
    Jumps that repeat are built once, by the compiled twin of
    ``transition_path`` (:mod:`modboat_verify.kernel._bands_kernel`: the same
    floating-point steps, so the same vertices).
    """
    from ..kernel._bands_kernel import BAND_VERTICES
    from ..kernel.bands import skew_widths

    band = skew_widths(design, design.start_skew_s or 0.0, design.clock_offset_s or 0.0)
    nj, npair = pa.shape
    # + 0.0: -0.0 and 0.0 are one jump (transition_path gives them the same bands, as numbers)
    key = np.stack([pa, pb, qa, qb], axis=-1).reshape(-1, 4) + 0.0
    uniq, inv, _ = _unique_rows(key)
    out = _build_bands(band, uniq)[inv].reshape(nj, npair, 2, BAND_VERTICES, 2).transpose(0, 2, 1, 3, 4)
    return np.ascontiguousarray(out).reshape(2 * nj, npair, BAND_VERTICES, 2)


class _PhaseLockedRows:
    """The phase-locked jump regions of a sweep as rows ``(pa, pb, qa, qb, t)``, built on demand.

    Row ``(2 r + t) npair + k`` is band ``t`` (0: from the start to the
    corner, 1: from the corner to the end) of jump ``r`` of pair ``k``, the
    row order of :func:`_phase_locked_bands`; :meth:`build` makes the bands of
    given rows with the same bits.
    """

    def __init__(self, design: TailDesign, pa, pb, qa, qb):
        from ..kernel.bands import skew_widths

        self.band = tuple(float(v) for v in skew_widths(design, design.start_skew_s or 0.0,
                                                         design.clock_offset_s or 0.0))
        self.tag = ("phase-locked",) + self.band
        nj, npair = pa.shape
        rows = np.empty((nj, 2, npair, 5))
        for c, v in enumerate((pa, pb, qa, qb)):
            rows[:, :, :, c] = v[:, None, :]
        rows[:, 0, :, 4] = 0.0
        rows[:, 1, :, 4] = 1.0
        self.shape = (2 * nj, npair)
        self.rows = rows.reshape(-1, 5)

    def build(self, rows: np.ndarray) -> np.ndarray:
        """The bands (m, 8, 2) of rows ``(pa, pb, qa, qb, t)`` (m, 5)."""
        bands = _build_bands(self.band, rows[:, :4])
        return bands[np.arange(len(rows)), rows[:, 4].astype(np.int64)]


def _build_bands(band, jumps: np.ndarray) -> np.ndarray:
    """Both bands (m, 2, 8, 2) of jumps ``(pa, pb, qa, qb)`` (m, 4), as ``transition_path`` builds them."""
    from ..kernel._bands_kernel import BAND_VERTICES, phase_locked_bands_many
    from ..kernel.checker import transition_path

    built = np.empty((len(jumps), 2, BAND_VERTICES, 2))
    cols = [np.ascontiguousarray(jumps[:, c], dtype=float) for c in range(4)]
    bad = phase_locked_bands_many(*cols, float(band[0]), float(band[1]), built)
    if bad >= 0:  # an empty band or one with too many vertices: transition_path says what is wrong
        polys = transition_path(tuple(jumps[bad, :2]), tuple(jumps[bad, 2:]), "phase-locked", band=band)
        raise ValueError(f"the phase-locked band of the jump {jumps[bad].tolist()} has "
                         f"{[len(p) for p in polys]} vertices (1 to {BAND_VERTICES} allowed)")
    return built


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
    # the last j with wr[j] == -wr[i] (as numbers: -0.0 == 0.0), as a dict of the rows would find it
    eq = np.all(wr[:, None, :] == -wr[None, :, :], axis=2)
    n = len(wr)
    last = n - 1 - np.argmax(eq[:, ::-1], axis=1)
    return np.where(eq.any(axis=1), last, np.arange(n))


_MEMOS: dict = {}  # per process: pair motions already checked, per (design, margin, settings, transition)


#: polyominoes whose regions are checked in one batch (a few tens of MB of rows at 12 boats)
_GROUP = 50


def _sweep_group(cells_list, design, checker, settings, transition, memo, keep=None):
    """:func:`sweep_configuration` (no refinement) of each polyomino, None for one column, checked in batches.

    The regions of up to :data:`_GROUP` polyominoes go to :func:`_batch`
    together, one call per kind of row; a region's result does not depend on
    the batch it is checked in, so the results are those of one
    ``sweep_configuration`` call per polyomino, bit for bit.  ``keep`` is
    passed to :func:`_finish_sweep` (each result is made when the caller asks
    for it, after it has taken the previous one).
    """
    for g in range(0, len(cells_list), _GROUP):
        plans = []
        for cells in cells_list[g:g + _GROUP]:
            lat = Lattice.from_cells(cells, design=design)
            plans.append(_plan_sweep(lat, design, checker, settings, transition) if lat.controllable else None)
        # one batch per (tag, row width): its requests, concatenated
        groups: dict = {}
        for i, plan in enumerate(plans):
            if plan is None:
                continue
            for q, (kk, reg, build, tag) in enumerate(plan[2]):
                groups.setdefault((tag, reg.shape[1]), []).append((i, q, kk, reg, build))
        results: dict = {}
        for (tag, _w), reqs in groups.items():
            kk = np.concatenate([r[2] for r in reqs])
            reg = np.concatenate([r[3] for r in reqs])
            br = _batch(checker, kk, reg, settings.report_tol, memo, build=reqs[0][4], tag=tag)
            st, lb = br.status, br.lower_bound
            at = 0
            for i, q, k, _reg, _b in reqs:
                results[(i, q)] = (st[at:at + len(k)], lb[at:at + len(k)])
                at += len(k)
        for i, plan in enumerate(plans):
            if plan is None:
                yield None
                continue
            out, ctx, requests = plan
            yield _finish_sweep(out, ctx, [results[(i, q)] for q in range(len(requests))], False, design, checker,
                                keep=keep)


def pack_polyominoes(n: int, chunk: int):
    """Every fixed polyomino of ``n`` cells, ``chunk`` at a time, packed for :func:`sweep_polyomino_chunk`.

    Yields ``{"boats": n, "cells": [col0, row0, col1, row1, ...]}``: the
    polyominoes' cells one after the other, ``2 n`` integers each, in the
    order of :func:`~modboat_verify.model.lattice.fixed_polyominoes`.  A flat
    list of small integers holds a chunk in about a tenth of the memory (and
    of the pickle) of a list of ``[col, row]`` lists: the 691,277 polyominoes
    of up to 12 boats take about 130 MB.
    """
    from ..model.lattice import fixed_polyominoes

    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"chunk={chunk!r} must be a positive integer (polyominoes per chunk)")
    flat: list[int] = []
    k = 0
    for cells in fixed_polyominoes(n):
        for c, r in cells:
            flat.append(c)
            flat.append(r)
        k += 1
        if k == chunk:
            yield {"boats": int(n), "cells": flat}
            flat, k = [], 0
    if k:
        yield {"boats": int(n), "cells": flat}


def _unpack_cells(task: dict) -> list:
    """A chunk's polyominoes as lists of ``(col, row)``, from ``cells`` or ``packed_cells``."""
    if "packed_cells" not in task:
        return [[tuple(c) for c in cells] for cells in task["cells"]]
    packed = task["packed_cells"]
    n = packed.get("boats") if isinstance(packed, dict) else None
    flat = packed.get("cells") if isinstance(packed, dict) else None
    if isinstance(n, bool) or not isinstance(n, int) or n < 1 or not isinstance(flat, list) or len(flat) % (2 * n):
        raise ValueError(f"packed_cells must be {{'boats': n >= 1, 'cells': a list of 2 n k integers}}; got boats="
                         f"{n!r} and {type(flat).__name__} of length {len(flat) if isinstance(flat, list) else '?'}")
    it = iter(flat)
    pairs = list(zip(it, it))
    return [pairs[i:i + n] for i in range(0, len(pairs), n)]


def sweep_polyomino_chunk(task: dict) -> dict:
    """Sweep a chunk of polyominoes (lower bounds only) and reduce it to what the certificate keeps.

    Parameters
    ----------
    task : dict
        ``design`` (sections), ``name``, ``margin_m``, ``settings`` (a
        :class:`SweepSettings` as a dict), ``transition``, and ``cells`` (a
        list of polyominoes, each a list of ``[col, row]``) or ``packed_cells``
        (one of :func:`pack_polyominoes`' chunks).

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

    def keep(kind, motion, lower_bound, unsafe):  # would the entry replace a best one (the test below)?
        return any(ok and ((kind, motion, which) not in best
                           or lower_bound < best[(kind, motion, which)][0]["lower_bound_m"])
                   for which, ok in (("least", True), ("least_unsafe", unsafe > 0)))

    for s in _sweep_group(_unpack_cells(task), design, checker, settings, task["transition"], memo, keep=keep):
        if s is None:
            one_column += 1
            continue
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
