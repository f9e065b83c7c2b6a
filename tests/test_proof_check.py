"""check-proof: the independent checker verifies real proofs and fails every tampered or planted one.

The judges here are the checker's own geometry (tested against dense
sampling and shapely), never the numba kernel: a planted kernel bug makes
``certify`` say safe, and the check must still fail.
"""

from __future__ import annotations

import ast
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st

from modboat_verify.cli import main
from modboat_verify.kernel import checker as kchecker
from modboat_verify.kernel import clearance as kclearance
from modboat_verify.kernel.clearance import kernel_error_bound, pair_offset, signed_clearance
from modboat_verify.kernel.evidence import cover_region
from modboat_verify.model.design import TailDesign
from modboat_verify.proof.certification import certify
from modboat_verify.proof.check_outline import own_outline, polygon_distance
from modboat_verify.proof.check_proof import check_proof, load_proof
from modboat_verify.proof.configurations import SweepSettings
from modboat_verify.proof.evidence import write_proof
from modboat_verify.proof.report import write_report

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "proofs" / "certificates" / "modboat.json"
COARSE = SweepSettings(directions=6, magnitudes=(0.5, 4.0), random_jumps=0)
CHECKER_MODULES = ("check_proof.py", "check_outline.py", "check_audit.py")
ALLOWED_IMPORTS = {"__future__", "dataclasses", "hashlib", "json", "math", "time", "zipfile", "pathlib", "tomllib",
                   "numpy", "shapely", "modboat_verify.errors"}


# ---------------------------------------------------------------------- independence
def test_checker_imports_nothing_of_the_kernels_regions_obligations_or_numba():
    """Catches: the checker quietly reusing the code it is meant to check (any import, lazy ones included)."""
    for name in CHECKER_MODULES:
        path = ROOT / "modboat_verify" / "proof" / name
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = "modboat_verify.proof" if node.level == 1 else "modboat_verify"
                    mods = [f"{base}.{node.module}" if node.module else base]
                else:
                    mods = [node.module]
            else:
                continue
            for m in mods:
                ok = m in ALLOWED_IMPORTS or m.split(".")[0] in ALLOWED_IMPORTS or m in (
                    "modboat_verify.proof.check_outline", "modboat_verify.proof.check_proof")
                assert ok, f"{name} imports {m}"
                assert "numba" not in m and ".kernel" not in m and "regions" not in m and "obligations" not in m


# ---------------------------------------------------------------------- the evaluator's stated error
def _radius(knots, delta):
    d = np.array([k[0] for k in knots] + [knots[0][0] + 2 * math.pi])
    r = np.array([k[1] for k in knots] + [knots[0][1]])
    x = d[0] + np.mod(delta - d[0], 2 * math.pi)
    return np.interp(x, d, r)


knot_sets = st.lists(st.floats(0.03, 0.1), min_size=2, max_size=7).flatmap(
    lambda rs: st.lists(st.floats(-3.0, 3.1), min_size=len(rs), max_size=len(rs), unique=True)
    .filter(lambda ds: len(ds) < 2 or float(np.diff(sorted(ds)).min()) > 0.01)  # knots 0.6 deg apart at least
    .map(lambda ds: tuple(zip(sorted(ds), rs))))


@given(knot_sets, st.sampled_from([64, 256, 1024]))
def test_polygon_is_inside_the_outline_and_the_outline_within_the_stated_error(knots, n):
    """Catches: a wrong chord-error formula, chords outside the region, vertices off the outline."""
    o = own_outline(knots, n=n)
    assert np.allclose(o.radius, _radius(knots, o.delta), atol=1e-15)
    poly = shapely.Polygon(o.boundary(0.0))
    # dense true outline, judged by shapely: every true point within e of the polygon
    dd = np.linspace(-math.pi, math.pi, 20001)
    rr = _radius(knots, dd)
    th = dd - 0.5 * math.pi
    true_pts = shapely.points(rr * np.cos(th), rr * np.sin(th))
    assert float(shapely.distance(poly.boundary, true_pts).max()) <= o.chord_error * (1 + 1e-9) + 1e-15
    # chord points lie inside the true region: their radius at their polar angle is at most r
    v = o.boundary(0.0)
    w = np.roll(v, -1, axis=0)
    for t in (0.25, 0.5, 0.75):
        p = v + t * (w - v)
        ang = np.arctan2(p[:, 1], p[:, 0]) + 0.5 * math.pi
        assert np.all(np.hypot(p[:, 0], p[:, 1]) <= _radius(knots, ang) + 1e-15)


def test_evaluator_brackets_the_kernel_within_both_stated_bounds():
    """Catches: a kernel that over-reports (or the evaluator under-/over-reporting) beyond the stated errors."""
    d = TailDesign.modboat()
    o = own_outline(d.knots, n=1024)
    rng = np.random.default_rng(7)
    for kind in ("vertical", "horizontal", "diagonal-left"):
        a, b = rng.uniform(-4, 4, 400), rng.uniform(-4, 4, 400)
        k = signed_clearance(d, kind, a, b)
        p = polygon_distance(o, pair_offset(d, kind), a, b)
        apart = k > 0
        gap = k[apart] - p[apart]
        assert gap.min() >= -2 * o.chord_error - 1e-12
        assert gap.max() <= kernel_error_bound(d) + 1e-12
        assert np.all(p[~apart] <= 2 * o.chord_error)  # overlapping per the kernel: the polygons (nearly) meet


def test_cover_region_covers_and_every_leaf_closes():
    """Catches: a cover with holes, or leaves that do not close by their own numbers."""
    verts = [(0.0, 0.0), (2.5, 0.0), (2.5, 2.5)]
    c = cover_region(None, "horizontal", verts)
    assert c.closed
    union = shapely.union_all(shapely.box(*c.boxes.T))
    assert union.covers(shapely.Polygon(verts))
    assert np.all(c.values - c.kernel_error - c.allowance - c.lipschitz > 0)


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A certificate and its proof for the paper's design (coarse sweep; the regions are the real ones)."""
    out = tmp_path_factory.mktemp("proof")
    cert = certify(configurations=["square"], named_sweep=COARSE, tol=1e-5, precision=1e-3)
    write_report(cert, out, stem="small")
    write_proof(cert, out, stem="small")
    return out / "small.json"


@pytest.fixture
def h_only(small, tmp_path):
    """A copy that claims only H (so the tamper tests re-check about 1000 leaves each)."""
    cj = json.loads(small.read_text())
    for o in cj["obligations"]:
        if o["id"] != "H":
            o["holds"] = False
    dst = tmp_path / "h.json"
    dst.write_text(json.dumps(cj))
    shutil.copy(small.with_name("small.proof.npz"), tmp_path / "h.proof.npz")
    return dst


def _rewrite(path: Path, change):
    meta, arr = load_proof(path)
    change(meta, arr)
    with open(path, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arr)


def _h_leaves(meta, arr):
    rows = [i for i, r in enumerate(meta["regions"]) if r["obligation"] == "H"]
    return np.nonzero(np.isin(arr["region"], rows))[0]


def _lone_leaf(meta, arr):
    """An H leaf whose centre no other H leaf covers (H's regions overlap, so most leaves have company)."""
    idx = _h_leaves(meta, arr)
    b, p = arr["box"][idx], arr["point"][idx]
    for k, (x, y) in enumerate(p):
        inside = (b[:, 0] <= x) & (x <= b[:, 2]) & (b[:, 1] <= y) & (y <= b[:, 3])
        if inside.sum() == 1:
            return int(idx[k])
    raise AssertionError("every H leaf centre is covered twice")


# ---------------------------------------------------------------------- verified
def test_fresh_proof_verifies_and_counts_its_leaves(small):
    res = check_proof(small)
    assert res.verified, res.problems
    assert res.obligations["H"]["status"] == "verified" and res.obligations["H"]["leaves"] > 0
    assert res.obligations["D"]["status"] == "bound"
    assert 4.9e-3 < res.obligations["H"]["least_clearance_m"] < 8e-3  # the least clearance over H is 4.92 mm


def test_committed_certificate_verifies_through_the_cli(capsys):
    """The committed proof of the paper's design (what CI re-checks) verifies: exit 0."""
    assert main(["check-proof", str(COMMITTED), "--design", str(ROOT / "geometry" / "modboat.toml")]) == 0
    assert "VERIFIED" in capsys.readouterr().out


# ---------------------------------------------------------------------- tampered
def test_dropping_a_leaf_leaves_a_gap(h_only):
    def drop(meta, arr):
        i = _lone_leaf(meta, arr)
        for k in arr:
            arr[k] = np.delete(arr[k], i, axis=0)
    _rewrite(h_only.with_name("h.proof.npz"), drop)
    res = check_proof(h_only)
    assert not res.verified
    assert any("not covered" in p for p in res.problems), res.problems


def test_shifting_a_box_is_found(h_only):
    def shift(meta, arr):
        i = _lone_leaf(meta, arr)
        w = arr["box"][i, 2] - arr["box"][i, 0]
        arr["box"][i, [0, 2]] += w
        arr["point"][i, 0] += w
    _rewrite(h_only.with_name("h.proof.npz"), shift)
    res = check_proof(h_only)
    assert not res.verified
    assert any("not covered" in p for p in res.problems), res.problems


def test_lowering_a_value_is_found(h_only):
    def lower(meta, arr):
        arr["value"][_h_leaves(meta, arr)[5]] -= 1e-3
    _rewrite(h_only.with_name("h.proof.npz"), lower)
    res = check_proof(h_only)
    assert not res.verified
    assert any("outside the stated error bounds" in p for p in res.problems), res.problems


def test_swapping_the_design_is_found(h_only):
    other = TailDesign.modboat().replace(tail={"r_p": 0.018})

    def swap(meta, arr):
        meta["design"] = other.to_sections()
        meta["design_sha256"] = other.content_hash()
        meta["r_max_m"] = other.r_max
    _rewrite(h_only.with_name("h.proof.npz"), swap)
    res = check_proof(h_only)
    assert not res.verified
    assert any("the certificate about" in p for p in res.problems), res.problems
    assert any("does not close" in p or "outside the stated" in p for p in res.problems), res.problems


def test_shrinking_r_max_is_found(h_only):
    def shrink(meta, arr):
        meta["r_max_m"] *= 0.5
        arr["lipschitz"] *= 0.5
    _rewrite(h_only.with_name("h.proof.npz"), shrink)
    res = check_proof(h_only)
    assert not res.verified
    assert any("r_max" in p for p in res.problems), res.problems


def test_a_claim_without_leaves_fails(h_only):
    def empty(meta, arr):
        keep = ~np.isin(np.arange(len(arr["value"])), _h_leaves(meta, arr))
        for k in arr:
            arr[k] = arr[k][keep]
    _rewrite(h_only.with_name("h.proof.npz"), empty)
    res = check_proof(h_only)
    assert not res.verified and res.obligations["H"]["status"] == "failed"


def test_unreadable_inputs_exit_2(small, tmp_path, capsys):
    assert main(["check-proof", str(tmp_path / "missing.json")]) == 2
    bad = tmp_path / "b.json"
    bad.write_text(small.read_text())
    (tmp_path / "b.proof.npz").write_bytes(b"not a zip")
    assert main(["check-proof", str(bad)]) == 2
    deep = tmp_path / "d.json"
    deep.write_text("[" * 1000 + "]" * 1000)
    assert main(["check-proof", str(deep)]) == 2
    assert "error" in capsys.readouterr().err


# ---------------------------------------------------------------------- a planted kernel bug
def test_planted_kernel_bug_certifies_safe_but_the_check_fails(tmp_path, monkeypatch):
    """The kernel is handed a tail with half the protrusion (a planted bug in the outline tables).

    A column gamma of 3.2 truly makes column neighbours touch; the buggy
    kernel and its branch and bound certify the design safe anyway, and the
    proof they write closes by their numbers.  The independent checker reads
    the real design and must fail.
    """
    monkeypatch.setenv("MODBOAT_VERIFY_CACHE", str(tmp_path / "cache"))
    real = kclearance.outline_table
    design = TailDesign.modboat().replace(boat={"mass_kg": 0.6601})  # a design no cache has seen

    def buggy(d):
        return real(d.replace(tail={"r_p": d.r_p * 0.5}) if d.profile == "tent" else d)

    monkeypatch.setattr(kclearance, "outline_table", buggy)
    monkeypatch.setattr(kchecker, "outline_table", buggy)
    try:
        cert = certify(design, gammas=[1.0, 3.2, 1.07], configurations=["square"], named_sweep=COARSE,
                       tol=1e-4, precision=1e-2)
        assert cert.obligation("V").holds  # the bug makes the certificate say V holds
        write_report(cert, tmp_path, stem="bug")
        write_proof(cert, tmp_path, stem="bug")
    finally:
        kchecker._field.cache_clear()
        kchecker._joined_pyramids.cache_clear()
    res = check_proof(tmp_path / "bug.json")
    assert not res.verified
    assert res.obligations["V"]["status"] == "failed"
    assert any(p.startswith("V:") and ("does not close" in p or "outside the stated" in p) for p in res.problems)
