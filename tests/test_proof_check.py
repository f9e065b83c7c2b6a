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
from hypothesis import given, settings
from hypothesis import strategies as st

from modboat_verify.cli import main
from modboat_verify.kernel import checker as kchecker
from modboat_verify.kernel import clearance as kclearance
from modboat_verify.kernel.clearance import kernel_error_bound, pair_offset, signed_clearance
from modboat_verify.kernel.evidence import cover_region
from modboat_verify.model.design import TailDesign
from modboat_verify.proof.certification import certify
from modboat_verify.independent.check_outline import own_outline, polygon_distance
from modboat_verify.independent.check_proof import check_proof, load_proof
from modboat_verify.proof.configurations import SweepSettings
from modboat_verify.proof.evidence import write_proof
from modboat_verify.proof.report import write_report

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "proofs" / "certificates" / "modboat.json"
COARSE = SweepSettings(directions=6, magnitudes=(0.5, 4.0), random_jumps=0)
#: every module of the checker (docs/proofcheck.md states them as the trusted base)
CHECKER_MODULES = tuple(sorted(p.name for p in (ROOT / "modboat_verify" / "independent").glob("*.py")))
ALLOWED_IMPORTS = {"__future__", "dataclasses", "functools", "hashlib", "json", "math", "time", "zipfile", "pathlib", "tomllib",
                   "concurrent.futures", "concurrent.futures.process", "multiprocessing", "os", "itertools",
                   "argparse", "sys", "copy",
                   "numpy", "shapely", "modboat_verify.errors"}


# ---------------------------------------------------------------------- independence
def test_checker_imports_nothing_of_the_kernels_regions_obligations_or_numba():
    """Catches: the checker quietly reusing the code it is meant to check (any import, lazy ones included)."""
    for name in CHECKER_MODULES:
        path = ROOT / "modboat_verify" / "independent" / name
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = "modboat_verify.independent" if node.level == 1 else "modboat_verify"
                    mods = [f"{base}.{node.module}" if node.module else base]
                else:
                    mods = [node.module]
            else:
                continue
            for m in mods:
                ok = m in ALLOWED_IMPORTS or m.split(".")[0] in ALLOWED_IMPORTS or (
                    m.startswith("modboat_verify.independent.") and (ROOT / (m.replace(".", "/") + ".py")).is_file())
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


@pytest.mark.slow
@given(knot_sets, st.sampled_from([64, 256, 1024, 4096]))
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


@settings(max_examples=25, deadline=None)
@given(knot_sets, st.sampled_from([512, 1024, 2048, 4096, 8192]), st.sampled_from(["vertical", "horizontal"]),
       st.integers(0, 2**32 - 1))
def test_polygon_distance_is_the_polygons_distance_at_every_resolution(knots, n, kind, seed):
    """Catches: chain or group pruning that drops the nearest pair (finer polygons group their chains).

    The judge is shapely's distance between the same two polygons.
    """
    o = own_outline(knots, n=n)
    pitch = 2.0 * min(r for _, r in knots) + 0.5 * (o.r_max - min(r for _, r in knots))
    off = (0.0, -pitch) if kind == "vertical" else (pitch, 0.0)
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-4, 4, 12), rng.uniform(-4, 4, 12)
    got = polygon_distance(o, off, a, b)
    ga = shapely.polygons([o.boundary(x) for x in a])
    gb = shapely.polygons([o.boundary(y, off) for y in b])
    np.testing.assert_allclose(got, shapely.distance(ga, gb), rtol=0, atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(knot_sets, st.integers(8, 300), st.sampled_from([(0.0, -1.0), (1.0, 0.0), (1.0, -1.0), (-1.0, -1.0)]),
       st.floats(1.05, 2.2), st.integers(0, 2**32 - 1))
def test_polygon_distance_at_any_vertex_count_is_the_polygons_distance(knots, n, cells, spread, seed):
    """Catches: a chain padded with a repeated vertex (a vertex count that is no multiple of the chain length)
    read as two segments that meet (the distance 0 of a contact where the polygons are apart), and pruning by
    the discs of groups, chains or edges that drops the nearest pair.

    The judge is shapely's distance between the same two polygons, at centres from just beyond ``r_max`` apart.
    """
    o = own_outline(knots, n=n)
    pitch = spread * o.r_max
    off = (cells[0] * pitch / math.hypot(*cells), cells[1] * pitch / math.hypot(*cells))
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-7, 7, 16), rng.uniform(-7, 7, 16)
    got = polygon_distance(o, off, a, b)
    ga = shapely.polygons([o.boundary(x) for x in a])
    gb = shapely.polygons([o.boundary(y, off) for y in b])
    np.testing.assert_allclose(got, shapely.distance(ga, gb), rtol=0, atol=1e-15)


def test_polygon_distance_reads_no_contact_into_a_chain_padding():
    """Catches: the padding bug itself, on one case the old evaluator answered 0 for polygons 77 mm apart."""
    rng = np.random.default_rng(1)
    for _ in range(9):  # the ninth random outline of this seed (64 chords, 66 vertices: no multiple of 8)
        k = rng.integers(2, 9)
        ds = np.sort(rng.uniform(-math.pi, math.pi, k))
        rs = rng.uniform(0.01, 0.1, k)
        n = int(rng.choice([64, 256, 1024, 4096]))
        pitch = rng.uniform(0.6, 2.2) * max(rs)
        off = tuple(rng.choice([-1, 0, 1], 2) * pitch)
        a, b = rng.uniform(-7, 7, 300), rng.uniform(-7, 7, 300)
    o = own_outline(list(zip(ds, rs)), n=n)
    assert o.n_vertices % 8 and math.hypot(*off) > o.r_max
    got = polygon_distance(o, off, a, b)
    ga = shapely.polygons([o.boundary(x) for x in a])
    gb = shapely.polygons([o.boundary(y, off) for y in b])
    want = shapely.distance(ga, gb)
    assert (want > 0.05).sum() > 0
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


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


def _h_leaves(meta, arr, oid="H", kind=None):
    rows = [i for i, r in enumerate(meta["regions"]) if r["obligation"] == oid and kind in (None, r["pair"])]
    return np.nonzero(np.isin(arr["region"], rows))[0]


def _lone_leaf(meta, arr, oid="H", kind=None):
    """A leaf of ``oid`` whose centre no other leaf of it covers (regions overlap, so most leaves have company)."""
    idx = _h_leaves(meta, arr, oid, kind)
    b, p = arr["box"][idx], arr["point"][idx]
    for k, (x, y) in enumerate(p):
        inside = (b[:, 0] <= x) & (x <= b[:, 2]) & (b[:, 1] <= y) & (y <= b[:, 3])
        if inside.sum() == 1:
            return int(idx[k])
    raise AssertionError("every H leaf centre is covered twice")


# ---------------------------------------------------------------------- verified
@pytest.mark.slow
def test_fresh_proof_verifies_and_counts_its_leaves(small):
    res = check_proof(small)
    assert res.verified, res.problems
    assert res.obligations["H"]["status"] == "verified" and res.obligations["H"]["leaves"] > 0
    assert res.obligations["D"]["status"] == "bound"
    assert 4.9e-3 < res.obligations["H"]["least_clearance_m"] < 8e-3  # the least clearance over H is 4.92 mm


@pytest.mark.slow
def test_fresh_proof_backs_b_and_r_with_leaves(small):
    """B's brackets and R's regions are re-checked, not taken on trust."""
    res = check_proof(small)
    assert res.obligations["B"]["status"] == "verified" and res.obligations["B"]["leaves"] > 0
    assert res.obligations["R"]["status"] == "verified" and res.obligations["R"]["leaves"] > 0
    cases = res.obligations["B"]["cases"]
    assert cases["capped"]["contact"] in ("proven", "within resolution")
    cert = json.loads(small.read_text())
    assert cases["capped"]["safe_end"] == cert["gamma_max"]["capped_bracket"][0]


@pytest.mark.slow
def test_committed_certificate_verifies_through_the_cli(capsys):
    """The committed proof of the paper's design (what CI re-checks) verifies: exit 0, B and R included."""
    assert main(["check-proof", str(COMMITTED), "--design", str(ROOT / "geometry" / "modboat.toml")]) == 0
    out = capsys.readouterr().out
    assert "VERIFIED" in out
    assert "  B: verified" in out and "  R: verified" in out
    assert "gamma_max capped: safe up to 2.76417, contact at 2.76423 (proven" in out


# ---------------------------------------------------------------------- claim B on the committed proof
@pytest.fixture
def capped_only(tmp_path):
    """The committed certificate and proof with B's uncapped cases taken out (about 1,400 B leaves to re-check).

    Its capped fans graze the first contact (the bisection's safe end), so
    many of their leaves close only on the checker's finer polygons.
    """
    cj = json.loads(COMMITTED.read_text())
    b = next(o for o in cj["obligations"] if o["id"] == "B")
    for case in ("uncapped", "uncapped_reverse"):
        b["details"].pop(case)
        cj["gamma_max"].pop(case)  # no figure without its bracket
        cj["gamma_max"].pop(f"{case}_bracket", None)
    for o in cj["obligations"]:
        if o["id"] not in ("B",):
            o["holds"] = False
    # the statements that follow from the claims follow them (the checker re-derives each)
    cj["verdict"] = "unsafe"
    if cj.get("x_by_model", {}).get(cj.get("transition")):
        cj["x_by_model"][cj["transition"]]["holds"] = False
    dst = tmp_path / "c.json"
    dst.write_text(json.dumps(cj))
    meta, arr = load_proof(COMMITTED.with_name("modboat.proof.npz"))
    wedge = [i for i, r in enumerate(meta["regions"]) if "wedge" in r["label"]]
    keep = ~np.isin(arr["region"], wedge)
    with open(tmp_path / "c.proof.npz", "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **{k: v[keep] for k, v in arr.items()})
    return dst


def _edit_b(path: Path, change):
    cj = json.loads(path.read_text())
    change(next(o for o in cj["obligations"] if o["id"] == "B")["details"]["capped"], cj)
    path.write_text(json.dumps(cj))


def test_capped_bracket_verifies_with_finer_polygons(capped_only):
    res = check_proof(capped_only)
    assert res.verified, res.problems
    assert res.obligations["B"]["refined"] > 0  # leaves that the 1,024-vertex polygons cannot close
    assert res.obligations["B"]["cases"]["capped"]["contact"] == "proven"


def test_widening_a_grazing_leaf_is_found_even_with_finer_polygons(capped_only):
    """Catches: refinement that accepts a leaf its own finest bound does not close."""
    def widen(meta, arr):
        rows = [i for i, r in enumerate(meta["regions"]) if r["obligation"] == "B"]
        idx = np.nonzero(np.isin(arr["region"], rows))[0]
        i = int(idx[np.argmin(arr["value"][idx])])  # the leaf nearest the contact
        p = arr["point"][i]
        h = 4.0 * max(arr["box"][i, 2] - arr["box"][i, 0], arr["box"][i, 3] - arr["box"][i, 1])
        arr["box"][i] = [p[0] - h, p[1] - h, p[0] + h, p[1] + h]
        arr["lipschitz"][i] = meta["r_max_m"] * 2 * h
    _rewrite(capped_only.with_name("c.proof.npz"), widen)
    res = check_proof(capped_only)
    assert not res.verified
    assert any(p.startswith("B:") and "does not close" in p for p in res.problems), res.problems


def test_raising_the_stated_gamma_max_is_found(capped_only):
    def raise_(c, cj):
        c["bracket"] = [c["bracket"][0] + 0.05, c["bracket"][1] + 0.05]
    _edit_b(capped_only, raise_)
    res = check_proof(capped_only)
    assert not res.verified
    assert any(p.startswith("B:") and "not covered" in p for p in res.problems), res.problems


def test_a_contact_witness_that_is_no_contact_is_found(capped_only):
    def move(c, cj):
        c["witness_rad"] = [0.3, 0.6]  # inside the fan, about 20 mm clear
    _edit_b(capped_only, move)
    res = check_proof(capped_only)
    assert not res.verified
    assert any("is not a contact" in p for p in res.problems), res.problems


def test_b_claimed_to_hold_below_a_ratio_in_use_is_found(capped_only):
    """The certificate says B holds, but its proven-safe ratio is below gamma(2) = 1.49 (read by the checker)."""
    def lower(c, cj):
        c["bracket"] = [1.3, 1.31]
        next(o for o in cj["obligations"] if o["id"] == "B")["holds"] = True
    _edit_b(capped_only, lower)
    res = check_proof(capped_only)
    assert not res.verified
    assert any("largest amplitude ratio in use (1.49" in p for p in res.problems), res.problems


@pytest.mark.slow
def test_dropping_r_leaves_is_found(small, tmp_path):
    cj = json.loads(small.read_text())
    for o in cj["obligations"]:
        if o["id"] != "R":
            o["holds"] = False
    b = next(o for o in cj["obligations"] if o["id"] == "B")
    b["details"] = {}
    cj["gamma_max"] = {}  # B states no bracket now: no figure of it either
    cj["verdict"] = "unsafe"  # the verdict follows the claims
    if cj.get("x_by_model", {}).get(cj.get("transition")):
        cj["x_by_model"][cj["transition"]]["holds"] = False
    dst = tmp_path / "r.json"
    dst.write_text(json.dumps(cj))
    shutil.copy(small.with_name("small.proof.npz"), tmp_path / "r.proof.npz")
    assert check_proof(dst).verified

    def drop(meta, arr):
        i = _lone_leaf(meta, arr, "R", "vertical")
        for k in arr:
            arr[k] = np.delete(arr[k], i, axis=0)
    _rewrite(tmp_path / "r.proof.npz", drop)
    res = check_proof(dst)
    assert not res.verified and res.obligations["R"]["status"] == "failed"
    assert any(p.startswith("R:") and "not covered" in p for p in res.problems), res.problems


# ---------------------------------------------------------------------- tampered
@pytest.mark.slow
def test_dropping_a_leaf_leaves_a_gap(h_only):
    def drop(meta, arr):
        i = _lone_leaf(meta, arr)
        for k in arr:
            arr[k] = np.delete(arr[k], i, axis=0)
    _rewrite(h_only.with_name("h.proof.npz"), drop)
    res = check_proof(h_only)
    assert not res.verified
    assert any("not covered" in p for p in res.problems), res.problems


@pytest.mark.slow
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


@pytest.mark.slow
def test_lowering_a_value_is_found(h_only):
    def lower(meta, arr):
        arr["value"][_h_leaves(meta, arr)[5]] -= 1e-3
    _rewrite(h_only.with_name("h.proof.npz"), lower)
    res = check_proof(h_only)
    assert not res.verified
    assert any("outside the stated error bounds" in p for p in res.problems), res.problems


@pytest.mark.slow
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
    # the checker reads the design from the certificate (hashed by itself), never from the proof's copy
    assert any("copy of the design sections is not the certificate's" in p for p in res.problems), res.problems
    assert any("r_max" in p for p in res.problems), res.problems


@pytest.mark.slow
def test_shrinking_r_max_is_found(h_only):
    def shrink(meta, arr):
        meta["r_max_m"] *= 0.5
        arr["lipschitz"] *= 0.5
    _rewrite(h_only.with_name("h.proof.npz"), shrink)
    res = check_proof(h_only)
    assert not res.verified
    assert any("r_max" in p for p in res.problems), res.problems


@pytest.mark.slow
def test_a_claim_without_leaves_fails(h_only):
    def empty(meta, arr):
        keep = ~np.isin(np.arange(len(arr["value"])), _h_leaves(meta, arr))
        for k in arr:
            arr[k] = arr[k][keep]
    _rewrite(h_only.with_name("h.proof.npz"), empty)
    res = check_proof(h_only)
    assert not res.verified and res.obligations["H"]["status"] == "failed"


def test_unreadable_inputs_exit_2(tmp_path, capsys):
    assert main(["check-proof", str(tmp_path / "missing.json")]) == 2
    bad = tmp_path / "b.json"
    bad.write_text(COMMITTED.read_text())
    (tmp_path / "b.proof.npz").write_bytes(b"not a zip")
    assert main(["check-proof", str(bad)]) == 2
    deep = tmp_path / "d.json"
    deep.write_text("[" * 1000 + "]" * 1000)
    assert main(["check-proof", str(deep)]) == 2
    assert "error" in capsys.readouterr().err


# ---------------------------------------------------------------------- a planted kernel bug
@pytest.mark.slow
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


# ---------------------------------------------------------------------- X under equal-speed motors
@pytest.mark.slow
@settings(max_examples=12, deadline=None)
@given(st.sampled_from(["horizontal", "vertical"]), st.floats(1.0, 3.0), st.integers(0, 2**32 - 1))
def test_equal_speed_regions_hold_every_path_between_boundary_sets(kind, ratio, seed):
    """Catches: checker regions that miss part of an equal-speed jump (diagonal leg, then axis leg).

    The judge is dense sampling of actual paths between random points of two boundary sets, tested with
    shapely against the regions the checker builds for that ordered pair of sets alone.
    """
    from modboat_verify.independent.check_proof import _boundary_sets, _jumps, read_design

    sections = TailDesign.modboat().to_sections()
    if kind == "vertical":  # tables whose only column ratio is this one
        sections = {**sections, "wake": {"alpha": [1.0, 1.0 / ratio], "gamma": [1.0, ratio], "beyond_table": "hold-last"}}
    d = read_design(sections)
    regs = [(lab, g) for k, lab, g in _jumps(d, "equal-speed") if k == kind]
    sets = _boundary_sets(d, kind, ratio if kind == "vertical" else 1.0)
    rng = np.random.default_rng(seed)
    for _ in range(12):
        (li, si), (lj, sj) = sets[rng.integers(len(sets))], sets[rng.integers(len(sets))]
        mine = shapely.union_all([g for lab, g in regs if f": {li} -> {lj}, " in lab]).buffer(1e-9)
        si, sj = np.asarray(si, dtype=float), np.asarray(sj, dtype=float)
        pts = []
        for _ in range(20):
            # a random point of each set (a convex combination of its vertices), or one of its vertices
            p = rng.dirichlet(np.ones(len(si))) @ si if rng.random() < 0.8 else si[rng.integers(len(si))]
            q = rng.dirichlet(np.ones(len(sj))) @ sj if rng.random() < 0.8 else sj[rng.integers(len(sj))]
            dd = q - p
            c = p + min(abs(dd[0]), abs(dd[1])) * np.sign(dd)
            t = np.linspace(0.0, 1.0, 50)[:, None]
            pts += [p + t * (c - p), c + t * (q - c)]
        pts = np.vstack(pts)
        inside = shapely.intersects(mine, shapely.points(pts))
        assert inside.all(), f"{li} -> {lj}: path points outside its regions, e.g. {pts[~inside][:3].tolist()}"


@pytest.mark.slow
def test_equal_speed_proof_verifies_and_a_wrong_model_does_not(tmp_path):
    """X under the equal-speed model is re-checked; the same leaves claimed for independent motors are not enough."""
    cert = certify(configurations=["square"], named_sweep=COARSE, tol=1e-5, precision=1e-3, transition="equal-speed")
    assert cert.obligation("X").holds
    write_report(cert, tmp_path, stem="es")
    write_proof(cert, tmp_path, stem="es")
    cj = json.loads((tmp_path / "es.json").read_text())
    for o in cj["obligations"]:
        o["holds"] = o["id"] == "X"
        if o["id"] == "B":
            o["details"] = {}
    cj["gamma_max"] = {}  # B states no bracket now: no figure of it either
    cj["verdict"] = "unsafe"  # what the claims left make it
    (tmp_path / "es.json").write_text(json.dumps(cj))
    res = check_proof(tmp_path / "es.json")
    assert res.verified, res.problems
    assert res.obligations["X"]["status"] == "verified" and res.obligations["X"]["leaves"] > 0

    # the same leaves do not cover X's regions under independent motors (the bounding boxes are larger)
    from modboat_verify.independent.check_proof import check_cover, read_design, required_regions

    meta, arr = load_proof(tmp_path / "es.proof.npz")
    d = read_design(meta["design"])
    need = required_regions(d, "independent", cert.margin_m)["X"]
    rows = [i for i, r in enumerate(meta["regions"]) if r["obligation"] == "X" and r["pair"] == "vertical"]
    leaves = arr["box"][np.isin(arr["region"], rows)]
    gaps = check_cover([(lab, g) for k, lab, g in need if k == "vertical"], leaves, "vertical", "X")
    assert gaps and "not covered" in gaps[0]


@pytest.mark.parametrize("bracket", [[1e308, None], [True, 2.0], [0.5, 0.6], ["2", 3.0], [2.0], None])
def test_malformed_b_brackets_are_input_errors(tmp_path, capsys, bracket):
    """A certificate whose gamma_max bracket is not two ratios in range is refused (exit 2), naming the field."""
    cj = json.loads(COMMITTED.read_text())
    next(o for o in cj["obligations"] if o["id"] == "B")["details"]["capped"]["bracket"] = bracket
    dst = tmp_path / "m.json"
    dst.write_text(json.dumps(cj))
    shutil.copy(COMMITTED.with_name("modboat.proof.npz"), tmp_path / "m.proof.npz")
    assert main(["check-proof", str(dst)]) == 2
    assert "details.capped.bracket" in capsys.readouterr().err


@pytest.mark.slow
def test_planted_search_bug_certifies_safe_but_the_check_fails(tmp_path):
    """The branch and bound is planted with the old seeding failure: a region it cannot seed is "safe, bound inf".

    Here every column region is read that way, so a gamma of 3.2 (truly touching) certifies V; the proof's
    writer covers the same regions with its own leaves, cannot close them, and the independent check fails.
    """
    import dataclasses

    from modboat_verify.proof import regions as pregions

    real = pregions.region_min

    def planted(design, kind, vertices, **kw):
        r = real(design, kind, vertices, **kw)
        if kind == "vertical":
            return dataclasses.replace(r, status="safe", lower_bound=math.inf)
        return r

    mp = pytest.MonkeyPatch()
    mp.setattr(pregions, "region_min", planted)
    try:
        cert = certify(gammas=[1.0, 3.2, 1.07], configurations=["square"], named_sweep=COARSE, tol=1e-4,
                       precision=1e-2)
    finally:
        mp.undo()
    assert cert.obligation("V").holds  # the planted search says the fans at ratio 3.2 are safe
    write_report(cert, tmp_path, stem="bug")
    write_proof(cert, tmp_path, stem="bug")
    res = check_proof(tmp_path / "bug.json")
    assert not res.verified
    assert res.obligations["V"]["status"] == "failed"
    assert any(p.startswith("V:") and "not covered" in p for p in res.problems), res.problems
