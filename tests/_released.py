"""Test helper: a released command's angles as arrays in lattice order, for the reference oracles."""

from __future__ import annotations

import numpy as np


def released_angles(lattice, released):
    """``(idx, phi0, amp, lo, hi)``: boat id -> index, centrelines, amplitudes, and each cycle's two end angles."""
    idx = {b: i for i, b in enumerate(lattice.ids)}
    phi0 = np.zeros(lattice.n)
    amp = np.zeros(lattice.n)
    for b in released["boats"]:
        phi0[idx[b["id"]]] = b["phi0"]
        amp[idx[b["id"]]] = b["amplitude"]
    s = np.cos(phi0)
    return idx, phi0, amp, phi0 - amp * s, phi0 + amp * s
