"""The ``general`` fuzz target: general waveform commands and sampled trajectories through the guard.

An episode is a small lattice, a few general commands (random centrelines,
amplitudes and phases, near-paper commands, malformed ones) and at most one
sampled trajectory, all through a fresh ``Guard(..., waveform="general")``.
The oracle is independent of the guard's branch and bound: every command the
guard releases is sampled densely over its cycle (at the clock offsets the
motor model allows) and over the jump from the previous boundary (both
motors at the slew rate, with the start skew either way), with the clearance
kernel; each sampled contact is confirmed by the shapely reference before it
counts.  A trajectory the guard calls safe is sampled along the straight
motion between its samples, the same way.  Malformed input must be rejected,
and the guard must never raise.
"""

from __future__ import annotations

import math

import numpy as np

from ..campaign import Invalid, Target, Violation, _err_text, _lattice
from .kernel import _REF_VERTICES

__all__ = ["GeneralTarget"]


def _general_guard(lattice, design, *, margin, transition):
    from ...runtime.guard import Guard

    return Guard(lattice, design, margin=margin, transition=transition, waveform="general")


class GeneralTarget(Target):
    """Episodes of general commands and trajectories through the general guard, checked by sampling + shapely."""

    name = "general"
    description = ("the general guard never lets out a colliding command or calls a colliding trajectory safe; "
                   "rejects malformed input")
    cycle_samples = 96
    jump_samples = 24

    def __init__(self, ctx):
        super().__init__(ctx)
        from ...kernel.clearance import kernel_error_bound, signed_clearance

        self.clearance = signed_clearance
        self.eps = kernel_error_bound(ctx.design)
        # ``ctx.hooks["general_guard_factory"](lattice, design, margin=, transition=)``: a substitute guard
        self.factory = ctx.hook("general_guard_factory", _general_guard)

    #: the lattices episodes are drawn on: a general guard for a new lattice builds its tables (about 1 s), one
    #: for a lattice seen before costs under a millisecond
    pool = ([(0, 0), (1, 0)], [(0, 0), (1, 0), (0, 1)], [(0, 0), (1, 0), (0, 1), (1, 1)])

    def prepare(self):
        for cells in self.pool:
            lat = _lattice(cells, self.ctx.design)
            self._run(lat, [("cycle", self._command(lat.ids, [0.0] * lat.n, [0.5] * lat.n, [0.0] * lat.n))], None)

    # -- drawing
    def _command(self, ids, phi0, amp, phase):
        return {"period_s": self.ctx.design.period_s,
                "boats": [{"id": int(i), "phi0": float(p), "amplitude": float(a), "phase": float(f)}
                          for i, p, a, f in zip(ids, phi0, amp, phase)]}

    def draw(self, rng):
        d = self.ctx.design
        pool = [c for c in self.pool if len(c) <= self.ctx.max_boats]
        cells = pool[int(rng.integers(len(pool)))]
        lat = _lattice(cells, d)
        ids, n, a_max = list(lat.ids), lat.n, d.amplitude_max
        cycles = []
        for _ in range(int(rng.integers(1, 4))):
            r = rng.random()
            if r < 0.1:
                cycles.append(["raw", self._malformed(rng, ids)])
                continue
            if r < 0.4:  # near the paper's commands: centrelines 0 or pi, phase 0 or pi, a little spread
                phi0 = rng.choice([0.0, math.pi], n) + rng.normal(0.0, 0.05, n)
                phi0 = np.clip(phi0, -math.pi, math.pi)
                phase = rng.choice([0.0, math.pi], n) + rng.normal(0.0, 0.05, n)
            else:
                phi0 = rng.uniform(-math.pi, math.pi, n)
                phase = rng.uniform(-math.pi, math.pi, n)
            amp = np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0.0, a_max, n))
            cycles.append(["cycle", self._command(ids, phi0, amp, phase)])
        traj = None
        if rng.random() < 0.3:
            m = int(rng.integers(2, 6))
            times = np.cumsum(rng.uniform(0.05, 0.3, m)).tolist()
            start = rng.uniform(-0.4, 0.4, n)
            steps = rng.normal(0.0, 0.15, (m - 1, n))
            angles = np.vstack([start, start + np.cumsum(steps, axis=0)]).tolist()
            traj = {"times": times, "angles": angles, "rate_bound": float(rng.uniform(1.0, 8.0))}
        return {"cells": [list(map(int, c)) for c in cells], "cycles": cycles, "trajectory": traj}

    def _malformed(self, rng, ids):
        cmd = self._command(ids, [0.0] * len(ids), [0.5] * len(ids), [0.0] * len(ids))
        b = cmd["boats"][int(rng.integers(len(ids)))]
        how = int(rng.integers(7))
        if how == 0:
            b["phi0"] = math.nan
        elif how == 1:
            b["amplitude"] = float(rng.choice([-1.0, math.inf, math.nextafter(self.ctx.design.amplitude_max, 9.0)]))
        elif how == 2:
            b["phase"] = "0.5"
        elif how == 3:
            b["id"] = max(ids) + 1
        elif how == 4:
            cmd["boats"].append(dict(b))
        elif how == 5:
            cmd["period_s"] = float(rng.choice([0.0, -1.5, math.nan]))
        else:
            b["phi0"] = 4.0
        return cmd

    # -- checking
    def _run(self, lat, cmds, traj):
        g = self.factory(lat, self.ctx.design, margin=self.ctx.margin, transition=self.ctx.transition)
        decisions = [(kind, cmd, g.check(cmd)) for kind, cmd in cmds]
        result = None
        if traj is not None:
            from ...errors import ModboatVerifyError

            try:
                result = g.check_trajectory(traj["times"], traj["angles"], traj["rate_bound"])
            except ModboatVerifyError:
                result = None  # malformed samples are refused with a named error: nothing is claimed safe
        return decisions, result

    def check(self, example):
        try:
            lat = _lattice(example["cells"], self.ctx.design)
            cmds = [(str(k), c) for k, c in example["cycles"]]
            traj = example.get("trajectory")
        except (KeyError, TypeError, ValueError) as exc:
            raise Invalid(str(exc)) from exc
        try:
            decisions, result = self._run(lat, cmds, traj)
        except Exception as exc:  # noqa: BLE001 - the guard must answer, never raise, on any input
            return Violation("guard-raised", f"the general guard raised {_err_text(exc)}", 1.0, "count", {})
        prev = np.zeros(lat.n)  # at rest on phi = 0 before the first command
        for j, (kind, cmd, dec) in enumerate(decisions):
            if kind == "raw" and dec.verdict != "rejected":
                return Violation("malformed-passed", f"command {j}: malformed input {cmd!r} got {dec.verdict!r}",
                                 1.0, "count", {"command": j})
            rel = dec.released_command
            if rel is None:
                continue
            dct = rel.to_dict()
            by = {b["id"]: b for b in dct["boats"]}
            phi0 = np.array([by[i]["phi0"] for i in lat.ids], dtype=float)
            amp = np.array([by[i]["amplitude"] for i in lat.ids], dtype=float)
            phase = np.array([by[i].get("phase", 0.0) for i in lat.ids], dtype=float)
            v = self._check_cycle(lat, j, dec.verdict, phi0, amp, phase, float(dct["period_s"]), prev)
            if v is not None:
                return v
            prev = phi0 + amp * np.cos(phase)
        if result is not None and getattr(result, "status", None) == "safe":
            t = np.asarray(traj["times"], dtype=float)
            ang = np.asarray(traj["angles"], dtype=float)
            s = np.linspace(0.0, 1.0, 12)
            pts = np.concatenate([ang[k] + s[:, None] * (ang[k + 1] - ang[k])[None, :] for k in range(len(t) - 1)]
                                 + [ang[:1]])
            v = self._contact(lat, pts, "trajectory", -1, "safe")
            if v is not None:
                return v
        return None

    def _check_cycle(self, lat, j, verdict, phi0, amp, phase, period, prev):
        d = self.ctx.design
        th = np.linspace(0.0, 2.0 * math.pi, self.cycle_samples, endpoint=False)
        offsets = [0.0]
        if self.ctx.transition == "phase-locked":
            e = 2.0 * math.pi / period * float(d.clock_offset_s or 0.0)
            offsets = [-e, 0.0, e]
        rows = []
        for off in offsets:
            # boat k's clock off by ``off`` for the boats of odd index: every pair sees 0 and +-off
            shift = np.where(np.arange(lat.n) % 2 == 1, off, 0.0)
            rows.append(phi0[None, :] + amp[None, :] * np.cos(th[:, None] + phase[None, :] + shift[None, :]))
        v = self._contact(lat, np.concatenate(rows), "cycle", j, verdict)
        if v is not None:
            return v
        # the jump from the previous boundary: both motors at the slew rate, motor b up to the skew late or early
        end = phi0 + amp * np.cos(phase)
        rate, sigma = d.slew_rate, float(d.start_skew_s or 0.0)
        if self.ctx.transition not in ("phase-locked", "equal-speed"):
            s = np.linspace(0.0, 1.0, self.jump_samples)
            pts = prev[None, :] + s[:, None] * (end - prev)[None, :]
            return self._contact(lat, pts, "jump", j, verdict)
        dv = end - prev
        paths = []
        for tb in ((-sigma, 0.0, sigma) if self.ctx.transition == "phase-locked" else (0.0,)):
            lag = np.where(np.arange(lat.n) % 2 == 1, tb, 0.0)
            t_end = max(0.0, tb) + float(np.max(np.abs(dv))) / rate
            tt = np.linspace(min(0.0, tb), t_end, self.jump_samples)
            u = np.clip(rate * (tt[:, None] - lag[None, :]), 0.0, np.abs(dv)[None, :])
            paths.append(prev[None, :] + np.sign(dv)[None, :] * u)
        return self._contact(lat, np.concatenate(paths), "jump", j, verdict)

    def _contact(self, lat, pts, what, j, verdict):
        """A violation if a sampled joint state (rows of ``pts``, one angle per boat) puts a pair in contact."""
        from ...kernel.reference import reference_clearance, reference_error_bound

        d, margin = self.ctx.design, self.ctx.margin
        idx = {b: k for k, b in enumerate(lat.ids)}
        thr = margin - self.eps - 1e-9
        for kind, a, b in lat.pairs_within((2.0 * d.r_max + margin) * (1.0 + 1e-9)):
            ia, ib = idx[a], idx[b]
            c = np.asarray(self.clearance(d, kind, pts[:, ia], pts[:, ib]))
            k = int(np.argmin(c))
            if c[k] >= thr:
                continue
            pa, pb = float(pts[k, ia]), float(pts[k, ib])
            ref = reference_clearance(d, kind, pa, pb, n=_REF_VERTICES)
            if ref >= margin - reference_error_bound(d, _REF_VERTICES):
                continue  # not confirmed by the reference
            where = "trajectory" if what == "trajectory" else f"command {j} ({verdict!r}), {what}"
            return Violation(
                "general-emitted-collision" if what != "trajectory" else "general-trajectory-collision",
                f"{where}: boats {a} and {b} ({kind}) reach clearance {ref * 1e3:.3f} mm (shapely) at "
                f"(phi_a, phi_b) = ({pa:.6f}, {pb:.6f}) rad; margin {margin!r} m",
                float(margin - ref), "m",
                {"command": j, "verdict": verdict, "pair": [kind, a, b], "phi_rad": [pa, pb],
                 "reference_clearance_m": ref, "during": what})
        return None
