"""The paper's collective controller (Sec. II-IV, docs/conventions.md §4), one cycle at a time.

Per cycle: the velocity loop gives a commanded surge velocity ``v_c``, the yaw
loop an angular acceleration ``alpha``; the wrench
``b = (C_L |v_c| v_c, I alpha + C_R |Omega| Omega)`` is allocated to module
forces by :func:`~modboat_verify.model.allocation.allocate`; each force becomes a
centreline and an amplitude through the inverse thrust map and a wake rule
(:func:`amplitudes_for_forces`), giving a :class:`CycleCommand`.

Choices the paper leaves open (all parameters, documented in ``docs/model.md``):

- ``wake_rule``: ``"amplitude"`` is the paper's ``A = f0^-1(|f|) / alpha(k)``;
  ``"thrust"`` inverts the thrust map at the wake-reduced demand,
  ``A = f0^-1(|f| / alpha(k))``, which is exact for ``f0(A) = k (A - A_dz)``
  (the paper's rule is exact only for a map through the origin);
  ``"none"`` leaves the wake out, ``A = f0^-1(|f|)`` for every boat (the
  paper's footnote experiment "without hydrodynamic modelling").
- dead zone: ``f0^-1(f) = A_dz + f / k_thrust`` for ``f > zero_force_n``;
  ``A = 0`` for ``|f| <= zero_force_n`` (default ``0.0``: only an exactly
  zero force stops the boat; any other force, however small, gets at least
  ``A_dz``, since below ``A_dz`` the flippers make no thrust at all).
- ``wake_direction``: ``"forward"`` (the paper) counts ``k`` from the front of
  the column; ``"travel"`` counts it from the rear for boats in reverse
  (``phi0 = pi``), whose wake then trails forward (claim R).
- beyond ``k = 3``: ``alpha(k)`` holds the last tabulated value
  (``TailDesign.alpha_of``).
- a disabled loop (``None`` in the setpoint) contributes nothing: no surge
  force, resp. no yaw torque (the drag feed-forward ``C_R |Omega| Omega``
  belongs to the yaw loop and is off with it).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ControlError
from .allocation import DragCoefficients, allocate, drag_coefficients
from .command import BoatCommand, CycleCommand
from .design import TailDesign, wrap_angle
from .lattice import Lattice

__all__ = ['Observation', 'Setpoint', 'CollectiveController', 'WAKE_RULES', 'WAKE_DIRECTIONS', 'wake_ks', 'amplitudes_for_forces', 'command_for_forces', 'command_for_wrench', 'inverse_thrust', 'WakeRules']

WAKE_RULES = ("amplitude", "thrust", "none")
WAKE_DIRECTIONS = ("forward", "travel")


def _real(name: str, v, *, allow_none: bool = False):
    if v is None and allow_none:
        return None
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}={v!r} must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name}={v!r} must be finite")
    return v


@dataclasses.dataclass(frozen=True)
class Observation:
    """What the tracker reports at a cycle boundary.

    Attributes
    ----------
    v_obs : float, m/s
        Surge (+y of S) velocity of the COM.
    theta : float, rad
        Yaw of S in the world frame.
    omega : float, rad/s
        Yaw rate.
    time : float, s
        Monotonic clock; must increase from step to step.
    """

    v_obs: float
    theta: float
    omega: float
    time: float

    def __post_init__(self):
        for f in ("v_obs", "theta", "omega", "time"):
            object.__setattr__(self, f, _real(f, getattr(self, f)))


@dataclasses.dataclass(frozen=True)
class Setpoint:
    """Desired surge velocity (m/s) and yaw (rad); ``None`` disables that loop."""

    v_d: float | None
    theta_des: float | None

    def __post_init__(self):
        object.__setattr__(self, "v_d", _real("v_d", self.v_d, allow_none=True))
        object.__setattr__(self, "theta_des", _real("theta_des", self.theta_des, allow_none=True))


def _check_choice(name: str, value, allowed) -> str:
    if value not in allowed:
        raise ValueError(f"{name}={value!r} is unknown; choose one of {', '.join(map(repr, allowed))}")
    return value


def inverse_thrust(force, design: TailDesign, *, zero_force_n: float = 0.0) -> np.ndarray:
    """Amplitude for a thrust magnitude: ``f0^-1(f) = A_dz + f / k`` (unclipped).

    Parameters
    ----------
    force : float or ndarray, N
        Thrust magnitudes, ``>= 0``.
    design : TailDesign
        ``thrust_slope`` k (N/rad) and ``amplitude_deadzone`` A_dz (rad).
    zero_force_n : float, N
        Forces ``<= zero_force_n`` give ``A = 0`` (dead-zone handling).

    Returns
    -------
    ndarray, rad
    """
    f = np.asarray(force, dtype=float)
    a = design.amplitude_deadzone + f / design.thrust_slope
    return np.where(f <= zero_force_n, 0.0, a)


def wake_ks(lattice: Lattice, phi0, *, wake_direction: str = "forward") -> np.ndarray:
    """Per boat, the ``k`` of the wake model: 1 + boats contiguously upstream in its column.

    ``"forward"`` counts boats ahead (+y), as the paper does; ``"travel"``
    counts boats behind for boats on ``phi0 = pi`` (swimming in reverse).
    """
    _check_choice("wake_direction", wake_direction, WAKE_DIRECTIONS)
    k = np.asarray(lattice.k, dtype=np.int64)
    if wake_direction == "travel":
        rev = np.asarray(phi0, dtype=float) != 0.0
        k = np.where(rev, np.asarray(lattice.k_rear, dtype=np.int64), k)
    return k


class WakeRules(TypedDict, total=False):
    """The keyword arguments of :func:`amplitudes_for_forces`, as ``**rules`` passes them on."""

    wake_rule: str
    wake_direction: str
    zero_force_n: float


def amplitudes_for_forces(
    lattice: Lattice,
    design: TailDesign,
    forces: ArrayLike,
    *,
    wake_rule: str = "amplitude",
    wake_direction: str = "forward",
    zero_force_n: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Centrelines and amplitudes for module forces (paper Sec. III-IV) — no feedback loops.

    Parameters
    ----------
    lattice : Lattice
    design : TailDesign
    forces : ndarray, shape (N,) or (m, N), N
        Module forces in boat order (e.g. from :func:`allocate`), or one row
        of them per command (from :func:`~modboat_verify.model.allocation.allocate_many`);
        each row gives the same bits as on its own.
    wake_rule : {"amplitude", "thrust", "none"}
        ``"amplitude"``: ``A = f0^-1(|f|) / alpha(k)`` (the paper);
        ``"thrust"``: ``A = f0^-1(|f| / alpha(k))``; ``"none"``: no wake
        compensation, ``A = f0^-1(|f|)``.
    wake_direction : {"forward", "travel"}
        How ``k`` is counted (see :func:`wake_ks`).
    zero_force_n : float, N
        ``|f| <= zero_force_n`` gives ``A = 0`` (default: only ``f == 0``).

    Returns
    -------
    phi0 : ndarray, shape of ``forces``, rad
        ``0.0`` where ``f >= 0``, ``math.pi`` where ``f < 0``.
    amplitude : ndarray, shape of ``forces``, rad
        In ``[0, A_max]``.

    Raises
    ------
    ValueError
        Wrong shape, non-finite forces, an unknown rule, or a negative
        ``zero_force_n``.

    Examples
    --------
    >>> d = TailDesign.modboat()
    >>> lat = Lattice.from_file("parallel-2")
    >>> phi0, a = amplitudes_for_forces(lat, d, np.array([0.01, -0.01]))
    >>> phi0.tolist() == [0.0, math.pi], a.round(3).tolist()
    (True, [1.25, 1.25])
    """
    _check_choice("wake_rule", wake_rule, WAKE_RULES)
    zero_force_n = _real("zero_force_n", zero_force_n)
    if zero_force_n < 0:
        raise ValueError(f"zero_force_n={zero_force_n!r} N must be >= 0")
    f = np.asarray(forces, dtype=float)
    if f.ndim not in (1, 2) or f.shape[-1] != lattice.n:
        raise ValueError(f"forces has shape {f.shape}; expected ({lattice.n},) or (m, {lattice.n}) for "
                         f"{lattice.n} boats")
    if not np.all(np.isfinite(f)):
        raise ValueError(f"forces={f.tolist()!r} N must be finite")
    # Centreline by the sign of f (docs/conventions.md §4); -0.0 >= 0 is True, so it swims forward like +0.0.
    phi0 = np.where(f >= 0.0, 0.0, math.pi)
    ks = wake_ks(lattice, phi0, wake_direction=wake_direction)
    uk, where = np.unique(ks, return_inverse=True)
    alpha = np.array([design.alpha_of(int(k)) for k in uk], dtype=float)[np.reshape(where, ks.shape)]
    mag = np.abs(f)
    if wake_rule == "none":
        amp = inverse_thrust(mag, design, zero_force_n=zero_force_n)
    elif wake_rule == "amplitude":
        amp = inverse_thrust(mag, design, zero_force_n=zero_force_n) / alpha
    else:
        # Threshold on the delivered force |f|, not on |f|/alpha, so both rules stop the same boats.
        amp = np.where(mag <= zero_force_n, 0.0, inverse_thrust(mag / alpha, design, zero_force_n=-1.0))
    amp = np.minimum(amp, design.amplitude_max)
    return phi0, amp


def command_for_forces(lattice: Lattice, design: TailDesign, forces: ArrayLike,
                       **rules: Unpack[WakeRules]) -> CycleCommand:
    """A :class:`CycleCommand` (boats in lattice order, the design's period) for module forces.

    ``rules`` are the keyword arguments of :func:`amplitudes_for_forces`.
    """
    phi0, amp = amplitudes_for_forces(lattice, design, forces, **rules)
    boats = tuple(BoatCommand(i, float(p), float(a)) for i, p, a in zip(lattice.ids, phi0, amp))
    return CycleCommand(design.period_s, boats)


def command_for_wrench(lattice: Lattice, design: TailDesign, wrench: ArrayLike,
                       **rules: Unpack[WakeRules]) -> CycleCommand:
    """Wrench ``(F N, tau N m)`` → :func:`allocate` → :func:`command_for_forces`; for sweeps and fuzzers.

    Examples
    --------
    >>> c = command_for_wrench(Lattice.from_file("L"), TailDesign.modboat(), (0.05, 0.0))
    >>> sorted({b.phi0 for b in c.boats})
    [0.0]
    """
    return command_for_forces(lattice, design, allocate(lattice, wrench), **rules)


class CollectiveController:
    """The paper's velocity and yaw loops, stepped once per cycle.

    Parameters
    ----------
    lattice : Lattice
        At least two columns wide.
    design : TailDesign, optional
        Default the paper's.
    wake_rule : {"amplitude", "thrust", "none"}
        How the wake enters the amplitudes (see :func:`amplitudes_for_forces`);
        ``"none"`` is the controller without a wake model.
    wake_direction : {"forward", "travel"}
    drag : DragCoefficients, optional
        Override the drag-by-projection coefficients (e.g. the paper's
        mismatched-drag test with ``n = 2`` coefficients on 5 boats).
    zero_force_n : float, N
        Dead-zone handling, see :func:`amplitudes_for_forces`.

    Raises
    ------
    ControlError
        A one-column lattice.

    Notes
    -----
    Velocity loop (eqs. errVel, vCommand): ``e_v = v_d - v_obs``,
    ``v_c = v_d + integral(K_pv e_v + K_dv de_v/dt)``; integrated as
    ``K_pv e_v dt`` (rectangle rule on the current error) plus
    ``K_dv (e_v - e_v_prev)`` (the derivative term integrates exactly).
    Yaw loop (eqs. errYaw, pidYaw): ``e = wrap(theta_des - theta)``,
    ``alpha = K_ptheta e + K_dtheta de/dt`` with ``de/dt`` the wrapped
    backward difference.  On the first step (and on the first step after a
    loop is re-enabled) the derivative terms are zero.

    Examples
    --------
    >>> ctl = CollectiveController(Lattice.from_file("L"))
    >>> cmd = ctl.step(Observation(0.0, 0.0, 0.0, 0.0), Setpoint(0.04, 0.0))
    >>> len(cmd.boats), cmd.period_s
    (5, 1.5)
    """

    def __init__(
        self,
        lattice: Lattice,
        design: TailDesign | None = None,
        *,
        wake_rule: str = "amplitude",
        wake_direction: str = "forward",
        drag: DragCoefficients | None = None,
        zero_force_n: float = 0.0,
    ) -> None:
        if not isinstance(lattice, Lattice):
            raise ValueError(f"lattice={lattice!r} must be a Lattice")
        self.lattice = lattice.check_controllable()
        self.design = design if design is not None else TailDesign.modboat()
        self.wake_rule = _check_choice("wake_rule", wake_rule, WAKE_RULES)
        self.wake_direction = _check_choice("wake_direction", wake_direction, WAKE_DIRECTIONS)
        if drag is not None and not isinstance(drag, DragCoefficients):
            raise ValueError(f"drag={drag!r} must be a DragCoefficients")
        self.drag = drag if drag is not None else drag_coefficients(lattice, self.design)
        self.zero_force_n = _real("zero_force_n", zero_force_n)
        if self.zero_force_n < 0:
            raise ValueError(f"zero_force_n={self.zero_force_n!r} N must be >= 0")
        self.reset()

    def reset(self) -> None:
        """Forget the loops' history (integral, previous errors, time)."""
        self._t_prev: float | None = None
        self._ev_prev: float | None = None
        self._v_int = 0.0
        self._eth_prev: float | None = None
        self.last: dict | None = None

    def wrench(self, v_c: float | None, alpha: float | None, omega: float) -> np.ndarray:
        """The right-hand side of eq. "forces": ``(C_L |v_c| v_c, I alpha + C_R |Omega| Omega)`` (N, N m).

        A ``None`` loop contributes 0.
        """
        surge = 0.0 if v_c is None else self.drag.c_l * abs(v_c) * v_c
        yaw = 0.0 if alpha is None else self.lattice.inertia * alpha + self.drag.c_r * abs(omega) * omega
        return np.array([surge, yaw], dtype=float)

    def step(self, observation: Observation, setpoint: Setpoint) -> CycleCommand:
        """One cycle: loops → wrench → forces → :class:`CycleCommand`.

        Parameters
        ----------
        observation : Observation
        setpoint : Setpoint

        Returns
        -------
        CycleCommand
            Boats in lattice order, period ``design.period_s``.  Diagnostics
            (``v_c``, ``alpha``, wrench, forces) are kept in ``self.last``.

        Raises
        ------
        ControlError
            Time not increasing.
        ValueError
            Not an Observation / Setpoint.
        """
        if not isinstance(observation, Observation):
            raise ValueError(f"observation={observation!r} must be an Observation")
        if not isinstance(setpoint, Setpoint):
            raise ValueError(f"setpoint={setpoint!r} must be a Setpoint")
        t = observation.time
        if self._t_prev is not None and not t > self._t_prev:
            raise ControlError(f"observation time={t!r} s must be after the previous step's {self._t_prev!r} s")
        dt = None if self._t_prev is None else t - self._t_prev
        d = self.design

        v_c = None
        if setpoint.v_d is not None:
            e_v = setpoint.v_d - observation.v_obs
            if dt is not None and self._ev_prev is not None:
                self._v_int += d.k_pv * e_v * dt + d.k_dv * (e_v - self._ev_prev)
            self._ev_prev = e_v
            v_c = setpoint.v_d + self._v_int
        else:
            # A disabled loop restarts from scratch when re-enabled (no stale integral).
            self._ev_prev = None
            self._v_int = 0.0

        alpha = None
        if setpoint.theta_des is not None:
            e_th = float(wrap_angle(setpoint.theta_des - observation.theta))
            de = 0.0
            if dt is not None and self._eth_prev is not None:
                de = float(wrap_angle(e_th - self._eth_prev)) / dt
            self._eth_prev = e_th
            alpha = d.k_ptheta * e_th + d.k_dtheta * de
        else:
            self._eth_prev = None

        self._t_prev = t
        b = self.wrench(v_c, alpha, observation.omega)
        forces = allocate(self.lattice, b)
        cmd = command_for_forces(
            self.lattice,
            d,
            forces,
            wake_rule=self.wake_rule,
            wake_direction=self.wake_direction,
            zero_force_n=self.zero_force_n,
        )
        self.last = {"v_c": v_c, "alpha": alpha, "wrench": b, "forces": forces, "command": cmd}
        return cmd
