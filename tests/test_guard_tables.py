"""The guard's certified tables: what they certify covers what they settle, and what they settle is safe.

Two tables settle checks without a region search (``modboat_verify/runtime/cells.py``): the cycle cells
(under phase-locked motors, the hexagons of every amplitude pair of a cell) and the leg cells of
boundary-angle space (every cycle change, a stop plan's among them, is settled when each cell its legs
pass through is certified).  The judges here do not use the guard's kernels: shapely decides whether
sampled points lie in the certified polygons, and the shapely reference clearance
(:func:`reference_clearance`) is sampled along the regions and along motor paths simulated in time from
the declared phase-locked model (each motor at the slew rate from its own start time, within the
declared start skew; each waveform on its own clock, within the declared clock offset).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st

from modboat_verify import Lattice, TailDesign
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.runtime import _guard_kernels
from modboat_verify.runtime.guard import Guard

PI = math.pi
DESIGN = TailDesign.modboat()
REF_N = 720
REF_ERR = reference_error_bound(DESIGN, n=REF_N)
L = Lattice.from_file("L")
H = 2.0**-5  # the guard's default cell_rad
PAD = 1e-12  # rad: shapely membership within this distance (the tables' polygons are rounded)

_GUARDS: dict = {}


def least_reference(kind: str, pts) -> float:
    """Least reference clearance (m) over the points ``(phi_a, phi_b)`` (rad)."""
    return min(reference_clearance(DESIGN, kind, float(x), float(y), n=REF_N) for x, y in np.asarray(pts))


def guard(key: str) -> Guard:
    """Guards shared by the examples (built once: the tables cost seconds)."""
    if key not in _GUARDS:
        _GUARDS[key] = {"L": lambda: Guard(L), "L exact": lambda: Guard(L, cell_rad=None),
                        "column": lambda: Guard(Lattice.from_ascii("#\n#")),
                        "row": lambda: Guard(Lattice.from_ascii("##"))}[key]()
    return _GUARDS[key]


def steps(x: float, k: int) -> float:
    """``x`` moved by ``k`` float steps (negative: down)."""
    for _ in range(abs(k)):
        x = math.nextafter(x, math.inf if k > 0 else -math.inf)
    return x


def angles(lo: float = 0.0, hi: float = PI):
    """Angles in ``[lo, hi]`` (rad), with grid lines of the cells and multiples of pi/4 a few float steps either side."""
    special = st.one_of(st.integers(0, int(PI / H) + 1).map(lambda i: i * H),
                        st.integers(0, 4).map(lambda i: i * PI / 4))
    near = st.tuples(special, st.integers(-3, 3)).map(lambda t: steps(t[0], t[1]))
    return st.one_of(st.floats(lo, hi), near).map(lambda x: min(hi, max(lo, x)))


# ------------------------------------------------------------------------------------------- cycle cells
@pytest.mark.parametrize("e", [DESIGN.clock_offset_s * 2 * PI / DESIGN.period_min_s, 0.5, 2.0])
def test_banded_cell_polygons_cover_every_hexagon_of_their_cell(e):
    # Every phase-locked cycle (the hexagon |c - c'| <= e of the two waveforms' phases) whose amplitudes lie
    # in a cell lies in the union of the cell's two polygons; would catch a polygon built from the cell's
    # far corner alone, or a half that misses the band near the centre.
    q = 80
    kinds = np.array([0], dtype=np.int64)
    rows = 4 * q * q * 2
    rx, ry = np.zeros((rows, 8)), np.zeros((rows, 8))
    nv = np.zeros(rows, dtype=np.int64)
    _guard_kernels.banded_cell_regions(kinds, q, H, e, rx, ry, nv, np.zeros(rows, dtype=np.int64),
                                       np.empty(48), np.empty(48), np.empty(20, dtype=np.int64))
    assert np.all((nv >= 3) & (nv <= 8))
    rng = np.random.default_rng(11)
    for c in range(4):
        pa, pb = (PI if c >= 2 else 0.0), (PI if c % 2 else 0.0)
        for qa, qb in [(0, 0), (0, 79), (79, 0), (40, 41), (79, 79), (13, 5)]:
            r0 = ((c * q + qa) * q + qb) * 2
            polys = shapely.union_all([shapely.Polygon(np.c_[rx[r, :nv[r]], ry[r, :nv[r]]]).buffer(PAD)
                                       for r in (r0, r0 + 1)])
            amps = [(qa * H, qb * H), ((qa + 1) * H, (qb + 1) * H), (qa * H, (qb + 1) * H)]
            amps += [((qa + rng.random()) * H, (qb + rng.random()) * H) for _ in range(3)]
            for aa, ab in amps:
                # the hexagon's vertices and points of its band, both halves
                cs = np.r_[-1, -1, 1 - e, 1, 1, -1 + e, rng.uniform(-1, 1, 12)]
                dev = np.r_[0, e, 0, 0, -e, 0, rng.uniform(-e, e, 12)]
                cps = np.clip(cs + dev, -1, 1)
                pts = np.c_[pa + math.cos(pa) * aa * cs, pb + math.cos(pb) * ab * cps]
                assert all(polys.covers(shapely.Point(p)) for p in pts), (c, qa, qb, aa, ab)


def test_in_phase_cell_polygons_miss_the_phase_locked_hexagons():
    # Planted bug: the in-phase table (segments' polygons) used for phase-locked cycles.  The judge of the
    # test above must see the hexagon's band points outside it.
    q = 80
    rows = 4 * q * q * 2
    rx, ry = np.zeros((rows, 4)), np.zeros((rows, 4))
    _guard_kernels.cell_regions(np.array([0], dtype=np.int64), q, H, rx, ry, np.zeros(rows, dtype=np.int64))
    e = DESIGN.clock_offset_s * 2 * PI / DESIGN.period_min_s
    qa, qb = 40, 41
    r0 = (qa * q + qb) * 2
    polys = shapely.union_all([shapely.Polygon(np.c_[rx[r], ry[r]]).buffer(PAD) for r in (r0, r0 + 1)])
    aa, ab = (qa + 0.5) * H, (qb + 0.5) * H
    cs = np.r_[-1, 1 - e, 1, -1 + e]
    cps = np.r_[-1 + e, 1, 1 - e, -1]
    pts = np.c_[aa * cs, ab * cps]
    assert not all(polys.covers(shapely.Point(p)) for p in pts)


# --------------------------------------------------------------------------------------------- leg cells
def _grown_cell(lgeo, band, orient, i, j):
    """The cell's box as the docs define it: the cell, grown by the band box of its orientation and LEG_GROW."""
    o, h = lgeo[0], lgeo[1]
    wa, wb = (band[1], band[0]) if orient == 0 else (band[0], band[1])
    g = _guard_kernels.LEG_GROW
    return shapely.box(o + i * h - wa - g, o + j * h - wb - g, o + (i + 1) * h + wa + g, o + (j + 1) * h + wb + g)


@settings(max_examples=40, deadline=None)
@given(a0=angles(), b0=angles(), a1=angles(), b1=angles(), orient=st.sampled_from([0, 1]))
def test_leg_cells_hold_every_point_of_the_swept_segment(a0, b0, a1, b1, orient):
    # The cells a segment is looked up in must hold the segment swept by the kernel's own box (band widths
    # plus the corner slack and 1e-12 rad): every sampled point, including the ends on grid lines and
    # float steps beside them; would catch a column range rounded inwards or a missing end column.
    g = guard("column")
    lgeo, band = g._lgeo, g._band
    cols = np.zeros((int(lgeo[3]), 3), dtype=np.int64)
    c = _guard_kernels.leg_cells(lgeo, a0, b0, a1, b1, cols)
    assert c >= 1
    cells = shapely.union_all([_grown_cell(lgeo, band, orient, i, j)
                               for i, j0, j1 in cols[:c] for j in range(j0, j1 + 1)])
    wa, wb = (band[1], band[0]) if orient == 0 else (band[0], band[1])
    wa, wb = wa + 1e-12 + 1e-14, wb + 1e-12 + 1e-14
    ts = np.r_[0.0, 1.0, np.linspace(0.0, 1.0, 17), np.random.default_rng(0).random(8)]
    for t in ts:
        x, y = a0 + t * (a1 - a0), b0 + t * (b1 - b0)
        for sx in (-1, 0, 1):
            for sy in (-1, 0, 1):
                p = shapely.Point(x + sx * wa, y + sy * wb)
                assert cells.distance(p) <= 1e-15, (t, sx, sy, cells.distance(p))


def test_leg_cells_refuse_what_leaves_the_grid():
    g = guard("column")
    cols = np.zeros((int(g._lgeo[3]), 3), dtype=np.int64)
    assert _guard_kernels.leg_cells(g._lgeo, 0.0, 0.0, 4.0, 1.0, cols) == -1
    assert _guard_kernels.leg_cells(g._lgeo, -1.0, 0.0, 1.0, 1.0, cols) == -1
    assert _guard_kernels.jump_bound(g._ltab, g._lgeo, 0, 3, 0.0, 0.0, 5.0, 0.0, 0.0) == -math.inf


def _skewed_paths(p, q, rate, sigma, k=11):
    """Motor paths from p to q (rad), both at ``rate``, motor b starting ``dt`` after a, for dt in [-sigma, sigma]."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    out = []
    for dt in np.linspace(-sigma, sigma, 5):
        t_a, t_b = max(0.0, -dt), max(0.0, dt)
        ts = np.linspace(0.0, max(t_a, t_b) + float(np.max(np.abs(d))) / rate, k)
        u = np.clip(rate * (ts - t_a), 0.0, abs(d[0]))
        v = np.clip(rate * (ts - t_b), 0.0, abs(d[1]))
        out.append(np.c_[p[0] + np.sign(d[0]) * u, p[1] + np.sign(d[1]) * v])
    return np.concatenate(out)


def _legs_swept(a0, b0, a1, b1, band, k=5):
    """Points of the region the guard's exact check takes for a phase-locked jump (the docs' definition)."""
    da, db = a1 - a0, b1 - b0
    if abs(da) <= abs(db):
        corner, (wa, wb) = (a1, b0 + math.copysign(abs(da), db)), (band[1], band[0])
    else:
        corner, (wa, wb) = (a0 + math.copysign(abs(db), da), b1), (band[0], band[1])
    pts = []
    for p, q in (((a0, b0), corner), (corner, (a1, b1))):
        for t in np.linspace(0.0, 1.0, k):
            for sx in (-1, 0, 1):
                for sy in (-1, 0, 1):
                    pts.append((p[0] + t * (q[0] - p[0]) + sx * wa, p[1] + t * (q[1] - p[1]) + sy * wb))
    return np.array(pts)


@settings(max_examples=6, deadline=None)
@given(kind=st.sampled_from(["vertical", "horizontal"]), a0=angles(), b0=angles(), a1=angles(), b1=angles())
def test_a_jump_the_leg_table_settles_clears_by_its_bound_along_every_motor_path(kind, a0, b0, a1, b1):
    # The bound the table reports for a phase-locked jump is below the reference clearance over the
    # region the exact check would take and along paths the motors can actually run (skewed starts).
    g = guard("column" if kind == "vertical" else "row")
    k = g._codes[0]
    bound = _guard_kernels.jump_bound(g._ltab, g._lgeo, k, 3, a0, b0, a1, b1, 0.0)
    if not bound > 0.0:
        return  # not settled by the table: the exact check decides (tests/test_guard.py)
    pts = np.r_[_legs_swept(a0, b0, a1, b1, g._band),
                _skewed_paths((a0, b0), (a1, b1), DESIGN.slew_rate, DESIGN.start_skew_s)]
    least = least_reference(kind, pts)
    assert least > bound - REF_ERR, (bound, least)


def test_a_leg_table_without_the_band_is_caught_by_the_motor_paths():
    # Planted bug: the legs' cells not swept by the band box (the equal-speed table used for phase-locked
    # motors).  For this jump of a column (found by a search) it reports 44.4 mm, but with the front motor
    # starting up to the declared skew before the rear one the tails come 0.6 mm closer than that.
    g = guard("column")
    k = g._codes[0]
    from modboat_verify.runtime.cells import _leg_table

    narrow, _ = _leg_table(g.checker, {int(k)}, H, 1e-3, 2000, 1, g._band)  # model 1: no band box
    narrow = np.stack([narrow[:, 0], narrow[:, 0]], axis=1).copy()  # the same cells for both orientations
    a0, b0, a1, b1 = 1.2733121392588782, 0.8330095974930866, 2.211332850720083, 0.9684171591731631
    wrong = _guard_kernels.jump_bound(narrow, g._lgeo, k, 3, a0, b0, a1, b1, 0.0)
    least = least_reference("vertical", _skewed_paths((a0, b0), (a1, b1), DESIGN.slew_rate, DESIGN.start_skew_s,
                                                      k=41))
    assert wrong > 0.0 and least < wrong - REF_ERR  # the planted table claims more than the motors keep
    real = _guard_kernels.jump_bound(g._ltab, g._lgeo, k, 3, a0, b0, a1, b1, 0.0)
    assert real <= least + REF_ERR  # the guard's own table does not


# ------------------------------------------------------------------------------------------------ plans
def _cycle_points(phi0, amp, i, j, k=13):
    """Angles of boats i, j over one cycle on clocks up to the declared offset apart (rad)."""
    w = 2 * PI / DESIGN.period_min_s
    ts = np.linspace(0.0, 2 * PI / w, k)
    out = []
    for delta in np.linspace(-DESIGN.clock_offset_s, DESIGN.clock_offset_s, 3):
        out.append(np.c_[phi0[i] + math.cos(phi0[i]) * amp[i] * np.cos(w * ts),
                         phi0[j] + math.cos(phi0[j]) * amp[j] * np.cos(w * (ts + delta))])
    return np.concatenate(out)


def oracle(lattice, phi0, amp, prev_boundary):
    """Least reference clearance (m) of one command run from ``prev_boundary``: its cycle and its jump."""
    idx = {b: n for n, b in enumerate(lattice.ids)}
    end = phi0 + np.cos(phi0) * amp
    worst = math.inf
    for kind, a, b in lattice.pairs():
        if kind.startswith("diagonal"):
            continue  # settled by the disc bound (tests/test_guard.py checks it)
        i, j = idx[a], idx[b]
        pts = np.r_[_cycle_points(phi0, amp, i, j),
                    _skewed_paths((prev_boundary[i], prev_boundary[j]), (end[i], end[j]), DESIGN.slew_rate,
                                  DESIGN.start_skew_s)]
        worst = min(worst, least_reference(kind, pts))
    return worst


def _check_plan_from(amps, phis):
    g, exact = guard("L"), guard("L exact")
    phi0, amp = np.array(phis, float), np.array(amps, float)
    plan = g._plan_from((1.5, phi0, amp))
    fresh = exact._plan_from((1.5, phi0, amp))
    if plan is None:
        return plan, fresh
    prev = g._boundary(phi0, amp)
    for _, p_j, a_j in plan:
        # proven by the checker itself, with no table and the full budget
        assert exact._assess(p_j, a_j, prev).safe
        # and safe along what the motors do
        assert oracle(L, p_j, a_j, prev) > -REF_ERR
        prev = g._boundary(p_j, a_j)
    assert not plan[-1][2].any()
    return plan, fresh


@settings(max_examples=3, deadline=None)
@given(st.lists(st.floats(0.0, 2.5), min_size=5, max_size=5), st.lists(st.sampled_from([0.0, PI]), min_size=5,
                                                                       max_size=5))
def test_a_plan_the_tables_prove_is_proven_exactly_and_safe_along_the_motor_paths(amps, phis):
    # A stop plan settled by the tables is one the checker without tables proves too, and the dense
    # reference along simulated motor paths confirms it; would catch a table that certifies a cell it
    # does not cover (the plan would fail the exact check or the reference).
    _check_plan_from(amps, phis)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 2.5), min_size=5, max_size=5), st.lists(st.sampled_from([0.0, PI]), min_size=5,
                                                                       max_size=5))
def test_plans_the_tables_prove_many_states(amps, phis):
    _check_plan_from(amps, phis)


def test_the_tables_find_the_plans_the_exact_checker_finds_on_the_controller_walk():
    # Faster must not mean more rejections: on the controller's walk every state the exact checker has a
    # one-step stop for, the tables prove one too (the same plan).
    from modboat_verify.model.controller import command_for_wrench

    g, exact = guard("L"), guard("L exact")
    rng = np.random.default_rng(5)
    f, tau, same, n = 0.1, 0.0, 0, 0
    for _ in range(60):
        f = float(np.clip(f + rng.normal(0, 0.05), -0.25, 0.25))
        tau = float(np.clip(tau + rng.normal(0, 0.01), -0.05, 0.05))
        c = g._parse(command_for_wrench(L, DESIGN, (f, tau)).to_dict())
        a, b = g._plan_from(c), exact._plan_from(c)
        if b is None:
            continue
        n += 1
        same += a is not None and len(a) == len(b) and all(np.array_equal(x[2], y[2]) for x, y in zip(a, b))
    assert n > 30 and same == n, (same, n)


def test_the_one_step_stop_checked_with_the_command_is_the_plan_the_search_finds():
    # The command's own kernel call also checks its one-step stop (Guard._assess) and the plan is taken from
    # that answer; it must be the plan the search finds without it, and an answer about another state never
    # counts (planted: state C, whose one-step stop collides under independent motors, checked right after a
    # command whose one-step stop is proven).
    from modboat_verify.runtime.stop_plan import plan_stop

    g = Guard(L, transition="independent", cell_rad=None)
    rng = np.random.default_rng(8)
    passed = 0
    for _ in range(40):
        amps = rng.uniform(0.0, 1.0, 5)
        phis = np.zeros(5)
        d = g.check({"period_s": 1.5, "boats": [{"id": i + 1, "phi0": float(p), "amplitude": float(a)}
                                                 for i, (p, a) in enumerate(zip(phis, amps))]})
        if d.verdict != "pass":
            continue
        passed += 1
        t = g._parse(d.command)
        fresh = plan_stop(g._decides_safe, g._boundary, t, [g._boundary(t[1], t[2])], g.stop_steps)
        assert [(s["boats"], s["period_s"]) for s in g.stop_plan] == \
            [(b["boats"], b["period_s"]) for b in _as_dicts(fresh)]
    assert passed >= 5
    small = {"period_s": 1.5, "boats": [{"id": i, "phi0": 0.0, "amplitude": 0.2} for i in L.ids]}
    assert g.check(small).verdict == "pass" and g._stop_hint is None  # taken by the plan of `small`
    other = dict(small, boats=[dict(b, amplitude=0.21) for b in small["boats"]])
    assert g._assess(*g._parse(other)[1:]).safe  # a command not yet planned: its stop is checked with it
    assert g._stop_hint is not None and g._stop_hint[2]
    c = g._parse({"period_s": 1.5, "boats": [{"id": i + 1, "phi0": PI, "amplitude": a}
                                             for i, a in enumerate([0.157, 2.283, 2.425, 2.424, 0.278])]})
    plan = g._plan_from(c)
    assert plan is not None and len(plan) >= 2  # not the one-step stop of `small`


def _as_dicts(plan):
    from modboat_verify.runtime.decision import Decision

    return [Decision._as_dict(L.ids, t) for t in plan]


def test_plan_stop_takes_a_known_one_step_answer_and_checks_everything_else():
    from modboat_verify.runtime.stop_plan import plan_stop

    calls = []

    def safe(phi0, amp, start):
        calls.append((amp.tolist(), start.tolist()))
        return True

    bnd = lambda p, a: p + a * np.cos(p)  # noqa: E731
    state = (1.5, np.zeros(2), np.ones(2))
    plan = plan_stop(safe, bnd, state, [np.ones(2)], one_step=True)
    assert [s[2].tolist() for s in plan] == [[0.0, 0.0]] and calls == []  # not checked again
    plan = plan_stop(safe, bnd, state, [np.ones(2)], one_step=False)
    # the ramp of two commands, each checked from where the one before leaves the boats
    assert [s[2].tolist() for s in plan] == [[0.5, 0.5], [0.0, 0.0]]
    assert calls == [([0.5, 0.5], [1.0, 1.0]), ([0.0, 0.0], [0.5, 0.5])]
    assert plan_stop(safe, bnd, (1.5, np.zeros(2), np.zeros(2)), [np.zeros(2)], one_step=False) is None
