"""The ``kernel`` fuzz target: the numba clearance kernel against the shapely reference on random tails."""

from __future__ import annotations

import math

import numpy as np

from ..campaign import Invalid, Target, Violation
from ..shrink import _canonical

__all__ = ['KernelTarget']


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
        from ...kernel.clearance import signed_clearance

        self.clearance = ctx.hook("clearance", signed_clearance)
        self._designs: dict = {}
        self.reference_fraction = 0.004

    def _design(self, tail):
        from ...errors import DesignError
        from ...model.design import TailDesign

        key = _canonical(tail)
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
        from ...kernel.clearance import pair_offset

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
        from ...kernel.clearance import kernel_error_bound, pair_offset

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
        from ...kernel.reference import reference_clearance, reference_error_bound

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
