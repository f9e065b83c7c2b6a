"""``modboat-verify sweep [DESIGN] --vary NAME=lo:hi:n [--vary ...] --out DIR``: design-space sweeps.

Exit codes: 0 the sweep finished (whatever the verdicts), 2 bad input (one
line on stderr), 130 interrupted (finished points stay in DIR; run the same
command again to continue).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ._options import add_dpi, add_margin_mm, add_wake_tables, check_wake_tables

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="sweep design or table parameters: a map of which designs are safe, and the safe boundary",
        description=(
            "Check the rigorous obligations (default H V D X) at every point of a grid of one or two design or "
            "table parameters: r_p (m), theta_w (rad), r_t (m), A_max (rad), knot[i].r (m), knot[i].delta (rad), "
            "gamma(k), alpha(k), margin_mm (mm). Each point is a proof for that one design (safe, unsafe with a "
            "witness, or undecided within its evaluation budget). A 2-D sweep writes "
            "DIR/map.png (verdict, least margin, safe boundary); a 1-D sweep bisects each change of verdict to "
            "--boundary-tol. Finished points are kept in DIR: run the same command again to resume. "
            "Example: modboat-verify sweep --vary r_p=0.010:0.025:16 --vary theta_w=0.3:1.2:16 --out map/"
        ),
    )
    p.add_argument("design", nargs="?", metavar="DESIGN", help="design file (TOML); default the paper's Modboat")
    p.add_argument("--vary", action="append", required=True, metavar="NAME=lo:hi:n",
                   help="a parameter and its grid (SI units; margin_mm in mm); once or twice")
    add_wake_tables(p, base=True)
    add_margin_mm(p)
    p.add_argument("--obligations", default="H,V,D,X", metavar="IDS",
                   help="obligations checked at each point, from H V D X B (default H,V,D,X)")
    p.add_argument("--transition", choices=("synchronized", "equal-speed", "independent", "phase-locked"),
                   default=None,
                   help="motor model of claim X at cycle changes (default: the design's [motors] model, as for "
                        "certify)")
    p.add_argument("--tol-mm", type=float, default=0.1, metavar="T",
                   help="region-check tolerance, mm: how far a reported bound may sit below the least clearance "
                        "(default 0.1; verdicts are exact against the margin)")
    p.add_argument("--max-evaluations", type=int, default=None, metavar="N",
                   help="budget of kernel evaluations per point (default 4,000,000, about 10-25 s of one core): a "
                        "point that spends it before every obligation is proved or refuted is 'undecided', never "
                        "'safe'")
    p.add_argument("--boundary-tol", type=float, metavar="TOL",
                   help="1-D sweeps: bisection tolerance of the boundary in the parameter's unit "
                        "(default 1e-5 m, 1e-4 rad, 1e-4 for gamma/alpha, 0.01 mm)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for points, results.json and the map")
    p.add_argument("--format", default="png", metavar="FMT",
                   help="figure formats, comma-separated from png, svg, pdf (default png)")
    add_dpi(p)
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster: its scheduler address (tcp://host:8786), or local:N for a "
                        "LocalCluster of N workers (needs the 'cluster' extra)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes without --scheduler (default: one per CPU; 1 runs in this process)")
    p.add_argument("--fresh", action="store_true", help="discard points stored in DIR and start over")
    p.add_argument("--json", action="store_true", help="print the results as JSON (SI units)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import DesignError
    from ..model.design import TailDesign
    from ..proof.executor import make_executor
    from ..design_tools.sweep import parse_axis, run_sweep
    from ..design_tools.sweep_point import POINT_EVALUATIONS
    from ..design_tools.sweep_map import FIGURE_FORMATS, sweep_figure

    design = TailDesign.modboat()
    if args.design is not None:
        path = Path(args.design)
        if not path.is_file():
            raise DesignError(f"design file {args.design!r} does not exist")
        design = TailDesign.from_toml(path)
    wake = {}
    gammas, alphas = check_wake_tables(args.gamma, args.alpha)
    for key, vals in (("gamma", gammas), ("alpha", alphas)):
        if vals is not None:
            wake[key] = list(vals)
    if wake:
        design = design.replace(wake=wake)
    m = args.margin_mm
    if not (math.isfinite(m) and m >= 0):
        raise ValueError(f"--margin-mm={m!r} must be a finite length >= 0 (mm)")
    t = args.tol_mm
    if not (math.isfinite(t) and 0 < t < 1000):
        raise ValueError(f"--tol-mm={t!r} must be a length in (0, 1000) mm")
    if len(args.vary) > 2:
        raise ValueError(f"--vary given {len(args.vary)} times; a sweep varies one or two parameters")
    axes = [parse_axis(v) for v in args.vary]
    formats = [f.strip().lower() for f in args.format.split(",") if f.strip()]
    bad = [f for f in formats if f not in FIGURE_FORMATS]
    if bad or not formats:
        raise ValueError(f"--format={args.format!r}: choose from {', '.join(FIGURE_FORMATS)}")
    out = Path(args.out)
    with make_executor(args.scheduler, args.workers) as ex:
        if not args.quiet:
            print(f"sweep: {' x '.join(f'{a.parameter} ({a.n})' for a in axes)} on {ex.name}; points kept in {out}",
                  file=sys.stderr, flush=True)
        res = run_sweep(design, axes, margin=m / 1000.0, obligations=args.obligations, tol=t / 1000.0,
                        transition=args.transition, boundary_tol=args.boundary_tol, out=out, executor=ex,
                        progress=not args.quiet and "points", fresh=args.fresh,
                        max_evaluations=POINT_EVALUATIONS if args.max_evaluations is None else args.max_evaluations)
    (out / "results.json").write_text(res.to_json(), encoding="utf-8")
    if res.points and all(p["verdict"] == "invalid" for p in res.points):
        # nothing to draw: every value makes an inadmissible design, which is an input error, not a map
        print(res.summary(), file=sys.stderr)
        raise DesignError("no point of the sweep is an admissible design (the reason is above): choose values "
                          "within the admissible range (docs/tail.md)")
    written = sweep_figure(res, out / ("map" if len(axes) == 2 else "profile"), formats=formats, dpi=args.dpi)
    if args.json:
        print(res.to_json())
    else:
        print(res.summary())
        if res.reused:
            print(f"  ({res.reused} points read back from {out})")
        print(f"  wrote {out / 'results.json'}, " + ", ".join(str(p) for p in written))
    return 0
