"""numba kernels: rigorous minimum of a pair's clearance along one cycle of general waveforms.

Boat ``a`` follows ``phi_a(theta) = p_a + A_a cos(theta + f_a)`` with
``theta = w t`` over one turn ``[0, 2 pi)``, and boat ``b`` likewise; the pair
traces the closed curve ``(phi_a(theta), phi_b(theta))``.  The least clearance
along it is bracketed by branch and bound over ``theta``:

- an interval of half-width ``h`` about ``theta_m`` keeps each angle within
  ``d_i = A_i min(h, |sin(theta_m + f_i)| h + h^2 / 2)`` of its value at
  ``theta_m`` (``|cos(x + s) - cos(x)| <= |sin x| |s| + s^2 / 2``, and ``<= |s|``);
- a boat's clock may run up to ``e`` (rad of ``theta``) off the other's
  (the phase-locked motors' clock offset, ``w delta``): the pair visits
  ``(phi_a(theta), phi_b(theta + d))`` for ``|d| <= e``, so the search runs
  over boxes of ``(theta, d)``; over a box of half-widths ``(h, h_d)`` boat
  ``b``'s argument moves at most ``h + h_d`` (``d`` is split when it is the
  wider side);
- so the clearance over the interval is at least the kernel's value at
  ``theta_m`` minus the kernel's error bound ``eps``, minus ``r_max`` times
  the sum of the two angle deviations (the clearance is Lipschitz with
  constant ``r_max`` in each angle, docs/conventions.md §3), minus a
  rounding allowance;
- or at least the least cell bound of the clearance field's min-pyramid
  over the box those deviations span (no kernel work);
- a kernel value ``<= margin`` at a point of the curve is a witness.

Intervals are split until decided, down to a half-width of ``_MIN_H`` rad or
the evaluation budget (then ``undecided``, never ``safe``).  A point whose
kernel value is above the margin by less than ``eps`` (plus the caller's
resolution ``res``) is never proven: its interval is not split further
(``undecided`` unless a witness turns up).

Order of the search (no bound depends on it): seed intervals the field proves
whole are leaves at once; the others are scanned for a contact (in step and,
with a clock offset, at the offsets ``+-e``) before any proof work; stopping
at the first contact, a pair also ends at its first interval that cannot be
proven, and the batch scans every pair before proving any (docs/general.md).

Rounding.  The evaluated point differs from the exact curve point at the
float ``theta_m`` by a few float steps of the angles, the interval ends and
the closing of the turn (``2 pi`` as a float) by a few steps of ``theta``;
each bound subtracts ``r_max (A_a + A_b + 2) 1e-12`` m (0.4 pm for the
paper's design), far above those steps, plus the region kernel's own
allowance for grid nodes (``_region``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._kernels import _pair, _scratch
from ._region import _ANGLE_LIMIT, _PI, _ROUND, SAFE, UNDECIDED, UNSAFE

__all__: list[str] = []

_TWO_PI = 2.0 * math.pi
_MIN_H = 1e-10  # rad of theta: intervals narrower than this are not split
_ROUND_ABS = 1e-12  # rad: rounding allowance of the curve's points (see the module docstring)
_STACK = 512
_SEEDS = 32  # initial intervals over one turn
UNCHECKED = 3  # batch status of a pair left out after an earlier pair's witness


@njit(cache=True)
def _field_bound(pyr, pyr_off, pyr_n, x0, x1, y0, y1):
    """Least min-pyramid cell bound over the cells that may meet the box (``-inf`` without a field)."""
    if pyr_n == 0:
        return -np.inf
    w = max(x1 - x0, y1 - y0)
    nlev = len(pyr_off) - 1
    lev = 0
    while lev < nlev - 1 and 2.0 * _PI / (pyr_n >> lev) < w:
        lev += 1
    nk = pyr_n >> lev
    hk = 2.0 * _PI / nk
    if hk < w:
        return -np.inf  # wider than a top cell: not worth a pyramid walk
    # cell ranges widened by a millionth of a cell each way: the quotients' rounding never misses a cell
    i0 = int(math.floor((x0 + _PI) / hk - 1e-6))
    i1 = int(math.floor((x1 + _PI) / hk + 1e-6))
    j0 = int(math.floor((y0 + _PI) / hk - 1e-6))
    j1 = int(math.floor((y1 + _PI) / hk + 1e-6))
    lb = np.inf
    for i in range(i0, i1 + 1):
        ii = i % nk
        for j in range(j0, j1 + 1):
            jj = j % nk
            lb = min(lb, pyr[pyr_off[lev] + ii * nk + jj])
    return lb


@njit(cache=True)
def _curve_min(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, eps, lip, pyr, pyr_off, pyr_n,
               pa, aa, fa, pb, ab, fb, e, margin, res, tol, stop_at_witness, max_evals, out, ws, wi, st, leaves):
    """Bracket the least clearance along one general cycle of one pair.

    ``out`` receives: status, lower bound (m), least value found (m), witness
    theta (rad), witness phi_a, witness phi_b (rad), kernel evaluations,
    intervals visited, leaves recorded.  ``leaves`` (k, 2): when ``k > 0``,
    the ``theta`` interval of every leaf, in the order visited (``-1``
    recorded when more than ``k`` leaves: the record is incomplete).
    """
    mag = max(abs(pa) + aa, abs(pb) + ab)
    if not mag <= _ANGLE_LIMIT or not (aa >= 0.0 and ab >= 0.0 and e >= 0.0):
        out[0] = UNDECIDED
        out[1] = -np.inf
        out[2] = np.inf
        out[3] = np.nan
        out[4] = np.nan
        out[5] = np.nan
        out[6] = 0
        out[7] = 0
        out[8] = 0
        return
    nleaf = 0
    slack = lip * (_ROUND * (_ANGLE_LIMIT + 2.0 * _PI) + (aa + ab + 2.0) * _ROUND_ABS)
    ub = np.inf
    wt = np.nan
    wa = np.nan
    wb = np.nan
    evals = 0
    visited = 0
    lbg = np.inf
    undecided = False
    stopped = False
    sp = 0
    if aa == 0.0 and ab == 0.0:
        nseed = 1  # a point: one evaluation decides what can be decided
    else:
        nseed = _SEEDS
    # the seeds: those the clearance field proves whole (no kernel work) are leaves at once; the others are
    # pushed for the branch and bound, and, before any proof work, scanned for a contact at the midpoints of
    # their halves (most rejected commands are decided here): in step, and with a clock offset also at the
    # two extreme offsets +-e, where contacts that only an offset makes show first.  Without
    # stop_at_witness a witness found here ends the refinement early.
    nscan = 0
    if nseed > 1 and (stop_at_witness or e > 0.0):
        nscan = 1 if e == 0.0 else 3
    hs = _TWO_PI / nseed
    for k in range(nseed - 1, -1, -1):
        t0 = k * hs
        t1 = _TWO_PI if k + 1 == nseed else (k + 1) * hs
        if pyr_n > 0:
            tm = 0.5 * (t0 + t1)
            h = max(t1 - tm, tm - t0)
            xa = tm + fa
            xb = tm + fb
            hb = h + e
            qa = pa + aa * math.cos(xa)
            qb = pb + ab * math.cos(xb)
            da = aa * min(h, abs(math.sin(xa)) * h + 0.5 * h * h)
            db = ab * min(hb, abs(math.sin(xb)) * hb + 0.5 * hb * hb)
            lb = _field_bound(pyr, pyr_off, pyr_n, qa - da, qa + da, qb - db, qb + db) - slack
            if lb > margin and not lb < ub - tol:
                visited += 1
                lbg = min(lbg, lb)
                if leaves.shape[0] > 0 and nleaf >= 0:
                    if nleaf < leaves.shape[0]:
                        leaves[nleaf, 0] = t0
                        leaves[nleaf, 1] = t1
                        nleaf += 1
                    else:
                        nleaf = -1
                continue
        st[sp, 0] = t0
        st[sp, 1] = t1
        st[sp, 2] = -e
        st[sp, 3] = e
        sp += 1
        for q in range(2 * nscan):
            tm = t0 + (q // nscan + 0.5) * (0.5 * (t1 - t0))
            sk = 0.0 if q % nscan == 0 else (e if q % nscan == 1 else -e)
            qa = pa + aa * math.cos(tm + fa)
            qb = pb + ab * math.cos(tm + sk + fb)
            v = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, 0, 0.0, ws, wi)
            evals += 1
            if v < ub:
                ub = v
                wt = tm
                wa = qa
                wb = qb
            if v <= margin and stop_at_witness:
                out[0] = UNSAFE
                out[1] = -np.inf
                out[2] = ub
                out[3] = wt
                out[4] = wa
                out[5] = wb
                out[6] = evals
                out[7] = visited
                out[8] = 0
                return
    while sp > 0:
        sp -= 1
        t0 = st[sp, 0]
        t1 = st[sp, 1]
        s0 = st[sp, 2]
        s1 = st[sp, 3]
        tm = 0.5 * (t0 + t1)
        h = max(t1 - tm, tm - t0)
        sm = 0.5 * (s0 + s1)
        hd = max(s1 - sm, sm - s0)
        visited += 1
        xa = tm + fa
        xb = tm + sm + fb  # boat b's clock runs sm (rad of w t) off boat a's
        qa = pa + aa * math.cos(xa)
        qb = pb + ab * math.cos(xb)
        hb = h + hd
        da = aa * min(h, abs(math.sin(xa)) * h + 0.5 * h * h)
        db = ab * min(hb, abs(math.sin(xb)) * hb + 0.5 * hb * hb)
        lb = _field_bound(pyr, pyr_off, pyr_n, qa - da, qa + da, qb - db, qb + db) - slack
        hopeless = False
        if not lb > margin or lb < ub - tol:
            v = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, 0, 0.0, ws, wi)
            evals += 1
            if v < ub:
                ub = v
                wt = tm
                wa = qa
                wb = qb
            lb = max(lb, v - eps - lip * (da + db) - slack)
            # no box around this point is ever proven (or, with a resolution res > 0, none wider than the
            # resolution asks for): splitting cannot decide it
            hopeless = v - eps - slack <= margin + res
        if stop_at_witness and ub <= margin:
            stopped = True
            break
        decide = lb <= margin and ub > margin
        precise = lb < ub - tol and 2 * evals < max_evals
        refine = (decide and not hopeless) or precise
        small = max(h, hd) < _MIN_H or (aa == 0.0 and ab == 0.0)
        if not refine or small or evals >= max_evals or visited >= 4 * max_evals or sp + 2 > _STACK:
            if decide:
                undecided = True
                if stop_at_witness:
                    break  # the pair cannot be proven: the caller rejects at the first pair not proven
            lbg = min(lbg, lb)
            if leaves.shape[0] > 0 and nleaf >= 0:
                if nleaf < leaves.shape[0]:
                    leaves[nleaf, 0] = t0
                    leaves[nleaf, 1] = t1
                    nleaf += 1
                else:
                    nleaf = -1
            continue
        if hd > h:  # split the clock offset
            st[sp, 0] = t0
            st[sp, 1] = t1
            st[sp, 2] = sm
            st[sp, 3] = s1
            sp += 1
            st[sp, 0] = t0
            st[sp, 1] = t1
            st[sp, 2] = s0
            st[sp, 3] = sm
            sp += 1
            continue
        # the lower half on top: the curve is explored in the order of theta
        st[sp, 0] = tm
        st[sp, 1] = t1
        st[sp, 2] = s0
        st[sp, 3] = s1
        sp += 1
        st[sp, 0] = t0
        st[sp, 1] = tm
        st[sp, 2] = s0
        st[sp, 3] = s1
        sp += 1
    if stopped or (undecided and stop_at_witness):
        lbg = -np.inf  # the search ended early: no bound for the rest of the cycle
    if ub <= margin:
        status = UNSAFE
    elif lbg > margin and not undecided:
        status = SAFE
    else:
        status = UNDECIDED
    out[0] = status
    out[1] = min(lbg, ub)
    out[2] = ub
    out[3] = wt
    out[4] = wa
    out[5] = wb
    out[6] = evals
    out[7] = visited
    out[8] = nleaf


@njit(cache=True)
def curve_min(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, eps, lip, pyr, pyr_off, pyr_n,
              pa, aa, fa, pb, ab, fb, e, margin, res, tol, stop_at_witness, max_evals, out, leaves):
    """One pair's general cycle (see :func:`_curve_min`)."""
    ws, wi = _scratch(sec)
    st = np.empty((_STACK, 4))
    _curve_min(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, eps, lip, pyr, pyr_off, pyr_n,
               pa, aa, fa, pb, ab, fb, e, margin, res, tol, stop_at_witness, max_evals, out, ws, wi, st, leaves)


@njit(cache=True)
def _scan(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, lip, pyr, pyr_off, pyr_n, pa, aa, fa, pb, ab, fb, e, margin,
          ws, wi, row):
    """The contact scan of :func:`_curve_min` alone (no proof): ``row[0]`` 1 when a witness is found, with
    ``row[2:7]`` as in :func:`_curve_min`; otherwise ``row[0]`` 2 and ``row[6]`` the evaluations spent."""
    row[0] = UNDECIDED
    row[2] = np.inf
    row[6] = 0
    if aa == 0.0 and ab == 0.0:
        return
    slack = lip * (_ROUND * (_ANGLE_LIMIT + 2.0 * _PI) + (aa + ab + 2.0) * _ROUND_ABS)
    nscan = 1 if e == 0.0 else 3
    hs = _TWO_PI / _SEEDS
    evals = 0
    for k in range(_SEEDS):
        t0 = k * hs
        t1 = _TWO_PI if k + 1 == _SEEDS else (k + 1) * hs
        if pyr_n > 0:
            tm = 0.5 * (t0 + t1)
            h = max(t1 - tm, tm - t0)
            xa = tm + fa
            xb = tm + fb
            hb = h + e
            qa = pa + aa * math.cos(xa)
            qb = pb + ab * math.cos(xb)
            da = aa * min(h, abs(math.sin(xa)) * h + 0.5 * h * h)
            db = ab * min(hb, abs(math.sin(xb)) * hb + 0.5 * hb * hb)
            if _field_bound(pyr, pyr_off, pyr_n, qa - da, qa + da, qb - db, qb + db) - slack > margin:
                continue
        for q in range(2 * nscan):
            tm = t0 + (q // nscan + 0.5) * (0.5 * (t1 - t0))
            sk = 0.0 if q % nscan == 0 else (e if q % nscan == 1 else -e)
            qa = pa + aa * math.cos(tm + fa)
            qb = pb + ab * math.cos(tm + sk + fb)
            v = _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, 0, 0.0, ws, wi)
            evals += 1
            if v <= margin:
                row[0] = UNSAFE
                row[1] = -np.inf
                row[2] = v
                row[3] = tm
                row[4] = qa
                row[5] = qb
                row[6] = evals
                row[7] = 0
                row[8] = 0
                return
    row[6] = evals


@njit(cache=True)
def batch_curve_min(vx, vy, pq, bk, sc, sec, bc, sup, offs, eps, lip, pyr, pyr_offs, pyr_ns, kind, settled,
                    settled_value, ia, ib, phi0, amp, phase, e, margin, res, tol, stop_at_witness, max_evals,
                    out):
    """Every pair of a raft in one call: pair ``r`` is boats ``ia[r], ib[r]`` of kind ``kind[r]``.

    Pairs with ``settled[r]`` are settled by their disc bound ``settled_value[r]``
    (no kernel work).  ``out[r, :9]`` as for one pair (no leaves recorded).
    With ``stop_at_witness``, every pair is first scanned for a contact (no
    proof work); at a witness the other pairs are not checked (status
    ``UNCHECKED``, bounds NaN); then the pairs are proven in turn, and the
    pairs after the first one not proven (unsafe or undecided) are not
    checked.  Returns whether every pair is safe.
    """
    ws, wi = _scratch(sec)
    st = np.empty((_STACK, 4))
    row = np.empty(9)
    noleaves = np.empty((0, 2))
    if stop_at_witness:
        # a first pass over every pair: the contact scan alone, so that a contact in a later pair ends the
        # check before any proof work on the earlier ones; the pairs other than the witness's are not checked
        for r in range(len(kind)):
            if settled[r]:
                continue
            k = kind[r]
            a = ia[r]
            b = ib[r]
            _scan(vx, vy, pq, bk, sc, sec, bc, sup, offs[k, 0], offs[k, 1], lip, pyr, pyr_offs[k], pyr_ns[k],
                  phi0[a], amp[a], phase[a], phi0[b], amp[b], phase[b], e, margin, ws, wi, row)
            if row[0] == UNSAFE:
                for r2 in range(len(kind)):
                    out[r2, 0] = UNCHECKED
                    for q in range(1, 9):
                        out[r2, q] = np.nan
                for q in range(9):
                    out[r, q] = row[q]
                return False
    ok = True
    for r in range(len(kind)):
        if settled[r]:
            out[r, 0] = SAFE
            out[r, 1] = settled_value[r]
            out[r, 2] = np.nan
            for q in range(3, 6):
                out[r, q] = np.nan
            out[r, 6] = 0
            out[r, 7] = 0
            out[r, 8] = 0
            continue
        k = kind[r]
        a = ia[r]
        b = ib[r]
        _curve_min(vx, vy, pq, bk, sc, sec, bc, sup, offs[k, 0], offs[k, 1], eps, lip, pyr, pyr_offs[k], pyr_ns[k],
                   phi0[a], amp[a], phase[a], phi0[b], amp[b], phase[b], e, margin, res, tol, stop_at_witness,
                   max_evals, row, ws, wi, st, noleaves)
        for q in range(9):
            out[r, q] = row[q]
        if row[0] != SAFE:
            ok = False
        if stop_at_witness and row[0] != SAFE:
            for r2 in range(r + 1, len(kind)):
                out[r2, 0] = UNCHECKED
                for q in range(1, 9):
                    out[r2, q] = np.nan
            break
    return ok
