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

from ..errors import DataError, show_value
from ..model.design import TailDesign
from ..model.lattice import Lattice
from .logs import MocapLog, ThrustTable
from ..sim.plant import MotionCapture, Plant, _num

__all__ = ["MOTIONS", "NOISE_MODELS", "DragFit", "AlphaFit", "fit_drag", "fit_alpha", "classify_motion",
           "simulate_impulse", "ar1_noise", "synthetic_thrust_stand", "gammas_from_alphas", "ThrustFit", "fit_thrust",
           "simulate_swim"]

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
        Standard error (same unit), honest under serially correlated tracker
        noise: the AR(p) noise model fitted with the curve (generalised
        least squares), the covariance of the whitened problem
        (``noise_model``).
    interval : (float, float)
        ``value -+ t * std`` at ``confidence``.
    confidence : float
    samples, dof : int
        Points fitted and residual degrees of freedom.
    residual_rms : float
        m (surge) or rad (yaw).
    windows : list of (float, float)
        Fitted time span of each log (s): the coast the fit found.
    initial_speeds : list of float
        Fitted ``v0`` (m/s) or ``Omega0`` (rad/s) of each log.
    inertia : float
        The mass (kg) or inertia (kg m^2) the fit assumed.
    noise_model : dict
        ``method`` (``"ar"`` or ``"white"``), ``ar`` (the fitted AR
        coefficients, lag 1 first), ``effective_dof`` (of the t quantile) and
        ``white_std`` (what the white-noise covariance would have said).
    per_log : list of dict
        With two logs or more: each log fitted alone (``value``, ``std``,
        ``interval``); empty for one log.
    repeat_mean, repeat_std : float
        Mean and standard deviation (ddof 1) of the per-log values: the
        repeat-to-repeat spread (the paper's error bars); NaN for one log.
    heterogeneity_p : float
        Cochran's Q test that the per-log values differ only by their own
        standard errors; small: the repeats differ more than the within-log
        intervals explain (quote the spread). NaN for one log.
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
    noise_model: dict = dataclasses.field(default_factory=dict)
    per_log: list = dataclasses.field(default_factory=list)
    repeat_mean: float = math.nan
    repeat_std: float = math.nan
    heterogeneity_p: float = math.nan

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


NOISE_MODELS = ("ar", "white")
_MAX_AR_ORDER = 5
_MIN_WINDOW = 20  # samples of coast at least
_SPEED_SMOOTH_S = 0.25  # s, moving-average window of the speed that checks the coast's decay
_RISE_SMOOTH_S = 0.5  # s, ... and of the speed whose rise (by a quarter of the peak) ends the coast


def classify_motion(log: MocapLog, lattice: Lattice) -> str:
    """``"surge"`` when the raft moved more than it turned (yaw times the radius of gyration), else ``"yaw"``."""
    d = math.hypot(log.x[-1] - log.x[0], log.y[-1] - log.y[0])
    r = math.sqrt(lattice.inertia / lattice.mass)
    return "surge" if d >= abs(log.yaw[-1] - log.yaw[0]) * r else "yaw"


def _smooth_rate(t, s, width_s=_SMOOTH_S):
    v = np.gradient(s, t)
    dt = float(np.median(np.diff(t)))
    w = max(1, int(round(width_s / dt)))
    if w > 1 and v.size > w:
        v = np.convolve(v, np.ones(w) / w, mode="same")
        h = w // 2  # the ends average fewer samples: use the nearest full average
        v[:h] = v[h]
        v[v.size - (w - 1 - h):] = v[v.size - (w - 1 - h) - 1]
    return v


def _coordinate(log: MocapLog, motion: str) -> np.ndarray:
    if motion == "yaw":
        return log.yaw - log.yaw[0]
    th = math.atan2(float(np.mean(np.sin(log.yaw))), float(np.mean(np.cos(log.yaw))))
    e = np.array([-math.sin(th), math.cos(th)])  # the raft's surge axis (+y of S) in the world
    return (log.x - log.x[0]) * e[0] + (log.y - log.y[0]) * e[1]


def _units(motion):
    return ("m/s", "m") if motion == "surge" else ("rad/s", "rad")


def _window(log, s, start_s, end_s, motion="surge", min_decay=0.2):
    """The coast: from the end of the push (the largest speed) while the speed decays; refuses a log without one.

    Returns ``(i0, i1)``.  The default window starts at the largest speed of
    the log (a 0.1 s average of the differentiated track) and ends at the end
    of the log, or earlier where the speed rises again (a second push, a
    wall: a rise of a quarter of the peak speed above the lowest speed since
    the push, on a 0.5 s average).  Refused, with what was found: a largest speed at the end of the
    log (it ends during the push), fewer than 20 samples of coast, a speed
    that has not fallen by ``min_decay`` of its peak by the window's end.
    """
    t = log.t
    src = log.source or "log"
    vu, _ = _units(motion)
    n = t.size
    moved = float(np.max(np.abs(s - s[0])))
    if not moved > (1e-4 if motion == "surge" else 1e-3):
        raise DataError(f"{src}: the raft {'moved' if motion == 'surge' else 'turned'} at most {moved:.3g} "
                        f"{_units(motion)[1]} in the whole log; no impulse to fit")
    v = vs = _smooth_rate(t, s, _SPEED_SMOOTH_S)
    dt = float(np.median(np.diff(t)))
    if start_s is None:
        # the average peaks within half its window of the end of the push (noise moves it): start a window later
        i_peak = int(np.argmax(np.abs(vs)))
        i0 = min(i_peak + int(math.ceil(_SPEED_SMOOTH_S / dt)), n - 1)
    else:
        i0 = int(np.searchsorted(t, start_s))
        if i0 >= n:
            raise DataError(f"{src}: --start-s {show_value(start_s)} s is after the log's end at "
                            f"{show_value(float(t[-1]))} s")
    i1 = n if end_s is None else int(np.searchsorted(t, end_s, side="right"))
    sign = 1.0 if v[min(i0, n - 1)] >= 0 else -1.0
    peak = abs(float(vs[min(i0, n - 1)]))
    if start_s is None:
        peak = abs(float(vs[i_peak]))
    if start_s is None and end_s is None:
        if n - 1 - i_peak > int(math.ceil(_SPEED_SMOOTH_S / dt)) and i0 >= n - _MIN_WINDOW:
            raise DataError(
                f"{src}: the coast is too short: the speed peaks at t = {t[i_peak]:.3f} s ({peak:.3g} {vu}) and "
                f"the log ends {t[-1] - t[i_peak]:.3f} s later, at {t[-1]:.3f} s; the fit needs at least "
                f"{_MIN_WINDOW} samples of coast from {_SPEED_SMOOTH_S:g} s after the peak")
        if i0 >= n - _MIN_WINDOW:
            raise DataError(
                f"{src}: no coast: the speed is largest at t = {t[i_peak]:.3f} s ({peak:.3g} {vu}), "
                f"{n - 1 - i_peak} samples before the log ends at {t[-1]:.3f} s; the log ends during the push "
                f"(an impulse test holds rest, the push, then at least {_MIN_WINDOW} samples of coast)")
        # the coast ends where the speed rises again well above its lowest value since the push
        j0 = min(i0 + int(math.ceil(0.5 * _RISE_SMOOTH_S / dt)), n - 1)  # the long average clear of the push
        vh = sign * _smooth_rate(t, s, _RISE_SMOOTH_S)[j0:]
        rise = vh - np.minimum.accumulate(vh)
        tol = max(0.25 * peak, 1e-12)
        again = np.nonzero(rise > tol)[0]
        if again.size:  # the centred average rose: the new push began up to half its window earlier
            i1 = max(i0 + 1, j0 + int(again[0]) - int(math.ceil(0.5 * _RISE_SMOOTH_S / dt)))
    if i1 - i0 < _MIN_WINDOW:
        lo, hi = t[min(i0, n - 1)], t[max(min(i1, n) - 1, 0)]
        raise DataError(f"{src}: the coast [{lo:.3f}, {hi:.3f}] s holds {max(i1 - i0, 0)} samples; at least "
                        f"{_MIN_WINDOW} are needed")
    if not (start_s is not None and end_s is not None):
        tail = sign * vs[max(i0, i1 - max(3, (i1 - i0) // 10)):i1]
        end_speed = float(np.mean(tail))
        if not (peak > 0 and end_speed <= (1.0 - min_decay) * peak):
            raise DataError(
                f"{src}: no coast: the speed does not decay after its peak ({peak:.3g} {vu} at t = {t[i0]:.3f} s; "
                f"{end_speed:.3g} {vu} at the window's end t = {t[i1 - 1]:.3f} s, needs a fall of "
                f"{100 * min_decay:.0f} %): the log holds no coast, or one too short to show the drag")
    return i0, i1


def _ar_coefficients(series, max_order=_MAX_AR_ORDER):
    """AR(p) coefficients of the residuals (pooled over logs, least squares), p by BIC in 0..max_order."""
    best = (math.inf, np.zeros(0))
    best_n = [0]
    for p in range(0, max_order + 1):
        rows, ys = [], []
        for r in series:
            if r.size <= p + 2:
                continue
            ys.append(r[p:])
            rows.append(np.column_stack([r[p - k: r.size - k] for k in range(1, p + 1)]) if p else
                        np.zeros((r.size - p, 0)))
        if not ys:
            break
        y = np.concatenate(ys)
        x = np.concatenate(rows)
        phi = np.linalg.lstsq(x, y, rcond=None)[0] if p else np.zeros(0)
        e = y - x @ phi
        s2 = float(e @ e) / y.size
        if not s2 > 0:
            return phi
        bic = y.size * math.log(s2) + p * math.log(y.size)
        if bic < best[0]:
            best = (bic, phi)
            best_n[0] = y.size
    phi = best[1]
    if phi.size == 1 and best_n[0]:
        # Kendall's first-order bias of the least-squares lag-one coefficient, -(1 + 3 rho) / n: near 1 a small
        # underestimate of rho is a large underestimate of the long-run variance, 1 / (1 - rho)^2
        phi = phi + (1.0 + 3.0 * phi) / best_n[0]
    # keep the filter stationary (all roots outside the unit circle): shrink towards white if it is not
    for _ in range(50):
        if phi.size == 0 or np.all(np.abs(np.roots(np.r_[1.0, -phi])) < 0.999):
            break
        phi = 0.9 * phi
    return phi


def _whiten(r, phi):
    p = phi.size
    if p == 0:
        return r
    out = r[p:].copy()
    for k in range(1, p + 1):
        out -= phi[k - 1] * r[p - k: r.size - k]
    return out


def _fit_logs(taus, ys, mass, guesses, confidence, noise, labels, vu):
    """The least-squares fit of one shared C and a (s0, v0) per log; returns a dict, or raises DataError."""
    from scipy import optimize, stats

    n_logs = len(taus)
    c0 = float(np.median([gs[2] for gs in guesses]))
    x0 = np.array([math.log(c0)] + [v for gs in guesses for v in (gs[0], math.log(gs[1]))])
    sizes = [t.size for t in taus]

    def curves(p):
        with np.errstate(all="ignore"):
            c = np.exp(np.clip(p[0], -700.0, 700.0))
            out = []
            for j in range(n_logs):
                v0 = np.exp(np.clip(p[2 + 2 * j], -700.0, 700.0))
                out.append(p[1 + 2 * j] + (mass / c) * np.log1p(c * v0 * taus[j] / mass))
        return out

    def raw(p):
        r = [cj - y for cj, y in zip(curves(p), ys)]
        return [np.where(np.isfinite(x), x, 1e6) for x in r]

    def solve(phi, start):
        def fun(p):
            return np.concatenate([_whiten(r, phi) for r in raw(p)])
        try:
            with np.errstate(all="ignore"):
                return optimize.least_squares(fun, start, method="lm", x_scale="jac")
        except (ValueError, FloatingPointError, OverflowError, np.linalg.LinAlgError) as exc:
            raise DataError(f"the drag fit failed: {exc}") from None

    phi = np.zeros(0)
    sol = solve(phi, x0)
    white_std = math.nan  # what the white-noise covariance of the first (unweighted) fit says, for comparison
    if sol.success and np.all(np.isfinite(sol.jac)) and sol.fun.size > sol.x.size:
        jw = sol.jac.T @ sol.jac
        if np.linalg.matrix_rank(jw) == sol.x.size:
            v = float(sol.fun @ sol.fun) / (sol.fun.size - sol.x.size) * float(np.linalg.inv(jw)[0, 0])
            white_std = math.exp(sol.x[0]) * math.sqrt(max(v, 0.0))
    if noise == "ar":
        for _ in range(3):  # Cochrane-Orcutt: the noise model from the residuals, then the curve under it
            new = _ar_coefficients(raw(sol.x))
            sol = solve(new, sol.x)
            if new.size == phi.size and np.allclose(new, phi, atol=1e-3):
                phi = new
                break
            phi = new
    if not sol.success or not np.all(np.isfinite(sol.x)) or not np.all(np.isfinite(sol.fun)):
        raise DataError(f"the drag fit did not converge ({sol.message}); no estimate")
    n = sum(sizes)
    k = sol.x.size
    m = sol.fun.size  # whitened residuals: p fewer per log
    dof = m - k
    if dof < 1:
        raise DataError(f"{n} samples for {k} unknowns: nothing left to estimate the noise")
    r_raw = np.concatenate(raw(sol.x))
    jac = sol.jac
    if not np.all(np.isfinite(jac)):
        raise DataError("the drag fit's Jacobian is not finite; no estimate")
    jtj = jac.T @ jac
    if np.linalg.matrix_rank(jtj) < k:
        raise DataError("the drag fit is degenerate (the data do not determine C and the initial speeds); "
                        "no estimate")
    u = sol.fun
    s2 = float(u @ u) / dof
    # GLS: with the AR(p) model fitted with the curve the whitened residuals are white, so the covariance is
    # s^2 (J~^T J~)^-1 of the whitened problem.  (A Newey-West covariance of the whitened scores was tried
    # and dropped: the fitted scores sum to zero, and with the curve's smooth Jacobian that biases it low by
    # about its bandwidth over the sample count, while its noise gives the t statistic heavy tails.)
    cov = s2 * np.linalg.inv(jtj)
    c = math.exp(sol.x[0])
    var = float(cov[0, 0])
    std = c * math.sqrt(var) if var > 0 else 0.0
    # Student's t at the effective degrees of freedom of the variance estimate: with AR noise the long-run
    # variance scales as 1 / (1 - r)^2, r the AR model's total lag coefficient, and r is estimated with a
    # variance of about (1 - r^2) / n, so var(ln std) ~ (1 + r) / ((1 - r) n) = 1 / (2 nu)
    r_sum = min(max(float(np.sum(phi)), 0.0), 0.99)
    dof_eff = dof if phi.size == 0 else max(1, min(dof, int(m * (1.0 - r_sum) / (2.0 * (1.0 + r_sum)))))
    q = float(stats.t.ppf(0.5 + confidence / 2.0, dof_eff))
    interval = (c - q * std, c + q * std)
    if not (math.isfinite(std) and std > 0 and all(math.isfinite(v) for v in interval)):
        raise DataError(f"the drag fit's interval is degenerate (standard error {std:.3g}); no estimate")
    if not interval[0] > 0:
        raise DataError(f"the drag fit does not determine the coefficient: {c:.4g} with interval "
                        f"[{interval[0]:.4g}, {interval[1]:.4g}] reaches 0 (a coast too short or too noisy)")
    v0s = [math.exp(sol.x[2 + 2 * j]) for j in range(n_logs)]
    for j, (g, v0) in enumerate(zip(guesses, v0s)):
        if not 0.5 * g[3] <= v0 <= 2.0 * g[3]:
            raise DataError(f"{labels[j]}: the fit's initial speed {v0:.4g} {vu} disagrees with the tracked "
                            f"{g[3]:.4g} {vu} at the start of the coast; the log does not follow a drag coast")
    return {"value": c, "std": std, "interval": interval, "dof": dof, "samples": n, "x": sol.x,
            "residual_rms": math.sqrt(float(r_raw @ r_raw) / n), "initial_speeds": v0s,
            "noise_model": {"method": noise, "ar": [float(v) for v in phi], "effective_dof": dof_eff,
                            "white_std": white_std}}


def fit_drag(logs: MocapLog | Iterable[MocapLog], lattice: Lattice, *, motion: str = "auto",
             start_s: float | None = None, end_s: float | None = None, confidence: float = 0.95,
             added_inertia: float = 0.0, noise: str = "ar", min_decay: float = 0.2) -> DragFit:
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
        Fit window (default: the coast, found in each log: from the largest
        speed while the speed decays).
    confidence : float in (0, 1)
    added_inertia : float
        Fraction of ``m`` (or ``I``) to add as entrained water; 0 as in the
        paper (the fit then returns the drag the controller's model needs).
    noise : {"ar", "white"}
        ``ar`` (default): the tracker noise is serially correlated; an AR(p)
        model (p <= 5 by BIC) is fitted with the curve (iterated generalised
        least squares), the covariance is that of the whitened problem and
        the quantile Student's t at the effective degrees of freedom
        ``n (1 - r) / (2 (1 + r))``, ``r`` the sum of the AR coefficients.  ``white``: independent noise (the Jacobian covariance
        ``s^2 (J^T J)^-1``); its intervals are too narrow when the noise is
        correlated.
    min_decay : float in (0, 1)
        The speed must fall by this fraction of its peak within the coast
        (default 0.2), or the log is refused.

    Returns
    -------
    DragFit

    Raises
    ------
    DataError
        No coast (a log that ends during the push, a coast too short or
        without decay), no motion, a fit that does not converge or whose
        interval is degenerate; the message says what was found.
    ValueError
        Bad arguments.

    Examples
    --------
    >>> lat = Lattice.from_file("parallel-2")
    >>> fit = fit_drag(simulate_impulse(lat, seconds=6.0, seed=1), lat)
    >>> fit.interval[0] < 4.67 < fit.interval[1]  # the simulator's C_L of two boats abreast, kg/m
    True
    """
    from scipy import stats

    if isinstance(logs, MocapLog):
        logs = [logs]
    logs = list(logs)
    if not logs or not all(isinstance(g, MocapLog) for g in logs):
        raise ValueError(f"logs={show_value(logs)} must be MocapLog objects (read_mocap_csv)")
    if not isinstance(lattice, Lattice):
        raise ValueError(f"lattice={show_value(lattice)} must be a Lattice")
    confidence = _num("confidence", confidence, lo=0.0, lo_open=True)
    if confidence >= 1.0:
        raise ValueError(f"confidence={show_value(confidence)} must be in (0, 1)")
    added_inertia = _num("added_inertia", added_inertia, lo=0.0, hi=10.0)
    min_decay = _num("min_decay", min_decay, lo=0.0, lo_open=True)
    if min_decay >= 1.0:
        raise ValueError(f"min_decay={show_value(min_decay)} must be in (0, 1)")
    if noise not in NOISE_MODELS:
        raise ValueError(f"noise={show_value(noise)} is unknown; choose ar or white")
    for name, v in (("start_s", start_s), ("end_s", end_s)):
        if v is not None:
            _num(name, v)
    if start_s is not None and end_s is not None and not end_s > start_s:
        raise ValueError(f"end_s={show_value(end_s)} must be after start_s={show_value(start_s)} (s)")
    if motion == "auto":
        kinds = {classify_motion(g, lattice) for g in logs}
        if len(kinds) > 1:
            raise DataError("the logs mix pushes and twists; fit them separately (motion='surge' or 'yaw')")
        motion = kinds.pop()
    if motion not in MOTIONS:
        raise ValueError(f"motion={show_value(motion)} is unknown; choose auto, surge or yaw")
    mass = (lattice.mass if motion == "surge" else lattice.inertia) * (1.0 + added_inertia)
    vu, du = _units(motion)

    taus, ys, windows, guesses, labels = [], [], [], [], []
    for g in logs:
        src = g.source or "log"
        s = _coordinate(g, motion)
        with np.errstate(all="ignore"):
            i0, i1 = _window(g, s, start_s, end_s, motion, min_decay)
        tau = g.t[i0:i1] - g.t[i0]
        y = s[i0:i1]
        if y[-1] < y[0]:
            y = -y
        travel = float(y[-1] - y[0])
        scale = 1e-4 if motion == "surge" else 1e-3
        if not travel > scale:
            raise DataError(f"{src}: the raft {'moved' if motion == 'surge' else 'turned'} only "
                            f"{travel:.3g} {du} in the fit window; no impulse to fit")
        n_head = max(3, int(0.1 * tau.size))
        v_track = float(np.polyfit(tau[:n_head], y[:n_head], 1)[0])
        v0 = max(v_track, travel / tau[-1])
        # travel = (m/C) ln(1 + C v0 T / m): a few fixed-point steps for the first guess of C
        c = mass / (v0 * tau[-1])
        for _ in range(50):
            c = max(mass * math.log1p(c * v0 * tau[-1] / mass) / travel, 1e-12)
        taus.append(tau)
        ys.append(y)
        windows.append((float(g.t[i0]), float(g.t[i1 - 1])))
        guesses.append((float(y[0]), v0, c, v0))
        labels.append(src)

    joint = _fit_logs(taus, ys, mass, guesses, confidence, noise, labels, vu)
    per_log, rep_mean, rep_std, het_p = [], math.nan, math.nan, math.nan
    if len(logs) >= 2:
        for j in range(len(logs)):
            one = _fit_logs([taus[j]], [ys[j]], mass, [guesses[j]], confidence, noise, [labels[j]], vu)
            per_log.append({"log": labels[j], "value": one["value"], "std": one["std"],
                            "interval": list(one["interval"])})
        vals = np.array([p["value"] for p in per_log])
        ses = np.array([p["std"] for p in per_log])
        rep_mean, rep_std = float(vals.mean()), float(vals.std(ddof=1))
        w = 1.0 / ses ** 2
        pooled = float((w * vals).sum() / w.sum())
        q_stat = float((w * (vals - pooled) ** 2).sum())
        het_p = float(stats.chi2.sf(q_stat, len(vals) - 1))
    return DragFit(motion=motion, value=joint["value"], std=joint["std"], interval=joint["interval"],
                   confidence=confidence, samples=joint["samples"], dof=joint["dof"],
                   residual_rms=joint["residual_rms"], windows=windows, initial_speeds=joint["initial_speeds"],
                   inertia=mass, noise_model=joint["noise_model"], per_log=per_log, repeat_mean=rep_mean,
                   repeat_std=rep_std, heterogeneity_p=het_p)


def ar1_noise(rng: np.random.Generator, n: int, rho: float) -> np.ndarray:
    """``n`` samples of stationary AR(1) noise with unit standard deviation and lag-one correlation ``rho``.

    ``e_0 ~ N(0, 1)``, ``e_i = rho e_(i-1) + sqrt(1 - rho^2) w_i`` (``rho = 0``: white).

    Examples
    --------
    >>> e = ar1_noise(np.random.default_rng(0), 100000, 0.9)
    >>> round(float(np.std(e)), 1), round(float(np.corrcoef(e[1:], e[:-1])[0, 1]), 2)
    (1.0, 0.9)
    """
    from scipy import signal

    w = rng.standard_normal(n)
    if rho == 0.0 or n == 0:
        return w
    e0 = w[0]
    w = w * math.sqrt(1.0 - rho * rho)
    w[0] = e0
    return signal.lfilter([1.0], [1.0, -rho], w)


def simulate_impulse(lattice: Lattice, *, design: TailDesign | None = None, plant: Plant | None = None,
                     mocap: MotionCapture | None = None, motion: str = "surge", speed: float | None = None,
                     pulse_s: float = 0.3, seconds: float = 20.0, rest_s: float = 1.0, seed: int = 0,
                     dt: float = 1.0 / 120.0, noise_rho: float = 0.0) -> MocapLog:
    """A simulated impulse test: the raft at rest, a short push (or twist), then the tracked coast.

    The push is a constant force along the raft's surge axis (or a torque)
    lasting ``pulse_s``, sized so that without drag it would reach ``speed``
    (m/s, default 0.1; rad/s for yaw, default 0.6).  The plant's true drag
    (:meth:`Plant.drag`), added mass and inertia act; no motor moves.  The
    tracker (``mocap``) adds its position and yaw noise at its rate; with
    ``noise_rho`` in [0, 1) that noise is AR(1) from frame to frame (lag-one
    correlation ``noise_rho``, the same standard deviation), as a real
    tracker's filtered poses are.

    Returns
    -------
    MocapLog
        World-frame samples ``t, x, y, yaw`` at the tracker's rate.

    Examples
    --------
    >>> log = simulate_impulse(Lattice.from_file("parallel-2"), seconds=5.0)
    >>> round(float(log.t[-1]), 3)  # 1 s at rest, a 0.3 s push, 5 s of coast
    6.3
    """
    from ..sim.plant import _rk4_segment

    d = design if design is not None else TailDesign.modboat()
    pl = plant if plant is not None else Plant.ideal()
    mc = mocap if mocap is not None else MotionCapture.optitrack()
    if motion not in MOTIONS:
        raise ValueError(f"motion={show_value(motion)} is unknown; choose surge or yaw")
    speed = (0.1 if motion == "surge" else 0.6) if speed is None else _num("speed", speed, lo=0.0, lo_open=True)
    pulse_s = _num("pulse_s", pulse_s, lo=0.0, lo_open=True, hi=10.0)
    seconds = _num("seconds", seconds, lo=0.0, lo_open=True, hi=3600.0)
    rest_s = _num("rest_s", rest_s, lo=0.0, hi=60.0)
    dt = _num("dt", dt, lo=0.0, lo_open=True, hi=0.1)
    noise_rho = _num("noise_rho", noise_rho, lo=0.0)
    if noise_rho >= 1.0:
        raise ValueError(f"noise_rho={show_value(noise_rho)} must be in [0, 1)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={show_value(seed)} must be a non-negative integer")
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
    x = st[:, 0] + mc.position_noise_m * ar1_noise(rng, sel.size, noise_rho)
    y = st[:, 1] + mc.position_noise_m * ar1_noise(rng, sel.size, noise_rho)
    yaw = st[:, 2] + mc.yaw_noise_rad * ar1_noise(rng, sel.size, noise_rho)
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
        raise ValueError(f"alphas={show_value(alphas)} must be positive and finite")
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
        raise ValueError(f"table={show_value(table)} must be a ThrustTable (read_thrust_csv)")
    confidence = _num("confidence", confidence, lo=0.0, lo_open=True)
    if confidence >= 1.0:
        raise ValueError(f"confidence={show_value(confidence)} must be in (0, 1)")
    if isinstance(resamples, bool) or not isinstance(resamples, (int, np.integer)) or not 100 <= resamples <= 100000:
        raise ValueError(f"resamples={show_value(resamples)} must be an integer in [100, 100000]")
    case, amp, thr = table.case, table.amplitude, table.thrust
    if amplitude_range is not None:
        try:
            lo, hi = (float(v) for v in amplitude_range)
        except (TypeError, ValueError):
            raise ValueError(f"amplitude_range={show_value(amplitude_range)} must be (low, high) in rad") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"amplitude_range={show_value(amplitude_range)} must be finite with low < high (rad)")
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
        raise ValueError(f"alpha={show_value(alpha)} must be positive and finite")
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


# ---------------------------------------------------------------------- thrust map
@dataclasses.dataclass(frozen=True)
class ThrustFit:
    """The thrust map ``f0(A) = k (A - A_dz)`` fitted to steady-state swimming logs.

    Attributes
    ----------
    slope : float, N/rad
        ``k``, the thrust of one boat alone per radian of amplitude above the dead zone.
    deadzone : float, rad
        ``A_dz``, the amplitude below which a boat gives no thrust.
    slope_std, deadzone_std : float
        Standard errors (N/rad, rad); the slope's includes the given
        uncertainty of ``C_L`` (``k`` is proportional to it).
    slope_interval, deadzone_interval : (float, float)
        At ``confidence`` (Student's t, ``dof`` degrees of freedom).
    confidence : float
    dof : int
        Logs minus 2.
    c_l, c_l_std : float, kg/m
        The drag coefficient the fit assumed, and its standard error.
    wake_sum : float
        ``sum_i alpha(k_i)``: the raft's thrust in units of one boat alone
        (the number of boats for a parallel raft).
    amplitudes, speeds, thrusts : list of float
        Per log: the amplitude (rad), the steady surge speed (m/s) and the
        thrust of one boat alone it implies, ``C_L v |v| / wake_sum`` (N).
    windows : list of (float, float)
        The steady part of each log (s).
    residual_rms : float, N
    config : str
    """

    slope: float
    deadzone: float
    slope_std: float
    deadzone_std: float
    slope_interval: tuple
    deadzone_interval: tuple
    confidence: float
    dof: int
    c_l: float
    c_l_std: float
    wake_sum: float
    amplitudes: list
    speeds: list
    thrusts: list
    windows: list
    residual_rms: float
    config: str = ""
    logs: list = dataclasses.field(default_factory=list)

    def design(self, base: TailDesign | None = None) -> TailDesign:
        """``base`` (default the paper's design) with this thrust map: slope ``k``, dead zone ``A_dz``, not an estimate.

        Raises
        ------
        DataError
            A dead zone at or above the design's largest amplitude.
        """
        d = base if base is not None else TailDesign.modboat()
        if not self.deadzone < d.amplitude_max:
            raise DataError(f"the fitted dead zone {self.deadzone:.4g} rad is not below the design's largest "
                            f"amplitude {d.amplitude_max:.4g} rad")
        return d.replace(thrust={"slope_n_per_rad": float(self.slope), "slope_is_estimate": False},
                         waveform={"amplitude_deadzone_rad": float(max(self.deadzone, 0.0))})

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        for k in ("slope_interval", "deadzone_interval"):
            d[k] = list(d[k])
        d["windows"] = [list(w) for w in self.windows]
        d["kind"] = "thrust-fit"
        return d

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "thrust fit") -> "ThrustFit":
        """A fit read back from :meth:`to_dict` (JSON), checked: positive slope, finite non-degenerate intervals."""
        if not isinstance(data, dict) or data.get("kind") != "thrust-fit":
            raise DataError(f"{source}: not a thrust fit (written by 'identify thrust --out'); its 'kind' is "
                            f"{show_value(data.get('kind') if isinstance(data, dict) else type(data).__name__)}")
        fields = {f.name for f in dataclasses.fields(cls)}
        missing = sorted(fields - set(data) - {"config", "logs"})
        if missing:
            raise DataError(f"{source}: lacks {', '.join(missing)}")
        kw = {k: data[k] for k in fields if k in data}
        try:
            for k in ("slope", "deadzone", "slope_std", "deadzone_std", "confidence", "c_l", "c_l_std", "wake_sum",
                      "residual_rms"):
                v = kw[k]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise DataError(f"{source}: {k}={show_value(v)} must be a finite number")
                kw[k] = float(v)
            for k in ("slope_interval", "deadzone_interval"):
                lo, hi = (float(v) for v in kw[k])
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise DataError(f"{source}: {k}={show_value(kw[k])} must be finite with low < high")
                kw[k] = (lo, hi)
            kw["windows"] = [tuple(float(v) for v in w) for w in kw["windows"]]
        except (TypeError, ValueError) as exc:
            if isinstance(exc, DataError):
                raise
            raise DataError(f"{source}: malformed thrust fit ({exc})") from None
        if not kw["slope"] > 0 or not kw["slope_std"] > 0 or not kw["deadzone"] >= 0:
            raise DataError(f"{source}: slope={show_value(kw['slope'])} N/rad (std {show_value(kw['slope_std'])}) "
                            f"and deadzone={show_value(kw['deadzone'])} rad must be positive, and the dead zone >= 0")
        return cls(**kw)


_STILL_M_S = 0.002  # m/s: below this a raft in the dead zone is at rest (tracker drift), not swimming backwards


def _surge_track(log: MocapLog) -> np.ndarray:
    """Distance swum along the raft's own heading (m): position increments projected on the heading, summed."""
    dx, dy = np.diff(log.x), np.diff(log.y)
    mid = 0.5 * (log.yaw[1:] + log.yaw[:-1])
    ds = -np.sin(mid) * dx + np.cos(mid) * dy
    return np.concatenate([[0.0], np.cumsum(ds)])


def _steady_speed(log: MocapLog, settle_s, steady_tol, max_turn):
    t = log.t
    src = log.source or "log"
    s = _surge_track(log)
    t_from = t[0] + 0.5 * (t[-1] - t[0]) if settle_s is None else t[0] + settle_s
    i0 = int(np.searchsorted(t, t_from))
    if t.size - i0 < 20:
        raise DataError(f"{src}: the steady part from t = {t_from:.3f} s holds {t.size - i0} samples; at least 20 "
                        f"are needed")
    tt, ss = t[i0:], s[i0:]
    turned = float(np.ptp(log.yaw[i0:]))
    if turned > max_turn:
        raise DataError(f"{src}: not straight: the heading spans {turned:.3g} rad in the steady part "
                        f"[{tt[0]:.2f}, {tt[-1]:.2f}] s (at most {max_turn:.3g} rad); a turning raft's thrust also "
                        f"works against sway and yaw")
    v = float(np.polyfit(tt, ss, 1)[0])
    h = tt.size // 2
    v1, v2 = float(np.polyfit(tt[:h], ss[:h], 1)[0]), float(np.polyfit(tt[h:], ss[h:], 1)[0])
    if v < -_STILL_M_S:
        raise DataError(f"{src}: the raft swims at {v:.3g} m/s along its heading in [{tt[0]:.2f}, {tt[-1]:.2f}] s; "
                        f"a thrust test swims forward")
    if abs(v2 - v1) > steady_tol * max(v, _STILL_M_S):
        raise DataError(f"{src}: not steady: the surge speed is {v1:.4g} m/s in [{tt[0]:.2f}, {tt[h - 1]:.2f}] s "
                        f"and {v2:.4g} m/s in [{tt[h]:.2f}, {tt[-1]:.2f}] s (more than {100 * steady_tol:.0f} % "
                        f"apart); log longer or give a later --settle-s")
    return max(v, 0.0), (float(tt[0]), float(tt[-1]))


def fit_thrust(logs: Iterable[MocapLog], lattice: Lattice, *, c_l: float | None = None, c_l_std: float = 0.0,
               amplitudes: Iterable[float] | None = None, design: TailDesign | None = None,
               settle_s: float | None = None, confidence: float = 0.95, steady_tol: float = 0.1,
               max_turn: float = 0.5) -> ThrustFit:
    """Fit the thrust map ``f0(A) = k (A - A_dz)`` on ``[A_dz, A_max]`` to steady-state swimming logs.

    Each log is the raft swimming straight with every boat at one amplitude
    on ``phi0 = 0`` (no controller), long enough to reach its steady speed
    ``v``.  There thrust balances drag, ``C_L v |v| = wake_sum f0(A)``, with
    ``wake_sum = sum_i alpha(k_i)`` from the design's wake table (the number
    of boats for a parallel raft, which has no wake).  The points
    ``(A, C_L v |v| / wake_sum)`` are fitted with the hinge
    ``k max(A - A_dz, 0)`` by nonlinear least squares
    (``scipy.optimize.least_squares``); the covariance is
    ``s^2 (J^T J)^-1`` from the scatter of the logs about the line (so it
    holds the run-to-run variation, not only the tracker's noise), Student's
    t with ``logs - 2`` degrees of freedom.

    Parameters
    ----------
    logs : sequence of MocapLog
        At least 3 logs at distinct amplitudes above the dead zone.
    lattice : Lattice
        The raft.
    c_l : float, kg/m, optional
        Its known surge drag (an impulse fit, ``identify drag``); default
        the design's projection rule.
    c_l_std : float, kg/m
        Standard error of ``c_l``, added to the slope's (default 0).
    amplitudes : sequence of float, rad, optional
        One per log; default each log's ``amplitude_rad`` column.
    design : TailDesign, optional
        For the wake table and the projection rule.
    settle_s : float, s, optional
        The steady part starts this long after each log's start (default:
        its second half).
    confidence : float in (0, 1)
    steady_tol : float
        The speeds of the two halves of the steady part may differ by this
        fraction (default 0.1: a raft still speeding up differs by more, the
        tank's cycle-to-cycle thrust noise by less), or the log is refused.
    max_turn : float, rad
        The heading may span this much in the steady part (default 0.5), or
        the log is refused as not straight.

    Returns
    -------
    ThrustFit

    Raises
    ------
    DataError
        A log without its amplitude, not steady, swimming backwards; too few
        logs above the dead zone; a fit that does not converge or whose
        interval is degenerate.
    """
    from scipy import optimize, stats

    from ..model.allocation import drag_coefficients

    logs = list(logs)
    if not logs or not all(isinstance(g, MocapLog) for g in logs):
        raise ValueError(f"logs={show_value(logs)} must be MocapLog objects (read_mocap_csv)")
    if not isinstance(lattice, Lattice):
        raise ValueError(f"lattice={show_value(lattice)} must be a Lattice")
    d = design if design is not None else TailDesign.modboat()
    confidence = _num("confidence", confidence, lo=0.0, lo_open=True)
    if confidence >= 1.0:
        raise ValueError(f"confidence={show_value(confidence)} must be in (0, 1)")
    steady_tol = _num("steady_tol", steady_tol, lo=0.0, lo_open=True, hi=1.0)
    max_turn = _num("max_turn", max_turn, lo=0.0, lo_open=True)
    c_l_std = _num("c_l_std", c_l_std, lo=0.0)
    if settle_s is not None:
        settle_s = _num("settle_s", settle_s, lo=0.0)
    c_l = drag_coefficients(lattice, d).c_l if c_l is None else _num("c_l", c_l, lo=0.0, lo_open=True)
    if amplitudes is not None:
        amps = [_num(f"amplitudes[{i}]", a, lo=0.0) for i, a in enumerate(amplitudes)]
        if len(amps) != len(logs):
            raise ValueError(f"{len(amps)} amplitudes for {len(logs)} logs; give one per log")
    else:
        amps = []
        for g in logs:
            if g.amplitude is None:
                raise DataError(f"{g.source or 'log'}: no amplitude_rad column; give the amplitude of each log "
                                f"(--amplitudes)")
            amps.append(g.amplitude)
    for g, a in zip(logs, amps):
        if a > d.amplitude_max + 1e-12:
            raise DataError(f"{g.source or 'log'}: amplitude {a:.4g} rad is above the design's largest "
                            f"{d.amplitude_max:.4g} rad, outside the thrust map's range")
    wake_sum = float(sum(d.alpha_of(int(k)) for k in lattice.k))
    speeds, windows = [], []
    for g in logs:
        v, w = _steady_speed(g, settle_s, steady_tol, max_turn)
        speeds.append(v)
        windows.append(w)
    a = np.array(amps)
    f = c_l * np.array(speeds) ** 2 / wake_sum
    moving = f > 0.1 * f.max()
    if np.unique(a[moving]).size < 3:
        raise DataError(f"the logs hold {np.unique(a[moving]).size} distinct amplitude(s) with thrust "
                        f"({', '.join(f'{v:.3g}' for v in sorted(set(a.tolist())))} rad); the slope and the dead "
                        f"zone need at least 3 above the dead zone")
    k0, b0 = np.polyfit(a[moving], f[moving], 1)
    if not k0 > 0:
        raise DataError(f"the thrust does not grow with the amplitude (slope {k0:.3g} N/rad); no fit")
    x0 = np.array([k0, -b0 / k0])

    def resid(p):
        return p[0] * np.maximum(a - p[1], 0.0) - f

    def jac(p):
        on = a > p[1]
        return np.column_stack([np.where(on, a - p[1], 0.0), np.where(on, -p[0], 0.0)])

    try:
        sol = optimize.least_squares(resid, x0, jac=jac, method="lm")
    except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
        raise DataError(f"the thrust fit failed: {exc}") from None
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise DataError(f"the thrust fit did not converge ({sol.message}); no estimate")
    k, a_dz = (float(v) for v in sol.x)
    used = int(np.sum(a > a_dz))
    dof = a.size - 2
    if used < 3 or dof < 1:
        raise DataError(f"{used} log(s) above the fitted dead zone {a_dz:.3g} rad; at least 3 are needed")
    r = sol.fun
    s2 = float(r @ r) / dof
    jj = jac(sol.x)
    jtj = jj.T @ jj
    if np.linalg.matrix_rank(jtj) < 2 or not s2 > 0:
        raise DataError("the thrust fit is degenerate (the logs do not determine the slope and the dead zone)")
    cov = s2 * np.linalg.inv(jtj)
    k_std = math.sqrt(max(float(cov[0, 0]), 0.0) + (k * c_l_std / c_l) ** 2)
    dz_std = math.sqrt(max(float(cov[1, 1]), 0.0))
    if not (k > 0 and k_std > 0 and dz_std > 0 and math.isfinite(k_std) and math.isfinite(dz_std)):
        raise DataError(f"the thrust fit's interval is degenerate (slope {k:.3g} N/rad, std {k_std:.3g}); "
                        f"no estimate")
    q = float(stats.t.ppf(0.5 + confidence / 2.0, dof))
    return ThrustFit(slope=k, deadzone=a_dz, slope_std=k_std, deadzone_std=dz_std,
                     slope_interval=(k - q * k_std, k + q * k_std), deadzone_interval=(a_dz - q * dz_std,
                                                                                       a_dz + q * dz_std),
                     confidence=confidence, dof=dof, c_l=c_l, c_l_std=c_l_std, wake_sum=wake_sum,
                     amplitudes=[float(v) for v in a], speeds=speeds, thrusts=[float(v) for v in f],
                     windows=windows, residual_rms=math.sqrt(float(r @ r) / a.size), config=lattice.name or "",
                     logs=[g.source for g in logs])


def simulate_swim(lattice: Lattice, amplitude: float, *, design: TailDesign | None = None,
                  plant: Plant | None = None, mocap: MotionCapture | None = None, seconds: float = 60.0,
                  seed: int = 0) -> MocapLog:
    """A simulated steady-swimming test: every boat at ``amplitude`` on ``phi0 = 0``, from rest, tracked.

    The closed-loop simulator with its controller replaced by a fixed
    command (every cycle the same), through the runtime guard, in the
    plant's water (its thrust map: the design's slope times
    ``plant.thrust_scale``, the design's dead zone; thrust noise and stroke
    modulation as the plant says).  The log carries the amplitude.

    Examples
    --------
    >>> log = simulate_swim(Lattice.from_file("parallel-2"), 2.0, seconds=6.0)
    >>> log.amplitude, len(log) > 700
    (2.0, True)
    """
    from ..model.command import BoatCommand, CycleCommand
    from ..model.controller import CollectiveController, Setpoint
    from ..sim.simulator import Simulator

    d = design if design is not None else TailDesign.modboat()
    amplitude = _num("amplitude", amplitude, lo=0.0, hi=d.amplitude_max)
    command = CycleCommand(d.period_s, tuple(BoatCommand(b, 0.0, amplitude) for b in lattice.ids))

    class _Fixed(CollectiveController):
        def step(self, observation, setpoint):  # the same command every cycle: an open-loop thrust test
            return command

    sim = Simulator(lattice, d, controller=_Fixed(lattice, d), plant=plant if plant is not None else Plant.tank(),
                    mocap=mocap if mocap is not None else MotionCapture.optitrack(), seed=seed, monitor=False)
    res = sim.run(Setpoint(None, None), seconds)
    m = res.measured
    return MocapLog(res.t_measured, m[:, 0], m[:, 1], np.unwrap(m[:, 2]), amplitude=amplitude,
                    source=f"simulated swim at {amplitude:g} rad, {lattice.name or 'raft'}, seed {seed}")
