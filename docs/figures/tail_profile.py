"""Draw docs/figures/tail-profile.png: the tent profile r(delta) and the outline it gives.

Run from the repository root: ``python docs/figures/tail_profile.py``.
"""

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from modboat_verify.model.design import TailDesign  # noqa: E402

d = TailDesign.modboat()
delta = np.linspace(-math.pi, math.pi, 721)
r = d.radius(delta)
fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2), dpi=110)
a1.plot(delta, r * 1000, "k-")
a1.axhline(d.r_t * 1000, color="0.6", ls="--", lw=0.8)
for x in (-d.theta_w, d.theta_w):
    a1.axvline(x, color="tab:blue", ls=":", lw=1)
a1.annotate("r_t + r_p at the tip", (0, (d.r_t + d.r_p) * 1000), xytext=(0.5, 92), arrowprops={"arrowstyle": "->"})
a1.annotate("r_t at +-theta_w", (d.theta_w, d.r_t * 1000), xytext=(1.1, 80), arrowprops={"arrowstyle": "->"})
r_back = d.r_t + d.r_p * (1 - math.pi / d.theta_w)
a1.annotate("r_t + r_p (1 - pi/theta_w)\nopposite the tip: must be > 0", (math.pi, r_back * 1000),
            xytext=(0.6, 55), arrowprops={"arrowstyle": "->"})
a1.set_xlabel("delta, rad (angle from the tail tip, counter-clockwise)")
a1.set_ylabel("r(delta), mm")
a1.set_title("tent: r = r_t + r_p (1 - |delta| / theta_w), linear all the way round", fontsize=9)
a1.set_ylim(0, 100)
psi = -math.pi / 2  # phi = 0: the tip points rearward (-y)
th = psi + delta
a2.plot(r * np.cos(th) * 1000, r * np.sin(th) * 1000, "k-")
c = np.linspace(0, 2 * math.pi, 200)
a2.plot(d.r_t * np.cos(c) * 1000, d.r_t * np.sin(c) * 1000, color="0.6", ls="--", lw=0.8, label="top body, r_t")
for s in (-1, 1):
    a2.plot([0, d.r_t * math.cos(psi + s * d.theta_w) * 1000], [0, d.r_t * math.sin(psi + s * d.theta_w) * 1000],
            color="tab:blue", ls=":", lw=1)
a2.set_aspect("equal")
a2.set_xlabel("x, mm (starboard)")
a2.set_ylabel("y, mm (forward)")
a2.set_title(f"outline at phi = 0 (tip rearward); r_p = {d.r_p} m, theta_w = {d.theta_w} rad", fontsize=9)
a2.legend(fontsize=8, loc="upper right")
fig.tight_layout()
fig.savefig(Path(__file__).with_name("tail-profile.png"))
