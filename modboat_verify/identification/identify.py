"""The paper's identification procedures: drag from impulse responses, wake proportions from a thrust stand.

Drag (paper Sec. II-B)
----------------------
"A linear (angular) impulse is delivered to the configuration, and the
resulting linear (angular) velocity is tracked.  A nonlinear least-squares fit
to a quadratic drag model then gives C_L and C_R when the moment of inertia
and mass are known."  After the impulse the raft coasts:
``m dv/dt = -C_L |v| v`` (resp. ``I dOmega/dt = -C_R |Omega| Omega``), whose
solution in position is

    s(t) = s0 + sign(v0) (m / C) ln(1 + C |v0| (t - t0) / m)

with ``s`` the displacement along the raft's surge axis (resp. the unwrapped
yaw and ``I`` for ``m``).  We fit ``s(t)`` to the tracked positions, not a
differentiated velocity, so the tracker's noise enters once.  The fit starts
at the sample of the largest speed (the end of the push; ``start_s`` moves
it) and runs to the end of the log (``end_s``).  Unknowns: ``C`` and one
``(s0, v0)`` per log; several logs of one raft share ``C``.  The interval is
the Jacobian covariance ``s^2 (J^T J)^-1`` (``s^2`` the residual variance)
with Student's t at the requested confidence (``scipy.optimize.least_squares``).

Wake proportions (paper Sec. IV, eq. findAlpha)
-----------------------------------------------
A column on a thrust stand; all boats get the same amplitude; the baseline
is one boat alone, then the front 1, 2, ... boats of the column are actuated.
The baseline line ``f = m0 (A - A0)`` fixes the slope ``m0`` and the
x-intercept ``A0``; each case ``k`` gets the best slope ``m_k`` of a line
through ``(A0, 0)``, and ``alpha(k) = (m_k - m_(k-1)) / m0`` with ``m_0 = 0``
(the paper's eq. writes ``m_0`` both for the baseline and for "no boat"; read
literally ``alpha(1)`` would be ``m_1 / m_0 - 1``, about 0).  Then
``gamma(1) = 1`` and ``gamma(k) = alpha(k-1) / alpha(k)`` (Definition "wake
compensation factor").  Intervals: a bootstrap over the rows within each case
(the two-stage fit has no closed-form covariance).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable

import numpy as np

from ..errors import DataError
from ..model.design import TailDesign
from ..model.lattice import Lattice
from .logs import MocapLog, ThrustTable
from ..sim.plant import MotionCapture, Plant, _num

__all__ = ["MOTIONS", "DragFit", "AlphaFit", "fit_drag", "fit_alpha", "classify_motion", "simulate_impulse",
           "synthetic_thrust_stand", "gammas_from_alphas"]

MOTIONS = ("surge", "yaw")
_SMOOTH_S = 0.1  # s, moving-average window for locating the end of the push


@dataclasses.dataclass(frozen=True)
class DragFit:
    """One drag coefficient fitted to impulse responses.

    Attributes
    ----------
    motion : {"surge", "yaw"}
    value : float
        ``C_L`` (kg/m) for surge, ``C_R`` (kg m^2) for yaw.
    std : float
        Standard error from the Jacobian covariance (same unit).
    interval : (float, float)
        ``value -+ t * std`` at ``confidence``.
    confidence : float
    samples, dof : int
        Points fitted and residual degrees of freedom.
    residual_rms : float
        m (surge) or rad (yaw).
    windows : list of (float, float)
        Fitted time span of each log (s).
    initial_speeds : list of float
        Fitted ``v0`` (m/s) or ``Omega0`` (rad/s) of each log.
    inertia : float
        The mass (kg) or inertia (kg m^2) the fit assumed.
    """

    motion: str
    value: float
    std: float
    interval: tuple[float, float]
    confidence: float
    samples: int
    dof: int
    residual_rms: float
    windows: list
    initial_speeds: list
    inertia: float

    @property
    def unit(self) -> str:
        return "kg/m" if self.motion == "surge" else "kg m^2"

    @property
    def name(self) -> str:
        return "C_L" if self.motion == "surge" else "C_R"

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["interval"] = list(self.interval)
        d["name"], d["unit"] = self.name, self.unit
        return d


def classify_motion(log: MocapLog, lattice: Lattice) -> str:
    """``"surge"`` when the raft moved more than it turned (yaw times the radius of gyration), else ``"yaw"``."""
    d = math.hypot(log.x[-1] - log.x[0], log.y[-1] - log.y[0])
    r = math.sqrt(lattice.inertia / lattice.mass)
    return "surge" if d >= abs(log.yaw[-1] - log.yaw[0]) * r else "yaw"


def _smooth_rate(t, s):
    v = np.gradient(s, t)
    dt = float(np.median(np.diff(t)))
    w = max(1, int(round(_SMOOTH_S / dt)))
    if w > 1 and v.size > w:
        v = np.convolve(v, np.ones(w) / w, mode="same")
    return v


def _coordinate(log: MocapLog, motion: str) -> np.ndarray:
    if motion == "yaw":
        return log.yaw - log.yaw[0]
    th = math.atan2(float(np.mean(np.sin(log.yaw))), float(np.mean(np.cos(log.yaw))))
    e = np.array([-math.sin(th), math.cos(th)])  # the raft's surge axis (+y of S) in the world
    return (log.x - log.x[0]) * e[0] + (log.y - log.y[0]) * e[1]


def _window(log, s, start_s, end_s):
    t = log.t
    if start_s is None:
        v = np.abs(_smooth_rate(t, s))
        i0 = int(np.argmax(v[: max(2, int(0.8 * v.size))]))
    else:
        i0 = int(np.searchsorted(t, start_s))
    i1 = t.size if end_s is None else int(np.searchsorted(t, end_s, side="right"))
    if i1 - i0 < 6:
        raise DataError(f"{log.source or 'log'}: the fit window [{t[min(i0, t.size - 1)]:.3f}, "
                        f"{t[max(i1 - 1, 0)]:.3f}] s holds {max(i1 - i0, 0)} samples; at least 6 are needed")
    return i0, i1


def fit_drag(logs: MocapLog | Iterable[MocapLog], lattice: Lattice, *, motion: str = "auto",
             start_s: float | None = None, end_s: float | None = None, confidence: float = 0.95,
             added_inertia: float = 0.0) -> DragFit:
    """Fit ``C_L`` or ``C_R`` to one or more impulse responses of one raft (the paper's procedure).

    Parameters
    ----------
    logs : MocapLog or sequence of MocapLog
        Tracked coasts after a push (surge) or a twist (yaw).
    lattice : Lattice
        The raft: its mass ``N m_1`` (kg) and inertia ``I`` (kg m^2) are known.
    motion : {"auto", "surge", "yaw"}
        ``auto``: :func:`classify_motion` on the first log; all logs must agree.
    start_s, end_s : float, s, optional
        Fit window (default: from the largest speed to the end).
    confidence : float in (0, 1)
    added_inertia : float
        Fraction of ``m`` (or ``I``) to add as entrained water; 0 as in the
        paper (the fit then returns the drag the controller's model needs).

    Returns
    -------
    DragFit

    Raises
    ------
    DataError
        Too few samples, no motion, a fit that does not converge.
    ValueError
        Bad arguments.
    """
    from scipy import optimize, stats

    if isinstance(logs, MocapLog):
        logs = [logs]
    logs = list(logs)
    if not logs or not all(isinstance(g, MocapLog) for g in logs):
        raise ValueError(f"logs={logs!r} must be MocapLog objects (read_mocap_csv)")
    if not isinstance(lattice, Lattice):
        raise ValueError(f"lattice={lattice!r} must be a Lattice")
    confidence = _num("confidence", confidence, lo=0.0, lo_open=True)
    if confidence >= 1.0:
        raise ValueError(f"confidence={confidence!r} must be in (0, 1)")
    added_inertia = _num("added_inertia", added_inertia, lo=0.0, hi=10.0)
    if motion == "auto":
        kinds = {classify_motion(g, lattice) for g in logs}
        if len(kinds) > 1:
            raise DataError("the logs mix pushes and twists; fit them separately (motion='surge' or 'yaw')")
        motion = kinds.pop()
    if motion not in MOTIONS:
        raise ValueError(f"motion={motion!r} is unknown; choose auto, surge or yaw")
    mass = (lattice.mass if motion == "surge" else lattice.inertia) * (1.0 + added_inertia)

    taus, ys, windows, guesses = [], [], [], []
    for g in logs:
        s = _coordinate(g, motion)
        with np.errstate(all="ignore"):
            i0, i1 = _window(g, s, start_s, end_s)
        tau = g.t[i0:i1] - g.t[i0]
        y = s[i0:i1]
        if y[-1] < y[0]:
            y = -y
        travel = float(y[-1] - y[0])
        scale = 1e-4 if motion == "surge" else 1e-3
        if not travel > scale:
            raise DataError(f"{g.source or 'log'}: the raft {'moved' if motion == 'surge' else 'turned'} only "
                            f"{travel:.3g} {'m' if motion == 'surge' else 'rad'} in the fit window; no impulse to fit")
        n_head = max(3, int(0.1 * tau.size))
        v0 = max(float(np.polyfit(tau[:n_head], y[:n_head], 1)[0]), travel / tau[-1])
        # travel = (m/C) ln(1 + C v0 T / m): a few fixed-point steps for the first guess of C
        c = mass / (v0 * tau[-1])
        for _ in range(50):
            c = max(mass * math.log1p(c * v0 * tau[-1] / mass) / travel, 1e-12)
        taus.append(tau)
        ys.append(y)
        windows.append((float(g.t[i0]), float(g.t[i1 - 1])))
        guesses.append((float(y[0]), v0, c))

    n_logs = len(logs)
    c0 = float(np.median([gs[2] for gs in guesses]))
    x0 = [math.log(c0)] + [v for gs in guesses for v in (gs[0], math.log(gs[1]))]

    def model(p, j):
        c, s0, v0 = math.exp(p[0]), p[1 + 2 * j], math.exp(p[2 + 2 * j])
        return s0 + (mass / c) * np.log1p(c * v0 * taus[j] / mass)

    def resid(p):
        return np.concatenate([model(p, j) - ys[j] for j in range(n_logs)])

    try:
        with np.errstate(all="ignore"):
            sol = optimize.least_squares(resid, x0, method="lm", x_scale="jac")
    except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
        raise DataError(f"the drag fit failed: {exc}") from None
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise DataError(f"the drag fit did not converge: {sol.message}")
    n = sum(t.size for t in taus)
    p = sol.x.size
    dof = n - p
    if dof < 1:
        raise DataError(f"{n} samples for {p} unknowns: nothing left to estimate the noise")
    r = sol.fun
    s2 = float(r @ r) / dof
    jac = sol.jac
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    c = math.exp(sol.x[0])
    std = c * math.sqrt(max(float(cov[0, 0]), 0.0))  # d exp(u) = exp(u) du
    q = float(stats.t.ppf(0.5 + confidence / 2.0, dof))
    return DragFit(motion=motion, value=c, std=std, interval=(c - q * std, c + q * std), confidence=confidence,
                   samples=n, dof=dof, residual_rms=math.sqrt(float(r @ r) / n), windows=windows,
                   initial_speeds=[math.exp(sol.x[2 + 2 * j]) for j in range(n_logs)], inertia=mass)


def simulate_impulse(lattice: Lattice, *, design: TailDesign | None = None, plant: Plant | None = None,
                     mocap: MotionCapture | None = None, motion: str = "surge", speed: float | None = None,
                     pulse_s: float = 0.3, seconds: float = 20.0, rest_s: float = 1.0, seed: int = 0,
                     dt: float = 1.0 / 120.0) -> MocapLog:
    """A simulated impulse test: the raft at rest, a short push (or twist), then the tracked coast.

    The push is a constant force along the raft's surge axis (or a torque)
    lasting ``pulse_s``, sized so that without drag it would reach ``speed``
    (m/s, default 0.1; rad/s for yaw, default 0.6).  The plant's true drag
    (:meth:`Plant.drag`), added mass and inertia act; no motor moves.  The
    tracker (``mocap``) adds its position and yaw noise at its rate.

    Returns
    -------
    MocapLog
        World-frame samples ``t, x, y, yaw`` at the tracker's rate.

    Examples
    --------
    >>> log = simulate_impulse(Lattice.from_file("parallel-2"), seconds=5.0)
    >>> round(float(log.t[-1]), 3)
    6.0
    """
    from ..sim.plant import _rk4_segment

    d = design if design is not None else TailDesign.modboat()
    pl = plant if plant is not None else Plant.ideal()
    mc = mocap if mocap is not None else MotionCapture.optitrack()
    if motion not in MOTIONS:
        raise ValueError(f"motion={motion!r} is unknown; choose surge or yaw")
    speed = (0.1 if motion == "surge" else 0.6) if speed is None else _num("speed", speed, lo=0.0, lo_open=True)
    pulse_s = _num("pulse_s", pulse_s, lo=0.0, lo_open=True, hi=10.0)
    seconds = _num("seconds", seconds, lo=0.0, lo_open=True, hi=3600.0)
    rest_s = _num("rest_s", rest_s, lo=0.0, hi=60.0)
    dt = _num("dt", dt, lo=0.0, lo_open=True, hi=0.1)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} must be a non-negative integer")
    c_l, c_r, c_s = pl.drag(lattice, d)
    m = lattice.mass * (1.0 + pl.added_mass)
    inertia = lattice.inertia * (1.0 + pl.added_inertia)
    force = (lattice.mass if motion == "surge" else lattice.inertia) * speed / pulse_s
    fy, tq = (force, 0.0) if motion == "surge" else (0.0, force)
    rng = np.random.default_rng(seed)
    s = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    n_rest, n_push = int(round(rest_s / dt)), max(1, int(round(pulse_s / dt)))
    n_coast = int(round(seconds / dt))
    parts = [s[None, :]]
    t0 = 0.0
    for n, f, q in ((n_rest, 0.0, 0.0), (n_push, fy, tq), (n_coast, 0.0, 0.0)):
        if n == 0:
            continue
        seg = _rk4_segment(parts[-1][-1], n, dt, t0, (m, inertia, c_l, c_s, c_r, f, q, 0.0, 0.0, 0.0, 0.0, 0.0))
        parts.append(seg[1:])
        t0 += n * dt
    states = np.concatenate(parts)
    t = dt * np.arange(states.shape[0])
    every = max(1, int(round(1.0 / (mc.rate_hz * dt))))
    sel = np.arange(0, t.size, every)
    st = states[sel]
    x = st[:, 0] + mc.position_noise_m * rng.standard_normal(sel.size)
    y = st[:, 1] + mc.position_noise_m * rng.standard_normal(sel.size)
    yaw = st[:, 2] + mc.yaw_noise_rad * rng.standard_normal(sel.size)
    return MocapLog(t[sel], x, y, yaw, source=f"simulated {motion} impulse, {lattice.name or 'raft'}, seed {seed}")


# ---------------------------------------------------------------------- alpha
@dataclasses.dataclass(frozen=True)
class AlphaFit:
    """The thrust-stand fit: baseline line, per-case slopes, ``alpha(k)`` and ``gamma(k)`` with intervals.

    Attributes
    ----------
    baseline_slope : float, N/rad
        ``m0``, the slope of one boat alone.
    intercept_rad : float, rad
        ``A0``, the x-intercept all lines share (the dead zone the stand saw).
    slopes : tuple of float, N/rad
        ``m_1 .. m_K``.
    alpha, gamma : tuple of float
        ``alpha(1..K)`` and ``gamma(1..K)``.
    alpha_interval, gamma_interval : tuple of (float, float)
        Bootstrap percentile intervals at ``confidence``.
    """

    baseline_slope: float
    intercept_rad: float
    slopes: tuple
    alpha: tuple
    gamma: tuple
    alpha_interval: tuple
    gamma_interval: tuple
    intercept_interval: tuple
    confidence: float
    rows: int
    resamples: int

    def design_tables(self) -> tuple[tuple[float, ...], tuple[float, ...], list[str]]:
        """``(alphas, gammas, notes)`` usable as a design's wake table.

        A design's ``alpha`` must lie in ``(0, 1]``: an estimate above 1
        whose interval reaches 1 is held at 1.0 (a note says so); one whose
        interval lies above 1 is an error, as is one at or below 0.
        """
        out, notes = [], []
        for k, (a, (lo, hi)) in enumerate(zip(self.alpha, self.alpha_interval), start=1):
            if a <= 0.0:
                raise DataError(f"alpha({k}) = {a:.4g} is not positive: the stand saw no extra thrust from boat {k}")
            if a > 1.0:
                if lo > 1.0:
                    raise DataError(f"alpha({k}) = {a:.4g} (interval [{lo:.4g}, {hi:.4g}]) is above 1: boat {k} "
                                    f"gained thrust in the wake; the wake model needs alpha <= 1")
                notes.append(f"alpha({k}) = {a:.4f} measured, interval reaches 1: held at 1.0")
                a = 1.0
            out.append(float(a))
        return tuple(out), gammas_from_alphas(out), notes

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        for k in ("slopes", "alpha", "gamma"):
            d[k] = list(d[k])
        for k in ("alpha_interval", "gamma_interval"):
            d[k] = [list(v) for v in d[k]]
        d["intercept_interval"] = list(self.intercept_interval)
        return d


def gammas_from_alphas(alphas) -> tuple[float, ...]:
    """``gamma(1) = 1``, ``gamma(k) = alpha(k-1) / alpha(k)`` (the paper's definition).

    Examples
    --------
    >>> [round(g, 4) for g in gammas_from_alphas([1.0, 0.72, 0.67])]
    [1.0, 1.3889, 1.0746]
    """
    a = [float(v) for v in alphas]
    if not a or any(not math.isfinite(v) or v <= 0 for v in a):
        raise ValueError(f"alphas={alphas!r} must be positive and finite")
    return tuple([1.0] + [a[k - 1] / a[k] for k in range(1, len(a))])


def _alpha_point(case, amp, thr, ks):
    b = case == 0
    if np.ptp(amp[b]) == 0.0:
        raise DataError("the baseline rows share one amplitude; a line needs at least two")
    c1, c0 = np.polyfit(amp[b], thr[b], 1)
    if not c1 > 0:
        raise DataError(f"the baseline slope is {c1:.4g} N/rad; thrust must grow with the amplitude")
    a0 = -c0 / c1
    slopes = []
    for k in ks:
        sel = case == k
        u = amp[sel] - a0
        den = float(u @ u)
        if den == 0.0:
            raise DataError(f"case {k}: every amplitude equals the intercept {a0:.4g} rad")
        slopes.append(float(u @ thr[sel]) / den)
    m = [0.0] + slopes
    alpha = [(m[k] - m[k - 1]) / c1 for k in range(1, len(m))]
    return float(c1), float(a0), slopes, alpha


def fit_alpha(table: ThrustTable, *, amplitude_range: Iterable[float] | None = None, confidence: float = 0.95,
              resamples: int = 2000, seed: int = 0) -> AlphaFit:
    """The paper's findAlpha: ``alpha(k) = (m_k - m_(k-1)) / m0`` from thrust-stand lines sharing an x-intercept.

    Parameters
    ----------
    table : ThrustTable
    amplitude_range : (float, float), rad, optional
        Only rows with amplitudes in this range (e.g. the linear range
        ``(0.75, 2.75)`` of the paper's thrust map).
    confidence : float in (0, 1)
    resamples : int
        Bootstrap resamples (rows drawn with replacement within each case), 100..100000.
    seed : int

    Returns
    -------
    AlphaFit

    Examples
    --------
    >>> t = synthetic_thrust_stand(noise_n=0.0)
    >>> [round(a, 3) for a in fit_alpha(t, resamples=100).alpha]
    [1.0, 0.72, 0.67]
    """
    if not isinstance(table, ThrustTable):
        raise ValueError(f"table={table!r} must be a ThrustTable (read_thrust_csv)")
    confidence = _num("confidence", confidence, lo=0.0, lo_open=True)
    if confidence >= 1.0:
        raise ValueError(f"confidence={confidence!r} must be in (0, 1)")
    if isinstance(resamples, bool) or not isinstance(resamples, (int, np.integer)) or not 100 <= resamples <= 100000:
        raise ValueError(f"resamples={resamples!r} must be an integer in [100, 100000]")
    case, amp, thr = table.case, table.amplitude, table.thrust
    if amplitude_range is not None:
        try:
            lo, hi = (float(v) for v in amplitude_range)
        except (TypeError, ValueError):
            raise ValueError(f"amplitude_range={amplitude_range!r} must be (low, high) in rad") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"amplitude_range={amplitude_range!r} must be finite with low < high (rad)")
        keep = (amp >= lo) & (amp <= hi)
        case, amp, thr = case[keep], amp[keep], thr[keep]
    ks = sorted(int(k) for k in np.unique(case) if k > 0)
    for k in [0] + ks:
        if (case == k).sum() < 2:
            raise DataError(f"case {'baseline' if k == 0 else k}: fewer than 2 rows in the amplitude range")
    if not ks or ks != list(range(1, ks[-1] + 1)):
        raise DataError(f"cases {ks} in the amplitude range must run 1..K without gaps")
    b, a0, slopes, alpha = _alpha_point(case, amp, thr, ks)
    gamma = gammas_from_alphas(alpha) if all(a > 0 for a in alpha) else tuple([1.0] + [math.nan] * (len(alpha) - 1))
    rng = np.random.default_rng(seed)
    groups = [np.nonzero(case == k)[0] for k in [0] + ks]
    boot_a, boot_g, boot_i = [], [], []
    for _ in range(int(resamples)):
        idx = np.concatenate([g[rng.integers(0, g.size, g.size)] for g in groups])
        try:
            _, bi, _, ba = _alpha_point(case[idx], amp[idx], thr[idx], ks)
        except DataError:
            continue
        boot_a.append(ba)
        boot_i.append(bi)
        boot_g.append(gammas_from_alphas(ba) if all(v > 0 for v in ba) else [math.nan] * len(ba))
    if len(boot_a) < 0.9 * resamples:
        raise DataError("the bootstrap could not refit most resamples: too few distinct amplitudes per case")
    lo_q, hi_q = 50.0 * (1.0 - confidence), 50.0 * (1.0 + confidence)
    ba, bg = np.array(boot_a), np.array(boot_g)

    def pct(col):
        col = col[np.isfinite(col)]
        return (float(np.percentile(col, lo_q)), float(np.percentile(col, hi_q))) if col.size else (math.nan, math.nan)

    return AlphaFit(
        baseline_slope=b, intercept_rad=a0, slopes=tuple(slopes), alpha=tuple(float(a) for a in alpha),
        gamma=tuple(float(g) for g in gamma), alpha_interval=tuple(pct(ba[:, j]) for j in range(len(ks))),
        gamma_interval=tuple(pct(bg[:, j]) for j in range(len(ks))), intercept_interval=pct(np.array(boot_i)),
        confidence=confidence, rows=int(case.size), resamples=int(resamples),
    )


def synthetic_thrust_stand(alpha=(1.0, 0.72, 0.67), *, slope_n_per_rad: float = 0.06, deadzone_rad: float = 0.75,
                           amplitudes=None, repeats: int = 3, noise_n: float = 0.004, seed: int = 0) -> ThrustTable:
    """Thrust-stand rows generated from a known wake table (for tests, examples and the docs; not a measurement).

    Case ``k`` reads ``m0 (A - A0) sum_(j<=k) alpha(j)`` plus Gaussian noise
    (``noise_n`` N); the baseline reads ``m0 (A - A0)``.  The default slope is
    3x the design's thrust map, as the paper's footnote reports for its stand.
    """
    a = [float(v) for v in alpha]
    if not a or any(not math.isfinite(v) or v <= 0 for v in a):
        raise ValueError(f"alpha={alpha!r} must be positive and finite")
    amps = np.arange(1.0, 2.76, 0.25) if amplitudes is None else np.asarray(amplitudes, dtype=float)
    rng = np.random.default_rng(seed)
    case, amp, thr = [], [], []
    cum = np.concatenate([[1.0], np.cumsum(a)])  # baseline, then k = 1..K
    for k, gain in enumerate(cum):
        for _ in range(int(repeats)):
            for A in amps:
                case.append(k)
                amp.append(float(A))
                thr.append(slope_n_per_rad * (A - deadzone_rad) * gain + noise_n * rng.standard_normal())
    return ThrustTable(np.array(case), np.array(amp), np.array(thr), source="synthetic")
