"""check-proof's re-check of the timing tolerances: its own band regions hold every skewed motor path, each safe
end is proven by its own search, and every tamper of the tolerances fails.

The judges are independent of the code under test: motor paths simulated in time from their definition (each motor
at the slew rate from its own start time, each waveform on its own clock), membership decided by shapely; the
tampers' expected answer is theirs (they must fail).
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from modboat_verify.independent import check_angles as cp
from modboat_verify.independent import check_tolerances as ct
from modboat_verify.independent.check_outline import own_outline
from modboat_verify.independent.check_statements import check_statements

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "proofs" / "certificates" / "modboat.json"
PI = math.pi
SLACK = 1e-8  # rad: membership is judged within this distance


@pytest.fixture(scope="module")
def committed():
    return json.loads(COMMITTED.read_text())


@pytest.fixture(scope="module")
def design(committed):
    return cp.read_design({k: v for k, v in committed["design"].items() if k not in ("name", "sha256")})


def _union(regs):
    return shapely.union_all([g.buffer(SLACK) for _, _, g in regs])


def _skewed_path(p, q, t_a, t_b, rate, k=41):
    """Both motors at ``rate`` towards ``q``, motor a from ``t_a``, motor b from ``t_b`` (s); sampled in time."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    t_end = max(t_a, t_b) + float(np.max(np.abs(d))) / rate
    ts = np.linspace(min(t_a, t_b), t_end, k)
    u = np.clip(rate * (ts - t_a), 0.0, abs(d[0]))
    v = np.clip(rate * (ts - t_b), 0.0, abs(d[1]))
    return np.stack([p[0] + np.sign(d[0]) * u, p[1] + np.sign(d[1]) * v], axis=1)


def _boundary_points(d, kind, ratio, rng, k):
    """Points where a pair can stand at a cycle boundary, drawn from the controller's definition, with phi0s."""
    out = []
    for _ in range(k):
        if kind == "vertical":
            p0 = float(rng.choice([0.0, PI]))
            a = rng.uniform(0, d.a_max)
            b = min(d.a_max, a * rng.uniform(1.0, ratio))
            out.append(((p0 + math.cos(p0) * a, p0 + math.cos(p0) * b), (p0, p0)))
        else:
            pa, pb = float(rng.choice([0.0, PI])), float(rng.choice([0.0, PI]))
            a, b = rng.uniform(0, d.a_max, 2)
            out.append(((pa + math.cos(pa) * a, pb + math.cos(pb) * b), (pa, pb)))
    return out


# ---------------------------------------------------------------------- the checker's bands hold the paths
@pytest.mark.parametrize("kind, ratio", [("horizontal", 1.0), ("vertical", 1.49)])
@pytest.mark.parametrize("sigma, delta", [(0.0, 0.0), (0.03, 0.0), (0.072, 0.01), (0.01, 0.073)])
def test_x_bands_hold_every_skewed_path_and_late_cycle(design, kind, ratio, sigma, delta):
    """Catches: a band narrower than the start skew or the clock offset makes it, a wrong axis, a bad cut."""
    cover = _union(ct.band_regions(design, "X", sigma, delta, kind=kind, ratio=ratio))
    rate, t_min = design.skews[0], design.skews[3]
    rng = np.random.default_rng(7)
    w = 1.0 - math.cos(2 * PI / t_min * delta)
    starts = _boundary_points(design, kind, ratio, rng, 30)
    ends = _boundary_points(design, kind, ratio, rng, 30)
    for (p, p0), (q, _) in zip(starts, ends):
        t_b = float(rng.uniform(-sigma, sigma))
        pts = [*_skewed_path(p, q, 0.0, t_b, rate)]
        if delta:  # one boat still on its old cycle, up to A_max (1 - cos(w delta)) back towards its centreline
            for axis in (0, 1):
                tail = np.array(p, float)
                tail[axis] -= math.cos(p0[axis]) * abs(p[axis] - p0[axis]) * w
                pts.append(tail)
        for x, y in pts:
            assert cover.covers(shapely.Point(x, y)), (p, q, t_b, (x, y))


@pytest.mark.parametrize("delta", [0.0, 0.01, 0.04, 0.0731])
def test_h_and_v_bands_hold_waveforms_on_offset_clocks(design, delta):
    """Catches: a cycle band that misses a boat whose clock runs up to delta off (either sign, any period)."""
    rng = np.random.default_rng(3)
    t_min, t_max = design.skews[3], 3.0
    h = _union(ct.band_regions(design, "H", 0.0, delta))
    amax = design.a_max
    for _ in range(400):
        p0a, p0b = rng.choice([0.0, PI]), rng.choice([0.0, PI])
        aa, ab = rng.uniform(0, amax, 2)
        th, off = rng.uniform(0, 2 * PI), rng.uniform(-delta, delta)
        w = rng.uniform(2 * PI / t_max, 2 * PI / t_min)
        pt = shapely.Point(p0a + aa * math.cos(th) * math.cos(p0a), p0b + ab * math.cos(th - w * off) * math.cos(p0b))
        assert h.covers(pt), (p0a, p0b, aa, ab, th, off)
    for r in design.ratios():
        v = _union(ct.band_regions(design, "V", 0.0, delta, ratio=r))
        for _ in range(150):
            p0 = float(rng.choice([0.0, PI]))
            a = rng.uniform(0, amax)
            b = min(amax, a * rng.uniform(1.0, r))
            th, off = rng.uniform(0, 2 * PI), rng.uniform(-delta, delta)
            w = rng.uniform(2 * PI / t_max, 2 * PI / t_min)
            pt = shapely.Point(p0 + a * math.cos(th) * math.cos(p0), p0 + b * math.cos(th - w * off) * math.cos(p0))
            assert v.covers(pt), (r, p0, a, b, th, off)


def test_a_band_half_as_wide_is_caught(design, monkeypatch):
    """Planted bug: the checker's X bands half as wide as the start skew makes them; the skewed path leaves them."""
    p, q = (0.4879, 0.5696), (2.3109, 2.1378)  # column phi0=0 at amplitudes (0.49, 0.57) to phi0=pi at (0.83, 1.00)
    pts = np.vstack([_skewed_path(p, q, 0.0, tb, design.skews[0], k=161) for tb in (-0.15, 0.15)])
    good = _union(ct.band_regions(design, "X", 0.15, 0.0, kind="vertical", ratio=1.49))
    assert all(good.covers(shapely.Point(x, y)) for x, y in pts)
    real = cp._band_widths
    monkeypatch.setattr(cp, "_band_widths", lambda d, s=None, c=None: tuple(x / 2 for x in real(d, s, c)))
    half = _union(ct.band_regions(design, "X", 0.15, 0.0, kind="vertical", ratio=1.49))
    assert not all(half.covers(shapely.Point(x, y)) for x, y in pts)


def test_the_checkers_bands_are_the_producers(design):
    """Catches: the checker and certify widening the paths differently (the checker would prove other regions)."""
    from modboat_verify.model.design import TailDesign
    from modboat_verify.proof.band_regions import (column_band_regions, horizontal_band_regions,
                                                   phase_locked_transition_regions)

    td = TailDesign.modboat()

    def theirs(regs):
        out = []
        for r in regs:
            v = np.asarray(r["vertices"], float)
            out.append(shapely.Polygon(v) if len(v) >= 3 else shapely.LineString(v) if len(v) == 2 else
                       shapely.Point(v[0]))
        return shapely.union_all(out)

    for sigma, delta in ((0.01, 0.01), (0.0719, 0.01), (0.01, 0.0731)):
        mine = shapely.union_all([g for _, _, g in ct.band_regions(design, "X", sigma, delta, kind="vertical",
                                                                     ratio=1.49)])
        prod = theirs(phase_locked_transition_regions(td, kind="vertical", ratio=1.49, start_skew_s=sigma,
                                                      clock_offset_s=delta))
        assert mine.symmetric_difference(prod).area < 1e-6
    mine = shapely.union_all([g for _, _, g in ct.band_regions(design, "H", 0.0, 0.05)])
    assert mine.symmetric_difference(theirs(horizontal_band_regions(td, clock_offset_s=0.05))).area < 1e-6
    mine = shapely.union_all([g for _, _, g in ct.band_regions(design, "V", 0.0, 0.05, ratio=1.49)])
    prod = theirs(column_band_regions(td, 1.49, clock_offset_s=0.05, phi0=0.0)
                  + column_band_regions(td, 1.49, clock_offset_s=0.05, phi0=PI))
    assert mine.symmetric_difference(prod).area < 1e-6


# ---------------------------------------------------------------------- the committed certificate
def _statements(cert):
    raw = {k: v for k, v in cert["design"].items() if k not in ("name", "sha256")}
    d = cp.read_design(raw)
    need = cp.required_regions(d, cert["transition"], cert["margin_m"], cp.b_brackets(cert))
    summary = {}
    for o in cert["obligations"]:
        if o.get("holds") and o["id"] in ("H", "V", "B", "X", "R"):
            summary[o["id"]] = {"status": "verified", "least_bound_m": 0.0, "lowest": []}
        elif o["id"] == "D":
            summary["D"] = {"status": "bound"}
    return check_statements(cert, d, summary, need, cert["margin_m"], cert["transition"],
                            cert["rigour"]["kernel_error_m"], own_outline(d.knots, n=1024), d.r_max)


def test_the_committed_tolerances_are_re_derived(committed):
    problems, rows = _statements(committed)
    assert problems == [], problems
    status = {r["statement"]: r["status"] for r in rows}
    for key in ("start_skew_s", "clock_offset_s"):
        for what in ("safe_up_to", "unsafe_at and binding", "declared_within"):
            assert status[f"tolerances.{key}.{what}"] == "re-derived", (key, what)
        assert status[f"tolerances.{key} bracket"] == "re-derived"
    assert status["tolerances.hints"] == "not checked"
    assert "tolerances" in next(r["detail"] for r in rows if r["statement"] == "verdict")


def _tamper(committed, change):
    cert = copy.deepcopy(committed)
    change(cert["tolerances"])
    problems, rows = _statements(cert)
    return problems


def test_a_raised_safe_end_fails_by_the_checkers_own_search(committed):
    """The start skew's bracket moved up past the contact (72.5 ms): the checker's search finds it at 72.8 ms."""
    def change(t):
        t["start_skew_s"]["safe_up_to"], t["start_skew_s"]["unsafe_at"] = 0.0728, 0.0735
    problems = _tamper(committed, change)
    assert any("tolerances.start_skew_s: safe_up_to=72.8 ms: the checker finds a contact" in p
               for p in problems), problems


def test_a_raised_safe_end_alone_breaks_the_bracket(committed):
    problems = _tamper(committed, lambda t: t["clock_offset_s"].update(safe_up_to=0.08))
    assert any("unsafe_at=0.07375" in p and "is not above safe_up_to=0.08" in p for p in problems), problems


def test_an_edited_witness_fails(committed):
    # moved to a clear point of the same band region family: no contact there
    problems = _tamper(committed, lambda t: t["start_skew_s"]["binding"].update(witness_rad=[0.3, 0.35]))
    assert any("tolerances.start_skew_s: the binding witness (0.300000, 0.350000)" in p and "is no contact" in p
               for p in problems), problems
    # moved outside every band region of its claim, pair and ratio
    problems = _tamper(committed, lambda t: t["clock_offset_s"]["binding"].update(witness_rad=[2.9, 0.2]))
    assert any("lies in no V vertical band region of ratio 1.49" in p for p in problems), problems


def test_an_edited_binding_pair_ratio_or_claim_fails(committed):
    problems = _tamper(committed, lambda t: t["start_skew_s"]["binding"].update(pair="horizontal", ratio=None))
    assert any("tolerances.start_skew_s: the binding witness" in p and "is no contact" in p for p in problems), \
        problems
    problems = _tamper(committed, lambda t: t["start_skew_s"]["binding"].update(ratio=1.2))
    assert any("binding ratio 1.2 is not an amplitude ratio in use" in p for p in problems), problems
    problems = _tamper(committed, lambda t: t["start_skew_s"]["binding"].update(claim="H"))
    assert any("binding claim 'H' is not one of the claims ['X']" in p for p in problems), problems
    problems = _tamper(committed, lambda t: t["clock_offset_s"]["binding"].update(ratio=1.0))
    assert any("tolerances.clock_offset_s:" in p and ("lies in no V vertical band region of ratio 1" in p
                                                      or "is no contact" in p) for p in problems), problems


def test_edited_tolerance_figures_fail(committed):
    cases = [
        (lambda t: t["start_skew_s"].update(declared_within=False), "declared_within=False"),
        (lambda t: t["clock_offset_s"].update(start_skew_s=0.0), "start_skew_s=0.0 (held fixed)"),
        (lambda t: t["start_skew_s"].update(search_up_to=2.0), "search_up_to=2.0"),
        (lambda t: t.update(slew_rate_rad_per_s=20.0), "slew_rate_rad_per_s=20.0"),
        (lambda t: t["declared"].update(clock_offset_s=0.0), "declared.clock_offset_s=0.0"),
        (lambda t: t["clock_offset_s"].update(claims=["X"]), "claims=['X']"),
        (lambda t: t["start_skew_s"].update(unsafe_at=0.09), "wider than its precision"),
        (lambda t: t["start_skew_s"]["binding"].update(witness_clearance_m=0.004), "is no contact (above the margin"),
    ]
    for change, words in cases:
        problems = _tamper(committed, change)
        assert any(words in p for p in problems), (words, problems)


def test_a_safe_verdict_without_its_tolerances_fails(committed):
    cert = copy.deepcopy(committed)
    cert.pop("tolerances")
    problems, _ = _statements(cert)
    assert any("states no timing tolerances" in p for p in problems), problems
    assert any("the verdict 'safe' does not follow" in p and "tolerances" in p for p in problems), problems


def test_a_declared_skew_above_its_proven_tolerance_makes_the_verdict_unsafe(committed):
    """Bracket, witness and all moved below the declared 10 ms: the checker proves it, so 'safe' cannot follow."""
    cert = copy.deepcopy(committed)
    t = cert["tolerances"]["start_skew_s"]
    t.update(safe_up_to=0.005, unsafe_at=0.0055, declared_within=False)
    t["binding"]["status"] = "undecided"  # no contact claimed at 5.5 ms: the search stopped there
    problems, rows = _statements(cert)
    assert any("the verdict 'safe' does not follow" in p and "not within the tolerances" in p for p in problems), \
        problems
    status = {r["statement"]: r["status"] for r in rows}
    assert status["tolerances.start_skew_s.safe_up_to"] == "re-derived"
    assert status["tolerances.start_skew_s.unsafe_at"] == "not checked"


@pytest.mark.slow
def test_check_proof_end_to_end_fails_a_tampered_tolerance(tmp_path, committed):
    """The command itself: a raised safe end turns VERIFIED into FAILED, and the output names the statement."""
    import shutil
    import subprocess
    import sys

    cert = copy.deepcopy(committed)
    cert["tolerances"]["start_skew_s"].update(safe_up_to=0.0728, unsafe_at=0.0735)
    dst = tmp_path / "c.json"
    dst.write_text(json.dumps(cert))
    shutil.copy(COMMITTED.with_name("modboat.proof.npz"), tmp_path / "c.proof.npz")
    out = subprocess.run([sys.executable, "-m", "modboat_verify.independent", "check-proof", str(dst)],
                         capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "FAILED" in out.stdout and "tolerances.start_skew_s: safe_up_to=72.8 ms" in out.stdout


def test_the_own_search_closes_on_finer_polygons_only_what_they_prove(design):
    """prove_region's finer polygons: a point the coarse polygons' error keeps open is proven on the finer ones,
    and one whose margin is above the finer bound too is not (the point cannot be split: undecided).

    Catches: the fallback skipping the finer evaluation, or closing a box on the coarse distance with the finer
    polygons' (smaller) error.
    """
    from modboat_verify.independent.check_outline import polygon_distance
    from modboat_verify.independent.check_search import prove_region

    coarse, fine = own_outline(design.knots, n=1024), own_outline(design.knots, n=4096)
    off = design.offset("vertical")
    p = (0.9, 1.3)
    d_c = float(polygon_distance(coarse, off, [p[0]], [p[1]])[0]) - 2 * coarse.chord_error - 1e-12
    d_f = float(polygon_distance(fine, off, [p[0]], [p[1]])[0]) - 2 * fine.chord_error - 1e-12
    assert d_f > d_c + 2e-7  # the finer bound is higher: there is room between the two
    margin = 0.5 * (d_c + d_f)
    pt = shapely.Point(p)
    assert prove_region(design, coarse, "vertical", pt, margin)[0] == "undecided"
    assert prove_region(design, coarse, "vertical", pt, margin, finer=(fine,))[0] == "proven"
    assert prove_region(design, coarse, "vertical", pt, d_f + 1e-9, finer=(fine,))[0] == "undecided"
