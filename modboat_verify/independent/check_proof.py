"""``check-proof``: re-check a certificate's leaf evidence with code of its own.

This module and :mod:`.check_outline` are the whole checker.  They import
numpy, shapely and the standard library, and nothing of this package's
kernels, region code, obligations or branch and bound (a test reads their
imports with ``ast`` to keep it so).  What a reader has to trust is this
code, shapely (GEOS) and the model: the outline, the pair offsets, and how
the controller's motions make the regions below.

What it checks, for ``DIR/STEM.json`` and ``DIR/STEM.proof.npz``:

1. *Inputs.*  The proof's design sections hash (SHA-256 of their canonical
   JSON) to the hash the proof and the certificate state; the margin and
   motor model agree with the certificate; the proof's Lipschitz constant is
   the design's ``r_max`` (read here from the design).
2. *Regions, rebuilt here* from the design's outline, amplitude cap
   ``A_max`` and wake tables (:func:`required_regions`).
3. *Cover.*  For each obligation the certificate claims holds, the union of
   its leaf boxes of each pair kind covers each rebuilt region (shapely).
4. *Leaves.*  At every leaf point the independent evaluator's lower bound
   (:func:`~modboat_verify.independent.check_outline.clearance_lower_bound`) minus
   ``r_max * L1radius`` (the largest L1 distance from the point to its box)
   exceeds the margin; and the value the certificate's kernel claimed lies
   within the two stated error bounds of the recomputed one.

The answer is *verified*, or every problem found, the first failing leaf or
gap of each kind named.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import json
import math
import multiprocessing
import os
import time
import zipfile
from pathlib import Path

import numpy as np
import shapely

from ..errors import ProofError
from .check_design import compare_sections, motor_model_source, normalise_sections, sections_from_file, sections_hash
from .check_outline import OwnOutline, own_outline, polygon_distance
from .check_angles import (B_CASES, DesignReading, _boundary_sets, _jumps, b_brackets, b_regions, kind_cells,
                            read_design, required_regions)
from .check_statements import check_statements

__all__ = ["ProofError", "ProofCheck", "DesignReading", "read_design", "required_regions", "check_leaves",
           "check_proof", "load_proof", "CHECKER_N", "PROOF_FORMATS"]
# the regions and the design reading live in :mod:`.check_angles`; these names are read from here too
_REGIONS = (B_CASES, DesignReading, _boundary_sets, _jumps, b_brackets, b_regions, kind_cells, read_design,
            required_regions)

PROOF_FORMATS = ("modboat-verify.proof/1", "modboat-verify.proof/2")
#: chords per turn of the checker's polygons (error 2 e about 1 um for the paper's tail)
CHECKER_N = 1024
#: finer polygons (chords per turn as multiples of ``n``) for the leaves that do not close on the first:
#: the error falls with the square, so 4 n gives 2 e about 0.06 um for the paper's tail
CHECKER_REFINE = (4,)
#: obligations whose regions the checker rebuilds and whose leaves it re-checks, in report order
CHECKED = ("H", "V", "B", "X", "D", "R")
_TOL = 1e-9  # m: slack on comparisons of claimed and recomputed values
#: rad: every leaf box is taken grown by this much on each side, for the cover and for its Lipschitz term, so
#: that regions rebuilt here from rounded vertices need not match the writer's to the last bit
COVER_PAD = 1e-9


# ---------------------------------------------------------------------- leaves
def l1_radius(box: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Largest L1 distance (rad) from each point to a point of its box."""
    return (np.maximum(point[:, 0] - box[:, 0], box[:, 2] - point[:, 0])
            + np.maximum(point[:, 1] - box[:, 1], box[:, 3] - point[:, 1]))


def check_leaves(d: DesignReading, outline: OwnOutline, kind: str, box, point, value, margin: float, *,
                 kernel_error: float, labels=None, finer=(), pool=None) -> tuple[list[str], dict]:
    """Recompute every leaf of one pair kind; the problems found (first of each kind) and figures.

    A leaf that does not close on ``outline`` is recomputed on each of the
    ``finer`` outlines in turn (smaller error); it fails only if it closes on
    none.  The consistency of the kernel's value is judged on ``outline``.

    Parameters
    ----------
    d : DesignReading
    outline : OwnOutline
    kind : str
    box : ndarray (n, 4), point (n, 2), value (n,)
        Leaves as the proof gives them (rad, rad, m).
    margin : float, m
    kernel_error : float, m
        The error bound the proof's kernel states (for the consistency check only).
    labels : sequence of str, optional
        A name per leaf for messages.
    finer : sequence of OwnOutline
        Finer polygons of the same outline, coarsest first.
    pool : concurrent.futures.Executor, optional
        Processes for the clearance evaluations.
    """
    problems = []
    n = len(value)
    if n == 0:
        return problems, {"leaves": 0, "least_bound_m": None, "least_clearance_m": None}
    name = (lambda i: labels[i]) if labels is not None else (lambda i: f"leaf {i}")
    finite = np.all(np.isfinite(box), axis=1) & np.all(np.isfinite(point), axis=1) & np.isfinite(value)
    shaped = finite & (box[:, 0] < box[:, 2]) & (box[:, 1] < box[:, 3])
    inside = shaped & (box[:, 0] <= point[:, 0]) & (point[:, 0] <= box[:, 2]) & (box[:, 1] <= point[:, 1]) \
        & (point[:, 1] <= box[:, 3])
    if not inside.all():
        i = int(np.nonzero(~inside)[0][0])
        problems.append(f"{name(i)} ({kind}): box {box[i].tolist()} rad with point {point[i].tolist()} rad is "
                        "malformed (non-finite, empty, or the point outside its box)")
    ok = np.nonzero(inside)[0]
    pts = point[ok]
    dist = polygon_distance(outline, d.offset(kind), pts[:, 0], pts[:, 1], pool=pool)
    err = 2.0 * outline.chord_error + 1e-12
    lip = d.r_max * (l1_radius(box[ok], pts) + 2.0 * COVER_PAD)  # the grown box (see COVER_PAD)
    lower = dist - err - lip
    clear = dist - err  # the clearance bound at each leaf point, on the polygons that gave ``lower``
    bad = ~(lower > margin)  # a value that is not a number closes nothing
    refined = 0
    for fine in finer:
        if not bad.any():
            break
        sel = np.nonzero(bad)[0]
        refined += len(sel)
        f_err = 2.0 * fine.chord_error + 1e-12
        f_dist = polygon_distance(fine, d.offset(kind), pts[sel, 0], pts[sel, 1], pool=pool)
        f_lower = f_dist - f_err - lip[sel]
        better = f_lower > lower[sel]
        lower[sel[better]] = f_lower[better]
        clear[sel[better]] = f_dist[better] - f_err
        bad = ~(lower > margin)
    if bad.any():
        j = int(np.argmin(np.where(bad, lower, np.inf)))
        i = int(ok[j])
        problems.append(
            f"{name(i)} ({kind}) does not close: at ({pts[j, 0]:.6f}, {pts[j, 1]:.6f}) rad the checker finds "
            f"clearance {dist[j] * 1e3:.6f} mm, minus its error {err * 1e3:.6f} mm and r_max x L1 radius "
            f"{lip[j] * 1e3:.6f} mm: its best bound {lower[j] * 1e3:.6f} mm (finest polygons tried: "
            f"{(finer[-1] if finer else outline).n_vertices} vertices) is "
            f"not above the margin {margin * 1e3:g} mm ({int(bad.sum())} leaves fail)")
    claimed = value[ok]
    gap = claimed - dist  # the kernel's value should lie in [true, true + kernel_error], ours in [true, true + 2e]
    off = (gap < -err - _TOL) | (gap > kernel_error + _TOL)
    if off.any():
        j = int(np.argmax(np.where(off, np.abs(gap), -np.inf)))
        i = int(ok[j])
        problems.append(
            f"{name(i)} ({kind}): the certificate's kernel claimed {claimed[j] * 1e3:.6f} mm at "
            f"({pts[j, 0]:.6f}, {pts[j, 1]:.6f}) rad, the checker finds {dist[j] * 1e3:.6f} mm: they differ by "
            f"{gap[j] * 1e3:+.6f} mm, outside the stated error bounds (kernel {kernel_error * 1e3:.6f} mm, "
            f"checker {err * 1e3:.6f} mm) ({int(off.sum())} leaves disagree)")
    low = np.argsort(clear)[:64]  # the least clearances at leaf points, for the statements (inside a region?)
    return problems, {"leaves": int(n), "refined": refined,
                      "lowest": [(float(pts[j, 0]), float(pts[j, 1]), float(clear[j])) for j in low],
                      "least_bound_m": float(lower.min()) if len(lower) else None,
                      "least_clearance_m": float(clear.min()) if len(dist) else None,
                      "largest_disagreement_m": float(np.abs(gap).max()) if len(gap) else 0.0}


def check_cover(geoms: list, box: np.ndarray, kind: str, obligation: str) -> list[str]:
    """Whether the union of the leaf boxes covers every region geometry; the first gap of each uncovered region."""
    if len(box):
        union = shapely.union_all(shapely.box(box[:, 0] - COVER_PAD, box[:, 1] - COVER_PAD, box[:, 2] + COVER_PAD,
                                              box[:, 3] + COVER_PAD))
    else:
        union = shapely.Polygon()
    problems = []
    for label, g in geoms:
        if union.covers(g):
            continue
        gap = g.difference(union)
        p = gap.representative_point() if not gap.is_empty else g.representative_point()
        problems.append(f"{obligation}: region {label!r} ({kind}) is not covered by its leaves: no leaf holds "
                        f"({p.x:.6f}, {p.y:.6f}) rad")
        break
    return problems


# ---------------------------------------------------------------------- files
def load_proof(path) -> tuple[dict, dict]:
    """``(meta, arrays)`` of a ``.proof.npz`` file; ProofError if it cannot be read."""
    p = Path(path)
    if not p.is_file():
        raise ProofError(f"proof file {str(p)!r} does not exist")
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ProofError(f"proof file {str(p)!r} cannot be read: {exc}") from None
    need = ("meta", "box", "point", "value", "lipschitz", "region")
    missing = [k for k in need if k not in data]
    if missing:
        raise ProofError(f"proof file {str(p)!r} lacks {missing}")
    try:
        meta = json.loads(str(data["meta"]))
    except (ValueError, RecursionError) as exc:
        raise ProofError(f"proof file {str(p)!r}: meta is not JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") not in PROOF_FORMATS:
        fmt = meta.get("format") if isinstance(meta, dict) else None
        raise ProofError(f"proof file {str(p)!r} has format {fmt!r}; this checker reads {list(PROOF_FORMATS)}")
    n = len(data["value"])
    shapes = {"box": (n, 4), "point": (n, 2), "value": (n,), "lipschitz": (n,), "region": (n,)}
    for k, s in shapes.items():
        if data[k].shape != s or data[k].dtype.kind not in ("f" if k != "region" else "iu"):
            raise ProofError(f"proof file {str(p)!r}: {k} has shape {data[k].shape} dtype {data[k].dtype}; "
                             f"expected {s}")
    return meta, {k: data[k] for k in shapes}


@dataclasses.dataclass
class ProofCheck:
    """The checker's answer.

    Attributes
    ----------
    verified : bool
    problems : list of str
        Empty when verified; otherwise what failed, first failing leaf or gap of each kind.
    obligations : dict
        Per obligation: ``status`` (``verified``, ``bound``, ``failed``, ``not claimed``) and leaf counts.
    seconds : float
    leaves : int
    """

    verified: bool
    problems: list
    obligations: dict
    seconds: float
    leaves: int
    checker: dict
    #: every statement of the certificate a reader relies on: ``statement``, ``status`` (``re-derived``,
    #: ``bounded``, ``not checked``, ``failed``) and ``detail`` (:mod:`.check_statements`)
    statements: list = dataclasses.field(default_factory=list)

    def summary(self) -> str:
        head = "VERIFIED" if self.verified else "FAILED"
        fine = "".join(f", refined {f['n_vertices']} vertices, error {f['error_m'] * 1e6:.4f} um"
                       for f in self.checker.get("finer", ()))
        lines = [f"check-proof: {head} ({self.leaves} leaves, {self.seconds:.1f} s; checker polygons "
                 f"{self.checker['n_vertices']} vertices, error {self.checker['error_m'] * 1e6:.3f} um{fine})"]
        for oid, o in self.obligations.items():
            extra = f", {o['leaves']} leaves" if o.get("leaves") else ""
            if o.get("least_clearance_m") is not None:
                extra += (f", least clearance at a leaf point {o['least_clearance_m'] * 1e3:.3f} mm, least "
                          f"bound over a leaf {o['least_bound_m'] * 1e3:.4f} mm"
                          if o["status"] != "bound" else f", disc bound {o['least_bound_m'] * 1e3:.3f} mm")
            if o.get("refined"):
                extra += f" ({o['refined']} leaf checks repeated on the finer polygons)"
            lines.append(f"  {oid}: {o['status']}{extra}")
            for case, row in (o.get("cases") or {}).items():
                hi = "none found" if row["contact_end"] is None else f"{row['contact_end']:.6g}"
                tail = ""
                if row["contact"] is not None:
                    tail = f" ({row['contact']}: clearance there at most {row['witness_bound_m'] * 1e3:.6f} mm)"
                lo = "none" if row["safe_end"] is None else f"{row['safe_end']:.6g}"
                lines.append(f"    gamma_max {case.replace('_', ' ')}: safe up to {lo}, contact at {hi}{tail}")
        for status in ("re-derived", "bounded", "not checked", "failed"):
            sel = [r for r in self.statements if r["status"] == status]
            if sel:
                lines.append(f"  statements {status}:")
                lines += [f"    {r['statement']}: {r['detail']}" if r["detail"] else f"    {r['statement']}"
                          for r in sel]
        for p in self.problems:
            lines.append(f"  problem: {p}")
        return "\n".join(lines)


def _refuse_proof_as_certificate(cpath: Path) -> None:
    """ProofError naming the certificate when ``cpath`` is a proof file (a zip, ``STEM.proof.npz``)."""
    try:
        with cpath.open("rb") as fh:
            head = fh.read(4)
    except OSError:
        return  # the read below reports it
    if head[:2] != b"PK" and not cpath.name.endswith(".npz"):
        return
    name = cpath.name
    stem = name[:-len(".proof.npz")] if name.endswith(".proof.npz") else name.rsplit(".", 1)[0]
    raise ProofError(f"{str(cpath)!r} is a proof file (.npz), not a certificate: pass the certificate "
                     f"{str(cpath.with_name(stem + '.json'))!r}; its proof is found beside it (or give --proof)")


def check_proof(certificate_json: str | os.PathLike[str], *, proof: str | os.PathLike[str] | None = None,
                design_file: str | os.PathLike[str] | None = None, n: int = CHECKER_N,
                workers: int | None = None) -> ProofCheck:
    """Re-check ``DIR/STEM.json`` against ``DIR/STEM.proof.npz`` with the independent checker.

    Parameters
    ----------
    certificate_json : path-like
        The certificate (its design hash, margin, motor model and claims).
    proof : path-like, optional
        The proof file; default next to the certificate (``STEM.proof.npz``).
    design_file : path-like, optional
        A design TOML the proof must be about (compared in what the claims depend on).
    n : int
        Chords per turn of the checker's polygons.
    workers : int, optional
        Processes that share the leaf evaluations (default: the machine's
        cores, at most 8; 1 evaluates in this process).  The answer does not
        depend on it.

    Returns
    -------
    ProofCheck

    Raises
    ------
    ProofError
        A file that is missing or cannot be read.
    """
    t0 = time.perf_counter()
    cpath = Path(certificate_json)
    if not cpath.is_file():
        raise ProofError(f"certificate {str(cpath)!r} does not exist")
    _refuse_proof_as_certificate(cpath)
    try:
        cert = json.loads(cpath.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ProofError(f"certificate {str(cpath)!r} is not readable JSON: {exc}") from None
    if not isinstance(cert, dict) or not isinstance(cert.get("design"), dict) or "obligations" not in cert:
        raise ProofError(f"certificate {str(cpath)!r} lacks its design or obligations")
    ppath = Path(proof) if proof is not None else cpath.with_name(
        (cpath.name[:-5] if cpath.name.endswith(".json") else cpath.name) + ".proof.npz")
    meta, arr = load_proof(ppath)
    problems: list[str] = []

    # the design: the certificate's sections, hashed here (the stated hashes are compared, never trusted)
    raw = {k: v for k, v in cert["design"].items() if k not in ("name", "sha256")}
    own_hash = sections_hash(raw)
    try:
        d = read_design(raw)
    except ProofError as exc:
        if own_hash != cert["design"].get("sha256"):
            raise ProofError(f"the certificate's design sections hash to {own_hash[:12]}, not to the "
                             f"{str(cert['design'].get('sha256'))[:12]} it states, and they are no design: {exc}") from None
        raise
    if own_hash != cert["design"].get("sha256"):
        problems.append(f"the certificate's design sections hash to {own_hash[:12]}, not to the "
                        f"{str(cert['design'].get('sha256'))[:12]} it states")
    if own_hash != meta.get("design_sha256"):
        problems.append(f"the proof is about design {str(meta.get('design_sha256'))[:12]}, the certificate about "
                        f"{own_hash[:12]} (its sections hashed here)")
    if not isinstance(meta.get("design"), dict) or sections_hash(meta["design"]) != own_hash:
        problems.append("the proof's copy of the design sections is not the certificate's")
    sections = normalise_sections(raw, fill=False)
    if design_file is not None:
        problems += compare_sections(sections_from_file(design_file), sections,
                                     f"the certificate's design differs from {Path(design_file).name}")
    margin = meta.get("margin_m")
    if not isinstance(margin, (int, float)) or isinstance(margin, bool) or not math.isfinite(margin) or margin < 0:
        raise ProofError(f"proof margin_m={margin!r} must be a finite length >= 0")
    if margin != cert.get("margin_m"):
        problems.append(f"the proof's margin {margin!r} m differs from the certificate's {cert.get('margin_m')!r} m")
    transition = meta.get("transition")
    if transition != cert.get("transition"):
        problems.append(f"the proof's motor model {transition!r} differs from the certificate's "
                        f"{cert.get('transition')!r}")
    source = motor_model_source(sections, str(transition))
    if cert.get("transition_source") != source:
        problems.append(f"the certificate says its motor model {transition!r} was {cert.get('transition_source')!r}, "
                        f"but its design {'declares ' + repr(sections['motors']['model']) if 'motors' in sections else 'declares none'}"
                        f": the model is {source!r}")
    r_claim = meta.get("r_max_m")
    if r_claim != d.r_max:
        problems.append(f"the proof used r_max = {r_claim!r} m but the design's largest radius is {d.r_max!r} m")
    kerr = meta.get("kernel_error_m")
    if not isinstance(kerr, (int, float)) or isinstance(kerr, bool) or not 0 <= kerr < 1e-3:
        raise ProofError(f"proof kernel_error_m={kerr!r} must be a small length >= 0")
    rows = meta.get("regions")
    if not isinstance(rows, list):
        raise ProofError("proof regions must be a list")
    reg = arr["region"].astype(np.int64)
    if len(reg) and (reg.min() < 0 or reg.max() >= len(rows)):
        raise ProofError("proof leaves name regions that do not exist")
    own = [r.get("obligation") if isinstance(r, dict) else None for r in rows]
    kinds = [r.get("pair") if isinstance(r, dict) else None for r in rows]
    leaf_obl = np.array(own, dtype=object)[reg] if len(reg) else np.array([], dtype=object)
    leaf_kind = np.array(kinds, dtype=object)[reg] if len(reg) else np.array([], dtype=object)

    lip = arr["lipschitz"]
    l1 = l1_radius(arr["box"], arr["point"])
    short = lip < d.r_max * l1 * (1 - 1e-12) - 1e-15  # m: rounding of box centres of tiny boxes
    if short.any():
        i = int(np.nonzero(short)[0][0])
        problems.append(f"leaf {i}: the proof's Lipschitz term {lip[i] * 1e3:.6f} mm is below r_max x L1 radius "
                        f"= {d.r_max * l1[i] * 1e3:.6f} mm ({int(short.sum())} leaves)")

    if workers is None:
        workers = min(8, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ProofError(f"workers={workers!r} must be a positive integer")
    outline = own_outline(d.knots, n=n)
    finer = [own_outline(d.knots, n=n * k) for k in CHECKER_REFINE]
    pool = None
    if workers > 1 and len(arr["value"]) >= 4096:
        try:
            pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"))
        except (OSError, ValueError, AssertionError):  # no processes here (a daemon, a sandbox): one process
            pool = None
    try:
        return _check_obligations(cert, d, arr, meta, problems, margin, transition, float(kerr), leaf_obl,
                                  leaf_kind, own, outline, finer, pool, t0)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)


def _check_obligations(cert, d, arr, meta, problems, margin, transition, kerr, leaf_obl, leaf_kind, own, outline,
                       finer, pool, t0) -> ProofCheck:
    claims = {o.get("id"): bool(o.get("holds")) for o in cert["obligations"] if isinstance(o, dict)}
    brackets = b_brackets(cert)
    need = required_regions(d, str(transition), margin, brackets)
    summary = {}
    for oid in CHECKED:
        # B's gamma_max brackets are statements of the certificate whether or not the design meets them
        if not (claims.get(oid) or (oid == "B" and need["B"])):
            summary[oid] = {"status": "not claimed", "leaves": 0}
            if oid == "B" and claims.get("B"):
                problems.append("B: the certificate claims B holds but states no gamma_max bracket with a safe end")
                summary[oid]["status"] = "failed"
            continue
        if oid == "X" and need["X"] is None:
            problems.append(f"X: the motor model {transition!r} is unknown to the checker (it rebuilds X's regions "
                            "for 'synchronized', 'equal-speed', 'independent' and 'phase-locked' with declared "
                            "skews); the claim is not verified")
            summary[oid] = {"status": "failed", "leaves": 0}
            continue
        if oid == "D" and not need["D"]:
            bound = 2.0 * math.sqrt(2.0) * d.r_t - 2.0 * d.r_max
            summary[oid] = {"status": "bound", "leaves": 0, "least_bound_m": bound, "least_clearance_m": bound}
            continue
        mine = leaf_obl == oid
        found: list[str] = []
        refined = 0
        lowest: list = []
        least = math.inf
        least_c = math.inf
        for kind in sorted({k for k, _, _ in need[oid]}):
            sel = np.nonzero(mine & (leaf_kind == kind))[0]
            geoms = [(lab, g) for k, lab, g in need[oid] if k == kind]
            found += check_cover(geoms, arr["box"][sel], kind, oid)
            labels = [f"{oid} leaf {int(i)}" for i in sel]
            p, fig = check_leaves(d, outline, kind, arr["box"][sel], arr["point"][sel], arr["value"][sel], margin,
                                  kernel_error=kerr, labels=labels, finer=finer, pool=pool)
            found += [f"{oid}: {x}" for x in p]
            refined += fig.get("refined", 0)
            lowest += [(kind, *x) for x in fig.get("lowest", ())]
            if fig["least_bound_m"] is not None:
                least = min(least, fig["least_bound_m"])
                least_c = min(least_c, fig["least_clearance_m"])
        extra = {}
        if oid == "B":
            p, extra = check_gamma_max(d, finer[-1] if finer else outline, brackets, margin, claims.get("B", False))
            found += [f"B: {x}" for x in p]
        problems += found
        summary[oid] = {"status": "failed" if found else "verified", "leaves": int(mine.sum()),
                        "refined": refined,
                        "least_bound_m": None if least == math.inf else least,
                        "least_clearance_m": None if least_c == math.inf else least_c,
                        "lowest": sorted(lowest, key=lambda t: t[3])[:64], **extra}
    unknown = sorted({o for o in own if o not in CHECKED}, key=str)
    if unknown:
        problems.append(f"the proof has regions of unknown obligations {unknown}")
    found, statements = check_statements(cert, d, summary, need, margin, str(transition), kerr, outline,
                                         meta.get("r_max_m"))
    problems += found
    return ProofCheck(verified=not problems, problems=problems, obligations=summary, statements=statements,
                      seconds=time.perf_counter() - t0, leaves=int(len(arr["value"])),
                      checker={"n_vertices": outline.n_vertices, "error_m": 2.0 * outline.chord_error + 1e-12,
                               "finer": [{"n_vertices": f.n_vertices, "error_m": 2.0 * f.chord_error + 1e-12}
                                         for f in finer]})


def check_gamma_max(d: DesignReading, outline: OwnOutline, brackets: dict, margin: float,
                    claims_hold: bool) -> tuple[list[str], dict]:
    """Claim B beyond its leaves: the ratios in use below the capped safe end, and each contact end.

    The checker's polygons are inscribed, so the true clearance at a point is
    at most their distance there: a witness whose polygon distance is at most
    the margin proves a contact; one within the polygons' error ``2 e`` of it
    confirms the contact to that resolution.  A contact end the certificate
    marks ``unsafe`` (a contact found) must be confirmed, and its witness must
    lie in the region of that ratio; one marked undecided is reported only.

    Returns
    -------
    (problems, figures)
        figures: ``largest_ratio_in_use``, and per case ``safe_end``,
        ``contact_end``, ``witness_bound_m`` (clearance at most), ``contact``
        (``proven``, ``within resolution``, ``not confirmed`` or None).
    """
    problems = []
    used = max(d.ratios())
    figs = {"largest_ratio_in_use": used, "cases": {}}
    cap = brackets.get("capped")
    if claims_hold and (cap is None or cap["touches_at_start"] or cap["bracket"][0] is None
                        or not used < cap["bracket"][0]):
        safe = None if cap is None else cap["bracket"][0]
        problems.append(f"the certificate claims B holds, but the largest amplitude ratio in use ({used:.6g}, read "
                        f"here from the wake tables) is not below the capped fan's proven-safe ratio {safe!r}")
    err = 2.0 * outline.chord_error + 1e-12
    for case, b in brackets.items():
        lo, hi = b["bracket"]
        row = {"safe_end": lo, "contact_end": hi, "witness_bound_m": None, "contact": None}
        figs["cases"][case] = row
        w = b["witness_rad"]
        if hi is None or w is None:
            continue
        regs = b_regions(d, case, float(hi))
        pt = shapely.Point(float(w[0]), float(w[1]))
        inside = any(g.buffer(1e-9).covers(pt) for _, _, g in regs)
        dist = float(polygon_distance(outline, d.offset("vertical"), [w[0]], [w[1]])[0])
        row["witness_bound_m"] = dist
        row["contact"] = ("proven" if dist <= margin else "within resolution" if dist <= margin + err + _TOL
                          else "not confirmed") if inside else "not confirmed"
        if b["witness_status"] == "unsafe" and row["contact"] == "not confirmed":
            where = "lies in no region of ratio" if not inside else "is not a contact at ratio"
            problems.append(f"{case} bracket {lo!r} to {hi!r}: the witness ({w[0]:.6f}, {w[1]:.6f}) rad {where} "
                            f"{hi!r}: the checker's clearance there is at most {dist * 1e3:.6f} mm, above the margin "
                            f"{margin * 1e3:g} mm plus its error {err * 1e3:.6f} mm")
    return problems, figs
