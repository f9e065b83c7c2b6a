"""Simulated rafts against the certified timing tolerances: contacts as start skew or clock offset grows.

The design's ``phase-locked`` motor model (docs/model.md) bounds how far apart
the boats start a cycle change (start skew) and how far their waveform clocks
run apart (clock offset); ``certify`` proves the largest of each for which the
claims hold (:func:`~modboat_verify.proof.tolerances.timing_tolerances`).
:func:`timing_sweep` puts the proof next to what simulated rafts do: for each
bound on a grid it runs a set of seeded closed-loop runs whose plant draws
every boat's start delay and clock offset within that bound
(:class:`~modboat_verify.sim.plant.Plant`, ``motors="phase-locked"``), with
the real guard under the design's declared model, and counts what the
independent contact monitor sees.  The contact each bound reports (the
deepest of the first run that touched) is re-measured with shapely
(:func:`~modboat_verify.kernel.reference.reference_clearance`).

Commands.  ``"wrench"`` (default): each cycle the paper's allocation and
amplitude rule (:func:`~modboat_verify.model.controller.command_for_wrench`)
of a random wrench (surge force and yaw torque uniform within 1.3 times what
the raft's boats can produce, so amplitudes saturate and centrelines flip
often), at the design's shortest admissible period by default (where the
clock-offset tolerance is computed).  ``"controller"``: the paper's
controller closing the loop on random set points (each loop on or off, any
yaw, -3..8 cm/s, changed every 3-12 s), at the design's period.  Each run's
seed fixes its commands, so every bound sees the same command sequences
(common random numbers: a contact that appears at a larger bound is the
timing's doing).

Judgement.  Below the certified tolerance no run may touch (a contact there
is a finding against the proof or the plant); the first contacts show how
close the rigorous bound is to what a raft can actually do.  The sampled
search is an upper bound of the true tolerance for these commands only:
random commands rarely hit the one worst pair of boundary points.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections.abc import Callable, Sequence

import numpy as np

from ..errors import show_value
from ..model.controller import CollectiveController, Setpoint, command_for_wrench
from ..model.design import TailDesign
from ..model.lattice import Lattice
from .plant import TIMING_DISTRIBUTIONS, Plant
from .simulator import Simulator, setpoint_schedule

__all__ = ["TIMING_AXES", "TIMING_COMMANDS", "DEFAULT_RAFTS", "RandomWrenchController", "raft", "timing_sweep"]

#: the two bounds a sweep can vary
TIMING_AXES = ("start-skew", "clock-offset")
#: where the commands come from (module docstring)
TIMING_COMMANDS = ("wrench", "controller")
#: the paper's L and a 3 x 3 square (three columns of three: every pair kind, the wake table's three rows)
DEFAULT_RAFTS = ("L", "3x3")
#: the default grids, s
DEFAULT_VALUES_S = {
    "start-skew": tuple(v / 1000 for v in (0, 10, 20, 40, 60, 70, 80, 85, 90, 100, 120, 150, 200, 300, 400)),
    "clock-offset": tuple(v / 1000 for v in (0, 10, 20, 40, 60, 70, 80, 90, 100, 105, 110, 120, 135, 150)),
}
_KINDS = ("vertical", "horizontal", "diagonal-right", "diagonal-left")


def raft(name: str, design: TailDesign | None = None) -> Lattice:
    """A configuration by name: ``RxC`` (a full rectangle of R rows and C columns, e.g. ``3x3``) or a file/name.

    Raises
    ------
    ValueError, LatticeError
        A rectangle of zero size or over 64 boats; whatever :meth:`Lattice.from_file` refuses.
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(name))
    if m:
        rows, cols = int(m.group(1)), int(m.group(2))
        if not (1 <= rows and 1 <= cols and rows * cols <= 64):
            raise ValueError(f"raft={show_value(name)}: a rectangle needs 1..64 boats")
        return Lattice.from_ascii("\n".join(["#" * cols] * rows), design=design, name=f"{rows}x{cols}")
    return Lattice.from_file(name, design=design)


class RandomWrenchController(CollectiveController):
    """The paper's allocation and amplitude rule applied to a random wrench every cycle (seeded).

    Parameters
    ----------
    lattice : Lattice
    design : TailDesign, optional
    seed : int
    period_s : float or None, s
        The commands' period; None: the design's.
    scale : float
        The wrench's range as a multiple of what the boats produce at
        ``A_max`` (``N f0(A_max)`` in surge, ``f0(A_max) sum |x_i|`` in yaw).
    """

    def __init__(self, lattice: Lattice, design: TailDesign | None = None, *, seed: int = 0,
                 period_s: float | None = None, scale: float = 1.3) -> None:
        super().__init__(lattice, design)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed={show_value(seed)} must be a non-negative integer")
        self.seed = int(seed)
        d = self.design
        self.period_s = d.period_s if period_s is None else float(period_s)
        if not (math.isfinite(self.period_s) and d.period_min_s <= self.period_s <= d.period_max_s):
            raise ValueError(f"period_s={show_value(period_s)} must lie in the design's admissible range "
                             f"[{d.period_min_s:g}, {d.period_max_s:g}] s")
        if not (isinstance(scale, (int, float)) and not isinstance(scale, bool) and 0 < scale <= 10):
            raise ValueError(f"scale={show_value(scale)} must be a number in (0, 10]")
        f_boat = d.thrust_slope * (d.amplitude_max - d.amplitude_deadzone)
        self._f_max = float(scale) * lattice.n * f_boat
        self._tau_max = float(scale) * f_boat * float(np.sum(np.abs(np.asarray(lattice.x, dtype=float))))
        self.reset()

    def reset(self) -> None:
        super().reset()
        self._rng = np.random.default_rng(getattr(self, "seed", 0))

    def step(self, observation, setpoint):
        super().step(observation, setpoint)  # the real controller's time and input checks
        w = (self._f_max * self._rng.uniform(-1.0, 1.0), self._tau_max * self._rng.uniform(-1.0, 1.0))
        cmd = command_for_wrench(self.lattice, self.design, w)
        return dataclasses.replace(cmd, period_s=self.period_s) if self.period_s != cmd.period_s else cmd


def _random_setpoints(rng, seconds: float):
    steps, t = [], 0.0
    while t < seconds:
        v = None if rng.random() < 0.25 else float(rng.choice([0.0, 0.04, 0.06, rng.uniform(-0.03, 0.08)]))
        th = None if rng.random() < 0.2 else float(rng.choice([0.0, math.pi / 2, math.pi,
                                                                rng.uniform(-math.pi, math.pi)]))
        if v is None and th is None:
            th = 0.0
        steps.append((t, Setpoint(v, th)))
        t += float(rng.uniform(3.0, 12.0))
    return setpoint_schedule(steps)


def _check_values(values, axis, design) -> list[float]:
    try:
        vals = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ValueError(f"values_s={show_value(values)} must be a sequence of times (s)") from None
    if not vals or len(vals) > 200:
        raise ValueError(f"values_s={show_value(values)} must hold 1..200 times (s)")
    cap = 1.0 if axis == "start-skew" else design.period_min_s / 4.0
    for v in vals:
        if not (math.isfinite(v) and 0.0 <= v <= cap):
            raise ValueError(f"values_s has {show_value(v)}: each {axis} bound must be in [0, {cap:g}] s")
    return sorted(set(vals))


def _shapely_check(design, contact) -> float:
    from ..kernel.reference import reference_clearance

    return float(reference_clearance(design, contact.kind, contact.phi_a, contact.phi_b))


def timing_sweep(axis: str = "start-skew", values_s: Sequence[float] | None = None, *,
                 rafts: Sequence[str] = DEFAULT_RAFTS, runs: int = 6, seconds: float = 30.0, seed: int = 0,
                 design: TailDesign | None = None, commands: str = "wrench", period_s: float | None = None,
                 distribution: str = "extremes", other_s: float | None = None, plant: Plant | None = None,
                 tolerances: dict | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """Contacts and least clearances of simulated rafts over a grid of start-skew or clock-offset bounds.

    Parameters
    ----------
    axis : {"start-skew", "clock-offset"}
        The bound that varies; the other is held at the value the certified
        tolerance holds it at (the design's declared one).
    values_s : sequence of float or None, s
        The grid; default :data:`DEFAULT_VALUES_S`.
    rafts : sequence of str
        Configuration names (``RxC`` rectangles allowed, see :func:`raft`).
    runs : int
        Seeded runs per raft and bound (the same seeds at every bound).
    seconds : float, s
        Simulated time per run.
    seed : int
    design : TailDesign, optional
        Must declare a slew rate; default the paper's.
    commands : {"wrench", "controller"}
    period_s : float or None, s
        ``wrench`` commands' period; None: the design's shortest admissible one.
    distribution : {"extremes", "uniform"}
        How the plant draws each delay and offset within the bound (default
        ``extremes``: 0 or the bound, so pairs are often the whole bound apart).
    other_s : float or None, s
        The held bound; default the certified tolerance's held value.
    plant : Plant, optional
        The water; default :meth:`Plant.ideal`; its motors are replaced by phase-locked ones.
    tolerances : dict, optional
        :func:`~modboat_verify.proof.tolerances.timing_tolerances` of the design
        (computed when not given: what certify reports).
    progress : callable, optional
        Called with one line per bound.

    Returns
    -------
    dict
        ``model`` (the design's motor model in words), ``axis``, ``certified``
        (``safe_up_to``, ``unsafe_at`` s and the binding case), ``rows`` (one
        per bound: runs, runs with contact, contact events, least clearance
        overall and per pair kind, m, the first contact with its shapely
        clearance), ``first_contact_s``, ``contacts_below_tolerance``,
        ``tolerance_over_first_contact`` and the settings.

    Raises
    ------
    ValueError
        Bad parameters (the message names the field and the value).

    Examples
    --------
    >>> out = timing_sweep("start-skew", [0.0], rafts=("square",), runs=1, seconds=3.0)  # doctest: +SKIP
    >>> out["rows"][0]["runs_with_contact"]                                              # doctest: +SKIP
    0
    """
    t_start = time.perf_counter()
    design = TailDesign.modboat() if design is None else design
    if not isinstance(design, TailDesign):
        raise ValueError(f"design={show_value(design)} must be a TailDesign")
    if design.slew_rate is None:
        raise ValueError("a timing sweep needs a design that declares [motors] slew_rate_rad_per_s")
    if axis not in TIMING_AXES:
        raise ValueError(f"axis={show_value(axis)} is unknown; choose one of {', '.join(TIMING_AXES)}")
    if commands not in TIMING_COMMANDS:
        raise ValueError(f"commands={show_value(commands)} is unknown; choose one of {', '.join(TIMING_COMMANDS)}")
    if distribution not in TIMING_DISTRIBUTIONS:
        raise ValueError(f"distribution={show_value(distribution)} is unknown; choose one of "
                         f"{', '.join(TIMING_DISTRIBUTIONS)}")
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or not 1 <= runs <= 10_000:
        raise ValueError(f"runs={show_value(runs)} must be an integer in [1, 10000]")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={show_value(seed)} must be a non-negative integer")
    if not (isinstance(seconds, (int, float)) and not isinstance(seconds, bool) and math.isfinite(seconds)
            and 0 < seconds <= 3600):
        raise ValueError(f"seconds={show_value(seconds)} must be a time in (0, 3600] s")
    if plant is not None and not isinstance(plant, Plant):
        raise ValueError(f"plant={show_value(plant)} must be a Plant")
    if isinstance(rafts, str) or not rafts:
        raise ValueError(f"rafts={show_value(rafts)} must be a non-empty sequence of configuration names")
    values = _check_values(DEFAULT_VALUES_S[axis] if values_s is None else values_s, axis, design)
    period = design.period_min_s if period_s is None else period_s
    if tolerances is None:
        from ..proof.tolerances import timing_tolerances

        tolerances = timing_tolerances(design, precision_s=1e-3)
    key = "start_skew_s" if axis == "start-skew" else "clock_offset_s"
    held_key = "clock_offset_s" if axis == "start-skew" else "start_skew_s"
    cert = tolerances[key]
    held = float(cert[held_key] if other_s is None else other_s)
    lattices = [raft(r, design) for r in rafts]
    base = plant if plant is not None else Plant.ideal()

    rows = []
    for v in values:
        sigma, delta = (v, held) if axis == "start-skew" else (held, v)
        pl = dataclasses.replace(base, motors="phase-locked", start_skew_s=sigma, clock_offset_s=delta,
                                 timing_distribution=distribution, name=f"{base.name}, phase-locked")
        least = {k: math.inf for k in _KINDS}
        n_contact, events, cycles, interventions, first = 0, 0, 0, 0, None
        for li, lat in enumerate(lattices):
            for r in range(runs):
                run_seed = seed * 1_000_003 + li * 10_007 + r
                if commands == "wrench":
                    ctrl = RandomWrenchController(lat, design, seed=run_seed, period_s=period)
                    sps = Setpoint(0.0, 0.0)
                else:
                    ctrl = CollectiveController(lat, design)
                    sps = _random_setpoints(np.random.default_rng(run_seed), seconds)
                sim = Simulator(lat, design, controller=ctrl, plant=pl, seed=run_seed)
                res = sim.run(sps, seconds)
                cycles += len(res.decisions)
                interventions += len(res.interventions)
                for name, c in res.monitor.get("least_clearance_per_pair_m", {}).items():
                    kind = name.split(" ")[0]
                    if kind in least and c < least[kind]:
                        least[kind] = float(c)
                if res.contacts:
                    n_contact += 1
                    events += len(res.contacts)
                    if first is None:
                        c = max(res.contacts, key=lambda c: c.depth_m)
                        first = {"raft": lat.name, "run_seed": run_seed, **c.to_dict(),
                                 "shapely_clearance_m": _shapely_check(design, c)}
        finite = [x for x in least.values() if math.isfinite(x)]
        row = {"value_s": v, "start_skew_s": sigma, "clock_offset_s": delta, "runs": runs * len(lattices),
               "cycles": cycles, "guard_interventions": interventions, "runs_with_contact": n_contact,
               "contact_events": events, "least_clearance_m": min(finite) if finite else None,
               "least_clearance_per_kind_m": {k: (x if math.isfinite(x) else None) for k, x in least.items()},
               "first_contact": first}
        rows.append(row)
        if progress is not None:
            lc = row["least_clearance_m"]
            progress(f"{axis} {v * 1e3:g} ms: {n_contact} of {row['runs']} runs touched, least clearance "
                     + ("n/a" if lc is None else f"{lc * 1e3:.2f} mm"))

    safe = cert["safe_up_to"]
    touched = [r["value_s"] for r in rows if r["runs_with_contact"]]
    first_contact = min(touched) if touched else None
    below = [r for r in rows if safe is not None and r["value_s"] <= safe and r["runs_with_contact"]]
    return {
        "model": design.motor_summary("phase-locked"),
        "design": design.name,
        "axis": axis,
        "held": {held_key: held},
        "certified": {"safe_up_to_s": safe, "unsafe_at_s": cert["unsafe_at"], "binding": cert["binding"],
                      "claims": cert["claims"]},
        "rows": rows,
        "first_contact_s": first_contact,
        "last_value_without_contact_s": max((r["value_s"] for r in rows if not r["runs_with_contact"]
                                             and (first_contact is None or r["value_s"] < first_contact)),
                                            default=None),
        "contacts_below_tolerance": sum(r["runs_with_contact"] for r in below),
        "tolerance_over_first_contact": (safe / first_contact if safe is not None and first_contact else None),
        "settings": {"rafts": [lat.name for lat in lattices], "runs_per_raft": runs, "seconds": float(seconds),
                     "seed": seed, "commands": commands,
                     "period_s": float(period) if commands == "wrench" else design.period_s,
                     "distribution": distribution, "plant": base.name,
                     "guard": f"Guard(transition={design.assumed_motor_model!r}, mode='reject')"},
        "seconds": time.perf_counter() - t_start,
    }


def format_timing_sweep(out: dict) -> list[str]:
    """The sweep as text lines (every number with its unit)."""
    axis = out["axis"]
    cert = out["certified"]
    held = ", ".join(f"{k[:-2].replace('_', ' ')} {v * 1e3:g} ms" for k, v in out["held"].items())
    st = out["settings"]
    lines = [f"{out['design']}: {axis} sweep under {out['model']}",
             f"  {len(st['rafts'])} rafts ({', '.join(st['rafts'])}) x {st['runs_per_raft']} runs of "
             f"{st['seconds']:g} s, {st['commands']} commands at T = {st['period_s']:g} s, {held}, "
             f"draws {st['distribution']}, seed {st['seed']}",
             "  certified: " + ("none (fails at 0)" if cert["safe_up_to_s"] is None else
                                f"{', '.join(cert['claims'])} {'hold' if len(cert['claims']) > 1 else 'holds'} for {axis} "
                                f"<= {cert['safe_up_to_s'] * 1e3:.1f} ms"
                                + ("" if cert["unsafe_at_s"] is None else
                                   f" (not provable at {cert['unsafe_at_s'] * 1e3:.1f} ms: {cert['binding']['case']})")),
             f"  {'bound ms':>9} {'runs':>5} {'touched':>7} {'events':>6} {'least mm':>9}  "
             + "  ".join(f"{k:>14}" for k in _KINDS)]
    for r in out["rows"]:
        lc = r["least_clearance_m"]
        per = r["least_clearance_per_kind_m"]
        mark = " *" if cert["safe_up_to_s"] is not None and r["value_s"] <= cert["safe_up_to_s"] else "  "
        lines.append(f"  {r['value_s'] * 1e3:9.1f} {r['runs']:5d} {r['runs_with_contact']:7d} {r['contact_events']:6d} "
                     f"{'n/a' if lc is None else f'{lc * 1e3:9.3f}':>9}{mark}"
                     + "  ".join(f"{'n/a' if per[k] is None else f'{per[k] * 1e3:.3f}':>14}" for k in _KINDS))
    fc = out["first_contact_s"]
    lines.append("  (* within the certified tolerance; clearances in mm, least over all runs and pairs of that kind)")
    if fc is None:
        lines.append("  no run touched on this grid")
    else:
        r = next(r for r in out["rows"] if r["value_s"] == fc)["first_contact"]
        lines.append(f"  first contact at {axis} {fc * 1e3:g} ms (the deepest of the first run that touched): {r['raft']} run seed {r['run_seed']}, {r['kind']} "
                     f"boats {r['boat_a']}-{r['boat_b']} at t = {r['t_deepest_s']:.3f} s, depth "
                     f"{r['depth_m'] * 1e3:.2f} mm, phi = ({r['phi_a_rad']:.4f}, {r['phi_b_rad']:.4f}) rad "
                     f"(shapely {r['shapely_clearance_m'] * 1e3:.2f} mm)")
        if out["tolerance_over_first_contact"] is not None:
            lines.append(f"  the certified tolerance is {out['tolerance_over_first_contact'] * 100:.0f} % of the first "
                         f"sampled contact (last bound without contact: "
                         f"{out['last_value_without_contact_s'] * 1e3:g} ms)"
                         if out["last_value_without_contact_s"] is not None else "")
    n_below = out["contacts_below_tolerance"]
    lines.append(f"  runs with contact within the certified tolerance: {n_below}"
                 + (" (a finding: the proof or the plant is wrong)" if n_below else ""))
    return lines


def plot_timing_sweep(out: dict, path, *, fmt: str = "png", dpi: int = 150):
    """Least clearance per pair kind against the swept bound, contacts marked, the certified tolerance a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..proof.figures import save_figure

    xs = np.array([r["value_s"] for r in out["rows"]]) * 1e3
    fig, ax = plt.subplots(figsize=(7.0, 4.3))
    for k in _KINDS:
        ys = [r["least_clearance_per_kind_m"][k] for r in out["rows"]]
        if all(y is None for y in ys):
            continue
        ax.plot(xs, [np.nan if y is None else 1e3 * y for y in ys], marker=".", label=k)
    hit = [r for r in out["rows"] if r["runs_with_contact"]]
    if hit:
        ax.plot([r["value_s"] * 1e3 for r in hit], [1e3 * r["least_clearance_m"] for r in hit], "kx", ms=7,
                label="runs touched (monitor)")
    ax.axhline(0.0, color="k", lw=0.8)
    safe = out["certified"]["safe_up_to_s"]
    if safe is not None:
        ax.axvline(safe * 1e3, color="tab:red", ls="--", label=f"certified tolerance {safe * 1e3:.1f} ms")
    fc = out.get("first_contact_s")
    if fc is not None:
        ax.axvline(fc * 1e3, color="0.4", ls=":", label=f"first sampled contact {fc * 1e3:g} ms")
    st = out["settings"]
    held = ", ".join(f"{k[:-2].replace('_', ' ')} {v * 1e3:g} ms" for k, v in out["held"].items())
    ax.set_xlabel(f"{out['axis'].replace('-', ' ')} bound [ms]")
    ax.set_ylabel("least clearance over the runs [mm]")
    ax.set_title(f"{out['design']}: {out['model']}\nsimulated {', '.join(st['rafts'])}, {st['runs_per_raft']} runs "
                 f"x {st['seconds']:g} s each, {st['commands']} commands at T = {st['period_s']:g} s, {held}",
                 fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = save_figure(fig, path, fmt=fmt, dpi=dpi)
    plt.close(fig)
    return p
