"""The proof a certificate carries: leaf evidence for every region of H, V, B, X, D and R (``STEM.proof.npz``).

:func:`build_proof` covers each region of each region obligation that the
certificate claims holds with leaves closed by kernel samples
(:func:`~modboat_verify.kernel.evidence.cover_region`); :func:`write_proof`
stores them, with every input the regions were built from (the design, its
hash, the wake tables, the amplitude cap, the margin and the motor model), in
the versioned format of ``proofs/schema.md``.  ``modboat-verify check-proof``
re-checks the file with code that shares nothing with the kernels, the
region code or the checker (:mod:`modboat_verify.independent.check_proof`).

B's leaves back the safe end of each ``gamma_max`` bracket the certificate
states: the capped fans, and the paper's uncapped wedges about ``(0, 0)`` and
``(pi, pi)``, at that ratio.  R's leaves cover V's fans and the synchronized
jump regions with the reversed wake order.  A is sampled and K is arithmetic:
they carry none.

Leaves are closed with the allowance ``DEFAULT_ALLOWANCE`` (2 um) where they
can be, else with the finer tiers of :data:`ALLOWANCE_TIERS`; each region row
states the allowance it used, which the checker needs to beat with its own
error (check-proof refines its polygons for the leaves that need it).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._version import __version__
from ..kernel.checker import diagonal_bound, reach_kinds
from ..kernel.clearance import PAIRS, kernel_error_bound
from ..kernel.evidence import DEFAULT_ALLOWANCE, cover_region
from ..model.design import TailDesign
from .regions import (_PI, _hull, _ratio_cases, column_regions, horizontal_regions, transition_regions,
                      wedge_region)

if TYPE_CHECKING:  # annotations only
    from .certificate import Certificate

__all__ = ["PROOF_FORMAT", "PROVED_OBLIGATIONS", "ALLOWANCE_TIERS", "proof_regions", "build_proof", "write_proof",
           "proof_path"]

PROOF_FORMAT = "modboat-verify.proof/2"
#: The obligations whose regions carry leaf evidence, in the order they are written.
PROVED_OBLIGATIONS = ("H", "V", "B", "X", "D", "R")
#: Allowances (m) tried in turn for a region whose leaves do not close with the first; the checker's
#: finest polygons (``check_proof.CHECKER_LEVELS``) have an error below the last.
ALLOWANCE_TIERS = (DEFAULT_ALLOWANCE, 1e-7)


def _b_regions(design: TailDesign, b_details: dict) -> list[dict]:
    """Regions backing the safe end of each gamma_max bracket of claim B (see :func:`proof_regions`)."""
    out = []
    cap = (b_details.get("capped") or {}).get("bracket") or [None, None]
    if cap[0] is not None:
        g = float(cap[0])
        for p0 in (0.0, _PI):
            for r in column_regions(design, g, phi0=p0):
                out.append({"obligation": "B", "pair": "vertical", "label": f"capped fan to ratio {g!r}: {r['label']}",
                            "vertices": r["vertices"]})
    for case, centre, low in (("uncapped", (0.0, 0.0), 0.0), ("uncapped_reverse", (_PI, _PI), 1.0)):
        br = (b_details.get(case) or {}).get("bracket") or [None, None]
        if br[0] is None:
            continue
        g = float(br[0])
        for half in (1, -1):
            out.append({"obligation": "B", "pair": "vertical",
                        "label": f"{case.replace('_', ' ')} wedge, slopes {low:g} to {g!r}, half {half:+d}",
                        "vertices": wedge_region(g, centre=centre, half=half, low_slope=low)})
    return out


def proof_regions(design: TailDesign, transition: str, b_details: dict | None = None) -> list[dict]:
    """Every region the proof must cover: ``obligation``, ``pair``, ``label``, ``vertices`` (k, 2) rad.

    - H, V, X: as the obligations check them (X under ``transition``; a model
      without convex jump regions gives X none).
    - B (with ``b_details``, claim B's ``details``): for each bracket
      ``[safe, contact]`` of ``capped``, ``uncapped`` and ``uncapped_reverse``
      with a safe end ``g``: the capped fans to ratio ``g`` about both
      centrelines, or the uncapped wedge of slopes ``[0, g]`` about
      ``(0, 0)`` (``[1, g]`` about ``(pi, pi)``), both halves.
    - R: V's fans with the front boat of a reverse column the larger, and the
      synchronized jump regions with that ordering (horizontal and column).

    D has regions only when the disc bound ``2 sqrt(2) r_t - 2 r_max`` does
    not settle it (then the whole torus, for both diagonal kinds; see
    :func:`build_proof`).
    """
    out = _hv_x_regions(design, transition)
    if b_details:
        out += _b_regions(design, b_details)
    cases = _ratio_cases(design)
    for case in cases:
        for p0 in (0.0, _PI):
            for r in column_regions(design, case["ratio"], phi0=p0, front_larger=p0 == _PI):
                out.append({"obligation": "R", "pair": "vertical", "label": f"travel order: {r['label']}",
                            "vertices": r["vertices"]})
    for kind, ratio in [("horizontal", 1.0)] + [("vertical", c["ratio"]) for c in cases]:
        for r in transition_regions(design, kind=kind, transition="synchronized", ratio=ratio,
                                    front_larger_reverse=True):
            label = f"{kind} ratio {ratio:.6g}: {r['label']}" if kind == "vertical" else f"{kind}: {r['label']}"
            out.append({"obligation": "R", "pair": kind, "label": f"travel order, synchronized jump {label}",
                        "vertices": r["vertices"]})
    return out


def _hv_x_regions(design: TailDesign, transition: str) -> list[dict]:
    out = []
    for r in horizontal_regions(design):
        out.append({"obligation": "H", "pair": "horizontal", "label": r["label"], "vertices": r["vertices"]})
    for case in _ratio_cases(design):
        for p0 in (0.0, _PI):
            for r in column_regions(design, case["ratio"], phi0=p0):
                out.append({"obligation": "V", "pair": "vertical", "label": r["label"], "vertices": r["vertices"]})
    x_cases = [("horizontal", 1.0)] + [("vertical", c["ratio"]) for c in _ratio_cases(design)]
    for kind, ratio in x_cases:
        try:
            regs = transition_regions(design, kind=kind, transition=transition, ratio=ratio)
        except ValueError:
            return out  # a motor model without convex jump regions: X gets no leaves (check-proof says so)
        for r in regs:
            label = f"{kind} ratio {ratio:.6g}: {r['label']}" if kind == "vertical" else f"{kind}: {r['label']}"
            out.append({"obligation": "X", "pair": kind, "label": label, "vertices": r["vertices"]})
    return out


def _diagonal_regions(design: TailDesign, kinds=("diagonal-right", "diagonal-left")) -> list[dict]:
    """D's regions: the whole torus of each kind its disc bound does not settle (diagonal or farther)."""
    sq = _hull([(-_PI, -_PI), (_PI, -_PI), (_PI, _PI), (-_PI, _PI)])
    return [{"obligation": "D", "pair": k, "label": "all angles [-pi, pi]^2", "vertices": sq} for k in kinds]


def build_proof(cert: Certificate, *, allowance: float = DEFAULT_ALLOWANCE,
                progress: Callable[[str], None] | None = None) -> tuple[dict, dict]:
    """Leaf evidence for a certificate: ``(meta, arrays)``.

    Parameters
    ----------
    cert : Certificate
        Its design, margin and motor model fix the regions; only obligations
        it claims hold get leaves.
    allowance : float, m
        Slack per leaf left for the independent checker's evaluator.
    progress : callable, optional
        Called with one-line messages.

    Returns
    -------
    meta : dict
        JSON-ready inputs and per-region summaries (see ``proofs/schema.md``).
    arrays : dict of ndarray
        ``box`` (n, 4), ``point`` (n, 2), ``value`` (n,), ``lipschitz`` (n,), ``region`` (n,) int32.
    """
    design = cert.design
    margin = float(cert.margin_m)
    say = progress or (lambda msg: None)
    claimed = {o.id: bool(o.holds) for o in cert.obligations}
    b = next((o for o in cert.obligations if o.id == "B"), None)
    b_details = dict(b.details) if b is not None and isinstance(b.details, dict) else None
    # B's brackets are statements of the certificate whether or not the design meets them: always backed
    claimed["B"] = b_details is not None
    regions = [r for r in proof_regions(design, cert.transition, b_details)]
    db = diagonal_bound(design, margin=margin)
    far_open = tuple(k for k, bnd in reach_kinds(design, margin=margin).items() if not bnd > margin)
    open_kinds = (() if db["holds"] else ("diagonal-right", "diagonal-left")) + far_open
    if open_kinds:
        regions += _diagonal_regions(design, open_kinds)
    obligations = {}
    for oid in PROVED_OBLIGATIONS:
        obligations[oid] = {"claimed": claimed.get(oid, False), "status": "not claimed", "leaves": 0, "regions": 0}
    if claimed.get("D") and not open_kinds:
        obligations["D"]["status"] = "bound"
        obligations["D"]["bound_m"] = float(db["bound_m"])
    boxes, points, values, lips, owner = [], [], [], [], []
    rows = []
    for oid in PROVED_OBLIGATIONS:
        if not claimed.get(oid):
            continue
        mine = [r for r in regions if r["obligation"] == oid]
        if not mine:
            if oid == "X":
                obligations["X"]["status"] = "not provable"
                obligations["X"]["note"] = f"no jump regions for motor model {cert.transition!r}"
            continue
        say(f"proof: obligation {oid}, {len(mine)} regions")
        ok = True
        for reg in mine:
            for tier in (allowance,) + tuple(a for a in ALLOWANCE_TIERS if a < allowance):
                cov = cover_region(design, reg["pair"], reg["vertices"], margin=margin, allowance=tier)
                if cov.closed:
                    break
            idx = len(rows)
            rows.append({"obligation": oid, "pair": reg["pair"], "label": reg["label"],
                         "vertices_rad": np.asarray(reg["vertices"], dtype=float).tolist(),
                         "leaves": cov.n_leaves, "closed": cov.closed, "failure": cov.failure,
                         "allowance_m": float(cov.allowance)})
            ok &= cov.closed
            boxes.append(cov.boxes)
            points.append(cov.points)
            values.append(cov.values)
            lips.append(cov.lipschitz)
            owner.append(np.full(cov.n_leaves, idx, dtype=np.int32))
            obligations[oid]["leaves"] += cov.n_leaves
            obligations[oid]["regions"] += 1
        obligations[oid]["status"] = "proved" if ok else "not provable"
    arrays = {
        "box": np.vstack(boxes) if boxes else np.zeros((0, 4)),
        "point": np.vstack(points) if points else np.zeros((0, 2)),
        "value": np.concatenate(values) if values else np.zeros(0),
        "lipschitz": np.concatenate(lips) if lips else np.zeros(0),
        "region": np.concatenate(owner) if owner else np.zeros(0, dtype=np.int32),
    }
    meta = {
        "format": PROOF_FORMAT,
        "tool_version": __version__,
        "design_name": design.name,
        "design": design.to_sections(),
        "design_sha256": design.content_hash(),
        "margin_m": margin,
        "transition": cert.transition,
        "tables": {"alpha": list(design.alpha), "gamma": list(design.gamma),
                   "beyond_table": design.wake_beyond_table, "amplitude_max_rad": design.amplitude_max},
        "pairs_m": {k: [ux * design.pitch + 0.0, uy * design.pitch + 0.0] for k, (ux, uy) in PAIRS.items()},
        "r_max_m": float(design.r_max),
        "kernel_error_m": kernel_error_bound(design),
        "allowance_m": float(allowance),
        "certificate": {"verdict": cert.verdict,
                        "holds": {o.id: bool(o.holds) for o in cert.obligations}},
        "obligations": obligations,
        "regions": rows,
        "n_leaves": int(len(arrays["value"])),
    }
    return meta, arrays


def proof_path(certificate_json: str | os.PathLike[str]) -> Path:
    """``DIR/STEM.proof.npz`` for ``DIR/STEM.json`` (``DIR/certificate.proof.npz`` for ``certificate.json``)."""
    p = Path(certificate_json)
    return p.with_name(p.name[:-5] + ".proof.npz" if p.name.endswith(".json") else p.name + ".proof.npz")


def write_proof(cert: Certificate, out_dir: str | os.PathLike[str], *, stem: str | None = None,
                allowance: float = DEFAULT_ALLOWANCE, progress: Callable[[str], None] | None = None) -> Path:
    """Write ``STEM.proof.npz`` (``certificate.proof.npz`` without a stem) next to the certificate JSON.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        A stem that is not a plain file name, or an output directory that
        cannot be created or written.
    """
    if stem is not None and (not stem or "/" in stem or "\\" in stem):
        raise ValueError(f"stem={stem!r} must be a plain file name")
    meta, arrays = build_proof(cert, allowance=allowance, progress=progress)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"out directory {str(out)!r} cannot be created: {exc}") from None
    path = out / f"{stem or 'certificate'}.proof.npz"
    text = json.dumps(meta, allow_nan=False, sort_keys=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(text), **arrays)
    tmp.replace(path)
    return path

