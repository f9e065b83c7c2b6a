"""numba kernels: rigorous minimum of a pair's clearance along one cycle of general waveforms.

Boat ``a`` follows ``phi_a(theta) = p_a + A_a cos(theta + f_a)`` with
``theta = w t`` over one turn ``[0, 2 pi)``, and boat ``b`` likewise; the pair
traces the closed curve ``(phi_a(theta), phi_b(theta))``.  The least clearance
along it is bracketed by branch and bound over boxes of the two boats'
arguments ``(theta_a, theta_b)``:

- without a clock offset the arguments are one, ``theta_a = theta_b``, and a
  box is an interval of ``theta``;
- a boat's clock may run up to ``e`` (rad of ``theta``) off the other's (the
  phase-locked motors' clock offset, ``w delta``): the pair visits
  ``(phi_a(theta_a), phi_b(theta_b))`` for every ``|theta_b - theta_a| <= e``,
  so a box is a rectangle of the two arguments, clipped to that band (the
  clip keeps the box's corners ``(a0, b0)``, ``(a1, b1)`` and so its centre in
  the band), and it is split along the argument whose angle moves more over
  it (in step, both together);
- over a box of half-width ``h_i`` about ``theta_i`` each angle stays within
  ``d_i = A_i min(h_i, |sin(theta_i + f_i)| h_i + h_i^2 / 2)`` of its value at
  the centre (``|cos(x + s) - cos(x)| <= |sin x| |s| + s^2 / 2``, and ``<= |s|``);
- so the clearance over the box is at least the kernel's value at the
  centre minus the kernel's error bound ``eps``, minus ``r_max (d_a + d_b)``
  (the clearance is Lipschitz with constant ``r_max`` in each angle,
  docs/conventions.md §3), minus a rounding allowance; call the three terms
  the box's ``need``;
- or at least the least cell bound of the clearance field's min-pyramid
  over the box those deviations span (no kernel work);
- a kernel value ``<= margin`` at a point of the curve is a witness.

Boxes are split until decided, down to a half-width of ``_MIN_H`` rad or
the evaluation budget (then ``undecided``, never ``safe``).  A point whose
kernel value is above the margin by less than ``eps`` (plus the caller's
resolution ``res``) is never proven: its box is not split further
(``undecided`` unless a witness turns up).

Quick decisions (with ``tol = inf``, the guard's and the batch's use; they
change no leaf bound that matters).  The kernel's yes/no form (``_pair`` mode
1, which stops as soon as it knows whether the clearance exceeds a threshold,
docs/kernel.md) stands in for its value where that is all the search uses:

- a box whose parent's sample predicts a proof is asked whether the
  clearance at its centre exceeds ``claim + need``, ``claim`` the least leaf
  bound so far (or just above the margin when that is lower); a yes proves
  it with the bound ``claim``, which leaves the least bound reported as it
  is; a no costs the value after it;
- a box whose freshly evaluated parent was split is asked whether it exceeds
  ``margin + res + eps`` plus the allowance (the threshold below which a box
  is hopeless); a yes means it is neither a witness nor hopeless, and it is
  split without its value;
- the contact scan asks whether each point exceeds the margin (or the least
  witness found so far): only a no costs the value.

Every threshold is raised by GJK's stopping gap (``1e-12`` m), within which
the yes/no form may disagree with the value.

Order of the search (no bound depends on it): seed intervals the field proves
whole are leaves at once; the others are scanned for a contact (in step and,
with a clock offset, at the offsets ``+-e``) before any proof work; stopping
at the first contact, a pair also ends at its first box that cannot be
proven, and the batch scans every pair before proving any (docs/general.md).

Rounding.  The evaluated point differs from the exact curve point at the
float centre by a few float steps of the angles, the box ends, the band's
clip and the closing of the turn (``2 pi`` as a float) by a few steps of
``theta``; each bound subtracts ``r_max (A_a + A_b + 2) 1e-12`` m (0.4 pm for
the paper's design), far above those steps, plus the region kernel's own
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
_CLAIM = 1e-15  # m: a box the quick decision proves is claimed at least this far above the margin
_GJK_GAP = 1e-12  # m: the quick decision's threshold is raised by GJK's stopping gap (docs/kernel.md)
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
def _deviation(amp, x, h):
    """Bound on ``|amp cos(x + s) - amp cos(x)|`` over ``|s| <= h`` (rad): ``amp min(h, |sin x| h + h^2 / 2)``."""
    return amp * min(h, abs(math.sin(x)) * h + 0.5 * h * h)


@njit(cache=True)
def _box(pa, aa, fa, pb, ab, fb, a0, a1, b0, b1):
    """A box of the two boats' arguments ``theta_a in [a0, a1]``, ``theta_b in [b0, b1]``: its centre, the
    curve's angles there, and bounds on how far each angle moves over the box.

    Returns ``(am, bm, qa, qb, da, db)``: over the box ``|phi_a - qa| <= da`` and ``|phi_b - qb| <= db``.
    """
    am = 0.5 * (a0 + a1)
    bm = 0.5 * (b0 + b1)
    ha = max(a1 - am, am - a0)
    hb = max(b1 - bm, bm - b0)
    xa = am + fa
    xb = bm + fb
    return (am, bm, pa + aa * math.cos(xa), pb + ab * math.cos(xb), _deviation(aa, xa, ha),
            _deviation(ab, xb, hb))


@njit(cache=True)
def _seed(k, nseed, e):
    """Seed ``k`` of ``nseed`` over one turn: ``theta_a in [t0, t1]``, ``theta_b in [t0 - e, t1 + e]``."""
    hs = _TWO_PI / nseed
    t0 = k * hs
    t1 = _TWO_PI if k + 1 == nseed else (k + 1) * hs
    return t0, t1, t0 - e, t1 + e


@njit(cache=True)
def _seed_field_bound(pyr, pyr_off, pyr_n, pa, aa, fa, pb, ab, fb, k, nseed, e, slack):
    """The field's lower bound (m) over seed ``k`` (``-inf`` without a field)."""
    if pyr_n == 0:
        return -np.inf
    a0, a1, b0, b1 = _seed(k, nseed, e)
    _, _, qa, qb, da, db = _box(pa, aa, fa, pb, ab, fb, a0, a1, b0, b1)
    return _field_bound(pyr, pyr_off, pyr_n, qa - da, qa + da, qb - db, qb + db) - slack


@njit(cache=True)
def _scan_point(k, nseed, q, nscan, pa, aa, fa, pb, ab, fb, e):
    """Scan point ``q`` of seed ``k``: the midpoint of either half, in step or at the offset ``+-e``.

    Returns ``(theta_a, phi_a, phi_b)``.
    """
    t0, t1, _, _ = _seed(k, nseed, e)
    tm = t0 + (q // nscan + 0.5) * (0.5 * (t1 - t0))
    sk = 0.0 if q % nscan == 0 else (e if q % nscan == 1 else -e)
    return tm, pa + aa * math.cos(tm + fa), pb + ab * math.cos(tm + sk + fb)


@njit(cache=True)
def _slack(lip, aa, ab):
    """Rounding allowance (m) of every bound (see the module docstring)."""
    return lip * (_ROUND * (_ANGLE_LIMIT + 2.0 * _PI) + (aa + ab + 2.0) * _ROUND_ABS)


@njit(cache=True)
def _leaf(leaves, nleaf, t0, t1):
    """Record a leaf's ``theta`` interval; the new count (``-1`` once the record overflows)."""
    if leaves.shape[0] == 0 or nleaf < 0:
        return nleaf
    if nleaf >= leaves.shape[0]:
        return -1
    leaves[nleaf, 0] = t0
    leaves[nleaf, 1] = t1
    return nleaf + 1


@njit(cache=True)
def _sample(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, above, quick, ws, wi):
    """``(above, value, calls)``: the kernel's clearance (m) at ``(qa, qb)`` and the kernel calls spent.

    With ``quick``, the kernel's yes/no decision comes first (it stops as soon
    as the answer is known): where it finds the clearance above ``above``,
    ``(True, nan, 1)`` without the value; otherwise ``(False, value, 2)``.
    Without ``quick``: ``(False, value, 1)``.
    """
    if quick:
        if _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, 1, above, ws, wi) == 0.0:
            return True, np.nan, 1
        return False, _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, 0, 0.0, ws, wi), 2
    return False, _pair(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, 0, 0.0, ws, wi), 1


@njit(cache=True)
def _push(st, sp, a0, a1, b0, b1, v, fresh):
    """Push a box on the stack, with the sample of its nearest ancestor evaluated and whether that is its
    parent; the new depth."""
    st[sp, 0] = a0
    st[sp, 1] = a1
    st[sp, 2] = b0
    st[sp, 3] = b1
    st[sp, 4] = v
    st[sp, 5] = 1.0 if fresh else 0.0
    return sp + 1


@njit(cache=True)
def _fill(out, status, lb, ub, wt, wa, wb, evals, visited, nleaf):
    out[0] = status
    out[1] = lb
    out[2] = ub
    out[3] = wt
    out[4] = wa
    out[5] = wb
    out[6] = evals
    out[7] = visited
    out[8] = nleaf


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
        _fill(out, UNDECIDED, -np.inf, np.inf, np.nan, np.nan, np.nan, 0, 0, 0)
        return
    nleaf = 0
    slack = _slack(lip, aa, ab)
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
    for k in range(nseed - 1, -1, -1):
        a0, a1, b0, b1 = _seed(k, nseed, e)
        lb = _seed_field_bound(pyr, pyr_off, pyr_n, pa, aa, fa, pb, ab, fb, k, nseed, e, slack)
        if lb > margin and not lb < ub - tol:
            visited += 1
            lbg = min(lbg, lb)
            nleaf = _leaf(leaves, nleaf, a0, a1)
            continue
        sp = _push(st, sp, a0, a1, b0, b1, np.nan, False)
        for q in range(2 * nscan):
            tm, qa, qb = _scan_point(k, nseed, q, nscan, pa, aa, fa, pb, ab, fb, e)
            # the value only where it is a witness or below the least found (a witness's) so far
            _, v, n = _sample(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, min(margin, ub), tol == np.inf,
                              ws, wi)
            evals += n
            if v < ub:
                ub = v
                wt = tm
                wa = qa
                wb = qb
            if v <= margin and stop_at_witness:
                _fill(out, UNSAFE, -np.inf, ub, wt, wa, wb, evals, visited, 0)
                return
    while sp > 0:
        sp -= 1
        a0 = st[sp, 0]
        a1 = st[sp, 1]
        b0 = st[sp, 2]
        b1 = st[sp, 3]
        vr = st[sp, 4]  # the sample of the nearest ancestor evaluated (NaN for a seed)
        parent = st[sp, 5] == 1.0  # and that ancestor is the parent
        if e > 0.0:
            # the pair visits (theta_a, theta_b) with |theta_b - theta_a| <= e only: clip the box to that band
            # (its corners (a0, b0) and (a1, b1), and so its centre, then lie in the band); a clip that rounding
            # inverts is not applied (the unclipped box holds it)
            c0 = max(b0, a0 - e)
            c1 = min(b1, a1 + e)
            g0 = max(a0, c0 - e)
            g1 = min(a1, c1 + e)
            if c0 <= c1 and g0 <= g1:
                a0 = g0
                a1 = g1
                b0 = c0
                b1 = c1
        visited += 1
        am, bm, qa, qb, da, db = _box(pa, aa, fa, pb, ab, fb, a0, a1, b0, b1)
        # split boat b's argument alone where its angle moves more over the box (with a clock offset the two
        # arguments are independent within the band), else both (without one they are the same)
        split_b = e > 0.0 and db > da
        if split_b:
            small = max(b1 - bm, bm - b0) < _MIN_H
        else:
            small = max(a1 - am, am - a0) < _MIN_H or (aa == 0.0 and ab == 0.0)
        lb = _field_bound(pyr, pyr_off, pyr_n, qa - da, qa + da, qb - db, qb + db) - slack
        hopeless = False
        v = vr
        fresh = False
        if not lb > margin or lb < ub - tol:
            need = eps + lip * (da + db) + slack  # the box's bound is its sample minus this
            # the quick decisions of the module docstring, where the ancestor's sample predicts the outcome
            claim = max(lbg, margin + _CLAIM)
            quick = tol == np.inf and vr == vr and ub > margin and claim > margin
            outcome = 0  # 0: the value is known, 1: proven above the claim, 2: to be split
            if quick and lbg < np.inf and vr > claim + need:
                above, v, n = _sample(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb,
                                      claim + need + _GJK_GAP, True, ws, wi)
                outcome = 1 if above else 0
            elif (quick and parent and not small and evals + 2 < max_evals and visited < 4 * max_evals
                  and sp + 2 <= _STACK):
                above, v, n = _sample(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb,
                                      margin + res + eps + slack + _GJK_GAP, True, ws, wi)
                outcome = 2 if above else 0
            else:
                _, v, n = _sample(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, 0.0, False, ws, wi)
            evals += n
            fresh = outcome == 0
            if outcome == 1:
                lb = max(lb, claim)
                v = vr
            elif outcome == 2:
                v = vr  # lb <= margin: it is split
            else:
                if v < ub:
                    ub = v
                    wt = am
                    wa = qa
                    wb = qb
                lb = max(lb, v - need)
                # no box around this point is ever proven (or, with a resolution res > 0, none wider than the
                # resolution asks for): splitting cannot decide it
                hopeless = v - eps - slack <= margin + res
        if stop_at_witness and ub <= margin:
            stopped = True
            break
        decide = lb <= margin and ub > margin
        precise = lb < ub - tol and 2 * evals < max_evals
        refine = (decide and not hopeless) or precise
        if not refine or small or evals >= max_evals or visited >= 4 * max_evals or sp + 2 > _STACK:
            if decide:
                undecided = True
                if stop_at_witness:
                    break  # the pair cannot be proven: the caller rejects at the first pair not proven
            lbg = min(lbg, lb)
            nleaf = _leaf(leaves, nleaf, a0, a1)
            continue
        # the lower half on top: the curve is explored in the order of theta
        if split_b:
            sp = _push(st, sp, a0, a1, bm, b1, v, fresh)
            sp = _push(st, sp, a0, a1, b0, bm, v, fresh)
        elif e > 0.0:
            sp = _push(st, sp, am, a1, b0, b1, v, fresh)
            sp = _push(st, sp, a0, am, b0, b1, v, fresh)
        else:
            sp = _push(st, sp, am, a1, am, a1, v, fresh)
            sp = _push(st, sp, a0, am, a0, am, v, fresh)
    if stopped or (undecided and stop_at_witness):
        lbg = -np.inf  # the search ended early: no bound for the rest of the cycle
    if ub <= margin:
        status = UNSAFE
    elif lbg > margin and not undecided:
        status = SAFE
    else:
        status = UNDECIDED
    _fill(out, status, min(lbg, ub), ub, wt, wa, wb, evals, visited, nleaf)


@njit(cache=True)
def curve_min(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, eps, lip, pyr, pyr_off, pyr_n,
              pa, aa, fa, pb, ab, fb, e, margin, res, tol, stop_at_witness, max_evals, out, leaves):
    """One pair's general cycle (see :func:`_curve_min`)."""
    ws, wi = _scratch(sec)
    st = np.empty((_STACK, 6))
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
    slack = _slack(lip, aa, ab)
    nscan = 1 if e == 0.0 else 3
    evals = 0
    for k in range(_SEEDS):
        if _seed_field_bound(pyr, pyr_off, pyr_n, pa, aa, fa, pb, ab, fb, k, _SEEDS, e, slack) > margin:
            continue
        for q in range(2 * nscan):
            tm, qa, qb = _scan_point(k, _SEEDS, q, nscan, pa, aa, fa, pb, ab, fb, e)
            _, v, n = _sample(vx, vy, pq, bk, sc, sec, bc, sup, dx, dy, qa, qb, margin, True, ws, wi)
            evals += n
            if v <= margin:
                _fill(row, UNSAFE, -np.inf, v, tm, qa, qb, evals, 0, 0)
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
    st = np.empty((_STACK, 6))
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
