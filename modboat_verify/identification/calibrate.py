"""Calibration of the simulator's unknowns against the paper's tables, with held-out rows.

The simulated tank has four numbers the paper does not give: the true thrust
slope (the design's 0.02 N/rad is an estimate), the added mass and added
inertia of the water the raft drags along, and the yaw damping while turning
under power.  :func:`calibrate` fits them by least squares to a training
subset of the paper's table rows (default the four parallel configurations)
and then runs the held-out rows (default the five non-parallel ones) with the
calibrated and the uncalibrated plant, next to the paper.

Residuals: for every training row and every table column (v RMS velocity
only, v RMS velocity and yaw, yaw RMS yaw only, yaw RMS velocity and yaw,
yaw rise pi/2 and pi, velocity rise 4 and 6 cm/s) ``ln(sim / paper)``, with
``sim`` the median over the runs of the cell and ``paper`` the midpoint of its
IQR; a run that never reaches 0.9 of the step counts with the run's length
as its rise time.  Unknowns (bounded): ``ln thrust_scale`` in [ln 0.2, ln 2],
``added_mass`` and ``added_inertia`` in [0, 3], ``ln yaw_drag_scale`` in
[ln 0.5, ln 30].  ``scipy.optimize.least_squares`` (trust region, bounded)
with forward differences (steps 0.1 in ``ln thrust_scale``, 0.2 in the
others), on common random numbers (every evaluation
uses the same seeds and tank variation), so the objective is a fixed function
of the unknowns.  The held-out error is the RMS of the same log-ratios over
the held-out rows.

:data:`CALIBRATED` holds the result of ``modboat-verify identify calibrate``
(defaults, seed 0) and :func:`calibrated_plant` builds the plant from it;
:meth:`Plant.tank` stays the uncalibrated plant.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable

import numpy as np

from ..errors import show_value
from ..sim.plant import Plant

__all__ = ["CALIBRATED", "CALIBRATION_COLUMNS", "TRAIN", "HELD_OUT", "calibrated_plant", "calibrate", "check_split",
           "evaluate_rows", "format_calibration"]

TRAIN = ("parallel-2", "parallel-3", "parallel-4", "parallel-5")
HELD_OUT = ("square", "T", "P", "U", "L")
#: (label, table, column index, protocol, steps, metric)
CALIBRATION_COLUMNS = (
    ("v RMS vel only", "rms", 0, "velocity-step", None, "v_rms_cm_s"),
    ("v RMS vel & yaw", "rms", 1, "velocity-and-yaw", None, "v_rms_cm_s"),
    ("yaw RMS yaw only", "rms", 2, "yaw-step", None, "yaw_rms_rad"),
    ("yaw RMS vel & yaw", "rms", 3, "velocity-and-yaw", None, "yaw_rms_rad"),
    ("yaw rise pi/2", "yaw_rise", 0, "yaw-step", (math.pi / 2,), "rise_s"),
    ("yaw rise pi", "yaw_rise", 1, "yaw-step", (math.pi,), "rise_s"),
    ("vel rise 4 cm/s", "vel_rise", 0, "velocity-step", (0.04,), "rise_s"),
    ("vel rise 6 cm/s", "vel_rise", 1, "velocity-step", (0.06,), "rise_s"),
)
_NAMES = ("thrust_scale", "added_mass", "added_inertia", "yaw_drag_scale")
_LO = np.array([math.log(0.2), 0.0, 0.0, math.log(0.5)])
_HI = np.array([math.log(2.0), 3.0, 3.0, math.log(30.0)])
_STEPS = np.array([0.1, 0.2, 0.2, 0.2])  # difference steps in the fitted coordinates

#: ``identify calibrate`` with its defaults (seed 0); see docs/identify.md for the run that produced it.
CALIBRATED = {"thrust_scale": 0.5176, "added_mass": 0.4279, "added_inertia": 1.674, "yaw_drag_scale": 4.959}


def _plant_of(params: dict, base: Plant | None = None, name: str = "calibrated") -> Plant:
    f = (base if base is not None else Plant.tank()).to_dict()
    f.update({k: float(params[k]) for k in _NAMES})
    f["name"] = name
    return Plant(**f)


def calibrated_plant(params: dict | None = None) -> Plant:
    """The tank plant with the calibrated unknowns (default :data:`CALIBRATED`), named ``"calibrated"``."""
    p = dict(CALIBRATED if params is None else params)
    missing = [k for k in _NAMES if k not in p]
    if missing:
        raise ValueError(f"params={show_value(params)} lacks {', '.join(missing)}")
    return _plant_of(p)


def _x_to_params(x) -> dict:
    return {"thrust_scale": math.exp(x[0]), "added_mass": float(x[1]), "added_inertia": float(x[2]),
            "yaw_drag_scale": math.exp(x[3])}


def evaluate_rows(plant: Plant, configs, *, repeats: int = 1, seed: int = 0, design=None, vary: bool = True) -> dict:
    """Per configuration and column: the simulator's median, the paper's IQR midpoint and ``ln(sim / paper)``."""
    from ..sim.experiments import DEFAULT_SECONDS, DEFAULT_STEPS, PAPER_CONFIGS, PAPER_TABLES, PROTOCOLS, ROW_LABEL, \
        _seed, run_protocol
    from ..sim.variation import TankVariation

    variation = TankVariation() if vary else None
    rows = {}
    for cfg in configs:
        runs = []
        for pi_, proto in enumerate(PROTOCOLS):
            for si, step in enumerate(DEFAULT_STEPS[proto]):
                for rep in range(repeats):
                    s = _seed(seed, PAPER_CONFIGS.index(cfg), pi_, si, rep)
                    pl, off = variation.draw(plant, s) if variation is not None else (plant, None)
                    runs.append(run_protocol(cfg, proto, step, design=design, seed=s, plant=pl, repeat=rep,
                                             initial_offset=off))
        label = ROW_LABEL[cfg]
        cells = {}
        for name, table, col, proto, steps, key in CALIBRATION_COLUMNS:
            vals = []
            for r in runs:
                if r.protocol == proto and (steps is None or r.step in steps):
                    v = r.metrics[key]
                    if key == "rise_s" and not (v is not None and math.isfinite(v)):
                        v = DEFAULT_SECONDS[proto]
                    if v is not None and math.isfinite(v) and v > 0:
                        vals.append(v)
            lo, hi = PAPER_TABLES[table]["rows"][label][col]
            paper = 0.5 * (lo + hi)
            sim = float(np.median(vals)) if vals else math.nan
            cells[name] = {"sim": sim, "paper": paper, "paper_iqr": (lo, hi),
                           "log_ratio": math.log(sim / paper) if vals else math.log(10.0)}
        rows[cfg] = cells
    return rows


def _rms_log(rows) -> float:
    v = [c["log_ratio"] for cells in rows.values() for c in cells.values()]
    return float(np.sqrt(np.mean(np.square(v)))) if v else math.nan


def check_split(train: Iterable[str], held_out: Iterable[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``(train, held_out)`` as tuples, checked: each a non-empty subset of the paper's rows, without repeats,
    and no row in both (a held-out row that was also fitted would report a fit, not a prediction).

    Raises
    ------
    ValueError
        Names the rows at fault.

    Examples
    --------
    >>> check_split(["parallel-2"], ["L"])
    (('parallel-2',), ('L',))
    """
    from ..sim.experiments import PAPER_CONFIGS

    out = []
    for group, name in ((train, "train"), (held_out, "held_out")):
        if isinstance(group, str):
            raise ValueError(f"{name}={show_value(group)} must be a sequence of configuration names, not one string")
        group = tuple(group)
        bad = [c for c in group if c not in PAPER_CONFIGS]
        if bad or not group:
            raise ValueError(f"{name}={show_value(list(group))} must be a non-empty subset of {PAPER_CONFIGS}"
                             + (f"; unknown: {', '.join(map(show_value, bad))}" if bad else ""))
        twice = sorted({c for c in group if group.count(c) > 1})
        if twice:
            raise ValueError(f"{name} names {', '.join(twice)} more than once")
        out.append(group)
    both = [c for c in out[0] if c in out[1]]
    if both:
        raise ValueError(f"the training and held-out rows overlap ({', '.join(both)}): a held-out row must not be "
                         f"fitted")
    return out[0], out[1]


def calibrate(*, train=TRAIN, held_out=HELD_OUT, repeats: int = 1, held_out_repeats: int = 3, max_evals: int = 40,
              seed: int = 0, design=None, progress=None) -> dict:
    """Fit the four unknowns on ``train``; report ``held_out`` with the calibrated and uncalibrated plants.

    Returns
    -------
    dict
        ``params`` (fitted), ``start`` (the uncalibrated values), ``train``
        (rows and RMS log error before and after), ``held_out`` (rows of
        both plants and their RMS log errors ``calibrated_error``,
        ``uncalibrated_error``), ``evaluations``, ``elapsed_s``.
    """
    from scipy import optimize

    train, held_out = check_split(train, held_out)
    for v, name, lo, hi in ((repeats, "repeats", 1, 20), (held_out_repeats, "held_out_repeats", 1, 20),
                            (max_evals, "max_evals", 1, 1000)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"{name}={show_value(v)} must be an integer in [{lo}, {hi}]")
    t0 = time.perf_counter()
    base = Plant.tank()
    count = [0]

    def resid(x):
        count[0] += 1
        rows = evaluate_rows(_plant_of(_x_to_params(x), base), train, repeats=repeats, seed=seed, design=design)
        r = np.array([c["log_ratio"] for cells in rows.values() for c in cells.values()])
        if progress is not None:
            p = _x_to_params(x)
            progress(f"evaluation {count[0]}: RMS log error {float(np.sqrt(np.mean(r ** 2))):.3f} at "
                     + ", ".join(f"{k} {v:.3g}" for k, v in p.items()) + f" ({time.perf_counter() - t0:.0f} s)")
        return r

    memo = {}

    def fun(x):
        key = tuple(np.round(x, 12))
        if key not in memo:
            memo[key] = resid(x)
        return memo[key]

    def jac(x):
        # forward differences with fixed steps in the fitted coordinates (relative steps vanish at 0)
        f0 = fun(x)
        cols = []
        for i, h in enumerate(_STEPS):
            xi = np.array(x, dtype=float)
            step = h if xi[i] + h <= _HI[i] else -h
            xi[i] += step
            cols.append((fun(xi) - f0) / step)
        return np.column_stack(cols)

    x0 = np.array([0.0, 0.0, 0.0, 0.0])
    # The optimiser works on u = x - lower bound: its first trust radius is |u0|, which must not be ~0.
    sol = optimize.least_squares(lambda u: fun(u + _LO), x0 - _LO, jac=lambda u: jac(u + _LO),
                                 bounds=(np.zeros(4), _HI - _LO), max_nfev=max(1, max_evals // 5), method="trf")
    sol.x = sol.x + _LO
    params = _x_to_params(sol.x)
    cal = _plant_of(params, base)
    unc = base
    train_cal = evaluate_rows(cal, train, repeats=held_out_repeats, seed=seed + 1, design=design)
    train_unc = evaluate_rows(unc, train, repeats=held_out_repeats, seed=seed + 1, design=design)
    if progress is not None:
        progress(f"fit done ({count[0]} evaluations); running the held-out rows")
    ho_cal = evaluate_rows(cal, held_out, repeats=held_out_repeats, seed=seed + 1, design=design)
    ho_unc = evaluate_rows(unc, held_out, repeats=held_out_repeats, seed=seed + 1, design=design)
    return {
        "params": params,
        "start": _x_to_params(x0),
        "train_configs": list(train),
        "held_out_configs": list(held_out),
        "train": {"calibrated": train_cal, "uncalibrated": train_unc, "calibrated_error": _rms_log(train_cal),
                  "uncalibrated_error": _rms_log(train_unc)},
        "held_out": {"calibrated": ho_cal, "uncalibrated": ho_unc, "calibrated_error": _rms_log(ho_cal),
                     "uncalibrated_error": _rms_log(ho_unc)},
        "evaluations": count[0],
        "optimizer": {"status": int(sol.status), "message": str(sol.message), "cost": float(sol.cost)},
        "repeats": repeats,
        "held_out_repeats": held_out_repeats,
        "seed": seed,
        "elapsed_s": time.perf_counter() - t0,
    }


def format_calibration(out: dict) -> str:
    """The fitted unknowns, then the held-out rows: paper | calibrated | uncalibrated, cell by cell."""
    from ..sim.experiments import ROW_LABEL

    p = out["params"]
    lines = ["Calibrated unknowns (fit to the rows " + ", ".join(ROW_LABEL[c] for c in out["train_configs"]) + "):",
             "  " + ", ".join(f"{k} {v:.4g}" for k, v in p.items())
             + f"   ({out['evaluations']} evaluations, {out['optimizer']['message']})",
             f"  training RMS log error: calibrated {out['train']['calibrated_error']:.3f}, uncalibrated "
             f"{out['train']['uncalibrated_error']:.3f}", ""]
    ho = out["held_out"]
    lines.append("Held-out rows (medians; paper: IQR midpoint): paper | calibrated | uncalibrated")
    cols = [c[0] for c in CALIBRATION_COLUMNS]
    for cfg in out["held_out_configs"]:
        lines.append(f"  {ROW_LABEL[cfg]}")
        for name in cols:
            c, u = ho["calibrated"][cfg][name], ho["uncalibrated"][cfg][name]
            unit = "s" if "rise" in name else ("cm/s" if name.startswith("v ") else "rad")
            lines.append(f"    {name:18s} {c['paper']:7.3f} | {c['sim']:7.3f} | {u['sim']:7.3f} {unit}")
    lines.append(f"  held-out RMS log error (ln sim/paper): calibrated {ho['calibrated_error']:.3f}, uncalibrated "
                 f"{ho['uncalibrated_error']:.3f}")
    lines.append(f"({out['held_out_repeats']} runs per cell and step size for the reports, {out['repeats']} during "
                 f"the fit; seed {out['seed']}; {out['elapsed_s']:.0f} s)")
    return "\n".join(lines)
