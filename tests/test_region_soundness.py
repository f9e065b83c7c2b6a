"""Soundness of the region minimum: no region, however thin or however placed, is missed.

The region search (:func:`modboat_verify.kernel.checker.region_min`, the
batched :meth:`PairChecker.check` and through it certify and the guard) seeds
boxes on a grid of multiples of pi/4 and refines them on finer grids.  Points,
axis-parallel segments and zero-area polygons that lie on a grid line, or one
float step beside it, are where a rounded ``floor`` drops them.  Every test
here is judged by the kernel's value at points of the region plus its stated
error bound (and, on a few points, by the shapely reference), never by the
search itself:

- the bound: ``lower_bound <= signed_clearance(p) + kernel_error_bound`` for
  every sampled point ``p`` of the region;
- the work: a region with a point is never answered without a box of the
  search meeting it (``boxes >= 1``): an empty cover is an internal error,
  reported ``undecided`` with lower bound ``-inf``, never ``safe``.

A planted bug (the old seeding, put back) must be caught by the same check.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from modboat_verify import Guard, Lattice, TailDesign, kernel_error_bound, signed_clearance
from modboat_verify.kernel import _region
from modboat_verify.kernel.checker import ANGLE_LIMIT, PairChecker, RegionResult, clearance_field, region_min
from modboat_verify.kernel.clearance import _map_angles, collision_map, pair_offset
from modboat_verify.kernel.outline import outline_table
from modboat_verify.kernel.reference import reference_clearance

PI = math.pi
DESIGN = TailDesign.modboat()
EPS = kernel_error_bound(DESIGN)
KINDS = ("vertical", "horizontal")
#: the issue's example: pi/4 rounded down, a vertical segment through a contact at (x, pi)
X_BELOW = 0.7853981633974482

#: how many region cases the explicit tests below check (filled as they run; printed by the last test)
CASES: dict[str, int] = {}


def _ulps(v: float, k: int = 1) -> list[float]:
    out = [v]
    lo = hi = v
    for _ in range(k):
        lo = math.nextafter(lo, -math.inf)
        hi = math.nextafter(hi, math.inf)
        out += [lo, hi]
    return out


def _grid_lines() -> list[float]:
    """Grid values where the search's boxes have corners, computed every way the code computes them."""
    base = [k * PI / 8 for k in range(-20, 21)] + [k * PI / 4 for k in range(-10, 11)]
    base += [PI, -PI, 2 * PI, -2 * PI, 3 * PI, -3 * PI, 0.0]
    base += [-PI + i * (2 * PI / 8) for i in range(-4, 13)]  # the top pyramid level's corners
    base += [-PI + i * (2 * PI / 16) for i in range(-8, 25)]
    base += list(-PI + 2 * PI * np.arange(0, 1024, 37) / 1024)  # field nodes (level 0)
    return sorted({u for b in base for u in _ulps(float(b))})


GRID = _grid_lines()
#: the grid lines within reach of unwrapped motor angles (phi0 in {0, pi}, |A| <= pi), one step either side
GRID_NEAR = [g for g in GRID if -2 * PI - 0.5 <= g <= 2 * PI + 0.5]


# ---------------------------------------------------------------------- strategies
def grid_angles(*, spread: int = 4) -> st.SearchStrategy:
    """Angles on a grid line, a few float steps beside one, or anywhere in reach of motor angles."""
    on = st.sampled_from(GRID)
    beside = st.tuples(st.sampled_from(GRID), st.integers(-spread, spread)).map(lambda t: _step(*t))
    anywhere = st.floats(-2 * PI - 2.5, 2 * PI + 2.5, allow_nan=False)
    return st.one_of(on, beside, anywhere)


def _step(v: float, k: int) -> float:
    for _ in range(abs(k)):
        v = math.nextafter(v, math.copysign(math.inf, k))
    return v


@st.composite
def regions(draw, *, max_vertices: int = 8) -> np.ndarray:
    """Regions of every shape the search meets: points, axis-parallel and general segments,
    zero-area polygons (collinear or repeated vertices) and convex polygons (any vertex order)."""
    a = grid_angles()
    shape = draw(st.sampled_from(["point", "vertical", "horizontal", "segment", "collinear", "repeated", "polygon"]))
    if shape == "point":
        pts = [(draw(a), draw(a))]
    elif shape == "vertical":
        x = draw(a)
        pts = [(x, draw(a)), (x, draw(a))]
    elif shape == "horizontal":
        y = draw(a)
        pts = [(draw(a), y), (draw(a), y)]
    elif shape == "segment":
        pts = [(draw(a), draw(a)), (draw(a), draw(a))]
    elif shape == "collinear":
        p = np.array([draw(a), draw(a)])
        q = np.array([draw(a), draw(a)])
        axis = draw(st.sampled_from(["x", "y", "any"]))
        if axis == "x":
            q[0] = p[0]
        elif axis == "y":
            q[1] = p[1]
        ts = draw(st.lists(st.floats(0.0, 1.0), min_size=3, max_size=max_vertices))
        pts = [tuple(p + t * (q - p)) for t in ts]
        if axis == "x":
            pts = [(p[0], y) for _, y in pts]
        elif axis == "y":
            pts = [(x, p[1]) for x, _ in pts]
    elif shape == "repeated":
        p = (draw(a), draw(a))
        q = (draw(a), draw(a))
        pts = draw(st.permutations([p, p, q, p][: draw(st.integers(2, 4))]))
    else:
        c = (draw(a), draw(a))
        r = draw(st.floats(1e-9, 1.5))
        k = draw(st.integers(3, max_vertices))
        pts = [(c[0] + r * draw(st.floats(-1, 1)), c[1] + r * draw(st.floats(-1, 1))) for _ in range(k)]
        pts[0] = c  # keep one vertex exactly where the angles strategy put it (on or beside a grid line)
    return np.array(pts, dtype=float)


# ---------------------------------------------------------------------- the check
def sample_points(region: np.ndarray, rng: np.random.Generator, n_random: int = 12) -> np.ndarray:
    """Points of the region: its vertices, points of every chord between two vertices, random convex
    combinations, and every point where a chord crosses a grid line (where a seeding error drops it)."""
    v = np.asarray(region, dtype=float)
    out = [v]
    k = len(v)
    for i in range(k):
        for j in range(i + 1, k):
            p, q = v[i], v[j]
            out.append(p + np.array([0.5, rng.random()])[:, None] * (q - p))
            for ax in (0, 1):
                lo, hi = sorted((p[ax], q[ax]))
                if hi > lo:
                    gs = np.array([g for g in GRID_NEAR if lo <= g <= hi])
                    if len(gs):
                        t = (gs - p[ax]) / (q[ax] - p[ax])
                        pts = p + t[:, None] * (q - p)
                        pts[:, ax] = gs  # on an axis-parallel chord the other coordinate is exact
                        out.append(pts)
    if k >= 2:
        w = rng.dirichlet(np.ones(k), size=n_random)
        out.append(w @ v)
    return np.concatenate(out)


def assert_sound(result, kind: str, region: np.ndarray, points: np.ndarray, *, margin: float = 0.0) -> None:
    """The core check: an answer with work behind it, and a lower bound below the kernel everywhere.

    ``result`` is a :class:`RegionResult` (or a compatible object).  Raises
    AssertionError naming the region and the offending point.
    """
    assert result.boxes >= 1, f"{kind} region {region.tolist()} answered with no box of the search: {result}"
    if result.status == "safe":
        assert result.lower_bound > margin, result
    values = signed_clearance(DESIGN, kind, points[:, 0], points[:, 1])
    i = int(np.argmin(values))
    assert result.lower_bound <= values[i] + EPS, (
        f"{kind} region {region.tolist()}: lower bound {result.lower_bound!r} m but the kernel gives "
        f"{values[i]!r} m at {points[i].tolist()} (error bound {EPS:.2e} m); answer {result}"
    )
    if result.status == "unsafe":
        w = signed_clearance(DESIGN, kind, *result.witness)
        assert w <= margin + 1e-12, f"witness {result.witness} has clearance {w} > margin"


# ---------------------------------------------------------------------- the issue's example
def test_the_issues_example_is_unsafe():
    """A vertical segment one float step below pi/4 through a contact: was ``safe``, bound inf, no work."""
    region = np.array([(X_BELOW, 3.0), (X_BELOW, 3.3)])
    assert X_BELOW == math.nextafter(PI / 4, 0.0)
    for kw in ({"tol": math.inf}, {"tol": 1e-6}, {"field": False, "tol": math.inf}):
        r = region_min(None, "vertical", region, **kw)
        assert r.status == "unsafe", (kw, r)
        assert r.lower_bound <= signed_clearance(None, "vertical", X_BELOW, PI) + EPS < -0.01
        assert_sound(r, "vertical", region, sample_points(region, np.random.default_rng(0)))
    CASES["issue example"] = 3


def test_the_core_check_rejects_the_old_answer():
    """The answer the old seeding gave for the issue's example fails both halves of the check."""
    region = np.array([(X_BELOW, 3.0), (X_BELOW, 3.3)])
    pts = sample_points(region, np.random.default_rng(0))
    old = RegionResult("safe", math.inf, math.inf, (math.nan, math.nan), 0, 0)
    with pytest.raises(AssertionError, match="no box"):
        assert_sound(old, "vertical", region, pts)
    with pytest.raises(AssertionError, match="lower bound inf"):
        assert_sound(RegionResult("safe", math.inf, math.inf, (math.nan, math.nan), 0, 1), "vertical", region, pts)


# ---------------------------------------------------------------------- properties
_MANY = settings(max_examples=5 * settings().max_examples)


@_MANY
@given(region=regions(), kind=st.sampled_from(KINDS), seed=st.integers(0, 2**32 - 1))
def test_region_min_with_field_is_sound(region, kind, seed):
    """Would catch: a seed grid or a pyramid cell that misses part of the region (guard's fast path)."""
    r = region_min(None, kind, region, tol=math.inf)
    assert_sound(r, kind, region, sample_points(region, np.random.default_rng(seed)))


@_MANY
@given(region=regions(), kind=st.sampled_from(KINDS), seed=st.integers(0, 2**32 - 1),
       margin=st.sampled_from([0.0, 0.005, 0.02]))
def test_region_min_precise_and_raw_are_sound(region, kind, seed, margin):
    """Would catch: raw boxes lost by clipping or a Lipschitz radius too small (no field, and the
    precision rule that refines pyramid cells into raw boxes)."""
    pts = sample_points(region, np.random.default_rng(seed))
    for kw in ({"tol": 1e-4}, {"field": False, "tol": math.inf}):
        r = region_min(None, kind, region, margin=margin, max_evaluations=4000, **kw)
        assert_sound(r, kind, region, pts, margin=margin)


@pytest.fixture(scope="module")
def checker():
    return PairChecker(DESIGN)


@_MANY
@given(batch=st.lists(st.tuples(st.sampled_from(KINDS), regions()), min_size=1, max_size=6),
       seed=st.integers(0, 2**32 - 1))
def test_batched_check_is_sound(checker, batch, seed):
    """Would catch: the guard's and certify's batched kernel missing a region, or padding vertices
    (``nverts`` below the array's width) leaking into a region."""
    rng = np.random.default_rng(seed)
    k = max(len(r) for _, r in batch)
    arr = np.full((len(batch), k, 2), 1e3)  # padding far from every region: must never be read
    for i, (_, r) in enumerate(batch):
        arr[i, : len(r)] = r
    res = checker.check([kd for kd, _ in batch], arr, [len(r) for _, r in batch])
    for i, (kd, r) in enumerate(batch):
        one = RegionResult(res.status[i], res.lower_bound[i], res.least_found[i], tuple(res.witness[i]),
                           int(res.evaluations[i]), int(res.boxes[i]))
        assert_sound(one, kd, r, sample_points(r, rng))


@settings(max_examples=max(10, settings().max_examples // 3))
@given(region=regions(max_vertices=4), kind=st.sampled_from(KINDS), seed=st.integers(0, 2**32 - 1))
def test_lower_bound_holds_against_the_shapely_reference(region, kind, seed):
    """Independent judge: shapely's clearance of inscribed polygons is >= the true one when apart,
    and an overlap of them is an overlap of the outlines, so the bound must be <= max(ref, 0)."""
    r = region_min(None, kind, region, tol=math.inf)
    pts = sample_points(region, np.random.default_rng(seed))
    values = signed_clearance(DESIGN, kind, pts[:, 0], pts[:, 1])
    for p in {tuple(pts[int(np.argmin(values))]), tuple(pts[0]), tuple(pts[-1])}:
        ref = reference_clearance(DESIGN, kind, *p)
        assert r.lower_bound <= max(ref, 0.0) + 1e-12, (region.tolist(), p, ref, r)


# ---------------------------------------------------------------------- explicit grids
def _check_batch(checker, kind, regs, nverts, samples_of):
    res = checker.check([kind] * len(regs), regs, nverts)
    assert np.all(res.boxes >= 1), regs[np.nonzero(res.boxes < 1)[0][0]].tolist()
    for i in range(len(regs)):
        pts = samples_of(i)
        v = signed_clearance(DESIGN, kind, pts[:, 0], pts[:, 1])
        assert res.lower_bound[i] <= v.min() + EPS, (kind, regs[i, : nverts[i]].tolist(), res.lower_bound[i], v.min())
    return len(regs)


@pytest.mark.parametrize("kind", KINDS)
def test_every_grid_point_is_covered(checker, kind):
    """Every point (x, y) with both angles on or one float step beside a grid line (pi/8 multiples,
    +-pi, +-2 pi, the pyramid's and the field's corners): the batched kernel's bound is below the kernel."""
    g = np.array(GRID_NEAR)
    xx, yy = np.meshgrid(g, g, indexing="ij")
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    res = checker.check([kind] * len(pts), pts[:, None, :])
    assert np.all(res.boxes >= 1)
    v = signed_clearance(DESIGN, kind, pts[:, 0], pts[:, 1])
    bad = np.nonzero(res.lower_bound > v + EPS)[0]
    assert len(bad) == 0, (pts[bad[0]].tolist(), res.lower_bound[bad[0]], v[bad[0]])
    assert np.all((res.status == "safe") <= (v + EPS > 0))
    CASES[f"grid points ({kind})"] = len(pts)


@pytest.mark.parametrize("kind", KINDS)
def test_every_axis_parallel_grid_segment_is_covered(checker, kind):
    """Segments along x = g and y = g for every grid value g, spanning several grid ranges; and
    zero-area triangles (three collinear vertices) along the same lines."""
    spans = [(-PI, PI), (3.0, 3.3), (X_BELOW, PI), (-2 * PI, 0.0), (0.0, 2 * PI), (PI - 2.5, PI),
             (-0.1, 0.1), (PI / 8, 3 * PI / 8), (math.nextafter(PI, 0), math.nextafter(PI, 4)), (-2.5, 2.5)]
    regs, nv = [], []
    for g in GRID_NEAR:
        for lo, hi in spans:
            for vertical in (True, False):
                a = [(g, lo), (g, hi)] if vertical else [(lo, g), (hi, g)]
                mid = (g, 0.5 * (lo + hi)) if vertical else (0.5 * (lo + hi), g)
                regs.append([a[0], a[1], a[1]])
                nv.append(2)
                regs.append([a[0], mid, a[1]])  # zero-area polygon
                nv.append(3)
    regs = np.array(regs, dtype=float)
    nv = np.array(nv)
    rng = np.random.default_rng(7)
    n = _check_batch(checker, kind, regs, nv, lambda i: sample_points(regs[i, :2], rng, n_random=2))
    CASES[f"axis-parallel grid segments and zero-area triangles ({kind})"] = n


def test_region_min_on_grid_segments_one_by_one():
    """The single-region entry point on the same kind of grid segments (its own wrapper and buffers)."""
    n = 0
    rng = np.random.default_rng(3)
    for g in GRID_NEAR[::3]:
        for region in ([(g, 3.0), (g, 3.3)], [(3.0, g), (3.3, g)], [(g, g)], [(g, -PI), (g, g), (g, PI)]):
            region = np.array(region, dtype=float)
            r = region_min(None, "vertical", region, tol=math.inf)
            assert_sound(r, "vertical", region, sample_points(region, rng, n_random=2))
            n += 1
    CASES["single regions on grid lines"] = n


# ---------------------------------------------------------------------- the planted bug
def _old_cover(lo, hi, h):
    """The seeding before the fix: floor of the rounded quotient, no correction."""
    return math.floor((lo + PI) / h), math.floor((hi + PI) / h)


def _region_min_with(cover, kind: str, region: np.ndarray, margin: float = 0.0) -> RegionResult:
    """Run the kernel's Python source with ``_cover`` replaced (the compiled helpers stay compiled)."""
    src = _region._region_min.py_func
    env = dict(src.__globals__)
    env["_cover"] = cover
    planted = types.FunctionType(src.__code__, env, "_region_min_planted")
    t = outline_table(DESIGN)
    f = clearance_field(DESIGN, kind)
    dx, dy = pair_offset(DESIGN, kind)
    ws, wi = _region._scratch(t.sec_off)
    out = np.empty(7)
    rx = np.ascontiguousarray(region[:, 0])
    ry = np.ascontiguousarray(region[:, 1])
    planted(t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, t.sup, dx, dy, EPS, DESIGN.r_max, f.pyr, f.pyr_off,
            f.n, rx, ry, len(rx), margin, math.inf, 5e-4, False, 200_000, out, ws, wi,
            np.empty((_region._STACK, 5)), np.empty((6, 32)))
    return RegionResult({0: "safe", 1: "unsafe", 2: "undecided"}[int(out[0])], out[1], out[2], (out[3], out[4]),
                        int(out[5]), int(out[6]))


def test_planted_bug_old_seeding_is_caught():
    """Put the old rounding back: the core check must fail on grid-line regions, and pass with the fix."""
    caught = 0
    cases = [np.array([(X_BELOW, 3.0), (X_BELOW, 3.3)]), np.array([(3.0, X_BELOW), (3.3, X_BELOW)]),
             np.array([(X_BELOW, PI)]), np.array([(math.nextafter(-PI / 4, -4), 0.5), (math.nextafter(-PI / 4, -4), 2.0)])]
    for region in cases:
        pts = sample_points(region, np.random.default_rng(1))
        fixed = _region_min_with(_region._cover, "vertical", region)
        assert_sound(fixed, "vertical", region, pts)  # the harness itself is sound
        try:
            assert_sound(_region_min_with(_old_cover, "vertical", region), "vertical", region, pts)
        except AssertionError:
            caught += 1
    assert caught == len(cases), f"the old seeding escaped the check on {len(cases) - caught} of {len(cases)}"


# ---------------------------------------------------------------------- the guard
@pytest.mark.parametrize("transition", ["synchronized", "independent"])
@pytest.mark.parametrize("cell_rad", [2.0**-5, None])
@pytest.mark.parametrize("multiple", [1, 2, 3])
def test_guard_checks_a_jump_on_a_grid_line(transition, cell_rad, multiple):
    """A boat whose boundary angle stays one float step below k pi/4 while its neighbour's changes:
    the jump is a segment on that line.  The old seeding skipped it (transition clearance inf)."""
    x = math.nextafter(multiple * PI / 4, 0.0)
    cmd = lambda a2: {"period_s": 1.5, "boats": [{"id": 1, "phi0": 0.0, "amplitude": x},
                                                  {"id": 2, "phi0": 0.0, "amplitude": a2}]}
    g = Guard(Lattice.from_ascii("#\n#"), initial=cmd(1.0), cell_rad=cell_rad, transition=transition)
    d = g.check(cmd(1.5))
    lb = float(d.transition_clearance_m[0])
    assert math.isfinite(lb), d
    bs = np.linspace(1.0, 1.5, 101)
    v = signed_clearance(DESIGN, "vertical", np.full_like(bs, x), bs)
    if lb > 0:  # a certified bound (an unsafe jump reports the clearance at its witness)
        assert lb <= v.min() + EPS


@settings(max_examples=max(10, settings().max_examples // 2))
@given(qa=st.integers(0, 79), qb=st.integers(0, 79), da=st.integers(-2, 2), db=st.integers(-2, 2),
       p0a=st.sampled_from([0.0, PI]), p0b=st.sampled_from([0.0, PI]), lattice=st.sampled_from(["#\n#", "##"]))
def test_guard_cell_table_bound_holds_at_cell_edges(qa, qb, da, db, p0a, p0b, lattice):
    """Amplitudes on an amplitude-cell edge or a float step or two beside it, on either centreline
    (where pi - A rounds): the table's certified bound must hold along the whole cycle."""
    h = 2.0**-5
    a = min(DESIGN.amplitude_max, max(0.0, _step(qa * h, da)))
    b = min(DESIGN.amplitude_max, max(0.0, _step(qb * h, db)))
    g = _guard(lattice)
    cmd = {"period_s": 1.5, "boats": [{"id": 1, "phi0": p0a, "amplitude": a}, {"id": 2, "phi0": p0b, "amplitude": b}]}
    d = g.check(cmd)
    kind = "vertical" if lattice == "#\n#" else "horizontal"
    t = np.linspace(-1.0, 1.0, 201)
    pa = p0a + t * a * math.cos(p0a)
    pb = p0b + t * b * math.cos(p0b)
    v = signed_clearance(DESIGN, kind, pa, pb)
    c = float(d.input_cycle_clearance_m[0])
    if c > 0:  # safe: a certified bound (an unsafe cycle reports the clearance at its witness)
        assert c <= v.min() + EPS, (a, b, c, v.min())


_GUARDS: dict = {}


def _guard(lattice: str) -> Guard:
    if lattice not in _GUARDS:
        _GUARDS[lattice] = Guard(Lattice.from_ascii(lattice), mode="reject", observe=True)
    return _GUARDS[lattice]


# ---------------------------------------------------------------------- limits, hull, map
def test_far_angles_are_rejected_or_undecided(checker):
    """Beyond ANGLE_LIMIT the wrappers refuse with the value; the kernel itself never says safe."""
    with pytest.raises(ValueError, match="1e\\+300"):
        region_min(None, "vertical", [(1e300, 0.0)])
    with pytest.raises(ValueError, match="regions\\[1\\]"):
        checker.check(["vertical", "vertical"], np.array([[(0.0, 0.0)], [(0.0, 2 * ANGLE_LIMIT)]]))
    t = outline_table(DESIGN)
    out = np.empty(7)
    _region.region_min(t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, t.sup, 0.0, -DESIGN.pitch, EPS, DESIGN.r_max,
                       np.zeros(1), np.zeros(2, dtype=np.int64), 0, np.array([1e300]), np.array([0.0]), 1,
                       0.0, math.inf, 5e-4, False, 1000, out)
    assert out[0] == _region.UNDECIDED and out[1] == -math.inf


@settings(max_examples=3 * settings().max_examples)
@given(pts=st.lists(st.tuples(grid_angles(), grid_angles()), min_size=1, max_size=8))
def test_hull_contains_every_point(pts):
    """The clipping works on the region's hull: every input point must lie in it (to rounding)."""
    import shapely

    p = np.array(pts, dtype=float)
    hx, hy = np.empty(32), np.empty(32)
    k = _region._hull(p[:, 0].copy(), p[:, 1].copy(), len(p), hx, hy, np.empty(len(p), dtype=np.int64))
    assert 1 <= k <= len(p)
    # GEOS measures distances to a hull of subnormal extent as inf; a power-of-two scale is exact and avoids that
    big = float(np.max(np.abs(p)))
    s2 = 2.0 ** 1000 if 0.0 < big < 1e-100 else 1.0
    hull = shapely.MultiPoint(np.column_stack([hx[:k] * s2, hy[:k] * s2])).convex_hull
    scale = 1.0 + big * s2
    dist = [hull.distance(shapely.Point(q * s2)) for q in p]
    assert all(math.isfinite(d) and d <= 1e-13 * scale for d in dist), dist
    if k >= 3:  # counter-clockwise, convex
        x, y = hx[:k], hy[:k]
        cross = (np.roll(x, -1) - x) * (np.roll(y, -2) - np.roll(y, -1)) - (np.roll(y, -1) - y) * (np.roll(x, -2) - np.roll(x, -1))
        assert np.all(cross > -1e-12 * scale**2)


def test_vertex_order_is_recognised():
    """Clipping as given only for vertices that run once around a convex polygon; else the hull."""
    f = lambda pts: _region._in_convex_order(*(np.ascontiguousarray(np.array(pts, float)[:, i]) for i in (0, 1)),
                                             len(pts))
    square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    assert f(square) and f(square[::-1]) and f([(0, 0)]) and f([(0, 0), (1, 2)])
    assert f([(0, 0), (0, 0), (0, 1), (0, 1)]) and f([(0, 0), (0.5, 0), (1, 0)])  # zero-area, in order
    assert not f([(0, 0), (1, 1), (1, 0), (0, 1)])  # a bow tie
    assert not f([(math.cos(4 * PI * k / 5), math.sin(4 * PI * k / 5)) for k in range(5)])  # a pentagram
    for pts in ([(0, 0), (1, 1), (1, 0), (0, 1)], [(math.cos(4 * PI * k / 5), math.sin(4 * PI * k / 5)) for k in range(5)]):
        region = np.array(pts, float) * 0.4 + np.array([X_BELOW, 2.9])
        r = region_min(None, "vertical", region, field=False, tol=1e-4, max_evaluations=4000)
        assert_sound(r, "vertical", region, sample_points(region, np.random.default_rng(5)))


def test_map_grid_mirrors_exactly():
    """The collision map's mirrored half is filled at the very grid angles: -phi[k] == phi[n-k-2]."""
    for n in (4, 6, 64, 90, 512, 1000, 8192):
        phi = _map_angles(n)
        k = np.arange(n - 1)
        assert np.array_equal(-phi[k], phi[(n - k - 2) % n])
        assert phi[-1] == PI and phi[n // 2 - 1] == 0.0
    m = collision_map(None, "vertical", n=90)
    rows = [50, 60, 88]  # rows of the mirrored half
    direct = signed_clearance(None, "vertical", m.phi[rows][:, None], m.phi[None, :])
    assert np.max(np.abs(m.clearance[rows] - direct)) < 1e-10


def test_report_case_counts():
    """Not a check: prints how many explicit region cases this module checked (run with -s)."""
    total = sum(CASES.values())
    print(f"\nexplicit region cases: {total} {CASES}")
    assert total >= 0
