"""The closed loop with general waveforms: holonomic controller -> guard (general) -> boats -> water -> tracker.

:class:`GeneralSimulator` is :class:`~modboat_verify.sim.simulator.Simulator`
for :class:`~modboat_verify.model.general.GeneralCommand` s (the paper's path
is untouched):

- every command goes through ``Guard(lattice, design, waveform="general")``
  (or a guard given); only the guard's command reaches the boats;
- the motors follow ``phi_i(t) = phi0_i + A_i cos(w t + phase_i)`` for one
  period, after a change from the previous cycle's boundary angles
  ``phi0 + A cos(phase)`` to the next cycle's under the plant's motor option
  (as for the paper's commands: ``synchronized``, ``equal-speed``,
  ``random-timing``, or ``phase-locked`` with each boat's start delay in
  ``[0, sigma]`` and clock offset in ``[0, delta]``: a boat whose clock runs
  late stays on its old cycle, then holds its boundary angle, until its change
  starts; it holds its new start angle until its clock starts the cycle);
- thrust: the cycle-averaged force along the centreline of
  :func:`~modboat_verify.model.holonomic.general_wrench` (the same model the
  controller plans with), each boat's magnitude times ``max(1 + sigma eps, 0)``
  per cycle (the plant's ``thrust_noise``) and the plant's intra-cycle
  modulation ``1 - a cos(2 w t)`` on all three wrench components, the wake
  factor by the plant's wake model (``forward``: counted from the front of the
  column; ``travel``: from the rear for boats whose force points aft;
  ``none``); no centreline-change disturbance (the paper's flip disturbance is
  defined for flips between 0 and pi only);
- the :class:`~modboat_verify.sim.monitor.ContactMonitor` (shapely) sees every
  pair at every step, with the rate bounds of each segment.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import show_value
from ..model.design import TailDesign
from ..model.general import GeneralCommand
from ..model.holonomic import HolonomicController, HolonomicObservation, HolonomicSetpoint, _wake_alpha
from ..model.lattice import Lattice
from .monitor import ContactMonitor
from .plant import Plant, _num, draw_timing
from .result import SimResult
from .simulator import CommandGuard, Decision, Simulator, _Track

__all__ = ["GeneralSimulator", "holonomic_controller", "guard_screen", "HOLONOMIC_CONFIGS", "holonomic_experiments",
           "holonomic_figure"]


def holonomic_controller(lattice: Lattice, design: TailDesign | None = None, *, amplitude_max: float = 1.5,
                         cells: int = 32, margin: float = 0.0, **kwargs: Any) -> HolonomicController:
    """A :class:`HolonomicController` with its admissible-set tables computed for ``amplitude_max``.

    Parameters
    ----------
    lattice : Lattice
    design : TailDesign, optional
    amplitude_max : float, rad
        The planning amplitude (tables for it).
    cells : int
        Cells per axis of each table (:func:`~modboat_verify.proof.admissible.admissible_sets`).
    margin : float, m
    **kwargs
        The controller's other parameters.
    """
    from ..proof.admissible import admissible_sets

    if not isinstance(lattice, Lattice):
        raise ValueError(f"lattice={show_value(lattice)} must be a Lattice")
    d = design if design is not None else TailDesign.modboat()
    if not isinstance(d, TailDesign):
        raise ValueError(f"design={show_value(design)} must be a TailDesign")
    m = _num("margin", margin, lo=0.0)
    a = _num("amplitude_max", amplitude_max, lo=0.0, hi=d.amplitude_max)
    if not a > d.amplitude_deadzone:
        raise ValueError(f"amplitude_max={show_value(a)} rad must exceed the dead zone {d.amplitude_deadzone!r} rad")
    reach = 2.0 * d.r_max + m
    x, y = np.asarray(lattice.x), np.asarray(lattice.y)
    idx = {b: i for i, b in enumerate(lattice.ids)}
    kinds = sorted({k for k, p, q in lattice.pairs_within(reach)
                    if math.hypot(x[idx[p]] - x[idx[q]], y[idx[p]] - y[idx[q]]) < reach})
    tables = {k: admissible_sets(d, k, a, n=cells, margin=m) for k in kinds}
    return HolonomicController(lattice, tables, d, amplitude_max=a, margin=m, **kwargs)


def guard_screen(guard) -> Callable[[GeneralCommand], bool] | None:
    """``screen(command) -> bool``: would ``guard`` (``waveform="general"``) pass ``command`` now?

    The same three checks as the guard's decision (the cycle under the
    declared clock offset, the cycle change from the present state under the
    declared motor model, a stop plan from the state it leads to), with the
    guard's own code and budget, without deciding: nothing is logged and the
    guard's state does not change.  None for a guard that is not a general one
    (the controller then plans without a screen; the guard still decides).
    """
    g = getattr(guard, "_general", None)
    if g is None:
        return None

    def screen(command: GeneralCommand) -> bool:
        try:
            st = g.parse(command)
            if not g.cycle(st)[0]:
                return False
            if not g.jump(g.boundary(g.state), g.boundary(st))[0]:
                return False
            return g._stop_plan(st) is not None
        except Exception:  # noqa: BLE001 - a screen that cannot decide does not pass (the guard decides anyway)
            return False

    return screen


def _general_guard(lattice, design, margin, transition):
    from ..runtime.guard import Guard

    return Guard(lattice, design, margin=margin, transition=transition, waveform="general")


class GeneralSimulator(Simulator):
    """:class:`Simulator` for general commands from a :class:`HolonomicController`.

    Parameters
    ----------
    lattice : Lattice
    controller : HolonomicController, optional
        Default :func:`holonomic_controller` ``(lattice, design, margin=margin)``.
    guard : object with ``check(command) -> decision``, optional
        Default ``Guard(lattice, design, margin=margin, transition=transition, waveform="general")``.
    screen : bool
        The controller screens its candidates with the guard's own checks
        (:func:`guard_screen`) before proposing one (default); False: it
        proposes its best candidate and the guard alone decides.
    **kwargs
        ``design``, ``plant``, ``mocap``, ``tank``, ``dt``, ``seed``,
        ``margin``, ``transition``, ``monitor``: as for :class:`Simulator`.
    """

    def __init__(self, lattice: Lattice, design: TailDesign | None = None, *,
                 controller: HolonomicController | None = None, guard: CommandGuard | None = None,
                 transition: str | None = None, margin: float = 0.0, screen: bool = True, **kwargs: Any) -> None:
        if not isinstance(lattice, Lattice):
            raise ValueError(f"lattice={show_value(lattice)} must be a Lattice")
        if controller is not None and not isinstance(controller, HolonomicController):
            raise ValueError(f"controller={show_value(controller)} must be a HolonomicController")
        if not isinstance(screen, bool):
            raise ValueError(f"screen={show_value(screen)} must be True or False")
        self.screen = screen
        if "guard_mode" in kwargs:
            raise ValueError("guard_mode: the general guard only rejects (no repair)")
        d = design if design is not None else TailDesign.modboat()
        if not isinstance(d, TailDesign):
            raise ValueError(f"design={show_value(design)} must be a TailDesign")
        tr = transition if transition is not None else d.assumed_motor_model
        m = _num("margin", margin, lo=0.0)
        if guard is None:
            guard = _general_guard(lattice, d, m, tr)
        super().__init__(lattice, d, guard=guard, transition=tr, margin=m, **kwargs)
        self.controller = controller if controller is not None else holonomic_controller(lattice, d, margin=m)
        if self.controller.lattice != lattice:
            raise ValueError("controller: its lattice is not the simulator's")

    # -------------------------------------------------------------- pieces
    def _general_forces(self, cmd: GeneralCommand, rng) -> np.ndarray:
        """Per boat ``(fx, fy)`` (N, body frame), noise drawn as for the paper's commands."""
        d, pl = self.design, self.plant
        mag = d.thrust_slope * pl.thrust_scale * np.maximum(cmd.amplitudes - d.amplitude_deadzone, 0.0)
        mag = mag * _wake_alpha(self.lattice, d, cmd.phi0, pl.wake)
        if pl.thrust_noise:
            mag = mag * np.maximum(1.0 + pl.thrust_noise * rng.standard_normal(mag.size), 0.0)
        return np.stack([-mag * np.sin(cmd.phi0), mag * np.cos(cmd.phi0)], axis=1)

    @staticmethod
    def _waveform(cmd: GeneralCommand | None, t0: float, offsets: np.ndarray, n: int, *, hold_before: bool):
        """Angles of ``cmd`` begun at ``t0`` on each boat's clock (``offsets`` s late)."""
        if cmd is None:
            return lambda times: np.zeros((np.asarray(times).size, n))
        phi0, amp, ph, w = cmd.phi0, cmd.amplitudes, cmd.phases, cmd.omega
        bnd = phi0 + amp * np.cos(ph)
        off = np.asarray(offsets, dtype=float)

        def angles(times):
            tt = np.asarray(times, dtype=float)[:, None] - t0 - off[None, :]
            wave = phi0[None, :] + amp[None, :] * np.cos(w * tt + ph[None, :])
            if hold_before:
                return np.where(tt > 0.0, wave, bnd[None, :])
            return wave

        return angles

    def _change_plan(self, prev_cmd, prev_t0, prev_off, cmd, t_c, rng):
        """Steps, angle and rate functions of one cycle change, or None when nothing moves."""
        n, dt = self.lattice.n, self.dt
        a1 = cmd.boundary
        old_wave = self._waveform(prev_cmd, prev_t0, prev_off, n, hold_before=False)
        a0 = np.zeros(n) if prev_cmd is None else prev_cmd.boundary
        t_end_old = t_c

        def old(times):  # each boat on its old cycle until its own clock ends it, then at its boundary angle
            tt = np.asarray(times, dtype=float)
            late = tt[:, None] - t_end_old - np.asarray(prev_off)[None, :] < 0.0
            return np.where(late, old_wave(tt), a0[None, :])

        motors = self.motors
        if motors == "phase-locked":
            rate, sigma, _ = self.timing
            delays = draw_timing(rng, n, sigma, self.plant.timing_distribution)
            speeds = np.full(n, rate)
        elif motors == "random-timing":
            dur = np.abs(a1 - a0) / self.plant.motor_speed
            delays = rng.uniform(0.0, 1.0, n) * float(dur.max())
            speeds = self.plant.motor_speed * rng.uniform(0.5, 1.0, n)
        else:
            delays = np.zeros(n)
            speeds = np.full(n, self.plant.motor_speed)
        p = np.diagonal(old(t_c + delays)).copy()
        move = a1 - p
        if motors == "synchronized":
            total = float(np.abs(move).max()) / self.plant.motor_speed
            speeds = np.where(np.abs(move) > 0, np.abs(move) / max(total, 1e-300), self.plant.motor_speed)
        span = np.abs(move) / speeds
        total = float((delays + span).max())
        if total <= 0.0:
            return None
        steps = max(1, int(math.ceil(total / dt - 1e-9)))
        t_end = t_c + steps * dt

        def angles(times):
            tt = np.asarray(times, dtype=float)
            local = tt[:, None] - t_c - delays[None, :]
            moving = p[None, :] + np.sign(move)[None, :] * np.minimum(speeds[None, :] * np.maximum(local, 0.0),
                                                                      np.abs(move)[None, :])
            out = np.where(local >= 0.0, moving, old(tt))
            return np.where((tt >= t_end - 1e-12)[:, None], a1[None, :], out)

        w_old = 0.0 if prev_cmd is None else prev_cmd.omega
        a_old = np.zeros(n) if prev_cmd is None else prev_cmd.amplitudes
        bound = np.maximum(np.where(span > 0, speeds, 0.0), a_old * w_old)

        def rates(times):
            return np.broadcast_to(bound, (max(np.asarray(times).size - 1, 0), n))

        return steps, angles, rates

    # -------------------------------------------------------------- run
    def run(self, setpoints: HolonomicSetpoint | Callable[[float], HolonomicSetpoint], seconds: float, *,
            initial_offset: ArrayLike | None = None) -> SimResult:
        """Run the loop for ``seconds`` (see :meth:`Simulator.run`); set points are :class:`HolonomicSetpoint` s.

        The result's ``v_d`` holds the set point's surge velocity (NaN when it
        holds a position), ``theta_des`` its yaw; ``info["sway_d"]`` per cycle
        the sway velocity asked for.
        """
        seconds = _num("seconds", seconds, lo=0.0, lo_open=True, hi=3600.0)
        schedule = self._schedule(setpoints, HolonomicSetpoint)
        rng = np.random.default_rng(self.seed)
        lat, d, dt = self.lattice, self.design, self.dt
        n_boats = lat.n
        mass = lat.mass * (1.0 + self.plant.added_mass)
        inertia = lat.inertia * (1.0 + self.plant.added_inertia)
        c_l, c_s, c_r = self._drag
        bx = np.asarray(lat.x, dtype=float)
        by = np.asarray(lat.y, dtype=float)
        self.controller.reset()
        self.controller.applied(GeneralCommand.from_arrays(lat.ids, [0.0] * n_boats, [0.0] * n_boats,
                                                           [0.0] * n_boats, d.period_s))  # at rest on 0
        screen = guard_screen(self.guard) if self.screen else None
        monitor = ContactMonitor(lat, d, margin=self.margin) if self.use_monitor else None
        s = self._start_state(initial_offset)
        t = 0.0
        n_total = int(math.floor(seconds / dt + 1e-9))
        decisions: list[Decision] = []
        solves: list[dict] = []
        step = 0
        prev_cmd, prev_t0 = None, 0.0
        locked = self.motors == "phase-locked"
        delta_b = self.timing[2] if locked else 0.0
        prev_off = np.zeros(n_boats)
        ended_by = "time"
        last_obs = self._observe(s, rng)
        track = _Track(s, n_boats, last_obs, ("v_d", "theta_des", "sway_d"))

        while step < n_total:
            sp = schedule(t)
            labels = {"v_d": np.nan if sp.velocity is None else sp.velocity[0],
                      "theta_des": np.nan if sp.theta_des is None else sp.theta_des,
                      "sway_d": np.nan if sp.velocity is None else sp.velocity[1]}
            x, y, th, v_surge, u_sway, om = (float(v) for v in last_obs)
            c, sn = math.cos(th), math.sin(th)
            obs = HolonomicObservation(x, y, th, u_sway * c - v_surge * sn, u_sway * sn + v_surge * c, om, t)
            proposed = self.controller.step(obs, sp, screen=screen)
            solves.append(dict(self.controller.last or {}))
            dec = self.guard.check(proposed)
            applied = dec.command if isinstance(dec.command, dict) else dec.command.to_dict()
            cmd = GeneralCommand.from_dict(applied).ordered(lat.ids)
            if str(dec.verdict) != "pass":
                self.controller.applied(cmd)
            decisions.append(Decision(t, str(dec.verdict), self._reason(dec), proposed.to_dict(), cmd.to_dict()))

            offsets = draw_timing(rng, n_boats, delta_b, self.plant.timing_distribution) if locked else np.zeros(n_boats)
            segments = []
            plan = self._change_plan(prev_cmd, prev_t0, prev_off, cmd, t, rng)
            if plan is not None:
                segments.append(("slew", plan))
            segments.append(("cycle", None))
            forces = self._general_forces(cmd, rng)
            fx_b, fy_b = forces[:, 0], forces[:, 1]
            for kind, seg in segments:
                if step >= n_total:
                    break
                if kind == "slew":
                    n_seg, angles_fn, rates_fn = seg
                    p = (mass, inertia, c_l, c_s, c_r, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                else:
                    n_seg = int(round(cmd.period_s / dt))
                    angles_fn = self._waveform(cmd, t, offsets, n_boats, hold_before=True)
                    r = cmd.amplitudes * cmd.omega

                    def rates_fn(times, r=r):
                        return np.broadcast_to(r, (max(np.asarray(times).size - 1, 0), r.size))

                    cycle_t0 = t
                    p = (mass, inertia, c_l, c_s, c_r, float(fy_b.sum()), float((bx * fy_b - by * fx_b).sum()),
                         0.0, 0.0, self.plant.thrust_oscillation, 2.0 * cmd.omega, t, float(fx_b.sum()))
                s, t, step, hit = self._segment(track, s, t, step, n_total, n_seg, p, angles_fn, rates_fn, monitor,
                                                rng, labels)
                last_obs = track.meas[-1]
                if hit is not None:
                    ended_by = "wall"
                    break
            if ended_by == "wall":
                break
            prev_cmd, prev_t0, prev_off = cmd, cycle_t0, offsets

        contacts = monitor.finish() if monitor is not None else []
        info = {
            "config": lat.name or lat.to_ascii(), "design": d.name, "dt_s": dt, "seed": self.seed,
            "seconds": seconds, "waveform": "general", "transition": self.transition, "plant_motors": self.motors,
            "plant_timing": None if self.timing is None else {
                "slew_rate_rad_per_s": self.timing[0], "start_skew_s": self.timing[1],
                "clock_offset_s": self.timing[2], "distribution": self.plant.timing_distribution},
            "margin_m": self.margin, "plant": self.plant.to_dict(),
            "true_drag": {"c_l_kg_per_m": c_l, "c_r_kg_m2": c_r, "c_s_kg_per_m": c_s},
            "mocap": self.mocap.to_dict(), "tank": self.tank.to_dict() if self.tank is not None else None,
            "guard": type(self.guard).__module__ + "." + type(self.guard).__name__,
            "controller": {"amplitude_max_rad": self.controller.amplitude_max, "phase_rad": self.controller.phase,
                           "pairs": [list(p) for p in self.controller.pairs]},
            "solves": solves,
            "sway_d": track.label("sway_d").tolist(),
        }
        return track.result(decisions, contacts, monitor, ended_by, lat, info)

    @staticmethod
    def _reason(decision) -> str:
        reasons = getattr(decision, "reasons", None)
        if reasons:
            return "; ".join(str(r) for r in reasons)
        return str(getattr(decision, "reason", "") or "")


# ---------------------------------------------------------------------- experiments
#: the configurations of :func:`holonomic_experiments`: the paper's L and a 3 x 3 raft
HOLONOMIC_CONFIGS = ("L", "3x3")


def _lattice(name: str) -> Lattice:
    if name == "3x3":
        lat = Lattice.from_ascii("###\n###\n###")
        return lat
    return Lattice.from_file(name)


def _run_metrics(r: SimResult, *, sway_d: float | None, settle_s: float) -> dict:
    st = r.state
    disp = np.hypot(st[:, 0] - st[0, 0], st[:, 1] - st[0, 1])
    th = st[:, 2]
    c, sn = np.cos(th), np.sin(th)
    sway = st[:, 3] * c + st[:, 4] * sn
    surge = -st[:, 3] * sn + st[:, 4] * c
    late = r.t >= settle_s
    out = {
        "final_drift_m": float(disp[-1]),
        "max_drift_m": float(disp.max()),
        "final_yaw_rad": float(th[-1]),
        "guard_interventions": int(sum(1 for d in r.decisions if d.verdict != "pass")),
        "decisions": len(r.decisions),
        "contacts": len(r.contacts),
        "least_clearance_m": r.monitor.get("least_clearance_m") if isinstance(r.monitor, dict) else None,
    }
    if sway_d is not None:
        e = sway[late] - sway_d
        out.update({"sway_d_m_s": sway_d, "sway_mean_m_s": float(sway[late].mean()),
                    "sway_rms_error_m_s": float(np.sqrt(np.mean(e * e))),
                    "surge_rms_m_s": float(np.sqrt(np.mean(surge[late] ** 2)))})
    return out


def holonomic_experiments(configs=HOLONOMIC_CONFIGS, *, seconds: float = 60.0, sway_m_s: float = 0.02,
                          seed: int = 0, plant: Plant | None = None, settle_s: float | None = None, yaw_weight: float = 0.3,
                          max_step_rad: float = 0.35, screen: bool = True, keep_results: bool = False) -> dict:
    """The holonomic controller against the paper's on two tasks, per configuration.

    ``yaw-hold``: turn by pi; the holonomic controller holds the start
    position, the paper's has only its yaw loop (``Setpoint(None, pi)``,
    the paper's yaw-step protocol).  ``sway``: a sideways velocity
    ``sway_m_s`` (m/s, +x starboard) at constant yaw; the paper's controller
    is asked for surge 0 at yaw 0 (it has no sway input).

    Parameters
    ----------
    configs : sequence of str
        Configuration names (``"3x3"``: a 3 x 3 raft).
    seconds : float, s
        Each run.
    sway_m_s : float, m/s
    seed : int
    plant : Plant, optional
        Default :meth:`Plant.tank` (10 % thrust noise, full stroke modulation,
        the flip disturbance of the paper's commands).
    settle_s : float or None, s
        Tracking errors are measured after this; default ``min(20, seconds / 3)``.
    yaw_weight : float
        The holonomic controller's yaw weight (position first).
    max_step_rad : float, rad
        The holonomic controller's largest centreline change per cycle.
    screen : bool
        The holonomic controller screens its candidates with the guard's checks (:func:`guard_screen`).
    keep_results : bool
        Also return the :class:`SimResult` s under ``"results"`` (for the figure).

    Returns
    -------
    dict
        ``{"configs": {name: {"yaw-hold": {"holonomic": metrics, "paper": metrics}, "sway": {...}}}, ...}``.
    """
    from ..model.controller import Setpoint
    from .simulator import Simulator

    seconds = _num("seconds", seconds, lo=0.0, lo_open=True, hi=3600.0)
    sway_m_s = _num("sway_m_s", sway_m_s, lo=-0.2, hi=0.2)
    settle_s = min(20.0, seconds / 3.0) if settle_s is None else _num("settle_s", settle_s, lo=0.0, hi=seconds)
    yaw_weight = _num("yaw_weight", yaw_weight, lo=0.0)
    plant = plant if plant is not None else Plant.tank()
    if not isinstance(screen, bool):
        raise ValueError(f"screen={show_value(screen)} must be True or False")
    out: dict = {"screen": screen, "max_step_rad": max_step_rad, "yaw_weight": yaw_weight, "seconds": seconds, "sway_m_s": sway_m_s, "seed": seed, "settle_s": settle_s,
                 "plant": plant.to_dict(), "configs": {}}
    results: dict = {}
    for name in configs:
        if not isinstance(name, str):
            raise ValueError(f"configs: {show_value(name)} must be a configuration name")
        lat = _lattice(name)
        ctl = holonomic_controller(lat, weights=(1.0, 1.0, yaw_weight), max_step_rad=max_step_rad)
        row: dict = {}
        tasks = {
            "yaw-hold": (HolonomicSetpoint(math.pi, position=(0.0, 0.0)), Setpoint(None, math.pi), None),
            "sway": (HolonomicSetpoint(0.0, velocity=(0.0, sway_m_s)), Setpoint(0.0, 0.0), sway_m_s),
        }
        for task, (hsp, psp, sway_d) in tasks.items():
            gen = GeneralSimulator(lat, controller=ctl, plant=plant, seed=seed, screen=screen)
            rh = gen.run(hsp, seconds)
            rp = Simulator(lat, plant=plant, seed=seed).run(psp, seconds)
            mh = _run_metrics(rh, sway_d=sway_d, settle_s=settle_s)
            for key, field in (("solve_ms", "solve_s"), ("solve_cpu_ms", "solve_cpu_s")):
                v = [s_[field] for s_ in rh.info["solves"] if field in s_]
                for q, name_q in ((50, "p50"), (99, "p99")):
                    mh[f"{key}_{name_q}"] = float(np.percentile(v, q) * 1e3) if v else math.nan
                mh[f"{key}_max"] = float(np.max(v) * 1e3) if v else math.nan
            row[task] = {"holonomic": mh, "paper": _run_metrics(rp, sway_d=sway_d, settle_s=settle_s)}
            results[(name, task)] = (rh, rp)
        out["configs"][name] = row
    if keep_results:
        out["results"] = results
    return out


def holonomic_figure(out: dict, path) -> None:
    """Paths of the yaw-hold runs and sway velocities of the sway runs, holonomic against the paper's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = out["results"]
    names = list(out["configs"])
    fig, axes = plt.subplots(2, len(names), figsize=(5.0 * len(names), 8.0), squeeze=False)
    for j, name in enumerate(names):
        ax = axes[0, j]
        for label, r, style in (("holonomic", res[(name, "yaw-hold")][0], "-"),
                                ("paper's", res[(name, "yaw-hold")][1], "--")):
            ax.plot(r.state[:, 0] - r.state[0, 0], r.state[:, 1] - r.state[0, 1], style, label=label)
        ax.plot([0], [0], "k+")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{name}: turn by pi, COM path")
        ax.legend()
        ax = axes[1, j]
        for label, r, style in (("holonomic", res[(name, "sway")][0], "-"), ("paper's", res[(name, "sway")][1], "--")):
            th = r.state[:, 2]
            ax.plot(r.t, r.state[:, 3] * np.cos(th) + r.state[:, 4] * np.sin(th), style, label=label)
        ax.axhline(out["sway_m_s"], color="k", lw=0.8, label="asked")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("sway velocity (m/s)")
        ax.set_title(f"{name}: sideways velocity")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
