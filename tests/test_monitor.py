"""The contact monitor: planted contacts are caught (at samples, between samples, in the loop), safe motion is not flagged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modboat_verify import CollectiveController, CycleCommand, Lattice, Setpoint, TailDesign
from modboat_verify.sim.monitor import ContactMonitor
from modboat_verify.kernel.reference import reference_clearance
from modboat_verify.sim.simulator import Simulator

D = TailDesign.modboat()
COLUMN = Lattice.from_ascii("#\n#")  # one vertical pair: boat 1 in front of boat 2


def test_planted_contact_is_recorded_with_time_boats_and_depth():
    mon = ContactMonitor(COLUMN)
    t = np.array([0.0, 0.1, 0.2, 0.3])
    # Front tip rearward (phi = 0), rear tip forward (phi = pi): the tips overlap (paper Fig. collisionSpace).
    phi = np.array([[0.0, 0.0], [0.0, math.pi], [0.05, math.pi], [0.0, 0.0]])
    mon.observe(t, phi)
    (c,) = mon.finish()
    assert (c.kind, c.boat_a, c.boat_b) == ("vertical", 1, 2)
    assert (c.t_start_s, c.t_end_s, c.samples) == (0.1, 0.2, 2)
    # The overlap, from the independent shapely reference (its negative value is minus the depth).
    ref = min(reference_clearance(D, "vertical", 0.0, math.pi), reference_clearance(D, "vertical", 0.05, math.pi))
    assert ref < 0 and c.depth_m == pytest.approx(-ref, abs=2e-3)


def test_safe_motion_records_nothing_and_tracks_the_least_clearance():
    lat = Lattice.from_file("square")
    mon = ContactMonitor(lat)
    t = np.linspace(0.0, 1.5, 181)
    phi = np.repeat((1.5 * np.cos(2 * math.pi * t / 1.5))[:, None], 4, axis=1)  # all forward, one amplitude
    mon.observe(t, phi)
    assert mon.finish() == [] and mon.samples == 181
    least = min(reference_clearance(D, k, a, a) for k in ("vertical", "horizontal") for a in phi[::30, 0])
    assert min(mon.min_clearance.values()) <= least + 1e-3


def test_separate_events_are_not_merged():
    mon = ContactMonitor(COLUMN)
    t = np.arange(5) * 0.1
    bad, ok = [0.0, math.pi], [0.0, 0.0]
    mon.observe(t, np.array([bad, ok, bad, bad, ok]))
    ev = mon.finish()
    assert [(e.t_start_s, e.samples) for e in ev] == [(0.0, 1), (0.2, 2)]


def _sweep(t):
    # The front tip points rearward; the rear boat's tip swings through forward (pi) and back.
    tt = np.asarray(t, dtype=float)
    a = np.zeros(tt.shape)
    b = math.pi + np.where(tt < 0.5, -2.5 + 10.0 * tt, 7.5 - 10.0 * tt)  # pi -+ 2.5 rad at 10 rad/s
    return np.stack([a, b], axis=-1)


def test_between_sample_contact_is_found_by_bisection_but_not_by_samples_alone():
    # Contact needs |phi_b - pi| < 1.25 rad (tips facing); the samples sit at |phi_b - pi| >= 1.5 rad.
    t = np.array([0.0, 0.1, 0.4, 0.6, 0.9, 1.0])
    phi = _sweep(t)
    cl = [reference_clearance(D, "vertical", a, b) for a, b in phi]
    assert min(cl) > 0  # every sample is clear ...
    fine = _sweep(np.linspace(0, 1, 2001))
    assert min(reference_clearance(D, "vertical", a, b) for a, b in fine[::20]) < 0  # ... the motion is not
    rates = np.tile([0.0, 10.0], (t.size - 1, 1))
    blind = ContactMonitor(COLUMN, refine_levels=0)
    blind.observe(t, phi, rates=rates, angles_at=_sweep)
    assert blind.finish() == []
    mon = ContactMonitor(COLUMN)
    mon.observe(t, phi, rates=rates, angles_at=_sweep)
    found = mon.finish()
    assert found and all(0.0 < c.t_start_s < 1.0 for c in found)
    assert all(reference_clearance(D, "vertical", c.phi_a, c.phi_b) < 2e-3 for c in found)


class Unsafe(CollectiveController):
    """A broken controller: boats of one column on opposite centrelines (what Appendix A excludes)."""

    def step(self, o, s):
        super().step(o, s)
        # Front (1) forward, tip rearward; rear (3) reverse, tip forward: the tips meet across the gap.
        return CycleCommand.from_arrays(self.lattice.ids, [0.0, 0.0, math.pi, 0.0], [0.2, 0.0, 0.2, 0.0], 1.5)


class PassAll:
    transition = "synchronized"

    def check(self, command):
        return type("D", (), {"verdict": "pass", "command": command.to_dict(), "reasons": ()})()


def test_monitor_catches_a_contact_in_the_loop_when_the_guard_is_bypassed():
    lat = Lattice.from_file("square")
    r = Simulator(lat, controller=Unsafe(lat), guard=PassAll()).run(Setpoint(0.0, 0.0), 5.0)
    assert r.contacts and {(c.boat_a, c.boat_b) for c in r.contacts} == {(1, 3)}
    assert all(c.kind == "vertical" and c.depth_m > 0 for c in r.contacts)


def test_the_real_guard_stops_the_same_controller():
    lat = Lattice.from_file("square")
    r = Simulator(lat, controller=Unsafe(lat)).run(Setpoint(0.0, 0.0), 5.0)
    assert r.contacts == [] and len(r.interventions) == len(r.decisions)


@pytest.mark.parametrize(
    "t, phi, match",
    [
        (np.zeros((2, 2)), np.zeros((2, 2)), "t has shape"),
        (np.array([0.0, 1.0]), np.zeros((2, 3)), "phi has shape"),
        (np.array([0.0, 0.0]), np.zeros((2, 2)), "increase"),
        (np.array([0.0, 1.0]), np.array([[0.0, math.nan], [0.0, 0.0]]), "finite"),
    ],
)
def test_monitor_rejects_bad_input(t, phi, match):
    with pytest.raises(ValueError, match=match):
        ContactMonitor(COLUMN).observe(t, phi)


def test_monitor_rejects_time_going_back_and_bad_parameters():
    mon = ContactMonitor(COLUMN)
    mon.observe(np.array([0.0, 1.0]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="before the last"):
        mon.observe(np.array([0.5, 2.0]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="margin"):
        ContactMonitor(COLUMN, margin=-1.0)
    with pytest.raises(ValueError, match="refine_levels"):
        ContactMonitor(COLUMN, refine_levels=-1)
