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
0) and every amplitude is at most ``amplitude_max``, so each pair's motion is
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

Solver
------
Variables ``(phi0_i, f_i)`` per boat, ``f_i`` in ``[0, alpha_i k (A_max - A_dz)]``,
``phi0_i`` in ``[-pi, pi]`` and within ``max_step_rad`` of the previous
cycle's centreline (a trust region that keeps cycle changes short); the
objective is the weighted squared wrench error (torque divided by the
lattice pitch, so all three are forces) plus ``effort_weight * sum f_i^2`` (no
thrust wasted against itself); :func:`scipy.optimize.minimize` with ``SLSQP``
and exact gradients, warm-started from the previous cycle.  On the first
cycle, when the warm start leaves the admissible cells, and when it leaves
more than half the request undone, it restarts from the least-squares
allocation's directions and from uniform centrelines (0, pi/2, -pi/2, pi),
then without the trust region (see ``cold_starts``).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Mapping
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
    wake : {"forward", "travel", "none"}
        The wake model of :func:`general_wrench`.
    max_step_rad : float, rad
        Largest change of a centreline from one cycle to the next.
    effort_weight : float
        Weight of ``sum f_i^2`` (N^2) against the squared wrench error.
    cold_starts : bool
        Also try the uniform starts whenever the warm start leaves an error
        above 2 % of a boat's force (slower).  By default they are tried on
        the first cycle, when the warm start leaves the admissible cells, and
        when it leaves more than half the request undone (then without the
        trust region ``max_step_rad``: a local minimum of the non-convex
        admissible set, e.g. a torque of the other sign, is left by a larger
        change, which the guard still has to prove).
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

    def __init__(self, lattice: Lattice, tables: Mapping[str, Any], design: TailDesign | None = None, *, amplitude_max: float = 1.5, margin: float = 0.0, phase: float = 0.0, wake: str = "forward",
                 max_step_rad: float = math.pi, effort_weight: float = 1e-3, upsample: int = 8,
                 drag: DragCoefficients | None = None, k_position: float = 0.15, k_velocity: float = 0.5,
                 max_speed: float = 0.05, k_yaw: float = 0.3, k_omega: float = 1.0, max_yaw_rate: float = 0.15,
                 weights: tuple[float, float, float] = (1.0, 1.0, 1.0), cold_starts: bool = False) -> None:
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
        if not isinstance(cold_starts, bool):
            raise ValueError(f"cold_starts={cold_starts!r} must be True or False")
        self.cold_starts = cold_starts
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
        self._x, self._y = x, y
        self._ia = np.array([p[1] for p in pairs], dtype=np.int64)
        self._ib = np.array([p[2] for p in pairs], dtype=np.int64)
        self._kinds = [p[0] for p in pairs]
        self._groups = [(self._fields[k], np.array([q for q, kk in enumerate(self._kinds) if kk == k], dtype=np.int64))
                        for k in self._fields]
        # the unconstrained least-squares allocation: rows (surge, sway, yaw / pitch) of (fx_i, fy_i)
        self._ell = float(lattice.pitch)
        m = np.zeros((3, 2 * lattice.n))
        m[0, 1::2] = 1.0
        m[1, 0::2] = 1.0
        m[2, 0::2] = -y / self._ell
        m[2, 1::2] = x / self._ell
        self._pinv = np.linalg.pinv(m)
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

    # ------------------------------------------------------------------ solve
    def solve(self, wrench: ArrayLike) -> GeneralCommand:
        """The command whose cycle-averaged wrench is nearest ``wrench`` within the admissible sets.

        Parameters
        ----------
        wrench : sequence of 3 float
            ``(surge N, sway N, yaw N m)`` in the body frame.

        Returns
        -------
        GeneralCommand
            Boats in lattice order, the design's period, every phase
            ``self.phase``.  ``self.last`` holds the achieved wrench, the
            error, the solve time and whether a fallback was used.

        Raises
        ------
        ValueError
            A wrench that is not three finite numbers.
        """
        b = self._check_wrench(wrench)
        t0 = time.perf_counter()
        with _one_blas_thread():
            cmd = self._solve(b)
        self.last["solve_s"] = time.perf_counter() - t0
        return cmd

    def _solve(self, b: np.ndarray) -> GeneralCommand:
        t0 = time.perf_counter()
        n = self.lattice.n
        scale = self.weights * np.array([1.0, 1.0, 1.0 / self._ell])
        bs = b * scale
        x, y, ew = self._x, self._y, self.effort_weight
        ia, ib = self._ia, self._ib
        fields = self._kinds
        shrink = self._shrink

        def obj(z):
            phi, f = z[:n], z[n:]
            s, c = np.sin(phi), np.cos(phi)
            arm = x * c + y * s
            w0, w1, w2 = scale
            r = np.array([w0 * np.dot(f, c), -w1 * np.dot(f, s), w2 * np.dot(f, arm)]) - bs
            g_phi = r[0] * w0 * (-f * s) + r[1] * w1 * (-f * c) + r[2] * w2 * f * (-x * s + y * c)
            g_f = r[0] * w0 * c - r[1] * w1 * s + r[2] * w2 * arm + ew * f
            return 0.5 * float(r @ r) + 0.5 * ew * float(f @ f), np.concatenate([g_phi, g_f])

        groups = self._groups
        rows = np.arange(len(ia))

        def cons(z):
            out = np.empty(len(ia))
            for fl, q in groups:
                out[q] = fl(z[ia[q]], z[ib[q]])[0] - shrink
            return out

        def cons_jac(z):
            jac = np.zeros((len(ia), 2 * n))
            for fl, q in groups:
                _, da, db = fl(z[ia[q]], z[ib[q]])
                jac[rows[q], ia[q]] += da
                jac[rows[q], ib[q]] += db
            return jac

        from scipy.optimize import minimize

        starts = []
        prev = self._prev_phi0
        if prev is not None:
            lo = np.maximum(prev - self.max_step_rad, -math.pi)
            hi = np.minimum(prev + self.max_step_rad, math.pi)
            starts.append((prev.copy(), self._prev_f.copy()))
        else:
            lo, hi = np.full(n, -math.pi), np.full(n, math.pi)
        cart = (self._pinv @ (b * np.array([1.0, 1.0, 1.0 / self._ell]))).reshape(n, 2)
        cold = [np.arctan2(-cart[:, 0], cart[:, 1])] + [np.full(n, v) for v in (0.0, math.pi / 2, -math.pi / 2,
                                                                                  math.pi)]
        best = None
        tried = 0
        constraints = [{"type": "ineq", "fun": cons, "jac": cons_jac}] if fields else []

        def attempt(phi_init, f_init, lo=lo, hi=hi):
            phi_init = np.clip(phi_init, lo, hi)
            fmax = self._fmax(phi_init)
            bounds = [(float(l), float(h)) for l, h in zip(lo, hi)] + [(0.0, float(m)) for m in fmax]
            z0 = np.concatenate([phi_init, np.clip(f_init, 0.0, fmax)])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = minimize(obj, z0, jac=True, method="SLSQP", bounds=bounds, constraints=constraints,
                               options={"maxiter": 60, "ftol": 1e-12})
            z = np.clip(res.x, [bd[0] for bd in bounds], [bd[1] for bd in bounds])
            phi, f = z[:n], z[n:]
            ok = self.admissible(phi)
            err = float(np.linalg.norm((self._wrench_of(phi, f) - b) * scale))
            return ok, err, phi, f

        for phi_init, f_init in starts:
            tried += 1
            r = attempt(phi_init, f_init)
            if r[0]:
                best = r
        tol = 0.02 * float(self._fmax(np.zeros(n)).max())  # N: 2 % of one boat's largest force
        # stuck: the warm start leaves more than half the request undone (a local minimum of the
        # non-convex admissible set): restart from the uniform starts, without the trust region
        stuck = best is not None and best[1] > max(tol, 0.5 * float(np.linalg.norm(bs)))
        if best is None or (prev is None and best[1] > tol) or (self.cold_starts and best[1] > tol) or stuck:
            full = (np.full(n, -math.pi), np.full(n, math.pi)) if stuck or prev is None else (lo, hi)
            for q, phi_init in enumerate(cold):
                tried += 1
                f_init = np.hypot(cart[:, 0], cart[:, 1]) if q == 0 else np.full(n, 0.5 * float(self._fmax(phi_init).min()))
                r = attempt(phi_init, f_init, *full)
                if r[0] and (best is None or r[1] < best[1] - 1e-12):
                    best = r
        fallback = None
        if best is None:
            if prev is not None and self.admissible(prev):
                phi, f, fallback = prev.copy(), np.zeros(n), "previous centrelines, stopped"
            else:
                phi, f, fallback = np.zeros(n), np.zeros(n), "stop"
        else:
            _, _, phi, f = best
        d = self.design
        alpha = self._alpha(phi)
        amp = np.where(f > 1e-9, d.amplitude_deadzone + f / (alpha * d.thrust_slope), 0.0)
        amp = np.minimum(amp, self.amplitude_max)
        phi = np.clip(phi, -math.pi, math.pi)
        cmd = GeneralCommand.from_arrays(self.lattice.ids, phi.tolist(), amp.tolist(), [self.phase] * n,
                                         d.period_s)
        achieved = general_wrench(self.lattice, d, cmd, wake=self.wake)
        self._prev_phi0, self._prev_f = phi.copy(), f.copy()
        self.last = {"wrench": b.tolist(), "achieved": achieved.tolist(),
                     "error": float(np.linalg.norm((achieved - b) * scale)), "solve_s": time.perf_counter() - t0,
                     "starts": tried, "fallback": fallback}
        return cmd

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

    def step(self, observation: HolonomicObservation, setpoint: HolonomicSetpoint) -> GeneralCommand:
        """One cycle: loops -> wrench -> :meth:`solve`.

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
        cmd = self.solve(w)
        return cmd
