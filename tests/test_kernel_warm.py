"""The warm-started kernel path: tables that steer GJK, the boundary walk and the depth walk.

Batches of ``WARM_TABLE_MIN_PAIRS`` or more build a warm-start table per design
and offset (the sector pair that decides the clearance and GJK's final
direction at a grid of tip angles) and run ``clearance_many_warm``: the
apart case by a walk on the boundary of the Minkowski difference certified by
one support, the overlapping case by a walk to the deepest edge certified by an
inner polygon.  The table only chooses where the search starts, so:

- the answer is judged against the independent shapely reference (within both
  stated error bounds where apart, on the sign where overlapping), for the
  paper's design and random piecewise-linear ones, every pair kind and general
  offsets, uniform angles and angles near contact, under Hypothesis;
- a table filled with garbage (random sector pairs and directions) must give
  answers that pass the same judgement: a wrong table costs time, never accuracy;
- a negative value's magnitude is a lower bound on the translation that
  separates the outlines: shapely must still see them overlap after any
  shorter translation;
- planted bugs the same judgement must catch: over-optimistic coarse support
  bounds (sector pairs that matter get skipped), and a walk that trusts its
  first vertex without the certificate;
- the warm batch is bit-identical on one thread and on two, wherever a pair
  sits in the batch, and NaN stays NaN.
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modboat_verify import PAIRS, TailDesign, kernel_error_bound, signed_clearance
from modboat_verify.kernel import _kernels, clearance
from modboat_verify.kernel.clearance import pair_offset
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound, reference_polygon

PI = math.pi
SIGN_BAND = 1e-5  # m: the reference's sign is trusted outside this band (as in test_reference.py)
OFFSETS = ((0.2286, -0.1524), (-0.1, 0.23))  # m: general offsets


def _random_design(seed: int) -> TailDesign:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 8))
    d = np.unique(np.round(rng.uniform(-PI + 0.01, PI - 0.01, n), 6))
    r = rng.uniform(0.02, 0.07, len(d))
    r[np.argmin(np.abs(d))] = rng.uniform(0.06, 0.09)
    r_end = float(rng.uniform(0.02, 0.07))
    knots = [[-PI, r_end], *([float(a), float(b)] for a, b in zip(d, r)), [PI, r_end]]
    return TailDesign.modboat().replace(tail={"profile": "piecewise-linear", "r_t": 0.0762, "knots": knots})


DESIGNS = {"modboat": TailDesign.modboat(), "random-3": _random_design(3), "random-11": _random_design(11)}
KINDS = sorted(PAIRS) + list(OFFSETS)


def _warm(design, pair, pa, pb, tab=None, fn=None):
    """The warm path on these angles (the cached table unless ``tab`` is given)."""
    dx, dy = pair_offset(design, pair)
    wk, wu, supc = clearance._warm_table(design, dx, dy, True) if tab is None else tab
    vx, vy, pq, bk, sc, sec, bc, _ = clearance._table_args(design)
    pa = np.ascontiguousarray(pa, dtype=float)
    pb = np.ascontiguousarray(pb, dtype=float)
    out = np.empty(len(pa))
    if fn is None:
        _kernels.clearance_many_warm(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, wk, wu, pa, pb, out)
    else:  # a planted variant of _pair_warm, run as Python
        dist = math.hypot(dx, dy)
        th = math.atan2(dy, dx)
        ws, _ = _kernels._scratch(sec)
        for k in range(len(pa)):
            out[k] = fn(vx, vy, pq, bk, sc, sec, bc, supc, dx, dy, dist, th, pa[k], pb[k],
                        int(round(math.sqrt(len(wk)))), wk, wu, ws)
    return out


def _judge(design, pair, pa, pb, values, context):
    bound = kernel_error_bound(design) + reference_error_bound(design)
    for a, b, k in zip(pa, pb, values):
        r = reference_clearance(design, pair, a, b)
        if r > SIGN_BAND:
            assert r - bound <= k <= r + bound, f"{context} at ({a!r}, {b!r}): kernel {k!r}, reference {r!r}"
        elif r < -SIGN_BAND:
            assert k < 0.0, f"{context} at ({a!r}, {b!r}): kernel {k!r} apart, reference {r!r} overlapping"


def _near(design, pair, rng, n):
    """Angles near this pair's contact (or closest approach), from a uniform sample."""
    pa = rng.uniform(-PI, PI, 600)
    pb = rng.uniform(-PI, PI, 600)
    c = signed_clearance(design, pair, pa, pb)
    i = np.argsort(np.abs(c))[:n]
    return pa[i], pb[i]


#: the default tier's few examples; the slow tier's twins run the profile's many
_FAST = settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
_SLOW = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _agrees(name, pair, seed):
    design = DESIGNS[name]
    rng = np.random.default_rng(seed)
    qa, qb = _near(design, pair, rng, 3)
    pa = np.concatenate([rng.uniform(-PI, PI, 3), qa])
    pb = np.concatenate([rng.uniform(-PI, PI, 3), qb])
    _judge(design, pair, pa, pb, _warm(design, pair, pa, pb), f"{name} {pair}")


_AGREE = dict(name=st.sampled_from(sorted(DESIGNS)), pair=st.sampled_from(KINDS), seed=st.integers(0, 2**32 - 1))
test_warm_path_agrees_with_the_reference = _FAST(given(**_AGREE)(_agrees))
test_warm_path_agrees_with_the_reference_many = pytest.mark.slow(_SLOW(given(**_AGREE)(_agrees)))


def _garbage_table(design, pair, seed):
    """A warm-start table of random sector pairs (apart or overlapping codes) and random directions."""
    wk, wu, supc = clearance._warm_table(design, *pair_offset(design, pair), True)
    rng = np.random.default_rng(seed)
    ns = len(clearance._table_args(design)[5]) - 1
    k = rng.integers(0, ns * ns, len(wk))
    bad_k = np.where(rng.random(len(wk)) < 0.5, k, -1 - k).astype(np.int16)
    bad_k[rng.random(len(wk)) < 0.05] = _kernels._WARM_NONE
    bad_u = rng.normal(size=wu.shape).astype(np.float32)
    bad_u[rng.random(len(wk)) < 0.02] = 0.0  # zero directions too
    return bad_k, bad_u, supc


def _garbage(name, pair, seed):
    """A wrong table costs time, never accuracy."""
    design = DESIGNS[name]
    rng = np.random.default_rng(seed)
    qa, qb = _near(design, pair, rng, 3)
    pa = np.concatenate([rng.uniform(-PI, PI, 3), qa])
    pb = np.concatenate([rng.uniform(-PI, PI, 3), qb])
    values = _warm(design, pair, pa, pb, tab=_garbage_table(design, pair, seed))
    _judge(design, pair, pa, pb, values, f"{name} {pair} garbage table")


_GARBAGE = dict(name=st.sampled_from(sorted(DESIGNS)), pair=st.sampled_from(["vertical", "horizontal", OFFSETS[0]]),
                seed=st.integers(0, 2**32 - 1))
test_a_garbage_table_costs_time_never_accuracy = _FAST(given(**_GARBAGE)(_garbage))
test_a_garbage_table_costs_time_never_accuracy_many = pytest.mark.slow(_SLOW(given(**_GARBAGE)(_garbage)))


def _depth_bound(name, pair, seed, garbage):
    """Overlapping pairs: after translating the second outline by less than the depth, shapely still sees overlap."""
    design = DESIGNS[name]
    rng = np.random.default_rng(seed)
    pa = rng.uniform(-PI, PI, 300)
    pb = rng.uniform(-PI, PI, 300)
    tab = _garbage_table(design, pair, seed) if garbage else None
    c = _warm(design, pair, pa, pb, tab=tab)
    slack = kernel_error_bound(design) + 2 * reference_error_bound(design)
    dx, dy = pair_offset(design, pair)
    deep = np.flatnonzero(c < -10 * slack)[:3]
    for k in deep:
        a = reference_polygon(design, pa[k])
        shift = -c[k] - slack
        for t in np.linspace(0.0, 2 * PI, 8, endpoint=False):
            b = reference_polygon(design, pb[k], (dx + shift * math.cos(t), dy + shift * math.sin(t)))
            assert shapely.intersects(a, b), (f"{name} {pair} at ({pa[k]!r}, {pb[k]!r}): depth {-c[k]!r} m, "
                                              f"yet a shift of {shift!r} m at {t:.2f} rad separates them")


_DEPTH = dict(name=st.sampled_from(sorted(DESIGNS)), pair=st.sampled_from(["vertical", "horizontal"]),
              seed=st.integers(0, 2**32 - 1), garbage=st.booleans())
test_a_depth_is_a_lower_bound_on_the_separating_translation = _FAST(given(**_DEPTH)(_depth_bound))
test_a_depth_is_a_lower_bound_on_the_separating_translation_many = pytest.mark.slow(_SLOW(given(**_DEPTH)(_depth_bound)))


def _planted(**glob):
    src = _kernels._pair_warm.py_func
    g = dict(src.__globals__)
    g.update(glob)
    return types.FunctionType(src.__code__, g, "_pair_warm_planted")


def _planted_judgement(design, pair, fn, tab):
    rng = np.random.default_rng(5)
    qa, qb = _near(design, pair, rng, 12)
    pa = np.concatenate([rng.uniform(-PI, PI, 12), qa])
    pb = np.concatenate([rng.uniform(-PI, PI, 12), qb])
    values = _warm(design, pair, pa, pb, tab=tab, fn=fn)
    _judge(design, pair, pa, pb, values, "planted")


@pytest.mark.slow  # about 8-10 s
def test_the_planted_harness_passes_the_real_kernel_as_python():
    design = DESIGNS["modboat"]
    _planted_judgement(design, "vertical", _planted(), _garbage_table(design, "vertical", 1))


def test_planted_over_optimistic_coarse_supports_are_caught():
    """Coarse support bounds 1 cm too small skip sector pairs that decide the answer: the judgement must fail."""
    design = DESIGNS["modboat"]
    wk, wu, supc = _garbage_table(design, "vertical", 2)
    with pytest.raises(AssertionError):
        _planted_judgement(design, "vertical", _planted(), (wk, wu, supc - 1e-2))


def test_a_planted_walk_without_its_certificate_is_caught():
    """A walk that reports its first vertex's distance as the answer (no walk, no certificate) must be caught."""
    real = _kernels._walk

    def lazy_walk(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, qx, qy, cutoff):
        ok, lb, cx, cy = real(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy, qx, qy,
                              cutoff)
        wx, wy = _kernels._supp_k(vx, vy, pq, bk, i, oi, ei, ci, si, j, oj, ej, cj, sj, ca, sa, cb, sb, dx, dy,
                                  -qx, -qy)
        return True, math.hypot(wx, wy), wx, wy  # the first support's distance: an upper bound, not the distance

    design = DESIGNS["modboat"]
    with pytest.raises(AssertionError):
        _planted_judgement(design, "vertical", _planted(_walk=lazy_walk), _garbage_table(design, "vertical", 3))


def _with_threads(n, fn):
    old = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        return fn()
    finally:
        numba.set_num_threads(old)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
@pytest.mark.parametrize("pair", ["vertical", "horizontal", OFFSETS[0]], ids=str)
def test_warm_batches_are_bit_identical_across_threads_and_positions(pair):
    d = TailDesign.modboat()
    rng = np.random.default_rng(17)
    n = clearance.WARM_TABLE_MIN_PAIRS + 3 * _kernels._CHUNK + 11
    pa = rng.uniform(-PI, PI, n)
    pb = rng.uniform(-PI, PI, n)
    one = _with_threads(1, lambda: signed_clearance(d, pair, pa, pb))
    two = _with_threads(2, lambda: signed_clearance(d, pair, pa, pb))
    assert one.tobytes() == two.tobytes()
    # each pair's start depends only on its angles and the table: the same bits anywhere in a batch
    part = _with_threads(2, lambda: signed_clearance(d, pair, pa[100:], pb[100:]))
    assert part.tobytes() == one[100:].tobytes()


def test_warm_batch_keeps_nan_and_agrees_with_the_plain_start():
    d = TailDesign.modboat()
    rng = np.random.default_rng(23)
    pa = rng.uniform(-PI, PI, 2000)
    pb = rng.uniform(-PI, PI, 2000)
    pa[7] = np.nan
    pb[11] = np.inf
    w = _warm(d, "vertical", pa, pb)
    assert np.isnan(w[7]) and np.isnan(w[11])
    ok = np.isfinite(pa) & np.isfinite(pb)
    plain = np.empty(len(pa))
    _kernels.clearance_many(*clearance._table_args(d), 0.0, -d.pitch, pa, pb, plain)
    # both stop within their tolerances of the polygons' exact answer: GJK's where apart, EPA's where overlapping
    assert np.max(np.abs(w[ok] - plain[ok])) <= 2 * _kernels._EPA_TOL


def test_warmup_refuses_an_unknown_part():
    """The half-warm-up that the test run starts in two processes names the bad part and the valid ones."""
    from modboat_verify.kernel.warmup import WARMUP_PARTS, warmup

    assert WARMUP_PARTS == ("clearance", "search")
    for bad in ("Clearance", "", 1):
        with pytest.raises(ValueError, match="part=.*clearance, search"):
            warmup(bad)
