"""The built-in fuzz targets (allocation, kernel, guard, controller); see :mod:`modboat_verify.testing.fuzz`."""

from __future__ import annotations

import math

import numpy as np

from ..campaign import (
    Invalid,
    Target,
    Violation,
    _err_text,
    _lattice,
    _random_cells,
    _target_rng,
)
from ..shrink import _canonical, _generic_simpler
from .kernel import _REF_VERTICES

__all__ = ['GuardTarget']


# ====================================================================== guard
def _fresh_guard(lattice, design, *, margin, transition):
    from ...runtime.guard import Guard

    return Guard(lattice, design, margin=margin, transition=transition)


_TEMPLATES: dict = {}


def _default_guard_factory(lattice, design, *, margin, transition):
    """A guard at rest: a shallow copy of one built for this lattice (construction costs ~3 ms, a copy ~0).

    Sound because the guard replaces its state (previous command, boundary,
    cycle count) rather than mutating it; the determinism re-runs use
    :func:`_fresh_guard`, so a copy that behaved differently from a newly
    built guard would be reported as ``guard-nondeterministic``.
    """
    import copy

    key = (lattice, design.content_hash(), margin, transition)
    t = _TEMPLATES.get(key)
    if t is None:
        if len(_TEMPLATES) > 512:
            _TEMPLATES.clear()
        t = _TEMPLATES[key] = _fresh_guard(lattice, design, margin=margin, transition=transition)
    return copy.copy(t)


class GuardTarget(Target):
    """Episodes of commands through the guard, every emitted command checked by sampling + shapely."""

    name = "guard"
    description = "the guard never lets out a colliding command; rejects malformed input; deterministic"
    batch_size = 32
    segment_samples = 24
    rectangle_samples = 7
    determinism_fraction = 0.01

    def __init__(self, ctx):
        super().__init__(ctx)
        from ...kernel.clearance import kernel_error_bound, signed_clearance

        self.factory = ctx.hook("guard_factory", _default_guard_factory)
        self.fresh_factory = ctx.hooks.get("guard_factory", _fresh_guard)
        self._pool: list = []
        if "guard_factory" not in ctx.hooks:
            import importlib

            importlib.import_module(".guard", __package__)  # ImportError: skipped by the campaign
        self.clearance = signed_clearance  # the oracle: kernel samples, each collision confirmed by shapely
        self.eps = kernel_error_bound(ctx.design)

    def prepare(self):
        from ...model.lattice import Lattice

        # Builds (or loads) the checker's fields and the guard's cell table, shared by later guards.
        lat = Lattice.from_cells([(0, 0), (1, 0), (0, 1), (1, 1)], design=self.ctx.design)
        self.factory(lat, self.ctx.design, margin=self.ctx.margin, transition=self.ctx.transition)
        # The first lattice pool and its guards, from a generator of its own (seeded like the search).
        rng = _target_rng(self.ctx.seed, "guard-pool")
        self._pool = [_random_cells(rng, int(rng.integers(2, self.ctx.max_boats + 1))) for _ in range(24)]
        for cells in self._pool:
            self.factory(_lattice(cells, self.ctx.design), self.ctx.design, margin=self.ctx.margin,
                         transition=self.ctx.transition)

    # -- drawing
    def draw(self, rng):
        d = self.ctx.design
        # A pool of lattices, renewed now and then: a guard per new lattice costs a checker (~3-80 ms).
        if not self._pool:
            self._pool = [_random_cells(rng, int(rng.integers(2, self.ctx.max_boats + 1))) for _ in range(24)]
        elif rng.random() < 0.01:
            self._pool[int(rng.integers(len(self._pool)))] = _random_cells(
                rng, int(rng.integers(2, self.ctx.max_boats + 1)))
        cells = self._pool[int(rng.integers(len(self._pool)))]
        lat = _lattice(cells, d)
        cycles = []
        # Entries of a cycle follow the order of ``cells`` (so a cell and its entries shrink together).
        id_of = {(int(c), int(r)): b for (c, r), b in zip(lat.cells, lat.ids)}
        order = [id_of[(c, r)] for c, r in cells]
        col_of = {}
        for ci, col in enumerate(lat.columns):
            for b in col:
                col_of[b] = ci
        k_of = dict(zip(lat.ids, lat.k))
        a_max = d.amplitude_max
        for _ in range(int(rng.integers(1, 5))):
            r = rng.random()
            if r < 0.08:
                cycles.append({"raw": self._malformed(rng, lat)})
                continue
            last = next((c for c in reversed(cycles) if "raw" not in c), None)
            if last is not None and r < 0.4:
                # A follow-on cycle: same centrelines, amplitudes jumping (to 0, to A_max, anywhere), the
                # kind of step change whose boundary jump a guard must check on its own.
                phi0 = list(last["phi0"])
                amp = []
                for a in last["amplitude"]:
                    u = rng.random()
                    amp.append(a if u < 0.25 else 0.0 if u < 0.45 else a_max if u < 0.6 else float(rng.uniform(0, a_max)))
                cycles.append({"phi0": phi0, "amplitude": amp})
                continue
            if r < 0.6:
                # Controller-like: one centreline per column, rear boats scaled by a wake factor.
                g = float(rng.choice([1.0, d.gamma_of(2), float(rng.uniform(1.0, 2.6))]))
                heads = [(float(rng.choice([0.0, math.pi])), float(rng.choice([0.0, a_max, rng.uniform(0, a_max)])))
                         for _ in lat.columns]
                phi0, amp = [], []
                for bid in order:
                    p, a = heads[col_of[bid]]
                    phi0.append(p)
                    amp.append(min(a * g ** (k_of[bid] - 1), a_max))
            else:
                phi0 = [float(v) for v in rng.choice([0.0, math.pi], lat.n)]
                amp = [float(v) for v in np.where(rng.random(lat.n) < 0.25, 0.0, rng.uniform(0, a_max, lat.n))]
            cycles.append({"phi0": phi0, "amplitude": amp})
        return {"cells": cells, "period_s": d.period_s, "cycles": cycles,
                "repeat": bool(rng.random() < self.determinism_fraction)}

    def _malformed(self, rng, lat):
        ids = list(lat.ids)
        a_max = self.ctx.design.amplitude_max
        boats = [{"id": b, "phi0": 0.0, "amplitude": 0.5} for b in ids]
        how = int(rng.integers(9))
        i = int(rng.integers(len(boats)))
        cmd = {"period_s": self.ctx.design.period_s, "boats": boats}
        if how == 0:
            del boats[i]
        elif how == 1:
            boats.append({"id": max(ids) + 1, "phi0": 0.0, "amplitude": 0.0})
        elif how == 2:
            boats[i]["amplitude"] = float(rng.choice([math.nan, math.inf, -1.0, math.nextafter(a_max, 9.0)]))
        elif how == 3:
            boats[i]["phi0"] = float(rng.choice([math.pi / 2, 1e-6, math.nan]))
        elif how == 4:
            boats[i]["amplitude"] = "0.5"
        elif how == 5:
            cmd["period_s"] = float(rng.choice([0.0, -1.5, math.nan]))
        elif how == 6:
            boats.append(dict(boats[i]))
        elif how == 7:
            boats[i]["extra"] = 1.0
        else:
            del boats[i]["phi0"]
        return cmd

    def strategy(self):
        from hypothesis import strategies as st

        from ..strategies import commands, lattices

        def pack(lat):
            cells = [[int(c), int(r)] for c, r in lat.cells]

            def to_cycle(dct):
                by = {b["id"]: b for b in dct["boats"]}
                return {"phi0": [by[i]["phi0"] for i in lat.ids], "amplitude": [by[i]["amplitude"] for i in lat.ids]}

            return st.lists(commands(lat, valid=True, design=self.ctx.design).map(to_cycle), min_size=1, max_size=4).map(
                lambda cyc: {"cells": cells, "period_s": self.ctx.design.period_s, "cycles": cyc, "repeat": False}
            )

        return lattices(min_boats=2, max_boats=self.ctx.max_boats, min_columns=2, design=self.ctx.design).flatmap(pack)

    def shrink_candidates(self, example):
        cells = example["cells"]
        for i in range(len(cells)):
            cyc = []
            for c in example["cycles"]:
                if "raw" in c:
                    cyc.append(c)
                else:
                    cyc.append({"phi0": c["phi0"][:i] + c["phi0"][i + 1:],
                                "amplitude": c["amplitude"][:i] + c["amplitude"][i + 1:]})
            yield {**example, "cells": cells[:i] + cells[i + 1:], "cycles": cyc}

    def simpler_values(self, path, value):
        if "phi0" in path:
            return [0.0]
        if path and path[0] == "period_s":
            return []
        if "amplitude" in path and isinstance(value, float):
            cands = _generic_simpler(value)
            return [v for v in cands if 0.0 <= v <= self.ctx.design.amplitude_max]
        return None

    # -- checking
    def _commands(self, example, lat):
        cmds = []
        for j, c in enumerate(example["cycles"]):
            if not isinstance(c, dict):
                raise Invalid(f"cycles[{j}]={c!r}")
            if "raw" in c:
                cmds.append(("raw", c["raw"]))
                continue
            phi0, amp = c.get("phi0"), c.get("amplitude")
            if not (isinstance(phi0, list) and isinstance(amp, list) and len(phi0) == len(amp) == lat.n):
                raise Invalid(f"cycles[{j}] does not match the lattice's {lat.n} boats")
            id_of = {(int(c), int(r)): b for (c, r), b in zip(lat.cells, lat.ids)}
            order = [id_of[(int(c), int(r))] for c, r in example["cells"]]
            boats = [{"id": bid, "phi0": p, "amplitude": a} for bid, p, a in zip(order, phi0, amp)]
            cmds.append(("cycle", {"period_s": example["period_s"], "boats": boats}))
        return cmds

    def _run(self, lat, cmds, factory=None):
        factory = factory or self.factory
        g = factory(lat, self.ctx.design, margin=self.ctx.margin, transition=self.ctx.transition)
        decisions = []
        for kind, cmd in cmds:
            dec = g.check(cmd)
            decisions.append((kind, cmd, dec))
        return decisions

    def check_batch(self, examples):
        out: list = [None] * len(examples)
        work = []  # (example index, lattice, list of (cycle j, prev boundary, emitted command arrays))
        for i, ex in enumerate(examples):
            try:
                lat = _lattice(ex["cells"], self.ctx.design)
                cmds = self._commands(ex, lat)
            except (Invalid, KeyError, TypeError):
                continue
            try:
                decisions = self._run(lat, cmds)
            except Exception as exc:  # noqa: BLE001 - the guard must answer, never raise, on any input
                out[i] = Violation("guard-raised", f"the guard raised {_err_text(exc)}", 1.0, "count", {})
                continue
            v, emitted = self._decisions(lat, decisions)
            if v is None and ex.get("repeat"):
                try:
                    again = self._run(lat, cmds, self.fresh_factory)
                except Exception as exc:  # noqa: BLE001
                    again = exc
                v = self._compare(decisions, again)
            if v is not None:
                out[i] = v
                continue
            work.append((i, lat, emitted))
        self._geometry(work, out)
        return out

    def check(self, example):
        return self.check_batch([example])[0]

    def _decisions(self, lat, decisions):
        from ...errors import CommandError
        from ...model.command import CycleCommand

        emitted = []
        for j, (kind, cmd, dec) in enumerate(decisions):
            verdict = getattr(dec, "verdict", None)
            if verdict not in ("pass", "repaired", "rejected"):
                return Violation("guard-verdict", f"cycle {j}: verdict={verdict!r} is not pass/repaired/rejected",
                                 1.0, "count", {"cycle": j}), []
            if kind == "raw" and verdict != "rejected":
                return Violation("malformed-passed", f"cycle {j}: malformed input {cmd!r} got verdict {verdict!r}",
                                 1.0, "count", {"cycle": j, "verdict": verdict}), []
            out_cmd = getattr(dec, "command", None)
            try:
                if isinstance(out_cmd, CycleCommand):
                    parsed = out_cmd
                else:
                    parsed = CycleCommand.from_dict(out_cmd, design=self.ctx.design, lattice=lat)
                parsed = parsed.ordered(lat.ids)
            except CommandError as exc:
                return Violation("emitted-invalid", f"cycle {j}: the guard emitted a command that does not parse: "
                                 f"{exc}", 1.0, "count", {"cycle": j, "verdict": verdict}), []
            emitted.append((j, verdict, parsed))
        return None, emitted

    def _compare(self, first, again):
        if isinstance(again, Exception):
            return Violation("guard-nondeterministic", f"the same episode raised {_err_text(again)} on a re-run",
                             1.0, "count", {})
        for j, ((_, _, d1), (_, _, d2)) in enumerate(zip(first, again)):
            c1 = getattr(d1, "command", None)
            c2 = getattr(d2, "command", None)
            c1 = c1.to_dict() if hasattr(c1, "to_dict") else c1
            c2 = c2.to_dict() if hasattr(c2, "to_dict") else c2
            if d1.verdict != d2.verdict or _canonical(c1) != _canonical(c2):
                return Violation("guard-nondeterministic", f"cycle {j}: the same state and input gave "
                                 f"{d1.verdict!r} then {d2.verdict!r}", 1.0, "count", {"cycle": j})
        return None

    def _regions(self, lat, emitted):
        """Sample points per (pair kind) for the cycles and the jumps of one episode."""
        from ...kernel.checker import cycle_region, transition_region
        from ...model.waveform import boundary_angles

        idx = {b: k for k, b in enumerate(lat.ids)}
        from ...kernel.clearance import pair_offset

        design, margin = self.ctx.design, self.ctx.margin
        # every pair within reach of the tails (the guard's own rule), less those a disc bound settles
        within = lat.pairs_within((2.0 * design.r_max + margin) * (1.0 + 1e-9))
        pairs = [(kind, idx[a], idx[b]) for kind, a, b in within]
        diag_ok = 2.0 * math.sqrt(2.0) * design.r_t - 2.0 * design.r_max > margin
        pairs = [p for p in pairs if p[0] in ("vertical", "horizontal") or not (
            diag_ok if p[0].startswith("diagonal") else math.hypot(*pair_offset(design, p[0])) - 2.0 * design.r_max
            > margin)]
        s = np.linspace(0.0, 1.0, self.segment_samples)
        g = np.linspace(0.0, 1.0, self.rectangle_samples)
        gx, gy = (v.ravel() for v in np.meshgrid(g, g))
        prev = np.zeros(lat.n)  # at rest on phi = 0 before the first cycle (docs/conventions.md §6)
        samples = []  # (cycle j, what, kind, pts (m,2), ia, ib)
        for j, verdict, cmd in emitted:
            ph, am = cmd.phi0, cmd.amplitudes
            bnd = boundary_angles(cmd)
            for kind, ia, ib in pairs:
                seg = cycle_region(ph[ia], am[ia], ph[ib], am[ib])
                pts = seg[0] + s[:, None] * (seg[1] - seg[0])
                samples.append((j, verdict, "cycle", kind, pts, (ia, ib)))
                if self.ctx.transition == "phase-locked":
                    samples += self._phase_locked_samples(j, verdict, kind, ph, am, prev, bnd, ia, ib, s)
                    continue
                if self.ctx.transition == "equal-speed":
                    # the path itself, stepped in time (both motors at one rate from the same instant)
                    p0 = np.array([prev[ia], prev[ib]])
                    d = np.array([bnd[ia], bnd[ib]]) - p0
                    tt = s * float(np.max(np.abs(d)))
                    pts = p0 + np.sign(d) * np.minimum(tt[:, None], np.abs(d))
                    samples.append((j, verdict, "transition", kind, pts, (ia, ib)))
                    continue
                tr = transition_region((prev[ia], prev[ib]), (bnd[ia], bnd[ib]), self.ctx.transition)
                if len(tr) == 2:
                    pts = tr[0] + s[:, None] * (tr[1] - tr[0])
                else:
                    lo, hi = tr[0], tr[2]
                    pts = np.column_stack([lo[0] + gx * (hi[0] - lo[0]), lo[1] + gy * (hi[1] - lo[1])])
                samples.append((j, verdict, "transition", kind, pts, (ia, ib)))
            prev = bnd
        return samples

    def _phase_locked_samples(self, j, verdict, kind, ph, am, prev, bnd, ia, ib, s):
        """Phase-locked paths simulated in time: the change with motor b up to the start skew early or late
        (both at the slew rate), and the cycle with b's clock up to the clock offset off a's."""
        d = self.ctx.design
        rate, sigma, delta = d.slew_rate, d.start_skew_s or 0.0, d.clock_offset_s or 0.0
        out = []
        p0 = np.array([prev[ia], prev[ib]])
        dv = np.array([bnd[ia], bnd[ib]]) - p0
        for tb in (-sigma, 0.0, sigma):
            t_end = max(0.0, tb) + float(np.max(np.abs(dv))) / rate
            tt = min(0.0, tb) + s * (t_end - min(0.0, tb))
            u = np.clip(rate * tt, 0.0, abs(dv[0]))
            v = np.clip(rate * (tt - tb), 0.0, abs(dv[1]))
            out.append((j, verdict, "transition", kind,
                        np.column_stack([p0[0] + np.sign(dv[0]) * u, p0[1] + np.sign(dv[1]) * v]), (ia, ib)))
        w = 2.0 * math.pi / d.period_min_s
        th = np.pi * s
        for off in (-delta, delta):
            pa = ph[ia] + am[ia] * np.cos(th) * math.cos(ph[ia])
            pb = ph[ib] + am[ib] * np.cos(th - w * off) * math.cos(ph[ib])
            out.append((j, verdict, "cycle", kind, np.column_stack([pa, pb]), (ia, ib)))
        return out

    def _geometry(self, work, out):
        from ...kernel.reference import reference_clearance, reference_error_bound

        per_kind: dict = {}
        for i, lat, emitted in work:
            for rec in self._regions(lat, emitted):
                per_kind.setdefault(rec[3], []).append((i, lat, rec))
        thr = self.ctx.margin - self.eps - 1e-9
        rerr = reference_error_bound(self.ctx.design, _REF_VERTICES)
        for kind, recs in per_kind.items():
            pts = np.concatenate([r[2][4] for r in recs])
            c = np.asarray(self.clearance(self.ctx.design, kind, pts[:, 0], pts[:, 1]))
            pos = 0
            for i, lat, (j, verdict, what, _, p, (ia, ib)) in recs:
                cc = c[pos:pos + len(p)]
                pos += len(p)
                if out[i] is not None:
                    continue
                k = int(np.argmin(cc))
                if cc[k] >= thr:
                    continue
                a, b = float(p[k, 0]), float(p[k, 1])
                ref = reference_clearance(self.ctx.design, kind, a, b, n=_REF_VERTICES)
                if ref >= self.ctx.margin - rerr:
                    continue  # the kernel's sample is not confirmed by the reference: no counterexample
                ids = lat.ids
                out[i] = Violation(
                    "emitted-collision" if what == "cycle" else "emitted-transition-collision",
                    f"cycle {j}: the guard's {verdict!r} command lets boats {ids[ia]} and {ids[ib]} ({kind}) reach "
                    f"clearance {ref * 1e3:.3f} mm (shapely) at (phi_a, phi_b) = ({a:.6f}, {b:.6f}) rad during the "
                    f"{'cycle' if what == 'cycle' else 'jump from the previous cycle'}; margin {self.ctx.margin!r} m",
                    float(self.ctx.margin - ref), "m",
                    {"cycle": j, "verdict": verdict, "pair": [kind, ids[ia], ids[ib]], "phi_rad": [a, b],
                     "reference_clearance_m": ref, "kernel_clearance_m": float(cc[k]), "during": what},
                )

