"""What one simulator run produced: :class:`SimResult`, its trajectories and how to write them."""

from __future__ import annotations

import csv
import dataclasses
import os
from pathlib import Path

import numpy as np

from ..model.lattice import Lattice

__all__ = ["SimResult"]


@dataclasses.dataclass
class SimResult:
    """Everything one run produced.

    Attributes
    ----------
    t : ndarray (T,), s
    state : ndarray (T, 6)
        True ``x, y (m), theta (rad, unwrapped), vx, vy (m/s, world), omega (rad/s)`` of the COM.
    measured : ndarray (M, 6)
        Motion-capture samples ``x, y, theta (wrapped), surge v, sway u, omega`` at ``t_measured``.
    t_measured : ndarray (M,), s
    phi : ndarray (T, N), rad
        Motor angles, boats in lattice order.
    v_d, theta_des : ndarray (T,)
        Set points (NaN where the loop is off).
    decisions : list of Decision
    contacts : list of Contact
    monitor : dict
        :meth:`ContactMonitor.summary`.
    ended_by : {"time", "wall"}
    lattice : Lattice
    info : dict
        Parameters of the run (JSON-ready).
    """

    t: np.ndarray
    state: np.ndarray
    t_measured: np.ndarray
    measured: np.ndarray
    phi: np.ndarray
    v_d: np.ndarray
    theta_des: np.ndarray
    decisions: list
    contacts: list
    monitor: dict
    ended_by: str
    lattice: Lattice
    info: dict

    @property
    def surge(self) -> np.ndarray:
        """True surge velocity (m/s) along the body +y axis."""
        th = self.state[:, 2]
        return -self.state[:, 3] * np.sin(th) + self.state[:, 4] * np.cos(th)

    @property
    def sway(self) -> np.ndarray:
        """True sway velocity (m/s) along the body +x axis."""
        th = self.state[:, 2]
        return self.state[:, 3] * np.cos(th) + self.state[:, 4] * np.sin(th)

    @property
    def interventions(self) -> list:
        """Decisions the guard did not pass unchanged."""
        return [d for d in self.decisions if d.verdict != "pass"]

    def boat_tracks(self) -> np.ndarray:
        """World positions of every boat centre, shape (T, N, 2), m."""
        th = self.state[:, 2][:, None]
        bx = np.asarray(self.lattice.x)[None, :]
        by = np.asarray(self.lattice.y)[None, :]
        wx = self.state[:, 0][:, None] + bx * np.cos(th) - by * np.sin(th)
        wy = self.state[:, 1][:, None] + bx * np.sin(th) + by * np.cos(th)
        return np.stack([wx, wy], axis=-1)

    def to_npz(self, path: str | os.PathLike[str]) -> Path:
        """Write the trajectory arrays to ``path`` (NumPy ``.npz``)."""
        path = Path(path)
        np.savez_compressed(
            path, t_s=self.t, state=self.state, t_measured_s=self.t_measured, measured=self.measured,
            phi_rad=self.phi, v_d_m_s=self.v_d, theta_des_rad=self.theta_des, boat_ids=np.array(self.lattice.ids),
            boat_tracks_m=self.boat_tracks(),
        )
        return path

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write one row per step: time, COM state, surge, set points, motor angles (SI units in the header)."""
        path = Path(path)
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["t_s", "x_m", "y_m", "theta_rad", "vx_m_s", "vy_m_s", "omega_rad_s", "surge_m_s",
                        "sway_m_s", "v_d_m_s", "theta_des_rad"] + [f"phi_{b}_rad" for b in self.lattice.ids])
            surge, sway = self.surge, self.sway
            for i in range(self.t.size):
                w.writerow([f"{self.t[i]:.6f}"] + [f"{v:.9g}" for v in self.state[i]]
                           + [f"{surge[i]:.9g}", f"{sway[i]:.9g}", f"{self.v_d[i]:.9g}", f"{self.theta_des[i]:.9g}"]
                           + [f"{v:.9g}" for v in self.phi[i]])
        return path
