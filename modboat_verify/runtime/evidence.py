"""Leaf evidence of the guard's decisions, for ``Guard(..., proofs=True)``.

For each released command the guard writes, into its audit record, the
leaves that prove every neighbour pair safe over the command's cycle and over
the jump from the previous cycle's boundary (:func:`~modboat_verify.kernel.evidence.cover_region`,
the same leaves a certificate's proof holds).  ``modboat-verify audit --check
LOG`` re-checks them offline with the independent checker, rebuilding each
region from the logged commands themselves.

Record (``"proof"`` in a decision record): ``format``; ``pairs``: one entry
per lattice pair and motion (``cycle``, ``jump``) with ``pair`` (index into
the open record's ``proofs.pairs``), ``motion``, ``closed`` and ``leaves``
(rows ``[phi_a_lo, phi_b_lo, phi_a_hi, phi_b_hi, phi_a, phi_b, value_m]``);
diagonal pairs settled by the disc bound carry no leaves.  Under
``phase-locked`` motors the regions are the ones the guard proves (the cycle's
hexagon for the declared clock offset, the jump's two legs swept by the band
box for the declared skews) and a jump's entry holds the leaves of both legs.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernel.evidence import cover_region

__all__ = ["GUARD_PROOF_FORMAT", "decision_evidence", "plan_evidence", "motion_regions", "guard_evidence", "open_evidence",
           "check_proofs_flag"]

GUARD_PROOF_FORMAT = "modboat-verify.guard-proof/1"


def motion_regions(phi0_a, amp_a, phi0_b, amp_b, start_a, start_b, transition, band=None):
    """Vertices of a pair's cycle motion and of its jump from ``(start_a, start_b)`` (rad).

    ``phase-locked`` (``band = (long, short, e)``, :func:`_phase_locked_band`): the regions the guard's kernel
    proves: the cycle hexagon ``|c - c'| <= e`` and the list of the jump's two legs swept by the band box
    (each 8 vertices).  Otherwise the jump is one region.
    """
    sa, sb = math.cos(phi0_a), math.cos(phi0_b)
    cycle = [(phi0_a - sa * amp_a, phi0_b - sb * amp_b), (phi0_a + sa * amp_a, phi0_b + sb * amp_b)]
    end = cycle[1]
    if transition == "phase-locked":
        long_w, short_w, e = band
        e = min(e, 2.0)
        cc = ((-1.0, -1.0), (-1.0, -1.0 + e), (1.0 - e, 1.0), (1.0, 1.0), (1.0, 1.0 - e), (-1.0 + e, -1.0))
        cycle = [(phi0_a + sa * amp_a * c, phi0_b + sb * amp_b * max(-1.0, min(1.0, c2))) for c, c2 in cc]
        da, db = end[0] - start_a, end[1] - start_b
        if abs(da) <= abs(db):
            corner, (wa, wb) = (end[0], start_b + math.copysign(abs(da), db)), (short_w, long_w)
        else:
            corner, (wa, wb) = (start_a + math.copysign(abs(db), da), end[1]), (long_w, short_w)
        # as the guard's kernel widens them: the corner's rounding slack and 1e-12 rad
        slack = 4.0 * max(abs(corner[0]), abs(corner[1]), 8.0) * 2.0**-52 + 1e-12
        wa, wb = wa + slack, wb + slack
        legs = [[(x + i * wa, y + j * wb) for x, y in seg for i in (-1.0, 1.0) for j in (-1.0, 1.0)]
                for seg in (((start_a, start_b), corner), (corner, end))]
        return cycle, legs
    if transition == "independent":
        lo = (min(start_a, end[0]), min(start_b, end[1]))
        hi = (max(start_a, end[0]), max(start_b, end[1]))
        jump = [lo, (hi[0], lo[1]), hi, (lo[0], hi[1])]
    elif transition == "equal-speed":  # both at one rate until one arrives: the triangle holds the path
        da, db = end[0] - start_a, end[1] - start_b
        m = min(abs(da), abs(db))
        jump = [(start_a, start_b), (start_a + math.copysign(m, da), start_b + math.copysign(m, db)), end]
    else:
        jump = [(start_a, start_b), end]
    return cycle, jump


def decision_evidence(design, pairs, index, released, prev_boundary, *, margin, transition, settled) -> dict:
    """The ``"proof"`` entry of one decision record.

    Parameters
    ----------
    design : TailDesign
    pairs : sequence of (kind, id_a, id_b)
    index : dict
        Boat id -> position in the arrays.
    released : (period_s, phi0 ndarray, amplitude ndarray)
    prev_boundary : ndarray, rad
        Where each boat stood at the end of the previous cycle.
    margin : float, m
    transition : str
    settled : sequence of bool
        Pairs the diagonal disc bound settles (no leaves).
    """
    _, phi0, amp = released
    band = _phase_locked_band(design) if transition == "phase-locked" else None
    out = []
    for p, (kind, a, b) in enumerate(pairs):
        if settled[p]:
            continue
        i, j = index[a], index[b]
        cyc, jump = motion_regions(float(phi0[i]), float(amp[i]), float(phi0[j]), float(amp[j]),
                                   float(prev_boundary[i]), float(prev_boundary[j]), transition, band)
        for motion, regions in (("cycle", [cyc]), ("jump", jump if band is not None else [jump])):
            rows, closed = [], True
            for verts in regions:  # phase-locked jumps: both legs' leaves in one entry
                c = cover_region(design, kind, verts, margin=margin, max_evaluations=200_000)
                rows += np.c_[c.boxes, c.points, c.values].tolist()
                closed = closed and c.closed
            out.append({"pair": p, "motion": motion, "closed": closed, "leaves": rows})
    return {"format": GUARD_PROOF_FORMAT, "pairs": out}


def _phase_locked_band(design) -> tuple[float, float, float]:
    """``(long, short, e)`` of the design's declared phase-locked skews, as the guard proves its commands."""
    from ..kernel.bands import phase_deviation, skew_widths

    long_w, short_w = skew_widths(design, design.start_skew_s, design.clock_offset_s)
    return long_w, short_w, phase_deviation(design, design.clock_offset_s)


def check_proofs_flag(proofs) -> bool:
    """The ``proofs`` argument of :class:`~modboat_verify.runtime.guard.Guard`, checked."""
    if not isinstance(proofs, bool):
        raise TypeError(f"proofs={proofs!r} must be True or False")
    return proofs


def open_evidence(guard) -> dict:
    """What the open record carries for ``audit --check``: the format, the design's sections, the pairs."""
    return {"proofs": {"format": GUARD_PROOF_FORMAT, "design": guard.design.to_sections(),
                       "pairs": [list(p) for p in guard.pairs]}}


def guard_evidence(guard, released) -> dict:
    """The ``"proof"`` entry for a command the guard releases (never raises: an error is recorded instead)."""
    try:
        return decision_evidence(guard.design, guard.pairs, guard._index, released, guard._prev_boundary,
                                 margin=guard.margin, transition=guard.transition, settled=guard._settled)
    except Exception as exc:  # noqa: BLE001 - the evidence is for the audit; the decision stands
        return {"format": GUARD_PROOF_FORMAT, "error": f"{type(exc).__name__}: {exc}"}


_PLAN_EVIDENCE: dict = {}


def plan_evidence(guard, released, plan) -> list:
    """The ``"stop_plan_proof"`` entry: one ``"proof"`` per command of the stop plan from ``released``.

    Command ``j`` is proven from the boundary of command ``j - 1`` (the first
    from ``released``'s boundary), as :mod:`.stop_plan` checks it.  Memoised
    per plan (a controller that repeats its command repeats its plan); never
    raises (an error is recorded instead).
    """
    try:
        key = (id(guard), released[0], released[1].tobytes(), released[2].tobytes(),
               tuple((t[0], t[1].tobytes(), t[2].tobytes()) for t in plan))
        hit = _PLAN_EVIDENCE.get(key)
        if hit is None:
            hit, prev = [], guard._boundary(released[1], released[2])
            for step in plan:
                hit.append(decision_evidence(guard.design, guard.pairs, guard._index, step, prev,
                                             margin=guard.margin, transition=guard.transition,
                                             settled=guard._settled))
                prev = guard._boundary(step[1], step[2])
            if len(_PLAN_EVIDENCE) > 256:
                _PLAN_EVIDENCE.clear()
            _PLAN_EVIDENCE[key] = hit
        return hit
    except Exception as exc:  # noqa: BLE001 - the evidence is for the audit; the decision stands
        return [{"format": GUARD_PROOF_FORMAT, "error": f"{type(exc).__name__}: {exc}"}]
