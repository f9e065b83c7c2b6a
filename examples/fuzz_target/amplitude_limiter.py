"""A custom fuzz target: a lab's own amplitude limiter, fuzzed with modboat-verify's campaign engine.

The limiter below is the lab's code under test: it scales a raft's amplitudes
so that no boat exceeds the design's cap ``A_max``.  It has a planted slip
(it compares with ``>`` after rounding to 3 decimals, so an amplitude a hair
above ``A_max`` passes), and the campaign finds it, shrunk.

Run it (from this folder)::

    modboat-verify fuzz --plugin amplitude_limiter --target limiter --seconds 2 --seed 1 --out cx

Exit 1 with one counterexample; the replay command it prints carries the
``--plugin`` the target needs::

    modboat-verify replay --plugin amplitude_limiter cx/limiter-amplitude-above-cap-....json
"""

from __future__ import annotations

import numpy as np

from modboat_verify import register_target
from modboat_verify.testing.campaign import Context, Target, Violation

__all__ = ["limit_amplitudes", "LimiterTarget"]


def limit_amplitudes(amplitudes: list[float], a_max: float) -> list[float]:
    """The lab's limiter: scale all amplitudes (rad) by one factor so that none exceeds ``a_max`` (rad)."""
    peak = max(amplitudes, default=0.0)
    if round(peak, 3) > a_max:  # the planted slip: rounding lets amplitudes just above the cap through
        return [a * a_max / peak for a in amplitudes]
    return list(amplitudes)


class LimiterTarget(Target):
    """Random amplitude lists, some near the cap; the property: every limited amplitude is in [0, A_max]."""

    name = "limiter"
    description = "the lab's amplitude limiter keeps every amplitude within [0, A_max]"

    def __init__(self, ctx: Context):
        super().__init__(ctx)
        self.a_max = ctx.design.amplitude_max  # rad

    def draw(self, rng: np.random.Generator) -> dict:
        n = int(rng.integers(1, 6))
        near = self.a_max + rng.normal(0.0, 1e-3, n)  # amplitudes just around the cap find the slip
        wide = rng.uniform(0.0, 2.0 * self.a_max, n)
        return {"amplitudes_rad": [float(v) for v in np.where(rng.random(n) < 0.5, near, wide)]}

    def check(self, example: dict) -> Violation | None:
        out = limit_amplitudes(example["amplitudes_rad"], self.a_max)
        over = max(out, default=0.0) - self.a_max
        if over > 0.0:
            return Violation("amplitude-above-cap", f"the limiter let {max(out)!r} rad through, above "
                             f"A_max = {self.a_max!r} rad", over, "rad")
        return None


register_target("limiter", LimiterTarget, description=LimiterTarget.description)
