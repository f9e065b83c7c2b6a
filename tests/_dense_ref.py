"""Test helper: the dense shapely reference for general waveforms (the true outline built from the design's
knots, turned to the waveform's angles at dense instants, measured by shapely; never the code under test)."""

from __future__ import annotations

import math

import numpy as np
import shapely

from modboat_verify import TailDesign

DESIGN = TailDesign.modboat()
P = DESIGN.pitch
OFFSETS = {"vertical": (0.0, -P), "horizontal": (P, 0.0)}  # the second boat's centre from the first's
REF_TOL = 5e-6  # m: the dense polygons' chord error (inscribed outlines) and the sampling, with room
N_VERTS = 720


def _outline_xy(phi, centre):
    """(m, n, 2) vertices of the true outline at each angle of ``phi``: r(delta) linear between knots."""
    d = np.array([k[0] for k in DESIGN.knots] + [DESIGN.knots[0][0] + 2 * math.pi])
    r = np.array([k[1] for k in DESIGN.knots] + [DESIGN.knots[0][1]])
    delta = np.unique(np.r_[np.linspace(-math.pi, math.pi, N_VERTS, endpoint=False),
                            [k[0] for k in DESIGN.knots if k[0] < math.pi]])
    rr = np.interp(d[0] + np.mod(delta - d[0], 2 * math.pi), d, r)
    th = delta[None, :] + np.asarray(phi)[:, None] - math.pi / 2
    return np.stack([centre[0] + rr * np.cos(th), centre[1] + rr * np.sin(th)], axis=-1)


def reference_distances(kind, phi_a, phi_b):
    """Shapely distance (0 when touching or overlapping) of the pair at each ``(phi_a[k], phi_b[k])``."""
    pa = shapely.polygons(_outline_xy(phi_a, (0.0, 0.0)))
    pb = shapely.polygons(_outline_xy(phi_b, OFFSETS[kind]))
    return shapely.distance(pa, pb)


def reference_curve(kind, wa, wb, n=360, offsets=(0.0,)):
    """Least shapely distance along the cycle (and per ``theta`` shift of boat b), and where."""
    th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    best = (math.inf, math.nan)
    for s in offsets:
        a = wa[0] + wa[1] * np.cos(th + wa[2])
        b = wb[0] + wb[1] * np.cos(th + s + wb[2])
        dist = reference_distances(kind, a, b)
        k = int(np.argmin(dist))
        if dist[k] < best[0]:
            best = (float(dist[k]), float(th[k]))
    return best
