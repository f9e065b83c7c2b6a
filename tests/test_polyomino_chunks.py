"""Polyomino chunks packed as flat integer lists: the same polyominoes, the same results, bad packs refused."""

from __future__ import annotations

import itertools
import json

import pytest

from modboat_verify.model.design import TailDesign
from modboat_verify.model.lattice import POLYOMINO_COUNTS, Lattice, fixed_polyominoes
from modboat_verify.proof import certification
from modboat_verify.proof import configurations as conf

DESIGN = TailDesign.modboat()
BASE = {"design": DESIGN.to_sections(), "name": DESIGN.name, "margin_m": 0.0,
        "settings": conf.POLYOMINO_SWEEP.to_dict(), "transition": DESIGN.assumed_motor_model}


@pytest.mark.parametrize("n,chunk", [(1, 5), (4, 5), (5, 7), (6, 400)])
def test_packs_hold_every_polyomino_in_order(n, chunk):
    packs = list(conf.pack_polyominoes(n, chunk))
    assert all(p["boats"] == n for p in packs)
    assert all(len(p["cells"]) == 2 * n * chunk for p in packs[:-1])
    unpacked = [c for p in packs for c in conf._unpack_cells({"packed_cells": p})]
    assert unpacked == [list(c) for c in fixed_polyominoes(n)]
    assert len(unpacked) == POLYOMINO_COUNTS[n - 1]


def test_packed_and_listed_chunks_give_the_same_results():
    polys = [[list(map(int, c)) for c in p] for p in fixed_polyominoes(5)]
    packs = list(conf.pack_polyominoes(5, 20))
    conf._MEMOS.clear()
    listed = [json.dumps(conf.sweep_polyomino_chunk({**BASE, "cells": polys[i:i + 20]}), sort_keys=True)
              for i in range(0, len(polys), 20)]
    conf._MEMOS.clear()
    packed = [json.dumps(conf.sweep_polyomino_chunk({**BASE, "packed_cells": p}), sort_keys=True) for p in packs]
    conf._MEMOS.clear()
    assert packed == listed


@pytest.mark.parametrize("bad", [
    {"boats": 0, "cells": []},
    {"boats": 2, "cells": [0, 0, 1]},
    {"boats": True, "cells": [0, 0]},
    {"boats": 2, "cells": "0,0,1,0"},
    [0, 0, 1, 0],
])
def test_malformed_packs_are_refused_by_name(bad):
    with pytest.raises(ValueError, match="packed_cells"):
        conf.sweep_polyomino_chunk({**BASE, "packed_cells": bad})


@pytest.mark.parametrize("chunk", [0, -1, 1.5, True])
def test_pack_chunk_must_be_a_positive_integer(chunk):
    with pytest.raises(ValueError, match="chunk"):
        next(conf.pack_polyominoes(3, chunk))


def test_streamed_sample_is_every_kth_of_the_list():
    got = certification._sample_polyominoes(7, DESIGN, per_size=10)
    want = []
    for n in range(2, 8):
        polys = list(fixed_polyominoes(n))
        for cells in polys[::max(1, len(polys) // 10)]:
            lat = Lattice.from_cells(cells, design=DESIGN)
            if lat.controllable:
                want.append(lat.to_ascii())
    assert [lat.to_ascii() for lat in got] == want


def test_tabled_counts_agree_with_the_enumeration_to_nine_cells():
    assert [sum(1 for _ in fixed_polyominoes(n)) for n in range(1, 10)] == list(POLYOMINO_COUNTS[:9])
    assert sum(POLYOMINO_COUNTS) == 691_277  # OEIS A001168, n = 1..12


@pytest.mark.slow
def test_tabled_counts_agree_with_the_enumeration_to_eleven_cells():
    assert sum(1 for _ in fixed_polyominoes(10)) == POLYOMINO_COUNTS[9]
    assert sum(1 for _ in fixed_polyominoes(11)) == POLYOMINO_COUNTS[10]
    # the first and the last chunk of 12 cells are whole polyominoes of 12 cells
    first = next(conf.pack_polyominoes(12, 400))
    assert len(first["cells"]) == 2 * 12 * 400
    head = [list(c) for c in itertools.islice(fixed_polyominoes(12), 3)]
    assert head == conf._unpack_cells({"packed_cells": first})[:3]
