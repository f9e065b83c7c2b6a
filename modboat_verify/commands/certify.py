"""``modboat-verify certify [DESIGN]``: check every safety claim of the paper for a design (docs/conventions.md §5).

Exit codes: 0 every safety obligation holds, 1 one fails (or, with
``--strict``, a finding exists), 2 bad input (one line on stderr).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ._options import add_figure_options, add_margin_mm, add_quiet, add_wake_tables, check_wake_tables, progress_bar

__all__ = ["register", "run", "DEFAULT_HINT_SECONDS"]

#: seconds the hint search may take by default (the search on the paper's design finishes well within it)
DEFAULT_HINT_SECONDS = 30.0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "certify",
        help="certify a tail design: every claim of the paper checked rigorously, with margins and pictures",
        description=(
            "Check the paper's safety claims (H horizontal, V vertical, A column sign sharing, B gamma_max, "
            "D diagonal, K wake tables, X cycle changes, R reverse swimming) for a tail design and its wake tables, "
            "rigorously over the continuum of motor angles, and sweep the controller's commands over "
            "configurations. Default design: the paper's (embedded). Exit 0 when every safety obligation holds, "
            "1 when one fails (or a finding exists, with --strict), 2 on bad input."
        ),
    )
    p.add_argument("design", nargs="?", metavar="DESIGN", help="design file (TOML); default the paper's Modboat")
    add_wake_tables(p)
    p.add_argument("--alpha-from", metavar="THRUST.csv",
                   help="fit alpha(k) to thrust-stand data (as 'identify alpha') and certify the gamma(k) they imply")
    p.add_argument("--thrust-from", metavar="FIT.json",
                   help="the thrust map (slope, dead zone) fitted by 'identify thrust --out' replaces the design's")
    add_margin_mm(p)
    p.add_argument("--config", action="append", metavar="FILE_OR_NAME",
                   help="configuration to sweep (repeatable); default the paper's configurations")
    p.add_argument("--max-boats", type=int, metavar="N", help="also sweep every fixed polyomino of up to N boats")
    p.add_argument("--transition", choices=("synchronized", "equal-speed", "independent", "phase-locked"),
                   default=None,
                   help="motor model of the verdict at cycle changes (default: the design's [motors] model, "
                        "independent where it declares none); claim X is reported under every model")
    p.add_argument("--tolerance-precision-ms", type=float, default=1.0, metavar="MS",
                   help="bracket width of the timing-tolerance bisections, ms (default 1; designs with a slew rate)")
    p.add_argument("--waveform", choices=("paper", "general"), default="paper",
                   help="general: instead of the paper's claims, the admissible sets of general waveforms per pair "
                        "kind (docs/general.md): tables (JSON, with --out) and a figure of the centreline cells safe "
                        "at every phase offset, in step, at rest only, in contact at rest")
    p.add_argument("--amplitudes", type=float, nargs="+", default=None, metavar="RAD",
                   help="with --waveform general: the amplitude bounds of the tables (default 1, 2 and A_max)")
    p.add_argument("--cells", type=int, default=32, metavar="N",
                   help="with --waveform general: centreline cells per axis (default 32)")
    p.add_argument("--json", action="store_true", help="print the certificate as JSON (SI units)")
    p.add_argument("--out", metavar="DIR",
                   help="also write certificate.json, its proof (certificate.proof.npz, for check-proof), a Markdown "
                        "report and one figure per pair kind to DIR")
    p.add_argument("--name", metavar="STEM",
                   help="with --out: name the files STEM.json, STEM.proof.npz, STEM.md, STEM-collision-<kind>.<format>")
    add_figure_options(p)
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the polyomino sweep and the hints on a Dask cluster: its scheduler address, or local:N "
                        "for a LocalCluster of N workers (needs the 'cluster' extra)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes without --scheduler (default 1: this process)")
    hints = p.add_mutually_exclusive_group()
    hints.add_argument("--hints", action="store_true",
                       help="search every hint to the end, however long it takes (the same as --hints-seconds inf)")
    hints.add_argument("--no-hints", action="store_true",
                       help="do not search for hints (by default certify searches, within --hints-seconds, for the "
                            "nearest change that makes each failing or close obligation hold)")
    p.add_argument("--hints-seconds", type=float, default=DEFAULT_HINT_SECONDS, metavar="S",
                   help=f"time budget of the hint search, s (default {DEFAULT_HINT_SECONDS:g}; inf for none): hints "
                        "not found within it are reported as cut short")
    p.add_argument("--strict", action="store_true", help="exit 1 when any finding exists")
    add_quiet(p)
    p.set_defaults(func=run)


def _progress(quiet: bool, bar=None):
    """Timed phase messages on stderr, where no progress bar is drawn (a CI log)."""
    if quiet or (bar is not None and not getattr(bar, "disable", True)):
        return None
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    return say


def _tables_from_thrust(args):
    """``(gammas, alphas)`` fitted to ``--alpha-from`` (the paper's findAlpha), printed to stderr."""
    from ..identification.identify import fit_alpha
    from ..identification.logs import read_thrust_csv
    from .identify import alpha_table_lines

    if args.gamma is not None or args.alpha is not None:
        raise ValueError("--alpha-from replaces --alpha and --gamma; give one or the other")
    fit = fit_alpha(read_thrust_csv(args.alpha_from))
    alphas, gammas, notes = fit.design_tables()
    if not args.quiet:
        print(f"wake tables fitted to {args.alpha_from} ({fit.rows} rows):", file=sys.stderr)
        for line in alpha_table_lines(fit) + notes:
            print("  " + line, file=sys.stderr)
    return list(gammas), list(alphas)


def run(args) -> int:
    import math

    from ..errors import DesignError
    from ..model.design import TailDesign
    from ..proof.certification import certify

    design = None
    if args.design is not None:
        path = Path(args.design)
        if not path.is_file():
            raise DesignError(f"design file {args.design!r} does not exist")
        design = TailDesign.from_toml(path)
    if args.thrust_from is not None:
        from .identify import design_with_thrust

        design = design_with_thrust(design, args.thrust_from)
    m = args.margin_mm
    if not (math.isfinite(m) and m >= 0):
        raise ValueError(f"--margin-mm={m!r} must be a finite length >= 0 (mm)")
    if args.waveform == "general":
        return _run_general(args, design)
    hs = args.hints_seconds
    if not hs >= 0:  # inf allowed: no budget
        raise ValueError(f"--hints-seconds={hs!r} must be a time budget >= 0 (s), or inf for none")
    hint_seconds = None if args.hints or math.isinf(hs) else float(hs)
    gammas, alphas = check_wake_tables(args.gamma, args.alpha)
    if args.alpha_from is not None:
        gammas, alphas = _tables_from_thrust(args)
    bar = progress_bar(desc="certify", unit="step", quiet=args.quiet)

    def on_step(done, total):
        if bar.total != total:
            bar.total = total
        bar.update(done - bar.n)

    from ..proof.executor import make_executor

    executor = make_executor(args.scheduler, args.workers if args.workers is not None else 1)
    try:
        cert = certify(
            design,
            gammas=gammas,
            alphas=alphas,
            margin=m / 1000.0,
            configurations=args.config,
            max_boats=args.max_boats,
            transition=args.transition,
            tolerance_precision_s=args.tolerance_precision_ms / 1000.0,
            progress=_progress(args.quiet, bar),
            on_step=on_step,
            hints=not args.no_hints,
            hint_seconds=hint_seconds,
            executor=executor,
        )
    finally:
        bar.close()
        executor.close()
    if args.out:
        from ..proof.report import write_report

        written = write_report(cert, args.out, stem=args.name, fmt=args.fig_format, dpi=args.dpi)
        from ..proof.evidence import write_proof

        written.append(write_proof(cert, args.out, stem=args.name, progress=_progress(args.quiet)))
        if not args.quiet:
            print(f"wrote {len(written)} files to {args.out}", file=sys.stderr)
    if args.json:
        print(cert.to_json())
    else:
        print(cert.summary())
    if not cert.safe:
        return 1
    if args.strict and cert.findings:
        return 1
    return 0


def _run_general(args, design) -> int:
    """``certify --waveform general``: the admissible-set tables and their figure (docs/general.md)."""
    import json

    from ..model.design import TailDesign
    from ..proof.admissible import ADMISSIBLE_CLASSES, admissible_figure, admissible_sets

    d = design if design is not None else TailDesign.modboat()
    amps = args.amplitudes if args.amplitudes else [1.0, 2.0, d.amplitude_max]
    from ..kernel.checker import diagonal_bound

    kinds = ["vertical", "horizontal"]
    if not diagonal_bound(d, margin=args.margin_mm * 1e-3)["holds"]:  # else the disc bound settles every cell
        kinds += ["diagonal-right", "diagonal-left"]
    tables = []
    for kind in kinds:
        for a in amps:
            tables.append(admissible_sets(d, kind, a, n=args.cells, margin=args.margin_mm * 1e-3))
    rows = [{"kind": t.kind, "amplitude_rad": t.amplitude_rad, **t.counts()} for t in tables]
    if args.json:
        print(json.dumps({"margin_m": args.margin_mm * 1e-3, "cells_per_axis": args.cells, "counts": rows}))
    else:
        print(f"admissible sets of general waveforms, {args.cells} x {args.cells} centreline cells, "
              f"margin {args.margin_mm:g} mm (cells per class)")
        print("kind        A (rad)  " + "  ".join(f"{c:>15s}" for c in ADMISSIBLE_CLASSES))
        for r in rows:
            print(f"{r['kind']:11s} {r['amplitude_rad']:7.3f}  " + "  ".join(f"{r[c]:15d}" for c in ADMISSIBLE_CLASSES))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for t in tables:
            (out / f"admissible-{t.kind}-A{t.amplitude_rad:g}.json").write_text(t.to_json() + "\n")
        admissible_figure(tables, out / "admissible.png")
        print(f"wrote {len(tables) + 1} files to {out}", file=sys.stderr)
    return 0
