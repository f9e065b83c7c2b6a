"""``modboat-verify identify``: drag from impulse logs, wake proportions from a thrust stand, simulated impulses.

``identify drag LOG.csv --config NAME``
    The paper's impulse-response fit of ``C_L`` (a push) or ``C_R`` (a twist).
``identify alpha THRUST.csv``
    The paper's findAlpha: ``alpha(k)`` and the ``gamma(k)`` they imply.
``identify thrust LOG.csv... --config NAME``
    The thrust map's slope and dead zone from steady swimming logs.
``identify impulse NAME --out LOG.csv``
    A simulated impulse test written in the motion-capture format.
``identify calibrate``
    Fit the simulator's unknowns to the paper's tables (see ``docs/identify.md``).
"""

from __future__ import annotations

import json
import math
import sys

from ._options import _jsonable

__all__ = ["register", "run_drag", "run_alpha", "run_thrust", "run_impulse", "run_calibrate", "alpha_table_lines",
           "design_with_thrust"]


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
    d.add_argument("--noise", choices=("ar", "white"), default="ar",
                   help="tracker noise model of the interval: ar (default; serially correlated, AR(p) fitted with the "
                        "curve by generalised least squares) or white (independent samples; too narrow on real tracking)")
    d.add_argument("--min-decay", type=float, default=0.2,
                   help="the speed must fall by this fraction of its peak in the coast (default 0.2)")
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=run_drag)

    th = sub.add_parser(
        "thrust",
        help="fit the thrust map f0(A) = k (A - A_dz): slope and dead zone from steady swimming logs and a known C_L",
        description=(
            "Read steady-state swimming logs (motion-capture CSV, every boat at one amplitude on phi0 = 0, the "
            "amplitude in a column amplitude_rad or given with --amplitudes), take each log's steady surge speed v, "
            "and fit C_L v|v| / sum(alpha) = k max(A - A_dz, 0) by nonlinear least squares; prints k (N/rad) and "
            "A_dz (rad) with intervals from the scatter of the logs. --out writes the fit for certify and sim "
            "--thrust-from."
        ),
    )
    th.add_argument("logs", nargs="+", metavar="LOG.csv")
    th.add_argument("--config", required=True, metavar="NAME", help="the raft's configuration (file or embedded name)")
    th.add_argument("--design", metavar="D", help="design file (TOML): wake table, projection rule, A_max")
    th.add_argument("--c-l", type=float, metavar="C", help="the raft's known C_L (kg/m), e.g. from 'identify drag'; "
                                                          "default the design's projection rule")
    th.add_argument("--c-l-std", type=float, default=0.0, metavar="S", help="standard error of --c-l (kg/m)")
    th.add_argument("--amplitudes", nargs="+", type=float, metavar="A", help="one amplitude (rad) per log")
    th.add_argument("--settle-s", type=float, metavar="T", help="the steady part starts T s into each log "
                                                               "(default its second half)")
    th.add_argument("--confidence", type=float, default=0.95)
    th.add_argument("--out", metavar="FIT.json", help="write the fit (for certify/sim --thrust-from)")
    th.add_argument("--json", action="store_true")
    th.set_defaults(func=run_thrust)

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
    i.add_argument("--noise-rho", type=float, default=0.0, metavar="R",
                   help="tracker noise AR(1) from frame to frame with lag-one correlation R in [0, 1) (default 0)")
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
                   confidence=args.confidence, noise=args.noise, min_decay=args.min_decay)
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
    nm = fit.noise_model
    if nm.get("method") == "ar":
        if nm["ar"]:
            ar = ", ".join(f"{v:.3f}" for v in nm["ar"])
            line = (f"  noise: AR({len(nm['ar'])}), coefficients {ar}, fitted with the curve; t at "
                    f"{nm['effective_dof']} effective degrees of freedom")
        else:
            line = "  noise: no serial correlation found in the residuals (AR order 0 by BIC)"
        if math.isfinite(nm["white_std"]) and nm["white_std"] > 0:
            line += f"; a white-noise fit would say std {nm['white_std']:.3g} {u} ({fit.std / nm['white_std']:.2f}x)"
        print(line)
    else:
        print("  noise: white (independent samples); too narrow if the tracker's noise is correlated")
    if fit.per_log:
        print(f"  repeats: mean {fit.repeat_mean:.5g} {u}, standard deviation {fit.repeat_std:.3g} {u} over "
              f"{len(fit.per_log)} logs (the paper's error bars); each log alone:")
        for p in fit.per_log:
            print(f"    {p['log']}: {p['value']:.5g} {u} [{p['interval'][0]:.5g}, {p['interval'][1]:.5g}]")
        if fit.heterogeneity_p < 0.05:
            print(f"  the repeats differ by more than their own intervals explain (Cochran's Q, p = "
                  f"{fit.heterogeneity_p:.2g}): quote the spread, not the joint interval")
    for path, (t0, t1), v0 in zip(args.logs, fit.windows, fit.initial_speeds):
        print(f"  {path}: fitted {t0:.2f}-{t1:.2f} s, initial speed {v0:.4g} {'m/s' if fit.motion == 'surge' else 'rad/s'}")
    print(f"  assumed {'mass' if fit.motion == 'surge' else 'inertia'} {fit.inertia:.5g} "
          f"{'kg' if fit.motion == 'surge' else 'kg m^2'}")
    print(f"  the controller's projection rule: {fit.name} = {proj_v:.5g} {u} (parallel table at width {width}); "
          f"fit / projection = {fit.value / proj_v:.3f}")
    return 0


def run_thrust(args) -> int:
    from ..model.design import TailDesign
    from ..model.lattice import Lattice
    from ..identification.identify import fit_thrust
    from ..identification.logs import read_mocap_csv

    design = TailDesign.from_toml(args.design) if args.design else TailDesign.modboat()
    lat = Lattice.from_file(args.config, design=design)
    logs = [read_mocap_csv(p) for p in args.logs]
    fit = fit_thrust(logs, lat, c_l=args.c_l, c_l_std=args.c_l_std, amplitudes=args.amplitudes, design=design,
                     settle_s=args.settle_s, confidence=args.confidence)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(_jsonable(fit.to_dict()), fh, indent=1)
            fh.write("\n")
    if args.json:
        print(json.dumps(_jsonable(fit.to_dict()), indent=2))
        return 0
    pc = f"{100 * fit.confidence:.0f} %"
    print(f"{lat.name}: thrust map f0(A) = k (A - A_dz), {len(logs)} logs, {fit.dof} degrees of freedom")
    print(f"  k    = {fit.slope:.5g} N/rad, {pc} interval [{fit.slope_interval[0]:.5g}, {fit.slope_interval[1]:.5g}] "
          f"N/rad (std {fit.slope_std:.3g}); the design's {design.thrust_slope:.5g} N/rad"
          f"{' (an estimate)' if design.thrust_slope_is_estimate else ''}")
    print(f"  A_dz = {fit.deadzone:.4f} rad, {pc} interval [{fit.deadzone_interval[0]:.4f}, "
          f"{fit.deadzone_interval[1]:.4f}] rad (std {fit.deadzone_std:.3g}); the design's "
          f"{design.amplitude_deadzone:.4f} rad")
    print(f"  assumed C_L = {fit.c_l:.5g} kg/m (std {fit.c_l_std:.3g}), wake sum {fit.wake_sum:.4g} boats; "
          f"residual RMS {1000 * fit.residual_rms:.3g} mN")
    for path, a, v, f, (t0, t1) in zip(args.logs, fit.amplitudes, fit.speeds, fit.thrusts, fit.windows):
        print(f"  {path}: A = {a:.3f} rad, steady {t0:.1f}-{t1:.1f} s at {100 * v:.3f} cm/s, f0 = {1000 * f:.3f} mN")
    if args.out:
        print(f"  wrote {args.out} (certify --thrust-from, sim --thrust-from)")
    return 0


def design_with_thrust(design, path, *, plant: str | None = None):
    """``design`` (None: the paper's) with the thrust map of a fit written by ``identify thrust --out``.

    ``plant="calibrated"`` is refused: the calibrated plant's thrust scale
    was fitted relative to the design's estimated slope, not a measured one.
    """
    from pathlib import Path

    from ..errors import DataError
    from ..identification.identify import ThrustFit
    from ..model.design import TailDesign

    if plant == "calibrated":
        raise ValueError("--thrust-from with --plant calibrated would scale a measured slope by a factor fitted to "
                         "the design's estimate; use --plant tank")
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: no such file (a thrust fit written by 'identify thrust --out')")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(f"{p}: not a JSON thrust fit ({exc})") from None
    fit = ThrustFit.from_dict(data, source=str(p))
    return fit.design(design if design is not None else TailDesign.modboat())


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
                           seconds=args.seconds, seed=args.seed, noise_rho=args.noise_rho)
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
