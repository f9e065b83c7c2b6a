"""``audit --check`` for the guard's general waveforms: every released command re-proven with the checker's own code.

A decision record of a general-waveform guard (``"waveform": "general"``)
carries the released command with each boat's ``phi0``, ``amplitude`` and
``phase``, and with ``proofs=True`` the guard's leaves: per pair, boxes of
``(theta, d)`` (``theta = w t``, ``d`` the clock offset of boat b against
boat a, ``|d| <= e = w delta`` under ``phase-locked`` motors, 0 otherwise)
with the kernel's value at each box's centre and its bound
(``"modboat-verify.general-proof/2"``; the first format's ``theta``
intervals are read for ``e = 0``).  This module rebuilds each pair's closed
curve ``(phi0_a + A_a cos(theta + f_a), phi0_b + A_b cos(theta + d + f_b))``
from the logged command and ``e`` from the logged design, and proves it with
its own evaluator (:func:`~.check_outline.polygon_distance` of the checker's
inscribed outline, never the kernels):

- the leaves, grown by 1e-9 rad, must cover ``[0, 2 pi] x [-e, e]``;
- at each box's centre the logged value must agree with the checker's own
  distance within the error bounds, and the logged bound may not exceed what
  that value allows;
- each box closes on the checker's distance less its own error, ``r_max``
  times the two angle deviations and a rounding allowance; a box that does
  not is halved by the checker itself, within a budget; a point whose
  checker distance is at most the margin is a contact.

Without leaves (stops, rejections, the rest of a stop plan) the checker
searches from 32 seeds over every offset.  Cycle changes (from the previous
released command's boundary ``phi0 + A cos(phase)`` to this one's) are
proven by the checker's own region search (:func:`~.check_search.prove_region`)
on the regions of the motor model (:func:`jump_regions`), and the
``"trajectory"`` records of sampled trajectories by
:func:`check_trajectory_record`.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from ..errors import ProofError
from .check_outline import polygon_distance
from .check_angles import _poly
from .check_search import prove_region

__all__ = ["GENERAL_PROOF_FORMAT", "GENERAL_PROOF_FORMATS", "TRAJECTORY_PROOF_FORMAT", "general_command",
           "prove_curve", "jump_regions", "check_general_decision", "check_trajectory_record"]

GENERAL_PROOF_FORMATS = ("modboat-verify.general-proof/1", "modboat-verify.general-proof/2")
GENERAL_PROOF_FORMAT = GENERAL_PROOF_FORMATS[-1]
TRAJECTORY_PROOF_FORMAT = "modboat-verify.trajectory-proof/1"
_TWO_PI = 2.0 * math.pi
_MIN_H = 1e-10
_SEEDS = 32
_PAD = 1e-9  # rad: each leaf box is taken grown by this much on every side (and its bound with it)
_TOL = 1e-9  # m: slack on comparisons of claimed and recomputed values
_KERNEL_ERROR = 1e-6  # m: the most a kernel value may exceed the true clearance (as for the paper's leaves)


def general_command(cmd, ids) -> tuple[dict, dict, dict]:
    """``(phi0, amplitude, phase)`` per boat id of a logged general command (ProofError if malformed)."""
    if not isinstance(cmd, dict) or not isinstance(cmd.get("boats"), list):
        raise ProofError(f"logged command {cmd!r} is not a command")
    phi0, amp, phase = {}, {}, {}
    try:
        for b in cmd["boats"]:
            i = b["id"]
            phi0[i], amp[i], phase[i] = float(b["phi0"]), float(b["amplitude"]), float(b["phase"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ProofError(f"logged general command {str(cmd)[:200]} is malformed ({exc!r})") from None
    vals = list(phi0.values()) + list(amp.values()) + list(phase.values())
    if not all(math.isfinite(v) for v in vals) or any(a < 0 for a in amp.values()):
        raise ProofError(f"logged general command {str(cmd)[:200]} has non-finite or negative values")
    if set(phi0) != set(ids):
        raise ProofError(f"logged command names boats {sorted(phi0)}, the configuration {sorted(ids)}")
    return phi0, amp, phase


def command_period(cmd) -> float:
    """The logged command's period (s), positive and finite (ProofError otherwise)."""
    try:
        t = float(cmd["period_s"])
    except (KeyError, TypeError, ValueError):
        raise ProofError(f"logged general command {str(cmd)[:200]} has no period_s") from None
    if not (math.isfinite(t) and t > 0):
        raise ProofError(f"logged general command's period_s={t!r} is not a positive time")
    return t


def general_boundary(phi0, amp, phase) -> dict:
    """Each boat's motor angle at the cycle boundary, ``phi0 + A cos(phase)``."""
    return {i: phi0[i] + amp[i] * math.cos(phase[i]) for i in phi0}


def clock_offset_s(d, transition: str) -> float:
    """s: the clock offset between two boats' waveforms the model allows (the design's, phase-locked only)."""
    return float(d.skews[2]) if transition == "phase-locked" else 0.0


def offset_rad(delta_s: float, period_s: float) -> float:
    """``e = w delta`` (rad of ``w t``, at most ``2 pi``): the offset dimension of a cycle's search."""
    return min(_TWO_PI / period_s * delta_s, _TWO_PI)


def general_band(d) -> tuple[float, float]:
    """``(long, short)`` half-widths (rad) of the phase-locked band about a general cycle change.

    A general waveform is not at a turning point at its cycle boundary, so a
    boat whose clock runs ``delta`` off stands up to ``A_max min(2, w_max
    delta)`` from its boundary angle (first order) while the others move;
    the motor that starts up to ``sigma`` late has moved ``s sigma`` less.
    """
    rate, sigma, delta, t_min = d.skews
    dd = d.a_max * min(2.0, _TWO_PI / t_min * delta)
    return rate * sigma + dd, dd


def _seeds(e: float, still: bool) -> np.ndarray:
    if still and e == 0.0:
        return np.array([[0.0, _TWO_PI, 0.0, 0.0]])
    edges = np.linspace(0.0, _TWO_PI, _SEEDS + 1)
    return np.c_[edges[:-1], edges[1:], np.full(_SEEDS, -e), np.full(_SEEDS, e)]


def _covers(rows: np.ndarray, e: float) -> tuple | None:
    """None if the boxes (grown by ``_PAD``) cover ``[0, 2 pi] x [-e, e]``; else a point of the gap."""
    grown = shapely.box(rows[:, 0] - _PAD, rows[:, 2] - _PAD, rows[:, 1] + _PAD, rows[:, 3] + _PAD)
    union = shapely.union_all(grown)
    target = (shapely.LineString([(0.0, 0.0), (_TWO_PI, 0.0)]) if e == 0.0
              else shapely.box(0.0, -e, _TWO_PI, e))
    if union.covers(target):
        return None
    gap = target.difference(union)
    p = gap.representative_point() if not gap.is_empty else shapely.Point(0.0, 0.0)
    return float(p.x), float(p.y)


def _read_leaves(leaves, e: float) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """Logged leaves as ``(boxes (k, 4), claims (k, 2) or None, problem)``; boxes None when malformed."""
    try:
        rows = np.asarray(leaves, dtype=float)
    except (TypeError, ValueError):
        return None, None, "leaves that are not rows of numbers"
    if rows.ndim != 2 or rows.shape[1] not in (2, 6) or not len(rows):
        return None, None, f"leaves of shape {rows.shape} (rows of 6: theta_0, theta_1, d_0, d_1, value, bound)"
    if not np.all(np.isfinite(rows)):
        return None, None, "leaves with values that are not finite"
    if rows.shape[1] == 2:  # format 1: theta intervals, no clock offset, no values
        if e != 0.0:
            return None, None, (f"leaves without the offset dimension, but the motor model allows a clock "
                                f"offset of {e:.6g} rad of w t")
        return np.c_[rows, np.zeros((len(rows), 2))], None, ""
    box, claims = rows[:, :4], rows[:, 4:]
    if np.any(box[:, 1] <= box[:, 0]) or np.any(box[:, 3] < box[:, 2]):
        return None, None, "leaves with an empty box"
    if np.any(box[:, 2] < -e - _PAD) or np.any(box[:, 3] > e + _PAD):
        j = int(np.nonzero((box[:, 2] < -e - _PAD) | (box[:, 3] > e + _PAD))[0][0])
        return None, None, (f"leaf {j} reaches a clock offset {box[j, 2:].tolist()} rad outside the model's "
                            f"+-{e:.6g} rad")
    return box, claims, ""


def prove_curve(d, outline, kind: str, wa, wb, margin: float, *, e: float = 0.0, leaves=None,
                budget: int = 50_000) -> tuple[str, dict]:
    """Prove one pair's general cycle safe with the checker's own evaluator, clock offsets ``|d| <= e`` included.

    The pair visits ``(phi_a(theta), phi_b(theta + d))``, ``theta in [0, 2 pi]``,
    ``|d| <= e``.  On a box of half-widths ``(h, h_d)`` about ``(theta_m, d_m)``
    boat ``a``'s argument ``theta + f_a`` moves at most ``h`` and boat ``b``'s
    ``theta + d + f_b`` at most ``h + h_d``; each angle then stays within
    ``A min(s, |sin x_m| s + s^2 / 2)`` of its value at the centre (``s`` the
    argument's half-width), so the clearance over the box is at least the
    checker's distance at the centre minus its error, ``r_max`` times the two
    deviations and ``r_max (A_a + A_b + 2) 1e-12`` for rounding.

    Parameters
    ----------
    wa, wb : (float, float, float), rad
        ``(phi0, amplitude, phase)`` of each boat.
    e : float, rad of ``w t``
        Largest clock offset of boat b against boat a (``w delta``).
    leaves : array-like or None
        The guard's leaves: rows ``[theta_0, theta_1, d_0, d_1, value_m,
        bound_m]`` (or ``[theta_0, theta_1]`` of the first format, ``e = 0``
        only); None: 32 equal intervals of ``theta``, each over every offset.

    Returns
    -------
    (status, figures)
        ``proven``, ``contact`` (``figures["witness_theta"]``, ``["witness_offset"]``), ``undecided``
        (budget), or ``bad leaves`` (``figures["problem"]``: malformed, a
        gap in the cover, or a value or bound the checker's own evaluator
        refutes).
    """
    still = wa[1] == 0.0 and wb[1] == 0.0
    pad = 0.0
    if leaves is not None:
        rows, claims, why = _read_leaves(leaves, e)
        if rows is None:
            return "bad leaves", {"evaluations": 0, "problem": why}
        gap = _covers(rows, e)
        if gap is not None:
            return "bad leaves", {"evaluations": 0,
                                  "problem": f"the leaves leave (w t, d) = ({gap[0]:.6f}, {gap[1]:.6f}) rad uncovered"}
        pad = _PAD
    else:
        rows, claims = _seeds(e, still), None
    err = 2.0 * outline.chord_error + 1e-12
    rnd = d.r_max * (wa[1] + wb[1] + 2.0) * 1e-12
    off = d.offset(kind)
    used = 0
    least = math.inf
    while len(rows):
        if used + len(rows) > budget:
            return "undecided", {"evaluations": used}
        tm = 0.5 * (rows[:, 0] + rows[:, 1])
        sm = 0.5 * (rows[:, 2] + rows[:, 3])
        h = np.maximum(rows[:, 1] - tm, tm - rows[:, 0]) + pad
        hd = np.maximum(rows[:, 3] - sm, sm - rows[:, 2]) + pad
        xa, xb = tm + wa[2], tm + sm + wb[2]
        pa = wa[0] + wa[1] * np.cos(xa)
        pb = wb[0] + wb[1] * np.cos(xb)
        hb = h + hd
        da = wa[1] * np.minimum(h, np.abs(np.sin(xa)) * h + 0.5 * h * h)
        db = wb[1] * np.minimum(hb, np.abs(np.sin(xb)) * hb + 0.5 * hb * hb)
        dist = polygon_distance(outline, off, pa, pb)
        used += len(rows)
        hit = np.nonzero(dist <= margin)[0]
        if len(hit):  # the inscribed polygons come this close, so the true outlines do too
            j = int(hit[0])
            return "contact", {"evaluations": used, "witness_theta": float(tm[j]), "witness_offset": float(sm[j]),
                               "witness": (float(pa[j]), float(pb[j])), "clearance_m": float(dist[j])}
        if claims is not None:
            # the guard's value at each leaf's point lies within the error bounds of the checker's own, and its
            # bound follows from that value by the deviations above (a raised value or bound is refuted here)
            value, bound = claims[:, 0], claims[:, 1]
            gap = value - dist
            bad = np.nonzero((gap < -err - _TOL) | (gap > _KERNEL_ERROR + _TOL))[0]
            if len(bad):
                j = int(bad[0])
                return "bad leaves", {"evaluations": used, "problem": (
                    f"leaf {j} claims clearance {value[j] * 1e3:.6f} mm at (w t, d) = ({tm[j]:.6f}, {sm[j]:.6f}) "
                    f"rad, the checker finds {dist[j] * 1e3:.6f} mm")}
            bad = np.nonzero(bound > value - d.r_max * (da + db) + _TOL)[0]
            if len(bad):
                j = int(bad[0])
                return "bad leaves", {"evaluations": used, "problem": (
                    f"leaf {j} claims the bound {bound[j] * 1e3:.6f} mm, more than its value "
                    f"{value[j] * 1e3:.6f} mm less r_max times its deviations allows")}
            claims = None
        lower = dist - err - d.r_max * (da + db) - rnd
        closed = lower > margin
        if closed.any():
            least = min(least, float(lower[closed].min()))
        open_ = rows[~closed]
        if not len(open_):
            break
        h_o, hd_o = h[~closed] - pad, hd[~closed] - pad
        if np.any(np.maximum(h_o, hd_o) < _MIN_H) or (still and e == 0.0):
            return "undecided", {"evaluations": used}
        by_d = hd_o > h_o  # split the clock offset when it is the wider side
        t0, t1, d0, d1 = open_.T
        tmid, dmid = 0.5 * (t0 + t1), 0.5 * (d0 + d1)
        rows = np.vstack([np.c_[t0, tmid, d0, d1][~by_d], np.c_[tmid, t1, d0, d1][~by_d],
                          np.c_[t0, t1, d0, dmid][by_d], np.c_[t0, t1, dmid, d1][by_d]])
    return "proven", {"evaluations": used, "least_bound_m": least}


def jump_regions(d, start, end, transition: str) -> list:
    """The regions (shapely) that hold a pair's general cycle change from ``start`` to ``end`` under the model.

    ``synchronized``: the segment; ``independent``: the rectangle the two
    ends span; ``equal-speed``: the triangle of the start, the point where
    the motor with the shorter move arrives, and the end; ``phase-locked``:
    each leg of that path (start to corner, corner to end) swept by the box
    of :func:`general_band`'s half-widths (long along the longer move), not
    cut (a boat still on its old cycle may stand outside the jump's box).
    """
    (a0, b0), (a1, b1) = start, end
    if transition == "independent":
        return [_poly([start, (a1, b0), end, (a0, b1)])]
    da, db = a1 - a0, b1 - b0
    m = min(abs(da), abs(db))
    corner = (a0 + math.copysign(m, da), b0 + math.copysign(m, db))
    if transition == "equal-speed":
        return [_poly([start, corner, end])]
    if transition == "phase-locked":
        long_w, short_w = general_band(d)
        wa, wb = (short_w, long_w) if abs(da) <= abs(db) else (long_w, short_w)
        wa, wb = wa + 1e-12, wb + 1e-12
        return [_poly([(x + i * wa, y + j * wb) for x, y in seg for i in (-1.0, 1.0) for j in (-1.0, 1.0)])
                for seg in ((start, corner), (corner, end))]
    return [_poly([start, end])]


def _prove_jumps(session, prev, new, label) -> list:
    """Problems with every pair's cycle change from boundary angles ``prev`` to ``new`` (the checker's own search)."""
    d, outline, pairs, ids, margin, transition, diag_ok = session
    for kind, a, b in pairs:
        if kind in diag_ok:
            continue
        for k, geom in enumerate(jump_regions(d, (prev[a], prev[b]), (new[a], new[b]), transition)):
            st, fig = prove_region(d, outline, kind, geom, margin)
            if st != "proven":
                more = (f" (checker distance {fig['clearance_m'] * 1e3:.4f} mm at ({fig['witness'][0]:.6f}, "
                        f"{fig['witness'][1]:.6f}) rad)" if st == "contact" else "")
                leg = f" leg {k + 1}" if k or transition == "phase-locked" else ""
                return [f"{label}, {kind} pair ({a}, {b}), jump{leg} under {transition} motors: {st}{more}"]
    return []


def _proof_pairs(proof, e: float, label: str) -> tuple[dict | None, list]:
    """The leaves per pair index of a logged ``"proof"`` entry, or None and the problem."""
    if not isinstance(proof, dict) or proof.get("format") not in GENERAL_PROOF_FORMATS or not isinstance(
            proof.get("pairs"), list):
        return None, [f"{label}: no general proof logged (format {GENERAL_PROOF_FORMATS[-1]!r})"]
    if proof["format"] != GENERAL_PROOF_FORMATS[0]:
        logged = proof.get("offset_rad")
        if not isinstance(logged, (int, float)) or abs(float(logged) - e) > 1e-12 * max(1.0, e):
            return None, [f"{label}: the proof is for a clock offset of {logged!r} rad of w t, the model's is "
                          f"{e!r} rad (the design's clock_offset_s at the command's period)"]
    out = {}
    for entry in proof["pairs"]:
        if isinstance(entry, dict) and isinstance(entry.get("pair"), int) and not isinstance(entry["pair"], bool):
            if entry["pair"] in out:
                return None, [f"{label}: pair {entry['pair']} has two entries of leaves"]
            out[entry["pair"]] = entry.get("leaves")
    return out, []


def _prove_command(session, cmd, prev, label, proof=None, *, need_leaves=False) -> tuple[list, dict, int]:
    """Problems with a general command's cycle and its jump from boundary angles ``prev``.

    Returns the problems, the command's boundary angles and the leaves used.
    ``proof``: the logged entry whose leaves each pair's cycle must be proven
    by (None: the checker's own search, unless ``need_leaves``).
    """
    d, outline, pairs, ids, margin, transition, diag_ok = session
    phi0, amp, phase = general_command(cmd, ids)
    e = offset_rad(clock_offset_s(d, transition), command_period(cmd))
    new = general_boundary(phi0, amp, phase)
    proof_pairs, used = None, 0
    if proof is not None or need_leaves:
        proof_pairs, why = _proof_pairs(proof, e, label)
        if proof_pairs is None:
            return why, new, 0
    for p, (kind, a, b) in enumerate(pairs):
        if kind in diag_ok:
            continue
        leaves = None
        if proof_pairs is not None:
            leaves = proof_pairs.get(p)
            if leaves is None:
                return [f"{label}, {kind} pair ({a}, {b}): no leaves logged"], new, used
            used += len(leaves) if isinstance(leaves, list) else 0
        st, fig = prove_curve(d, outline, kind, (phi0[a], amp[a], phase[a]), (phi0[b], amp[b], phase[b]), margin,
                              e=e, leaves=leaves)
        if st != "proven":
            if st == "contact":
                more = (f" (checker distance {fig['clearance_m'] * 1e3:.4f} mm at w t = {fig['witness_theta']:.6f} "
                        f"rad, clock offset {fig['witness_offset']:.6f} rad)")
            else:
                more = f" ({fig['problem']})" if st == "bad leaves" else ""
            return [f"{label}, {kind} pair ({a}, {b}), cycle: {st}{more}"], new, used
    return _prove_jumps(session, prev, new, label), new, used


def check_general_decision(session, rec: dict, prev: dict) -> tuple[list, dict, int]:
    """Re-prove one general decision record: the released command from ``prev``, then its stop plan.

    A ``pass`` must carry its proof (and, in the second format, one proof per
    command of its stop plan, ``stop_plan_proof``); every other released
    command, and a stop plan without proofs, is proven by the checker's own
    search.

    Returns
    -------
    (problems, boundary, leaves)
        What failed, the released command's boundary angles (the next
        decision's ``prev``), and how many logged leaves were used.
    """
    ids = session[3]
    cyc = rec.get("cycle")
    released = rec.get("output") if rec.get("released") == "output" else rec.get("released")
    if released is None:  # observe mode released nothing of its own; the state does not change
        return [], prev, 0
    passed = rec.get("verdict") in ("pass", "repaired")  # both must carry their own leaves
    proof = rec.get("proof")
    if passed and not isinstance(proof, dict):
        here = general_boundary(*general_command(released, ids))
        return [f"cycle {cyc}: a passed general command without its proof"], here, 0
    try:
        problems, here, nleaves = _prove_command(session, released, prev, f"cycle {cyc}", proof if passed else None,
                                                 need_leaves=passed)
    except ProofError as exc:
        return [f"cycle {cyc}: {exc}"], prev, 0
    plan = rec.get("stop_plan")
    plan_proofs = rec.get("stop_plan_proof")
    second = passed and isinstance(proof, dict) and proof.get("format") != GENERAL_PROOF_FORMATS[0]
    if plan is None and passed:
        problems.append(f"cycle {cyc}: a passed general command without a stop plan")
    elif isinstance(plan, list):
        if second and (not isinstance(plan_proofs, list) or len(plan_proofs) != len(plan)):
            problems.append(f"cycle {cyc}: a passed general command without one proof per stop plan command")
            plan_proofs = None
        b, a0 = here, None
        for k, step in enumerate(plan):
            label = f"cycle {cyc}, stop plan step {k + 1}"
            pf = plan_proofs[k] if second and plan_proofs is not None else None
            try:
                found, b, n = _prove_command(session, step, b, label, pf, need_leaves=pf is not None)
                a0 = general_command(step, ids)[1]
            except ProofError as exc:
                problems.append(f"{label}: {exc}")
                a0 = None
                break
            problems += found
            nleaves += n
        if a0 is None or any(v != 0.0 for v in a0.values()):
            problems.append(f"cycle {cyc}: the stop plan does not end at amplitude 0")
    return problems, here, nleaves


# ---------------------------------------------------------------------- sampled trajectories
def _trajectory_box(pa0, pa1, pb0, pb1, rate, dt, s0, s1, widen):
    """The box ``(lo_a, lo_b, hi_a, hi_b)`` a pair stays in over ``[s0, s1]`` of a sample interval (rad).

    A motor through ``p0`` at 0 and ``p1`` at ``dt`` that never turns faster
    than ``rate`` is at ``s`` within ``[max(p0 - rate s, p1 - rate (dt - s)),
    min(p0 + rate s, p1 + rate (dt - s))]``; boat b's clock may run up to
    ``delta`` off boat a's, so its range is widened by ``widen = rate delta``.
    """
    out = []
    for p0, p1, w in ((pa0, pa1, 0.0), (pb0, pb1, widen)):
        lo = max(p0 - rate * s1, p1 - rate * (dt - s0))
        hi = min(p0 + rate * s1, p1 + rate * (dt - s0))
        pad = 1e-12 * (1.0 + abs(p0) + abs(p1)) + 1e-12
        out.append((lo - pad - w, hi + pad + w))
    return out[0][0], out[1][0], out[0][1], out[1][1]


def check_trajectory_record(session, rec: dict, prev: dict) -> tuple[list, int, bool]:
    """Re-prove a ``"trajectory"`` record the guard passed (``status`` safe); others claim nothing.

    The checker reads the samples and the rate bound from the record, checks
    that the motors can follow them, rebuilds every pair's box of every
    logged time piece itself (the clock offset of phase-locked motors from
    the design), checks that the pieces cover every sample interval without
    a gap, that each piece's claimed bound is not above the checker's own
    clearance at its box's centre, and proves each box, every sample point
    and the jump from the previous released command's boundary ``prev``
    under the motor model with its own search.

    Returns
    -------
    (problems, leaves, checked)
    """
    d, outline, pairs, ids, margin, transition, diag_ok = session
    if rec.get("status") != "safe":
        return [], 0, False
    label = f"trajectory after cycle {rec.get('after_cycle')}"
    proof = rec.get("proof")
    if not isinstance(proof, dict) or proof.get("format") != TRAJECTORY_PROOF_FORMAT or not isinstance(
            proof.get("pairs"), list):
        return [f"{label}: a safe trajectory without its proof"], 0, True
    try:
        t = np.asarray(rec.get("times"), dtype=float)
        phi = np.asarray(rec.get("angles"), dtype=float)
        rate = float(rec.get("rate_bound_rad_per_s"))
    except (TypeError, ValueError):
        return [f"{label}: its samples or rate bound are not numbers"], 0, True
    if t.ndim != 1 or not t.size or phi.shape != (t.size, len(ids)) or not (
            np.all(np.isfinite(t)) and np.all(np.isfinite(phi)) and math.isfinite(rate) and rate > 0):
        return [f"{label}: samples of shape {t.shape}, {phi.shape} for {len(ids)} boats, rate {rate!r}"], 0, True
    dt = np.diff(t)
    if np.any(dt <= 0):
        return [f"{label}: sample times do not increase"], 0, True
    if np.any(np.abs(np.diff(phi, axis=0)) > rate * dt[:, None] * (1.0 + 1e-12)):
        return [f"{label}: a motor moves faster between samples than the rate bound allows"], 0, True
    if rec.get("transition") not in (None, transition):
        return [f"{label}: checked under {rec.get('transition')!r} motors, the session's are {transition!r}"], 0, True
    widen = rate * clock_offset_s(d, transition)
    col = {b: i for i, b in enumerate(ids)}
    entries = {}
    for entry in proof["pairs"]:
        if isinstance(entry, dict) and isinstance(entry.get("pair"), int) and not isinstance(entry["pair"], bool):
            entries[entry["pair"]] = entry.get("leaves")
    first = {b: float(phi[0, col[b]]) for b in ids}
    problems = _prove_jumps(session, prev, first, f"{label}, the jump to the first sample")
    if problems:
        return problems, 0, True
    used = 0
    for p, (kind, a, b) in enumerate(pairs):
        if kind in diag_ok:
            continue
        ia, ib = col[a], col[b]
        name = f"{label}, {kind} pair ({a}, {b})"
        for s in range(t.size):  # the samples themselves
            st, fig = prove_region(d, outline, kind, shapely.Point(phi[s, ia], phi[s, ib]), margin)
            if st != "proven":
                return [f"{name}, sample {s}: {st}"], used, True
        if t.size == 1:
            continue
        try:
            rows = np.asarray(entries.get(p), dtype=float).reshape(-1, 4)
        except (TypeError, ValueError):
            return [f"{name}: its leaves are not rows [k, s0, s1, bound_m]"], used, True
        if not len(rows) or not np.all(np.isfinite(rows)):
            return [f"{name}: no leaves logged"], used, True
        used += len(rows)
        k = rows[:, 0]
        if np.any(k != np.floor(k)) or np.any(k < 0) or np.any(k >= dt.size) or np.any(rows[:, 2] <= rows[:, 1]):
            return [f"{name}: a leaf names no sample interval or has an empty time piece"], used, True
        for kk in range(dt.size):  # the pieces of each interval, sorted, must run from 0 to dt without a gap
            r = rows[k == kk]
            r = r[np.argsort(r[:, 1], kind="stable")]
            reach = 0.0
            for s0, s1 in r[:, 1:3]:
                if s0 > reach:
                    break
                reach = max(reach, s1)
            if not len(r) or reach < dt[kk]:
                return [f"{name}: the leaves of samples {kk} to {kk + 1} leave t = {float(t[kk] + reach)!r} s "
                        f"uncovered"], used, True
        for kk, s0, s1, bound in rows:
            kk = int(kk)
            box = _trajectory_box(phi[kk, ia], phi[kk + 1, ia], phi[kk, ib], phi[kk + 1, ib], rate, float(dt[kk]),
                                  s0, s1, widen)
            if box[0] > box[2] or box[1] > box[3]:
                return [f"{name}: samples {kk} to {kk + 1} leave no angle the motors can hold at the rate bound"], \
                    used, True
            cx, cy = 0.5 * (box[0] + box[2]), 0.5 * (box[1] + box[3])
            centre = float(polygon_distance(outline, d.offset(kind), np.array([cx]), np.array([cy]))[0])
            if bound > centre + _TOL:
                return [f"{name}, samples {kk} to {kk + 1}, t in [{s0!r}, {s1!r}] s: the claimed bound "
                        f"{bound * 1e3:.6f} mm exceeds the checker's clearance {centre * 1e3:.6f} mm inside "
                        "its box"], used, True
            st, fig = prove_region(d, outline, kind, shapely.box(*box), margin)
            if st != "proven":
                more = (f" (checker distance {fig['clearance_m'] * 1e3:.4f} mm at ({fig['witness'][0]:.6f}, "
                        f"{fig['witness'][1]:.6f}) rad)" if st == "contact" else "")
                return [f"{name}, samples {kk} to {kk + 1}, t in [{s0!r}, {s1!r}] s: {st}{more}"], used, True
    return [], used, True
