"""The closed-loop simulator: closed forms, determinism, the guard in the loop, motor model, walls, tracker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modboat_verify import CollectiveController, CycleCommand, Lattice, Setpoint, TailDesign
from modboat_verify.model.allocation import drag_coefficients
from modboat_verify.sim.plant import MotionCapture, Plant, Tank
from modboat_verify.sim.simulator import Simulator, setpoint_schedule

D = TailDesign.modboat()


class FixedController(CollectiveController):
    """Ignores the loops and proposes one command every cycle (for closed-form checks)."""

    def __init__(self, lattice, command):
        super().__init__(lattice)
        self.fixed = command

    def step(self, observation, setpoint):
        super().step(observation, setpoint)  # keep the time checks of the real controller
        return self.fixed


class RecordingGuard:
    """Passes (or replaces) commands and records what it saw."""

    transition = "synchronized"

    def __init__(self, replace_with=None):
        self.seen = []
        self.replace_with = replace_with

    def check(self, command):
        self.seen.append(command)
        out = self.replace_with(command) if self.replace_with else command
        verdict = "pass" if out is command else "rejected"
        return type("Decision", (), {"verdict": verdict, "command": out.to_dict(), "reasons": ("test",)})()


def _const(lat, phi0s, amps):
    return CycleCommand.from_arrays(lat.ids, phi0s, amps, D.period_s)


def test_constant_thrust_reaches_quadratic_drag_terminal_velocity():
    # Closed form: m dv/dt = F - C_L v^2  ->  v(t) = v_inf tanh(t sqrt(F C_L) / m), v_inf = sqrt(F / C_L).
    lat = Lattice.from_file("parallel-2")
    amp = 1.75
    f_boat = D.thrust_slope * (amp - D.amplitude_deadzone)  # k (A - A_dz), no wake in one row
    force = 2 * f_boat
    c_l = drag_coefficients(lat).c_l
    v_inf = math.sqrt(force / c_l)
    sim = Simulator(lat, controller=FixedController(lat, _const(lat, [0.0, 0.0], [amp, amp])),
                    guard=RecordingGuard(), seed=0)
    r = sim.run(Setpoint(0.05, None), 60.0)
    assert r.surge[-1] == pytest.approx(v_inf, rel=1e-4)
    # The one slew (0 -> A at 10 rad/s, rounded up to whole steps) produces no thrust; then the tanh law.
    t_slew = math.ceil(amp / 10.0 / sim.dt) * sim.dt
    tau = lat.mass / math.sqrt(force * c_l)
    for t_check in (5.0, 10.0, 20.0):
        i = int(round(t_check / sim.dt))
        assert r.surge[i] == pytest.approx(v_inf * math.tanh((r.t[i] - t_slew) / tau), rel=1e-4)
    assert np.allclose(r.sway, 0.0, atol=1e-12) and np.allclose(r.state[:, 2], 0.0, atol=1e-12)


def test_pure_torque_reaches_quadratic_yaw_drag_steady_state():
    # Opposite centrelines, equal amplitudes: zero net force, torque 2 x f, Omega_inf = sqrt(tau / C_R).
    lat = Lattice.from_file("parallel-2")
    amp = 1.5
    f = D.thrust_slope * (amp - D.amplitude_deadzone)
    x_right = abs(lat.x[0])
    tau = 2 * x_right * f  # left boat (x < 0) reverses, right boat (x > 0) forward -> positive (CCW) torque
    c_r = drag_coefficients(lat).c_r
    cmd = _const(lat, [math.pi, 0.0], [amp, amp])
    sim = Simulator(lat, controller=FixedController(lat, cmd), guard=RecordingGuard(), seed=0)
    r = sim.run(Setpoint(None, 0.0), 80.0)
    assert r.state[-1, 5] == pytest.approx(math.sqrt(tau / c_r), rel=1e-4)
    assert np.allclose(r.state[:, :2], 0.0, atol=1e-9)  # the COM does not move


def test_same_seed_same_run_and_different_seed_different_run():
    lat = Lattice.from_file("L")
    kw = dict(plant=Plant.tank(), mocap=MotionCapture.optitrack())
    sp = setpoint_schedule([(0.0, Setpoint(0.04, 0.0)), (9.0, Setpoint(0.04, 1.0))])
    a = Simulator(lat, seed=7, **kw).run(sp, 15.0)
    b = Simulator(lat, seed=7, **kw).run(sp, 15.0)
    c = Simulator(lat, seed=8, **kw).run(sp, 15.0)
    assert np.array_equal(a.state, b.state) and np.array_equal(a.measured, b.measured)
    assert [d.applied for d in a.decisions] == [d.applied for d in b.decisions]
    assert not np.array_equal(a.state, c.state)


def test_only_the_guards_command_reaches_the_boats():
    # A guard that always answers with the safe stop: whatever the controller wants, nothing moves.
    lat = Lattice.from_file("parallel-3")
    guard = RecordingGuard(replace_with=lambda c: CycleCommand.stop(lat.ids))
    r = Simulator(lat, guard=guard, seed=0).run(Setpoint(0.06, 1.0), 10.0)
    assert len(guard.seen) == len(r.decisions) >= 5
    assert any(b.amplitude > 0 for c in guard.seen for b in c.boats)  # the controller did ask for motion
    assert np.all(r.phi == 0.0) and np.all(r.state == 0.0)
    assert len(r.interventions) == len(r.decisions)


def test_default_guard_is_the_real_guard():
    from modboat_verify.runtime.guard import Guard

    sim = Simulator(Lattice.from_file("parallel-2"))
    assert isinstance(sim.guard, Guard)
    assert sim.transition == sim.guard.transition


@pytest.mark.parametrize("transition", ["synchronized", "independent"])
def test_cycle_boundary_jumps_follow_the_motor_model(transition):
    lat = Lattice.from_file("parallel-2")
    seq = [_const(lat, [0.0, 0.0], [2.0, 1.0]), _const(lat, [math.pi, 0.0], [1.0, 2.0])]

    class Seq(CollectiveController):
        k = 0

        def step(self, o, s):
            super().step(o, s)
            Seq.k += 1
            return seq[min(Seq.k - 1, 1)]

    guard = RecordingGuard()
    guard.transition = transition
    sim = Simulator(lat, controller=Seq(lat), guard=guard, seed=3)
    r = sim.run(Setpoint(0.0, 0.0), 6.0)
    t_dec = r.decisions[1].time_s  # the second decision: the jump (2, 1) -> (pi - 1, 2)
    i0 = int(np.searchsorted(r.t, t_dec))
    start, end = np.array([2.0, 1.0]), np.array([math.pi - 1.0, 2.0])
    assert np.allclose(r.phi[i0], start)
    moving = r.phi[i0:i0 + 40]
    j_end = int(np.argmax(np.all(np.isclose(moving, end), axis=1)))
    assert j_end > 0 and np.allclose(moving[j_end], end)
    moving = moving[: j_end + 1]  # the slew itself; the waveform follows
    frac = (moving - start) / (end - start)
    if transition == "synchronized":
        # One common interval: both motors at the same fraction of their jump at every sample.
        assert np.allclose(frac[:, 0], frac[:, 1])
    else:
        assert np.all((frac >= -1e-12) & (frac <= 1 + 1e-12))
    # Speed never above the plant's motor speed.
    assert np.max(np.abs(np.diff(moving, axis=0))) <= sim.plant.motor_speed * sim.dt + 1e-12


def test_wall_ends_the_run_where_a_top_body_touches():
    lat = Lattice.from_file("parallel-2")
    tank = Tank(start_m=(1.5, 3.8))
    cmd = _const(lat, [0.0, 0.0], [2.5, 2.5])
    r = Simulator(lat, controller=FixedController(lat, cmd), guard=RecordingGuard(), tank=tank).run(
        Setpoint(0.1, None), 120.0)
    assert r.ended_by == "wall"
    front = r.boat_tracks()[-1, :, 1].max() + D.r_t
    assert front >= tank.length_m and r.boat_tracks()[-2, :, 1].max() + D.r_t < tank.length_m


def test_tracker_noise_has_the_configured_spread():
    lat = Lattice.from_file("parallel-2")
    mc = MotionCapture(position_noise_m=0.01, yaw_noise_rad=0.02)
    guard = RecordingGuard(replace_with=lambda c: CycleCommand.stop(lat.ids))
    r = Simulator(lat, guard=guard, mocap=mc, seed=5).run(Setpoint(0.0, 0.0), 30.0)
    assert r.t_measured.size == r.t.size  # 120 Hz at the default 1/120 s step
    assert np.std(r.measured[:, 0]) == pytest.approx(0.01, rel=0.1)
    assert np.std(r.measured[:, 2]) == pytest.approx(0.02, rel=0.1)


def test_centreline_flips_push_to_port():
    # Documented model: every flip sweeps the starboard side, so the lateral push is along -x.
    lat = Lattice.from_file("parallel-2")
    cmds = [_const(lat, [math.pi, 0.0], [1.0, 1.0]), _const(lat, [0.0, math.pi], [1.0, 1.0])]

    class Flip(CollectiveController):
        k = 0

        def step(self, o, s):
            super().step(o, s)
            Flip.k += 1
            return cmds[Flip.k % 2]

    plant = Plant(switch_force_n=0.05)
    r = Simulator(lat, controller=Flip(lat), guard=RecordingGuard(), plant=plant).run(Setpoint(0.0, 0.0), 30.0)
    assert r.state[-1, 0] < -0.05  # world x = body x while the raft does not turn (equal and opposite torques)
    r0 = Simulator(lat, controller=Flip(lat), guard=RecordingGuard()).run(Setpoint(0.0, 0.0), 30.0)
    assert abs(r0.state[-1, 0]) < 1e-9


def test_thrust_oscillation_keeps_the_cycle_mean():
    lat = Lattice.from_file("parallel-2")
    cmd = _const(lat, [0.0, 0.0], [2.0, 2.0])
    runs = [Simulator(lat, controller=FixedController(lat, cmd), guard=RecordingGuard(),
                      plant=Plant(thrust_oscillation=a)).run(Setpoint(0.05, None), 60.0) for a in (0.0, 1.0)]
    n = int(round(D.period_s / runs[0].info["dt_s"]))
    mean_osc = runs[1].surge[-n:].mean()
    assert mean_osc == pytest.approx(runs[0].surge[-1], rel=0.01)
    assert np.ptp(runs[1].surge[-n:]) > 1e-4 and np.ptp(runs[0].surge[-n:]) < 1e-9


def test_sway_drag_rule_is_the_parallel_table_at_width_y():
    lat = Lattice.from_file("L")  # width_y = 4
    c_l, c_r, c_s = Plant().drag(lat, D)
    assert (c_l, c_s) == (4.67, 9.75) and c_r == pytest.approx(0.107)
    assert Plant(drag_scale=2.0).drag(lat, D)[2] == pytest.approx(19.5)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(dt=0.0), "dt"),
        (dict(dt=0.003), "rate_hz"),
        (dict(seed=-1), "seed"),
        (dict(margin=-0.1), "margin"),
        (dict(transition="sometimes"), "transition"),
        (dict(plant="tank"), "plant"),
    ],
)
def test_simulator_rejects_bad_parameters(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Simulator(Lattice.from_file("parallel-2"), **kwargs)


@pytest.mark.parametrize(
    "kwargs, field",
    [(dict(thrust_noise=-0.1), "thrust_noise"), (dict(thrust_oscillation=2.0), "thrust_oscillation"),
     (dict(wake="sideways"), "wake"), (dict(c_l=0.0), "c_l"), (dict(motor_speed=math.inf), "motor_speed")],
)
def test_plant_rejects_bad_parameters(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Plant(**kwargs)


def test_run_rejects_bad_setpoints_and_durations():
    sim = Simulator(Lattice.from_file("parallel-2"), guard=RecordingGuard())
    with pytest.raises(ValueError, match="seconds"):
        sim.run(Setpoint(0.04, None), -1.0)
    with pytest.raises(ValueError, match="setpoints"):
        sim.run("fast", 1.0)
    with pytest.raises(ValueError, match="Setpoint"):
        sim.run(lambda t: 0.04, 3.0)


def test_one_column_configuration_is_refused():
    from modboat_verify import ControlError

    with pytest.raises(ControlError):
        Simulator(Lattice.from_ascii("#\n#"))


# ---------------------------------------------------------------------- the closed-loop fuzz target
def _closed_loop_target(**hooks):
    from modboat_verify.testing.campaign import Context, target_names
    from modboat_verify.sim.target import ClosedLoopTarget

    assert "closed-loop" in target_names()
    return ClosedLoopTarget(Context(design=D, seed=0, hooks=hooks))


_EXAMPLE = {"cells": [[0, 1], [1, 1], [0, 0], [1, 0]], "design": 0, "setpoints": [[0.0, 0.04, 0.0], [4.0, None, 1.0]],
            "seconds": 8.0, "seed": 3}


class _ColumnClash(CollectiveController):
    """Planted: front boats forward, rear boats reverse, small amplitudes — the tips of each column meet."""

    def step(self, o, s):
        super().step(o, s)
        return CycleCommand.from_arrays(self.lattice.ids, [0.0, 0.0, math.pi, math.pi], [0.2] * 4, 1.5)


def test_closed_loop_target_passes_our_controller_on_a_square():
    assert _closed_loop_target().check(_EXAMPLE) is None


def test_closed_loop_target_reports_a_planted_hazard_as_guard_intervention():
    v = _closed_loop_target(controller_factory=lambda lat, d: _ColumnClash(lat, d)).check(_EXAMPLE)
    assert v is not None and v.property == "guard-intervention"


def test_closed_loop_target_reports_contacts_when_the_guard_is_planted_to_pass_everything():
    v = _closed_loop_target(controller_factory=lambda lat, d: _ColumnClash(lat, d),
                            closed_loop_guard_factory=lambda lat, d, m, t: RecordingGuard()).check(_EXAMPLE)
    assert v is not None and v.property == "contact" and v.amount > 0
