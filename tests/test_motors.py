"""Motor models at cycle changes: the design's declaration, the path sets, staged transitions, the simulator.

The judge of every released command is independent of the guard: the motors'
actual paths are sampled densely (equal-speed motors stepped in time at their
rate; independent motors over a grid of the spanned rectangle, every point of
which some timing visits) and each sample is measured with the shapely
reference (:func:`reference_clearance`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from _released import released_angles  # tests/_released.py
from hypothesis import given, note, settings, strategies as st

from modboat_verify import Lattice, TailDesign
from modboat_verify.errors import DesignError
from modboat_verify.kernel.checker import equal_speed_corner, region_min, transition_path, transition_region
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.model.design import ASSUMED_MOTOR_MODEL, MOTOR_MODELS
from modboat_verify.proof.regions import boundary_sets, transition_regions
from modboat_verify.runtime.guard import Guard

PI = math.pi
PAPER = TailDesign.modboat()  # declares phase-locked motors (tests/test_tolerances.py)
DESIGN = PAPER.replace(motors={"model": "independent"})  # the tests below judge the independent special case
REF_N = 720
REF_ERR = reference_error_bound(DESIGN, n=REF_N)
ROOT = Path(__file__).resolve().parents[1]
COLUMN = Lattice.from_ascii("#\n#")


def cmd(amps, phis=None, ids=None, period=1.5):
    ids = ids if ids is not None else list(range(1, len(amps) + 1))
    phis = phis if phis is not None else [0.0] * len(amps)
    return {"period_s": period, "boats": [{"id": i, "phi0": float(p), "amplitude": float(a)}
                                          for i, p, a in zip(ids, phis, amps)]}


# ---------------------------------------------------------------------------------- the judge
def equal_speed_samples(p, q, k=33):
    """The equal-speed path stepped in time: both motors at rate 1 from the same instant (not the checker's corner)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    t_end = float(np.max(np.abs(d)))
    ts = np.linspace(0.0, t_end, k)
    return p[None, :] + np.sign(d)[None, :] * np.minimum(ts[:, None], np.abs(d)[None, :])


def path_samples(p, q, model, k=17):
    if model == "synchronized":
        s = np.linspace(0.0, 1.0, k)[:, None]
        return np.asarray(p) + s * (np.asarray(q) - np.asarray(p))
    if model == "equal-speed":
        return equal_speed_samples(p, q, 2 * k)
    xs = np.linspace(p[0], q[0], k)
    ys = np.linspace(p[1], q[1], k)
    return np.array([(x, y) for x in xs for y in ys])


def judge(lattice, released, prev_boundary, model, k=9):
    """Least reference clearance (m) over every non-diagonal pair's cycle and actual cycle-change path."""
    idx, phi0, amp, lo, hi = released_angles(lattice, released)
    worst = (math.inf, None)
    for kind, a, b in lattice.pairs():
        if kind.startswith("diagonal"):
            continue  # settled by the diagonal bound (tested in test_guard)
        i, j = idx[a], idx[b]
        pts = [("cycle", path_samples((lo[i], lo[j]), (hi[i], hi[j]), "synchronized", k)),
               ("change", path_samples((prev_boundary[i], prev_boundary[j]), (hi[i], hi[j]), model, k))]
        for what, ps in pts:
            for x, y in ps:
                v = reference_clearance(DESIGN, kind, float(x), float(y), n=REF_N)
                if v < worst[0]:
                    worst = (v, (kind, a, b, what, float(x), float(y)))
    return worst


# ---------------------------------------------------------------------------------- declaration
def test_paper_design_file_and_packaged_copy_declare_phase_locked():
    text = (ROOT / "geometry" / "modboat.toml").read_text()
    packaged = (ROOT / "modboat_verify" / "data" / "modboat.toml").read_text()
    assert text == packaged
    assert "[motors]" in text and 'model = "phase-locked"' in text and "OUR ASSUMPTION" in text
    assert "Assumption 1" in text
    d = TailDesign.from_toml(ROOT / "geometry" / "modboat.toml")
    assert d == PAPER and d.motor_model == "phase-locked" and d.assumed_motor_model == "phase-locked"
    assert Guard(COLUMN).transition == "phase-locked"


def test_undeclared_model_is_assumed_independent_and_the_guard_follows_the_design():
    bare = TailDesign.from_dict({"tail": {"r_t": 0.0762}})
    assert bare.motor_model is None and bare.assumed_motor_model == ASSUMED_MOTOR_MODEL == "independent"
    assert "motors" not in bare.to_sections()
    assert Guard(COLUMN, bare).transition == "independent"
    eq = DESIGN.replace(motors={"model": "equal-speed", "slew_rate_rad_per_s": 8.0})
    assert Guard(COLUMN, eq).transition == "equal-speed"
    assert Guard(COLUMN, eq, transition="synchronized").transition == "synchronized"  # explicit override


@pytest.mark.parametrize("model", MOTOR_MODELS)
def test_motors_section_round_trips_through_sections_and_toml(tmp_path, model):
    from tests.test_design import toml_text

    skews = {"start_skew_s": 0.02, "clock_offset_s": 0.005} if model == "phase-locked" else {}
    d = DESIGN.replace(motors={"model": model, "slew_rate_rad_per_s": 6.5, **skews})
    assert d.motor_model == model and d.slew_rate == 6.5
    assert TailDesign.from_dict(d.to_sections(), name=d.name) == d
    p = tmp_path / "m.toml"
    p.write_text(f"name = {json.dumps(d.name)}\n" + toml_text(d.to_sections()))
    assert TailDesign.from_toml(p) == d
    assert d.content_hash() != DESIGN.content_hash()  # the model is part of what a certificate certifies


@pytest.mark.parametrize("motors, needle", [
    ({"model": "coordinated"}, "model='coordinated'"),
    ({"model": 3}, "model=3"),
    ({"model": "equal-speed"}, "slew_rate_rad_per_s"),
    ({"model": "equal-speed", "slew_rate_rad_per_s": 0.0}, "slew_rate_rad_per_s=0.0"),
    ({"model": "independent", "slew_rate_rad_per_s": float("nan")}, "slew_rate_rad_per_s=nan"),
    ({"model": "independent", "rate": 1.0}, "unknown key(s) ['rate']"),
    ({"slew_rate_rad_per_s": 1.0}, "must declare model"),
    ("fast", "[motors]='fast'"),
])
def test_motors_section_errors_name_field_and_value(motors, needle):
    with pytest.raises(DesignError) as e:
        TailDesign.from_dict({"motors": motors})
    assert needle in str(e.value)


# ---------------------------------------------------------------------------------- path sets
def test_issue_example_straight_segment_clears_equal_speed_path_overlaps():
    p, q = (0.0, 1.75), (1.72, 2.09)
    straight = min(reference_clearance(DESIGN, "vertical", *x, n=REF_N) for x in path_samples(p, q, "synchronized", 65))
    bent = min(reference_clearance(DESIGN, "vertical", *x, n=REF_N) for x in equal_speed_samples(p, q, 129))
    assert straight > REF_ERR and bent < -3e-3
    res = [region_min(None, "vertical", r, tol=1e-6) for r in transition_path(p, q, "equal-speed")]
    assert min(r.least_found for r in res) == pytest.approx(bent, abs=2e-4)
    assert region_min(None, "vertical", transition_region(p, q), tol=1e-6).status == "safe"


finite = st.floats(-4.0, 7.0, allow_nan=False)


@given(finite, finite, finite, finite)
def test_equal_speed_regions_contain_the_stepped_path(a0, b0, a1, b1):
    # Catches: a wrong corner (turning at the longer move's end, or the wrong diagonal sign), triangles
    # that miss the rounded corner, vertex orders the kernel reads as another polygon.
    shapely = pytest.importorskip("shapely")
    from shapely.geometry import Point, Polygon

    regs = transition_path((a0, b0), (a1, b1), "equal-speed")
    polys = [Polygon(r).buffer(1e-12) if len(np.unique(r, axis=0)) >= 3 else shapely.geometry.LineString(
        np.unique(r, axis=0) if len(np.unique(r, axis=0)) > 1 else np.vstack([r[0], r[0]])).buffer(1e-12) for r in regs]
    for x, y in equal_speed_samples((a0, b0), (a1, b1), 41):
        assert any(pg.covers(Point(x, y)) for pg in polys), (x, y)
    c = equal_speed_corner((a0, b0), (a1, b1))
    assert abs(abs(c[0] - a0) - abs(c[1] - b0)) < 1e-12  # the first leg is a diagonal


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(["horizontal", "vertical"]), st.integers(0, 2**31), st.sampled_from([1.0, 1.49]))
def test_equal_speed_obligation_regions_cover_every_path_between_boundary_sets(kind, seed, ratio):
    # Catches: a missing piece (sign or arrival order), a corner set that misses reachable corners, a
    # direction of jump left out (the equal-speed path from q to p is not the path from p to q reversed).
    pytest.importorskip("shapely")
    from shapely.geometry import LineString, Point, Polygon

    regs = _regions(kind, ratio)
    # a region is a polygon, a segment (a degenerate hull, e.g. ratio 1 columns on the diagonal) or a point
    polys = [Polygon(v).buffer(1e-9) if len(v) >= 3 else LineString(v).buffer(1e-9) if len(v) == 2
             else Point(v[0]).buffer(1e-9) for v in (np.asarray(r["vertices"]) for r in regs)]
    sets = boundary_sets(kind=kind, ratio=ratio)
    rng = np.random.default_rng(seed)
    i, j = rng.integers(0, len(sets), 2)
    p, q = _sample_in(sets[i][1], rng), _sample_in(sets[j][1], rng)
    for x, y in equal_speed_samples(p, q, 25):
        pt = Point(x, y)
        assert any(pg.covers(pt) for pg in polys), (sets[i][0], sets[j][0], p, q, (x, y))


_REG_CACHE: dict = {}


def _regions(kind, ratio):
    key = (kind, ratio)
    if key not in _REG_CACHE:
        _REG_CACHE[key] = transition_regions(kind=kind, transition="equal-speed", ratio=ratio)
    return _REG_CACHE[key]


def _sample_in(poly, rng):
    w = rng.dirichlet(np.ones(len(poly)))
    return tuple(w @ np.asarray(poly))


# ---------------------------------------------------------------------------------- the guard
@pytest.mark.parametrize("model", ["equal-speed", "independent", None])
def test_issue_example_is_not_passed_unchanged(model):
    design = DESIGN if model != "equal-speed" else DESIGN.replace(motors={"model": "equal-speed",
                                                                          "slew_rate_rad_per_s": 10.0})
    for mode in ("reject", "repair"):
        g = Guard(COLUMN, design, mode=mode)
        assert g.check(cmd([0.0, 1.75])).verdict == "pass"
        prev_b = g.previous_boundary
        d = g.check(cmd([1.72, 2.09]))
        assert not (d.verdict == "pass" and d.command == cmd([1.72, 2.09])), d.reasons
        assert judge(COLUMN, d.command, prev_b, g.transition, k=17)[0] > -REF_ERR
        if mode == "repair":
            assert d.verdict == "repaired" and d.reasons[0].startswith("staged 1/")


def test_synchronized_guard_passes_the_issue_example_as_before():
    g = Guard(COLUMN, transition="synchronized")
    g.check(cmd([0.0, 1.75]))
    assert g.check(cmd([1.72, 2.09])).verdict == "pass"


def test_column_reversal_under_independent_timing_is_staged_front_first(tmp_path):
    log = tmp_path / "audit.jsonl"
    g = Guard(COLUMN, DESIGN, mode="repair", audit_log=log, initial=cmd([0.5, 0.7]))
    target = cmd([0.5, 0.7], [PI, PI])  # swim forward, then reverse: both tails turn through the gap
    direct = judge(COLUMN, target, g.previous_boundary, "independent", k=17)[0]
    assert direct < -REF_ERR, "the direct reversal must collide for some timing (the reference says so)"
    verdicts = []
    for _ in range(4):
        prev_b = g.previous_boundary
        d = g.check(target)
        verdicts.append((d.verdict, d.reasons[0] if d.reasons else ""))
        assert judge(COLUMN, d.command, prev_b, "independent", k=17)[0] > -REF_ERR
        if d.verdict == "pass":
            break
    assert verdicts[-1][0] == "pass" and verdicts[-1][1].startswith("staged ")
    assert all(v == "repaired" and r.startswith("staged ") for v, r in verdicts[:-1])
    assert 2 <= len(verdicts) <= 3
    g.close()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    staged = [r for r in records if r.get("verdict") == "repaired"]
    assert staged and all(any(str(x).startswith("staged ") for x in r["reasons"]) for r in staged)
    first = Guard(COLUMN, DESIGN, mode="repair", initial=cmd([0.5, 0.7])).check(target)
    boats = {b["id"]: b for b in first.command["boats"]}
    assert boats[1]["phi0"] == PI and boats[2]["phi0"] == 0.0  # the front boat turns first


centrelines = st.sampled_from([0.0, PI])
amplitudes = st.floats(0.0, 2.5, allow_nan=False)


@st.composite
def sequences(draw):
    lat = draw(st.sampled_from([COLUMN, Lattice.from_ascii("#\n#\n#"), Lattice.from_ascii("##\n##"),
                                Lattice.from_ascii("#.\n##")]))
    seq = []
    for _ in range(draw(st.integers(2, 3))):
        # column boats share a centreline, as the paper's controller keeps them (claim A); amplitudes free
        cols = {c: draw(centrelines) for c in set(int(x) for x in lat.cells[:, 0])}
        phis = [cols[int(c)] for c in lat.cells[:, 0]]
        amps = draw(st.lists(amplitudes, min_size=lat.n, max_size=lat.n))
        seq.append(cmd(amps, phis, ids=list(lat.ids)))
    return lat, seq


@pytest.mark.slow
@settings(deadline=None)
@given(sequences(), st.sampled_from(["equal-speed", "independent"]))
def test_staged_or_not_every_release_is_safe_on_the_actual_motor_paths(session, model):
    # Catches: a stage that is not proven from the state before it, a plan that skips the last jump,
    # state that does not advance with the released stage, equal-speed pieces merged into the wrong pair.
    lat, seq = session
    g = Guard(lat, transition=model, mode="repair")
    for c in seq:
        for _ in range(3):  # the controller repeats its command while the guard stages
            prev_b = g.previous_boundary
            d = g.check(c)
            note(f"{d.verdict}: {d.reasons[:1]}")
            least, where = judge(lat, d.command, prev_b, model, k=7)
            assert least > -REF_ERR, (d.verdict, d.reasons[:1], where, least)
            if d.verdict == "pass":
                break


def test_staged_transitions_reach_the_command_count():
    # A fixed batch of column jumps whose one-step change fails under independent timing: each must be
    # staged, every stage judged by the reference, and the command reached within max_stages cycles.
    rng = np.random.default_rng(2026)
    staged_jumps = 0
    stages = 0
    for _ in range(120):
        p_from, p_to = rng.choice([0.0, PI], 2)
        a = rng.uniform(0.0, 2.5)
        first = cmd([a, min(2.5, a * rng.uniform(1.0, 1.49))], [p_from] * 2)
        c = rng.uniform(0.0, 2.5)
        target = cmd([c, min(2.5, c * rng.uniform(1.0, 1.49))], [p_to] * 2)
        g = Guard(COLUMN, DESIGN, mode="repair", initial=first)
        d = g.check(target)
        if d.verdict == "pass":
            continue
        staged_jumps += 1
        for _ in range(g.max_stages):
            assert d.verdict == "repaired" and d.reasons[0].startswith("staged "), d.reasons
            stages += 1
            prev_b = g.previous_boundary
            d = g.check(target)
            assert judge(COLUMN, d.command, prev_b, "independent", k=9)[0] > -REF_ERR
            if d.verdict == "pass":
                break
        assert d.verdict == "pass" and d.command == target
    print(f"staged transitions tested: {staged_jumps} jumps, {stages} intermediate commands")
    assert staged_jumps >= 10


def test_max_stages_one_disables_staging():
    g = Guard(COLUMN, DESIGN, mode="repair", max_stages=1, initial=cmd([0.5, 0.7]))
    d = g.check(cmd([0.5, 0.7], [PI, PI]))
    assert not any(r.startswith("staged") for r in d.reasons)
    with pytest.raises(ValueError, match="max_stages=0"):
        Guard(COLUMN, max_stages=0)


# ---------------------------------------------------------------------------------- certify and sim
def test_obligation_x_reports_every_model():
    from modboat_verify.proof.obligations import obligation_x

    r = obligation_x(DESIGN, tol=1e-3)
    models = r.details["models"]
    assert set(models) == set(MOTOR_MODELS) - {"phase-locked"} and r.details["transition"] == "independent"
    assert models["synchronized"]["holds"] and models["equal-speed"]["holds"]
    assert not models["independent"]["holds"] and not r.holds
    # the independent witness collides by the reference too
    w = models["independent"]["witness_rad"]
    assert reference_clearance(DESIGN, models["independent"]["pair"], *w, n=REF_N) < -REF_ERR


def test_plant_motor_option_is_checked_and_recorded():
    from modboat_verify.sim.plant import Plant
    from modboat_verify.sim.simulator import Simulator, setpoint_schedule
    from modboat_verify.model.controller import Setpoint

    with pytest.raises(ValueError, match="motors='fast'"):
        Plant(motors="fast")
    lat = Lattice.from_file("L")
    sim = Simulator(lat, plant=Plant(motors="equal-speed"),
                    guard=Guard(lat, DESIGN.replace(motors={"model": "equal-speed", "slew_rate_rad_per_s": 10.0}),
                                mode="repair"))
    r = sim.run(setpoint_schedule([(0.0, Setpoint(0.04, 0.0)), (6.0, Setpoint(0.04, PI))]), 15.0)
    assert r.info["plant_motors"] == "equal-speed" and r.info["transition"] == "equal-speed"
    assert r.contacts == []
