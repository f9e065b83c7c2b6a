"""A holonomic controller for general waveforms (the paper's future work, Sec. VIII), one cycle at a time.

The paper's controller (:mod:`~modboat_verify.model.controller`) puts every
centreline on ``0`` or ``pi``, so every module force lies along the raft's
surge axis: it controls surge and yaw, never sway.  With general waveforms
``phi0 + A cos(w t + phase)`` a boat's cycle-averaged force points along its
centreline (paper Sec. III: the average force of a symmetric waveform points
along the centreline), so a raft of three or more boats can produce any
(surge, sway, yaw) wrench within its thrust limits.

Force model (the same as the simulator's for general commands)
---------------------------------------------------------------
Boat ``i`` on centreline ``phi0_i`` with amplitude ``A_i`` produces the
cycle-averaged force

    f_i = alpha(k_i) k (A_i - A_dz)_+ (-sin phi0_i, cos phi0_i)   (body frame S: +x starboard, +y surge)

(``phi0 = 0``: the tail points aft and the force forward, as in the paper;
``phi0 = pi/2``: the tail points to starboard and the force to port,
docs/conventions.md §3), at the boat's ``(x_i, y_i)``, so the raft feels

    F_x = sum f_x,i,   F_y = sum f_y,i,   tau = sum (x_i f_y,i - y_i f_x,i).

The phase does not enter the average; it only matters for collisions.

Admissible sets (the constraint)
--------------------------------
Every pair of boats whose tails can meet (centres closer than
``2 r_max + margin``) must keep its centreline pair in a cell of the
admissible-set table of its kind (:func:`~modboat_verify.proof.admissible.admissible_sets`,
at the planning amplitude ``amplitude_max``) whose class is ``every-phase``
or ``zero-phase``.  Every boat swims at the same phase (``phase``, default
``pi/2``, see "Cycle changes") and every amplitude is at most ``amplitude_max``, so each pair's motion is
one the cell's class covers: the cycle is proven for the ideal, in-step
motors by the table.  (The guard still checks every command, including the
declared clock offsets and the cycle changes, which the tables do not cover.)

For the optimiser the union of those cells is turned into a signed distance
field on a grid ``upsample`` times finer than the table's (periodic, by
:func:`scipy.ndimage.distance_transform_edt`), bilinearly interpolated, and
the constraint is ``sdf(phi0_a, phi0_b) >= shrink`` with ``shrink`` one
fine-grid step.  That is an approximation; the result is therefore checked
against the table itself (:meth:`AdmissibleTable.lookup`, the worse cell on
edges), and a solution that leaves the admissible cells is not used; when no
start gives an admissible one, the controller stops the boats on the previous
centrelines (amplitudes 0), or on 0 (``self.last["fallback"]`` says which).
With ``wake="travel"`` the force bound of a boat is taken at its starting
centreline; an amplitude is never above ``amplitude_max`` (clipped), so a
boat whose wake factor changes during the solve may deliver less than planned.

Cycle changes
-------------
Every boat swims at the common phase ``phase``, by default ``pi/2``: a
cycle's boundary angles ``phi0 + A cos(phase)`` are then its centrelines,
so a cycle change moves each motor from one centreline to the next and a
change of amplitude moves none (at phase 0 the boundary is ``phi0 + A``, and
every change of thrust was a change the guard had to prove under the
phase-locked motors' widened band).  The tables cover neither the cycle
change nor the clock offset; with a ``screen`` (the guard's own checks,
:func:`modboat_verify.sim.holonomic.guard_screen`) the controller proposes
only a candidate the guard would pass, best first.

Solver
------
Variables ``(phi0_i, f_i)`` per boat, ``f_i`` in ``[0, alpha_i k (A_max - A_dz)]``,
``phi0_i`` in ``[-pi, pi]`` and within ``max_step_rad`` of the previous
cycle's centreline (a trust region that keeps cycle changes short); the
objective is the weighted squared wrench error (torque divided by the
lattice pitch, so all three are forces) plus ``effort_weight * sum f_i^2`` (no
thrust wasted against itself).  Each cycle:

1. the candidate library (admissible centreline vectors drawn at
   construction by random walks through the tables' admissible cells) is
   ranked for the request: for fixed centrelines the wrench is linear in
   the forces, so each candidate's ridge solution, clipped to the bounds,
   is a closed form (one batched 3 x 3 product); the best two dozen overall
   and within the trust region are then solved properly (the box-bounded
   problem is convex: projected-gradient steps);
2. a local SLSQP solve with exact gradients (at most ``max_iterations``)
   from the previous cycle, and one (half as many) from the library's best
   candidate within the trust region (with a ``time_budget_s``: only while
   the thread's CPU time is within it); at most two local solves a cycle;
3. when the best of these leaves more than half the request undone and the
   library knows a candidate anywhere at least 10 % better (a local minimum
   of the non-convex admissible set, e.g. a torque of the other sign), that
   candidate (refined without the trust region, if the budget allows) is
   proposed first (the screen, or else the guard, decides whether the raft
   may jump there), then steps towards it within the trust region;
4. candidates are taken best first; each is checked against the tables
   themselves (:meth:`AdmissibleTable.lookup`) and, with a screen, by the
   screen; when none passes, the previous command (if it passes the screen)
   or the stop on the previous centrelines is returned
   (``self.last["fallback"]`` says which).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ControlError
from .allocation import DragCoefficients, drag_at_width, drag_coefficients
from .design import TailDesign, wrap_angle
from .general import GeneralCommand
from .lattice import Lattice

__all__ = ["HolonomicObservation", "HolonomicSetpoint", "HolonomicController", "general_wrench",
           "WRENCH_WAKES"]

#: how the controller counts the wake of a general command (see :func:`general_wrench`)
WRENCH_WAKES = ("forward", "travel", "none")
_ADMISSIBLE = (0, 1)  # class codes: every-phase, zero-phase
_MAX_SCREENED = 8  # candidates screened per cycle before the fallback


def _real(name: str, v, *, lo: float | None = None, hi: float | None = None, allow_none: bool = False):
    if v is None and allow_none:
        return None
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}={v!r} must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name}={v!r} must be finite")
    if lo is not None and v < lo:
        raise ValueError(f"{name}={v!r} must be >= {lo!r}")
    if hi is not None and v > hi:
        raise ValueError(f"{name}={v!r} must be <= {hi!r}")
    return v


def _pair(name: str, v, *, allow_none: bool = True):
    if v is None and allow_none:
        return None
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
        raise ValueError(f"{name}={v!r} must be two numbers")
    return (_real(f"{name}[0]", v[0]), _real(f"{name}[1]", v[1]))


@dataclasses.dataclass(frozen=True)
class HolonomicObservation:
    """The raft's pose and velocity at a cycle boundary (world frame).

    Attributes
    ----------
    x, y : float, m
        COM position.
    theta : float, rad
        Yaw of S.
    vx, vy : float, m/s
        World velocity of the COM.
    omega : float, rad/s
        Yaw rate.
    time : float, s
        Monotonic clock; must increase from step to step.
    """

    x: float
    y: float
    theta: float
    vx: float
    vy: float
    omega: float
    time: float

    def __post_init__(self):
        for f in ("x", "y", "theta", "vx", "vy", "omega", "time"):
            object.__setattr__(self, f, _real(f, getattr(self, f)))


@dataclasses.dataclass(frozen=True)
class HolonomicSetpoint:
    """What the holonomic controller tracks.

    Attributes
    ----------
    theta_des : float or None, rad
        Desired yaw; None: no yaw control (no torque).
    velocity : (float, float) or None, m/s
        Desired body-frame velocity ``(surge, sway)`` (+y, +x of S).
    position : (float, float) or None, m
        Desired world COM position (hold or go to); used when ``velocity`` is None.
        Both None: no translation control (no force).
    """

    theta_des: float | None
    velocity: tuple[float, float] | None = None
    position: tuple[float, float] | None = None

    def __post_init__(self):
        object.__setattr__(self, "theta_des", _real("theta_des", self.theta_des, allow_none=True))
        object.__setattr__(self, "velocity", _pair("velocity", self.velocity))
        object.__setattr__(self, "position", _pair("position", self.position))
        if self.velocity is not None and self.position is not None:
            raise ValueError(f"velocity={self.velocity!r} and position={self.position!r}: give one, not both")


def _one_blas_thread():
    """A context limiting BLAS to one thread (threadpoolctl), else a no-op.

    SLSQP makes many tiny BLAS calls; with a threaded BLAS on a busy machine
    each one waits for its threads (measured 24 ms against 0.9 ms for an
    18-variable problem).
    """
    global _POOLS
    if _POOLS is None:
        try:
            from threadpoolctl import ThreadpoolController

            _POOLS = ThreadpoolController()
        except ImportError:  # pragma: no cover - a declared dependency
            _POOLS = False
    if _POOLS is False:
        import contextlib

        return contextlib.nullcontext()
    return _POOLS.limit(limits=1, user_api="blas")


_POOLS = None


def _wake_alpha(lattice: Lattice, design: TailDesign, phi0: np.ndarray, wake: str) -> np.ndarray:
    if wake == "none":
        return np.ones(lattice.n)
    k = np.asarray(lattice.k, dtype=np.int64)
    if wake == "travel":
        k = np.where(np.cos(phi0) < 0.0, np.asarray(lattice.k_rear, dtype=np.int64), k)
    return np.array([design.alpha_of(int(v)) for v in k], dtype=float)


def general_wrench(lattice: Lattice, design: TailDesign, command: GeneralCommand, *, wake: str = "forward",
                   thrust_scale: float = 1.0) -> np.ndarray:
    """The cycle-averaged wrench of a general command under the force model of the module docstring.

    Parameters
    ----------
    lattice : Lattice
    design : TailDesign
    command : GeneralCommand
        Naming every boat of the lattice.
    wake : {"forward", "travel", "none"}
        ``k_i`` of the wake factor ``alpha(k_i)``: counted from the front of
        the column (``"forward"``), from the rear for boats whose force points
        aft (``cos phi0 < 0``, ``"travel"``), or ``alpha = 1``.
    thrust_scale : float
        Multiplies the design's thrust slope.

    Returns
    -------
    ndarray (3,)
        ``(surge F_y N, sway F_x N, yaw tau N m)``.
    """
    if wake not in WRENCH_WAKES:
        raise ValueError(f"wake={wake!r} is unknown; choose one of {', '.join(WRENCH_WAKES)}")
    if not isinstance(command, GeneralCommand):
        raise ValueError(f"command={command!r} must be a GeneralCommand")
    cmd = command.ordered(lattice.ids)
    phi0, amp = cmd.phi0, cmd.amplitudes
    mag = design.thrust_slope * thrust_scale * np.maximum(amp - design.amplitude_deadzone, 0.0)
    mag = mag * _wake_alpha(lattice, design, phi0, wake)
    fx, fy = -mag * np.sin(phi0), mag * np.cos(phi0)
    x, y = np.asarray(lattice.x, dtype=float), np.asarray(lattice.y, dtype=float)
    return np.array([fy.sum(), fx.sum(), float((x * fy - y * fx).sum())])


class _Field:
    """Signed distance (rad) to the edge of the admissible cells of one table, periodic, bilinear."""

    def __init__(self, table, upsample: int):
        from scipy.ndimage import distance_transform_edt

        ok = np.isin(table.classes, _ADMISSIBLE)
        n = ok.shape[0]
        fine = np.repeat(np.repeat(ok, upsample, axis=0), upsample, axis=1)
        m = fine.shape[0]
        self.h = 2.0 * math.pi / m
        tiled = np.tile(fine, (3, 3))
        inside = distance_transform_edt(tiled)
        outside = distance_transform_edt(~tiled)
        # sample centres at -pi + (i + 0.5) h; distance to the edge ~ (edt - 0.5) h
        sd = np.where(tiled, inside - 0.5, -(outside - 0.5)) * self.h
        self.sd = sd[m:2 * m, m:2 * m]
        self.m = m
        self.table = table
        self.any = bool(ok.any())
        del n

    def __call__(self, a: np.ndarray, b: np.ndarray):
        """Values and gradients ``(v, dv/da, dv/db)`` at points ``(a, b)`` (rad)."""
        m, h = self.m, self.h
        u = (np.asarray(a) + math.pi) / h - 0.5
        w = (np.asarray(b) + math.pi) / h - 0.5
        i0, j0 = np.floor(u).astype(np.int64), np.floor(w).astype(np.int64)
        fu, fw = u - i0, w - j0
        i0m, i1m, j0m, j1m = i0 % m, (i0 + 1) % m, j0 % m, (j0 + 1) % m
        s = self.sd
        v00, v10, v01, v11 = s[i0m, j0m], s[i1m, j0m], s[i0m, j1m], s[i1m, j1m]
        v = v00 * (1 - fu) * (1 - fw) + v10 * fu * (1 - fw) + v01 * (1 - fu) * fw + v11 * fu * fw
        da = ((v10 - v00) * (1 - fw) + (v11 - v01) * fw) / h
        db = ((v01 - v00) * (1 - fu) + (v11 - v10) * fu) / h
        return v, da, db


class HolonomicController:
    """Per cycle, every boat's ``(phi0, A, phase)`` for a (surge, sway, yaw) wrench within the admissible sets.

    Parameters
    ----------
    lattice : Lattice
        At least three boats.
    design : TailDesign, optional
        Default the paper's.
    amplitude_max : float, rad
        The planning amplitude: every amplitude is at most this (default
        1.5 rad; must exceed the dead zone and not the design's ``A_max``).
    tables : mapping kind -> AdmissibleTable
        The admissible-set tables (:func:`~modboat_verify.proof.admissible.admissible_sets`,
        or loaded with ``AdmissibleTable.from_json``) of every pair kind of
        the lattice whose tails can meet, each for ``amplitude_max`` or more
        and ``margin`` or more;
        :func:`modboat_verify.sim.holonomic.holonomic_controller` computes them.
    margin : float, m
        Clearance margin the tables must have, and of the pairs' reach.
    phase : float, rad
        The common phase of every boat (in step: the ``zero-phase`` class).
        Default ``pi/2``: the cycle's boundary angles ``phi0 + A cos(phase)``
        are then the centrelines themselves, so a change of amplitude never
        moves a motor at a cycle change (see "Cycle changes" in the module
        docstring).
    wake : {"forward", "travel", "none"}
        The wake model of :func:`general_wrench`.
    max_step_rad : float, rad
        Largest change of a centreline from one cycle to the next (default
        ``2 pi``: none).
    effort_weight : float
        Weight of ``sum f_i^2`` (N^2) against the squared wrench error.
    library_size : int
        Size of the candidate library built at construction: admissible
        centreline vectors (every boat on one of 129 centrelines, and
        ``library_size`` more drawn by random walks through the tables'
        admissible cells: one boat moved anywhere, a few moved a little, or
        all moved a little, kept when the tables admit it).  Each cycle
        ranks all of them for the request at once (closed form per
        candidate), so a solve starts from the best admissible pattern near
        the previous cycle and knows the best one anywhere.
    max_iterations : int
        SLSQP iterations per local solve (bounded, so that a solve's time is).
    time_budget_s : float or None, s
        After this much thread CPU time no further local solve is started
        (the library's candidates, already ranked, are used as they are).
        Default None: no time budget; a solve is bounded by its counts (at
        most two local solves of ``max_iterations`` and half that) and its
        result does not depend on the machine's speed or load.
    weights : (float, float, float)
        Weights of the surge, sway and yaw errors (yaw divided by the pitch);
        e.g. a small yaw weight holds position first and turns with what is left.
    upsample : int
        Fine-grid factor of the constraint's distance field.
    drag : DragCoefficients, optional
        Surge and yaw drag of the feed-forward; sway drag is the design's
        ``C_L`` table at ``width_y`` (as the simulator's plant).
    k_position, k_velocity : float, 1/s
        Position loop (desired velocity ``k_position (p_d - p)``, limited to
        ``max_speed``) and velocity loop (force ``m k_velocity (v_d - v)`` on
        top of the drag feed-forward).
    max_speed : float, m/s
    k_yaw, k_omega : float, 1/s
        Yaw loop: desired yaw rate ``k_yaw wrap(theta_des - theta)``, limited
        to ``max_yaw_rate``; torque ``C_R |w_d| w_d + I k_omega (w_d - w)``.
        (Not the paper's PD on the yaw error: the general raft's torque is
        small, and a rate-limited loop brakes before the target instead of
        winding up a spin it cannot stop.)
    max_yaw_rate : float, rad/s

    Raises
    ------
    ValueError
        Bad parameters (named with their value), a table for a smaller
        amplitude, or a kind with no table.
    ControlError
        Fewer than three boats, or no admissible cell for a pair kind.
    """

    def __init__(self, lattice: Lattice, tables: Mapping[str, Any], design: TailDesign | None = None, *, amplitude_max: float = 1.5, margin: float = 0.0, phase: float = math.pi / 2, wake: str = "forward",
                 max_step_rad: float = 2 * math.pi, effort_weight: float = 1e-3, upsample: int = 8,
                 drag: DragCoefficients | None = None, k_position: float = 0.15, k_velocity: float = 0.5,
                 max_speed: float = 0.05, k_yaw: float = 0.3, k_omega: float = 1.0, max_yaw_rate: float = 0.15,
                 weights: tuple[float, float, float] = (1.0, 1.0, 1.0), library_size: int = 4000,
                 max_iterations: int = 30, time_budget_s: float | None = None) -> None:
        if not isinstance(lattice, Lattice):
            raise ValueError(f"lattice={lattice!r} must be a Lattice")
        if lattice.n < 3:
            raise ControlError(f"lattice of {lattice.n} boats: a holonomic raft needs at least 3")
        if design is not None and not isinstance(design, TailDesign):
            raise ValueError(f"design={design!r} must be a TailDesign")
        self.lattice = lattice
        self.design = d = design if design is not None else TailDesign.modboat()
        self.amplitude_max = _real("amplitude_max", amplitude_max, hi=d.amplitude_max)
        if not self.amplitude_max > d.amplitude_deadzone:
            raise ValueError(f"amplitude_max={amplitude_max!r} rad must exceed the dead zone "
                             f"{d.amplitude_deadzone!r} rad (no thrust below it)")
        self.margin = _real("margin", margin, lo=0.0)
        self.phase = _real("phase", phase, lo=-2 * math.pi, hi=2 * math.pi)
        if wake not in WRENCH_WAKES:
            raise ValueError(f"wake={wake!r} is unknown; choose one of {', '.join(WRENCH_WAKES)}")
        self.wake = wake
        self.max_step_rad = _real("max_step_rad", max_step_rad, lo=1e-3, hi=2 * math.pi)
        self.effort_weight = _real("effort_weight", effort_weight, lo=0.0)
        for name, v in (("upsample", upsample),):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 2 <= v <= 512:
                raise ValueError(f"{name}={v!r} must be an integer in [2, 512]")
        if drag is not None and not isinstance(drag, DragCoefficients):
            raise ValueError(f"drag={drag!r} must be a DragCoefficients")
        self.drag = drag if drag is not None else drag_coefficients(lattice, d)
        self.c_s = drag_at_width(d.drag_c_l, lattice.width_y, degree=1)[0]
        self.k_position = _real("k_position", k_position, lo=0.0)
        self.k_velocity = _real("k_velocity", k_velocity, lo=0.0)
        self.max_speed = _real("max_speed", max_speed, lo=0.0)
        self.k_yaw = _real("k_yaw", k_yaw, lo=0.0)
        self.k_omega = _real("k_omega", k_omega, lo=0.0)
        self.max_yaw_rate = _real("max_yaw_rate", max_yaw_rate, lo=0.0)
        if isinstance(weights, (str, bytes)) or not hasattr(weights, "__len__") or len(weights) != 3:
            raise ValueError(f"weights={weights!r} must be three numbers (surge, sway, yaw)")
        self.weights = np.array([_real(f"weights[{i}]", w, lo=0.0) for i, w in enumerate(weights)])
        for name, v, lo, hi in (("library_size", library_size, 0, 1_000_000), ("max_iterations", max_iterations, 1, 1000)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ValueError(f"{name}={v!r} must be an integer in [{lo}, {hi}]")
        self.max_iterations = int(max_iterations)
        self.time_budget_s = _real("time_budget_s", time_budget_s, lo=0.0, allow_none=True)
        if not self.weights.any():
            raise ValueError(f"weights={weights!r}: at least one must be > 0")

        reach = 2.0 * d.r_max + self.margin
        x, y = np.asarray(lattice.x, dtype=float), np.asarray(lattice.y, dtype=float)
        idx = {b: i for i, b in enumerate(lattice.ids)}
        pairs = []
        for kind, a, b in lattice.pairs_within(reach):
            ia, ib = idx[a], idx[b]
            if math.hypot(x[ia] - x[ib], y[ia] - y[ib]) < reach:
                pairs.append((kind, ia, ib))
        self.pairs = tuple(pairs)
        if tables is None or not hasattr(tables, "get"):
            raise ValueError(f"tables={tables!r} must map each pair kind to its AdmissibleTable "
                             "(modboat_verify.sim.holonomic.holonomic_controller computes them)")
        self.tables = {}
        for kind in sorted({k for k, _, _ in pairs}):
            t = tables.get(kind)
            if t is None:
                raise ValueError(f"tables has no {kind!r} table; this lattice needs "
                                 f"{sorted({k for k, _, _ in pairs})}")
            if getattr(t, "kind", None) != kind or not t.amplitude_rad >= self.amplitude_max or \
                    not t.margin_m >= self.margin:
                raise ValueError(f"tables[{kind!r}] (kind={getattr(t, 'kind', None)!r}, amplitude_rad="
                                 f"{getattr(t, 'amplitude_rad', None)!r}, margin_m={getattr(t, 'margin_m', None)!r}) "
                                 f"must be the {kind} table for amplitudes >= {self.amplitude_max!r} rad and "
                                 f"margin >= {self.margin!r} m")
            self.tables[kind] = t
        self._fields = {k: _Field(t, int(upsample)) for k, t in self.tables.items()}
        for k, f in self._fields.items():
            if not f.any:
                raise ControlError(f"the {k} table at A <= {self.amplitude_max!r} rad has no admissible cell")
        self._shrink = max(f.h for f in self._fields.values())
        if len({f.m for f in self._fields.values()}) > 1:
            raise ValueError("tables: every kind's table must have the same cells per axis "
                             f"({ {k: len(t.edges) - 1 for k, t in self.tables.items()} })")
        self._x, self._y = x, y
        self._ia = np.array([p[1] for p in pairs], dtype=np.int64)
        self._ib = np.array([p[2] for p in pairs], dtype=np.int64)
        self._kinds = [p[0] for p in pairs]
        self._groups = [(self._fields[k], np.array([q for q, kk in enumerate(self._kinds) if kk == k], dtype=np.int64))
                        for k in self._fields]
        order = list(self._fields)
        f0 = self._fields[order[0]]
        self._sd_stack = (np.stack([self._fields[k].sd for k in order]),
                          np.array([order.index(k) for k in self._kinds], dtype=np.int64), f0.m, f0.h)
        # the unconstrained least-squares allocation: rows (surge, sway, yaw / pitch) of (fx_i, fy_i)
        self._ell = float(lattice.pitch)
        m = np.zeros((3, 2 * lattice.n))
        m[0, 1::2] = 1.0
        m[1, 0::2] = 1.0
        m[2, 0::2] = -y / self._ell
        m[2, 1::2] = x / self._ell
        self._pinv = np.linalg.pinv(m)
        self._scale = self.weights * np.array([1.0, 1.0, 1.0 / self._ell])
        from scipy.optimize import minimize  # imported here: its first import costs a cycle's budget

        self._minimize = minimize
        self._build_library(int(library_size))
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the previous cycle (warm start, yaw error, time)."""
        self._prev_phi0: np.ndarray | None = None
        self._prev_f: np.ndarray | None = None
        self._t_prev: float | None = None
        self.last: dict | None = None

    def applied(self, command: GeneralCommand) -> None:
        """Warm-start the next cycle from ``command`` (what the guard released), not from the proposal."""
        if not isinstance(command, GeneralCommand):
            raise ValueError(f"command={command!r} must be a GeneralCommand")
        cmd = command.ordered(self.lattice.ids)
        d = self.design
        phi = np.clip(cmd.phi0, -math.pi, math.pi)
        f = self._alpha(phi) * d.thrust_slope * np.maximum(cmd.amplitudes - d.amplitude_deadzone, 0.0)
        self._prev_phi0, self._prev_f = phi, f

    # ------------------------------------------------------------------ model
    def _alpha(self, phi0: np.ndarray) -> np.ndarray:
        return _wake_alpha(self.lattice, self.design, phi0, self.wake)

    def _fmax(self, phi0: np.ndarray) -> np.ndarray:
        d = self.design
        return self._alpha(phi0) * d.thrust_slope * (self.amplitude_max - d.amplitude_deadzone)

    def admissible(self, phi0: ArrayLike) -> bool:
        """True when every constrained pair's centrelines lie in admissible cells of its table (exact lookup)."""
        p = np.asarray(phi0, dtype=float)
        return all(self.tables[k].lookup(p[a], p[b]) in ("every-phase", "zero-phase")
                   for k, a, b in self.pairs)

    def _wrench_of(self, phi0, f):
        s, c = np.sin(phi0), np.cos(phi0)
        fx, fy = -f * s, f * c
        return np.array([fy.sum(), fx.sum(), float((self._x * fy - self._y * fx).sum())])

    # ------------------------------------------------------------------ the candidate library
    def _admissible_many(self, p: np.ndarray) -> np.ndarray:
        """Per row of ``p`` (K x n centrelines): every constrained pair in an admissible cell, by the same
        rule as :meth:`AdmissibleTable.lookup` (wrapped to ``[-pi, pi)``, the worse cell on an edge)."""
        p = np.atleast_2d(np.asarray(p, dtype=float))
        ok = np.ones(p.shape[0], dtype=bool)
        for kind, t in self.tables.items():
            e = np.asarray(t.edges, dtype=float)
            m = len(e) - 1
            cls = np.asarray(t.classes)
            q = [r for r, k in enumerate(self._kinds) if k == kind]
            if not q:
                continue

            def cells(v):
                w = (v + math.pi) % (2 * math.pi) - math.pi
                return (np.clip(np.searchsorted(e, w, side="left") - 1, 0, m - 1),
                        np.clip(np.searchsorted(e, w, side="right") - 1, 0, m - 1))

            la, ha = cells(p[:, self._ia[q]])
            lb, hb = cells(p[:, self._ib[q]])
            worst = np.maximum(np.maximum(cls[la, lb], cls[la, hb]), np.maximum(cls[ha, lb], cls[ha, hb]))
            ok &= np.all(worst <= max(_ADMISSIBLE), axis=1)  # the codes are ordered, best first
        return ok

    def _build_library(self, size: int) -> None:
        """Admissible centreline vectors and, per vector, what ranks it for a request in closed form."""
        n = self.lattice.n
        rng = np.random.default_rng(0)
        uniform = np.repeat(np.linspace(-math.pi, math.pi, 129)[:, None], n, axis=1)
        pool = [uniform[self._admissible_many(uniform)]]
        if size and len(pool[0]):
            # random walks through the admissible set: from kept vectors, move one boat anywhere, a few boats
            # a little, or every boat a little; keep what the tables admit
            have = pool[0]
            for _ in range(24):
                src = have[rng.integers(0, len(have), size)]
                kind = rng.integers(0, 3, size)
                prop = src.copy()
                one = rng.integers(0, n, size)
                r1 = kind == 0
                prop[r1, one[r1]] = rng.uniform(-math.pi, math.pi, int(r1.sum()))
                few = (kind == 1)[:, None] & (rng.random((size, n)) < 0.3)
                prop = np.where(few, prop + rng.normal(0.0, 0.6, (size, n)), prop)
                prop = np.where((kind == 2)[:, None], prop + rng.normal(0.0, 0.15, (size, n)), prop)
                prop = np.clip(prop, -math.pi, math.pi)
                prop = prop[self._admissible_many(prop)]
                pool.append(prop)
                have = np.vstack([have, prop])
                if len(have) > 4 * size:
                    have = have[rng.choice(len(have), 4 * size, replace=False)]
        p = np.vstack(pool)
        if len(p) > size + len(pool[0]):
            keep = rng.choice(len(p) - len(pool[0]), size, replace=False) + len(pool[0])
            p = np.vstack([pool[0], p[keep]])
        self._lib = p
        self._lib_fmax = np.array([self._fmax(r) for r in p]) if self.wake == "travel" else \
            np.broadcast_to(self._fmax(np.zeros(n)), p.shape).copy()
        self._lib_a = self._matrix(p)
        reg = self.effort_weight + 1e-12
        g = np.einsum("kin,kjn->kij", self._lib_a, self._lib_a)
        self._lib_ginv = np.linalg.inv(g + reg * np.eye(3))
        self._lib_lip = np.trace(g, axis1=1, axis2=2) + reg

    def _matrix(self, p: np.ndarray) -> np.ndarray:
        """``(K, 3, n)``: the scaled wrench per unit force of each boat, for each row of centrelines ``p``."""
        c, s = np.cos(p), np.sin(p)
        w0, w1, w2 = self._scale
        return np.stack([w0 * c, -w1 * s, w2 * (self._x * c + self._y * s)], axis=1)

    def _forces(self, a: np.ndarray, fmax: np.ndarray, bs: np.ndarray, *, iterations: int, ginv=None, lip=None):
        """Per candidate, the forces ``0 <= f <= fmax`` nearest the scaled request ``bs`` (the ridge solution,
        clipped, then projected-gradient steps: the problem is convex) and the scaled wrench error."""
        ew = self.effort_weight
        if ginv is None:
            g = np.einsum("kin,kjn->kij", a, a)
            ginv = np.linalg.inv(g + (ew + 1e-12) * np.eye(3))
            lip = np.trace(g, axis1=1, axis2=2) + ew + 1e-12
        at = np.transpose(a, (0, 2, 1))
        f = np.clip(np.matmul(at, (ginv @ bs)[:, :, None])[:, :, 0], 0.0, fmax)
        y, f_old, tk = f, f, 1.0
        for _ in range(iterations):  # FISTA
            r = np.matmul(a, y[:, :, None])[:, :, 0] - bs
            grad = np.matmul(at, r[:, :, None])[:, :, 0] + ew * y
            f_new = np.clip(y - grad / lip[:, None], 0.0, fmax)
            tk_new = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * tk * tk))
            y = f_new + ((tk - 1.0) / tk_new) * (f_new - f_old)
            y = np.clip(y, 0.0, fmax)
            f_old, tk = f_new, tk_new
        f = f_old
        r = np.matmul(a, f[:, :, None])[:, :, 0] - bs
        return f, np.sqrt((r * r).sum(axis=1))

    def _exact(self, phi: np.ndarray, bs: np.ndarray):
        """Forces and scaled error for given centrelines (rows), to convergence."""
        phi = np.atleast_2d(phi)
        fmax = np.array([self._fmax(r) for r in phi])
        return self._forces(self._matrix(phi), fmax, bs, iterations=80)

    # ------------------------------------------------------------------ solve
    def solve(self, wrench: ArrayLike, *, screen: Callable[[GeneralCommand], bool] | None = None) -> GeneralCommand:
        """The command whose cycle-averaged wrench is nearest ``wrench`` within the admissible sets.

        Parameters
        ----------
        wrench : sequence of 3 float
            ``(surge N, sway N, yaw N m)`` in the body frame.
        screen : callable, optional
            ``screen(command) -> bool``: the guard's own check of a candidate
            from the present state (:func:`modboat_verify.sim.holonomic.guard_screen`).
            Candidates are screened best first (at most 8) and the first that
            passes is returned; a screen that passes none leaves the previous
            command (if it passes) or the stop on the previous centrelines.

        Returns
        -------
        GeneralCommand
            Boats in lattice order, the design's period, every phase
            ``self.phase``.  ``self.last`` holds the achieved wrench, the
            error, the solve time (wall ``solve_s`` and thread CPU
            ``solve_cpu_s``, screening included; ``screen_s`` of it the
            screen's), the candidate chosen and whether a fallback was used.

        Raises
        ------
        ValueError
            A wrench that is not three finite numbers, or a screen that is not callable.
        """
        b = self._check_wrench(wrench)
        if screen is not None and not callable(screen):
            raise ValueError(f"screen={screen!r} must be a function of a command returning True or False")
        t0, c0 = time.perf_counter(), time.thread_time()
        with _one_blas_thread():
            cmd = self._solve(b, screen, c0)
        self.last["solve_s"] = time.perf_counter() - t0
        self.last["solve_cpu_s"] = time.thread_time() - c0
        return cmd

    def _local(self, phi_init, f_init, lo, hi, bs, iterations=None):
        """One bounded SLSQP solve from ``(phi_init, f_init)`` with the centrelines in ``[lo, hi]``."""
        minimize = self._minimize

        n = self.lattice.n
        scale, x, y, ew = self._scale, self._x, self._y, self.effort_weight
        ia, ib, shrink = self._ia, self._ib, self._shrink
        rows = np.arange(len(ia))

        def obj(z):
            phi, f = z[:n], z[n:]
            s, c = np.sin(phi), np.cos(phi)
            arm = x * c + y * s
            w0, w1, w2 = scale
            r = np.array([w0 * np.dot(f, c), -w1 * np.dot(f, s), w2 * np.dot(f, arm)]) - bs
            g_phi = r[0] * w0 * (-f * s) + r[1] * w1 * (-f * c) + r[2] * w2 * f * (-x * s + y * c)
            g_f = r[0] * w0 * c - r[1] * w1 * s + r[2] * w2 * arm + ew * f
            return 0.5 * float(r @ r) + 0.5 * ew * float(f @ f), np.concatenate([g_phi, g_f])

        memo: dict = {}

        sd, kidx, m, h = self._sd_stack

        def field(z):  # every pair's value and gradients at once, once per point (cons and cons_jac share it)
            key = z.tobytes()
            if key not in memo:
                memo.clear()
                u = (z[ia] + math.pi) / h - 0.5
                w = (z[ib] + math.pi) / h - 0.5
                i0, j0 = np.floor(u), np.floor(w)
                fu, fw = u - i0, w - j0
                i0, j0 = i0.astype(np.int64) % m, j0.astype(np.int64) % m
                i1, j1 = (i0 + 1) % m, (j0 + 1) % m
                v00, v10, v01, v11 = sd[kidx, i0, j0], sd[kidx, i1, j0], sd[kidx, i0, j1], sd[kidx, i1, j1]
                v = v00 * (1 - fu) * (1 - fw) + v10 * fu * (1 - fw) + v01 * (1 - fu) * fw + v11 * fu * fw
                da = ((v10 - v00) * (1 - fw) + (v11 - v01) * fw) / h
                db = ((v01 - v00) * (1 - fu) + (v11 - v10) * fu) / h
                memo[key] = (v, da, db)
            return memo[key]

        def cons(z):
            return field(z)[0] - shrink

        def cons_jac(z):
            _, da, db = field(z)
            jac = np.zeros((len(ia), 2 * n))
            np.add.at(jac, (rows, ia), da)
            np.add.at(jac, (rows, ib), db)
            return jac

        phi_init = np.clip(phi_init, lo, hi)
        fmax = self._fmax(phi_init)
        bounds = [(float(l), float(h)) for l, h in zip(lo, hi)] + [(0.0, float(m)) for m in fmax]
        z0 = np.concatenate([phi_init, np.clip(f_init, 0.0, fmax)])
        constraints = [{"type": "ineq", "fun": cons, "jac": cons_jac}] if len(ia) else []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = minimize(obj, z0, jac=True, method="SLSQP", bounds=bounds, constraints=constraints,
                           options={"maxiter": iterations or self.max_iterations, "ftol": 1e-12})
        z = np.clip(res.x, [bd[0] for bd in bounds], [bd[1] for bd in bounds])
        return z[:n], z[n:]

    def _solve(self, b: np.ndarray, screen, c0: float) -> GeneralCommand:
        n = self.lattice.n
        bs = b * self._scale
        step = self.max_step_rad
        prev = self._prev_phi0
        if prev is not None:
            lo, hi = np.maximum(prev - step, -math.pi), np.minimum(prev + step, math.pi)
        else:
            lo, hi = np.full(n, -math.pi), np.full(n, math.pi)
        budget = math.inf if self.time_budget_s is None else self.time_budget_s
        cands: list[tuple[float, np.ndarray, np.ndarray, str]] = []  # (scaled error, phi0, f, origin)

        def add(phi, f, origin):
            phi = np.clip(np.asarray(phi, dtype=float), lo, hi)
            f = np.clip(np.asarray(f, dtype=float), 0.0, self._fmax(phi))
            if self._admissible_many(phi[None, :])[0]:
                cands.append((float(np.linalg.norm(self._wrench_of(phi, f) * self._scale - bs)), phi, f, origin))

        # 1. the library, every candidate ranked in closed form (the ridge solution, clipped), the best
        #    ones overall and within the trust region then solved properly (a few dozen)
        lib = self._lib
        local_solves = 0
        if len(lib):
            a_all = self._lib_a
            ridge = np.matmul(np.transpose(a_all, (0, 2, 1)), (self._lib_ginv @ bs)[:, :, None])[:, :, 0]
            f0 = np.clip(ridge, 0.0, self._lib_fmax)
            r0 = np.matmul(a_all, f0[:, :, None])[:, :, 0] - bs
            e0 = np.sqrt((r0 * r0).sum(axis=1))
            near = np.all((lib >= lo - 1e-12) & (lib <= hi + 1e-12), axis=1)
            k_near = np.flatnonzero(near)
            pick = np.unique(np.concatenate([np.argsort(e0)[:24], k_near[np.argsort(e0[k_near])[:24]]]))
            f_p, e_p = self._forces(a_all[pick], self._lib_fmax[pick], bs, iterations=40,
                                    ginv=self._lib_ginv[pick], lip=self._lib_lip[pick])
            e_lib = np.full(len(lib), np.inf)
            f_lib = np.zeros_like(self._lib_fmax)
            e_lib[pick], f_lib[pick] = e_p, f_p
            near_p = pick[near[pick]]
            for k in near_p[np.argsort(e_lib[near_p])[:3]]:
                add(lib[k], f_lib[k], "library")
            g = int(np.argmin(e_lib))
        # 2. the warm start: a local solve from the previous cycle
        if prev is not None:
            phi, f = self._local(prev, self._prev_f, lo, hi, bs)
            local_solves += 1
            add(phi, f, "warm")
        if not cands and prev is None:  # no library candidate: the least-squares allocation's directions
            cart = (self._pinv @ (b * np.array([1.0, 1.0, 1.0 / self._ell]))).reshape(n, 2)
            phi, f = self._local(np.arctan2(-cart[:, 0], cart[:, 1]), np.hypot(cart[:, 0], cart[:, 1]), lo, hi, bs)
            local_solves += 1
            add(phi, f, "least squares, refined")
        # 3. a local solve from the best candidate so far that is not the warm one's result
        best = min(cands, key=lambda c: c[0]) if cands else None
        lib_best = min((c for c in cands if c[3] == "library"), key=lambda c: c[0], default=None)
        tol = 0.02 * float(self._fmax(np.zeros(n)).max())  # 2 % of one boat's largest force
        if lib_best is not None and (best is None or best[0] > tol) and time.thread_time() - c0 < budget:
            # half the iterations: the next cycle's warm start goes on from here
            phi, f = self._local(lib_best[1], lib_best[2], lo, hi, bs, max(1, self.max_iterations // 2))
            local_solves += 1
            add(phi, f, "library, refined")
        # 4. stuck in a local minimum of the non-convex admissible set (more than half the request
        #    undone, the library's best anywhere far better): step towards that one within max_step_rad
        best = min(cands, key=lambda c: c[0]) if cands else None
        staged = []
        if len(lib) and prev is not None:
            target = lib[g]
            stuck = best is None or (best[0] > max(tol, 0.5 * float(np.linalg.norm(bs))) and
                                     float(e_lib[g]) < 0.9 * best[0])
            if stuck:
                # the target itself first (the screen, or the guard, decides whether the raft may jump
                # there), refined without the trust region while the budget lasts
                free = (np.full(n, -math.pi), np.full(n, math.pi))
                if local_solves < 2 and time.thread_time() - c0 < budget:
                    phi_t, f_t = self._local(target, f_lib[g], *free, bs, max(1, self.max_iterations // 2))
                    local_solves += 1
                    if not self._admissible_many(phi_t[None, :])[0]:
                        phi_t, f_t = target, f_lib[g]
                else:
                    phi_t, f_t = target, f_lib[g]
                staged.append((-1.0, phi_t, f_t))
                d = target - prev
                steps = [prev + np.clip(d, -step * s, step * s) for s in (1.0, 0.5, 0.25)]
                steps += [prev + d * min(1.0, step * s / max(float(np.abs(d).max()), 1e-300)) for s in (1.0, 0.5)]
                near = np.all((lib >= lo - 1e-12) & (lib <= hi + 1e-12), axis=1)
                if near.any():  # the library's nearest admissible vector to the target within the trust region
                    k = np.flatnonzero(near)[np.argmin(np.abs(lib[near] - target).max(axis=1))]
                    steps.append(lib[k])
                steps = np.array(steps)
                steps = steps[self._admissible_many(steps)]
                if len(steps):
                    f_s, _ = self._exact(steps, bs)
                    dist = np.abs(steps - target).max(axis=1)
                    for q in np.argsort(dist):
                        staged.append((float(dist[q]), steps[q], f_s[q]))
        elif len(lib) and prev is None and (best is None or best[0] > tol):
            add(lib[g], f_lib[g], "library, anywhere")

        # 5. choose: best first (towards the target first when stuck); the tables' own lookup, then the screen
        order = [(c[1], c[2], c[3]) for c in sorted(cands, key=lambda c: c[0])]
        if staged:
            order = [(p, f, "the library's best, anywhere" if dist < 0 else "towards the library's best")
                     for dist, p, f in staged] + order
        fallback, screened, screen_s = None, 0, 0.0
        chosen = None
        for phi, f, origin in order:
            if screened >= _MAX_SCREENED:  # each screen is a guard check: the tail's time stays bounded
                break
            if not self.admissible(phi):
                continue
            cmd = self._command(phi, f)
            if screen is not None:
                ts = time.perf_counter()
                passed = bool(screen(cmd))
                screen_s += time.perf_counter() - ts
                screened += 1
                if not passed:
                    continue
            chosen = (phi, f, origin, cmd)
            break
        if chosen is None:
            for phi, f, why in (((prev, self._prev_f, "previous command") if prev is not None else (None, None, None)),
                                ((prev, np.zeros(n), "previous centrelines, stopped") if prev is not None
                                 else (np.zeros(n), np.zeros(n), "stop"))):
                if phi is None or not self.admissible(phi):
                    continue
                cmd = self._command(phi, f)
                if screen is not None and why == "previous command":
                    ts = time.perf_counter()
                    ok = bool(screen(cmd))
                    screen_s += time.perf_counter() - ts
                    screened += 1
                    if not ok:
                        continue
                chosen = (phi, f, why, cmd)
                fallback = why
                break
            if chosen is None:
                chosen = (np.zeros(n), np.zeros(n), "stop", self._command(np.zeros(n), np.zeros(n)))
                fallback = "stop"
        phi, f, origin, cmd = chosen
        achieved = general_wrench(self.lattice, self.design, cmd, wake=self.wake)
        self._prev_phi0, self._prev_f = cmd.ordered(self.lattice.ids).phi0.copy(), np.asarray(f, dtype=float).copy()
        self.last = {"wrench": b.tolist(), "achieved": achieved.tolist(),
                     "error": float(np.linalg.norm((achieved - b) * self._scale)), "origin": origin,
                     "candidates": len(order), "local_solves": local_solves, "screened": screened,
                     "screen_s": screen_s, "fallback": fallback,
                     "library_best_error": float(e_lib[g]) if len(lib) else math.nan}
        return cmd

    def _command(self, phi: np.ndarray, f: np.ndarray) -> GeneralCommand:
        d = self.design
        phi = np.clip(np.asarray(phi, dtype=float), -math.pi, math.pi)
        f = np.asarray(f, dtype=float)
        alpha = self._alpha(phi)
        amp = np.where(f > 1e-9, d.amplitude_deadzone + f / (alpha * d.thrust_slope), 0.0)
        amp = np.minimum(amp, self.amplitude_max)
        return GeneralCommand.from_arrays(self.lattice.ids, phi.tolist(), amp.tolist(), [self.phase] * self.lattice.n,
                                          d.period_s)

    @staticmethod
    def _check_wrench(wrench) -> np.ndarray:
        if isinstance(wrench, (str, bytes)) or not hasattr(wrench, "__len__"):
            raise ValueError(f"wrench={wrench!r} must be three numbers (surge N, sway N, yaw N m)")
        if len(wrench) != 3:
            raise ValueError(f"wrench={wrench!r} has {len(wrench)} values; expected 3 (surge N, sway N, yaw N m)")
        return np.array([_real(f"wrench {name}", v) for name, v in zip(("surge", "sway", "yaw"), wrench)])

    # ------------------------------------------------------------------ loops
    def wrench(self, observation: HolonomicObservation, setpoint: HolonomicSetpoint, dt: float | None) -> np.ndarray:
        """The desired body wrench ``(surge N, sway N, yaw N m)`` from the loops (see the class docstring)."""
        d, lat = self.design, self.lattice
        th = observation.theta
        c, s = math.cos(th), math.sin(th)
        # body velocity: surge along +y_S, sway along +x_S
        u = observation.vx * c + observation.vy * s
        v = -observation.vx * s + observation.vy * c
        surge = sway = 0.0
        vel = setpoint.velocity
        if vel is None and setpoint.position is not None:
            ex, ey = setpoint.position[0] - observation.x, setpoint.position[1] - observation.y
            wx, wy = self.k_position * ex, self.k_position * ey
            sp = math.hypot(wx, wy)
            if sp > self.max_speed > 0:
                wx, wy = wx * self.max_speed / sp, wy * self.max_speed / sp
            vel = (-wx * s + wy * c, wx * c + wy * s)
        if vel is not None:
            vs, vw = vel
            surge = self.drag.c_l * abs(vs) * vs + lat.mass * self.k_velocity * (vs - v)
            sway = self.c_s * abs(vw) * vw + lat.mass * self.k_velocity * (vw - u)
        yaw = 0.0
        if setpoint.theta_des is not None:
            e = float(wrap_angle(setpoint.theta_des - th))
            om = observation.omega
            om_d = max(-self.max_yaw_rate, min(self.max_yaw_rate, self.k_yaw * e))
            yaw = self.drag.c_r * abs(om_d) * om_d + lat.inertia * self.k_omega * (om_d - om)
        return np.array([surge, sway, yaw])

    def step(self, observation: HolonomicObservation, setpoint: HolonomicSetpoint, *,
             screen: Callable[[GeneralCommand], bool] | None = None) -> GeneralCommand:
        """One cycle: loops -> wrench -> :meth:`solve` (``screen`` as there).

        Raises
        ------
        ValueError
            Not a HolonomicObservation / HolonomicSetpoint.
        ControlError
            Time not increasing.
        """
        if not isinstance(observation, HolonomicObservation):
            raise ValueError(f"observation={observation!r} must be a HolonomicObservation")
        if not isinstance(setpoint, HolonomicSetpoint):
            raise ValueError(f"setpoint={setpoint!r} must be a HolonomicSetpoint")
        t = observation.time
        if self._t_prev is not None and not t > self._t_prev:
            raise ControlError(f"observation time={t!r} s must be after the previous step's {self._t_prev!r} s")
        dt = None if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        w = self.wrench(observation, setpoint, dt)
        return self.solve(w, screen=screen)
