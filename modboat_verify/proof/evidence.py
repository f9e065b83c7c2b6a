"""The proof a certificate carries: leaf evidence for every region of H, V, X and D (``STEM.proof.npz``).

:func:`build_proof` covers each region of each region obligation that the
certificate claims holds with leaves closed by kernel samples
(:func:`~modboat_verify.kernel.evidence.cover_region`); :func:`write_proof`
stores them, with every input the regions were built from (the design, its
hash, the wake tables, the amplitude cap, the margin and the motor model), in
the versioned format of ``proofs/schema.md``.  ``modboat-verify check-proof``
re-checks the file with code that shares nothing with the kernels, the
region code or the checker (:mod:`modboat_verify.proof.check_proof`).

B, A, K and R carry no leaves: B's safety content (every amplitude ratio in
use is safe) is V's fans at those ratios, A is sampled, K is arithmetic and
R is a finding, not a safety claim.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._version import __version__
from ..kernel.checker import diagonal_bound
from ..kernel.clearance import PAIRS, kernel_error_bound
from ..kernel.evidence import DEFAULT_ALLOWANCE, cover_region
from ..model.design import TailDesign
from .regions import _PI, _hull, _ratio_cases, column_regions, horizontal_regions, transition_regions

__all__ = ["PROOF_FORMAT", "PROVED_OBLIGATIONS", "proof_regions", "build_proof", "write_proof", "proof_path"]

PROOF_FORMAT = "modboat-verify.proof/1"
#: The obligations whose regions carry leaf evidence, in the order they are written.
PROVED_OBLIGATIONS = ("H", "V", "X", "D")


def proof_regions(design: TailDesign, transition: str) -> list[dict]:
    """Every region the proof must cover: ``obligation``, ``pair``, ``label``, ``vertices`` (k, 2) rad.

    D has regions only when the disc bound ``2 sqrt(2) r_t - 2 r_max`` does
    not settle it (then the whole torus, for both diagonal kinds).
    """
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


def _diagonal_regions(design: TailDesign) -> list[dict]:
    sq = _hull([(-_PI, -_PI), (_PI, -_PI), (_PI, _PI), (-_PI, _PI)])
    return [{"obligation": "D", "pair": k, "label": "all angles [-pi, pi]^2", "vertices": sq}
            for k in ("diagonal-right", "diagonal-left")]


def build_proof(cert, *, allowance: float = DEFAULT_ALLOWANCE, progress=None) -> tuple[dict, dict]:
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
    regions = [r for r in proof_regions(design, cert.transition)]
    db = diagonal_bound(design, margin=margin)
    if not db["holds"]:
        regions += _diagonal_regions(design)
    obligations = {}
    for oid in PROVED_OBLIGATIONS:
        obligations[oid] = {"claimed": claimed.get(oid, False), "status": "not claimed", "leaves": 0, "regions": 0}
    if claimed.get("D") and db["holds"]:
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
            cov = cover_region(design, reg["pair"], reg["vertices"], margin=margin, allowance=allowance)
            idx = len(rows)
            rows.append({"obligation": oid, "pair": reg["pair"], "label": reg["label"],
                         "vertices_rad": np.asarray(reg["vertices"], dtype=float).tolist(),
                         "leaves": cov.n_leaves, "closed": cov.closed, "failure": cov.failure})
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


def proof_path(certificate_json) -> Path:
    """``DIR/STEM.proof.npz`` for ``DIR/STEM.json`` (``DIR/certificate.proof.npz`` for ``certificate.json``)."""
    p = Path(certificate_json)
    return p.with_name(p.name[:-5] + ".proof.npz" if p.name.endswith(".json") else p.name + ".proof.npz")


def write_proof(cert, out_dir, *, stem: str | None = None, allowance: float = DEFAULT_ALLOWANCE,
                progress=None) -> Path:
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

