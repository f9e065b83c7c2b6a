"""A closed-loop tank simulator: controller → guard → boats → water → motion capture → controller.

One run couples the paper's :class:`~modboat_verify.model.controller.CollectiveController`,
the runtime :class:`~modboat_verify.runtime.guard.Guard`, a planar rigid-body model of
the docked configuration and a simulated motion-capture system; an
independent :class:`~modboat_verify.sim.monitor.ContactMonitor` watches the tails.

The loop (one decision per waveform cycle, as in the paper's Sec. V)
-------------------------------------------------------------------
1. At a cycle boundary the controller reads the latest motion-capture sample
   (surge velocity, yaw, yaw rate) and proposes a :class:`CycleCommand`.
2. The guard checks it against the previous command and answers pass,
   repaired or rejected; **only the guard's command reaches the boats**.
3. The motors move from the previous cycle's end angles to the new cycle's
   start angles (:func:`~modboat_verify.model.waveform.boundary_angles`) under the
   plant's motor option (:attr:`Plant.motors`; by default the guard's motor
   model, which by default is the design's declared one): ``synchronized``,
   every moving motor slews linearly over one common interval, as long as
   the largest jump needs at ``motor_speed``; ``equal-speed``, every motor
   slews at ``motor_speed``, all starting together; ``phase-locked`` (the
   paper's Assumption 1 with timing errors, below); ``random-timing`` (the
   guard's ``independent``), each motor starts after its own seeded random
   delay and slews at its own random speed in ``[0.5, 1] motor_speed``.  No
   thrust is produced while the tails slew; this is where the
   centreline-change disturbance acts.
4. The motors then follow the waveform ``phi_i(t) = phi0_i + A_i cos(wt) cos(phi0_i)``
   for one period ``T`` while the boats produce thrust.

Phase-locked motors (docs/model.md, :mod:`modboat_verify.kernel.bands`)
--------------------------------------------------------------------
Slew rate ``s``, start-skew bound ``sigma``, clock-offset bound ``delta``
(:meth:`Plant.timing`).  At every cycle change each boat draws a start
delay ``s_i`` in ``[0, sigma]``, and (every cycle, or once per run) a clock
offset ``delta_i`` in ``[0, delta]`` (:func:`~modboat_verify.sim.plant.draw_timing`).
With the change due at ``t_c``:

- boat ``i`` runs its cycle on its own clock: ``phi0 + A cos(w (t - t_k -
  delta_i)) cos(phi0)`` from ``t_k + delta_i``, and holds its cycle-boundary
  angle once its cycle is over;
- it starts the change at ``t_c + s_i`` from wherever it is then (still on
  its old cycle when its clock runs later than its start delay: within
  ``A (1 - cos(w delta))`` of its boundary angle), slews straight to the next
  cycle's start angle at ``s``, and holds it;
- the next cycle begins when every boat has started its change and the
  last motor has arrived (``t_c + max_i(s_i + |q_i - p_i| / s)`` with
  ``p_i`` where boat ``i`` starts and ``q_i`` its next start angle, rounded
  up to a whole step), each boat's waveform ``delta_i`` after it (it holds
  ``q_i`` until then).

So two boats start a change at most ``sigma`` apart and their waveforms run
at most ``delta`` apart, as the design's model states; with ``sigma = delta
= 0`` the motors are the equal-speed ones at the slew rate (arriving motors
hold until the step ends instead of being slowed to fill it).

Dynamics (docs/conventions.md §4, paper eqs. eom-y, eom-yaw, plus sway)
-------------------------------------------------------
The configuration is one rigid body with mass ``m = N m_1`` and inertia ``I``
about the COM (parallel axis).  In the body frame S (+y surge, +x starboard),
with surge velocity ``v``, sway velocity ``u`` and yaw rate ``Omega``::

    m dV/dt = R(theta) [F_x - C_S |u| u,  F_y - C_L |v| v]
    I dOmega/dt = tau - C_R |Omega| Omega

integrated in the world frame (so no Coriolis terms are needed).  ``C_L``
and ``C_R`` are, by default, the controller's own drag by projection; the
sway drag has no measurement in the paper, so we use the same projection
rule turned a quarter: **``C_S`` is the parallel ``C_L`` table at
``width_y``** (the boats a sideways motion pushes against).  Each can be
overridden in :class:`Plant` (e.g. a plant whose true drag differs from the
controller's model).

Thrust.  Boat ``i`` on centreline ``phi0_i`` with amplitude ``A_i`` produces,
along +y, ``s_i alpha(k_i) k_thrust (A_i - A_dz)_+ (1 + sigma eps_i)`` with
``s_i = +1`` for ``phi0 = 0`` and ``-1`` for ``phi0 = pi`` (docs/conventions.md §4's thrust
map and wake table; ``eps_i`` standard normal, drawn once per boat and
cycle).  With ``thrust_oscillation = a`` the thrust within a cycle is
``f_i (1 - a cos(2 w t))``: two strokes per cycle, the mean unchanged
(``a = 1`` is the ``sin^2`` profile of a flapping tail whose thrust follows
the tail speed).  The module forces act at the boats' ``x_i``, so the
configuration feels ``F_y = sum f_i`` and ``tau = sum x_i f_i``.

Centreline-change disturbance (paper Sec. VI).  When a boat's centreline
flips, its tail sweeps through the water; the paper reports sideways forces
and yaw torques that make a turning-in-place configuration drift along its
x axis.  We model it phenomenologically: during the boat's slew a lateral
force ``-switch_force_n sign(sin phi_mid)`` along x_S acts at the boat (the
reaction of the water the tip pushes aside; the paper's waveform keeps every
boundary angle in ``[0, pi]``, so every flip sweeps the starboard side and
the push is always to port — a systematic drift), and a yaw torque
``-switch_torque_nm sign(delta phi)`` (the reaction of spinning the bottom
body), both scaled by ``(1 + sigma eps)``.  Defaults are off in
:meth:`Plant.ideal` and moderate in :meth:`Plant.tank`; they are not
calibrated against the tank.

Integration.  Classical RK4 with a fixed step ``dt`` (default ``1/120 s``,
one motion-capture frame; the paper's ``T = 1.5 s`` is exactly 180 steps).
A transition lasts a whole number of steps (rounded up).  The monitor sees
every step, and bisects between steps where the Lipschitz bound demands it.

Motion capture.  At ``rate_hz`` (default 120 Hz, a multiple of the step) the
tracker reports world position, yaw and velocities with independent Gaussian
noise (:class:`MotionCapture`); the surge velocity the controller sees is the
measured world velocity projected on the measured heading.

Tank.  Optionally (:class:`Tank`) the run ends when any boat's top body
(radius ``r_t``) touches a wall of the ``4.5 m x 3.0 m`` tank.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..errors import show_value
from ..model.command import CycleCommand
from ..model.controller import CollectiveController, Observation, Setpoint
from ..model.design import TailDesign, wrap_angle
from ..model.lattice import Lattice
from ..model.waveform import boundary_angles
from .monitor import ContactMonitor
from .plant import WAKE_MODELS, MotionCapture, Plant, Tank, _num, _rk4_segment, draw_timing
from .result import SimResult

__all__ = ['Simulator', 'SimResult', 'Decision', 'CommandGuard', 'setpoint_schedule', 'simulate', 'DEFAULT_DT',
           'WAKE_MODELS']

#: The integrator's default fixed step (s): one motion-capture frame at 120 Hz.
DEFAULT_DT = 1.0 / 120.0
_TRANSITIONS = ("synchronized", "equal-speed", "independent", "phase-locked")
_PLANT_OF_GUARD = {"synchronized": "synchronized", "equal-speed": "equal-speed", "independent": "random-timing",
                   "phase-locked": "phase-locked"}


@dataclasses.dataclass(frozen=True)
class Decision:
    """One cycle's decision as the simulator logs it."""

    time_s: float
    verdict: str
    reason: str
    proposed: dict
    applied: dict

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class CommandGuard(Protocol):
    """What :class:`Simulator` asks of a guard (a :class:`~modboat_verify.runtime.guard.Guard` or a stand-in).

    ``check(command)`` answers with a decision that has ``verdict``,
    ``command`` (what to apply: a :class:`CycleCommand` or its dict form) and
    ``reasons`` or ``reason``.  A ``transition`` attribute, when the guard has
    one, is the motor model the simulator follows.
    """

    def check(self, command: CycleCommand, /) -> Any: ...


def setpoint_schedule(steps: Sequence) -> Callable[[float], Setpoint]:
    """A piecewise-constant set point from ``[(t_start_s, Setpoint), ...]``.

    Before the first ``t_start`` the first set point holds.

    Raises
    ------
    ValueError
        Empty, unsorted, or not (time, Setpoint) pairs.

    Examples
    --------
    >>> f = setpoint_schedule([(0.0, Setpoint(0.04, 0.0)), (45.0, Setpoint(0.04, math.pi))])
    >>> f(50.0).theta_des == math.pi
    True
    """
    items = list(steps)
    if not items:
        raise ValueError("steps=[] must hold at least one (t_start_s, Setpoint)")
    times = []
    for i, it in enumerate(items):
        if not (isinstance(it, (tuple, list)) and len(it) == 2 and isinstance(it[1], Setpoint)):
            raise ValueError(f"steps[{i}]={show_value(it)} must be (t_start_s, Setpoint)")
        times.append(_num(f"steps[{i}].t_start_s", it[0]))
    if any(b < a for a, b in zip(times, times[1:])):
        raise ValueError(f"step times {show_value(times)} s must be non-decreasing")
    sps = [it[1] for it in items]

    def at(t: float) -> Setpoint:
        k = 0
        for j, ts in enumerate(times):
            if t >= ts:
                k = j
        return sps[k]

    at.steps = list(zip(times, sps))  # type: ignore[attr-defined]
    return at


def _reason_of(decision) -> str:
    reasons = getattr(decision, "reasons", None)
    if reasons:
        return "; ".join(str(r) for r in reasons)
    return str(getattr(decision, "reason", "") or "")


class _Track:
    """What one run of the loop accumulates: times, states, angles, per-sample labels, tracker samples."""

    def __init__(self, s: np.ndarray, n_boats: int, first_measurement, labels: Sequence[str]) -> None:
        self.ts, self.states, self.phis = [np.array([0.0])], [s[None, :]], [np.zeros((1, n_boats))]
        self.labels: dict[str, list] = {k: [] for k in labels}
        self.meas_t, self.meas = [0.0], [first_measurement]

    def add(self, seg_t, seg_s, seg_phi, labels: dict) -> None:
        self.ts.append(seg_t[1:])
        self.states.append(seg_s[1:])
        self.phis.append(seg_phi[1:])
        for k, v in labels.items():
            self.labels[k].append(np.full(seg_t.size - 1, v))

    def label(self, key: str) -> np.ndarray:
        """The label per sample; the first sample (t = 0) takes the first segment's."""
        parts = self.labels[key]
        return np.concatenate([np.array([parts[0][0] if parts and parts[0].size else np.nan])] + parts)

    def result(self, decisions, contacts, monitor, ended_by, lattice, info) -> SimResult:
        return SimResult(
            t=np.concatenate(self.ts), state=np.concatenate(self.states), t_measured=np.array(self.meas_t),
            measured=np.array(self.meas), phi=np.concatenate(self.phis), v_d=self.label("v_d"),
            theta_des=self.label("theta_des"), decisions=decisions, contacts=contacts,
            monitor=monitor.summary() if monitor is not None else {}, ended_by=ended_by, lattice=lattice, info=info,
        )


def _default_guard(lattice, design, margin, transition, mode="reject"):
    from ..runtime.guard import Guard

    return Guard(lattice, design, margin=margin, transition=transition, mode=mode)


# ---------------------------------------------------------------------- simulator
class Simulator:
    """The closed loop of one configuration in the simulated tank.

    Parameters
    ----------
    lattice : Lattice
        At least two columns wide (the controller needs it).
    design : TailDesign, optional
        Default the paper's.
    controller : CollectiveController, optional
        Default ``CollectiveController(lattice, design)``.
    guard : object with ``check(command) -> decision`` (:class:`CommandGuard`), optional
        Default ``Guard(lattice, design, margin=margin, transition=transition,
        mode="reject")``.  Its ``transition`` attribute, when present, is the
        motor model the simulator follows (a guard without one: ``transition``).
    plant : Plant, optional
        Default :meth:`Plant.ideal`.
    mocap : MotionCapture, optional
        Default :meth:`MotionCapture.ideal`.
    tank : Tank, optional
        Walls that end the run; default none (open water, start at the origin).
    dt : float, s
        Integrator step; ``mocap.rate_hz * dt`` must make the tracker period a
        whole number of steps.
    seed : int
        Seeds every random draw (thrust noise, disturbances, tracker noise,
        independent slew delays): equal seeds give equal runs.
    margin : float, m
        Clearance margin of the default guard and of the monitor.
    transition : {"synchronized", "equal-speed", "independent", "phase-locked"} or None
        Motor model of the default guard; None (default): the design's
        declared model (:attr:`TailDesign.assumed_motor_model`).
    guard_mode : {"reject", "repair"}
        Mode of the default guard (``repair`` stages cycle changes it cannot
        prove in one jump, see docs/guard.md).
    monitor : bool
        Run the contact monitor.

    Examples
    --------
    >>> sim = Simulator(Lattice.from_file("parallel-2"), seed=1)
    >>> r = sim.run(setpoint_schedule([(0.0, Setpoint(0.04, None))]), seconds=6.0)
    >>> r.ended_by, len(r.decisions) >= 3, r.contacts
    ('time', True, [])
    """

    def __init__(
        self,
        lattice: Lattice,
        design: TailDesign | None = None,
        *,
        controller: CollectiveController | None = None,
        guard: CommandGuard | None = None,
        plant: Plant | None = None,
        mocap: MotionCapture | None = None,
        tank: Tank | None = None,
        dt: float = DEFAULT_DT,
        seed: int = 0,
        margin: float = 0.0,
        transition: str | None = None,
        guard_mode: str = "reject",
        monitor: bool = True,
    ) -> None:
        if not isinstance(lattice, Lattice):
            raise ValueError(f"lattice={show_value(lattice)} must be a Lattice")
        self.lattice = lattice.check_controllable()
        if design is not None and not isinstance(design, TailDesign):
            raise ValueError(f"design={show_value(design)} must be a TailDesign")
        self.design = design if design is not None else TailDesign.modboat()
        if controller is not None and not isinstance(controller, CollectiveController):
            raise ValueError(f"controller={show_value(controller)} must be a CollectiveController")
        self.controller = controller if controller is not None else CollectiveController(lattice, self.design)
        if transition is None:
            transition = self.design.assumed_motor_model
        if transition not in _TRANSITIONS:
            raise ValueError(f"transition={show_value(transition)} is unknown; choose one of {', '.join(_TRANSITIONS)}")
        self.margin = _num("margin", margin, lo=0.0)
        if guard_mode not in ("reject", "repair"):
            raise ValueError(f"guard_mode={show_value(guard_mode)} is unknown; choose 'reject' or 'repair'")
        self.guard = guard if guard is not None else _default_guard(lattice, self.design, self.margin, transition,
                                                                    guard_mode)
        if not callable(getattr(self.guard, "check", None)):
            raise ValueError(f"guard={show_value(self.guard)} must have a check(command) method")
        self.transition = getattr(self.guard, "transition", transition)
        if self.transition not in _TRANSITIONS:
            raise ValueError(f"the guard's transition={show_value(self.transition)} is not a known motor model")
        self.plant = plant if plant is not None else Plant.ideal()
        if not isinstance(self.plant, Plant):
            raise ValueError(f"plant={show_value(plant)} must be a Plant")
        self.motors = self.plant.motors if self.plant.motors is not None else _PLANT_OF_GUARD[self.transition]
        given = {f: getattr(self.plant, f) for f in ("start_skew_s", "clock_offset_s", "slew_rate_rad_per_s")
                 if getattr(self.plant, f) is not None}
        if given and self.motors != "phase-locked":
            raise ValueError(f"the plant's {show_value(given)} apply to phase-locked motors only; these follow "
                             f"motors={show_value(self.motors)} (give Plant(motors='phase-locked'))")
        #: (slew rate rad/s, start skew bound s, clock offset bound s) of phase-locked motors, else None
        self.timing = self.plant.timing(self.design) if self.motors == "phase-locked" else None
        self.mocap = mocap if mocap is not None else MotionCapture.ideal()
        if not isinstance(self.mocap, MotionCapture):
            raise ValueError(f"mocap={show_value(mocap)} must be a MotionCapture")
        if tank is not None and not isinstance(tank, Tank):
            raise ValueError(f"tank={show_value(tank)} must be a Tank")
        self.tank = tank
        self.dt = _num("dt", dt, lo=0.0, lo_open=True)
        if self.dt > 0.1:
            raise ValueError(f"dt={show_value(self.dt)} s is too coarse; use <= 0.1 s")
        ratio = 1.0 / (self.mocap.rate_hz * self.dt)
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"mocap rate_hz={show_value(self.mocap.rate_hz)} and dt={show_value(self.dt)} s: the tracker period must be a whole number of steps"
            )
        self._mocap_every = int(round(ratio))
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed={show_value(seed)} must be a non-negative integer")
        self.seed = int(seed)
        self.use_monitor = bool(monitor)
        c_l, c_r, c_s = self.plant.drag(lattice, self.design)
        self._drag = (c_l, c_s, c_r)
        ks = {"forward": lattice.k, "travel": None, "none": (1,) * lattice.n}[self.plant.wake]
        self._k_forward = np.asarray(lattice.k)
        self._k_rear = np.asarray(lattice.k_rear)
        self._k_fixed = None if ks is None else np.asarray(ks)

    # -------------------------------------------------------------- pieces
    def _thrust(self, cmd: CycleCommand, rng) -> np.ndarray:
        d = self.design
        phi0 = cmd.phi0
        amp = cmd.amplitudes
        if self._k_fixed is None:
            k = np.where(phi0 != 0.0, self._k_rear, self._k_forward)
        else:
            k = self._k_fixed
        alpha = np.array([d.alpha_of(int(v)) for v in k])
        f = d.thrust_slope * self.plant.thrust_scale * np.maximum(amp - d.amplitude_deadzone, 0.0) * alpha
        if self.plant.thrust_noise:
            f = f * np.maximum(1.0 + self.plant.thrust_noise * rng.standard_normal(f.size), 0.0)
        return np.where(phi0 == 0.0, f, -f)

    def _observe(self, s, rng) -> np.ndarray:
        mc = self.mocap
        x, y, th, vx, vy, om = s
        if mc.position_noise_m:
            x += mc.position_noise_m * rng.standard_normal()
            y += mc.position_noise_m * rng.standard_normal()
        if mc.yaw_noise_rad:
            th += mc.yaw_noise_rad * rng.standard_normal()
        if mc.velocity_noise_m_s:
            vx += mc.velocity_noise_m_s * rng.standard_normal()
            vy += mc.velocity_noise_m_s * rng.standard_normal()
        if mc.yaw_rate_noise_rad_s:
            om += mc.yaw_rate_noise_rad_s * rng.standard_normal()
        c, sn = math.cos(th), math.sin(th)
        return np.array([x, y, float(wrap_angle(th)), -vx * sn + vy * c, vx * c + vy * sn, om])

    def _wall_hit(self, states) -> int | None:
        if self.tank is None:
            return None
        th = states[:, 2][:, None]
        bx = np.asarray(self.lattice.x)[None, :]
        by = np.asarray(self.lattice.y)[None, :]
        wx = states[:, 0][:, None] + bx * np.cos(th) - by * np.sin(th)
        wy = states[:, 1][:, None] + bx * np.sin(th) + by * np.cos(th)
        r = self.design.r_t
        out = (wx - r < 0) | (wx + r > self.tank.width_m) | (wy - r < 0) | (wy + r > self.tank.length_m)
        rows = np.nonzero(out.any(axis=1))[0]
        return int(rows[0]) if rows.size else None

    # -------------------------------------------------------------- run
    # -------------------------------------------------------------- the loop's shared parts
    @staticmethod
    def _schedule(setpoints, kind: type) -> Callable[[float], Any]:
        """``f(t) -> set point`` from a fixed set point of type ``kind`` or a function of time."""
        if isinstance(setpoints, kind):
            fixed = setpoints
            return lambda t: fixed
        if callable(setpoints):
            def at(t):
                sp = setpoints(t)
                if not isinstance(sp, kind):
                    raise ValueError(f"setpoints({show_value(t)}) returned {show_value(sp)}; expected a {kind.__name__}")
                return sp
            return at
        raise ValueError(f"setpoints={show_value(setpoints)} must be a {kind.__name__} or a function of time returning one")

    def _start_state(self, initial_offset) -> np.ndarray:
        """The state ``(x, y, yaw, vx, vy, omega)`` a run starts from (the tank's start, plus an offset)."""
        if self.tank is not None:
            s = np.array([self.tank.start_m[0], self.tank.start_m[1], self.tank.start_yaw_rad, 0.0, 0.0, 0.0])
        else:
            s = np.zeros(6)
        if initial_offset is not None:
            off = np.asarray(initial_offset, dtype=float)
            if off.shape != (6,) or not np.all(np.isfinite(off)):
                raise ValueError(f"initial_offset={show_value(initial_offset)} must be 6 finite numbers (x, y, yaw, vx, vy, omega)")
            s = s + off
        return s

    def _segment(self, track: "_Track", s, t: float, step: int, n_total: int, n_seg: int, p, angles_fn, rates_fn,
                 monitor, rng, labels: dict):
        """Integrate one segment (a cycle change or a cycle) of at most ``n_seg`` steps: the body, the motor
        angles, a wall, the monitor, the tracker; appended to ``track``.  Returns ``(s, t, step, wall_hit)``."""
        dt = self.dt
        n_seg = min(n_seg, n_total - step)
        seg_t = t + dt * np.arange(n_seg + 1)
        seg_s = _rk4_segment(s, n_seg, dt, t, p)
        seg_phi = angles_fn(seg_t)
        hit = self._wall_hit(seg_s)
        if hit is not None:
            seg_t, seg_s, seg_phi = seg_t[: hit + 1], seg_s[: hit + 1], seg_phi[: hit + 1]
        if monitor is not None and seg_t.size > 1:
            monitor.observe(seg_t, seg_phi, rates=rates_fn(seg_t), angles_at=angles_fn)
        track.add(seg_t, seg_s, seg_phi, labels)
        for j in range(1, seg_t.size):
            if (step + j) % self._mocap_every == 0:
                track.meas_t.append(float(seg_t[j]))
                track.meas.append(self._observe(seg_s[j], rng))
        return seg_s[-1], float(seg_t[-1]), step + seg_t.size - 1, hit

    def run(self, setpoints: Setpoint | Callable[[float], Setpoint], seconds: float, *,
            initial_offset: ArrayLike | None = None) -> SimResult:
        """Run the loop for ``seconds`` of simulated time (or until a wall).

        Parameters
        ----------
        setpoints : Setpoint or callable
            A fixed :class:`Setpoint`, or ``f(t_s) -> Setpoint`` (see
            :func:`setpoint_schedule`), read at each cycle boundary.
        seconds : float, s
            Run length, in ``(0, 3600]``.
        initial_offset : sequence of 6 float, optional
            Added to the start state: ``x, y`` (m), yaw (rad), world ``vx,
            vy`` (m/s), yaw rate (rad/s); a raft not quite at rest, as in a
            tank run.

        Returns
        -------
        SimResult

        Raises
        ------
        ValueError
            Bad set points or duration.
        """
        seconds = _num("seconds", seconds, lo=0.0, lo_open=True, hi=3600.0)
        schedule = self._schedule(setpoints, Setpoint)

        rng = np.random.default_rng(self.seed)
        lat, d, dt = self.lattice, self.design, self.dt
        n_boats = lat.n
        m = lat.mass * (1.0 + self.plant.added_mass)
        inertia = lat.inertia * (1.0 + self.plant.added_inertia)
        c_l, c_s, c_r = self._drag
        bx = np.asarray(lat.x, dtype=float)
        by = np.asarray(lat.y, dtype=float)
        self.controller.reset()
        monitor = ContactMonitor(lat, d, margin=self.margin) if self.use_monitor else None
        s = self._start_state(initial_offset)
        t = 0.0
        n_total = int(math.floor(seconds / dt + 1e-9))
        decisions: list[Decision] = []
        step = 0
        prev_cmd = None
        end_angles = np.zeros(n_boats)  # before the first cycle every motor rests at 0 (the stop on phi0 = 0)
        ended_by = "time"
        locked = self.motors == "phase-locked"
        timing_draws: list[dict] = []
        prev_offsets, run_offsets = np.zeros(n_boats), None
        if locked:
            _, sigma_b, delta_b = self.timing
            dist = self.plant.timing_distribution
            if self.plant.clock_offset_draw == "run":
                run_offsets = draw_timing(rng, n_boats, delta_b, dist)
        last_obs = self._observe(s, rng)
        track = _Track(s, n_boats, last_obs, ("v_d", "theta_des"))

        while step < n_total:
            sp = schedule(t)
            labels = {"v_d": np.nan if sp.v_d is None else sp.v_d,
                      "theta_des": np.nan if sp.theta_des is None else sp.theta_des}
            obs = Observation(float(last_obs[3]), float(last_obs[2]), float(last_obs[5]), t)
            proposed = self.controller.step(obs, sp)
            dec = self.guard.check(proposed)
            applied_dict = dec.command if isinstance(dec.command, dict) else dec.command.to_dict()
            cmd = CycleCommand.from_dict(applied_dict).ordered(lat.ids)
            decisions.append(Decision(t, str(dec.verdict), _reason_of(dec),
                                      proposed.to_dict(), cmd.to_dict()))

            # ---- transition: previous cycle's end angles -> this cycle's start angles
            start_angles = boundary_angles(cmd)
            jump = start_angles - end_angles
            segments = []
            if locked:
                delays = draw_timing(rng, n_boats, sigma_b, dist)
                offsets = run_offsets if run_offsets is not None else draw_timing(rng, n_boats, delta_b, dist)
                plan = self._phase_locked_plan(end_angles, start_angles, prev_cmd, prev_offsets, cmd, delays, rng, t)
                if plan is not None:
                    segments.append(("slew", plan))
                timing_draws.append({"t_s": t, "start_delay_s": delays.tolist(), "clock_offset_s": offsets.tolist(),
                                     "change_s": 0.0 if plan is None else plan[0] * dt})
            elif np.any(jump != 0.0):
                segments.append(("slew", self._slew_plan(jump, end_angles, start_angles, prev_cmd, cmd, rng, t)))
            segments.append(("cycle", cmd))
            thrust = self._thrust(cmd, rng)
            for kind, seg in segments:
                if step >= n_total:
                    break
                if kind == "slew":
                    n_seg, angles_fn, rates_fn, fx_b, tq_b = seg
                    p = (m, inertia, c_l, c_s, c_r, 0.0, 0.0, float(fx_b.sum()),
                         float(tq_b.sum() - (by * fx_b).sum()), 0.0, 0.0, 0.0)
                else:
                    n_seg = int(round(cmd.period_s / dt))
                    w = cmd.omega
                    angles_fn = self._cycle_angles(cmd, t, offsets if locked else None)
                    rates_fn = self._cycle_rates(cmd)
                    p = (m, inertia, c_l, c_s, c_r, float(thrust.sum()), float((bx * thrust).sum()), 0.0, 0.0,
                         self.plant.thrust_oscillation, 2.0 * w, t)
                s, t, step, hit = self._segment(track, s, t, step, n_total, n_seg, p, angles_fn, rates_fn, monitor,
                                                rng, labels)
                last_obs = track.meas[-1]
                if hit is not None:
                    ended_by = "wall"
                    break
            if ended_by == "wall":
                break
            end_angles = start_angles  # cos(wT) = 1: the cycle ends where it started
            prev_cmd = cmd
            if locked:
                prev_offsets = offsets

        contacts = monitor.finish() if monitor is not None else []
        info = {
            "config": lat.name or lat.to_ascii(),
            "design": d.name,
            "dt_s": dt,
            "seed": self.seed,
            "seconds": seconds,
            "transition": self.transition,
            "plant_motors": self.motors,
            "motors": d.motor_summary(self.transition),
            "plant_timing": None if self.timing is None else {
                "slew_rate_rad_per_s": self.timing[0], "start_skew_s": self.timing[1],
                "clock_offset_s": self.timing[2], "distribution": self.plant.timing_distribution,
                "clock_offset_draw": self.plant.clock_offset_draw},
            "timing_draws": timing_draws if locked else None,
            "margin_m": self.margin,
            "plant": self.plant.to_dict(),
            "true_drag": {"c_l_kg_per_m": c_l, "c_r_kg_m2": c_r, "c_s_kg_per_m": c_s},
            "controller_drag": self.controller.drag.to_dict(),
            "mocap": self.mocap.to_dict(),
            "tank": self.tank.to_dict() if self.tank is not None else None,
            "guard": type(self.guard).__module__ + "." + type(self.guard).__name__,
            "thrust_slope_n_per_rad": d.thrust_slope,
            "thrust_slope_is_estimate": d.thrust_slope_is_estimate,
        }
        return track.result(decisions, contacts, monitor, ended_by, lat, info)

    # -------------------------------------------------------------- motor models
    @staticmethod
    def _cycle_angles(cmd: CycleCommand, t0: float, offsets: np.ndarray | None = None):
        """Angles of one cycle begun at ``t0``; boat ``i``'s clock ``offsets[i]`` (s) late, holding its start until then."""
        phi0 = cmd.phi0
        amp_s = cmd.amplitudes * np.where(phi0 == 0.0, 1.0, -1.0)
        w = cmd.omega
        if offsets is None or not np.any(offsets):
            def angles(times):
                tt = np.asarray(times, dtype=float) - t0
                return phi0[None, :] + amp_s[None, :] * np.cos(w * tt)[:, None]
            return angles
        off = np.asarray(offsets, dtype=float)

        def angles_late(times):
            tt = np.asarray(times, dtype=float)[:, None] - t0 - off[None, :]
            return phi0[None, :] + amp_s[None, :] * np.where(tt > 0.0, np.cos(w * tt), 1.0)

        return angles_late

    @staticmethod
    def _old_cycle_angles(prev_cmd: CycleCommand | None, t_end: float, offsets: np.ndarray, boundary: np.ndarray):
        """Angles after the previous cycle's nominal end ``t_end``: boat ``i`` on its own clock until
        ``t_end + offsets[i]``, then at its boundary angle (exactly)."""
        if prev_cmd is None:
            return lambda times: np.broadcast_to(boundary, (np.asarray(times).size, boundary.size)).copy()
        phi0 = prev_cmd.phi0
        amp_s = prev_cmd.amplitudes * np.where(phi0 == 0.0, 1.0, -1.0)
        w = prev_cmd.omega
        off = np.asarray(offsets, dtype=float)

        def angles(times):
            rho = np.asarray(times, dtype=float)[:, None] - t_end - off[None, :]  # < 0: still on the old cycle
            return np.where(rho < 0.0, phi0[None, :] + amp_s[None, :] * np.cos(w * rho), boundary[None, :])

        return angles

    def _phase_locked_plan(self, a0, a1, prev_cmd, prev_offsets, cmd, delays, rng, t0):
        """One phase-locked change (see the module docstring); None when no motor moves and no boat waits.

        Returns the steps, angle and rate functions and per-boat lateral force / torque, as :meth:`_slew_plan`.
        """
        dt = self.dt
        rate = self.timing[0]
        old = self._old_cycle_angles(prev_cmd, t0, prev_offsets, a0)
        p = np.diagonal(old(t0 + delays)).copy()  # each boat where it is when its own change starts
        move = a1 - p
        span = np.abs(move) / rate
        total = float((delays + span).max()) if move.size else 0.0
        if total <= 0.0:
            return None
        n = max(1, int(math.ceil(total / dt - 1e-9)))
        t_end = t0 + n * dt
        w_old = 0.0 if prev_cmd is None else prev_cmd.omega
        a_old = np.zeros(move.size) if prev_cmd is None else prev_cmd.amplitudes

        def angles(times):
            tt = np.asarray(times, dtype=float)
            local = tt[:, None] - t0 - delays[None, :]
            moving = p[None, :] + np.sign(move)[None, :] * np.minimum(rate * np.maximum(local, 0.0), np.abs(move)[None, :])
            out = np.where(local >= 0.0, moving, old(tt))
            return np.where((tt >= t_end - 1e-12)[:, None], a1[None, :], out)

        bound = np.maximum(np.where(span > 0, rate, 0.0), a_old * w_old)  # the old cycle's speed before the start

        def rates(times):
            return np.broadcast_to(bound, (max(np.asarray(times).size - 1, 0), bound.size))

        fx = np.zeros(move.size)
        tq = np.zeros(move.size)
        pl = self.plant
        if pl.switch_force_n or pl.switch_torque_nm:
            old_phi0 = prev_cmd.phi0 if prev_cmd is not None else np.zeros(move.size)
            flip = old_phi0 != cmd.phi0
            if flip.any():
                mid = 0.5 * (p + a1)
                noise = (1.0 + pl.switch_noise * rng.standard_normal(move.size) if pl.switch_noise
                         else np.ones(move.size))
                noise = np.maximum(noise, 0.0)
                share = span / (n * dt)
                fx = np.where(flip, -pl.switch_force_n * np.sign(np.sin(mid)) * noise * share, 0.0)
                tq = np.where(flip, -pl.switch_torque_nm * np.sign(move) * noise * share, 0.0)
        return n, angles, rates, fx, tq

    @staticmethod
    def _cycle_rates(cmd: CycleCommand):
        r = cmd.amplitudes * cmd.omega

        def rates(times):
            return np.broadcast_to(r, (max(np.asarray(times).size - 1, 0), r.size))

        return rates

    def _slew_plan(self, jump, a0, a1, prev_cmd, cmd, rng, t0):
        """Steps, angle and rate functions, and per-boat lateral force / torque of one transition."""
        dt, speed = self.dt, self.plant.motor_speed
        dur = np.abs(jump) / speed
        if self.motors == "synchronized":
            total = float(dur.max())
            delay = np.zeros_like(dur)
            span = np.full_like(dur, total)  # all motors share one interval
        elif self.motors == "equal-speed":
            delay = np.zeros_like(dur)
            span = dur.copy()  # each at full speed from the same instant
            total = float(span.max())
        else:
            delay = rng.uniform(0.0, 1.0, dur.size) * float(dur.max())
            span = dur / rng.uniform(0.5, 1.0, dur.size)
            total = float((delay + span).max())
        n = max(1, int(math.ceil(total / dt - 1e-9)))
        scale = n * dt / total if total > 0 else 1.0  # stretch to whole steps
        delay, span = delay * scale, span * scale
        def frac(local):
            with np.errstate(divide="ignore", invalid="ignore"):
                f = (local[:, None] - delay[None, :]) / np.where(span > 0, span, 1.0)[None, :]
            f = np.clip(f, 0.0, 1.0)
            return np.where(span[None, :] > 0, f, 1.0)

        def angles(times):
            local = np.asarray(times, dtype=float) - t0
            return a0[None, :] + frac(local) * jump[None, :]

        rate = np.where(span > 0, np.abs(jump) / np.where(span > 0, span, 1.0), 0.0)

        def rates(times):
            return np.broadcast_to(rate, (max(np.asarray(times).size - 1, 0), rate.size))

        # Centreline-change disturbance: only boats whose phi0 flips.
        fx = np.zeros(jump.size)
        tq = np.zeros(jump.size)
        pl = self.plant
        if pl.switch_force_n or pl.switch_torque_nm:
            old = prev_cmd.phi0 if prev_cmd is not None else np.zeros(jump.size)
            flip = old != cmd.phi0
            if flip.any():
                mid = 0.5 * (a0 + a1)
                noise = 1.0 + pl.switch_noise * rng.standard_normal(jump.size) if pl.switch_noise else np.ones(jump.size)
                noise = np.maximum(noise, 0.0)
                # The force acts during the boat's own slew; spread over the segment with the same impulse.
                share = np.where(n * dt > 0, span / (n * dt), 0.0)
                fx = np.where(flip, -pl.switch_force_n * np.sign(np.sin(mid)) * noise * share, 0.0)
                tq = np.where(flip, -pl.switch_torque_nm * np.sign(jump) * noise * share, 0.0)
        return n, angles, rates, fx, tq


def simulate(lattice: Lattice, setpoints: Setpoint | Callable[[float], Setpoint], seconds: float,
             **kwargs: Any) -> SimResult:
    """``Simulator(lattice, **kwargs).run(setpoints, seconds)`` in one call.

    Examples
    --------
    >>> r = simulate(Lattice.from_file("parallel-3"), Setpoint(None, 0.5), 3.0)
    >>> float(r.t[-1])
    3.0
    """
    return Simulator(lattice, **kwargs).run(setpoints, seconds)
