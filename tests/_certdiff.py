"""Where two certificates differ, as the committed-certificate test and ``.ci/certificate-diff`` judge it.

Region polygons (every ``vertices_rad``) are compared as sets: the convex
hulls of the two vertex lists agree when their Hausdorff distance is at most
``POLYGON_TOL_RAD`` (vertex order, start and count do not matter), computed
with shapely from the vertices alone.  Other floats agree within
``REL_TOL`` / ``ABS_TOL`` (the kernel reproduces to about 1e-11 m), everything
else must be equal.  Timings are left out.  Each difference names the
obligation (its ``id``) and the JSON path.

With both proof files beside the certificates (``STEM.proof.npz``) their
region rows are compared too: obligation, pair, label, polygon and whether
the leaves closed (leaf counts are the search's business, not the claim's).

Command line::

    python tests/_certdiff.py A.json B.json [--max N]

exits 0 when they agree, 1 when they differ (the first N differences, one a
line), 2 when a file cannot be read.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import shapely

#: rad: two region polygons are the same set when their Hausdorff distance is at most this
POLYGON_TOL_RAD = 1e-9
#: floats other than polygon vertices agree within these (math.isclose)
REL_TOL = 1e-9
ABS_TOL = 1e-10
#: keys whose values are times, not results
TIMING_KEYS = ("timings_s", "seconds")

__all__ = ["POLYGON_TOL_RAD", "strip_timings", "polygon_distance", "differences", "proof_differences",
           "compare_files", "main"]


def strip_timings(obj):
    """``obj`` without the keys of ``TIMING_KEYS``, at any depth."""
    if isinstance(obj, dict):
        return {k: strip_timings(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [strip_timings(v) for v in obj]
    return obj


def _points(v) -> np.ndarray | None:
    try:
        p = np.asarray(v, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        return None
    return p if len(p) and np.all(np.isfinite(p)) else None


def polygon_distance(a, b) -> float:
    """Hausdorff distance (rad) between the convex hulls of two vertex lists; ``inf`` if one is not a point list.

    For convex sets the farthest point of one from the other is one of its
    vertices, so the distance is the larger of the two vertex-to-hull maxima.
    """
    if a == [] and b == []:
        return 0.0
    pa, pb = _points(a), _points(b)
    if pa is None or pb is None:
        return math.inf
    if pa.shape == pb.shape and np.array_equal(pa, pb):
        return 0.0
    ga = shapely.multipoints(pa).convex_hull
    gb = shapely.multipoints(pb).convex_hull
    return float(max(shapely.distance(shapely.points(pa), gb).max(), shapely.distance(shapely.points(pb), ga).max()))


def _floats_differ(a: float, b: float) -> bool:
    return not math.isclose(a, b, rel_tol=REL_TOL, abs_tol=ABS_TOL)


#: where a certificate names the point of a least clearance; two runs may pick either of two tied points
WITNESS_KEYS = ("witness_rad", "witness")


def _same_least(a: dict, b: dict, key: str) -> bool:
    """Whether the least clearance the witness attains is the same in both (then any witness of it will do)."""
    if key == "witness_rad":
        x, y = a.get("least_found_m"), b.get("least_found_m")
    else:
        wa, wb = a.get(key), b.get(key)
        x = wa.get("clearance_m") if isinstance(wa, dict) else None
        y = wb.get("clearance_m") if isinstance(wb, dict) else None
    return (isinstance(x, float) and isinstance(y, float) and not _floats_differ(x, y)
            and isinstance(a.get(key), (list, dict)) and isinstance(b.get(key), (list, dict)))


def differences(a, b, path: str = "", obligation: str | None = None) -> Iterator[str]:
    """Where two JSON values differ, one message a difference: ``obligation ID: PATH: what``."""
    where = f"obligation {obligation}: {path}" if obligation else (path or "/")
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            sub = f"{path}/{k}"
            if k not in a or k not in b:
                yield f"{where}/{k}: missing in the {'first' if k not in a else 'second'}"
            elif k == "vertices_rad":
                d = polygon_distance(a[k], b[k])
                if not d <= POLYGON_TOL_RAD:
                    yield (f"{'obligation ' + obligation + ': ' if obligation else ''}{sub}: polygons differ by "
                           f"{d:.3g} rad (Hausdorff; tolerance {POLYGON_TOL_RAD:g}): {a[k]!r} vs {b[k]!r}")
            elif k in WITNESS_KEYS and _same_least(a, b, k):
                continue  # a tie: another point attaining the same least clearance (a mirror image, say)
            elif k == "obligations" and path == "" and isinstance(a[k], list) and isinstance(b[k], list):
                yield from _obligations(a[k], b[k])
            else:
                yield from differences(a[k], b[k], sub, obligation)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{where}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            yield from differences(x, y, f"{path}[{i}]", obligation)
    elif isinstance(a, float) and isinstance(b, float):
        if _floats_differ(a, b):
            yield f"{where}: {a!r} vs {b!r}"
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool) \
            and not isinstance(b, bool) and (isinstance(a, float) or isinstance(b, float)):
        if _floats_differ(float(a), float(b)):  # 0 and 0.0 agree; two ints must be equal (below)
            yield f"{where}: {a!r} vs {b!r}"
    elif a != b:
        yield f"{where}: {a!r} vs {b!r}"


def _obligations(a: list, b: list) -> Iterator[str]:
    ids_a = [o.get("id") if isinstance(o, dict) else None for o in a]
    ids_b = [o.get("id") if isinstance(o, dict) else None for o in b]
    if ids_a != ids_b:
        yield f"/obligations: ids {ids_a} vs {ids_b}"
    for i, (x, y) in enumerate(zip(a, b)):
        oid = x.get("id") if isinstance(x, dict) else None
        yield from differences(x, y, f"/obligations[{i}]", str(oid) if oid is not None else f"#{i}")


def _proof_meta(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return json.loads(str(z["meta"]))


def proof_differences(pa, pb) -> Iterator[str]:
    """Where two proof files' region rows and obligation statuses differ (leaf counts left out)."""
    ma, mb = _proof_meta(Path(pa)), _proof_meta(Path(pb))
    sa = {k: v.get("status") for k, v in ma.get("obligations", {}).items()}
    sb = {k: v.get("status") for k, v in mb.get("obligations", {}).items()}
    if sa != sb:
        yield f"proof: obligation statuses {sa} vs {sb}"
    ra, rb = ma.get("regions", []), mb.get("regions", [])
    if len(ra) != len(rb):
        yield f"proof: {len(ra)} vs {len(rb)} regions"
    for i, (x, y) in enumerate(zip(ra, rb)):
        oid = x.get("obligation")
        for k in ("obligation", "pair", "label", "closed"):
            if x.get(k) != y.get(k):
                yield f"obligation {oid}: proof /regions[{i}]/{k}: {x.get(k)!r} vs {y.get(k)!r}"
        d = polygon_distance(x.get("vertices_rad"), y.get("vertices_rad"))
        if not d <= POLYGON_TOL_RAD:
            yield (f"obligation {oid}: proof /regions[{i}]/vertices_rad ({x.get('label')}): polygons differ by "
                   f"{d:.3g} rad")


def _proof_of(cert: Path) -> Path:
    name = cert.name[:-5] if cert.name.endswith(".json") else cert.name
    return cert.with_name(name + ".proof.npz")


def compare_files(a, b, *, proofs: bool = True) -> list[str]:
    """Differences between two certificate files (timings left out), and their proof files when both exist."""
    pa, pb = Path(a), Path(b)
    ca = strip_timings(json.loads(pa.read_text(encoding="utf-8")))
    cb = strip_timings(json.loads(pb.read_text(encoding="utf-8")))
    out = list(differences(ca, cb))
    if proofs and _proof_of(pa).is_file() and _proof_of(pb).is_file():
        out += list(proof_differences(_proof_of(pa), _proof_of(pb)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python tests/_certdiff.py", description="Compare two certificates: polygons "
                                 "as sets, other numbers as the tests do.")
    ap.add_argument("a", help="certificate JSON (e.g. the committed one)")
    ap.add_argument("b", help="certificate JSON (e.g. a fresh one)")
    ap.add_argument("--max", type=int, default=20, help="differences to print (default 20)")
    ap.add_argument("--no-proofs", action="store_true", help="leave the proof files beside them out")
    args = ap.parse_args(argv)
    try:
        diffs = compare_files(args.a, args.b, proofs=not args.no_proofs)
    except (OSError, ValueError, KeyError) as exc:
        print(f"certdiff: cannot read: {exc}", file=sys.stderr)
        return 2
    if not diffs:
        print(f"certdiff: {args.a} and {args.b} agree (polygons within {POLYGON_TOL_RAD:g} rad)")
        return 0
    print(f"certdiff: {len(diffs)} differences between {args.a} and {args.b}; first:", file=sys.stderr)
    for d in diffs[: max(1, args.max)]:
        print(f"  {d}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
