"""Compiled probes of the sweep's hash index (open addressing, linear probing): one loop per batch, no Python per row.

The table is two arrays, ``keys`` (uint64 hashes) and ``slots`` (int64, -1
for an empty cell), of a power-of-two size kept at most half full by the
caller (:class:`modboat_verify.proof.configurations._HashIndex`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["hash_get", "hash_insert", "hash_get_rows"]


@njit(cache=True)
def hash_get(keys, slots, mask, h, out):
    """``out[i]`` = the slot stored for hash ``h[i]``, -1 where none is."""
    for i in range(len(h)):
        pos = h[i] & mask
        while True:
            s = slots[pos]
            if s < 0:
                out[i] = -1
                break
            if keys[pos] == h[i]:
                out[i] = s
                break
            pos = (pos + np.uint64(1)) & mask


@njit(cache=True)
def hash_insert(keys, slots, mask, h, new_slots):
    """Store ``new_slots[i]`` under ``h[i]`` (hashes not stored before, distinct among themselves)."""
    for i in range(len(h)):
        pos = h[i] & mask
        while slots[pos] >= 0:
            pos = (pos + np.uint64(1)) & mask
        keys[pos] = h[i]
        slots[pos] = new_slots[i]


@njit(cache=True)
def hash_get_rows(keys, slots, mask, h, stored, rows, out):
    """As :func:`hash_get`, then the stored row compared with ``rows[i]``: -2 where they differ (a collision)."""
    w = rows.shape[1]
    for i in range(len(h)):
        pos = h[i] & mask
        s = -1
        while True:
            c = slots[pos]
            if c < 0:
                break
            if keys[pos] == h[i]:
                s = c
                break
            pos = (pos + np.uint64(1)) & mask
        if s >= 0:
            for j in range(w):
                if stored[s, j] != rows[i, j]:
                    s = -2
                    break
        out[i] = s
