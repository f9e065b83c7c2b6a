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
the region code or the guard).  The neighbour pairs are rebuilt from the
logged picture of the configuration when its boats are numbered row-major
(the default) and compared with the pairs the guard logged.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from ..errors import ProofError
from .check_outline import own_outline
from .check_proof import CHECKER_N, _poly, check_cover, check_leaves, read_design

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

    def summary(self) -> str:
        head = "VERIFIED" if self.verified else "FAILED"
        lines = [f"audit --check: {head}: {self.proven} of {self.decisions} released commands re-proven "
                 f"({self.leaves} leaves, {self.seconds:.1f} s)"]
        if self.unproven_stops:
            lines.append(f"  {self.unproven_stops} safe stop(s) released without a proof (the guard said so in "
                         "their reasons)")
        lines += [f"  problem: {p}" for p in self.problems[:20]]
        if len(self.problems) > 20:
            lines.append(f"  ... and {len(self.problems) - 20} more")
        return "\n".join(lines)


def pairs_from_ascii(ascii_art: str) -> set:
    """Neighbour pairs ``(kind, id_a, id_b)`` of a picture, boats numbered row-major from the front-left."""
    rows = [r for r in ascii_art.splitlines() if r.strip()]
    ids, k = {}, 0
    for y, row in enumerate(rows):
        for x, ch in enumerate(row):
            if ch == "#":
                k += 1
                ids[(x, y)] = k
    out = set()
    for (x, y), i in ids.items():  # y grows rearward in the picture
        for kind, (dx, dy) in (("vertical", (0, 1)), ("horizontal", (1, 0)), ("diagonal-right", (1, 1)),
                               ("diagonal-left", (-1, 1))):
            j = ids.get((x + dx, y + dy))
            if j is not None:
                out.add((kind, i, j))
    return out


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
    decisions = proven = stops = leaves = 0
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
            if ids == list(range(1, len(ids) + 1)) and isinstance(rec.get("ascii"), str):
                own = pairs_from_ascii(rec["ascii"])
                if own != set(pairs):
                    problems.append(f"the guard's pairs differ from the configuration's picture: "
                                    f"{sorted(own ^ set(pairs))[:4]}")
            margin = float(rec.get("margin_m", 0.0))
            transition = rec.get("transition")
            if transition not in ("synchronized", "independent", "equal-speed"):
                raise ProofError(f"transition={transition!r}: the checker knows 'synchronized', 'independent' "
                                 "and 'equal-speed'")
            diag_ok = 2.0 * math.sqrt(2.0) * d.r_t - 2.0 * d.r_max > margin
            session = (d, own_outline(d.knots, n=n), pairs, ids, margin, transition, diag_ok)
            init = rec.get("initial")
            prev = {i: 0.0 for i in ids} if init == "rest" else _boundary(*_command(init, ids))
            plans = _PlanTrack(rec)
            continue
        if rec.get("type") != "decision" or session is None:
            continue
        d, outline, pairs, ids, margin, transition, diag_ok = session
        decisions += 1
        cyc = rec.get("cycle")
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
            stops += 1
        problems += check_stop_plan(session, rec, phi0, amp, plans)
        prev = _boundary(phi0, amp)
    return AuditCheck(verified=not problems, problems=problems, decisions=decisions, proven=proven,
                      unproven_stops=stops, leaves=leaves, seconds=time.perf_counter() - t0)


def _check_decision(d, outline, pairs, margin, transition, diag_ok, phi0, amp, prev, proof, cyc) -> list:
    if not isinstance(proof, dict) or not isinstance(proof.get("pairs"), list):
        return [f"cycle {cyc}: no proof logged ({(proof or {}).get('error', 'missing') if isinstance(proof, dict) else 'missing'})"]
    entries = {}
    for e in proof["pairs"]:
        if isinstance(e, dict):
            entries[(e.get("pair"), e.get("motion"))] = e
    out = []
    for p, (kind, a, b) in enumerate(pairs):
        if kind.startswith("diagonal") and diag_ok:
            continue
        sa, sb = math.cos(phi0[a]), math.cos(phi0[b])
        cycle = [(phi0[a] - sa * amp[a], phi0[b] - sb * amp[b]), (phi0[a] + sa * amp[a], phi0[b] + sb * amp[b])]
        start, end = (prev[a], prev[b]), cycle[1]
        if transition == "independent":
            jump = [start, (end[0], start[1]), end, (start[0], end[1])]
        elif transition == "equal-speed":  # equal rates until one motor arrives: within this triangle
            da, db = end[0] - start[0], end[1] - start[1]
            m = min(abs(da), abs(db))
            jump = [start, (start[0] + math.copysign(m, da), start[1] + math.copysign(m, db)), end]
        else:
            jump = [start, end]
        for motion, verts in (("cycle", cycle), ("jump", jump)):
            e = entries.get((p, motion))
            label = f"cycle {cyc}, {kind} pair ({a}, {b}), {motion}"
            if e is None:
                out.append(f"{label}: no leaves logged")
                continue
            rows = np.asarray(e.get("leaves", []), dtype=float).reshape(-1, 7)
            found = check_cover([(label, _poly(verts))], rows[:, :4], kind, label)
            probs, _ = check_leaves(d, outline, kind, rows[:, :4], rows[:, 4:6], rows[:, 6], margin,
                                    kernel_error=1e-6, labels=[f"{label} leaf {i}" for i in range(len(rows))])
            out += found + probs
            if out:
                return out
    return out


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
