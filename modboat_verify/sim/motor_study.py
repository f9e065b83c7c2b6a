"""The paper's controller against motors that the guard does not coordinate (docs/sim.md, "Motor models").

One *case* pairs what the simulated motors do between cycles
(:attr:`~modboat_verify.sim.plant.Plant.motors`) with the motor model the
guard assumes and its mode.  :func:`motor_study` runs the paper's protocols
on the paper's configurations for each case and counts, per case, the
contacts the independent :class:`~modboat_verify.sim.monitor.ContactMonitor`
records, the cycles the guard staged (verdict ``repaired``, reason
``staged k/n``), the other interventions, and the rise time (median over the
runs) next to the baseline case's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import show_value
from ..model.design import TailDesign
from ..model.lattice import Lattice
from .experiments import DEFAULT_SECONDS, PROTOCOLS, run_protocol
from .plant import PLANT_MOTORS, Plant

__all__ = ['MotorCase', 'MOTOR_CASES', 'motor_study']


@dataclasses.dataclass(frozen=True)
class MotorCase:
    """One plant-motor / guard combination of the study.

    Attributes
    ----------
    name : str
    plant_motors : {"synchronized", "equal-speed", "random-timing"}
    guard_model : {"synchronized", "equal-speed", "independent"}
    guard_mode : {"reject", "repair"}
    """

    name: str
    plant_motors: str
    guard_model: str
    guard_mode: str

    def __post_init__(self):
        if self.plant_motors not in PLANT_MOTORS:
            raise ValueError(f"plant_motors={show_value(self.plant_motors)} is unknown; choose one of {list(PLANT_MOTORS)}")


#: The cases docs/sim.md reports: the baseline (motors that slew together, as the guard assumes), motors
#: the guard wrongly assumes synchronized (equal-speed, random timing), and the two cases checked under
#: the plant's own model with staging (repair mode).
MOTOR_CASES = (
    MotorCase("baseline: synchronized motors, synchronized guard", "synchronized", "synchronized", "reject"),
    MotorCase("equal-speed motors, guard assumes synchronized", "equal-speed", "synchronized", "reject"),
    MotorCase("equal-speed motors, equal-speed guard, repair", "equal-speed", "equal-speed", "repair"),
    MotorCase("random-timing motors, guard assumes synchronized", "random-timing", "synchronized", "reject"),
    MotorCase("random-timing motors, independent guard, repair", "random-timing", "independent", "repair"),
)


def motor_study(configs: Sequence[str] = ("L", "T", "square", "4LT", "4LW", "P"),
                protocols: Sequence[str] = PROTOCOLS, *, seeds: Sequence[int] = (0, 1),
                cases: Iterable[MotorCase] = MOTOR_CASES, design: TailDesign | None = None,
                slew_rate_rad_per_s: float = 10.0, seconds: Mapping[str, float] | None = None,
                progress: Callable[[str], None] | None = None) -> list[dict]:
    """Run every case on every configuration, protocol and seed; one summary row per case.

    Parameters
    ----------
    configs : sequence of str
        Embedded configuration names.
    protocols : sequence of str
    seeds : sequence of int
    cases : sequence of MotorCase
    design : TailDesign, optional
        Default the paper's.  The equal-speed guard uses it with
        ``[motors] model = "equal-speed"`` at ``slew_rate_rad_per_s``.
    slew_rate_rad_per_s : float, rad/s
        The simulated motors' speed (:attr:`Plant.motor_speed`).
    seconds : dict, optional
        Run length per protocol (default :data:`DEFAULT_SECONDS`).

    Returns
    -------
    list of dict
        Per case: ``case``, ``runs``, ``contacts`` (total), ``runs_with_contact``,
        ``staged_cycles``, ``other_interventions``, ``decisions``,
        ``rise_s_median`` per protocol and ``rise_cost_s_median`` (median over
        runs of rise time minus the baseline's on the same run; the first
        case is the baseline).
    """
    from ..runtime.guard import Guard

    d = design if design is not None else TailDesign.modboat()
    secs = dict(DEFAULT_SECONDS) if seconds is None else dict(seconds)
    say = progress or (lambda msg: None)
    base_rise: dict = {}
    rows = []
    for ci, case in enumerate(cases):
        gd = d.replace(motors={"model": case.guard_model, "slew_rate_rad_per_s": float(slew_rate_rad_per_s)})
        row: dict[str, Any] = {"case": case.name, "plant_motors": case.plant_motors, "guard_model": case.guard_model,
               "guard_mode": case.guard_mode, "runs": 0, "contacts": 0, "runs_with_contact": 0, "staged_cycles": 0,
               "other_interventions": 0, "decisions": 0, "rise_s": {p: [] for p in protocols}, "rise_cost_s": []}
        for name in configs:
            lat = Lattice.from_file(name, design=d)
            for protocol in protocols:
                step = 0.04 if protocol != "yaw-step" else math.pi / 2
                for seed in seeds:
                    g = Guard(lat, gd, mode=case.guard_mode)  # fresh state; fields and cell tables are cached
                    plant = dataclasses.replace(Plant.tank(), motors=case.plant_motors,
                                                motor_speed=float(slew_rate_rad_per_s))
                    run = run_protocol(lat, protocol, step, design=d, seconds=secs[protocol], seed=seed,
                                       plant=plant, guard=g, keep_result=True)
                    res = run.result
                    staged = sum(1 for x in res.decisions if x.verdict == "repaired" and x.reason.startswith("staged"))
                    other = sum(1 for x in res.decisions if x.verdict != "pass") - staged
                    row["runs"] += 1
                    row["contacts"] += len(res.contacts)
                    row["runs_with_contact"] += bool(res.contacts)
                    row["staged_cycles"] += staged
                    row["other_interventions"] += other
                    row["decisions"] += len(res.decisions)
                    rise = run.metrics["rise_s"]
                    row["rise_s"][protocol].append(rise)
                    key = (name, protocol, seed)
                    if ci == 0:
                        base_rise[key] = rise
                    elif key in base_rise and math.isfinite(rise) and math.isfinite(base_rise[key]):
                        row["rise_cost_s"].append(rise - base_rise[key])
                    say(f"{case.name}: {name} {protocol} seed {seed}: {len(res.contacts)} contacts, {staged} staged")
        row["rise_s_median"] = {p: _median(v) for p, v in row.pop("rise_s").items()}
        costs = row.pop("rise_cost_s")
        row["rise_cost_s_median"] = _median(costs) if ci else 0.0
        row["rise_cost_s_max"] = (float(np.max(costs)) if costs else math.nan) if ci else 0.0
        rows.append(row)
    return rows


def _median(values) -> float:
    v = [x for x in values if math.isfinite(x)]
    return float(np.median(v)) if v else math.nan
