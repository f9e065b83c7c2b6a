"""``audit --check`` for the guard's general waveforms: every released command re-proven with the checker's own code.

A decision record of a general-waveform guard (``"waveform": "general"``)
carries the released command with each boat's ``phi0``, ``amplitude`` and
``phase``, and with ``proofs=True`` the guard's leaves: per pair, the
``theta = w t`` intervals that its branch and bound closed.  This module
rebuilds each pair's closed curve ``(phi0_a + A_a cos(theta + f_a),
phi0_b + A_b cos(theta + f_b))`` from the logged command itself, and proves
it with its own evaluator (:func:`~.check_outline.polygon_distance` of the
checker's inscribed outline, never the kernels):

- the leaves, sorted, must cover ``[0, 2 pi]`` without a gap (each starts
  where the one before ends, the first at 0, the last at or past ``2 pi``);
- on a leaf of half-width ``h`` about ``theta_m`` each angle stays within
  ``A min(h, |sin(theta_m + f)| h + h^2 / 2)`` of its value at ``theta_m``,
  so the clearance there is at least the checker's distance at
  ``theta_m`` minus its own error bound (``2 e + 1e-12``), minus ``r_max``
  times the two deviations, minus ``r_max (A_a + A_b + 2) 1e-12`` for rounding;
- a leaf that this bound does not close is halved by the checker itself
  (its error bound differs from the kernel's), within a budget; a point
  whose checker distance is at most the margin is a contact.

Without leaves (stops, rejections, stop plans) the checker searches from 32
equal intervals.  Cycle changes (from the previous released command's
boundary ``phi0 + A cos(phase)`` to this one's) are proven by the checker's
own region search (:func:`~.check_search.prove_region`) on the segment,
rectangle or triangle of the motor model, as for the paper's commands.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ProofError
from .check_outline import polygon_distance
from .check_angles import _poly
from .check_search import prove_region

__all__ = ["GENERAL_PROOF_FORMAT", "general_command", "prove_curve", "check_general_decision"]

GENERAL_PROOF_FORMAT = "modboat-verify.general-proof/1"
_TWO_PI = 2.0 * math.pi
_MIN_H = 1e-10
_SEEDS = 32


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


def general_boundary(phi0, amp, phase) -> dict:
    """Each boat's motor angle at the cycle boundary, ``phi0 + A cos(phase)``."""
    return {i: phi0[i] + amp[i] * math.cos(phase[i]) for i in phi0}


def _check_seeds(leaves) -> np.ndarray | None:
    """The leaves as sorted ``(theta0, theta1)`` rows if they cover ``[0, 2 pi]`` without gaps, else None."""
    try:
        rows = np.asarray(leaves, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        return None
    if not len(rows) or not np.all(np.isfinite(rows)) or np.any(rows[:, 1] <= rows[:, 0]):
        return None
    rows = rows[np.argsort(rows[:, 0], kind="stable")]
    if rows[0, 0] > 0.0 or rows[-1, 1] < _TWO_PI or np.any(rows[1:, 0] > rows[:-1, 1]):
        return None
    return rows


def prove_curve(d, outline, kind: str, wa, wb, margin: float, *, leaves=None, budget: int = 50_000) -> tuple[str, dict]:
    """Prove one pair's general cycle safe with the checker's own evaluator.

    Parameters
    ----------
    wa, wb : (float, float, float), rad
        ``(phi0, amplitude, phase)`` of each boat.
    leaves : array-like (k, 2) or None, rad of ``w t``
        Intervals to start from (the guard's leaves); None: 32 equal intervals.

    Returns
    -------
    (status, figures)
        ``proven``, ``contact`` (``figures["witness_theta"]``), ``undecided``
        (budget), or ``bad leaves`` (the logged leaves do not cover the cycle).
    """
    if leaves is not None:
        rows = _check_seeds(leaves)
        if rows is None:
            return "bad leaves", {"evaluations": 0}
    else:
        edges = np.linspace(0.0, _TWO_PI, _SEEDS + 1)
        rows = np.stack([edges[:-1], edges[1:]], axis=1)
        if wa[1] == 0.0 and wb[1] == 0.0:
            rows = rows[:1]
            rows[0, 1] = _TWO_PI
    err = 2.0 * outline.chord_error + 1e-12
    rnd = d.r_max * (wa[1] + wb[1] + 2.0) * 1e-12
    off = d.offset(kind)
    used = 0
    least = math.inf
    while len(rows):
        if used + len(rows) > budget:
            return "undecided", {"evaluations": used}
        tm = 0.5 * (rows[:, 0] + rows[:, 1])
        h = np.maximum(rows[:, 1] - tm, tm - rows[:, 0])
        xa, xb = tm + wa[2], tm + wb[2]
        pa = wa[0] + wa[1] * np.cos(xa)
        pb = wb[0] + wb[1] * np.cos(xb)
        da = wa[1] * np.minimum(h, np.abs(np.sin(xa)) * h + 0.5 * h * h)
        db = wb[1] * np.minimum(h, np.abs(np.sin(xb)) * h + 0.5 * h * h)
        dist = polygon_distance(outline, off, pa, pb)
        used += len(rows)
        hit = np.nonzero(dist <= margin)[0]
        if len(hit):  # the inscribed polygons come this close, so the true outlines do too
            j = int(hit[0])
            return "contact", {"evaluations": used, "witness_theta": float(tm[j]),
                               "witness": (float(pa[j]), float(pb[j])), "clearance_m": float(dist[j])}
        lower = dist - err - d.r_max * (da + db) - rnd
        closed = lower > margin
        if closed.any():
            least = min(least, float(lower[closed].min()))
        open_ = rows[~closed]
        if not len(open_):
            break
        if np.any(open_[:, 1] - open_[:, 0] < 2.0 * _MIN_H) or (wa[1] == 0.0 and wb[1] == 0.0):
            return "undecided", {"evaluations": used}
        mid = 0.5 * (open_[:, 0] + open_[:, 1])
        rows = np.concatenate([np.stack([open_[:, 0], mid], axis=1), np.stack([mid, open_[:, 1]], axis=1)])
    return "proven", {"evaluations": used, "least_bound_m": least}


def _jump(start, end, transition):
    if transition == "independent":
        return [start, (end[0], start[1]), end, (start[0], end[1])]
    if transition == "equal-speed":
        da, db = end[0] - start[0], end[1] - start[1]
        m = min(abs(da), abs(db))
        return [start, (start[0] + math.copysign(m, da), start[1] + math.copysign(m, db)), end]
    return [start, end]


def _prove_command(session, phi0, amp, phase, prev, label, proof_pairs=None) -> list:
    """Problems with the cycle of a general command and its jump from the boundary angles ``prev``."""
    d, outline, pairs, ids, margin, transition, diag_ok = session
    new = general_boundary(phi0, amp, phase)
    for p, (kind, a, b) in enumerate(pairs):
        if kind in diag_ok:
            continue
        leaves = None
        if proof_pairs is not None:
            leaves = proof_pairs.get(p)
            if leaves is None:
                return [f"{label}, {kind} pair ({a}, {b}): no leaves logged"]
        st, fig = prove_curve(d, outline, kind, (phi0[a], amp[a], phase[a]), (phi0[b], amp[b], phase[b]), margin,
                              leaves=leaves)
        if st != "proven":
            more = (f" (checker distance {fig['clearance_m'] * 1e3:.4f} mm at w t = {fig['witness_theta']:.6f} rad)"
                    if st == "contact" else "")
            return [f"{label}, {kind} pair ({a}, {b}), cycle: {st}{more}"]
        start, end = (prev[a], prev[b]), (new[a], new[b])
        st, fig = prove_region(d, outline, kind, _poly(_jump(start, end, transition)), margin)
        if st != "proven":
            return [f"{label}, {kind} pair ({a}, {b}), jump: {st}"]
    return []


def check_general_decision(session, rec: dict, prev: dict) -> tuple[list, dict, int]:
    """Re-prove one general decision record: the released command from ``prev``, then its stop plan.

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
    phi0, amp, phase = general_command(released, ids)
    proof = rec.get("proof")
    proof_pairs, nleaves = None, 0
    if rec.get("verdict") == "pass":
        if not isinstance(proof, dict) or proof.get("format") != GENERAL_PROOF_FORMAT or not isinstance(
                proof.get("pairs"), list):
            return [f"cycle {cyc}: a passed general command without its proof"], general_boundary(phi0, amp, phase), 0
        proof_pairs = {}
        for e in proof["pairs"]:
            if isinstance(e, dict) and isinstance(e.get("pair"), int):
                proof_pairs[e["pair"]] = e.get("leaves")
                nleaves += len(e.get("leaves") or [])
    problems = _prove_command(session, phi0, amp, phase, prev, f"cycle {cyc}", proof_pairs)
    here = general_boundary(phi0, amp, phase)
    plan = rec.get("stop_plan")
    if plan is None and rec.get("verdict") == "pass":
        problems.append(f"cycle {cyc}: a passed general command without a stop plan")
    elif isinstance(plan, list):
        b, a0 = here, None
        for k, step in enumerate(plan):
            try:
                p0, a0, f0 = general_command(step, ids)
            except ProofError as exc:
                problems.append(f"cycle {cyc}, stop plan step {k + 1}: {exc}")
                a0 = None
                break
            problems += _prove_command(session, p0, a0, f0, b, f"cycle {cyc}, stop plan step {k + 1}")
            b = general_boundary(p0, a0, f0)
        if a0 is None or any(v != 0.0 for v in a0.values()):
            problems.append(f"cycle {cyc}: the stop plan does not end at amplitude 0")
    return problems, here, nleaves
