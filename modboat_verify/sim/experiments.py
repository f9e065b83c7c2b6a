"""The paper's experiment protocol in the simulated tank, with its metrics and tables (paper Sec. V).

Protocols (paper Sec. V, list "To evaluate its performance")
-----------------------------------------------------------
``velocity-step``
    Velocity loop only (yaw loop off): ``v_d`` steps from rest to 4 or 6 cm/s.
``yaw-step``
    Yaw loop only (velocity loop off): ``theta_des`` steps from 0 to pi/2 or pi.
``velocity-and-yaw``
    Both loops: swim at 4 or 6 cm/s with ``theta_des = 0`` for 45 s, then a
    yaw step of pi with ``v_d`` held (the paper's 45-60 s, then the turn).

Metrics (as the paper's tables state them; where the paper is silent, our choice)
-------------------------------------------------------------------------------
- Rise time: from the first time the response reaches 0.3 of the step to the
  first time it reaches 0.9 (paper, table captions "rise time (0.3-0.9 of the
  step)"); crossings are interpolated linearly between tracker samples.
- RMS tracking error "after settling": the paper does not define settling; we
  take the response as settled from the first time it reaches 0.9 of the step
  (the end of the rise), and compute the RMS of the tracking error (velocity:
  ``v_d - v``, in cm/s; yaw: ``wrap(theta_des - theta)``, in rad) over the
  tracker samples from then to the end.  For ``velocity-and-yaw`` the
  velocity RMS runs from the velocity's settling to the end (the turn
  included, as in the paper's "Vel. & Yaw" column) and the yaw RMS over the
  samples before the step and after the turn's settling.
- Every metric is computed from the simulated motion-capture samples (what the
  paper's tracker would have seen), not from the true state.
- Tables give the inter-quartile range ``[q25, q75]`` (numpy's linear
  percentile) over all runs of a cell: repeats × step sizes.  ``Par.`` pools
  the parallel configurations, ``NP`` the non-parallel ones.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import show_value
from ..model.allocation import DragCoefficients, drag_coefficients
from ..model.controller import CollectiveController, Setpoint
from ..model.design import TailDesign, wrap_angle
from ..model.lattice import Lattice
from .metrics import iqr, rise_time, rms_after, settle_time
from .plant import MotionCapture, Plant
from .simulator import SimResult, Simulator, setpoint_schedule

__all__ = ['PROTOCOLS', 'PAPER_CONFIGS', 'PARALLEL', 'NON_PARALLEL', 'PAPER_TABLES', 'DEFAULT_STEPS', 'DEFAULT_SECONDS', 'protocol_setpoints', 'run_protocol', 'run_metrics', 'run_experiments', 'format_tables', 'ExperimentRun']

PROTOCOLS = ("velocity-step", "yaw-step", "velocity-and-yaw")
PARALLEL = ("parallel-2", "parallel-3", "parallel-4", "parallel-5")
NON_PARALLEL = ("square", "T", "P", "U", "L")
PAPER_CONFIGS = PARALLEL + NON_PARALLEL
#: Row labels of the paper's tables.
ROW_LABEL = {"parallel-2": "2", "parallel-3": "3", "parallel-4": "4", "parallel-5": "5", "square": "Square",
             "T": "Tetr.", "P": "P", "U": "U", "L": "L"}
DEFAULT_STEPS = {"velocity-step": (0.04, 0.06), "yaw-step": (math.pi / 2, math.pi), "velocity-and-yaw": (0.04, 0.06)}
DEFAULT_SECONDS = {"velocity-step": 40.0, "yaw-step": 40.0, "velocity-and-yaw": 90.0}
#: The velocity-and-yaw protocol's turn: a step of pi at 45 s.
TURN_AT_S = 45.0
TURN_RAD = math.pi

# The paper's tables (Sec. VI), IQR [q25, q75] per row.  RMS: cm/s and rad; rise times: s.
PAPER_TABLES = {
    "rms": {
        "columns": ("v RMS vel only [cm/s]", "v RMS vel & yaw [cm/s]", "yaw RMS yaw only [rad]",
                    "yaw RMS vel & yaw [rad]"),
        "rows": {
            "2": ((0.12, 1.29), (0.25, 0.89), (0.28, 0.36), (0.099, 0.21)),
            "3": ((0.14, 0.41), (0.27, 0.48), (0.14, 0.17), (0.058, 0.17)),
            "4": ((0.15, 0.29), (0.20, 0.32), (0.10, 0.19), (0.035, 0.077)),
            "5": ((0.19, 0.34), (0.20, 0.42), (0.073, 0.10), (0.064, 0.13)),
            "Par.": ((0.13, 0.38), (0.23, 0.42), (0.10, 0.24), (0.065, 0.15)),
            "NP": ((0.25, 0.39), (0.24, 0.63), (0.17, 0.23), (0.062, 0.16)),
            "Square": ((0.21, 0.39), (0.41, 0.77), (0.22, 0.25), (0.074, 0.21)),
            "Tetr.": ((0.19, 0.28), (0.31, 0.41), (0.23, 0.28), (0.12, 0.18)),
            "P": ((0.30, 0.42), (0.23, 0.37), (0.17, 0.21), (0.051, 0.12)),
            "U": ((0.30, 0.39), (0.23, 0.78), (0.18, 0.21), (0.035, 0.085)),
            "L": ((0.26, 0.40), (0.23, 0.51), (0.16, 0.17), (0.051, 0.17)),
        },
    },
    "yaw_rise": {
        "columns": ("pi/2 step [s]", "pi step [s]", "overall [s]"),
        "rows": {
            "2": ((2.9, 3.8), (3.0, 3.4), (2.9, 3.6)),
            "3": ((3.7, 3.8), (4.4, 4.5), (3.7, 4.5)),
            "4": ((4.9, 5.4), (6.1, 6.6), (5.1, 6.4)),
            "5": ((4.9, 5.1), (7.3, 7.7), (5.0, 7.5)),
            "Par.": ((3.7, 5.0), (3.9, 6.9), (3.7, 5.8)),
            "NP": ((2.7, 3.3), (4.1, 5.1), (2.9, 4.4)),
            "Square": ((2.3, 2.5), (3.2, 3.7), (2.4, 3.4)),
            "Tetr.": ((3.3, 3.3), (4.1, 4.6), (3.3, 4.2)),
            "P": ((2.9, 3.6), (4.2, 4.5), (3.1, 4.3)),
            "U": ((2.8, 3.1), (4.4, 5.0), (2.9, 4.6)),
            "L": ((2.8, 3.4), (5.5, 5.7), (3.1, 5.6)),
        },
    },
    "vel_rise": {
        "columns": ("4 cm/s step [s]", "6 cm/s step [s]", "overall [s]"),
        "rows": {
            "2": ((3.8, 12.6), (4.1, 4.9), (4.0, 8.7)),
            "3": ((3.7, 5.1), (4.4, 8.7), (4.1, 6.9)),
            "4": ((5.8, 6.5), (4.8, 6.1), (5.3, 6.3)),
            "5": ((5.2, 7.8), (5.6, 6.2), (5.4, 7.0)),
            "Par.": ((4.4, 7.2), (4.6, 6.1), (4.6, 6.4)),
            "NP": ((5.8, 7.2), (7.5, 9.2), (6.2, 8.5)),
            "Square": ((7.1, 8.7), (9.3, 12.1), (7.5, 10.5)),
            "Tetr.": ((5.3, 5.8), (6.8, 8.3), (5.5, 7.7)),
            "P": ((5.6, 6.0), (7.3, 8.4), (5.8, 7.8)),
            "U": ((6.0, 6.3), (7.7, 9.1), (6.1, 8.4)),
            "L": ((6.9, 7.6), (7.8, 8.9), (7.2, 8.3)),
        },
    },
}
ROW_ORDER = ("2", "3", "4", "5", "Par.", "NP", "Square", "Tetr.", "P", "U", "L")


# ---------------------------------------------------------------------- runs
def _check_protocol(protocol):
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol={show_value(protocol)} is unknown; choose one of {', '.join(PROTOCOLS)}")
    return protocol


def protocol_setpoints(protocol: str, step: float, *, turn_at_s: float = TURN_AT_S):
    """The set-point schedule of one protocol run (a function of time, see :func:`setpoint_schedule`).

    ``step``: the velocity (m/s) for ``velocity-step`` and ``velocity-and-yaw``,
    the yaw (rad) for ``yaw-step``.

    Examples
    --------
    >>> f = protocol_setpoints("velocity-and-yaw", 0.04)
    >>> f(0.0).theta_des, f(50.0).theta_des == math.pi
    (0.0, True)
    """
    _check_protocol(protocol)
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step == 0:
        raise ValueError(f"step={show_value(step)} must be a finite non-zero number (m/s or rad)")
    step = float(step)
    if protocol == "velocity-step":
        return setpoint_schedule([(0.0, Setpoint(step, None))])
    if protocol == "yaw-step":
        return setpoint_schedule([(0.0, Setpoint(None, step))])
    return setpoint_schedule([(0.0, Setpoint(step, 0.0)), (turn_at_s, Setpoint(step, TURN_RAD))])


@dataclasses.dataclass
class ExperimentRun:
    """One protocol run and its metrics (SI, except the cm/s of the velocity RMS as in the paper)."""

    config: str
    protocol: str
    step: float
    repeat: int
    seed: int
    metrics: dict
    result: SimResult | None = None

    def to_dict(self) -> dict:
        return {"config": self.config, "protocol": self.protocol, "step": self.step, "repeat": self.repeat,
                "seed": self.seed, "metrics": self.metrics}


def _yaw_step_ends(tm, yaw, before: float, after: float, t_step: float) -> tuple[float, float]:
    """Start and end of a yaw step on the unwrapped tracker yaw, in the direction the controller turns.

    The controller steers along ``wrap(theta_des - theta)``; for a step of pi
    the sign of that is decided by the heading at the step, so the boats may
    legitimately turn either way.  The step then runs from the old set point's
    representative nearest the heading at the step to that plus ``+-|step|``.
    """
    i = min(int(np.searchsorted(tm, t_step)), tm.size - 1)
    here = float(yaw[i])
    start = here + float(wrap_angle(before - here))
    e0 = float(wrap_angle(after - here))
    size = abs(float(wrap_angle(after - before))) or abs(after - before)
    return start, start + (size if e0 >= 0 else -size)


def run_metrics(result: SimResult, protocol: str, step: float, *, turn_at_s: float = TURN_AT_S) -> dict:
    """Rise time, RMS after settling, guard interventions, contacts and drift of one run.

    Keys: ``rise_s`` (of the protocol's step; for ``velocity-and-yaw`` the
    turn's), ``v_rise_s``, ``v_rms_cm_s``, ``yaw_rms_rad``, ``settled_s``,
    ``lateral_drift_m`` (COM displacement along the final body x axis from
    settling to the end), ``interventions``, ``contacts``, ``ended_by``.
    """
    _check_protocol(protocol)
    tm = result.t_measured
    meas = result.measured
    v = meas[:, 3]
    yaw = np.unwrap(meas[:, 2])
    out = {"rise_s": math.nan, "v_rise_s": math.nan, "v_rms_cm_s": math.nan, "yaw_rms_rad": math.nan,
           "settled_s": math.nan, "lateral_drift_m": math.nan}
    if protocol == "velocity-step":
        ts = settle_time(tm, v, 0.0, step)
        out["rise_s"] = out["v_rise_s"] = rise_time(tm, v, 0.0, step)
        out["settled_s"] = ts
        out["v_rms_cm_s"] = 100.0 * rms_after(tm, step - v, ts)
    elif protocol == "yaw-step":
        y0, y1 = _yaw_step_ends(tm, yaw, 0.0, step, 0.0)
        ts = settle_time(tm, yaw, y0, y1)
        out["rise_s"] = rise_time(tm, yaw, y0, y1)
        out["settled_s"] = ts
        out["yaw_rms_rad"] = rms_after(tm, wrap_angle(step - yaw), ts)
        if math.isfinite(ts):
            i0 = int(np.searchsorted(tm, ts))
            th = float(meas[-1, 2])
            d = meas[-1, :2] - meas[i0, :2]
            out["lateral_drift_m"] = float(d[0] * math.cos(th) + d[1] * math.sin(th))
    else:
        ts_v = settle_time(tm, v, 0.0, step)
        out["v_rise_s"] = rise_time(tm, v, 0.0, step)
        out["v_rms_cm_s"] = 100.0 * rms_after(tm, step - v, ts_v)
        y0, y1 = _yaw_step_ends(tm, yaw, 0.0, TURN_RAD, turn_at_s)
        ts_turn = settle_time(tm, yaw, y0, y1, t_from=turn_at_s)
        out["rise_s"] = rise_time(tm, yaw, y0, y1, t_from=turn_at_s)
        out["settled_s"] = ts_turn
        des = np.where(tm < turn_at_s, 0.0, TURN_RAD)
        err = wrap_angle(des - yaw)
        before = (tm < turn_at_s)
        after = tm >= ts_turn if math.isfinite(ts_turn) else np.zeros(tm.size, dtype=bool)
        sel = before | after
        out["yaw_rms_rad"] = float(np.sqrt(np.mean(err[sel] ** 2))) if sel.any() else math.nan
    out["interventions"] = len(result.interventions)
    out["decisions"] = len(result.decisions)
    out["contacts"] = len(result.contacts)
    out["least_clearance_m"] = result.monitor.get("least_clearance_m") if result.monitor else None
    out["ended_by"] = result.ended_by
    return out


def run_protocol(
    config: str | os.PathLike[str] | Lattice,
    protocol: str,
    step: float,
    *,
    design: TailDesign | None = None,
    seconds: float | None = None,
    seed: int = 0,
    plant: Plant | None = None,
    mocap: MotionCapture | None = None,
    drag: DragCoefficients | None = None,
    repeat: int = 0,
    keep_result: bool = False,
    wake_rule: str = "amplitude",
    initial_offset: ArrayLike | None = None,
    **sim_kwargs: Any,
) -> ExperimentRun:
    """Run one protocol on one configuration and compute its metrics.

    Parameters
    ----------
    config : str or Lattice
        An embedded name or file, or a lattice.
    protocol : {"velocity-step", "yaw-step", "velocity-and-yaw"}
    step : float
        m/s for the velocity protocols, rad for ``yaw-step``.
    design : TailDesign, optional
    seconds : float, s, optional
        Default :data:`DEFAULT_SECONDS`.
    seed : int
    plant, mocap : optional
        Default :meth:`Plant.tank` and :meth:`MotionCapture.optitrack` (the
        experiments' noisy tank).
    drag : DragCoefficients, optional
        Controller drag override (the mismatched-drag variant).
    keep_result : bool
        Keep the :class:`SimResult` on the returned run.
    wake_rule : {"amplitude", "thrust", "none"}
        The controller's wake rule (``"none"``: no wake model).
    initial_offset : sequence of 6 float, optional
        Start-state offset (see :meth:`Simulator.run`).
    **sim_kwargs
        Passed to :class:`Simulator` (``tank``, ``guard``, ``transition``, ...).

    Examples
    --------
    >>> r = run_protocol("parallel-2", "velocity-step", 0.04, seconds=20.0)
    >>> 0.0 < r.metrics["rise_s"] < 20.0
    True
    """
    _check_protocol(protocol)
    d = design if design is not None else TailDesign.modboat()
    lat = config if isinstance(config, Lattice) else Lattice.from_file(config, design=d)
    plant = plant if plant is not None else Plant.tank()
    mocap = mocap if mocap is not None else MotionCapture.optitrack()
    seconds = DEFAULT_SECONDS[protocol] if seconds is None else seconds
    ctl = CollectiveController(lat, d, drag=drag, wake_rule=wake_rule)
    sim = Simulator(lat, d, controller=ctl, plant=plant, mocap=mocap, seed=seed, **sim_kwargs)
    res = sim.run(protocol_setpoints(protocol, step), seconds, initial_offset=initial_offset)
    met = run_metrics(res, protocol, step)
    return ExperimentRun(lat.name or "custom", protocol, float(step), repeat, seed, met, res if keep_result else None)


def _seed(base: int, *parts: int) -> int:
    return int(np.random.SeedSequence([base, *parts]).generate_state(1)[0])


def run_experiments(
    *,
    repeats: int = 5,
    seed: int = 0,
    configs: Iterable[str] = PAPER_CONFIGS,
    design: TailDesign | None = None,
    plant: Plant | None = None,
    mocap: MotionCapture | None = None,
    variants: bool = True,
    progress: Callable[[str], None] | None = None,
    on_run: Callable[[int, int], None] | None = None,
    vary: bool = True,
) -> dict:
    """The paper's whole protocol, with repeats and seeded noise, and the tables.

    Parameters
    ----------
    repeats : int
        Runs per configuration, protocol and step size (1..100).
    seed : int
        Base seed; each run's seed derives from it and the run's indices.
    configs : sequence of str
        Default the nine configurations of the paper's tables.
    design, plant, mocap : optional
        As for :func:`run_protocol`.
    vary : bool
        Repeats differ as tank runs do (:class:`~.variation.TankVariation`:
        start state, thrust, drag, flip disturbances drawn per run); False:
        only the seeded noise differs.
    variants : bool
        Also run the mismatched-drag variant (``parallel-5`` with the
        ``parallel-2`` coefficients) next to its matched baseline.
    progress : callable, optional
        Called with a one-line string after each configuration.
    on_run : callable, optional
        Called as ``on_run(done, total)`` after every simulated run (the
        variants' runs included), e.g. to drive a progress bar.

    Returns
    -------
    dict
        ``runs`` (list of run dicts), ``tables`` (sim IQRs next to the
        paper's, in the paper's layout), ``variants``, ``findings`` (guard
        interventions, contacts), ``significance`` (:mod:`.significance`:
        the paper's marks tested on the table runs), ``plant`` (its name),
        ``variation``, ``elapsed_s``.  The experiments the paper reports
        without a table are in :mod:`.supplement` (``experiments`` on the
        command line runs them too).

    Examples
    --------
    >>> out = run_experiments(repeats=1, configs=("parallel-2",), variants=False)
    >>> out["tables"]["rms"]["rows"]["2"]["paper"][0]
    (0.12, 1.29)
    """
    if isinstance(repeats, bool) or not isinstance(repeats, int) or not 1 <= repeats <= 100:
        raise ValueError(f"repeats={show_value(repeats)} must be an integer in [1, 100]")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed={show_value(seed)} must be a non-negative integer")
    configs = tuple(configs)
    for c in configs:
        if c not in PAPER_CONFIGS:
            raise ValueError(f"config {show_value(c)} is not one of the paper's experiment configurations {PAPER_CONFIGS}")
    from .variation import TankVariation

    base_plant = plant if plant is not None else Plant.tank()
    variation = TankVariation() if vary else None
    plant_label = "tank (uncalibrated)" if base_plant.name == "tank" else base_plant.name
    t0 = time.perf_counter()
    total = len(configs) * sum(len(DEFAULT_STEPS[p]) for p in PROTOCOLS) * repeats
    if variants:
        total += 2 * (len(DEFAULT_STEPS["velocity-step"]) + len(DEFAULT_STEPS["yaw-step"])) * repeats
        total += len(SENSITIVITY_PLANTS) * len(SENSITIVITY_CONFIGS) * 2 * min(repeats, 3)
    done = [0]

    def tick():
        done[0] += 1
        if on_run is not None:
            on_run(done[0], total)

    runs: list[ExperimentRun] = []
    for ci, cfg in enumerate(configs):
        for pi_, proto in enumerate(PROTOCOLS):
            for si, step in enumerate(DEFAULT_STEPS[proto]):
                for rep in range(repeats):
                    s = _seed(seed, PAPER_CONFIGS.index(cfg), pi_, si, rep)
                    pl, off = variation.draw(base_plant, s) if variation is not None else (plant, None)
                    runs.append(run_protocol(cfg, proto, step, design=design, seed=s, plant=pl, mocap=mocap,
                                             repeat=rep, initial_offset=off))
                    tick()
        if progress is not None:
            progress(f"{cfg}: {len(PROTOCOLS) * 2 * repeats} runs done ({time.perf_counter() - t0:.1f} s)")
    out = {"repeats": repeats, "seed": seed, "configs": list(configs), "runs": [r.to_dict() for r in runs],
           "plant": plant_label, "variation": variation.to_dict() if variation is not None else None}
    out["tables"] = _tables(runs)
    out["variants"] = _variants(repeats, seed, design, plant, mocap, tick) if variants else {}
    out["findings"] = _findings(runs)
    from .significance import significance

    out["significance"] = significance(runs, PAPER_TABLES)
    out["elapsed_s"] = time.perf_counter() - t0
    return out


def _sel(runs, configs, protocol, steps=None):
    return [r for r in runs if r.config in configs and r.protocol == protocol and (steps is None or r.step in steps)]


def _tables(runs) -> dict:
    groups = {ROW_LABEL[c]: (c,) for c in PAPER_CONFIGS}
    groups["Par."] = PARALLEL
    groups["NP"] = NON_PARALLEL
    have = {r.config for r in runs}
    tables = {}
    specs = {
        "rms": [("velocity-step", None, "v_rms_cm_s"), ("velocity-and-yaw", None, "v_rms_cm_s"),
                ("yaw-step", None, "yaw_rms_rad"), ("velocity-and-yaw", None, "yaw_rms_rad")],
        "yaw_rise": [("yaw-step", (math.pi / 2,), "rise_s"), ("yaw-step", (math.pi,), "rise_s"),
                     ("yaw-step", None, "rise_s")],
        "vel_rise": [("velocity-step", (0.04,), "rise_s"), ("velocity-step", (0.06,), "rise_s"),
                     ("velocity-step", None, "rise_s")],
    }
    for name, cols in specs.items():
        rows = {}
        for label in ROW_ORDER:
            cfgs = tuple(c for c in groups[label] if c in have)
            if not cfgs:
                continue
            sim_cells, n_cells = [], []
            for proto, steps, key in cols:
                vals = [r.metrics[key] for r in _sel(runs, cfgs, proto, steps)]
                sim_cells.append(iqr(vals))
                n_cells.append(sum(1 for v in vals if v is not None and math.isfinite(v)))
            rows[label] = {"sim": tuple(sim_cells), "paper": PAPER_TABLES[name]["rows"][label], "n": tuple(n_cells),
                           "runs": sum(len(_sel(runs, cfgs, p, s)) for p, s, _ in cols) // len(cols)}
        tables[name] = {"columns": PAPER_TABLES[name]["columns"], "rows": rows}
    return tables


def _variants(repeats, seed, design, plant, mocap, tick=lambda: None) -> dict:
    d = design if design is not None else TailDesign.modboat()
    wrong = drag_coefficients(Lattice.from_file("parallel-2", design=d), d)
    out = {}
    for label, drag in (("matched (n=5)", None), ("mismatched (n=2)", wrong)):
        rows = {}
        for pi_, proto in enumerate(("velocity-step", "yaw-step")):
            for si, step in enumerate(DEFAULT_STEPS[proto]):
                vals = []
                for rep in range(repeats):
                    s = _seed(seed, 99, pi_, si, rep)  # the same seeds for both drags: paired runs
                    vals.append(run_protocol("parallel-5", proto, step, design=d, seed=s, plant=plant, mocap=mocap,
                                             drag=drag, repeat=rep).metrics)
                    tick()
                key = "v_rms_cm_s" if proto == "velocity-step" else "yaw_rms_rad"
                rows[f"{proto} {_step_label(proto, step)}"] = {
                    "rise_s": iqr([m["rise_s"] for m in vals]),
                    "rms": iqr([m[key] for m in vals]),
                    "rms_unit": "cm/s" if proto == "velocity-step" else "rad",
                }
        out[label] = rows
    return {"mismatched_drag": out, "controller_drag_n2": wrong.to_dict(),
            "sensitivity": _sensitivity(min(repeats, 3), seed, d, plant, mocap, tick)}


#: Unmodelled-hydrodynamics stand-ins tried against the paper's numbers (see docs/sim.md).
SENSITIVITY_PLANTS = {
    "tank": {},
    "yaw drag x5": {"c_r_scale": 5.0},
    "thrust slope x0.5": {"thrust_scale": 0.5},
    "added mass and inertia +100%": {"added_mass": 1.0, "added_inertia": 1.0},
}
SENSITIVITY_CONFIGS = ("parallel-2", "parallel-5", "L")


def _sensitivity(repeats, seed, design, plant, mocap, tick=lambda: None) -> dict:
    design = design if design is not None else TailDesign.modboat()
    base = plant if plant is not None else Plant.tank()
    out = {}
    for label, change in SENSITIVITY_PLANTS.items():
        rows = {}
        for ci, cfg in enumerate(SENSITIVITY_CONFIGS):
            lat = Lattice.from_file(cfg, design=design)
            fields = dict(base.to_dict())
            c_r_scale = change.get("c_r_scale")
            fields.update({k: v for k, v in change.items() if k != "c_r_scale"})
            if c_r_scale is not None:
                fields["c_r"] = c_r_scale * base.drag(lat, design)[1] / base.drag_scale
            pl = Plant(**fields)
            cell = {}
            for pi_, (proto, step) in enumerate((("yaw-step", math.pi / 2), ("velocity-step", 0.06))):
                ms = []
                for rep in range(repeats):
                    ms.append(run_protocol(lat, proto, step, design=design, seed=_seed(seed, 77, ci, pi_, rep),
                                           plant=pl, mocap=mocap).metrics)
                    tick()
                key = "yaw_rms_rad" if proto == "yaw-step" else "v_rms_cm_s"
                cell[proto] = {"rise_s": iqr([m["rise_s"] for m in ms]), "rms": iqr([m[key] for m in ms])}
            rows[cfg] = cell
        out[label] = rows
    return out


def _findings(runs) -> dict:
    inter = [r for r in runs if r.metrics["interventions"]]
    cont = [r for r in runs if r.metrics["contacts"]]
    return {
        "runs": len(runs),
        "runs_with_guard_interventions": len(inter),
        "guard_interventions": int(sum(r.metrics["interventions"] for r in runs)),
        "runs_with_contacts": len(cont),
        "contacts": int(sum(r.metrics["contacts"] for r in runs)),
        "examples": [r.to_dict() for r in (inter + cont)[:5]],
        "least_clearance_m": min((r.metrics["least_clearance_m"] for r in runs
                                  if r.metrics["least_clearance_m"] is not None), default=None),
        "yaw_only_lateral_drift_m": iqr([r.metrics["lateral_drift_m"] for r in runs if r.protocol == "yaw-step"]),
        "runs_not_reaching_0.9": sum(1 for r in runs if not math.isfinite(r.metrics["rise_s"])),
    }


def _step_label(proto, step) -> str:
    if proto == "yaw-step":
        return "pi/2 rad" if abs(step - math.pi / 2) < 1e-12 else ("pi rad" if abs(step - math.pi) < 1e-12 else f"{step:g} rad")
    return f"{100 * step:g} cm/s"


def _fmt_pair(p, digits=2) -> str:
    a, b = p
    if not (math.isfinite(a) and math.isfinite(b)):
        return "—"
    return f"[{a:.{digits}f}, {b:.{digits}f}]"


_TITLES = {
    "rms": "Controller RMS performance as IQR (paper Table 'resultsRMS'; settled from 0.9 of the step)",
    "yaw_rise": "Yaw rise time 0.3-0.9 of the step, yaw-only runs, as IQR (paper Table 'resultsYawRise')",
    "vel_rise": "Velocity rise time 0.3-0.9 of the step, velocity-only runs, as IQR (paper Table 'resultsVelRise')",
}


def format_tables(out: dict) -> str:
    """The tables of :func:`run_experiments` as text: each cell ``sim [q25, q75] | paper [q25, q75]``."""
    lines = []
    for name in ("rms", "yaw_rise", "vel_rise"):
        tab = out["tables"].get(name)
        if not tab:
            continue
        lines.append(_TITLES[name])
        cols = tab["columns"]
        head = f"{'':8s}" + "".join(f"| {c:<32s}" for c in cols)
        lines.append(head)
        lines.append(f"{'':8s}" + "".join(f"| {'sim':<15s} {'paper':<16s}" for _ in cols))
        lines.append("-" * len(head))
        for label in ROW_ORDER:
            row = tab["rows"].get(label)
            if row is None:
                continue
            digits = 2 if name == "rms" else 1
            cells = "".join(
                f"| {_fmt_pair(s, digits + (1 if name == 'rms' else 0)):<15s} {_fmt_pair(p, digits + (1 if name == 'rms' else 0)):<16s}"
                for s, p in zip(row["sim"], row["paper"])
            )
            lines.append(f"{label:8s}{cells}")
            if label in ("5", "NP"):
                lines.append("-" * len(head))
        lines.append("")
    var = out.get("variants", {}).get("mismatched_drag")
    if var:
        lines.append("Mismatched drag: parallel-5 with the controller's C_L, C_R of parallel-2 (paper Fig. 'mismatched')")
        for label, rows in var.items():
            for k, v in rows.items():
                lines.append(f"  {label:18s} {k:26s} rise {_fmt_pair(v['rise_s'], 1)} s   RMS {_fmt_pair(v['rms'], 3)} {v['rms_unit']}")
        lines.append("")
    sens = out.get("variants", {}).get("sensitivity")
    if sens:
        lines.append("Sensitivity to unmodelled hydrodynamics (yaw-only pi/2 step; velocity-only 6 cm/s step); "
                     "paper rows for comparison above")
        for label, rows in sens.items():
            for cfg, cell in rows.items():
                y, v = cell["yaw-step"], cell["velocity-step"]
                lines.append(f"  {label:30s} {ROW_LABEL[cfg]:6s} yaw rise {_fmt_pair(y['rise_s'], 1)} s, "
                             f"yaw RMS {_fmt_pair(y['rms'], 3)} rad | vel rise {_fmt_pair(v['rise_s'], 1)} s, "
                             f"v RMS {_fmt_pair(v['rms'], 3)} cm/s")
        lines.append("")
    f = out.get("findings")
    if f:
        lines.append(
            f"Loop findings: {f['runs']} runs; guard interventions {f['guard_interventions']} "
            f"(in {f['runs_with_guard_interventions']} runs); monitor contacts {f['contacts']} "
            f"(in {f['runs_with_contacts']} runs); least sampled tail clearance "
            f"{1000 * f['least_clearance_m']:.1f} mm; yaw-only lateral drift after settling "
            f"{_fmt_pair(tuple(1000 * v for v in f['yaw_only_lateral_drift_m']), 0)} mm (IQR, +x starboard); "
            f"runs never reaching 0.9 of the step: {f['runs_not_reaching_0.9']}"
            if f["least_clearance_m"] is not None else f"Loop findings: {f}"
        )
    if out.get("significance"):
        from .significance import format_significance

        lines += ["", *format_significance(out["significance"])]
    if "elapsed_s" in out:
        var = "tank-like variation of start state, thrust, drag and disturbances" if out.get("variation") else \
            "seeded noise only"
        lines.append(f"(plant: {out.get('plant', 'tank (uncalibrated)')}; {out['repeats']} repeats per cell and step "
                     f"size, {var}; seed {out['seed']}, {out['elapsed_s']:.1f} s)")
    return "\n".join(lines)
