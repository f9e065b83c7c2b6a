"""``audit --check``: re-verify a guard session offline from its audit log, with the independent checker.

A guard run with ``proofs=True`` writes, per decision, the leaves that prove
the released command's motions safe.  :func:`check_audit` reads the log with
its own reader, rebuilds every pair's regions from the logged commands
themselves (the cycle segment ``phi0 + cos(phi0) A c``, ``c in [-1, 1]``, and the
jump from the previous released command's boundary ``phi0 + A cos(phi0)``:
a segment for ``synchronized`` motors, the spanned rectangle for
``independent``, and for ``equal-speed`` the triangle of the start, the point
where the nearer motor arrives, and the end), and checks cover and leaves exactly as ``check-proof``
does (:mod:`.check_proof`, :mod:`.check_outline`; nothing of the kernels,
the region code or the guard).  The pairs are rebuilt from the
logged picture of the configuration (ids row-major from the front-left, as a
configuration assigns them), every pair within reach of the tails included,
and compared with the pairs the guard logged.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import shapely

from ..errors import ProofError
from .check_outline import own_outline
from .check_proof import CHECKER_N, check_cover, check_leaves
from .check_angles import _band_widths, _poly, kind_cells, phase_deviation, read_design
from .check_general import check_general_decision, check_trajectory_record
from .check_search import prove_region

__all__ = ["AuditCheck", "check_audit", "pairs_from_ascii", "check_stop_plan"]

GUARD_PROOF_FORMATS = ("modboat-verify.guard-proof/1",)


@dataclasses.dataclass
class AuditCheck:
    """The answer of :func:`check_audit`: ``verified``, the problems, and counts per verdict."""

    verified: bool
    problems: list
    decisions: int
    proven: int
    unproven_stops: int
    leaves: int
    seconds: float
    #: commands released without a valid proof that the checker proved safe with its own search
    proven_by_checker: int = 0
    #: sampled trajectories the guard passed (``"trajectory"`` records) re-proven by the checker
    trajectories: int = 0

    def summary(self) -> str:
        head = "VERIFIED" if self.verified else "FAILED"
        lines = [f"audit --check: {head}: {self.proven + self.proven_by_checker} of {self.decisions} released "
                 f"commands re-proven ({self.proven} by their logged leaves, {self.leaves} leaves; "
                 f"{self.proven_by_checker} by the checker's own search; {self.seconds:.1f} s)"]
        if self.trajectories:
            lines.append(f"  {self.trajectories} sampled trajectories passed by the guard re-proven")
        if self.unproven_stops:
            lines.append(f"  {self.unproven_stops} command(s) released without a valid proof (stops, rejections); "
                         f"the checker proved {self.proven_by_checker} of them safe itself")
        lines += [f"  problem: {p}" for p in self.problems[:20]]
        if len(self.problems) > 20:
            lines.append(f"  ... and {len(self.problems) - 20} more")
        return "\n".join(lines)


def pairs_from_ascii(ascii_art: str, design=None, margin: float = 0.0, ids=None) -> set:
    """Neighbour pairs ``(kind, id_a, id_b)`` of a picture, boats numbered row-major from the front-left.

    ``ids``: the boats' ids in that order (default 1, 2, ...), as a configuration assigns them.

    With ``design`` (a :class:`~.check_proof.DesignReading`), also every farther pair whose centres are
    not farther than ``2 r_max + margin`` (widened by 1e-9 as the guard's reach is): the pairs the guard checks.
    """
    rows = [r for r in ascii_art.splitlines() if r.strip()]
    names = None if ids is None else list(ids)
    ids, k = {}, 0
    for y, row in enumerate(rows):
        for x, ch in enumerate(row):
            if ch == "#":
                k += 1
                ids[(x, y)] = k if names is None else (names[k - 1] if k <= len(names) else None)
    out = set()
    for (x, y), i in ids.items():  # y grows rearward in the picture
        for kind, (dx, dy) in (("vertical", (0, 1)), ("horizontal", (1, 0)), ("diagonal-right", (1, 1)),
                               ("diagonal-left", (-1, 1))):
            j = ids.get((x + dx, y + dy))
            if j is not None:
                out.add((kind, i, j))
    if design is not None:
        reach = (2.0 * design.r_max + margin) * (1.0 + 1e-9) / design.pitch
        m = int(math.floor(reach))
        for dr in range(0, -m - 1, -1):
            for dc in range(-m, m + 1):
                if not (dr < 0 or (dr == 0 and dc > 0)) or abs(dc) + abs(dr) <= 1 or (abs(dc), dr) == (1, -1):
                    continue
                if not math.hypot(dc, dr) < reach:
                    continue
                for (x, y), i in ids.items():  # the picture's y grows rearward: a cell offset dr is -dr rows
                    j = ids.get((x + dc, y - dr))
                    if j is not None:
                        out.add((f"offset({dc:+d},{dr:+d})", i, j))
    return out


def _settled(d, kind: str, margin: float) -> bool:
    """Whether a pair kind's disc bound (centre distance less 2 r_max) exceeds the margin (no leaves needed)."""
    if kind in ("diagonal-right", "diagonal-left"):
        return 2.0 * math.sqrt(2.0) * d.r_t - 2.0 * d.r_max > margin
    kind_cells(kind)  # a kind unknown to the checker is an input error
    return kind.startswith("offset(") and math.hypot(*d.offset(kind)) - 2.0 * d.r_max > margin


def _read_lines(path: Path) -> list:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ProofError(f"audit log {str(path)!r} cannot be read: {exc}") from None
    out = []
    for raw in data.split(b"\n"):
        try:
            rec = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            continue  # a torn or corrupt line: not a record
        if isinstance(rec, dict):
            out.append(rec)
    return out


def _command(cmd, ids):
    if not isinstance(cmd, dict) or not isinstance(cmd.get("boats"), list):
        raise ProofError(f"logged command {cmd!r} is not a command")
    phi0, amp = {}, {}
    for b in cmd["boats"]:
        phi0[b["id"]] = float(b["phi0"])
        amp[b["id"]] = float(b["amplitude"])
    if set(phi0) != set(ids):
        raise ProofError(f"logged command names boats {sorted(phi0)}, the configuration {sorted(ids)}")
    return phi0, amp


def _boundary(phi0, amp):
    return {i: phi0[i] + amp[i] * math.cos(phi0[i]) for i in phi0}


def check_audit(path, *, n: int = CHECKER_N) -> AuditCheck:
    """Re-verify every released command of a guard audit log written with ``proofs=True``.

    Raises
    ------
    ProofError
        The log cannot be read, or holds no open record with proofs.
    """
    t0 = time.perf_counter()
    recs = _read_lines(Path(path))
    opens = [r for r in recs if r.get("type") == "open" and isinstance(r.get("proofs"), dict)]
    if not opens:
        raise ProofError(f"audit log {str(path)!r} has no session written with proofs=True")
    problems: list[str] = []
    decisions = proven = stops = leaves = by_checker = trajectories = 0
    session = None
    prev = None
    for rec in recs:
        if rec.get("type") == "open":
            if not isinstance(rec.get("proofs"), dict):
                session = None
                continue
            pr = rec["proofs"]
            if pr.get("format") not in GUARD_PROOF_FORMATS:
                raise ProofError(f"audit log proofs format {pr.get('format')!r}; this checker reads "
                                 f"{list(GUARD_PROOF_FORMATS)}")
            d = read_design(pr.get("design"))
            if d.sha256 != rec.get("design_hash"):
                problems.append(f"the logged design sections hash to {d.sha256[:12]}, the session states "
                                f"{str(rec.get('design_hash'))[:12]}")
            pairs = [tuple(p) for p in pr.get("pairs", [])]
            ids = list(rec.get("ids", []))
            # the pairs are rebuilt from the picture (ids are given row-major from the front-left), never taken
            # from the guard's list: a guard that left a pair out would have nothing to prove for it
            if isinstance(rec.get("ascii"), str) and rec["ascii"].count("#") == len(ids):
                own = pairs_from_ascii(rec["ascii"], d, float(rec.get("margin_m", 0.0)), ids=ids)
                if own != set(pairs):
                    problems.append(f"the guard's pairs differ from the configuration's picture: "
                                    f"{sorted(own ^ set(pairs))[:4]}")
            else:
                problems.append(f"the session's picture {rec.get('ascii')!r} does not show its {len(ids)} boats: "
                                "its pairs cannot be rebuilt")
            margin = float(rec.get("margin_m", 0.0))
            transition = rec.get("transition")
            if transition not in ("synchronized", "independent", "equal-speed", "phase-locked"):
                raise ProofError(f"transition={transition!r}: the checker knows 'synchronized', 'independent', "
                                 "'equal-speed' and 'phase-locked'")
            if transition == "phase-locked" and d.skews is None:
                raise ProofError("transition='phase-locked', but the logged design declares no phase-locked "
                                 "[motors] (slew rate, start skew, clock offset)")
            # kinds the disc bound settles carry no leaves; every other kind of pair the guard logged must
            diag_ok = {k for k in {p[0] for p in pairs} if _settled(d, k, margin)}
            session = (d, own_outline(d.knots, n=n), pairs, ids, margin, transition, diag_ok)
            init = rec.get("initial")
            prev = {i: 0.0 for i in ids} if init == "rest" else _boundary(*_command(init, ids))
            plans = _PlanTrack(rec)
            continue
        if rec.get("type") == "trajectory" and session is not None:  # a sampled trajectory the guard passed
            found, nl, claimed = check_trajectory_record(session, rec, prev)
            problems += found
            leaves += nl
            trajectories += claimed and not found
            continue
        if rec.get("type") != "decision" or session is None:
            continue
        d, outline, pairs, ids, margin, transition, diag_ok = session
        decisions += 1
        cyc = rec.get("cycle")
        if rec.get("waveform") == "general":  # general waveforms: re-proven by the checker's own curve search
            found, prev, nl = check_general_decision(session, rec, prev)
            problems += found
            leaves += nl
            proven += not found
            continue
        released = rec.get("output") if rec.get("released") == "output" else rec.get("released")
        phi0, amp = _command(released, ids)
        proof = rec.get("proof")
        wanted = rec.get("verdict") in ("pass", "repaired")
        found = _check_decision(d, outline, pairs, margin, transition, diag_ok, phi0, amp, prev, proof, cyc)
        leaves += sum(len(e.get("leaves", [])) for e in (proof or {}).get("pairs", []) if isinstance(e, dict))
        if not found:
            proven += 1
        elif wanted:
            problems += found
        else:
            # released without a (valid) proof: a safe stop, a rejection, or a record edited after the fact.
            # Nobody's word is taken for it: the checker proves the released command safe from the previous
            # released state with its own search, or the log fails.
            stops += 1
            own = _prove_decision(d, outline, pairs, margin, transition, diag_ok, phi0, amp, prev, cyc)
            if own:
                problems += [f"cycle {cyc}: the {rec.get('verdict')!r} command was released without a proof "
                             f"({found[0]}), and the checker cannot prove it safe: {own[0]}"] + own[1:]
            else:
                by_checker += 1
        problems += check_stop_plan(session, rec, phi0, amp, plans)
        prev = _boundary(phi0, amp)
    return AuditCheck(verified=not problems, problems=problems, decisions=decisions, proven=proven,
                      unproven_stops=stops, leaves=leaves, seconds=time.perf_counter() - t0,
                      proven_by_checker=by_checker, trajectories=trajectories)


def _check_decision(d, outline, pairs, margin, transition, diag_ok, phi0, amp, prev, proof, cyc) -> list:
    if not isinstance(proof, dict) or not isinstance(proof.get("pairs"), list):
        return [f"cycle {cyc}: no proof logged ({(proof or {}).get('error', 'missing') if isinstance(proof, dict) else 'missing'})"]
    entries = {}
    for e in proof["pairs"]:
        if isinstance(e, dict):
            entries[(e.get("pair"), e.get("motion"))] = e
    out = []
    for p, kind, a, b, motion, geoms in _motions(d, pairs, transition, diag_ok, phi0, amp, prev):
        e = entries.get((p, motion))
        label = f"cycle {cyc}, {kind} pair ({a}, {b}), {motion}"
        if e is None:
            out.append(f"{label}: no leaves logged")
            continue
        rows = np.asarray(e.get("leaves", []), dtype=float).reshape(-1, 7)
        found = check_cover([(label if len(geoms) == 1 else f"{label} {k + 1}/{len(geoms)}", g)
                             for k, g in enumerate(geoms)], rows[:, :4], kind, label)
        probs, _ = check_leaves(d, outline, kind, rows[:, :4], rows[:, 4:6], rows[:, 6], margin,
                                kernel_error=1e-6, labels=[f"{label} leaf {i}" for i in range(len(rows))])
        out += found + probs
        if out:
            return out
    return out


def _prove_decision(d, outline, pairs, margin, transition, diag_ok, phi0, amp, prev, cyc) -> list:
    """The checker's own proof that a released command is safe from the previous released state (problems)."""
    for _p, kind, a, b, motion, geoms in _motions(d, pairs, transition, diag_ok, phi0, amp, prev):
        status, fig = prove_region(d, outline, kind, geoms[0] if len(geoms) == 1 else shapely.union_all(geoms),
                                   margin)
        if status == "proven":
            continue
        label = f"cycle {cyc}, {kind} pair ({a}, {b}), {motion}"
        if status == "contact":
            w = fig["witness"]
            return [f"{label}: at ({w[0]:.6f}, {w[1]:.6f}) rad the checker's clearance is at most "
                    f"{fig['clearance_m'] * 1e3:.4f} mm, not above the margin {margin * 1e3:g} mm"]
        return [f"{label}: not proven within {fig['evaluations']} evaluations"]
    return []


def _motions(d, pairs, transition, diag_ok, phi0, amp, prev):
    """Per pair, its cycle motion and its jump from the previous boundary: ``(p, kind, a, b, motion, geometries)``.

    ``phase-locked`` (the design's declared skews): the cycle is the hexagon
    ``{(phi0_a + s_a A_a c, phi0_b + s_b A_b c') : c, c' in [-1, 1], |c - c'| <= e}``
    (boat b's clock up to ``delta`` off: ``e = w_max delta``), the jump the two
    legs of the equal-speed path (start, the point where the motor with the
    shorter move arrives, end) each swept by the band box of half-widths
    ``(s sigma + d, d)`` (long along the longer move; see
    :func:`~.check_proof._band_widths`), not cut: a boat still on its old
    cycle may stand outside the box the jump spans.
    """
    if transition == "phase-locked":
        long_w, short_w = _band_widths(d)
        e = phase_deviation(d)
    for p, (kind, a, b) in enumerate(pairs):
        if kind in diag_ok:  # settled by its disc bound
            continue
        sa, sb = math.cos(phi0[a]), math.cos(phi0[b])
        cycle = [(phi0[a] - sa * amp[a], phi0[b] - sb * amp[b]), (phi0[a] + sa * amp[a], phi0[b] + sb * amp[b])]
        start, end = (prev[a], prev[b]), cycle[1]
        if transition == "phase-locked":
            cc = ((-1.0, -1.0), (-1.0, -1.0 + e), (1.0 - e, 1.0), (1.0, 1.0), (1.0, 1.0 - e), (-1.0 + e, -1.0))
            hexagon = _poly([(phi0[a] + sa * amp[a] * c, phi0[b] + sb * amp[b] * max(-1.0, min(1.0, c2)))
                             for c, c2 in cc])
            da, db = end[0] - start[0], end[1] - start[1]
            if abs(da) <= abs(db):  # a arrives first; b has the longer move
                corner, (wa, wb) = (end[0], start[1] + math.copysign(abs(da), db)), (short_w, long_w)
            else:
                corner, (wa, wb) = (start[0] + math.copysign(abs(db), da), end[1]), (long_w, short_w)
            legs = [_swept([start, corner], wa, wb), _swept([corner, end], wa, wb)]
            yield p, kind, a, b, "cycle", [hexagon]
            yield p, kind, a, b, "jump", legs
            continue
        if transition == "independent":
            jump = [start, (end[0], start[1]), end, (start[0], end[1])]
        elif transition == "equal-speed":  # equal rates until one motor arrives: within this triangle
            da, db = end[0] - start[0], end[1] - start[1]
            m = min(abs(da), abs(db))
            jump = [start, (start[0] + math.copysign(m, da), start[1] + math.copysign(m, db)), end]
        else:
            jump = [start, end]
        for motion, verts in (("cycle", cycle), ("jump", jump)):
            yield p, kind, a, b, motion, [_poly(verts)]


def _swept(seg, wa: float, wb: float):
    """A segment swept by the box ``[-wa, wa] x [-wb, wb]`` (widths grown by 1e-12 rad for rounding)."""
    wa, wb = wa + 1e-12, wb + 1e-12
    return _poly([(x + i * wa, y + j * wb) for x, y in seg for i in (-1.0, 1.0) for j in (-1.0, 1.0)])


# ---------------------------------------------------------------------- stop plans
class _PlanTrack:
    """Per session: the most commands a stop plan may hold, and the plan stored with the last released state."""

    def __init__(self, open_rec: dict):
        k = open_rec.get("stop_steps")
        self.max_steps = k if isinstance(k, int) and not isinstance(k, bool) and k >= 1 else None
        plan = open_rec.get("stop_plan")
        self.plan = plan if isinstance(plan, list) else None


def check_stop_plan(session, rec: dict, phi0: dict, amp: dict, track: _PlanTrack) -> list:
    """Problems with one decision record's stop plan (``[]`` when it is re-proven), and the stop it released.

    For a guard that logs stop plans (``stop_steps`` in its open record):
    every ``pass`` or ``repaired`` record carries a plan of at most ``K``
    commands whose last has every amplitude 0, and each of its commands is
    re-proven here from the boundary the one before leaves (the first from the
    released command's), with the leaves in ``stop_plan_proof``; every stop
    (``rejected``, ``stopped``) released is the first command of the plan the
    state before it stored.
    """
    if track.max_steps is None:
        return []
    d, outline, pairs, ids, margin, transition, diag_ok = session
    cyc = rec.get("cycle")
    out: list = []
    verdict = rec.get("verdict")
    if verdict in ("rejected", "stopped") and not rec.get("observe") and track.plan:
        try:
            want = _command(track.plan[0], ids)
        except (ProofError, KeyError, TypeError, ValueError):
            want = None
        if want != (phi0, amp) and not any("no stop plan" in str(r) for r in rec.get("reasons", [])):
            out.append(f"cycle {cyc}: the stop released is not the next command of the stored stop plan")
    plan = rec.get("stop_plan")
    if "stop_plan" not in rec:
        track.plan = None
        return out + ([f"cycle {cyc}: {verdict} without a stop plan in its record"]
                      if verdict in ("pass", "repaired") else [])
    if not isinstance(plan, list) or not plan:
        track.plan = None
        return out + ([f"cycle {cyc}: {verdict} released with no stop plan"] if verdict in ("pass", "repaired")
                      else [])
    track.plan = plan
    n = len(plan)
    if n > track.max_steps:
        out.append(f"cycle {cyc}: stop plan of {n} commands > K = {track.max_steps}")
    proofs = rec.get("stop_plan_proof")
    if not isinstance(proofs, list) or len(proofs) != n:
        if verdict not in ("pass", "repaired"):
            return out  # the rest of a plan a stop continues (its record may have been written late, unproven)
        return out + [f"cycle {cyc}: stop plan without one proof per command"]
    prev = _boundary(phi0, amp)
    for j, (cmd, proof) in enumerate(zip(plan, proofs), start=1):
        try:
            p_j, a_j = _command(cmd, ids)
        except (ProofError, KeyError, TypeError, ValueError) as exc:
            return out + [f"cycle {cyc}: stop plan command {j}/{n} is not a command ({exc})"]
        if j == n and any(a_j[i] != 0.0 for i in ids):
            out.append(f"cycle {cyc}: stop plan ends with amplitudes {[a_j[i] for i in ids]}, not all 0")
        out += _check_decision(d, outline, pairs, margin, transition, diag_ok, p_j, a_j, prev, proof,
                               f"{cyc} (stop plan {j}/{n})")
        if out:
            return out
        prev = _boundary(p_j, a_j)
    return out
