"""The simulated water: the raft's plant, the motion-capture model and the tank."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import show_value
from ..model.allocation import drag_at_width, drag_coefficients
from ..model.design import TailDesign
from ..model.lattice import Lattice

__all__ = ['WAKE_MODELS', 'PLANT_MOTORS', 'TIMING_DISTRIBUTIONS', 'Plant', 'MotionCapture', 'Tank', 'draw_timing']

#: How the wake is ordered: by the raft's forward axis, by the direction of travel, or not at all.
WAKE_MODELS = ("forward", "travel", "none")
#: what simulated motors do between cycles (see :class:`Plant`)
PLANT_MOTORS = ("synchronized", "equal-speed", "phase-locked", "random-timing")
#: how the phase-locked plant draws each boat's start delay and clock offset within their bounds
TIMING_DISTRIBUTIONS = ("uniform", "extremes")
#: when the phase-locked plant draws each boat's clock offset: at every cycle change, or once per run
CLOCK_OFFSET_DRAWS = ("cycle", "run")


def _num(name: str, v, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}={show_value(v)} must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name}={show_value(v)} must be finite")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name}={show_value(v)} must be {'>' if lo_open else '>='} {show_value(lo)}")
    if hi is not None and v > hi:
        raise ValueError(f"{name}={show_value(v)} must be <= {show_value(hi)}")
    return v


@dataclasses.dataclass(frozen=True)
class Plant:
    """What the simulated water and boats do (everything the controller does not know).

    Attributes
    ----------
    c_l, c_r, c_s : float or None (kg/m, kg m^2, kg/m)
        True surge, yaw and sway drag; None: by projection (``C_L`` at
        ``width_x``, ``C_R`` at ``max(width_x, width_y)``, ``C_S`` = the
        ``C_L`` table at ``width_y``).
    drag_scale : float
        Multiplies all three (e.g. 1.2 for a configuration whose real drag the
        projection underestimates, as the paper reports for non-parallel ones).
    thrust_scale : float
        True thrust slope / the design's slope (the slope is an estimate).
    thrust_noise : float
        Relative standard deviation of each boat's per-cycle thrust.
    thrust_oscillation : float in [0, 1]
        Intra-cycle thrust modulation ``1 - a cos(2 w t)``.
    switch_force_n, switch_torque_nm : float (N, N m)
        Centreline-change disturbance during a flipping boat's slew.
    switch_noise : float
        Relative standard deviation of each disturbance.
    wake : {"forward", "travel", "none"}
        Which boats' thrust the wake reduces: ``"forward"`` (the paper's
        table, counted from the front of each column), ``"travel"`` (counted
        along each boat's direction of travel), ``"none"``.
    motor_speed : float, rad/s
        Slew speed of a motor between cycles.
    motors : {"synchronized", "equal-speed", "phase-locked", "random-timing"} or None
        What the simulated motors do between cycles: all slew over one
        common interval (the largest jump at ``motor_speed``); each slews at
        ``motor_speed``, all starting together; ``phase-locked``: the
        design's motor model with drawn timing errors (below); or each starts
        after its own random delay and slews at its own random speed in
        ``[0.5, 1] motor_speed`` (seeded).  None (default): what the guard's
        motor model says (``independent`` is simulated as ``random-timing``).
    start_skew_s, clock_offset_s : float or None, s
        ``phase-locked`` only: the bounds within which each boat's start delay
        at a cycle change and its waveform clock offset are drawn (two boats
        then differ by at most the bound).  None (default): the design's
        declared ``[motors]`` values (0 where it declares none).
    slew_rate_rad_per_s : float or None, rad/s
        ``phase-locked`` only: every motor's slew rate; None (default): the
        design's declared rate, else ``motor_speed``.
    timing_distribution : {"uniform", "extremes"}
        ``phase-locked`` only: how each delay and offset is drawn in
        ``[0, bound]``: uniformly (default), or at 0 or the bound with
        probability 1/2 each (the largest pairwise differences, as often as
        possible: the sweep's choice).
    clock_offset_draw : {"cycle", "run"}
        ``phase-locked`` only: draw each boat's clock offset anew for every
        cycle (default: each cycle's command restarts the waveform with its own
        latency) or once per run (a clock that runs steadily off).
    added_mass, added_inertia : float
        Hydrodynamic added mass and yaw inertia as fractions of ``m`` and
        ``I`` (the water the raft drags along; the controller's model has
        none).  Default 0.
    yaw_drag_scale : float
        Multiplies ``C_R`` only (on top of ``drag_scale``): the tank's yaw
        damping while turning under power, which the impulse-fit table may
        not hold.  Default 1.
    name : str
        What the plant is called in tables and figures (``"ideal"``,
        ``"tank"``, ``"calibrated"``, ...).

    Examples
    --------
    >>> Plant.ideal().thrust_noise, Plant.tank().thrust_oscillation
    (0.0, 1.0)
    """

    c_l: float | None = None
    c_r: float | None = None
    c_s: float | None = None
    drag_scale: float = 1.0
    thrust_scale: float = 1.0
    thrust_noise: float = 0.0
    thrust_oscillation: float = 0.0
    switch_force_n: float = 0.0
    switch_torque_nm: float = 0.0
    switch_noise: float = 0.0
    wake: str = "forward"
    motor_speed: float = 10.0
    motors: str | None = None
    start_skew_s: float | None = None
    clock_offset_s: float | None = None
    slew_rate_rad_per_s: float | None = None
    timing_distribution: str = "uniform"
    clock_offset_draw: str = "cycle"
    added_mass: float = 0.0
    added_inertia: float = 0.0
    yaw_drag_scale: float = 1.0
    name: str = "custom"

    def __post_init__(self):
        for f in ("c_l", "c_r", "c_s"):
            v = getattr(self, f)
            if v is not None:
                object.__setattr__(self, f, _num(f, v, lo=0.0, lo_open=True))
        object.__setattr__(self, "drag_scale", _num("drag_scale", self.drag_scale, lo=0.0, lo_open=True))
        object.__setattr__(self, "thrust_scale", _num("thrust_scale", self.thrust_scale, lo=0.0))
        object.__setattr__(self, "thrust_noise", _num("thrust_noise", self.thrust_noise, lo=0.0, hi=1.0))
        object.__setattr__(
            self, "thrust_oscillation", _num("thrust_oscillation", self.thrust_oscillation, lo=0.0, hi=1.0)
        )
        object.__setattr__(self, "switch_force_n", _num("switch_force_n", self.switch_force_n, lo=0.0))
        object.__setattr__(self, "switch_torque_nm", _num("switch_torque_nm", self.switch_torque_nm, lo=0.0))
        object.__setattr__(self, "switch_noise", _num("switch_noise", self.switch_noise, lo=0.0, hi=1.0))
        object.__setattr__(self, "motor_speed", _num("motor_speed", self.motor_speed, lo=0.0, lo_open=True))
        object.__setattr__(self, "added_mass", _num("added_mass", self.added_mass, lo=0.0, hi=10.0))
        object.__setattr__(self, "added_inertia", _num("added_inertia", self.added_inertia, lo=0.0, hi=10.0))
        object.__setattr__(self, "yaw_drag_scale",
                           _num("yaw_drag_scale", self.yaw_drag_scale, lo=0.0, lo_open=True, hi=1000.0))
        if not isinstance(self.name, str) or len(self.name) > 200:
            raise ValueError(f"name={show_value(self.name)} must be a string of at most 200 characters")
        if self.motors is not None and self.motors not in PLANT_MOTORS:
            raise ValueError(f"motors={show_value(self.motors)} is unknown; choose one of {', '.join(PLANT_MOTORS)} or None")
        if self.wake not in WAKE_MODELS:
            raise ValueError(f"wake={show_value(self.wake)} is unknown; choose one of {', '.join(WAKE_MODELS)}")
        for f in ("start_skew_s", "clock_offset_s"):
            v = getattr(self, f)
            if v is not None:
                object.__setattr__(self, f, _num(f, v, lo=0.0, hi=1.0))
        if self.slew_rate_rad_per_s is not None:
            object.__setattr__(self, "slew_rate_rad_per_s",
                               _num("slew_rate_rad_per_s", self.slew_rate_rad_per_s, lo=0.0, lo_open=True, hi=1e4))
        if self.timing_distribution not in TIMING_DISTRIBUTIONS:
            raise ValueError(f"timing_distribution={show_value(self.timing_distribution)} is unknown; choose one of "
                             f"{', '.join(TIMING_DISTRIBUTIONS)}")
        if self.clock_offset_draw not in CLOCK_OFFSET_DRAWS:
            raise ValueError(f"clock_offset_draw={show_value(self.clock_offset_draw)} is unknown; choose one of "
                             f"{', '.join(CLOCK_OFFSET_DRAWS)}")
        timing = (self.start_skew_s, self.clock_offset_s, self.slew_rate_rad_per_s)
        if self.motors not in (None, "phase-locked") and any(v is not None for v in timing):
            raise ValueError(f"start_skew_s, clock_offset_s and slew_rate_rad_per_s={show_value(timing)} apply only "
                             f"to motors='phase-locked' (or None, following the guard), not motors={show_value(self.motors)}")

    @classmethod
    def ideal(cls) -> "Plant":
        """The controller's own model, noiseless: projection drag, the design's thrust map, no disturbances."""
        return cls(name="ideal")

    @classmethod
    def tank(cls) -> "Plant":
        """Our stand-in for the paper's tank: 10 % thrust noise, full stroke modulation, flip disturbances."""
        return cls(
            thrust_noise=0.10,
            thrust_oscillation=1.0,
            switch_force_n=0.05,
            switch_torque_nm=0.002,
            switch_noise=0.3,
            name="tank",
        )

    def drag(self, lattice: Lattice, design: TailDesign) -> tuple[float, float, float]:
        """True ``(C_L kg/m, C_R kg m^2, C_S kg/m)`` of a configuration."""
        if not isinstance(design, TailDesign):
            raise ValueError(f"design={show_value(design)} must be a TailDesign")
        proj = drag_coefficients(lattice, design)
        c_l = self.c_l if self.c_l is not None else proj.c_l
        c_r = self.c_r if self.c_r is not None else proj.c_r
        c_s = self.c_s if self.c_s is not None else drag_at_width(design.drag_c_l, lattice.width_y, degree=1)[0]
        return c_l * self.drag_scale, c_r * self.drag_scale * self.yaw_drag_scale, c_s * self.drag_scale

    def timing(self, design: TailDesign) -> tuple[float, float, float]:
        """``(slew rate rad/s, start skew bound s, clock offset bound s)`` of the phase-locked plant for a design.

        The plant's own values where it gives them, else the design's
        declared ``[motors]`` values (0 s where it declares no skew; the slew
        rate falls back to ``motor_speed``).

        Raises
        ------
        ValueError
            A clock offset bound above a quarter of the design's shortest
            period (the phase-locked model's bands hold up to there only).
        """
        if not isinstance(design, TailDesign):
            raise ValueError(f"design={show_value(design)} must be a TailDesign")
        rate = self.slew_rate_rad_per_s
        if rate is None:
            rate = design.slew_rate if design.slew_rate is not None else self.motor_speed
        sigma = self.start_skew_s if self.start_skew_s is not None else (design.start_skew_s or 0.0)
        delta = self.clock_offset_s if self.clock_offset_s is not None else (design.clock_offset_s or 0.0)
        if delta > design.period_min_s / 4.0:
            raise ValueError(f"clock_offset_s={show_value(delta)} s is more than a quarter of the design's shortest "
                             f"period ({design.period_min_s / 4:g} s)")
        return float(rate), float(sigma), float(delta)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def draw_timing(rng: np.random.Generator, n: int, bound_s: float, distribution: str = "uniform") -> np.ndarray:
    """``n`` start delays or clock offsets in ``[0, bound_s]`` (s), drawn from ``rng``.

    Two draws then differ by at most ``bound_s``: the bound of the
    phase-locked model is on the difference of two boats.  A zero bound
    returns zeros and draws nothing (the run is then the zero-skew plant's,
    random numbers included).

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
        How many (one per boat).
    bound_s : float, s
        Finite, >= 0.
    distribution : {"uniform", "extremes"}
        Uniform in ``[0, bound_s]``, or ``0`` / ``bound_s`` with probability 1/2 each.

    Returns
    -------
    ndarray (n,), s

    Raises
    ------
    ValueError
        A bad count, bound or distribution.

    Examples
    --------
    >>> d = draw_timing(np.random.default_rng(0), 5, 0.01)
    >>> bool(((d >= 0) & (d <= 0.01)).all()), draw_timing(np.random.default_rng(0), 2, 0.0).tolist()
    (True, [0.0, 0.0])
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng={show_value(rng)} must be a numpy.random.Generator")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n={show_value(n)} must be a non-negative integer")
    bound = _num("bound_s", bound_s, lo=0.0)
    if distribution not in TIMING_DISTRIBUTIONS:
        raise ValueError(f"distribution={show_value(distribution)} is unknown; choose one of "
                         f"{', '.join(TIMING_DISTRIBUTIONS)}")
    if bound == 0.0 or n == 0:
        return np.zeros(int(n))
    if distribution == "uniform":
        return np.minimum(rng.uniform(0.0, bound, int(n)), bound)
    return np.where(rng.random(int(n)) < 0.5, 0.0, bound)


@dataclasses.dataclass(frozen=True)
class MotionCapture:
    """The simulated tracker (the paper's OptiTrack: planar pose and velocity at 120 Hz).

    Attributes
    ----------
    rate_hz : float, Hz
    position_noise_m, yaw_noise_rad, velocity_noise_m_s, yaw_rate_noise_rad_s : float
        Standard deviations of independent Gaussian noise per sample.

    Examples
    --------
    >>> MotionCapture.ideal().position_noise_m
    0.0
    """

    rate_hz: float = 120.0
    position_noise_m: float = 0.0
    yaw_noise_rad: float = 0.0
    velocity_noise_m_s: float = 0.0
    yaw_rate_noise_rad_s: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "rate_hz", _num("rate_hz", self.rate_hz, lo=0.0, lo_open=True))
        for f in ("position_noise_m", "yaw_noise_rad", "velocity_noise_m_s", "yaw_rate_noise_rad_s"):
            object.__setattr__(self, f, _num(f, getattr(self, f), lo=0.0))

    @classmethod
    def ideal(cls) -> "MotionCapture":
        """Noiseless 120 Hz tracking."""
        return cls()

    @classmethod
    def optitrack(cls) -> "MotionCapture":
        """Typical marker-tracking noise: 0.5 mm, 0.005 rad, 2 mm/s, 0.02 rad/s."""
        return cls(position_noise_m=0.0005, yaw_noise_rad=0.005, velocity_noise_m_s=0.002, yaw_rate_noise_rad_s=0.02)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Tank:
    """A rectangular tank whose walls end a run (the paper's is 4.5 m x 3.0 m).

    World frame: x in ``[0, width_m]``, y in ``[0, length_m]``; the run starts
    with the COM at ``start_m`` and yaw ``start_yaw_rad`` (0: surge along +y).

    Examples
    --------
    >>> Tank().length_m, Tank().start_m
    (4.5, (1.5, 0.75))
    """

    width_m: float = 3.0
    length_m: float = 4.5
    start_m: tuple[float, float] = (1.5, 0.75)
    start_yaw_rad: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "width_m", _num("width_m", self.width_m, lo=0.0, lo_open=True))
        object.__setattr__(self, "length_m", _num("length_m", self.length_m, lo=0.0, lo_open=True))
        try:
            sx, sy = self.start_m
        except (TypeError, ValueError):
            raise ValueError(f"start_m={show_value(self.start_m)} must be (x, y) in m") from None
        sx, sy = _num("start_m[0]", sx), _num("start_m[1]", sy)
        if not (0 < sx < self.width_m and 0 < sy < self.length_m):
            raise ValueError(f"start_m={show_value((sx, sy))} must lie inside the tank [0, {self.width_m}] x [0, {self.length_m}] m")
        object.__setattr__(self, "start_m", (sx, sy))
        object.__setattr__(self, "start_yaw_rad", _num("start_yaw_rad", self.start_yaw_rad))

    def to_dict(self) -> dict:
        return {"width_m": self.width_m, "length_m": self.length_m, "start_m": list(self.start_m),
                "start_yaw_rad": self.start_yaw_rad}


# ---------------------------------------------------------------------- dynamics
def _rk4_segment(s, n, dt, t0, p):
    """Integrate ``n`` fixed RK4 steps from state ``s``; returns the (n + 1, 6) states.

    ``p``: (m, I, c_l, c_s, c_r, Fy0, tau0, Fx0, taux, osc_a, w2, tc[, Fxg]) with thrust
    ``(Fy0, tau0[, Fxg]) * (1 - osc_a cos(w2 (t - tc)))`` and constant ``Fx0, taux``.
    Plain floats and the math module: ~10 us a step, no compilation.
    """
    m, inertia, c_l, c_s, c_r, fy0, tau0, fx0, taux, osc, w2, tc = p[:12]
    fxg = p[12] if len(p) > 12 else 0.0  # a sway thrust modulated like fy0 (general commands)
    cos, sin = math.cos, math.sin

    def deriv(t, x, y, th, vx, vy, om):
        c, sn = cos(th), sin(th)
        u = vx * c + vy * sn
        v = -vx * sn + vy * c
        g = 1.0 - osc * cos(w2 * (t - tc)) if osc else 1.0
        fx = (fx0 + fxg * g if fxg else fx0) - c_s * abs(u) * u
        fy = fy0 * g - c_l * abs(v) * v
        tq = tau0 * g + taux - c_r * abs(om) * om
        return vx, vy, om, (fx * c - fy * sn) / m, (fx * sn + fy * c) / m, tq / inertia

    out = np.empty((n + 1, 6))
    x, y, th, vx, vy, om = (float(v) for v in s)
    out[0] = (x, y, th, vx, vy, om)
    h = dt
    for i in range(n):
        t = t0 + i * h
        k1 = deriv(t, x, y, th, vx, vy, om)
        a = 0.5 * h
        k2 = deriv(t + a, x + a * k1[0], y + a * k1[1], th + a * k1[2], vx + a * k1[3], vy + a * k1[4], om + a * k1[5])
        k3 = deriv(t + a, x + a * k2[0], y + a * k2[1], th + a * k2[2], vx + a * k2[3], vy + a * k2[4], om + a * k2[5])
        k4 = deriv(t + h, x + h * k3[0], y + h * k3[1], th + h * k3[2], vx + h * k3[3], vy + h * k3[4], om + h * k3[5])
        b = h / 6.0
        x += b * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        y += b * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        th += b * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        vx += b * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
        vy += b * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4])
        om += b * (k1[5] + 2 * k2[5] + 2 * k3[5] + k4[5])
        out[i + 1] = (x, y, th, vx, vy, om)
    return out
