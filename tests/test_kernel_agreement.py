"""The batched kernel against the shapely reference, and its threads against one thread.

The fast, default-tier form of ``benchmarks/check_kernel_agreement.py``: a
few dozen pairs per case of the paper's design and of random
piecewise-linear designs, for the four pair kinds and general offsets (the
cell offsets of pairs farther than one pitch), uniform and near contact,
judged by the independent shapely reference within both stated error
bounds.  Then the parallel batch: ``clearance_many`` and ``collides_many``
split a batch into fixed chunks, so their answers must be bit-identical on
one thread and on several; and a planted bug (a sector-pair bound that
prunes too much) must be caught by the same judgement.
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np
import pytest

from modboat_verify import PAIRS, TailDesign, collides, kernel_error_bound, signed_clearance
from modboat_verify.kernel import _kernels
from modboat_verify.kernel.outline import outline_table
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound

PI = math.pi
SIGN_BAND = 1e-5  # m: the reference's sign is trusted outside this band (as in test_reference.py)
OFFSETS = ((0.2286, -0.1524), (0.0, 0.3048), (-0.1, 0.23))  # m: general offsets, e.g. two cells apart


def _random_design(rng) -> TailDesign:
    n = int(rng.integers(3, 8))
    d = np.unique(np.round(rng.uniform(-PI + 0.01, PI - 0.01, n), 6))
    r = rng.uniform(0.02, 0.07, len(d))
    r[np.argmin(np.abs(d))] = rng.uniform(0.06, 0.09)
    r_end = float(rng.uniform(0.02, 0.07))
    knots = [[-PI, r_end], *([float(a), float(b)] for a, b in zip(d, r)), [PI, r_end]]
    return TailDesign.modboat().replace(tail={"profile": "piecewise-linear", "r_t": 0.0762, "knots": knots})


DESIGNS = [("modboat", TailDesign.modboat())] + [(f"random-{s}", _random_design(np.random.default_rng(s)))
                                                 for s in (3, 11)]


def _pairs(design, pair, rng, n_uniform=8, n_near=8):
    """Uniform angles plus angles near this pair's contact (or closest approach), found with the reference's help."""
    pa = rng.uniform(-PI, PI, 400)
    pb = rng.uniform(-PI, PI, 400)
    c = signed_clearance(design, pair, pa, pb)
    near = np.argsort(np.abs(c))[:n_near]
    return np.concatenate([pa[:n_uniform], pa[near]]), np.concatenate([pb[:n_uniform], pb[near]])


def _judge(design, pair, pa, pb, values, context):
    bound = kernel_error_bound(design) + reference_error_bound(design)
    for a, b, k in zip(pa, pb, values):
        r = reference_clearance(design, pair, a, b)
        if r > SIGN_BAND:
            # apart: the kernel's stated bound, true <= value <= true + bound, up to the reference's own error
            assert r - bound <= k <= r + bound, f"{context} at ({a!r}, {b!r}): kernel {k!r}, reference {r!r}"
        elif r < -SIGN_BAND:
            assert k < 0.0, f"{context} at ({a!r}, {b!r}): kernel {k!r} apart, reference {r!r} overlapping"


@pytest.mark.parametrize("pair", sorted(PAIRS) + list(OFFSETS), ids=str)
@pytest.mark.parametrize("name, design", DESIGNS, ids=[n for n, _ in DESIGNS])
def test_batched_kernel_agrees_with_the_reference(name, design, pair):
    rng = np.random.default_rng(hash((name, str(pair))) % 2**32)
    pa, pb = _pairs(design, pair, rng)
    values = signed_clearance(design, pair, pa, pb)
    _judge(design, pair, pa, pb, values, f"{name} {pair}")
    # collides decides the same outside the GJK tolerance of the margin
    for margin in (0.0, 1e-3):
        hit = collides(design, pair, pa, pb, margin=margin)
        away = np.abs(values - margin) > 1e-11
        assert np.array_equal(hit[away], (values <= margin)[away]), f"{name} {pair} margin {margin}"


def _with_threads(n, fn):
    old = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        return fn()
    finally:
        numba.set_num_threads(old)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
@pytest.mark.parametrize("pair", ["vertical", "horizontal", (0.2286, -0.1524)], ids=str)
def test_parallel_batches_are_bit_identical_to_one_thread(pair):
    """Several chunks (and a ragged last one): the same bits on 1 and 2 threads, and with the batch's start moved."""
    d = TailDesign.modboat()
    rng = np.random.default_rng(7)
    n = 5 * _kernels._CHUNK + 37
    pa = rng.uniform(-PI, PI, n)
    pb = rng.uniform(-PI, PI, n)
    one = _with_threads(1, lambda: signed_clearance(d, pair, pa, pb))
    two = _with_threads(2, lambda: signed_clearance(d, pair, pa, pb))
    assert one.tobytes() == two.tobytes()
    c1 = _with_threads(1, lambda: collides(d, pair, pa, pb, margin=5e-4))
    c2 = _with_threads(2, lambda: collides(d, pair, pa, pb, margin=5e-4))
    assert np.array_equal(c1, c2)
    # chunks start fresh: the same pairs in another batch agree within GJK's tolerance (the warm start differs)
    part = signed_clearance(d, pair, pa[100:], pb[100:])
    assert np.max(np.abs(part - one[100:])) <= 2 * _kernels._GJK_TOL + 1e-15


def test_a_planted_over_pruning_bug_is_caught():
    """Make the support-sample bounds 1 cm too optimistic: the reference judgement must fail somewhere."""
    d = TailDesign.modboat()
    t = outline_table(d)
    rng = np.random.default_rng(5)
    pa, pb = _pairs(d, "vertical", rng, n_uniform=24, n_near=24)
    # run the Python source of _pair_pre with an over-optimistic support table: pairs get skipped that matter
    src = _kernels._pair_pre.py_func
    planted = types.FunctionType(src.__code__, dict(src.__globals__), "_pair_pre_planted")
    bad_sup = t.sup - 1e-2
    ws, wi = _kernels._scratch(t.sec_off)
    dx, dy = 0.0, -d.pitch
    vals = np.array([planted(t.vx, t.vy, t.pq, t.bk, t.sc, t.sec_off, t.bc, bad_sup, dx, dy, math.hypot(dx, dy),
                             math.atan2(dy, dx), a, b, 0, 0.0, ws, wi) for a, b in zip(pa, pb)])
    with pytest.raises(AssertionError):
        _judge(d, "vertical", pa, pb, vals, "planted")
