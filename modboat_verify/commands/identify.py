"""``modboat-verify identify``: drag from impulse logs, wake proportions from a thrust stand, simulated impulses.

``identify drag LOG.csv --config NAME``
    The paper's impulse-response fit of ``C_L`` (a push) or ``C_R`` (a twist).
``identify alpha THRUST.csv``
    The paper's findAlpha: ``alpha(k)`` and the ``gamma(k)`` they imply.
``identify impulse NAME --out LOG.csv``
    A simulated impulse test written in the motion-capture format.
``identify calibrate``
    Fit the simulator's unknowns to the paper's tables (see ``docs/identify.md``).
"""

from __future__ import annotations

import json
import math
import sys

__all__ = ["register", "run_drag", "run_alpha", "run_impulse", "run_calibrate", "alpha_table_lines"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "identify",
        help="identify drag (impulse logs) and wake proportions (thrust stand); calibrate the simulator",
        description="The paper's identification procedures on a lab's own measurements.",
    )
    sub = p.add_subparsers(dest="identify_command", metavar="WHAT")

    d = sub.add_parser(
        "drag",
        help="fit C_L (a push) or C_R (a twist) to impulse responses by nonlinear least squares",
        description=(
            "Read motion-capture logs (CSV with header t_s,x_m,y_m,yaw_rad, world frame, one rigid raft; extra "
            "columns are ignored, '#' lines are comments) of a raft coasting after a push or a twist, and fit the "
            "quadratic drag model m dv/dt = -C |v| v to the tracked positions (several logs share C). Prints the "
            "coefficient with its confidence interval (Jacobian covariance, Student's t) next to the controller's "
            "projection rule."
        ),
    )
    d.add_argument("logs", nargs="+", metavar="LOG.csv")
    d.add_argument("--config", required=True, metavar="NAME", help="the raft's configuration (file or embedded name)")
    d.add_argument("--design", metavar="D", help="design file (TOML) for mass, inertia, drag tables")
    d.add_argument("--motion", choices=("auto", "surge", "yaw"), default="auto",
                   help="push (C_L) or twist (C_R); auto: whichever the raft did more of")
    d.add_argument("--start-s", type=float, metavar="T", help="fit from this time (s); default the largest speed")
    d.add_argument("--end-s", type=float, metavar="T", help="fit up to this time (s); default the end of the log")
    d.add_argument("--confidence", type=float, default=0.95, help="interval confidence (default 0.95)")
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=run_drag)

    a = sub.add_parser(
        "alpha",
        help="the paper's findAlpha: wake proportions alpha(k) and factors gamma(k) from thrust-stand data",
        description=(
            "Read a thrust-stand table (CSV with header case,amplitude_rad,thrust_n; case is 'baseline' for one boat "
            "alone or k for the front k boats of a docked column actuated at the same amplitude). Fits the baseline "
            "line, then lines through its x-intercept for each case, and prints alpha(k) = (m_k - m_(k-1)) / m_0 and "
            "gamma(k) = alpha(k-1) / alpha(k) with bootstrap intervals."
        ),
    )
    a.add_argument("table", metavar="THRUST.csv")
    a.add_argument("--amplitude-range", nargs=2, type=float, metavar=("LO", "HI"),
                   help="only rows with amplitudes in [LO, HI] rad (e.g. the thrust map's linear range 0.75 2.75)")
    a.add_argument("--confidence", type=float, default=0.95)
    a.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (default 2000)")
    a.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    a.add_argument("--json", action="store_true")
    a.set_defaults(func=run_alpha)

    i = sub.add_parser(
        "impulse",
        help="simulate an impulse test and write its motion-capture log (CSV)",
        description=(
            "The raft at rest, a short push along its surge axis (or a twist), then the tracked coast, in the "
            "simulator's water (its true drag) with OptiTrack-like noise. The log is simulator output, not a "
            "measurement; it exercises 'identify drag'."
        ),
    )
    i.add_argument("config", metavar="NAME")
    i.add_argument("--motion", choices=("surge", "yaw"), default="surge")
    i.add_argument("--out", required=True, metavar="LOG.csv")
    i.add_argument("--seconds", type=float, default=20.0, help="coast after the push (s, default 20)")
    i.add_argument("--speed", type=float, help="speed the push gives without drag (m/s, default 0.1; rad/s for "
                                                "yaw, default 0.6)")
    i.add_argument("--seed", type=int, default=0)
    i.add_argument("--ideal", action="store_true", help="no tracker noise")
    i.add_argument("--design", metavar="D")
    i.set_defaults(func=run_impulse)

    c = sub.add_parser(
        "calibrate",
        help="fit the simulator's unknowns to the paper's parallel rows; report the held-out non-parallel rows",
        description=(
            "Least squares on log(sim / paper) of the table cells of the training rows (default the four parallel "
            "configurations) over thrust slope scale, added mass, added inertia and yaw-drag scale; then runs the "
            "held-out rows with the calibrated and the uncalibrated plant and prints them next to the paper."
        ),
    )
    c.add_argument("--train", nargs="+", metavar="NAME", help="training configurations (default parallel-2..5)")
    c.add_argument("--held-out", nargs="+", metavar="NAME", help="held-out configurations (default the non-parallel)")
    c.add_argument("--repeats", type=int, default=1, help="runs per cell and step size during the fit (default 1)")
    c.add_argument("--report-repeats", type=int, default=3,
                   help="runs per cell and step size for the reported rows (default 3)")
    c.add_argument("--max-evals", type=int, default=40, help="plant evaluations of the fit (default 40)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", metavar="FILE.json", help="write the fit and the held-out rows as JSON")
    c.add_argument("--json", action="store_true")
    c.add_argument("--quiet", action="store_true", help="no progress on stderr")
    c.set_defaults(func=run_calibrate)

    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _jsonable(v):
    from .sim import _jsonable as j

    return j(v)


def run_drag(args) -> int:
    from ..model.allocation import drag_coefficients
    from ..model.design import TailDesign
    from ..model.lattice import Lattice
    from ..identification.identify import fit_drag
    from ..identification.logs import read_mocap_csv

    design = TailDesign.from_toml(args.design) if args.design else TailDesign.modboat()
    lat = Lattice.from_file(args.config, design=design)
    logs = [read_mocap_csv(p) for p in args.logs]
    fit = fit_drag(logs, lat, motion=args.motion, start_s=args.start_s, end_s=args.end_s,
                   confidence=args.confidence)
    proj = drag_coefficients(lat, design)
    proj_v = proj.c_l if fit.motion == "surge" else proj.c_r
    width = proj.width_l if fit.motion == "surge" else proj.width_r
    out = {"config": lat.name, "fit": fit.to_dict(), "projection": proj_v, "projection_width": width,
           "logs": list(args.logs)}
    if args.json:
        print(json.dumps(_jsonable(out), indent=2))
        return 0
    lo, hi = fit.interval
    u = fit.unit
    print(f"{lat.name}: {fit.name} = {fit.value:.5g} {u}, {100 * fit.confidence:.0f} % interval "
          f"[{lo:.5g}, {hi:.5g}] {u} (std {fit.std:.3g} {u})")
    print(f"  {len(logs)} log(s), {fit.samples} samples, {fit.dof} degrees of freedom, residual RMS "
          f"{fit.residual_rms * (1000 if fit.motion == 'surge' else 1):.3g} {'mm' if fit.motion == 'surge' else 'rad'}")
    for path, (t0, t1), v0 in zip(args.logs, fit.windows, fit.initial_speeds):
        print(f"  {path}: fitted {t0:.2f}-{t1:.2f} s, initial speed {v0:.4g} {'m/s' if fit.motion == 'surge' else 'rad/s'}")
    print(f"  assumed {'mass' if fit.motion == 'surge' else 'inertia'} {fit.inertia:.5g} "
          f"{'kg' if fit.motion == 'surge' else 'kg m^2'}")
    print(f"  the controller's projection rule: {fit.name} = {proj_v:.5g} {u} (parallel table at width {width}); "
          f"fit / projection = {fit.value / proj_v:.3f}")
    return 0


def alpha_table_lines(fit) -> list[str]:
    """The alpha and gamma rows with intervals, next to the paper's table."""
    paper_a, paper_g = (1.0, 0.72, 0.67), (1.0, 1.49, 1.07)
    pc = f"{100 * fit.confidence:.0f} %"
    lines = [f"{'k':>3s}  {'alpha(k)':>9s}  {pc + ' interval':>20s}  {'paper':>6s}   {'gamma(k)':>9s}  "
             f"{pc + ' interval':>20s}  {'paper':>6s}"]
    for k, (a, ai, g, gi) in enumerate(zip(fit.alpha, fit.alpha_interval, fit.gamma, fit.gamma_interval), start=1):
        pa = f"{paper_a[k - 1]:.2f}" if k <= 3 else ""
        pg = f"{paper_g[k - 1]:.2f}" if k <= 3 else ""
        lines.append(f"{k:3d}  {a:9.4f}  [{ai[0]:8.4f}, {ai[1]:8.4f}]  {pa:>6s}   {g:9.4f}  "
                     f"[{gi[0]:8.4f}, {gi[1]:8.4f}]  {pg:>6s}")
    return lines


def run_alpha(args) -> int:
    from ..identification.identify import fit_alpha
    from ..identification.logs import read_thrust_csv

    table = read_thrust_csv(args.table)
    fit = fit_alpha(table, amplitude_range=args.amplitude_range, confidence=args.confidence,
                    resamples=args.resamples, seed=args.seed)
    if args.json:
        print(json.dumps(_jsonable({"table": args.table, "fit": fit.to_dict()}), indent=2))
        return 0
    print(f"{args.table}: {fit.rows} rows, cases baseline and 1..{len(fit.alpha)}")
    print(f"  baseline slope m0 = {fit.baseline_slope:.5g} N/rad, shared x-intercept A0 = {fit.intercept_rad:.4f} rad "
          f"[{fit.intercept_interval[0]:.4f}, {fit.intercept_interval[1]:.4f}]")
    print("  slopes through A0: " + ", ".join(f"m{k} = {m:.5g} N/rad" for k, m in enumerate(fit.slopes, start=1)))
    for line in alpha_table_lines(fit):
        print("  " + line)
    print(f"  intervals: bootstrap over rows within each case, {fit.resamples} resamples, seed {args.seed}")
    return 0


def run_impulse(args) -> int:
    from ..model.design import TailDesign
    from ..model.lattice import Lattice
    from ..identification.identify import simulate_impulse
    from ..identification.logs import write_mocap_csv
    from ..sim.plant import MotionCapture, Plant

    design = TailDesign.from_toml(args.design) if args.design else TailDesign.modboat()
    lat = Lattice.from_file(args.config, design=design)
    plant = Plant.tank()
    mocap = MotionCapture.ideal() if args.ideal else MotionCapture.optitrack()
    log = simulate_impulse(lat, design=design, plant=plant, mocap=mocap, motion=args.motion, speed=args.speed,
                           seconds=args.seconds, seed=args.seed)
    c_l, c_r, _ = plant.drag(lat, design)
    truth = f"C_L = {c_l:.6g} kg/m" if args.motion == "surge" else f"C_R = {c_r:.6g} kg m^2"
    write_mocap_csv(args.out, log.t, log.x, log.y, log.yaw,
                    comment=f"simulated {args.motion} impulse of {lat.name} (modboat-verify identify impulse, seed "
                            f"{args.seed}); the simulator's true {truth}; not a measurement")
    print(f"wrote {args.out}: {len(log)} samples, {args.motion} impulse of {lat.name}; the simulator's true {truth}")
    return 0


def run_calibrate(args) -> int:
    from ..identification.calibrate import calibrate, format_calibration

    progress = None if (args.quiet or args.json) else (lambda s: print(s, file=sys.stderr, flush=True))
    kw = {}
    if args.train:
        kw["train"] = tuple(args.train)
    if args.held_out:
        kw["held_out"] = tuple(args.held_out)
    out = calibrate(repeats=args.repeats, held_out_repeats=args.report_repeats, max_evals=args.max_evals, seed=args.seed, progress=progress, **kw)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(_jsonable(out), fh, indent=1)
            fh.write("\n")
    if args.json:
        print(json.dumps(_jsonable(out), indent=1))
    else:
        print(format_calibration(out))
    return 0 if math.isfinite(out["held_out"]["calibrated_error"]) else 1
