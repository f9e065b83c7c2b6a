"""An independent contact monitor: the tails' real geometry, watched at simulation rate.

The guard decides whether a command is safe *before* it reaches the boats;
the monitor looks at what the motors then actually do.  It never asks the
guard or the checker anything: from the motor angles of every boat at every
simulation sample it evaluates each neighbour pair's signed clearance with
the kernel (:func:`~modboat_verify.kernel.clearance.signed_clearance`, one batched
call per pair kind), and records every contact with its time, boats and
depth.  A bug in the guard or the checker therefore cannot hide a contact
from it.

Between samples.  Samples alone can step over a brief contact.  When the
caller also gives each boat's largest motor speed over each sample interval
(and a way to evaluate the angles at any time), the monitor uses the
Lipschitz bound of docs/conventions.md §3 — turning one outline by ``d`` rad moves it by at
most ``r_max d`` — to bound the clearance over the whole interval from its
two end samples, ``c(s) >= (c0 + c1 - r_max (|da| + |db|)) / 2``, and
bisects the intervals where that bound does not clear the margin (all such
intervals of one level in one batched kernel call).  Intervals still not
cleared after ``refine_levels`` bisections are counted as ``unresolved``;
a contact found at a refined time is recorded like any other.

A *contact* is a sample whose kernel clearance is ``<= margin``.  Its depth
is ``margin - clearance`` (m; for ``margin = 0`` the overlap depth as the
kernel measures it, see :mod:`modboat_verify.kernel.clearance`).  Consecutive
contact samples of one pair form one :class:`Contact` event.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import show_value
from ..kernel.clearance import _check_design, _check_margin, signed_clearance
from ..model.lattice import Lattice

if TYPE_CHECKING:  # annotations only
    from ..model.design import TailDesign

__all__ = ['Contact', 'ContactMonitor']

_KINDS = ("vertical", "horizontal", "diagonal-right", "diagonal-left")


@dataclasses.dataclass(frozen=True)
class Contact:
    """One contact event of one neighbour pair.

    Attributes
    ----------
    kind : str
        Pair kind (docs/conventions.md §3 name).
    boat_a, boat_b : int
        Boat ids, ordered as the kind names them (front/rear, left/right).
    t_start_s, t_end_s : float, s
        First and last sample time in contact.
    depth_m : float, m
        Largest ``margin - clearance`` over the event.
    t_deepest_s : float, s
    phi_a, phi_b : float, rad
        Motor angles at the deepest sample.
    samples : int
        Contact samples in the event.
    """

    kind: str
    boat_a: int
    boat_b: int
    t_start_s: float
    t_end_s: float
    depth_m: float
    t_deepest_s: float
    phi_a: float
    phi_b: float
    samples: int

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "boat_a": self.boat_a,
            "boat_b": self.boat_b,
            "t_start_s": self.t_start_s,
            "t_end_s": self.t_end_s,
            "depth_m": self.depth_m,
            "t_deepest_s": self.t_deepest_s,
            "phi_a_rad": self.phi_a,
            "phi_b_rad": self.phi_b,
            "samples": self.samples,
        }


class ContactMonitor:
    """Watch every neighbour pair of a configuration for tail contact.

    Parameters
    ----------
    lattice : Lattice
    design : TailDesign, optional
        Default the paper's design.
    margin : float, m
        Contact means kernel clearance ``<= margin`` (default 0: touching).
    refine_levels : int
        Bisection levels between samples (0 turns the between-sample check off).

    Attributes
    ----------
    contacts : list of Contact
        Closed events, in the order they ended (see :meth:`finish`).
    min_clearance : dict of (kind, id_a, id_b) -> float, m
        Least sampled clearance per pair so far.
    samples : int
        Samples observed (each is one time with every pair evaluated).
    evaluations : int
        Kernel evaluations, including refinements.
    unresolved : int
        Sample intervals whose between-sample bound was still not clear of
        the margin after ``refine_levels`` bisections.

    Examples
    --------
    >>> lat = Lattice.from_file("parallel-2")
    >>> mon = ContactMonitor(lat)
    >>> mon.observe(np.array([0.0, 0.1]), np.array([[0.0, 0.0], [0.2, 0.2]]))
    >>> mon.contacts, mon.samples
    ([], 2)
    """

    def __init__(self, lattice: Lattice, design: TailDesign | None = None, *, margin: float = 0.0,
                 refine_levels: int = 6) -> None:
        if not isinstance(lattice, Lattice):
            raise ValueError(f"lattice={show_value(lattice)} must be a Lattice")
        if isinstance(refine_levels, bool) or not isinstance(refine_levels, int) or not 0 <= refine_levels <= 30:
            raise ValueError(f"refine_levels={show_value(refine_levels)} must be an integer in [0, 30]")
        self.lattice = lattice
        self.design = _check_design(design)
        self.margin = _check_margin(margin)
        self.refine_levels = refine_levels
        self.r_max = self.design.r_max
        self._groups = []  # (kind, ia, ib, pair_ids)
        # every pair whose outlines can reach each other: the neighbours, and farther pairs of long tails
        within = lattice.pairs_within((2.0 * self.r_max + self.margin) * (1.0 + 1e-9))
        self._pairs = within
        for kind in dict.fromkeys((*_KINDS, *(k for k, _, _ in within))):
            pairs = [(a, b) for k, a, b in within if k == kind]
            if pairs:
                ia = np.array([lattice.index_of(a) for a, _ in pairs], dtype=np.int64)
                ib = np.array([lattice.index_of(b) for _, b in pairs], dtype=np.int64)
                self._groups.append((kind, ia, ib, pairs))
        self.reset()

    def reset(self) -> None:
        """Forget everything observed."""
        self.contacts: list[Contact] = []
        self.min_clearance = {(k, a, b): math.inf for k, a, b in self._pairs}
        self.samples = 0
        self.evaluations = 0
        self.unresolved = 0
        self._open: dict[tuple, dict] = {}
        self._last_t = -math.inf

    # ------------------------------------------------------------------ evaluation
    def clearances(self, phi: np.ndarray) -> dict:
        """Kernel clearance of every pair at each row of ``phi`` (shape (T, N), rad).

        Returns
        -------
        dict of kind -> ndarray (T, pairs of that kind), m
        """
        out = {}
        for kind, ia, ib, _ in self._groups:
            a = phi[:, ia].ravel()
            b = phi[:, ib].ravel()
            c = signed_clearance(self.design, kind, a, b)
            self.evaluations += a.size
            out[kind] = np.asarray(c).reshape(phi.shape[0], ia.size)
        return out

    def _check_inputs(self, t: ArrayLike, phi: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        phi = np.asarray(phi, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"t has shape {t.shape}; expected (T,) sample times in s")
        if phi.shape != (t.size, self.lattice.n):
            raise ValueError(
                f"phi has shape {phi.shape}; expected ({t.size}, {self.lattice.n}): motor angles (rad) per sample and boat"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(phi))):
            raise ValueError("t and phi must be finite (s, rad)")
        if t.size > 1 and not np.all(np.diff(t) > 0):
            raise ValueError("sample times t must increase strictly")
        if t.size and t[0] < self._last_t:
            raise ValueError(f"t[0]={show_value(t[0])} s is before the last observed sample {show_value(self._last_t)} s")
        return t, phi

    def observe(self, t: ArrayLike, phi: ArrayLike, *, rates: ArrayLike | None = None,
                angles_at: Callable[[np.ndarray], ArrayLike] | None = None) -> None:
        """Evaluate every pair at each sample and record contacts.

        Parameters
        ----------
        t : ndarray (T,), s
            Increasing sample times, not before earlier calls' samples (a
            call may repeat the previous call's last time: that sample is
            then not counted twice).
        phi : ndarray (T, N), rad
            Motor angles, boats in lattice order.
        rates : ndarray (T - 1, N), rad/s, optional
            Each boat's largest motor speed over each interval; with
            ``angles_at`` turns on the between-sample check.
        angles_at : callable, optional
            ``angles_at(times) -> (len(times), N)`` motor angles at any time
            inside the sampled span.

        Raises
        ------
        ValueError
            Shapes, non-finite values, or times out of order.
        """
        t, phi = self._check_inputs(t, phi)
        if t.size == 0:
            return
        skip_first = t[0] == self._last_t
        cl = self.clearances(phi)
        self.samples += t.size - (1 if skip_first else 0)
        for kind, ia, ib, pairs in self._groups:
            c = cl[kind]
            for j, (a, b) in enumerate(pairs):
                key = (kind, a, b)
                col = c[:, j]
                lo = float(col.min())
                if lo < self.min_clearance[key]:
                    self.min_clearance[key] = lo
                self._track_events(key, t, col, phi[:, ia[j]], phi[:, ib[j]], skip_first)
        self._last_t = float(t[-1])
        if rates is not None and angles_at is not None and self.refine_levels > 0 and t.size > 1:
            r = np.asarray(rates, dtype=float)
            if r.shape != (t.size - 1, self.lattice.n):
                raise ValueError(f"rates has shape {r.shape}; expected ({t.size - 1}, {self.lattice.n}) in rad/s")
            self._refine(t, cl, r, angles_at)

    def _track_events(self, key, t, col, pa, pb, skip_first):
        hit = col <= self.margin
        start = 1 if skip_first else 0
        if not hit[start:].any():
            if key in self._open:
                self._close(key)
            return
        for i in range(start, t.size):
            if hit[i]:
                depth = self.margin - float(col[i])
                ev = self._open.get(key)
                if ev is None:
                    self._open[key] = ev = {"t0": float(t[i]), "t1": float(t[i]), "depth": -math.inf, "n": 0}
                ev["t1"] = float(t[i])
                ev["n"] += 1
                if depth > ev["depth"]:
                    ev.update(depth=depth, td=float(t[i]), pa=float(pa[i]), pb=float(pb[i]))
            elif key in self._open:
                self._close(key)

    def _close(self, key):
        ev = self._open.pop(key)
        kind, a, b = key
        self.contacts.append(
            Contact(kind, a, b, ev["t0"], ev["t1"], ev["depth"], ev["td"], ev["pa"], ev["pb"], ev["n"])
        )

    def _refine(self, t, cl, rates, angles_at):
        # Intervals (sample i to i + 1) per pair whose Lipschitz bound does not clear the margin.
        lo_t, hi_t, c0s, c1s, travel = [], [], [], [], []
        refs = []  # (group index, pair column)
        for g, (kind, ia, ib, pairs) in enumerate(self._groups):
            c = cl[kind]
            tr = self.r_max * (rates[:, ia] + rates[:, ib]) * np.diff(t)[:, None]  # (T-1, P) m
            bound = 0.5 * (c[:-1] + c[1:] - tr)
            ii, jj = np.nonzero((bound <= self.margin) & (c[:-1] > self.margin) & (c[1:] > self.margin))
            for i, j in zip(ii.tolist(), jj.tolist()):
                lo_t.append(t[i])
                hi_t.append(t[i + 1])
                c0s.append(c[i, j])
                c1s.append(c[i + 1, j])
                travel.append(tr[i, j])
                refs.append((g, j))
        if not refs:
            return
        lo_t, hi_t = np.array(lo_t), np.array(hi_t)
        c0s, c1s, travel = np.array(c0s), np.array(c1s), np.array(travel)
        gidx = np.array([g for g, _ in refs])
        pidx = np.array([j for _, j in refs])
        for _level in range(self.refine_levels):
            mid = 0.5 * (lo_t + hi_t)
            ang = np.asarray(angles_at(mid), dtype=float)
            cm = np.empty(mid.size)
            for g, (kind, ia, ib, pairs) in enumerate(self._groups):
                sel = np.nonzero(gidx == g)[0]
                if sel.size:
                    a = ang[sel, ia[pidx[sel]]]
                    b = ang[sel, ib[pidx[sel]]]
                    cm[sel] = signed_clearance(self.design, kind, a, b)
                    self.evaluations += sel.size
            hit = cm <= self.margin
            for k in np.nonzero(hit)[0].tolist():
                kind, ia, ib, pairs = self._groups[gidx[k]]
                a_id, b_id = pairs[pidx[k]]
                j = pidx[k]
                self.contacts.append(
                    Contact(kind, a_id, b_id, float(mid[k]), float(mid[k]), self.margin - float(cm[k]), float(mid[k]),
                            float(ang[k, ia[j]]), float(ang[k, ib[j]]), 1)
                )
                key = (kind, a_id, b_id)
                self.min_clearance[key] = min(self.min_clearance[key], float(cm[k]))
            half = 0.5 * travel
            # Two halves per interval; keep those whose bound still does not clear the margin.
            b_left = 0.5 * (c0s + cm - half)
            b_right = 0.5 * (cm + c1s - half)
            keep_l = (~hit) & (b_left <= self.margin)
            keep_r = (~hit) & (b_right <= self.margin)
            lo_t = np.concatenate([lo_t[keep_l], mid[keep_r]])
            hi_t = np.concatenate([mid[keep_l], hi_t[keep_r]])
            c0s = np.concatenate([c0s[keep_l], cm[keep_r]])
            c1s = np.concatenate([cm[keep_l], c1s[keep_r]])
            travel = np.concatenate([half[keep_l], half[keep_r]])
            gidx = np.concatenate([gidx[keep_l], gidx[keep_r]])
            pidx = np.concatenate([pidx[keep_l], pidx[keep_r]])
            if lo_t.size == 0:
                return
        self.unresolved += int(lo_t.size)

    def finish(self) -> list[Contact]:
        """Close open events (end of a run) and return all contacts, sorted by start time."""
        for key in list(self._open):
            self._close(key)
        self.contacts.sort(key=lambda c: (c.t_start_s, c.kind, c.boat_a, c.boat_b))
        return self.contacts

    def summary(self) -> dict:
        """JSON-ready counts, contacts and the least clearance per pair (m)."""
        contacts = self.finish()
        finite = [v for v in self.min_clearance.values() if math.isfinite(v)]
        return {
            "margin_m": self.margin,
            "samples": self.samples,
            "kernel_evaluations": self.evaluations,
            "contacts": len(contacts),
            "unresolved_intervals": self.unresolved,
            "deepest_m": max((c.depth_m for c in contacts), default=None),
            "least_clearance_m": min(finite) if finite else None,
            "least_clearance_per_pair_m": {f"{k} {a}-{b}": v for (k, a, b), v in self.min_clearance.items()},
            "events": [c.to_dict() for c in contacts],
        }
