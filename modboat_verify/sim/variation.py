"""Run-to-run variation as in a tank: repeats that differ by more than the tracker's and the thrust's noise.

Tank runs of one cell differ by where and how the raft starts, the battery
(thrust), the water and the docking play (drag) and how hard the flips kick.
:class:`TankVariation` draws these per run from the run's seed, so a repeat
is a new tank run and the statistics over repeats (the IQRs, the
significance tests) see spread of the kind the paper's had.  The spreads are
our choice, not measurements; they are parameters.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import show_value
from .plant import Plant, _num

__all__ = ["TankVariation"]


@dataclasses.dataclass(frozen=True)
class TankVariation:
    """Per-run spreads of the start state and the plant.

    Attributes
    ----------
    yaw_rad, speed_m_s, yaw_rate_rad_s : float
        Standard deviations of the start heading (rad), of each world velocity
        component (m/s) and of the yaw rate (rad/s): the raft is released by
        hand, not quite still.
    thrust : float
        Half-width of the uniform relative spread of the thrust slope (battery state).
    drag : float
        Half-width of the uniform relative spread of all drag coefficients (water, docking play).
    disturbance : float
        Half-width of the uniform relative spread of the flip force and torque.

    Examples
    --------
    >>> pl, off = TankVariation().draw(Plant.tank(), 7)
    >>> 0.85 <= pl.thrust_scale <= 1.15, len(off)
    (True, 6)
    """

    yaw_rad: float = 0.05
    speed_m_s: float = 0.005
    yaw_rate_rad_s: float = 0.02
    thrust: float = 0.15
    drag: float = 0.10
    disturbance: float = 0.5

    def __post_init__(self):
        for f in ("yaw_rad", "speed_m_s", "yaw_rate_rad_s"):
            object.__setattr__(self, f, _num(f, getattr(self, f), lo=0.0, hi=1.0))
        for f in ("thrust", "drag", "disturbance"):
            object.__setattr__(self, f, _num(f, getattr(self, f), lo=0.0, hi=0.9))

    def draw(self, plant: Plant, seed: int) -> tuple[Plant, tuple[float, ...]]:
        """This run's plant and start-state offset ``(x, y, yaw, vx, vy, omega)``, from ``seed``."""
        if not isinstance(plant, Plant):
            raise ValueError(f"plant={show_value(plant)} must be a Plant")
        rng = np.random.default_rng([int(seed), 0x7A4B])  # independent of the run's own noise stream
        off = (0.0, 0.0, self.yaw_rad * rng.standard_normal(), self.speed_m_s * rng.standard_normal(),
               self.speed_m_s * rng.standard_normal(), self.yaw_rate_rad_s * rng.standard_normal())

        def u(h):
            return 1.0 + h * (2.0 * rng.random() - 1.0)

        f = plant.to_dict()
        f["thrust_scale"] = plant.thrust_scale * u(self.thrust)
        f["drag_scale"] = plant.drag_scale * u(self.drag)
        k = u(self.disturbance)
        f["switch_force_n"] = plant.switch_force_n * k
        f["switch_torque_nm"] = plant.switch_torque_nm * k
        return Plant(**f), tuple(float(v) for v in off)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
