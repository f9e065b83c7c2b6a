"""Tail designs: the bottom-body outline of a Modboat and the paper's other parameters.

A :class:`TailDesign` is one immutable value that carries everything the suite
needs to know about a boat: the polar outline of its bottom body (docs/conventions.md §3), the
waveform limits, the thrust map, the wake tables, mass and inertia, controller
gains and drag tables (docs/conventions.md §4).  ``TailDesign.modboat()`` is the paper's
design; ``TailDesign.from_toml(path)`` reads a design file such as
``geometry/modboat.toml``.  A file may give only ``[tail]``: every other
section then takes the paper's values.

Outline convention (docs/conventions.md §3): ``delta`` is the angle about the boat's centre
measured from the tail-tip direction ``psi = phi - pi/2``, counter-clockwise
positive, wrapped to (-pi, pi].  The tent profile is
``r(delta) = r_t + r_p * (1 - |delta| / theta_w)`` for every delta; a
piecewise-linear profile interpolates knots ``(delta_k, r_k)`` periodically.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from pathlib import Path
from typing import Any
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DesignError

__all__ = ['TailDesign', 'wrap_angle', 'MOTOR_MODELS', 'ASSUMED_MOTOR_MODEL', 'check_motor_model']

_PI = math.pi
_ANGLE_SNAP = 1e-9  # knots within this of +-pi are taken to be exactly +-pi


def wrap_angle(angle: ArrayLike) -> float | np.ndarray:
    """Wrap angles to (-pi, pi].

    Parameters
    ----------
    angle : float or ndarray, rad

    Returns
    -------
    float or ndarray, rad
        Same shape, in (-pi, pi].

    Examples
    --------
    >>> round(wrap_angle(3 * math.pi / 2), 6)
    -1.570796
    >>> wrap_angle(-math.pi) == math.pi
    True
    """
    a = np.asarray(angle, dtype=float)
    w = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    if w.ndim == 0:
        return float(w)
    return w


# The paper's values; every section of a design file defaults to these.
_PAPER: dict[str, dict[str, Any]] = {
    "tail": {  # Appendix B, table "Tail parameters"
        "profile": "tent",
        "r_t": 0.0762,
        "r_p": 0.015,
        "theta_w": 0.62,
    },
    "waveform": {  # Sec. III: T = 1.5 s, amplitudes capped at 2.5 rad, dead zone below 0.75 rad
        "period_s": 1.5,
        "period_min_s": 1.0,  # the admissible periods (docs/model.md): any other is rejected
        "period_max_s": 3.0,
        "amplitude_max_rad": 2.5,
        "amplitude_deadzone_rad": 0.75,
    },
    "thrust": {  # Sec. III, figure "force vs amplitude": linear on [0.75, 2.75] rad; slope not printed
        "slope_n_per_rad": 0.02,
        "slope_is_estimate": True,
    },
    "wake": {  # Sec. IV, table "Thrust proportions alpha and wake compensation gamma"
        "alpha": [1.0, 0.72, 0.67],
        "gamma": [1.0, 1.49, 1.07],
        "beyond_table": "hold-last",
    },
    "boat": {  # Sec. II, table "Mass and inertia" (N = 1)
        "mass_kg": 0.66,
        "inertia_kg_m2": 0.00205,
    },
    "gains": {  # Sec. V, table "Controller coefficients"
        "k_pv": 0.6,
        "k_dv": 0.1,
        "k_ptheta": 1.0,
        "k_dtheta": 0.2,
    },
    "drag": {  # Sec. II-B, table "Mass and inertia" (parallel configurations, N = 1..5)
        "c_l_kg_per_m": [2.48, 4.67, 7.00, 9.75, 13.7],
        "c_r_kg_m2": [0.00040, 0.00650, 0.0320, 0.107, 0.307],
    },
}

# The paper's boats (geometry/modboat.toml): Assumption 1 (Phase Lock, Sec. V) puts every boat in phase
# and makes control decisions concurrently at the end of each cycle, so the design declares phase-locked
# motors. The slew rate is what the waveform needs (A_max omega at the nominal period); the two skews are
# OUR ASSUMPTION (the paper gives no figure): commands over WiFi to one ESP32 per boat (Sec. VI).
_PAPER_MOTORS = {"model": "phase-locked", "slew_rate_rad_per_s": 10.472, "start_skew_s": 0.010,
                 "clock_offset_s": 0.010}

_TAIL_KEYS = {
    "tent": {"profile", "r_t", "r_p", "theta_w"},
    "piecewise-linear": {"profile", "r_t", "knots"},
}
_WAKE_RULES = ("hold-last",)

#: What the boats' motors do between the end of one cycle and the start of the next
#: (see docs/model.md): ``synchronized`` — all motors slew in proportion (the pair
#: moves along the straight segment); ``equal-speed`` — each motor slews to its
#: target at the design's maximum rate, all starting together (identical motors:
#: diagonally first, then along one axis); ``independent`` — any relative timing
#: (the pair may visit any point of the spanned rectangle); ``phase-locked`` — the paper's
#: Assumption 1 with the skew hardware has: each motor slews at ``slew_rate_rad_per_s``, the
#: boats start a change up to ``start_skew_s`` apart, and each boat's waveform clock runs up to
#: ``clock_offset_s`` off the others' within a cycle (``equal-speed`` is its zero-skew case).
MOTOR_MODELS = ("synchronized", "equal-speed", "independent", "phase-locked")
#: The model assumed for a design that declares none: the only one that holds for motors nobody coordinates.
ASSUMED_MOTOR_MODEL = "independent"
_MOTOR_KEYS = {"model", "slew_rate_rad_per_s", "start_skew_s", "clock_offset_s"}


def check_motor_model(model: str, field: str = "motor_model") -> str:
    """The motor model name, checked against :data:`MOTOR_MODELS`.

    Raises
    ------
    DesignError
        Anything else (the message names ``field`` and the value).

    Examples
    --------
    >>> check_motor_model("equal-speed")
    'equal-speed'
    """
    if not isinstance(model, str) or model not in MOTOR_MODELS:
        raise DesignError(f"{field}={model!r} is unknown; use one of {list(MOTOR_MODELS)}")
    return model


def _check_motors(given: Any) -> tuple[str | None, float | None, float | None, float | None]:
    """``(model, slew_rate, start_skew, clock_offset)`` of a design file's ``[motors]`` table (Nones when absent)."""
    if given is None:
        return None, None, None, None
    if not isinstance(given, dict):
        raise DesignError(f"[motors]={given!r} must be a table")
    bad = set(given) - _MOTOR_KEYS
    if bad:
        raise DesignError(f"[motors] unknown key(s) {sorted(bad)}; known: {sorted(_MOTOR_KEYS)}")
    if "model" not in given:
        raise DesignError(f"[motors]={given!r} must declare model = one of {list(MOTOR_MODELS)}")
    model = check_motor_model(given["model"], "[motors] model")
    rate = given.get("slew_rate_rad_per_s")
    if rate is not None:
        rate = _number("motors", "slew_rate_rad_per_s", rate, positive=True)
    if model in ("equal-speed", "phase-locked") and rate is None:
        raise DesignError(f"[motors] model={model!r} needs slew_rate_rad_per_s = the motors' slew rate (rad/s)")
    skews = []
    for key in ("start_skew_s", "clock_offset_s"):
        v = given.get(key)
        if v is not None:
            if model != "phase-locked":
                raise DesignError(f"[motors] {key}={v!r} applies only to model='phase-locked', not {model!r}")
            v = _number("motors", key, v, nonneg=True)
            if v > 1.0:
                raise DesignError(f"[motors] {key}={v!r} s must be at most 1 s (a skew, not a period)")
        elif model == "phase-locked":
            raise DesignError(f"[motors] model='phase-locked' needs {key} (s, >= 0)")
        skews.append(v)
    return model, rate, skews[0], skews[1]


def _number(section: str, key: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(f"[{section}] {key}={value!r} must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise DesignError(f"[{section}] {key}={value!r} must be finite")
    if positive and not v > 0:
        raise DesignError(f"[{section}] {key}={v!r} must be > 0")
    if nonneg and not v >= 0:
        raise DesignError(f"[{section}] {key}={v!r} must be >= 0")
    return v


#: Lengths in a design file beyond this (m) are refused as unit slips (mm typed as m): a Modboat is 0.15 m across.
_MAX_LENGTH_M = 1.0


def _length(section: str, key: str, value: Any, **kw: bool) -> float:
    """A length in m, as :func:`_number`, refused beyond :data:`_MAX_LENGTH_M` with the likely fix."""
    v = _number(section, key, value, **kw)
    if abs(v) > _MAX_LENGTH_M:
        raise DesignError(f"[{section}] {key}={v!r} m is beyond {_MAX_LENGTH_M:g} m: lengths in a design are in "
                          f"metres (did you mean {key} = {v / 1000:g}, i.e. {v:g} mm?)")
    return v


def _numbers(section: str, key: str, value: Any, *, positive: bool = True, min_len: int = 1) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) < min_len:
        raise DesignError(f"[{section}] {key}={value!r} must be a list of at least {min_len} numbers")
    return tuple(_number(section, f"{key}[{i}]", v, positive=positive) for i, v in enumerate(value))


def _check_knots(value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, (list, tuple)) or len(value) < 2:
        raise DesignError(f"[tail] knots={value!r} must be a list of at least two [delta_rad, r_m] pairs")
    out: list[tuple[float, float]] = []
    for i, k in enumerate(value):
        if not isinstance(k, (list, tuple)) or len(k) != 2:
            raise DesignError(f"[tail] knots[{i}]={k!r} must be a pair [delta_rad, r_m]")
        d = _number("tail", f"knots[{i}].delta", k[0])
        r = _length("tail", f"knots[{i}].r", k[1])
        if abs(d - _PI) < _ANGLE_SNAP:
            d = _PI
        elif abs(d + _PI) < _ANGLE_SNAP:
            d = -_PI
        if not -_PI <= d <= _PI:
            raise DesignError(f"[tail] knots[{i}].delta={d!r} must be in [-pi, pi] rad"
                              + (f" (degrees? {d:g} deg is {math.radians(d):.6g} rad)" if abs(d) <= 180 else ""))
        if not r > 0:
            raise DesignError(f"[tail] knots[{i}].r={r!r} must be > 0 m (the outline radius must be positive everywhere)")
        out.append((d, r))
    for i in range(1, len(out)):
        if not out[i][0] > out[i - 1][0]:
            raise DesignError(
                f"[tail] knots out of order: knots[{i}].delta={out[i][0]!r} must be greater than "
                f"knots[{i - 1}].delta={out[i - 1][0]!r}"
            )
    if out[0][0] == -_PI and out[-1][0] == _PI and abs(out[0][1] - out[-1][1]) > 1e-12:
        raise DesignError(
            f"[tail] knots at delta=-pi and delta=pi are the same direction but give r={out[0][1]!r} "
            f"and r={out[-1][1]!r}"
        )
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class TailDesign:
    """An immutable Modboat design: tail outline plus the paper's other parameters.

    Build one with :meth:`modboat`, :meth:`from_toml` or :meth:`from_dict`;
    derive variants with :meth:`replace`.  All values are SI (m, rad, s, kg, N).

    Attributes
    ----------
    profile : {"tent", "piecewise-linear"}
    r_t : float, m
        Top-body radius; docked neighbours sit ``2 r_t`` apart.
    r_p, theta_w : float (m, rad) or None
        Tent parameters (None for a piecewise-linear profile).
    knots : tuple of (delta rad, r m)
        The outline as polar knots relative to the tail-tip direction, in
        increasing delta over [-pi, pi], interpolated linearly and periodically.
        For the tent these are ``(-pi, r_back), (0, r_t + r_p), (pi, r_back)``.
    period_s, amplitude_max, amplitude_deadzone : float (s, rad, rad)
    period_min_s, period_max_s : float, s
        The admissible periods: a command whose period lies outside
        ``[period_min_s, period_max_s]`` is rejected.  ``period_s`` (nominal)
        lies in that range.
    thrust_slope : float, N/rad
        Slope ``k`` of the thrust map ``f0(A) = k (A - A_dz)``.
    thrust_slope_is_estimate : bool
    alpha, gamma : tuple of float
        Wake thrust proportions ``alpha(k)`` and compensation factors
        ``gamma(k)`` for k = 1, 2, ...; beyond the table the last value holds.
    mass, inertia : float (kg, kg m^2)
        One boat's mass and yaw inertia about its own centre.
    k_pv, k_dv, k_ptheta, k_dtheta : float
        Controller gains (1/s, -, 1/s^2, 1/s).
    drag_c_l, drag_c_r : tuple of float (kg/m, kg m^2)
        Parallel-configuration drag tables for widths 1, 2, ...
    motor_model : {"synchronized", "equal-speed", "independent", "phase-locked"} or None
        What the firmware's motors do at a cycle change, as the design file's
        ``[motors] model`` declares it (None: not declared; the guard then
        assumes :data:`ASSUMED_MOTOR_MODEL`, see :attr:`assumed_motor_model`).
    slew_rate : float or None, rad/s
        ``[motors] slew_rate_rad_per_s``: every motor's maximum slew rate
        (required for ``equal-speed`` and ``phase-locked``).
    start_skew_s, clock_offset_s : float or None, s
        ``phase-locked`` only: the largest difference between two boats'
        start times of a cycle change, and the largest offset between two
        boats' waveform clocks within a cycle (a boat running ``delta`` late
        follows ``phi0 + A cos(w (t - delta)) cos(phi0)``); docs/model.md.
    name : str
    """

    profile: str
    r_t: float
    r_p: float | None
    theta_w: float | None
    knots: tuple[tuple[float, float], ...]
    period_s: float
    amplitude_max: float
    amplitude_deadzone: float
    period_min_s: float
    period_max_s: float
    thrust_slope: float
    thrust_slope_is_estimate: bool
    alpha: tuple[float, ...]
    gamma: tuple[float, ...]
    wake_beyond_table: str
    mass: float
    inertia: float
    k_pv: float
    k_dv: float
    k_ptheta: float
    k_dtheta: float
    drag_c_l: tuple[float, ...]
    drag_c_r: tuple[float, ...]
    name: str = "modboat"
    motor_model: str | None = None
    slew_rate: float | None = None
    start_skew_s: float | None = None
    clock_offset_s: float | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def modboat(cls) -> "TailDesign":
        """The paper's design (tent tail, Table of tail parameters), embedded in the package.

        Examples
        --------
        >>> d = TailDesign.modboat()
        >>> round(d.r_max, 4)
        0.0912
        """
        return cls.from_dict({"motors": dict(_PAPER_MOTORS)}, name="modboat")

    @classmethod
    def from_toml(cls, path: str | Path) -> "TailDesign":
        """Read a design file; sections other than ``[tail]`` default to the paper's values.

        Raises
        ------
        DesignError
            Unreadable file, TOML syntax error, unknown section or key, wrong
            type, or an invalid value (the message names the field and value).
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise DesignError(f"design file {str(p)!r} cannot be read: {exc}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DesignError(f"design file {str(p)!r} is not valid TOML: {exc}") from None
        name = data.pop("name", p.stem)
        if not isinstance(name, str):
            raise DesignError(f"name={name!r} must be a string")
        return cls.from_dict(data, name=name)

    @classmethod
    def from_dict(cls, data: dict, *, name: str = "custom") -> "TailDesign":
        """Build a design from the sections of a design file, as a dict of dicts."""
        if not isinstance(data, dict):
            raise DesignError(f"design={data!r} must be a table of sections")
        unknown = set(data) - set(_PAPER) - {"motors"}
        if unknown:
            raise DesignError(f"unknown design section(s) {sorted(unknown)}; known: {sorted([*_PAPER, 'motors'])}")
        motor_model, slew_rate, start_skew, clock_offset = _check_motors(data.get("motors"))
        sec: dict[str, dict[str, Any]] = {}
        for s, defaults in _PAPER.items():
            given = data.get(s, {})
            if not isinstance(given, dict):
                raise DesignError(f"[{s}]={given!r} must be a table")
            if s == "tail" and given:
                profile = given.get("profile", "tent")
                if profile not in _TAIL_KEYS:
                    raise DesignError(f"[tail] profile={profile!r} is unknown; known: {sorted(_TAIL_KEYS)}")
                bad = set(given) - _TAIL_KEYS[profile]
                if bad:
                    raise DesignError(f"[tail] unknown key(s) {sorted(bad)} for profile={profile!r}; known: "
                                      f"{sorted(_TAIL_KEYS[profile])}")
                merged = {"profile": profile}
                if profile == "tent":
                    merged.update({k: defaults[k] for k in ("r_t", "r_p", "theta_w")})
                else:
                    merged["r_t"] = defaults["r_t"]
                merged.update(given)
                sec[s] = merged
                continue
            bad = set(given) - set(defaults)
            if bad:
                raise DesignError(f"[{s}] unknown key(s) {sorted(bad)}; known: {sorted(defaults)}")
            sec[s] = {**defaults, **given}

        t = sec["tail"]
        r_t = _length("tail", "r_t", t["r_t"], positive=True)
        if t["profile"] == "tent":
            r_p = _length("tail", "r_p", t["r_p"], nonneg=True)
            theta_w = _number("tail", "theta_w", t["theta_w"])
            if not 0 < theta_w <= _PI:
                raise DesignError(f"[tail] theta_w={theta_w!r} must be in (0, pi] rad"
                                  + (f" (degrees? {theta_w:g} deg is {math.radians(theta_w):.6g} rad)"
                                     if 0 < theta_w <= 180 else ""))
            r_back = r_t + r_p * (1.0 - _PI / theta_w)
            if not r_back > 0:
                # the tent keeps falling past theta_w: r(pi) = r_t + r_p (1 - pi / theta_w) must stay > 0
                rp_max = r_t / (_PI / theta_w - 1.0)
                tw_min = _PI * r_p / (r_t + r_p)
                raise DesignError(
                    f"[tail] r_t={r_t!r}, r_p={r_p!r}, theta_w={theta_w!r} give radius {r_back:.6g} m "
                    "opposite the tip (r_t + r_p (1 - pi / theta_w)); the outline radius must be positive "
                    f"everywhere. Admissible: r_p < {rp_max:.6g} m at this r_t and theta_w, or theta_w > "
                    f"{tw_min:.6g} rad at this r_t and r_p, or r_t > {r_p * (_PI / theta_w - 1.0):.6g} m"
                )
            knots = ((-_PI, r_back), (0.0, r_t + r_p), (_PI, r_back))
        else:
            r_p = theta_w = None
            if "knots" not in t:
                raise DesignError("[tail] profile='piecewise-linear' needs knots = [[delta_rad, r_m], ...]")
            knots = _check_knots(t["knots"])

        w = sec["waveform"]
        period = _number("waveform", "period_s", w["period_s"], positive=True)
        p_min = _number("waveform", "period_min_s", w["period_min_s"], positive=True)
        p_max = _number("waveform", "period_max_s", w["period_max_s"], positive=True)
        if not p_min <= period <= p_max:
            raise DesignError(
                f"[waveform] period_s={period!r} s must lie in [period_min_s, period_max_s] = [{p_min!r}, {p_max!r}] s"
            )
        a_max = _number("waveform", "amplitude_max_rad", w["amplitude_max_rad"], positive=True)
        a_dz = _number("waveform", "amplitude_deadzone_rad", w["amplitude_deadzone_rad"], nonneg=True)
        if not a_max <= _PI:
            raise DesignError(f"[waveform] amplitude_max_rad={a_max!r} must be <= pi rad")
        if not a_dz < a_max:
            raise DesignError(f"[waveform] amplitude_deadzone_rad={a_dz!r} must be below amplitude_max_rad={a_max!r}")
        th = sec["thrust"]
        slope = _number("thrust", "slope_n_per_rad", th["slope_n_per_rad"], positive=True)
        est = th["slope_is_estimate"]
        if not isinstance(est, bool):
            raise DesignError(f"[thrust] slope_is_estimate={est!r} must be true or false")
        wk = sec["wake"]
        alpha = _numbers("wake", "alpha", wk["alpha"])
        gamma = _numbers("wake", "gamma", wk["gamma"])
        if gamma[0] != 1.0:
            raise DesignError(
                f"[wake] gamma={list(gamma)!r}: the table starts at gamma(1), which is 1 (the front boat of a column "
                f"swims in no wake), not {gamma[0]:g}; did you forget it? (did you mean gamma = "
                f"{[1.0, *gamma]!r}?)")
        if any(a > 1.0 for a in alpha):
            raise DesignError(f"[wake] alpha={list(alpha)!r}: every thrust proportion must be in (0, 1]")
        if wk["beyond_table"] not in _WAKE_RULES:
            raise DesignError(f"[wake] beyond_table={wk['beyond_table']!r} is unknown; known: {list(_WAKE_RULES)}")
        b = sec["boat"]
        g = sec["gains"]
        dr = sec["drag"]
        c_l = _numbers("drag", "c_l_kg_per_m", dr["c_l_kg_per_m"], min_len=2)
        c_r = _numbers("drag", "c_r_kg_m2", dr["c_r_kg_m2"], min_len=2)
        return cls(
            profile=t["profile"],
            r_t=r_t,
            r_p=r_p,
            theta_w=theta_w,
            knots=knots,
            period_s=period,
            amplitude_max=a_max,
            amplitude_deadzone=a_dz,
            period_min_s=p_min,
            period_max_s=p_max,
            thrust_slope=slope,
            thrust_slope_is_estimate=est,
            alpha=alpha,
            gamma=gamma,
            wake_beyond_table=wk["beyond_table"],
            mass=_number("boat", "mass_kg", b["mass_kg"], positive=True),
            inertia=_number("boat", "inertia_kg_m2", b["inertia_kg_m2"], positive=True),
            k_pv=_number("gains", "k_pv", g["k_pv"], nonneg=True),
            k_dv=_number("gains", "k_dv", g["k_dv"], nonneg=True),
            k_ptheta=_number("gains", "k_ptheta", g["k_ptheta"], nonneg=True),
            k_dtheta=_number("gains", "k_dtheta", g["k_dtheta"], nonneg=True),
            drag_c_l=c_l,
            drag_c_r=c_r,
            name=name,
            motor_model=motor_model,
            slew_rate=slew_rate,
            start_skew_s=start_skew,
            clock_offset_s=clock_offset,
        )

    @classmethod
    def piecewise_linear(cls, knots: Iterable[tuple[float, float]], *, r_t: float = 0.0762, name: str = "custom",
                         **sections: Any) -> "TailDesign":
        """A design with a piecewise-linear tail given as ``[(delta_rad, r_m), ...]``.

        Examples
        --------
        >>> d = TailDesign.piecewise_linear([(-math.pi, 0.02), (0.0, 0.09), (math.pi, 0.02)])
        >>> d.profile
        'piecewise-linear'
        """
        data = {"tail": {"profile": "piecewise-linear", "r_t": r_t, "knots": [list(k) for k in knots]}}
        data.update(sections)
        return cls.from_dict(data, name=name)

    def replace(self, **changes: dict[str, Any] | None) -> "TailDesign":
        """A copy with some section values changed, re-validated (keys as in the design file).

        ``changes`` maps section names to dicts, e.g.
        ``design.replace(wake={"gamma": [1.0, 2.1, 1.07]})``.
        """
        data: dict[str, Any] = self.to_sections()
        for s, vals in changes.items():
            if s == "motors":
                data["motors"] = dict(vals) if isinstance(vals, dict) else vals
                continue
            if s not in data:
                raise DesignError(f"unknown design section {s!r}; known: {sorted(data)}")
            if not isinstance(vals, dict):
                raise DesignError(f"[{s}]={vals!r} must be a dict of keys to values")
            if s == "tail" and "profile" in vals and vals["profile"] != data["tail"]["profile"]:
                data["tail"] = dict(vals)
            else:
                data[s] = {**data[s], **vals}
        return TailDesign.from_dict(data, name=self.name)

    # ------------------------------------------------------------------ derived quantities
    @property
    def r_max(self) -> float:
        """Largest outline radius (m); the Lipschitz constant of the clearance per angle (docs/conventions.md §3)."""
        return max(r for _, r in self.knots)

    @property
    def assumed_motor_model(self) -> str:
        """The motor model the guard and certify assume: the declared one, else :data:`ASSUMED_MOTOR_MODEL`."""
        return self.motor_model if self.motor_model is not None else ASSUMED_MOTOR_MODEL

    def motor_summary(self, model: str | None = None) -> str:
        """The motor model in words with its tolerances, for every output that names it.

        Examples
        --------
        >>> TailDesign.modboat().motor_summary()
        'phase-locked (slew 10.47 rad/s, start skew <= 10 ms, clock offset <= 10 ms)'
        """
        m = self.assumed_motor_model if model is None else check_motor_model(model, "model")
        if m == "phase-locked" and self.motor_model == "phase-locked":
            return (f"phase-locked (slew {self.slew_rate:.2f} rad/s, start skew <= {self.start_skew_s * 1e3:g} ms, "
                    f"clock offset <= {self.clock_offset_s * 1e3:g} ms)")
        if m == "equal-speed" and self.slew_rate is not None:
            return f"equal-speed (slew {self.slew_rate:.2f} rad/s, no skew)"
        return m

    @property
    def r_min(self) -> float:
        """Smallest outline radius (m)."""
        return min(r for _, r in self.knots)

    @property
    def pitch(self) -> float:
        """Lattice pitch ``2 r_t`` (m)."""
        return 2.0 * self.r_t

    def knot_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Knots closed periodically: delta strictly increasing over one full turn, r matching.

        The first knot is repeated at ``delta + 2 pi`` (unless both -pi and pi
        are knots already), so consecutive entries are the linear pieces.
        """
        d = [k[0] for k in self.knots]
        r = [k[1] for k in self.knots]
        if not (d[0] == -_PI and d[-1] == _PI):
            d.append(d[0] + 2.0 * _PI)
            r.append(r[0])
        return np.array(d, dtype=float), np.array(r, dtype=float)

    def radius(self, delta: ArrayLike) -> float | np.ndarray:
        """Outline radius (m) at angle ``delta`` (rad) from the tail-tip direction.

        Examples
        --------
        >>> d = TailDesign.modboat()
        >>> round(float(d.radius(0.62)), 4)   # r_t at +-theta_w
        0.0762
        """
        kd, kr = self.knot_arrays()
        x = np.asarray(delta, dtype=float)
        u = kd[0] + np.mod(x - kd[0], 2.0 * _PI)
        out = np.interp(u, kd, kr)
        return float(out) if out.ndim == 0 else out

    def alpha_of(self, k: int) -> float:
        """Wake thrust proportion ``alpha(k)`` for a boat with ``k - 1`` boats ahead (last value beyond the table)."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise DesignError(f"k={k!r} must be an integer >= 1")
        return self.alpha[min(int(k), len(self.alpha)) - 1]

    def gamma_of(self, k: int) -> float:
        """Wake compensation factor ``gamma(k)`` from the design's table (last value beyond it)."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise DesignError(f"k={k!r} must be an integer >= 1")
        return self.gamma[min(int(k), len(self.gamma)) - 1]

    # ------------------------------------------------------------------ serialisation
    def to_sections(self) -> dict[str, dict[str, Any]]:
        """The design as design-file sections (round-trips through :meth:`from_dict`)."""
        if self.profile == "tent":
            tail = {"profile": "tent", "r_t": self.r_t, "r_p": self.r_p, "theta_w": self.theta_w}
        else:
            tail = {"profile": self.profile, "r_t": self.r_t, "knots": [list(k) for k in self.knots]}
        out = {
            "tail": tail,
            "waveform": {
                "period_s": self.period_s,
                "period_min_s": self.period_min_s,
                "period_max_s": self.period_max_s,
                "amplitude_max_rad": self.amplitude_max,
                "amplitude_deadzone_rad": self.amplitude_deadzone,
            },
            "thrust": {"slope_n_per_rad": self.thrust_slope, "slope_is_estimate": self.thrust_slope_is_estimate},
            "wake": {"alpha": list(self.alpha), "gamma": list(self.gamma), "beyond_table": self.wake_beyond_table},
            "boat": {"mass_kg": self.mass, "inertia_kg_m2": self.inertia},
            "gains": {"k_pv": self.k_pv, "k_dv": self.k_dv, "k_ptheta": self.k_ptheta, "k_dtheta": self.k_dtheta},
            "drag": {"c_l_kg_per_m": list(self.drag_c_l), "c_r_kg_m2": list(self.drag_c_r)},
        }
        if self.motor_model is not None:
            out["motors"] = {"model": self.motor_model}
            if self.slew_rate is not None:
                out["motors"]["slew_rate_rad_per_s"] = self.slew_rate
            if self.start_skew_s is not None:
                out["motors"]["start_skew_s"] = self.start_skew_s
            if self.clock_offset_s is not None:
                out["motors"]["clock_offset_s"] = self.clock_offset_s
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: name, sections and a content hash."""
        return {"name": self.name, **self.to_sections(), "sha256": self.content_hash()}

    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON of the sections (the name does not count)."""
        blob = json.dumps(self.to_sections(), sort_keys=True, separators=(",", ":")).encode()
        return hashlib.sha256(blob).hexdigest()
