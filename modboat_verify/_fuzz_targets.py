"""The built-in fuzz targets (allocation, kernel, guard, controller); see :mod:`modboat_verify.fuzz`."""

from __future__ import annotations

import math

import numpy as np

from . import fuzz as _f
from .fuzz import Invalid, Target, Violation, register_target

__all__ = ["AllocationTarget", "KernelTarget", "GuardTarget", "ControllerTarget"]


# ====================================================================== allocation
class AllocationTarget(Target):
    """``allocate(lattice, wrench)``: ``P f = b``, one sign per column, bitwise-equal column forces."""

    name = "allocation"
    description = "P f = b, column sign sharing (claim A in floats), equal column forces"
    batch_size = 256

    def __init__(self, ctx):
        super().__init__(ctx)
        from .allocation import allocate

        self.allocate = ctx.hook("allocate", allocate)
        d = ctx.design
        self.f_max = d.thrust_slope * (d.amplitude_max - d.amplitude_deadzone)
        self._pool: list = []

    # -- drawing
    def _pool_lattices(self, rng):
        if not self._pool or rng.random() < 0.02:
            self._pool = []
            for _ in range(32):
                n = int(rng.integers(2, self.ctx.max_boats + 1))
                cells = _f._random_cells(rng, n)
                self._pool.append((cells, _f._lattice(cells, self.ctx.design)))
        return self._pool

    def _wrench(self, rng, lat):
        x = [float(v) for v in lat.x]
        n = float(lat.n)
        fr = 1.5 * lat.n * self.f_max
        arm = float(np.sum(np.abs(lat.x))) or lat.pitch
        tr = 1.5 * arm * self.f_max
        kind = rng.random()
        if kind < 0.45:
            # A column's force set to zero, computed naively the way a user would (rounding left in).
            xc = x[int(rng.integers(lat.n))]
            c = float(rng.uniform(1e-6, 1.0)) * (1.0 if rng.random() < 0.5 else -1.0) * self.f_max / lat.pitch
            a = -c * xc
            sx = sum(x)
            sxx = sum(v * v for v in x)
            return [n * a + sx * c, sx * a + sxx * c]
        if kind < 0.55:
            specials = [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (5e-324, 0.0), (0.0, -5e-324), (self.f_max, 0.0),
                        (-self.f_max, 0.0), (0.0, 0.1 * self.f_max), (1e-300, -1e-300)]
            return list(specials[int(rng.integers(len(specials)))])
        if kind < 0.7:
            # Pure torque about a boat: f_i = 0 exactly for x_i = x_c in exact arithmetic.
            return [float(rng.uniform(-fr, fr)) * 1e-3, float(rng.uniform(-tr, tr))]
        return [float(rng.uniform(-fr, fr)), float(rng.uniform(-tr, tr))]

    def draw(self, rng):
        pool = self._pool_lattices(rng)
        cells, lat = pool[int(rng.integers(len(pool)))]
        return {"cells": cells, "wrench": self._wrench(rng, lat)}

    def strategy(self):
        from hypothesis import strategies as st

        from .strategies import lattices, wrenches

        def pack(lat):
            cells = [[int(c), int(r)] for c, r in lat.cells]
            return wrenches(lat, design=self.ctx.design).map(lambda w: {"cells": cells, "wrench": [float(v) for v in w]})

        return lattices(min_boats=2, max_boats=self.ctx.max_boats, min_columns=2, design=self.ctx.design).flatmap(pack)

    def shrink_candidates(self, example):
        for cells in _f._drop_cell_candidates(example["cells"]):
            yield {**example, "cells": cells}

    # -- checking
    def check(self, example):
        lat = _f._lattice(example["cells"], self.ctx.design)
        if lat.width_x < 2:
            raise Invalid("one column wide")
        w = example["wrench"]
        if not (isinstance(w, list) and len(w) == 2 and all(isinstance(v, (int, float)) for v in w)):
            raise Invalid(f"wrench={w!r}")
        b = np.array([float(w[0]), float(w[1])])
        if not np.all(np.isfinite(b)):
            raise Invalid("non-finite wrench")
        try:
            f = np.asarray(self.allocate(lat, b), dtype=float)
        except ValueError as exc:
            if "too large" in str(exc):
                raise Invalid(str(exc)) from None
            return Violation("allocation-raised", f"allocate raised {_f._err_text(exc)} for a finite wrench", 1.0,
                             "count", {"wrench": w})
        if f.shape != (lat.n,) or not np.all(np.isfinite(f)):
            return Violation("allocation-shape", f"allocate returned {f.tolist()!r} for {lat.n} boats", 1.0, "count",
                             {"forces_n": f.tolist()})
        # Claim A: a column's boats on one side of zero (centreline 0 iff f >= 0, as the controller decides).
        for col in lat.columns:
            idx = [lat.index_of(bid) for bid in col]
            fc = f[idx]
            fwd = fc >= 0.0
            if fwd.any() and not fwd.all():
                spread = float(fc.max() - fc.min())
                return Violation(
                    "column-sign-sharing",
                    f"boats {list(col)} of one column get forces {fc.tolist()!r} N of opposite signs "
                    f"(one swims forward, one in reverse)",
                    spread, "N", {"column": list(col), "forces_n": fc.tolist()},
                )
        # P f = b to rounding.
        x = np.asarray(lat.x, dtype=float)
        pf = np.array([math.fsum(f.tolist()), math.fsum((x * f).tolist())])
        scale = np.array([np.sum(np.abs(f)), np.sum(np.abs(x * f))]) + np.abs(b)
        res = np.abs(pf - b)
        tol = 1e-12 * scale + 1e-300
        if np.any(res > tol):
            k = int(np.argmax(res / tol))
            return Violation(
                "P-f-equals-b",
                f"P f = {pf.tolist()!r} differs from b = {b.tolist()!r} by {res.tolist()!r} (tolerance {tol.tolist()!r})",
                float(res[k]), "N" if k == 0 else "N m", {"pf": pf.tolist(), "b": b.tolist(), "forces_n": f.tolist()},
            )
        for col in lat.columns:
            idx = [lat.index_of(bid) for bid in col]
            bits = {np.float64(v).tobytes() for v in f[idx]}
            if len(bits) > 1:
                fc = f[idx]
                return Violation(
                    "column-force-equality",
                    f"boats {list(col)} of one column (equal x) get different forces {fc.tolist()!r} N",
                    float(fc.max() - fc.min()), "N", {"column": list(col), "forces_n": fc.tolist()},
                )
        return None


# ====================================================================== kernel
_PAIR_KINDS = ("vertical", "horizontal", "diagonal-right", "diagonal-left")
_REF_VERTICES = 720


def _random_tail(rng: np.random.Generator, r_t: float) -> dict:
    """A valid [tail] section, often near the diagonal bound r_max = sqrt(2) r_t (mirrors strategies.designs)."""
    near = [0.0, -1e-6, 1e-6, -1e-3, 1e-3, -0.02, 0.02, -0.1, 0.1]
    if rng.random() < 0.5:
        theta_w = float(rng.uniform(0.15, math.pi))
        slope = math.pi / theta_w - 1.0
        cap = min(0.9 * r_t / slope if slope > 0 else 0.8 * r_t, 0.8 * r_t)
        if rng.random() < 0.5:
            r_p = (math.sqrt(2.0) - 1.0) * r_t * (1.0 + near[int(rng.integers(len(near)))])
            r_p = min(max(r_p, 0.0), cap)
        else:
            r_p = float(rng.uniform(0.0, cap))
        return {"profile": "tent", "r_t": r_t, "r_p": r_p, "theta_w": theta_w}
    n = int(rng.integers(2, 8))
    d = np.sort(rng.uniform(-math.pi + 1e-3, math.pi - 1e-3, n))
    keep = [float(d[0])]
    for v in d[1:]:
        if v - keep[-1] >= 1e-2:
            keep.append(float(v))
    if len(keep) < 2:
        keep = [-1.0, 1.0]
    r = rng.uniform(0.3, 1.35, len(keep)) * r_t
    if rng.random() < 0.5:
        r *= math.sqrt(2.0) * r_t * (1.0 + near[int(rng.integers(len(near)))]) / r.max()
    return {"profile": "piecewise-linear", "r_t": r_t, "knots": [[a, float(b)] for a, b in zip(keep, r)]}


class KernelTarget(Target):
    """Clearance kernel vs the shapely reference, and the swap and rotation relations."""

    name = "kernel"
    description = "kernel vs shapely reference; swap and rotation metamorphic relations"
    batch_size = 512

    def __init__(self, ctx):
        super().__init__(ctx)
        from .clearance import signed_clearance

        self.clearance = ctx.hook("clearance", signed_clearance)
        self._designs: dict = {}
        self.reference_fraction = 0.004

    def _design(self, tail):
        from .design import TailDesign
        from .errors import DesignError

        key = _f._canonical(tail)
        d = self._designs.get(key)
        if d is None:
            if tail == "paper":
                d = self.ctx.design
            else:
                sections = self.ctx.design.to_sections()
                sections["tail"] = tail
                try:
                    d = TailDesign.from_dict(sections, name="fuzz")
                except (DesignError, TypeError, ValueError) as exc:
                    raise Invalid(str(exc)) from None
            if len(self._designs) > 256:
                self._designs.clear()
            self._designs[key] = d
        return d

    def draw_batch(self, rng, n):
        tail = "paper" if rng.random() < 0.5 else _random_tail(rng, self.ctx.design.r_t)
        try:
            design = self._design(tail)
        except Invalid:
            tail, design = "paper", self.ctx.design
        pairs = [_PAIR_KINDS[int(k)] for k in rng.integers(0, 4, n)]
        a = rng.uniform(-math.pi, math.pi, n)
        b = rng.uniform(-math.pi, math.pi, n)
        theta = rng.uniform(-math.pi, math.pi, n)
        oracle = np.where(rng.random(n) < self.reference_fraction, "reference", "metamorphic")
        # Half of the reference points sit on the contact boundary: bisect from a clear to a touching point.
        for i in np.nonzero(oracle == "reference")[0]:
            if rng.random() < 0.5:
                a[i], b[i] = self._boundary_point(design, pairs[i], rng)
        return [
            {"tail": tail, "pair": pairs[i], "phi_a": float(a[i]), "phi_b": float(b[i]), "theta": float(theta[i]),
             "oracle": str(oracle[i])}
            for i in range(n)
        ]

    def _boundary_point(self, design, pair, rng):
        from .clearance import pair_offset

        off = pair_offset(design, pair)
        pts = rng.uniform(-math.pi, math.pi, (64, 2))
        c = np.asarray(self.clearance(design, off, pts[:, 0], pts[:, 1]), dtype=float)
        if not ((c > 0).any() and (c <= 0).any()):
            return float(pts[0, 0]), float(pts[0, 1])
        p, q = pts[np.argmax(c > 0)], pts[np.argmax(c <= 0)]
        for _ in range(40):
            m = 0.5 * (p + q)
            if float(self.clearance(design, off, m[0], m[1])) > 0:
                p = m
            else:
                q = m
        return float(p[0]), float(p[1])

    def strategy(self):
        from hypothesis import strategies as st

        # The campaign's own design only: every new outline costs a polygon table (~70 ms), which
        # the random search amortises over a batch and Hypothesis could not.
        finite = {"allow_nan": False, "allow_infinity": False}
        ang = st.floats(-math.pi, math.pi, **finite)
        return st.builds(
            lambda p, a, b, t: {"tail": "paper", "pair": p, "phi_a": a, "phi_b": b, "theta": t, "oracle": "reference"},
            st.sampled_from(_PAIR_KINDS), ang, ang, ang,
        )

    def shrink_candidates(self, example):
        if example.get("tail") != "paper":
            yield {**example, "tail": "paper"}

    def simpler_values(self, path, value):
        if path and path[0] == "tail":
            return []  # keep the outline; a simpler outline is a different example
        return None

    def _parse(self, ex):
        try:
            pair = ex["pair"]
            a, b, t = float(ex["phi_a"]), float(ex["phi_b"]), float(ex["theta"])
            oracle = ex["oracle"]
        except (KeyError, TypeError, ValueError):
            raise Invalid(f"example={ex!r}") from None
        if pair not in _PAIR_KINDS or oracle not in ("reference", "metamorphic"):
            raise Invalid(f"pair={pair!r}, oracle={oracle!r}")
        if not all(math.isfinite(v) for v in (a, b, t)):
            raise Invalid("non-finite angle")
        return self._design(ex["tail"]), pair, a, b, t, oracle

    def check_batch(self, examples):
        from .clearance import kernel_error_bound, pair_offset

        out: list = [None] * len(examples)
        groups: dict = {}
        parsed = []
        for i, ex in enumerate(examples):
            try:
                p = self._parse(ex)
            except Invalid:
                parsed.append(None)
                continue
            parsed.append(p)
            groups.setdefault((id(p[0]), p[1]), []).append(i)
        for (_, pair), idx in groups.items():
            design = parsed[idx[0]][0]
            dx, dy = pair_offset(design, pair)
            a = np.array([parsed[i][2] for i in idx])
            b = np.array([parsed[i][3] for i in idx])
            t = np.array([parsed[i][4] for i in idx])
            eps = kernel_error_bound(design)
            base = np.asarray(self.clearance(design, (dx, dy), a, b), dtype=float)
            swap = np.asarray(self.clearance(design, (-dx, -dy), b, a), dtype=float)
            res = self._metamorphic(design, (dx, dy), a, b, t, base, swap, eps)
            for j, i in enumerate(idx):
                out[i] = res[j]
                if out[i] is None and parsed[i][5] == "reference":
                    out[i] = self._reference(design, pair, float(a[j]), float(b[j]), float(base[j]), eps)
        return out

    def _metamorphic(self, design, off, a, b, t, base, swap, eps):
        dx, dy = off
        res: list = [None] * len(a)
        tol = eps + 1e-9
        bad = np.abs(base - swap) > tol
        # Rotation: a per-example offset, evaluated one by one (the offset is a scalar argument).
        for j in range(len(a)):
            if bad[j]:
                res[j] = Violation(
                    "swap-symmetry",
                    f"clearance at (phi_a, phi_b) = ({float(a[j])!r}, {float(b[j])!r}) is {float(base[j])!r} m but "
                    f"swapping the boats (offset mirrored) gives {float(swap[j])!r} m",
                    float(abs(base[j] - swap[j]) - tol), "m",
                    {"clearance_m": float(base[j]), "swapped_m": float(swap[j]), "tolerance_m": tol},
                )
        # Group rotation checks into one call each: turn offset by theta, both angles by theta.
        c, s = np.cos(t), np.sin(t)
        rx, ry = c * dx - s * dy, s * dx + c * dy
        for j in range(len(a)):
            if res[j] is not None:
                continue
            rot = float(self.clearance(design, (float(rx[j]), float(ry[j])), a[j] + t[j], b[j] + t[j]))
            if abs(rot - base[j]) > tol:
                res[j] = Violation(
                    "rotation-invariance",
                    f"clearance at ({float(a[j])!r}, {float(b[j])!r}) is {float(base[j])!r} m but turning both "
                    f"boats and the offset by {float(t[j])!r} rad gives {rot!r} m",
                    float(abs(rot - base[j]) - tol), "m",
                    {"clearance_m": float(base[j]), "rotated_m": rot, "tolerance_m": tol},
                )
        return res

    def _reference(self, design, pair, a, b, k, eps):
        from .reference import reference_clearance, reference_error_bound

        r = reference_clearance(design, pair, float(a), float(b), n=_REF_VERTICES)
        rerr = reference_error_bound(design, _REF_VERTICES)
        tol = eps + rerr + 1e-9
        if k > tol and r < -tol or k < -tol and r > tol:
            return Violation(
                "kernel-vs-reference-sign",
                f"kernel clearance {k!r} m and shapely reference {r!r} m disagree about contact at "
                f"(phi_a, phi_b) = ({a!r}, {b!r}) rad ({pair})",
                float(min(abs(k), abs(r)) - tol), "m", {"kernel_m": k, "reference_m": r, "tolerance_m": tol},
            )
        if k > 0 and r > 0 and abs(k - r) > tol:
            return Violation(
                "kernel-vs-reference-distance",
                f"kernel clearance {k!r} m differs from the shapely reference {r!r} m by more than the error "
                f"bounds ({tol!r} m) at ({a!r}, {b!r}) rad ({pair})",
                float(abs(k - r) - tol), "m", {"kernel_m": k, "reference_m": r, "tolerance_m": tol},
            )
        return None

    def check(self, example):
        return self.check_batch([example])[0]


# ====================================================================== controller
class ControllerTarget(Target):
    """The collective controller: every command parses as a valid CycleCommand; columns share phi0."""

    name = "controller"
    description = "controller commands parse as valid CycleCommands; one centreline per column"
    batch_size = 16

    def __init__(self, ctx):
        super().__init__(ctx)
        from .controller import CollectiveController

        self.factory = ctx.hook("controller_factory", lambda lat, design: CollectiveController(lat, design))

    def draw(self, rng):
        n = int(rng.integers(2, self.ctx.max_boats + 1))
        cells = _f._random_cells(rng, n)
        steps = int(rng.integers(1, 12))
        sp, obs = [], []
        v = float(rng.uniform(-0.3, 0.3))
        th = float(rng.uniform(-math.pi, math.pi))
        for _ in range(steps):
            r = rng.random()
            if r < 0.2:
                v = -v
            elif r < 0.4:
                v = float(rng.choice([0.0, 0.3, -0.3, float(rng.uniform(-0.3, 0.3))]))
            elif r < 0.55:
                th = float(rng.choice([math.pi, -math.pi, 0.0, float(rng.uniform(-math.pi, math.pi))]))
            vv = None if rng.random() < 0.1 else v
            tt = None if rng.random() < 0.1 else th
            if vv is None and tt is None:
                vv = v
            sp.append([vv, tt])
            obs.append([float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-math.pi, math.pi)),
                        float(rng.uniform(-1.5, 1.5))])
        return {"cells": cells, "setpoints": sp, "observations": obs}

    def strategy(self):
        from hypothesis import strategies as st

        from .strategies import lattices, setpoints

        finite = {"allow_nan": False, "allow_infinity": False}
        ob = st.lists(st.tuples(st.floats(-0.3, 0.3, **finite), st.floats(-math.pi, math.pi, **finite),
                                st.floats(-1.5, 1.5, **finite)), min_size=12, max_size=12)
        return st.builds(
            lambda lat, sps, obs: {
                "cells": [[int(c), int(r)] for c, r in lat.cells],
                "setpoints": [[s.v_d, s.theta_des] for s in sps],
                "observations": [list(o) for o in obs[: len(sps)]],
            },
            lattices(min_boats=2, max_boats=self.ctx.max_boats, min_columns=2, design=self.ctx.design),
            setpoints(max_length=12), ob,
        )

    def shrink_candidates(self, example):
        for cells in _f._drop_cell_candidates(example["cells"]):
            yield {**example, "cells": cells}
        n = len(example["setpoints"])
        for i in range(n):  # one cycle fewer: drop a setpoint and its observation together
            yield {**example, "setpoints": example["setpoints"][:i] + example["setpoints"][i + 1:],
                   "observations": example["observations"][:i] + example["observations"][i + 1:]}

    def check(self, example):
        from .command import CycleCommand
        from .controller import Observation, Setpoint
        from .errors import CommandError

        lat = _f._lattice(example["cells"], self.ctx.design)
        if lat.width_x < 2:
            raise Invalid("one column wide")
        sps, obs = example["setpoints"], example["observations"]
        if not isinstance(sps, list) or not isinstance(obs, list) or len(sps) != len(obs) or not sps:
            raise Invalid("setpoints and observations must be equal, non-empty lists")
        try:
            ctl = self.factory(lat, self.ctx.design)
            seq = [(Setpoint(*s), Observation(o[0], o[1], o[2], j * self.ctx.design.period_s))
                   for j, (s, o) in enumerate(zip(sps, obs))]
        except (TypeError, ValueError, IndexError) as exc:
            raise Invalid(str(exc)) from None
        for j, (s, o) in enumerate(seq):
            try:
                cmd = ctl.step(o, s)
            except Exception as exc:  # noqa: BLE001 - any exception on finite, plausible input is a finding
                return Violation("controller-raised", f"cycle {j}: the controller raised {_f._err_text(exc)}",
                                 1.0, "count", {"cycle": j})
            if not isinstance(cmd, CycleCommand):
                return Violation("command-type", f"cycle {j}: the controller returned {type(cmd).__name__}, not a "
                                 "CycleCommand", 1.0, "count", {"cycle": j})
            try:
                parsed = CycleCommand.from_dict(cmd.to_dict(), design=self.ctx.design, lattice=lat)
            except CommandError as exc:
                over = max((b.amplitude - self.ctx.design.amplitude_max for b in cmd.boats), default=0.0)
                return Violation("command-invalid", f"cycle {j}: the controller's command does not parse: {exc}",
                                 float(over) if over > 0 else 1.0, "rad" if over > 0 else "count",
                                 {"cycle": j, "command": cmd.to_dict()})
            phi = {b.id: b.phi0 for b in parsed.boats}
            for col in lat.columns:
                vals = {phi[b] for b in col}
                if len(vals) > 1:
                    return Violation("column-centreline", f"cycle {j}: boats {list(col)} of one column get "
                                     f"centrelines {[phi[b] for b in col]!r} rad", 1.0, "count",
                                     {"cycle": j, "column": list(col), "command": cmd.to_dict()})
        return None


# ====================================================================== guard
def _fresh_guard(lattice, design, *, margin, transition):
    from .guard import Guard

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
        from .clearance import kernel_error_bound, signed_clearance

        self.factory = ctx.hook("guard_factory", _default_guard_factory)
        self.fresh_factory = ctx.hooks.get("guard_factory", _fresh_guard)
        self._pool: list = []
        if "guard_factory" not in ctx.hooks:
            import importlib

            importlib.import_module(".guard", __package__)  # ImportError: skipped by the campaign
        self.clearance = signed_clearance  # the oracle: kernel samples, each collision confirmed by shapely
        self.eps = kernel_error_bound(ctx.design)

    def prepare(self):
        from .lattice import Lattice

        # Builds (or loads) the checker's fields and the guard's cell table, shared by later guards.
        lat = Lattice.from_cells([(0, 0), (1, 0), (0, 1), (1, 1)], design=self.ctx.design)
        self.factory(lat, self.ctx.design, margin=self.ctx.margin, transition=self.ctx.transition)
        # The first lattice pool and its guards, from a generator of its own (seeded like the search).
        rng = _f._target_rng(self.ctx.seed, "guard-pool")
        self._pool = [_f._random_cells(rng, int(rng.integers(2, self.ctx.max_boats + 1))) for _ in range(24)]
        for cells in self._pool:
            self.factory(_f._lattice(cells, self.ctx.design), self.ctx.design, margin=self.ctx.margin,
                         transition=self.ctx.transition)

    # -- drawing
    def draw(self, rng):
        d = self.ctx.design
        # A pool of lattices, renewed now and then: a guard per new lattice costs a checker (~3-80 ms).
        if not self._pool:
            self._pool = [_f._random_cells(rng, int(rng.integers(2, self.ctx.max_boats + 1))) for _ in range(24)]
        elif rng.random() < 0.01:
            self._pool[int(rng.integers(len(self._pool)))] = _f._random_cells(
                rng, int(rng.integers(2, self.ctx.max_boats + 1)))
        cells = self._pool[int(rng.integers(len(self._pool)))]
        lat = _f._lattice(cells, d)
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

        from .strategies import commands, lattices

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
            cands = _f._generic_simpler(value)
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
                lat = _f._lattice(ex["cells"], self.ctx.design)
                cmds = self._commands(ex, lat)
            except (Invalid, KeyError, TypeError):
                continue
            try:
                decisions = self._run(lat, cmds)
            except Exception as exc:  # noqa: BLE001 - the guard must answer, never raise, on any input
                out[i] = Violation("guard-raised", f"the guard raised {_f._err_text(exc)}", 1.0, "count", {})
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
        from .command import CycleCommand
        from .errors import CommandError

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
            return Violation("guard-nondeterministic", f"the same episode raised {_f._err_text(again)} on a re-run",
                             1.0, "count", {})
        for j, ((_, _, d1), (_, _, d2)) in enumerate(zip(first, again)):
            c1 = getattr(d1, "command", None)
            c2 = getattr(d2, "command", None)
            c1 = c1.to_dict() if hasattr(c1, "to_dict") else c1
            c2 = c2.to_dict() if hasattr(c2, "to_dict") else c2
            if d1.verdict != d2.verdict or _f._canonical(c1) != _f._canonical(c2):
                return Violation("guard-nondeterministic", f"cycle {j}: the same state and input gave "
                                 f"{d1.verdict!r} then {d2.verdict!r}", 1.0, "count", {"cycle": j})
        return None

    def _regions(self, lat, emitted):
        """Sample points per (pair kind) for the cycles and the jumps of one episode."""
        from .checker import cycle_region, transition_region
        from .waveform import boundary_angles

        idx = {b: k for k, b in enumerate(lat.ids)}
        pairs = [(kind, idx[a], idx[b]) for kind, a, b in lat.pairs()]
        diag_ok = 2.0 * math.sqrt(2.0) * self.ctx.design.r_t - 2.0 * self.ctx.design.r_max > self.ctx.margin
        if diag_ok:
            pairs = [p for p in pairs if not p[0].startswith("diagonal")]
        s = np.linspace(0.0, 1.0, self.segment_samples)
        g = np.linspace(0.0, 1.0, self.rectangle_samples)
        gx, gy = (v.ravel() for v in np.meshgrid(g, g))
        prev = np.zeros(lat.n)  # at rest on phi = 0 before the first cycle (SPEC §6)
        samples = []  # (cycle j, what, kind, pts (m,2), ia, ib)
        for j, verdict, cmd in emitted:
            ph, am = cmd.phi0, cmd.amplitudes
            bnd = boundary_angles(cmd)
            for kind, ia, ib in pairs:
                seg = cycle_region(ph[ia], am[ia], ph[ib], am[ib])
                pts = seg[0] + s[:, None] * (seg[1] - seg[0])
                samples.append((j, verdict, "cycle", kind, pts, (ia, ib)))
                tr = transition_region((prev[ia], prev[ib]), (bnd[ia], bnd[ib]), self.ctx.transition)
                if len(tr) == 2:
                    pts = tr[0] + s[:, None] * (tr[1] - tr[0])
                else:
                    lo, hi = tr[0], tr[2]
                    pts = np.column_stack([lo[0] + gx * (hi[0] - lo[0]), lo[1] + gy * (hi[1] - lo[1])])
                samples.append((j, verdict, "transition", kind, pts, (ia, ib)))
            prev = bnd
        return samples

    def _geometry(self, work, out):
        from .reference import reference_clearance, reference_error_bound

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


register_target("allocation", AllocationTarget, description=AllocationTarget.description)
register_target("kernel", KernelTarget, description=KernelTarget.description)
register_target("guard", GuardTarget, description=GuardTarget.description)
register_target("controller", ControllerTarget, description=ControllerTarget.description)
