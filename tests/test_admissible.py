"""Admissible sets of general waveforms: what a cell's class promises holds for every motion of the class,
judged by shapely on the true outlines (tests/_dense_ref.py, built from the design's knots)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from _dense_ref import reference_distances  # tests/_dense_ref.py

from modboat_verify.proof.admissible import ADMISSIBLE_CLASSES, AdmissibleTable, admissible_sets


@pytest.fixture(scope="module", params=["vertical", "horizontal"])
def table(request):
    return admissible_sets(None, request.param, 1.0, n=16)


def test_every_phase_and_in_step_cells_hold_for_their_motions(table):
    """Catches a class that promises too much: random centrelines of the cell, random amplitudes <= A,
    random phases (every-phase) or equal phases (zero-phase), at many instants: shapely finds no contact."""
    rng = np.random.default_rng(11)
    e = table.edges
    th = np.linspace(0.0, 2 * math.pi, 90, endpoint=False)
    for code in (0, 1):
        cells = np.argwhere(table.classes == code)
        assert len(cells), ADMISSIBLE_CLASSES[code]
        for i, j in cells[rng.choice(len(cells), size=min(6, len(cells)), replace=False)]:
            pa, pb = rng.uniform(e[i], e[i + 1]), rng.uniform(e[j], e[j + 1])
            aa, ab = rng.uniform(0, table.amplitude_rad, 2)
            fa, fb = (rng.uniform(-math.pi, math.pi, 2) if code == 0 else (0.3, 0.3))
            d = reference_distances(table.kind, pa + aa * np.cos(th + fa), pb + ab * np.cos(th + fb))
            assert d.min() > 0.0, (table.kind, ADMISSIBLE_CLASSES[code], pa, pb, aa, ab, fa, fb)


def test_the_facing_tails_cell_is_in_contact_at_rest():
    """Column pair: front tail rearward (0), rear tail forward (pi): shapely sees the overlap; the table too."""
    t = admissible_sets(None, "vertical", 1.0, n=16)
    assert reference_distances("vertical", np.array([0.0]), np.array([math.pi - 1e-3]))[0] == 0.0
    assert t.lookup(0.0, math.pi - 1e-3) == "contact-at-rest"
    assert t.lookup(0.0, 0.0) in ("every-phase", "zero-phase")


def test_classes_are_nested_and_the_table_round_trips(table):
    t2 = AdmissibleTable.from_json(table.to_json())
    assert np.array_equal(t2.classes, table.classes) and t2.kind == table.kind
    ok = table.classes <= 2
    assert np.all(np.isfinite(table.lower_bound_m[ok])) and np.all(table.lower_bound_m[ok] > 0.0)
    with pytest.raises(ValueError, match="not an admissible-set table|format"):
        AdmissibleTable.from_json(json.dumps({"format": "x"}))


def test_input_is_checked():
    with pytest.raises(ValueError, match="amplitude=-1"):
        admissible_sets(None, "vertical", -1.0)
    with pytest.raises(ValueError, match="n=1 must be"):
        admissible_sets(None, "vertical", 1.0, n=1)
    with pytest.raises(ValueError, match="kind='sideways' is unknown"):
        admissible_sets(None, "sideways", 1.0, n=4)


@pytest.mark.slow
def test_certify_waveform_general_writes_tables_and_figure(tmp_path):
    r = subprocess.run([sys.executable, "-m", "modboat_verify", "certify", "--waveform", "general", "--cells", "8",
                        "--amplitudes", "1.0", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "admissible.png").stat().st_size > 1000
    t = AdmissibleTable.from_json((tmp_path / "admissible-vertical-A1.json").read_text())
    assert t.classes.shape == (8, 8) and "every-phase" in r.stdout
