"""The general-waveform benchmark's fast dense reference against its brute force.

``benchmarks/bench_general.py`` judges the general cycle check against a dense
shapely reference.  Its fast form measures the fine outlines only at the
instants whose coarse containing outlines come closer than the least fine
distance found so far; these tests hold that it returns the brute force's
least distance (every instant measured) and so the same verdicts, that the
coarse outline contains the fine one, and that a planted unsound coarse
outline (chords not pushed out) is caught by the same comparison.  The
default tier compares at reduced density (the brute force at 720 vertices
and 720 instants costs 1-2 s a command); the slow tier at the benchmark's.
"""

from __future__ import annotations

import functools
import math
import pathlib
import sys

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_general as bg  # noqa: E402

TOL = 1e-9  # m: fast against brute force


@functools.lru_cache(maxsize=None)
def _brute(kind, wa, wb, samples, n_verts, shifts):
    return bg.reference_min_brute(kind, wa, wb, samples, n_verts=n_verts, shifts=shifts)


def _compare(cmds, samples, n_verts, shifts=(0.0,), **kw):
    worst, differ = 0.0, []
    for i, kind, wa, wb in cmds:
        f = bg.reference_min(kind, wa, wb, samples, n_verts=n_verts, shifts=shifts, **kw)
        b = _brute(kind, wa, wb, samples, n_verts, tuple(shifts))
        worst = max(worst, abs(f - b))
        if (f <= 0.0) != (b <= 0.0) or (f >= 1e-3) != (b >= 1e-3):
            differ.append((i, f, b))
    return worst, differ


def _near_contact(n, seed):
    """One-pair commands whose reference minimum lies near 0 or 1 mm (where a wrong cull changes a verdict)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        kind = ("vertical", "horizontal")[i % 2]
        a = (float(rng.uniform(-0.3, 0.3)), float(rng.uniform(0.3, 1.2)), float(rng.uniform(-math.pi, math.pi)))
        b = (float(rng.uniform(-0.3, 0.3)), float(rng.uniform(0.3, 1.2)), float(rng.uniform(-math.pi, math.pi)))
        out.append((i, kind, a, b))
    return out


@pytest.mark.parametrize("n_verts,n_coarse,slack", [(720, 48, 0.5e-3), (120, 48, 0.5e-3), (120, 24, 1e-3),
                                                    (60, 12, 5e-3)])
def test_coarse_outline_contains_the_fine_one(n_verts, n_coarse, slack):
    fd, fr = bg._outline_body(n_verts)
    cd, cr = bg._coarse_body(n_verts, n_coarse)
    assert len(cd) <= n_coarse + 2 and np.all(np.diff(cd) > 0)
    phi = np.linspace(-math.pi, math.pi, 13)
    for centre in ((0.0, 0.0), (bg.DESIGN.pitch, -0.3)):
        fine = shapely.polygons(bg._place(fd, fr, phi, centre))
        coarse = shapely.polygons(bg._place(cd, cr, phi, centre))
        assert np.all(shapely.is_valid(fine)) and np.all(shapely.is_valid(coarse))
        assert np.all(shapely.covers(coarse, fine))
        # and not loosely: the coarse outline lies within ``slack`` (m) of the fine one
        assert np.all(shapely.hausdorff_distance(coarse, fine) < slack)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["vertical", "horizontal"]),
       st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
def test_coarse_distance_is_a_lower_bound(kind, pa, pb):
    off = {"vertical": (0.0, -bg.DESIGN.pitch), "horizontal": (bg.DESIGN.pitch, 0.0)}[kind]
    fd, fr = bg._outline_body(720)
    cd, cr = bg._coarse_body(720, 48)
    fine = shapely.distance(shapely.polygons(bg._place(fd, fr, [pa], (0.0, 0.0)))[0],
                            shapely.polygons(bg._place(fd, fr, [pb], off))[0])
    coarse = shapely.distance(shapely.polygons(bg._place(cd, cr, [pa], (0.0, 0.0)))[0],
                              shapely.polygons(bg._place(cd, cr, [pb], off))[0])
    assert coarse <= fine


def test_brute_force_is_the_reference_as_first_built():
    # the brute force measures every instant of the 720-vertex outlines, as the benchmark's first reference did
    fd, fr = bg._outline_body(720)
    assert len(fd) in (720, 721) and np.all(np.diff(fd) > 0)
    xy = bg._outline_xy([0.3], (0.0, 0.0), 720)[0]
    r = np.hypot(xy[:, 0], xy[:, 1])
    assert r.max() == pytest.approx(bg.DESIGN.r_max, rel=1e-12)


@pytest.mark.parametrize("levels", [(12, 32, 96), 48])
def test_fast_reference_equals_brute_force_reduced_density(levels):
    cmds = bg.reference_commands(60, 0) + _near_contact(30, 3)
    worst, differ = _compare(cmds, samples=72, n_verts=90, n_coarse=levels)
    assert differ == [] and worst <= TOL


def test_fast_reference_equals_brute_force_with_clock_shifts():
    cmds = bg.reference_commands(16, 1)
    worst, differ = _compare(cmds, samples=48, n_verts=90, shifts=bg._shifts(0.01))
    assert differ == [] and worst <= TOL


@pytest.mark.parametrize("levels", [(12, 24), 24])
def test_planted_unsound_coarse_outline_is_caught(monkeypatch, levels):
    # the chords not pushed out: the coarse outline cuts inside the fine one, its distance is no bound, and the
    # search skips instants nearer than the minimum it reports
    def chords(n_verts, n_coarse):
        delta, rr = bg._outline_body(n_verts)
        idx = np.unique(np.linspace(0, len(delta), n_coarse, endpoint=False).astype(int))
        return delta[idx], rr[idx] * 0.98

    monkeypatch.setattr(bg, "_coarse_body", chords)
    worst, differ = _compare(bg.reference_commands(60, 0) + _near_contact(30, 3), samples=72, n_verts=90,
                             n_coarse=levels)
    assert worst > TOL


@pytest.mark.slow
def test_fast_reference_equals_brute_force_full_density():
    worst, differ = _compare(bg.reference_commands(12, 0) + _near_contact(12, 5), samples=720, n_verts=720)
    assert differ == [] and worst <= TOL


def test_reference_run_rows_add_up_to_its_summary(tmp_path):
    raw = tmp_path / "rows.json"
    res = bg.bench_reference(8, 180, 0, start=2, raw=str(raw), chunk=3)
    data = __import__("json").loads(raw.read_text())
    rows = data["rows"]
    assert [r[0] for r in rows] == list(range(2, 8)) and res["commands"] == 6
    assert [r[1] for r in rows] == [("v", "h")[i % 2] for i in range(2, 8)]
    assert res["passed"] == sum(r[2] for r in rows)
    assert res["reference_in_contact"] == sum(r[3] <= 0.0 for r in rows)
    assert res["reference_safe_by_1mm"] == sum(r[3] >= 1e-3 for r in rows)
    assert res["false_passes"] == sum(r[2] and r[3] <= 0.0 for r in rows) == 0
    assert data["summary"]["passed"] == res["passed"]


@pytest.mark.parametrize("argv", [["--workers", "0"], ["--pairs", "5", "--start", "6"], ["--samples", "0"],
                                  ["--refine-near", "1e-4"], ["--check-brute", "3", "--start", "4"]])
def test_cli_rejects_bad_options(argv, capsys):
    with pytest.raises(SystemExit) as e:
        bg.main(argv)
    assert e.value.code == 2
    assert "--" in capsys.readouterr().err
