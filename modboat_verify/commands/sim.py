"""``modboat-verify sim`` (one closed-loop run, with trajectory, plots, metrics) and ``experiments`` (the paper's tables)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ._options import _jsonable, add_figure_options, add_margin_mm, add_quiet, progress_bar

__all__ = ["register", "run_sim", "run_experiments_cmd", "run_skew_cmd", "run_holonomic_cmd", "parse_step", "write_plots",
           "add_timing_options"]


def parse_step(text: str) -> float:
    """A step value: a number, or a multiple of pi such as ``pi``, ``pi/2``, ``0.5pi`` (rad).

    Raises
    ------
    ValueError
        Anything else (the message quotes the text).
    """
    s = str(text).strip().lower().replace(" ", "")
    try:
        return float(s)
    except ValueError:
        pass
    if "pi" in s:
        head, _, tail = s.partition("pi")
        num = 1.0
        if head not in ("", "+", "-"):
            num = float(head.rstrip("*"))
        elif head == "-":
            num = -1.0
        if tail:
            if not tail.startswith("/"):
                raise ValueError(f"--step {text!r} must be a number or a multiple of pi such as pi/2")
            num /= float(tail[1:])
        return num * math.pi
    raise ValueError(f"--step {text!r} must be a number (m/s or rad) or a multiple of pi such as pi/2")


def register(subparsers) -> None:
    from ..sim.experiments import PROTOCOLS

    p = subparsers.add_parser(
        "sim",
        help="run one closed-loop experiment (controller -> guard -> boats -> tank -> tracker) and write plots",
        description=(
            "Simulate one of the paper's experiments on a configuration: the collective controller at one decision "
            "per cycle, every command through the runtime guard, planar rigid-body dynamics with the thrust map and "
            "wake, simulated motion capture, and an independent tail-contact monitor. Writes the trajectory, plots "
            "and metrics (rise time 0.3-0.9, RMS after settling, guard interventions, contacts)."
        ),
    )
    p.add_argument("config", metavar="CONFIG", help="configuration file or embedded name (e.g. L, parallel-3)")
    p.add_argument("--design", metavar="D", help="design file (TOML); default the paper's Modboat")
    p.add_argument("--protocol", required=True, choices=PROTOCOLS)
    p.add_argument("--step", help="velocity in m/s (velocity protocols; default 0.04) or yaw in rad (yaw-step; "
                                  "default pi/2; 'pi', 'pi/2' accepted)")
    p.add_argument("--seconds", type=float, help="simulated seconds (default 40; 90 for velocity-and-yaw)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--thrust-from", metavar="FIT.json",
                   help="the thrust map fitted by 'identify thrust --out' replaces the design's (controller and water)")
    p.add_argument("--ideal", action="store_true", help="noiseless plant and tracker (the controller's own model)")
    p.add_argument("--plant", choices=("tank", "calibrated"), default="tank",
                   help="the simulated water without --ideal: 'tank' (uncalibrated, default) or 'calibrated' "
                        "(see 'identify calibrate')")
    p.add_argument("--walls", action="store_true", help="the 4.5 m x 3.0 m tank's walls end the run")
    p.add_argument("--transition", choices=("synchronized", "equal-speed", "independent", "phase-locked"),
                   default=None,
                   help="the guard's motor model for cycle-boundary jumps (default: the design's [motors] model)")
    p.add_argument("--guard-mode", choices=("reject", "repair"), default="reject",
                   help="the guard's mode (repair stages cycle changes it cannot prove in one jump)")
    p.add_argument("--motors", choices=("synchronized", "equal-speed", "phase-locked", "random-timing"), default=None,
                   help="what the simulated motors do between cycles (default: as the guard's model says)")
    add_timing_options(p)
    add_margin_mm(p, what="clearance margin of guard and monitor", metres_alias=True)
    p.add_argument("--out", metavar="DIR", help="write trajectory, plots and metrics.json here")
    p.add_argument("--format", choices=("csv", "npz"), default="csv", help="trajectory file format (default csv)")
    add_figure_options(p, flag="--figure-format")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.set_defaults(func=run_sim)

    e = subparsers.add_parser(
        "experiments",
        help="the paper's protocol on its configurations, printed next to the paper's tables",
        description=(
            "Velocity steps of 4 and 6 cm/s, yaw steps of pi/2 and pi, and velocity with a yaw step of pi, on the "
            "paper's nine configurations with seeded noise and repeats; prints IQR tables in the paper's layout next "
            "to the paper's values, the mismatched-drag variant, a sensitivity study and the loop's findings. "
            "'experiments skew' instead runs simulated rafts over a grid of start-skew and clock-offset bounds "
            "(phase-locked motors) and reports contacts against the certified tolerances."
        ),
    )
    e.add_argument("which", nargs="?", choices=("paper", "skew", "holonomic"), default="paper",
                   help="'paper' (default): the paper's tables; 'skew': simulated rafts over a grid of start-skew "
                        "and clock-offset bounds, contacts against the certified tolerances (docs/sim.md); "
                        "'holonomic': the holonomic controller (general waveforms) against the paper's on turning "
                        "by pi in place and on a sideways velocity (experiments.json, holonomic.png with --out)")
    e.add_argument("--repeats", type=int, default=5, help="runs per configuration, protocol and step (default 5)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--configs", nargs="+", metavar="NAME", help="a subset of the paper's configurations")
    e.add_argument("--no-variants", action="store_true",
                   help="skip the mismatched-drag, sensitivity, no-wake and six-boat runs")
    e.add_argument("--no-variation", action="store_true",
                   help="repeats differ by seeded noise only (default: tank-like variation of start state, thrust, "
                        "drag and disturbances per run)")
    e.add_argument("--plant", choices=("tank", "calibrated"), default="tank",
                   help="the simulated water: 'tank' (uncalibrated, default) or 'calibrated' (fitted to the paper's "
                        "parallel rows by 'identify calibrate')")
    e.add_argument("--design", metavar="D", help="design file (TOML); default the paper's Modboat")
    e.add_argument("--motors", choices=("synchronized", "equal-speed", "phase-locked", "random-timing"), default=None,
                   help="paper: what the simulated motors do between cycles (default: the guard's model, which is the "
                        "design's declared one)")
    e.add_argument("--thrust-from", metavar="FIT.json",
                   help="the thrust map fitted by 'identify thrust --out' replaces the design's (controller and water)")
    e.add_argument("--out", metavar="DIR", help="write tables.txt and experiments.json here (skew: timing-sweep.json, "
                                                "timing-sweep.txt and the figures sim-start-skew and sim-clock-offset)")
    e.add_argument("--json", action="store_true", help="print JSON instead of the tables")
    h = e.add_argument_group("holonomic", "options of 'experiments holonomic' (also --configs, --seed, --out, --json)")
    h.add_argument("--holonomic-seconds", type=float, default=60.0, metavar="S", help="each run, s (default 60)")
    h.add_argument("--sway", type=float, default=0.02, metavar="M_S",
                   help="the sideways velocity asked for, m/s (default 0.02)")
    h.add_argument("--no-screen", action="store_true",
                   help="the holonomic controller proposes its best candidate without screening it with the "
                        "guard's checks (the guard alone decides)")
    h.add_argument("--holonomic-plant", choices=("tank", "ideal"), default="tank",
                   help="the simulated water of both controllers (default tank: 10 %% thrust noise, stroke modulation "
                        "and the paper's flip disturbance, which acts on the paper's commands only)")
    k = e.add_argument_group("skew", "options of 'experiments skew'")
    k.add_argument("--axis", choices=("start-skew", "clock-offset", "both"), default="both",
                   help="the bound swept (default both; the other is held where the certified tolerance holds it)")
    k.add_argument("--values-ms", type=float, nargs="+", metavar="MS",
                   help="the grid of bounds, ms (default: 0 to 400 ms start skew, 0 to 150 ms clock offset)")
    k.add_argument("--rafts", nargs="+", metavar="NAME", default=None,
                   help="configurations (names, files, or RxC rectangles; default L 3x3)")
    k.add_argument("--runs", type=int, default=6, help="seeded runs per raft and bound (default 6)")
    k.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per run (default 30)")
    k.add_argument("--commands", choices=("wrench", "controller"), default="wrench",
                   help="random wrenches through the paper's allocation each cycle (default) or the paper's "
                        "controller on random set points")
    k.add_argument("--period", type=float, metavar="S",
                   help="period of wrench commands, s (default the design's shortest admissible period)")
    k.add_argument("--certificate", metavar="CERT.json",
                   help="take the certified tolerances from this certify JSON of the same design (default: computed "
                        "as certify computes them)")
    k.add_argument("--timing-distribution", choices=("extremes", "uniform"), default="extremes",
                   help="how each delay and offset is drawn within its bound (default extremes: 0 or the bound)")
    add_figure_options(k, flag="--figure-format")
    add_quiet(e)
    e.set_defaults(func=run_experiments_cmd)


def add_timing_options(p) -> None:
    """``--start-skew-ms``, ``--clock-offset-ms``, ``--timing-distribution``: the phase-locked plant's draws."""
    p.add_argument("--start-skew-ms", type=float, metavar="MS",
                   help="phase-locked motors: each boat's start delay at a cycle change is drawn in [0, MS] ms "
                        "(default: the design's declared start skew)")
    p.add_argument("--clock-offset-ms", type=float, metavar="MS",
                   help="phase-locked motors: each boat's waveform clock offset is drawn in [0, MS] ms "
                        "(default: the design's declared clock offset)")
    p.add_argument("--timing-distribution", choices=("uniform", "extremes"), default="uniform",
                   help="how delays and offsets are drawn within their bounds: uniformly (default) or at 0 or "
                        "the bound")


def _timing_plant(plant, args):
    """The plant with the command line's phase-locked timing (an error when the motors are not phase-locked)."""
    import dataclasses


    changes = {}
    for flag, field in (("start_skew_ms", "start_skew_s"), ("clock_offset_ms", "clock_offset_s")):
        v = getattr(args, flag, None)
        if v is not None:
            if not (math.isfinite(v) and 0.0 <= v <= 1000.0):
                raise ValueError(f"--{flag.replace('_', '-')}={v!r} must be a time in [0, 1000] ms")
            changes[field] = v / 1e3
    if args.timing_distribution != "uniform":
        changes["timing_distribution"] = args.timing_distribution
    if changes and plant.motors is None:
        changes["motors"] = "phase-locked"
    return dataclasses.replace(plant, **changes) if changes else plant


def _design(path):
    from ..model.design import TailDesign

    return TailDesign.from_toml(path) if path else TailDesign.modboat()


def write_plots(result, out_dir: Path, *, title: str = "", fmt: str = "png", dpi: int = 120) -> list[Path]:
    """Write ``response.<fmt>`` (surge velocity and yaw against time, with set points) and ``track.<fmt>`` (x-y tracks).

    ``fmt`` is png, svg or pdf; ``dpi`` the resolution of a PNG.  Returns the files written.
    """
    from ..proof.figures import save_figure

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out_dir = Path(out_dir)
    tm = result.t_measured
    meas = result.measured
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a1.plot(tm, 100 * meas[:, 3], lw=0.8, label="surge v (tracker)")
    a1.plot(result.t, 100 * result.v_d, "k--", lw=1.2, label="set point")
    a1.set_ylabel("surge velocity [cm/s]")
    a1.legend(loc="best", fontsize=8)
    a2.plot(tm, np.unwrap(meas[:, 2]), lw=0.8, label="yaw (tracker)")
    a2.plot(result.t, result.theta_des, "k--", lw=1.2, label="set point")
    a2.set_ylabel("yaw [rad]")
    a2.set_xlabel("time [s]")
    a2.legend(loc="best", fontsize=8)
    for k, d in enumerate(result.interventions):
        for ax in (a1, a2):
            ax.axvline(d.time_s, color="r", lw=0.6, alpha=0.6, label="guard intervention" if k == 0 else None)
    if result.interventions:
        a1.legend(loc="best", fontsize=8)
    fig.suptitle(f"{title}\nsurge velocity [cm/s] and yaw [rad] against time [s]" if title else
                 "surge velocity [cm/s] and yaw [rad] against time [s]", fontsize=10)
    fig.tight_layout()
    p1 = save_figure(fig, out_dir / f"response.{fmt}", fmt=fmt, dpi=dpi)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 6))
    tracks = result.boat_tracks()
    for j, bid in enumerate(result.lattice.ids):
        ax.plot(tracks[:, j, 0], tracks[:, j, 1], "--", lw=0.8, label=f"boat {bid}")
    ax.plot(result.state[:, 0], result.state[:, 1], "k-", lw=1.6, label="COM")
    ax.plot(result.state[0, 0], result.state[0, 1], "ko", ms=4)
    tank = result.info.get("tank")
    if tank:
        ax.add_patch(plt.Rectangle((0, 0), tank["width_m"], tank["length_m"], fill=False, color="0.5"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=7)
    ax.set_title(f"{title}\ntracks in the tank frame [m]" if title else "tracks in the tank frame [m]", fontsize=10)
    fig.tight_layout()
    p2 = save_figure(fig, out_dir / f"track.{fmt}", fmt=fmt, dpi=dpi)
    plt.close(fig)
    return [p1, p2]


def run_sim(args) -> int:
    from ..model.lattice import Lattice
    from ..sim.experiments import DEFAULT_SECONDS, protocol_setpoints, run_metrics
    from ..sim.plant import MotionCapture, Plant, Tank
    from ..sim.simulator import Simulator

    design = _design(args.design)
    if args.thrust_from is not None:
        from .identify import design_with_thrust

        design = design_with_thrust(design, args.thrust_from, plant=None if args.ideal else args.plant)
    lat = Lattice.from_file(args.config, design=design)
    if args.step is None:
        step = math.pi / 2 if args.protocol == "yaw-step" else 0.04
    else:
        step = parse_step(args.step)
    seconds = args.seconds if args.seconds is not None else DEFAULT_SECONDS[args.protocol]
    if args.ideal:
        plant = Plant.ideal()
    elif args.plant == "calibrated":
        from ..identification.calibrate import calibrated_plant

        plant = calibrated_plant()
    else:
        plant = Plant.tank()
    if args.motors is not None:
        import dataclasses

        plant = dataclasses.replace(plant, motors=args.motors)
    plant = _timing_plant(plant, args)
    mocap = MotionCapture.ideal() if args.ideal else MotionCapture.optitrack()
    sim = Simulator(lat, design, plant=plant, mocap=mocap, tank=Tank() if args.walls else None, seed=args.seed,
                    margin=args.margin_mm / 1e3, transition=args.transition, guard_mode=args.guard_mode)
    res = sim.run(protocol_setpoints(args.protocol, step), seconds)
    met = run_metrics(res, args.protocol, step)
    report = {
        "config": lat.name, "protocol": args.protocol, "step": step,
        "step_unit": "rad" if args.protocol == "yaw-step" else "m/s", "seconds": seconds,
        "simulated_s": float(res.t[-1]), "metrics": met, "info": res.info,
        "interventions": [d.to_dict() for d in res.interventions[:20]],
        "contacts": [c.to_dict() for c in res.contacts[:20]],
        "monitor": {k: v for k, v in res.monitor.items() if k != "events"},
    }
    files = []
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        traj = out / f"trajectory.{args.format}"
        (res.to_csv if args.format == "csv" else res.to_npz)(traj)
        files.append(traj)
        shown_step = f"{step:.4g} rad" if args.protocol == "yaw-step" else f"{100 * step:.4g} cm/s"
        files += write_plots(res, out, title=f"{lat.name}: {args.protocol}, step {shown_step} ({plant.name} plant)\n"
                                             f"guard: {res.info['motors']}; plant motors: {_plant_motors(res.info)}",
                             fmt=args.fig_format, dpi=args.dpi)
        mpath = out / "metrics.json"
        mpath.write_text(json.dumps(_jsonable(report), indent=2) + "\n", encoding="utf-8")
        files.append(mpath)
        report["files"] = [str(f) for f in files]
    if args.json:
        print(json.dumps(_jsonable(report), indent=2))
    else:
        unit = "rad" if args.protocol == "yaw-step" else "cm/s"
        shown = step if args.protocol == "yaw-step" else 100 * step
        print(f"{lat.name}: {args.protocol}, step {shown:.4g} {unit}, {res.t[-1]:.1f} s simulated "
              f"(ended by {res.ended_by}), seed {args.seed}, plant {plant.name}")
        print(f"  motors                guard: {res.info['motors']}; plant: {_plant_motors(res.info)}")

        def f(v, fmt, unit):
            return "n/a (never reached 0.9 of the step)" if v is None or not math.isfinite(v) else f"{v:{fmt}} {unit}"

        print(f"  rise time 0.3-0.9     {f(met['rise_s'], '.2f', 's')}")
        if args.protocol == "velocity-and-yaw":
            print(f"  velocity rise         {f(met['v_rise_s'], '.2f', 's')}")
        if math.isfinite(met["v_rms_cm_s"]):
            print(f"  surge RMS (settled)   {met['v_rms_cm_s']:.3f} cm/s")
        if math.isfinite(met["yaw_rms_rad"]):
            print(f"  yaw RMS (settled)     {met['yaw_rms_rad']:.3f} rad")
        if math.isfinite(met["lateral_drift_m"]):
            print(f"  lateral drift         {1000 * met['lateral_drift_m']:.0f} mm along body x after settling")
        lc = met["least_clearance_m"]
        print(f"  guard                 {met['decisions']} decisions, {met['interventions']} interventions")
        print(f"  monitor               {met['contacts']} contacts, least tail clearance "
              f"{'n/a' if lc is None else f'{1000 * lc:.1f} mm'}, {res.monitor.get('unresolved_intervals', 0)} unresolved intervals")
        for d in res.interventions[:5]:
            print(f"    t = {d.time_s:.2f} s: {d.verdict}: {d.reason}")
        for c in res.contacts[:5]:
            print(f"    contact t = {c.t_start_s:.3f} s, {c.kind} boats {c.boat_a}-{c.boat_b}, depth {1000 * c.depth_m:.2f} mm")
        for p in files:
            print(f"  wrote {p}")
    return 1 if res.contacts else 0


def _plant_motors(info: dict) -> str:
    pt = info.get("plant_timing")
    if not pt:
        return str(info.get("plant_motors"))
    return (f"phase-locked (slew {pt['slew_rate_rad_per_s']:.2f} rad/s, start delays in [0, "
            f"{pt['start_skew_s'] * 1e3:g}] ms, clock offsets in [0, {pt['clock_offset_s'] * 1e3:g}] ms, "
            f"{pt['distribution']})")


def run_holonomic_cmd(args) -> int:
    """``experiments holonomic``: :func:`~modboat_verify.sim.holonomic.holonomic_experiments` (L and 3x3 by default)."""
    from ..sim.holonomic import HOLONOMIC_CONFIGS, holonomic_experiments, holonomic_figure

    from ..sim.plant import Plant

    configs = tuple(args.configs) if args.configs else HOLONOMIC_CONFIGS
    plant = Plant.tank() if args.holonomic_plant == "tank" else Plant.ideal()
    out = holonomic_experiments(configs, seconds=args.holonomic_seconds, sway_m_s=args.sway, seed=args.seed,
                                plant=plant, screen=not args.no_screen, keep_results=bool(args.out))
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        holonomic_figure(out, d / "holonomic.png")
        out.pop("results")
        (d / "experiments.json").write_text(json.dumps(_jsonable(out), indent=1) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps(_jsonable(out), indent=1))
        return 0
    for name, row in out["configs"].items():
        for task, pair in row.items():
            for who, m in pair.items():
                extra = (f", sway {m['sway_mean_m_s'] * 1e3:.1f} mm/s (asked {m['sway_d_m_s'] * 1e3:.1f}), "
                         f"RMS error {m['sway_rms_error_m_s'] * 1e3:.1f} mm/s") if "sway_mean_m_s" in m else ""
                least = m.get("least_clearance_m")
                solve = (f", solve wall p50 {m['solve_ms_p50']:.1f} ms p99 {m['solve_ms_p99']:.1f} ms, CPU p50 "
                         f"{m['solve_cpu_ms_p50']:.1f} ms p99 {m['solve_cpu_ms_p99']:.1f} ms") if "solve_ms_p99" in m else ""
                print(f"{name:4s} {task:9s} {who:9s}: drift {m['final_drift_m']:.3f} m (max {m['max_drift_m']:.3f}), "
                      f"yaw {m['final_yaw_rad']:.2f} rad, guard interventions {m['guard_interventions']}/"
                      f"{m['decisions']}, contacts {m['contacts']}, least clearance "
                      f"{'n/a' if least is None else f'{least * 1e3:.1f} mm'}{extra}{solve}")
    return 0


def run_experiments_cmd(args) -> int:
    if args.which == "skew":
        return run_skew_cmd(args)
    if args.which == "holonomic":
        return run_holonomic_cmd(args)
    from ..sim.experiments import PAPER_CONFIGS, format_tables, run_experiments

    design = _design(args.design)
    if args.thrust_from is not None:
        from .identify import design_with_thrust

        design = design_with_thrust(design, args.thrust_from, plant=args.plant)
    configs = tuple(args.configs) if args.configs else PAPER_CONFIGS
    bar = progress_bar(desc="experiments", unit="run", quiet=args.quiet)

    def on_run(done, total):
        if bar.total != total:
            bar.total = total
        bar.update(done - bar.n)

    def say(msg):  # one line per configuration, where no bar is drawn (a CI log)
        if not args.quiet and not args.json and getattr(bar, "disable", True):
            print(msg, file=sys.stderr)

    plant = None
    if args.plant == "calibrated":
        from ..identification.calibrate import calibrated_plant

        plant = calibrated_plant()
    if args.motors is not None:
        import dataclasses

        from ..sim.plant import Plant

        plant = dataclasses.replace(plant if plant is not None else Plant.tank(), motors=args.motors)
    try:
        out = run_experiments(repeats=args.repeats, seed=args.seed, configs=configs, design=design, plant=plant,
                              variants=not args.no_variants, progress=say, on_run=on_run,
                              vary=not args.no_variation)
    finally:
        bar.close()
    motors = plant.motors if plant is not None and plant.motors is not None else "as the guard's model"
    out["motors"] = {"guard": design.motor_summary(), "plant": motors}
    text = format_tables(out) + f"\nmotors: guard {design.motor_summary()}; simulated motors {motors}"
    if not args.no_variants:
        from ..sim.plant import Plant
        from ..sim.supplement import format_supplement, run_supplement
        from ..sim.variation import TankVariation

        out["supplement"] = run_supplement(repeats=args.repeats, seed=args.seed, design=design,
                                           plant=plant if plant is not None else Plant.tank(),
                                           variation=None if args.no_variation else TankVariation(),
                                           progress=say)
        text += "\n\n" + "\n".join(format_supplement(out["supplement"]))
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        (d / "tables.txt").write_text(text + "\n", encoding="utf-8")
        (d / "experiments.json").write_text(json.dumps(_jsonable(out), indent=1) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps(_jsonable({k: v for k, v in out.items() if k != "runs"}), indent=1))
    else:
        print(text)
    return 1 if out["findings"]["contacts"] else 0


def _sweep_tolerances(design, certificate):
    """``(tolerances, source)``: from a certify JSON of the same design and margin 0, or computed as certify does."""
    from ..proof.tolerances import timing_tolerances

    if certificate is None:
        return timing_tolerances(design, precision_s=1e-3), "computed (timing_tolerances, precision 1 ms)"
    try:
        cert = json.loads(Path(certificate).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"--certificate {certificate}: not a readable JSON file ({exc})") from None
    tol = cert.get("tolerances") if isinstance(cert, dict) else None
    if not isinstance(tol, dict) or not all(isinstance(tol.get(k), dict) and "safe_up_to" in tol[k]
                                            for k in ("start_skew_s", "clock_offset_s")):
        raise ValueError(f"--certificate {certificate}: holds no certify 'tolerances' (start_skew_s, clock_offset_s)")
    got = (cert.get("design") or {}).get("sha256") if isinstance(cert.get("design"), dict) else None
    if got != design.content_hash():
        raise ValueError(f"--certificate {certificate} certifies another design (sha256 {str(got)[:16]}..., "
                         f"this one {design.content_hash()[:16]}...)")
    if cert.get("margin_m", 0.0) != 0.0:
        raise ValueError(f"--certificate {certificate} has margin_m={cert.get('margin_m')!r}; the sweep's monitor "
                         f"judges contact at margin 0")
    return tol, str(certificate)


def run_skew_cmd(args) -> int:
    """``experiments skew``: :func:`~modboat_verify.sim.timing_sweep.timing_sweep` over one or both bounds."""
    from ..sim.timing_sweep import DEFAULT_RAFTS, format_timing_sweep, plot_timing_sweep, timing_sweep

    if args.motors not in (None, "phase-locked"):
        raise ValueError(f"--motors {args.motors}: 'experiments skew' simulates phase-locked motors (the swept model)")
    design = _design(args.design)
    if design.slew_rate is None:
        raise ValueError(f"design {design.name!r} declares no [motors] slew_rate_rad_per_s: no timing to sweep")
    if args.runs < 1 or args.runs > 10_000:
        raise ValueError(f"--runs={args.runs} must be in [1, 10000]")
    if not (math.isfinite(args.seconds) and 0 < args.seconds <= 3600):
        raise ValueError(f"--seconds={args.seconds!r} must be in (0, 3600]")
    axes = ("start-skew", "clock-offset") if args.axis == "both" else (args.axis,)
    if args.values_ms is not None and len(axes) > 1:
        raise ValueError("--values-ms needs --axis start-skew or --axis clock-offset (one grid, one bound)")
    values = None if args.values_ms is None else [v / 1e3 for v in args.values_ms]
    rafts = tuple(args.rafts) if args.rafts else DEFAULT_RAFTS

    def say(msg):
        if not args.quiet and not args.json:
            print(msg, file=sys.stderr)

    from ..sim.timing_sweep import DEFAULT_VALUES_S, _check_values

    for axis in axes:  # the grid is checked before the tolerances are computed
        _check_values(DEFAULT_VALUES_S[axis] if values is None else values, axis, design)
    tol, source = _sweep_tolerances(design, args.certificate)
    outs = {}
    for axis in axes:
        try:
            outs[axis] = timing_sweep(axis, values, rafts=rafts, runs=args.runs, seconds=args.seconds,
                                      seed=args.seed, design=design, commands=args.commands, period_s=args.period,
                                      distribution=args.timing_distribution, tolerances=tol, progress=say)
        except ValueError as exc:
            raise ValueError(str(exc)) from None
    text = "\n\n".join("\n".join(format_timing_sweep(o)) for o in outs.values())
    report = {"model": design.motor_summary(), "tolerances_from": source, "tolerances_hints": tol.get("hints", []),
              "sweeps": outs}
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        (d / "timing-sweep.json").write_text(json.dumps(_jsonable(report), indent=1) + "\n", encoding="utf-8")
        (d / "timing-sweep.txt").write_text(text + "\n", encoding="utf-8")
        files = [d / "timing-sweep.json", d / "timing-sweep.txt"]
        for axis, o in outs.items():
            files.append(plot_timing_sweep(o, d / f"sim-{axis}.{args.fig_format}", fmt=args.fig_format, dpi=args.dpi))
        text += "\n" + "\n".join(f"wrote {f}" for f in files)
    if args.json:
        print(json.dumps(_jsonable(report), indent=1))
    else:
        print(text)
    return 1 if any(o["contacts_below_tolerance"] for o in outs.values()) else 0
