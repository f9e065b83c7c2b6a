"""The compiled phase-locked bands (kernel/_bands_kernel.py) against transition_path, judged with shapely.

The polyomino sweep builds every phase-locked jump band with
``phase_locked_bands_many`` instead of ``transition_path``; the certificate
stays the same only if the two give the same vertices.  These tests hold
them to it vertex by vertex on random and edge-case jumps (axis moves,
diagonal moves, no move, float steps either side of multiples of pi/4,
zero and non-zero widths), check with shapely that the bands cover the
skewed path they stand for, and check that the sweep's batching (the memo
keyed by jump, 50 polyominoes a batch) gives the results of one
``sweep_configuration`` per polyomino.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Point
from shapely.ops import unary_union

from modboat_verify.kernel._bands_kernel import BAND_VERTICES, phase_locked_bands_many
from modboat_verify.kernel.bands import skew_widths
from modboat_verify.kernel.checker import PairChecker, equal_speed_corner, transition_path
from modboat_verify.model.design import TailDesign
from modboat_verify.model.lattice import Lattice, fixed_polyominoes
from modboat_verify.proof import configurations as conf

DESIGN = TailDesign.modboat()
BAND = skew_widths(DESIGN, DESIGN.start_skew_s or 0.0, DESIGN.clock_offset_s or 0.0)


def _compiled(jumps, band):
    j = np.asarray(jumps, dtype=float).reshape(-1, 4)
    out = np.empty((len(j), 2, BAND_VERTICES, 2))
    bad = phase_locked_bands_many(*(np.ascontiguousarray(j[:, c]) for c in range(4)), float(band[0]),
                                  float(band[1]), out)
    return out, bad


def _reference(jump, band):
    polys = transition_path(tuple(jump[:2]), tuple(jump[2:]), "phase-locked", band=band)
    out = np.empty((2, BAND_VERTICES, 2))
    for t, p in enumerate(polys):
        assert 1 <= len(p) <= BAND_VERTICES
        out[t, :len(p)] = p
        out[t, len(p):] = p[-1]
    return out


def _near(v):
    """Floats at and either side of v (a step or two)."""
    return st.sampled_from([v, math.nextafter(v, math.inf), math.nextafter(v, -math.inf),
                            math.nextafter(math.nextafter(v, math.inf), math.inf)])


_SPECIAL = [k * math.pi / 4 for k in range(-4, 5)] + [0.0, -0.0, 1.0, -1.0, 2.5, -2.5]
angle = st.one_of(
    st.floats(-3.2, 3.2, allow_nan=False, allow_infinity=False),
    st.sampled_from(_SPECIAL).flatmap(_near),
)


@st.composite
def jumps(draw):
    a0, b0 = draw(angle), draw(angle)
    shape = draw(st.sampled_from(["free", "axis-a", "axis-b", "diagonal", "anti-diagonal", "none", "tiny"]))
    if shape == "free":
        a1, b1 = draw(angle), draw(angle)
    elif shape == "axis-a":
        a1, b1 = draw(angle), b0
    elif shape == "axis-b":
        a1, b1 = a0, draw(angle)
    elif shape in ("diagonal", "anti-diagonal"):
        d = draw(st.floats(-2.0, 2.0, allow_nan=False))
        a1, b1 = a0 + d, b0 + (d if shape == "diagonal" else -d)
    elif shape == "none":
        a1, b1 = a0, b0
    else:
        a1 = math.nextafter(a0, math.inf)
        b1 = b0 + draw(st.sampled_from([0.0, 1e-15, -1e-15, 1e-9]))
    return (a0, b0, a1, b1)


widths = st.one_of(
    st.just(tuple(BAND)),
    st.just((0.0, 0.0)),
    st.tuples(st.floats(0.0, 0.3, allow_nan=False), st.floats(0.0, 0.05, allow_nan=False)).map(
        lambda w: (max(w), min(w))),
)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(jumps(), widths)
def test_compiled_bands_are_transition_paths_vertex_by_vertex(jump, band):
    got, bad = _compiled([jump], band)
    assert bad == -1
    ref = _reference(np.array(jump), band)
    # the same numbers, vertex by vertex (a zero's sign is the one difference allowed: the same number)
    assert np.array_equal(got[0], ref), (jump, band, got[0], ref)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(jumps(), st.sampled_from([tuple(BAND), (0.05, 0.01)]))
def test_compiled_bands_cover_the_skewed_path_judged_by_shapely(jump, band):
    """Every point of the equal-speed path shifted by up to the band's widths lies in the union of the bands."""
    got, _ = _compiled([jump], band)
    union = unary_union([MultiPoint([tuple(v) for v in got[0, t]]).convex_hull for t in range(2)])
    a0, b0, a1, b1 = jump
    ca, cb = equal_speed_corner((a0, b0), (a1, b1))
    long_w, short_w = band
    wa, wb = (short_w, long_w) if abs(a1 - a0) <= abs(b1 - b0) else (long_w, short_w)
    pts = []
    for s in np.linspace(0.0, 1.0, 41):
        for (x0, y0), (x1, y1) in (((a0, b0), (ca, cb)), ((ca, cb), (a1, b1))):
            x, y = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
            for sx in (-1.0, 0.0, 1.0):
                for sy in (-1.0, 0.0, 1.0):
                    pts.append((x + sx * wa, y + sy * wb))
    # the cover is cut to the jump's box grown by the short width: judge the points inside that box
    e = short_w
    box = (min(a0, a1) - e, min(b0, b1) - e, max(a0, a1) + e, max(b0, b1) + e)
    tol = 1e-9
    for x, y in pts:
        if box[0] <= x <= box[2] and box[1] <= y <= box[3]:
            assert union.distance(Point(x, y)) <= tol, (jump, band, (x, y))


def test_compiled_bands_match_on_many_random_jumps_and_a_planted_error_is_caught():
    rng = np.random.default_rng(26)
    j = rng.uniform(-3.0, 3.0, (1500, 4))
    j[::5, 2] = j[::5, 0]
    j[::7, 3] = j[::7, 1] + (j[::7, 2] - j[::7, 0])
    j[::11, 2:] = j[::11, :2]
    got, bad = _compiled(j, BAND)
    assert bad == -1
    ref = np.array([_reference(r, BAND) for r in j])
    assert np.array_equal(got, ref)
    # a band one part in 10^9 too narrow is a different polygon: the comparison sees it
    shrunk, _ = _compiled(j, (BAND[0] * (1 - 1e-9), BAND[1]))
    assert not np.array_equal(shrunk, ref)


def test_sweep_bands_of_a_configuration_are_transition_paths():
    """_phase_locked_bands (arrays of a real sweep's jumps) equals transition_path jump by jump."""
    lat = Lattice.from_file("square")
    rng = np.random.default_rng(3)
    pa, pb, qa, qb = (rng.choice([-1.2, 0.0, 0.7, 1.9, -2.2], size=(6, 3)) for _ in range(4))
    bands = conf._phase_locked_bands(DESIGN, pa, pb, qa, qb)
    assert bands.shape == (12, 3, BAND_VERTICES, 2)
    for r in range(6):
        for k in range(3):
            ref = _reference(np.array([pa[r, k], pb[r, k], qa[r, k], qb[r, k]]), BAND)
            assert np.array_equal(bands[2 * r, k], ref[0]) and np.array_equal(bands[2 * r + 1, k], ref[1])
    assert lat.n == 4


def _tasks(n, per, transition):
    cells = [[list(map(int, c)) for c in p] for p in fixed_polyominoes(n)]
    return [{"design": DESIGN.to_sections(), "name": DESIGN.name, "margin_m": 0.0,
             "settings": conf.POLYOMINO_SWEEP.to_dict(), "transition": transition, "cells": cells[i:i + per]}
            for i in range(0, len(cells), per)]


def test_phase_locked_memo_is_exact_when_every_hash_collides(monkeypatch):
    """Jumps memoised by their end points: a hash that sends every row to one value changes no result."""
    tasks = _tasks(4, 6, "phase-locked")
    conf._MEMOS.clear()
    honest = [json.dumps(conf.sweep_polyomino_chunk(t), sort_keys=True) for t in tasks]
    monkeypatch.setattr(conf, "_row_hashes", lambda rows: np.zeros(len(rows), dtype=np.uint64))
    conf._MEMOS.clear()
    colliding = [json.dumps(conf.sweep_polyomino_chunk(t), sort_keys=True) for t in tasks]
    conf._MEMOS.clear()
    assert colliding == honest


@pytest.mark.parametrize("transition", ["phase-locked", "equal-speed"])
def test_batched_chunk_is_one_sweep_per_polyomino(transition, monkeypatch):
    """The chunk (regions of many polyominoes in one batch, entries it will not keep left without a
    counterexample) gives the entries of one sweep_configuration per polyomino, without a memo."""
    monkeypatch.setattr(conf, "_GROUP", 7)
    cells = [c for c in fixed_polyominoes(5)][:30]
    checker = PairChecker(DESIGN)
    singles = []
    for c in cells:
        lat = Lattice.from_cells(c, design=DESIGN)
        if lat.controllable:
            singles.append(conf.sweep_configuration(lat, DESIGN, checker, settings=conf.POLYOMINO_SWEEP,
                                                    transition=transition, refine=False))
    task = {"design": DESIGN.to_sections(), "name": DESIGN.name, "margin_m": 0.0,
            "settings": conf.POLYOMINO_SWEEP.to_dict(), "transition": transition,
            "cells": [[list(map(int, x)) for x in c] for c in cells]}
    conf._MEMOS.clear()
    chunk = conf.sweep_polyomino_chunk(task)
    conf._MEMOS.clear()
    assert chunk["swept"] == len(singles)
    total = chunk["sweeps"][0]
    assert total["commands"] == sum(s["commands"] for s in singles)
    for m in ("cycle", "jump", "jump_other"):
        assert total["unsafe"][m] == sum(s["unsafe"][m] for s in singles)
    kept: dict = {}
    for s in chunk["sweeps"][1:]:
        (kind, motions), = s["kinds"].items()
        (motion, e), = motions.items()
        # the same entry (counterexample included) as that polyomino's own sweep
        same = [x for x in singles if x["name"] == s["name"]]
        assert len(same) == 1 and same[0]["kinds"][kind][motion] == e
        kept.setdefault((kind, motion), []).append(e["lower_bound_m"])
    expected = {(k, m) for x in singles for k, ms in x["kinds"].items() for m in ms}
    assert set(kept) == expected
    for (kind, motion), lbs in kept.items():  # the least lower bound over the singles is kept
        assert min(lbs) == min(x["kinds"][kind][motion]["lower_bound_m"] for x in singles if kind in x["kinds"])


def test_negation_index_is_the_dict_lookup():
    rng = np.random.default_rng(5)
    for _ in range(50):
        w = rng.choice([-1.5, -0.0, 0.0, 0.5, 1.5], size=(rng.integers(1, 30), 2))
        idx = {tuple(v.tolist()): i for i, v in enumerate(w)}
        ref = [idx.get(tuple((-v).tolist()), i) for i, v in enumerate(w)]
        assert conf._negation_index(w).tolist() == ref


def test_check_takes_kind_codes_and_names_alike():
    checker = PairChecker(DESIGN)
    reg = np.array([[[0.1, 0.2], [0.3, 0.4]], [[1.0, -1.0], [1.2, -0.8]]])
    by_name = checker.check(["vertical", "horizontal"], reg)
    by_code = checker.check(np.array([0, 1], dtype=np.int64), reg)
    assert np.array_equal(by_name.lower_bound, by_code.lower_bound)
    with pytest.raises(ValueError, match="codes"):
        checker.check(np.array([0, 9], dtype=np.int64), reg)
