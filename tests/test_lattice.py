"""Lattice parsing, geometry, neighbour pairs, the paper's mass/inertia table, polyomino enumeration."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from modboat_verify import ControlError, Lattice, LatticeError, TailDesign, fixed_polyominoes
from modboat_verify.model.lattice import FIGURE_CONFIGS, NEIGHBOUR_KINDS, PAPER_CONFIGS, POLYOMINO_COUNTS, config_names
from modboat_verify.testing.strategies import lattices

ROOT = Path(__file__).resolve().parents[1]

# Paper Table "Mass and inertia for each parallel boat configuration" (N = 1..5).
PAPER_MASS_KG = [0.66, 1.32, 1.98, 2.64, 3.30]
PAPER_INERTIA_G_M2 = [2.05, 11.8, 36.8, 84.8, 164]


def _sig(v: float, digits: int) -> float:
    return float(f"{v:.{digits}g}")


@pytest.mark.parametrize("n", range(1, 6))
def test_paper_mass_and_inertia_table(n):
    """Catches a wrong pitch, a missing parallel-axis term, or inertia about the wrong point."""
    lat = Lattice.from_ascii("#" * n)
    assert round(lat.mass, 2) == PAPER_MASS_KG[n - 1]
    digits = len(str(PAPER_INERTIA_G_M2[n - 1]).replace(".", "").lstrip("0"))
    assert _sig(lat.inertia * 1e3, digits) == PAPER_INERTIA_G_M2[n - 1]


def test_ascii_order_frames_and_pairs_of_the_L():
    lat = Lattice.from_ascii("#.\n#.\n#.\n##\n")
    assert lat.ids == (1, 2, 3, 4, 5)
    assert lat.cells.tolist() == [[0, 3], [0, 2], [0, 1], [0, 0], [1, 0]]
    assert lat.vertical == ((1, 2), (2, 3), (3, 4))
    assert lat.horizontal == ((4, 5),)
    assert lat.diagonal_right == ((3, 5),)
    assert lat.diagonal_left == ()
    assert lat.columns == ((1, 2, 3, 4), (5,))
    assert lat.k == (1, 2, 3, 4, 1)
    assert lat.k_rear == (4, 3, 2, 1, 1)
    assert (lat.width_x, lat.width_y) == (2, 4)
    # COM frame: sums vanish; boat 5 is to starboard (+x) of boat 4; boat 1 is forward (+y).
    assert abs(float(np.sum(lat.x))) < 1e-12 and abs(float(np.sum(lat.y))) < 1e-12
    assert lat.x[4] - lat.x[3] == pytest.approx(2 * 0.0762)
    assert lat.y[0] - lat.y[1] == pytest.approx(2 * 0.0762)


def test_pairs_match_spec_offsets():
    """Every pair's second boat sits at the offset of docs/conventions.md §3 from the first (catches swapped orders)."""
    lat = Lattice.from_ascii("###\n###\n###")
    pos = {i: (lat.x[k], lat.y[k]) for k, i in enumerate(lat.ids)}
    kinds = set()
    for kind, a, b in lat.pairs():
        dc, dr = NEIGHBOUR_KINDS[kind]
        kinds.add(kind)
        assert pos[b][0] - pos[a][0] == pytest.approx(dc * lat.pitch)
        assert pos[b][1] - pos[a][1] == pytest.approx(dr * lat.pitch)
    assert kinds == {"vertical", "horizontal", "diagonal-right", "diagonal-left"}
    assert len(lat.vertical) == 6 and len(lat.horizontal) == 6
    assert len(lat.diagonal_right) == 4 and len(lat.diagonal_left) == 4


def test_diagonal_left_is_front_right_to_rear_left():
    lat = Lattice.from_ascii(".#\n##")
    assert lat.diagonal_left == ((1, 2),)
    assert lat.diagonal_right == ()


def test_pitch_mass_inertia_from_design():
    d = TailDesign.modboat().replace(tail={"r_t": 0.1}, boat={"mass_kg": 1.0, "inertia_kg_m2": 0.01})
    lat = Lattice.from_ascii("##", design=d)
    assert lat.pitch == pytest.approx(0.2)
    assert lat.mass == pytest.approx(2.0)
    assert lat.inertia == pytest.approx(2 * 0.01 + 2 * 1.0 * 0.1**2)


def test_ids_line_and_argument():
    lat = Lattice.from_ascii("ids: 7 3\n##\n")
    assert lat.ids == (7, 3)
    assert lat.horizontal == ((7, 3),)
    assert Lattice.from_cells([(0, 0), (1, 0)], ids=[9, 8]).ids == (9, 8)
    with pytest.raises(LatticeError, match="repeat"):
        Lattice.from_cells([(0, 0), (1, 0)], ids=[1, 1])
    with pytest.raises(LatticeError, match="2 boats"):
        Lattice.from_cells([(0, 0), (1, 0)], ids=[1])


@pytest.mark.parametrize(
    "text, match",
    [
        ("", "empty"),
        ("...\n..", "empty"),
        ("#.\n#x", r"line 2, column 2: unknown character 'x'"),
        ("#.\n.#", r"not 4-connected: 2 pieces \(piece 1: \(0, 1\); piece 2: \(1, 0\)\)"),
        ("#.#", "not 4-connected: 2 pieces"),
    ],
)
def test_ascii_errors_say_what_and_where(text, match):
    with pytest.raises(LatticeError, match=match):
        Lattice.from_ascii(text)


def test_cell_errors():
    with pytest.raises(LatticeError, match=r"duplicate cell \(col, row\)=\(0, 0\) at cells\[0\] and cells\[2\]"):
        Lattice.from_cells([(0, 0), (1, 0), (0, 0)])
    with pytest.raises(LatticeError, match="empty"):
        Lattice.from_cells([])
    with pytest.raises(LatticeError, match=r"cells\[1\]"):
        Lattice.from_cells([(0, 0), (1.0, 0)])
    with pytest.raises(LatticeError, match=r"cells\[0\]"):
        Lattice.from_cells([(True, 0)])


def test_lattice_is_a_value_error_and_immutable():
    with pytest.raises(ValueError):
        Lattice.from_ascii("")
    lat = Lattice.from_ascii("##")
    with pytest.raises(AttributeError):
        lat.mass = 1.0
    with pytest.raises(ValueError):
        lat.x[0] = 1.0
    with pytest.raises(ValueError):
        lat.cells[0, 0] = 5


def test_one_column_is_valid_but_not_controllable():
    lat = Lattice.from_ascii("#\n#\n#")
    assert lat.n == 3 and not lat.controllable
    with pytest.raises(ControlError, match="one column wide"):
        lat.check_controllable()
    assert Lattice.from_ascii("##").check_controllable() is not None


def test_embedded_names_and_files():
    assert set(config_names()) == set(PAPER_CONFIGS) | set(FIGURE_CONFIGS)
    L = Lattice.from_file("L")
    assert L == Lattice.from_ascii("#.\n#.\n#.\n##")
    assert Lattice.from_file(ROOT / "geometry" / "configs" / "L.txt") == L
    for name in PAPER_CONFIGS:
        assert Lattice.from_file(name).name == name
    with pytest.raises(LatticeError, match="neither a file nor an embedded name"):
        Lattice.from_file("no-such-shape")


def test_paper_shapes_have_the_documented_projections():
    """4LT / 4LW: same rotational width, different linear width (paper Fig. 3 caption)."""
    lt, lw = Lattice.from_file("4LT"), Lattice.from_file("4LW")
    assert sorted(lt.canonical_cells()) != sorted(lw.canonical_cells())
    assert (lt.width_x, max(lt.width_x, lt.width_y)) == (2, 3)
    assert (lw.width_x, max(lw.width_x, lw.width_y)) == (3, 3)
    assert Lattice.from_file("4S") == Lattice.from_file("square")
    sizes = {"parallel-2": 2, "parallel-3": 3, "parallel-4": 4, "parallel-5": 5, "square": 4, "T": 4,
             "P": 5, "U": 5, "L": 5, "3L": 3, "4S": 4, "4LT": 4, "4LW": 4}
    for name, n in sizes.items():
        assert Lattice.from_file(name).n == n, name
    for n in range(2, 6):
        p = Lattice.from_file(f"parallel-{n}")
        assert (p.width_x, p.width_y) == (n, 1)


def test_geometry_and_package_configs_are_byte_identical():
    geo = ROOT / "geometry" / "configs"
    pkg = ROOT / "modboat_verify" / "data" / "configs"
    geo_files = sorted(p.name for p in geo.glob("*.txt"))
    assert geo_files == sorted(p.name for p in pkg.glob("*.txt"))
    assert geo_files == sorted(f"{n}.txt" for n in PAPER_CONFIGS + FIGURE_CONFIGS)
    for name in geo_files:
        assert (geo / name).read_bytes() == (pkg / name).read_bytes(), name


@pytest.mark.parametrize("n", range(1, 9))
def test_polyomino_counts(n):
    """OEIS A001168; catches duplicates and misses in the enumeration."""
    polys = list(fixed_polyominoes(n))
    assert len(polys) == POLYOMINO_COUNTS[n - 1] == (1, 2, 6, 19, 63, 216, 760, 2725)[n - 1]
    assert len(set(polys)) == len(polys)
    for p in polys[:50]:
        assert min(c for c, _ in p) == 0 and min(r for _, r in p) == 0
        Lattice.from_cells(p)  # 4-connected, no duplicates


def test_polyominoes_are_distinct_up_to_translation():
    canon = {tuple(sorted(Lattice.from_cells(p).canonical_cells())) for p in fixed_polyominoes(6)}
    assert len(canon) == 216


def test_fixed_polyominoes_rejects_bad_n():
    for bad in (0, -1, 2.0, True):
        with pytest.raises(ValueError, match="n="):
            list(fixed_polyominoes(bad))


@given(lattices(max_boats=8), st.integers(-50, 50), st.integers(-50, 50))
def test_inertia_and_frame_invariant_under_translation(lat, dc, dr):
    """Catches inertia or x computed from absolute cells instead of the COM."""
    moved = Lattice.from_cells([(int(c) + dc, int(r) + dr) for c, r in lat.cells])
    assert moved.inertia == pytest.approx(lat.inertia, rel=1e-12)
    assert np.allclose(moved.x, lat.x, atol=1e-12) and np.allclose(moved.y, lat.y, atol=1e-12)
    assert moved.k == lat.k and moved.pairs() == lat.pairs()


@given(lattices(max_boats=8))
def test_k_and_columns_consistent(lat):
    pos = {b: (int(c), int(r)) for b, (c, r) in zip(lat.ids, lat.cells)}
    for col in lat.columns:
        xs = {float(lat.x[lat.index_of(b)]) for b in col}
        assert len(xs) == 1  # one bit pattern of x per column
        rows = [pos[b][1] for b in col]
        assert rows == sorted(rows, reverse=True)
    front, rear = zip(*lat.vertical) if lat.vertical else ((), ())
    for i, b in enumerate(lat.ids):
        assert (lat.k[i] == 1) == (b not in rear)
        assert (lat.k_rear[i] == 1) == (b not in front)
    for a, b in lat.vertical:
        assert lat.k[lat.index_of(b)] == lat.k[lat.index_of(a)] + 1


@given(lattices(max_boats=8))
def test_ascii_round_trip(lat):
    assert Lattice.from_ascii(lat.to_ascii()) == lat


@given(lattices(min_columns=3, max_boats=6))
def test_strategy_respects_min_columns(lat):
    assert lat.width_x >= 3 and 3 <= lat.n <= 6
