"""``modboat-verify map | clearance | bench``: the tail-geometry kernel on the command line.

- ``map [DESIGN] --pair P --n N --out DIR``: the collision-space figure (PNG),
  the grid (NPZ) and a short summary of one neighbour pair's clearance over
  all motor angles.
- ``clearance [DESIGN] --pair P --phi A B``: one signed clearance, in mm.
- ``bench``: the kernel benchmark (:mod:`modboat_verify.kernel.benchmark`).

Angles are read and printed in rad, or in degrees with ``--deg``; lengths
print in mm; files and JSON hold SI values with the unit in every key.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from ._options import add_figure_options, add_margin_mm, check_angles

__all__ = ["register", "run_map", "run_clearance", "run_bench", "load_design", "contact_arc", "plot_map"]

_PAIR_ROLES = {
    "vertical": ("front boat", "rear boat"),
    "horizontal": ("left boat", "right boat"),
    "diagonal-right": ("front-left boat", "rear-right boat"),
    "diagonal-left": ("front-right boat", "rear-left boat"),
}
_PAIR_HELP = (
    "neighbour pair, named by the first boat's view of the second (docs/conventions.md §3): vertical (front, rear), "
    "horizontal (left, right), diagonal-right (front-left, rear-right), diagonal-left (front-right, rear-left); "
    "default vertical"
)
_DESIGN_HELP = "tail design file (TOML, e.g. geometry/modboat.toml); default the paper's Modboat"


def register(subparsers) -> None:
    """Add the ``map``, ``clearance`` and ``bench`` commands to the CLI's sub-parsers."""
    p = subparsers.add_parser(
        "map",
        help="collision-space map of a neighbour pair: PNG, NPZ grid and a summary",
        description=(
            "Compute the signed clearance of a neighbour pair over an N x N grid of motor angles "
            "(phi_a, phi_b) in (-pi, pi]^2 and write DIR/map-<design>-<pair>.png (axes in rad, or degrees with "
            "--deg; contact region in red, colour bar in mm) and DIR/map-<design>-<pair>.npz (phi_rad, "
            "clearance_m[i, j] at phi_a = phi_rad[i], phi_b = phi_rad[j], margin_m). Prints the fraction of the "
            "grid in contact (clearance <= margin), the extent of the contact region and the least clearance "
            "in mm. Motor angle 0 points the tail tip rearward, pi forward (docs/conventions.md §2)."
        ),
    )
    p.add_argument("design", nargs="?", metavar="DESIGN", help=_DESIGN_HELP)
    p.add_argument("--pair", default="vertical", metavar="P", help=_PAIR_HELP)
    p.add_argument("--n", type=int, default=512, metavar="N", help="grid points per axis, 2..8192 (default 512)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG and NPZ (created if missing)")
    add_margin_mm(p, what="contact means clearance <= this")
    p.add_argument("--deg", action="store_true", help="label the axes and print angles in degrees (default rad)")
    add_figure_options(p)
    p.add_argument("--no-overlay", action="store_true", help="do not outline the admissible operating set")
    p.add_argument("--json", action="store_true", help="print the summary as JSON (SI units, unit in every key)")
    p.set_defaults(func=run_map)

    c = subparsers.add_parser(
        "clearance",
        help="signed clearance of a neighbour pair at two motor angles, in mm",
        description=(
            "Print the signed clearance (mm) between the bottom bodies of a neighbour pair at motor angles "
            "phi_a (first boat) and phi_b (second boat): the distance between the outlines when apart, minus a "
            "penetration depth when they overlap. Angles in rad, or degrees with --deg; 0 points the tail tip "
            "rearward, pi forward, positive turns counter-clockwise seen from above (docs/conventions.md §2)."
        ),
    )
    c.add_argument("design", nargs="?", metavar="DESIGN", help=_DESIGN_HELP)
    c.add_argument("--pair", default="vertical", metavar="P", help=_PAIR_HELP)
    c.add_argument(
        "--phi", nargs=2, type=float, required=True, metavar=("A", "B"),
        help="motor angles of the first and second boat (rad, or degrees with --deg)",
    )
    c.add_argument("--deg", action="store_true", help="--phi is in degrees")
    c.add_argument("--json", action="store_true", help="print JSON (SI units, unit in every key)")
    c.set_defaults(func=run_clearance)

    b = subparsers.add_parser(
        "bench",
        help="kernel benchmark: clearance and collides per pair against shapely, a 1024^2 map, cold start",
        description=(
            "Time, on the same uniformly random motor angles: batched signed_clearance and collides (us per "
            "pair), the shapely baseline (720-vertex polygons, vectorised distance + intersects, us per pair), "
            "their ratios, a warm 1024 x 1024 collision map (s), and a fresh process's import and first call "
            "(s, and whether it recompiled the kernels). Figures are printed, never asserted."
        ),
    )
    b.add_argument("--pairs", type=int, default=200_000, metavar="N", help="random pairs for the kernel (default 200000)")
    b.add_argument(
        "--baseline-pairs", type=int, default=2_000, metavar="M",
        help="of those, how many the slow shapely baseline runs on (default 2000)",
    )
    b.add_argument("--seed", type=int, default=0, help="seed of the random angles (default 0)")
    b.add_argument("--map-n", type=int, default=1024, metavar="N", help="grid size of the timed map (default 1024)")
    b.add_argument("--no-fresh-process", action="store_true", help="skip the fresh-process cold-start check")
    b.add_argument("--json", action="store_true", help="print JSON (times in the unit each key names)")
    b.set_defaults(func=run_bench)


def load_design(path):
    """The design from a file, or the paper's design when ``path`` is None (DesignError on a bad file)."""
    from ..model.design import TailDesign

    return TailDesign.modboat() if path is None else TailDesign.from_toml(path)


def _check_pair(pair: str) -> str:
    from ..kernel.clearance import PAIRS

    if pair not in PAIRS:
        raise ValueError(f"--pair={pair!r} is unknown; use one of {', '.join(PAIRS)}")
    return pair


def contact_arc(mask: np.ndarray, phi: np.ndarray):
    """Smallest circular arc of grid angles covering the ``True`` entries of ``mask``.

    Parameters
    ----------
    mask : ndarray (n,) of bool
        Which grid angles are in contact (the projection of the contact region on one axis).
    phi : ndarray (n,), rad
        The evenly spaced periodic grid (``phi[k] = -pi + 2 pi (k + 1) / n``).

    Returns
    -------
    (float, float) or None, rad
        ``(start, end)`` with ``start`` in (-pi, pi] and ``start <= end < start + 2 pi``:
        the arc runs counter-clockwise from ``start`` to ``end`` (``end`` may exceed pi
        when the arc wraps).  None when nothing is in contact.

    Examples
    --------
    >>> phi = -math.pi + 2 * math.pi * np.arange(1, 9) / 8
    >>> [round(math.degrees(v)) for v in contact_arc(np.isin(np.arange(8), [0, 6, 7]), phi)]
    [135, 225]
    """
    mask = np.asarray(mask, dtype=bool)
    n = mask.size
    if not mask.any():
        return None
    h = 2.0 * math.pi / n
    if mask.all():
        return (float(phi[0]), float(phi[0] + (n - 1) * h))
    idx = np.nonzero(mask)[0]
    # the arc is the complement of the longest run of non-contact, found between consecutive contact indices
    gaps = np.diff(np.concatenate([idx, [idx[0] + n]]))
    g = int(np.argmax(gaps))
    start = idx[(g + 1) % len(idx)]
    end = idx[g]
    width = ((end - start) % n) * h
    s = float(phi[start])
    return (s, s + width)


def _fmt_angle(v: float, deg: bool) -> str:
    return f"{math.degrees(v):.1f} deg" if deg else f"{v:.4f} rad"


def _fmt_arc(arc, deg: bool) -> str:
    if arc is None:
        return "no contact"
    s, e = arc
    wrap = " (across +-180 deg)" if e > math.pi + 1e-12 and deg else (" (across +-pi)" if e > math.pi + 1e-12 else "")
    return f"[{_fmt_angle(s, deg)}, {_fmt_angle(e, deg)}]{wrap}"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text) or "design"


def plot_map(cmap, path, *, deg: bool = False, fmt: str | None = None, dpi: int = 150, overlay: bool = True) -> Path:
    """Write the collision-space figure of a :class:`~modboat_verify.kernel.clearance.CollisionMap`.

    Clearance above the margin is shaded green (colour bar in mm), the
    contact region (clearance <= margin) is solid red with a black outline,
    and the pair's admissible operating set (every angle pair the paper's
    controller can command) is outlined.  Both axes show ``[-pi, 2 pi)``, the
    window of the certificate's figures (:mod:`modboat_verify.proof.figures`).
    ``fmt`` is png, svg or pdf (default: the suffix of ``path``); returns the
    file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from ..proof.figures import draw_admissible, empty_reason, save_figure, tile

    phi = cmap.phi
    n = len(phi)
    h = 2.0 * math.pi / n
    xa, clear = tile(cmap.clearance, phi)
    ya = xa
    grid_mm = 1e3 * clear
    hit = clear <= cmap.margin
    scale = (180.0 / math.pi) if deg else 1.0
    unit = "deg" if deg else "rad"
    extent = [scale * (xa[0] - h / 2), scale * (xa[-1] + h / 2), scale * (ya[0] - h / 2), scale * (ya[-1] + h / 2)]

    fig, ax = plt.subplots(figsize=(8.2, 6.6))
    apart = np.ma.masked_where(hit.T, grid_mm.T)
    im = ax.imshow(apart, origin="lower", extent=extent, cmap="Greens", aspect="equal", interpolation="nearest")
    ax.imshow(
        np.ma.masked_where(~hit.T, np.ones_like(grid_mm.T)), origin="lower", extent=extent,
        cmap=ListedColormap(["#d62728"]), aspect="equal", interpolation="nearest", vmin=0, vmax=1,
    )
    if hit.any() and not hit.all():
        ax.contour(scale * xa, scale * ya, grid_mm.T, levels=[1e3 * cmap.margin], colors="black", linewidths=0.8)
    bar = fig.colorbar(im, ax=ax, shrink=0.85)
    bar.set_label("clearance where apart [mm]")
    roles = _PAIR_ROLES.get(cmap.pair, ("boat a", "boat b"))
    ax.set_xlabel(f"phi_a, {roles[0]} motor angle [{unit}]")
    ax.set_ylabel(f"phi_b, {roles[1]} motor angle [{unit}]")
    if deg:
        for setter, v in ((ax.set_xticks, xa), (ax.set_yticks, ya)):
            start = 90.0 * math.ceil(scale * (v[0] - h / 2) / 90.0)
            setter(np.arange(start, scale * (v[-1] + h / 2) + 1e-9, 90.0))
    handles = [Patch(color="#d62728", label=f"contact (clearance <= {1e3 * cmap.margin:g} mm)")]
    if overlay and cmap.pair in _PAIR_ROLES:
        draw_admissible(ax, cmap.design, cmap.pair, scale=scale)
        h_lines, _ = ax.get_legend_handles_labels()
        handles += h_lines
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    why = empty_reason(cmap.design, cmap.pair, float(np.min(cmap.clearance)), cmap.margin)
    ax.set_title(
        f"{cmap.design.name}: {cmap.pair} pair, {100 * cmap.fraction_in_contact:.1f} % in contact, margin "
        f"{1e3 * cmap.margin:g} mm; angles in {unit}, clearance in mm\n"
        + (why if why else "(angle 0: tail tip rearward; pi: forward)"),
        fontsize=9,
    )
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.9)
    fig.tight_layout()
    out = save_figure(fig, path, fmt=fmt, dpi=dpi)
    plt.close(fig)
    return out


def _map_summary(cmap, png: Path, npz: Path) -> dict:
    phi = cmap.phi
    contact = cmap.contact
    c = cmap.clearance
    i, j = np.unravel_index(int(np.argmin(c)), c.shape)
    arc_a = contact_arc(contact.any(axis=1), phi)
    arc_b = contact_arc(contact.any(axis=0), phi)
    return {
        "design": cmap.design.name,
        "design_sha256": cmap.design.content_hash(),
        "pair": cmap.pair,
        "n": int(len(phi)),
        "margin_m": cmap.margin,
        "fraction_in_contact": cmap.fraction_in_contact,
        "contact_arc_phi_a_rad": list(arc_a) if arc_a else None,
        "contact_arc_phi_b_rad": list(arc_b) if arc_b else None,
        "min_clearance_m": float(c[i, j]),
        "min_at_rad": [float(phi[i]), float(phi[j])],
        "max_clearance_m": float(c.max()),
        "png": str(png),
        "npz": str(npz),
    }


def run_map(args) -> int:
    """``modboat-verify map``: write the PNG and NPZ, print the summary; exit 0."""
    from ..kernel.clearance import collision_map

    design = load_design(args.design)
    pair = _check_pair(args.pair)
    if not math.isfinite(args.margin_mm) or args.margin_mm < 0:
        raise ValueError(f"--margin-mm={args.margin_mm!r} must be a finite length >= 0 in mm")
    if not 2 <= args.n <= 8192:
        raise ValueError(f"--n={args.n!r} must be an integer in [2, 8192]")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out={str(out)!r} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    cmap = collision_map(design, pair, n=args.n, margin=args.margin_mm / 1e3)
    stem = f"map-{_slug(design.name)}-{pair}"
    png = out / f"{stem}.{args.fig_format}"
    npz = out / f"{stem}.npz"
    np.savez_compressed(
        npz,
        phi_rad=cmap.phi,
        clearance_m=cmap.clearance,
        margin_m=np.float64(cmap.margin),
        pair=np.str_(pair),
        design=np.str_(design.name),
        design_sha256=np.str_(design.content_hash()),
    )
    png = plot_map(cmap, png, deg=args.deg, fmt=args.fig_format, dpi=args.dpi, overlay=not args.no_overlay)
    s = _map_summary(cmap, png, npz)
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    a = s["contact_arc_phi_a_rad"]
    b = s["contact_arc_phi_b_rad"]
    print(f"{design.name}, {pair} pair, {s['n']} x {s['n']} grid, margin {1e3 * cmap.margin:g} mm")
    print(f"  in contact: {100 * s['fraction_in_contact']:.2f} % of the grid")
    print(f"  contact extent: phi_a {_fmt_arc(a, args.deg)}, phi_b {_fmt_arc(b, args.deg)}")
    print(
        f"  least clearance: {1e3 * s['min_clearance_m']:.3f} mm at (phi_a, phi_b) = "
        f"({_fmt_angle(s['min_at_rad'][0], args.deg)}, {_fmt_angle(s['min_at_rad'][1], args.deg)})"
    )
    print(f"  wrote {png} and {npz}")
    return 0


def run_clearance(args) -> int:
    """``modboat-verify clearance``: print one signed clearance in mm; exit 0."""
    from ..kernel.clearance import kernel_error_bound, signed_clearance

    design = load_design(args.design)
    pair = _check_pair(args.pair)
    pa, pb = check_angles(args.phi, option="--phi", deg=args.deg, names=("A", "B"))
    c = signed_clearance(design, pair, pa, pb)
    if args.json:
        print(json.dumps({
            "design": design.name,
            "pair": pair,
            "phi_a_rad": pa,
            "phi_b_rad": pb,
            "clearance_m": c,
            "in_contact": c <= 0.0,
            "kernel_error_bound_m": kernel_error_bound(design),
        }, indent=2))
    else:
        print(f"{1e3 * c:.4f} mm")
    return 0


def run_bench(args) -> int:
    """``modboat-verify bench``: run :func:`~modboat_verify.kernel.benchmark.kernel_benchmark`; exit 0."""
    from ..kernel.benchmark import format_kernel_benchmark, kernel_benchmark

    if args.pairs < 1:
        raise ValueError(f"--pairs={args.pairs!r} must be >= 1")
    if args.baseline_pairs < 1:
        raise ValueError(f"--baseline-pairs={args.baseline_pairs!r} must be >= 1")
    if not 2 <= args.map_n <= 8192:
        raise ValueError(f"--map-n={args.map_n!r} must be an integer in [2, 8192]")
    r = kernel_benchmark(
        args.pairs, seed=args.seed, baseline_pairs=args.baseline_pairs, map_n=args.map_n,
        fresh_process=not args.no_fresh_process,
    )
    print(json.dumps(r, indent=2) if args.json else format_kernel_benchmark(r))
    return 0
