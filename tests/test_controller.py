"""The collective controller: loops, wake rules, dead zone, travel-direction wake, sweeps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given

from modboat_verify import (
    CollectiveController,
    ControlError,
    Lattice,
    Observation,
    Setpoint,
    TailDesign,
    allocate,
    amplitudes_for_forces,
    command_for_wrench,
    drag_coefficients,
)
from modboat_verify.testing.strategies import lattices, wrenches

D = TailDesign.modboat()
lattice_and_wrench = lattices(min_columns=2).flatmap(lambda lat: wrenches(lat).map(lambda w: (lat, w)))


def test_inverse_thrust_and_paper_wake_rule():
    lat = Lattice.from_file("L")  # column 1..4 has k = 1..4, boat 5 k = 1
    f = np.full(5, 0.01)
    _, amp = amplitudes_for_forces(lat, D, f, wake_rule="amplitude")
    base = D.amplitude_deadzone + 0.01 / D.thrust_slope  # f0^-1(0.01 N) = 1.25 rad
    expect = [base / D.alpha_of(k) for k in lat.k]
    assert amp == pytest.approx(expect)
    # Paper: A(k) / A(k-1) = alpha(k-1)/alpha(k) for the "amplitude" rule; beyond k=3 alpha holds (ratio 1).
    assert amp[1] / amp[0] == pytest.approx(1 / 0.72) and amp[3] == amp[2]


def test_thrust_wake_rule_inverts_the_map_at_f_over_alpha():
    lat = Lattice.from_file("L")
    f = np.full(5, 0.01)
    _, amp = amplitudes_for_forces(lat, D, f, wake_rule="thrust")
    for i, k in enumerate(lat.k):
        a = amp[i]
        # delivered thrust alpha(k) f0(A) equals the demanded force exactly
        assert D.alpha_of(k) * D.thrust_slope * (a - D.amplitude_deadzone) == pytest.approx(0.01)


def test_dead_zone_handling():
    lat = Lattice.from_file("parallel-3")
    phi0, amp = amplitudes_for_forces(lat, D, np.array([0.0, -0.0, 1e-9]))
    assert amp[0] == 0.0 and amp[1] == 0.0
    assert amp[2] == pytest.approx(D.amplitude_deadzone, abs=1e-6)  # any nonzero force opens the flippers
    assert phi0.tolist() == [0.0, 0.0, 0.0]  # -0.0 >= 0: forward
    _, amp = amplitudes_for_forces(lat, D, np.array([0.0, 1e-4, 2e-3]), zero_force_n=1e-3, wake_rule="thrust")
    assert amp[0] == 0.0 and amp[1] == 0.0 and amp[2] > D.amplitude_deadzone
    with pytest.raises(ValueError, match="zero_force_n=-1.0"):
        amplitudes_for_forces(lat, D, np.zeros(3), zero_force_n=-1.0)


def test_amplitude_cap_and_reverse_centreline():
    lat = Lattice.from_file("parallel-2")
    phi0, amp = amplitudes_for_forces(lat, D, np.array([10.0, -10.0]))
    assert amp.tolist() == [D.amplitude_max, D.amplitude_max]
    assert phi0.tolist() == [0.0, math.pi]


def test_bad_arguments():
    lat = Lattice.from_file("parallel-2")
    with pytest.raises(ValueError, match="wake_rule='gamma'"):
        amplitudes_for_forces(lat, D, np.zeros(2), wake_rule="gamma")
    with pytest.raises(ValueError, match="wake_direction='back'"):
        amplitudes_for_forces(lat, D, np.zeros(2), wake_direction="back")
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        amplitudes_for_forces(lat, D, np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        amplitudes_for_forces(lat, D, np.array([np.nan, 0.0]))
    with pytest.raises(ControlError, match="one column"):
        CollectiveController(Lattice.from_ascii("#\n#"))
    with pytest.raises(ValueError, match="v_obs=nan"):
        Observation(float("nan"), 0, 0, 0)
    with pytest.raises(ValueError, match="v_d=True"):
        Setpoint(True, None)


def test_travel_wake_direction_counts_from_the_rear_in_reverse():
    lat = Lattice.from_file("L")
    f = np.full(5, -0.01)
    _, fwd = amplitudes_for_forces(lat, D, f, wake_direction="forward")
    _, trv = amplitudes_for_forces(lat, D, f, wake_direction="travel")
    assert fwd[0] < fwd[1]  # front boat leads when counting forward
    assert trv[3] < trv[2] < trv[1]  # reversed: the rear boat (4) leads, boat 1 is deepest in the wake
    _, trv_pos = amplitudes_for_forces(lat, D, -f, wake_direction="travel")
    _, fwd_pos = amplitudes_for_forces(lat, D, -f, wake_direction="forward")
    assert np.array_equal(trv_pos, fwd_pos)  # forward swimmers are unaffected


def test_controller_first_step_is_feedforward():
    lat = Lattice.from_file("parallel-3")
    ctl = CollectiveController(lat, D)
    cmd = ctl.step(Observation(0.0, 0.0, 0.0, 0.0), Setpoint(0.06, None))
    drag = drag_coefficients(lat, D)
    assert ctl.last["wrench"].tolist() == [drag.c_l * 0.06 * 0.06, 0.0]
    assert all(b.phi0 == 0.0 for b in cmd.boats)
    assert len({b.amplitude for b in cmd.boats}) == 1


def test_velocity_loop_integrates_pd():
    lat = Lattice.from_file("parallel-2")
    ctl = CollectiveController(lat, D)
    ctl.step(Observation(0.0, 0.0, 0.0, 0.0), Setpoint(0.05, None))  # e = 0.05
    ctl.step(Observation(0.02, 0.0, 0.0, 1.5), Setpoint(0.05, None))  # e = 0.03
    expect = 0.05 + D.k_pv * 0.03 * 1.5 + D.k_dv * (0.03 - 0.05)
    assert ctl.last["v_c"] == pytest.approx(expect)
    with pytest.raises(ControlError, match="time=1.0 s must be after"):
        ctl.step(Observation(0.0, 0.0, 0.0, 1.0), Setpoint(0.05, None))


def test_yaw_loop_pd_with_wrapped_error():
    lat = Lattice.from_file("parallel-4")
    ctl = CollectiveController(lat, D)
    ctl.step(Observation(0.0, 3.0, 0.0, 0.0), Setpoint(None, -3.0))  # wrapped e = 2pi - 6
    e0 = 2 * math.pi - 6.0
    assert ctl.last["alpha"] == pytest.approx(D.k_ptheta * e0)
    assert ctl.last["wrench"][0] == 0.0  # velocity loop disabled: no surge force
    ctl.step(Observation(0.0, 3.1, 0.2, 1.5), Setpoint(None, -3.0))
    e1 = 2 * math.pi - 6.1
    assert ctl.last["alpha"] == pytest.approx(D.k_ptheta * e1 + D.k_dtheta * (e1 - e0) / 1.5)
    drag = drag_coefficients(lat, D)
    assert ctl.last["wrench"][1] == pytest.approx(lat.inertia * ctl.last["alpha"] + drag.c_r * 0.2 * 0.2)
    f = ctl.last["forces"]
    assert f[0] < 0 < f[-1]  # positive torque: starboard boats push forward, port boats back


def test_both_loops_disabled_stops_every_boat():
    ctl = CollectiveController(Lattice.from_file("U"))
    cmd = ctl.step(Observation(0.1, 1.0, 0.3, 0.0), Setpoint(None, None))
    assert all(b.amplitude == 0.0 for b in cmd.boats)


def test_drag_override_as_in_the_mismatch_test():
    lat5 = Lattice.from_file("parallel-5")
    d2 = drag_coefficients(Lattice.from_file("parallel-2"), D)
    ctl = CollectiveController(lat5, D, drag=d2)
    ctl.step(Observation(0.0, 0.0, 0.0, 0.0), Setpoint(0.06, None))
    assert ctl.last["wrench"][0] == pytest.approx(4.67 * 0.06**2)


@given(lattice_and_wrench)
def test_amplitudes_within_cap_and_centrelines_shared_by_columns(lw):
    """Sweeps wrench -> command without loops; catches clipping errors and split columns."""
    lat, w = lw
    for rule in ("amplitude", "thrust"):
        for direction in ("forward", "travel"):
            cmd = command_for_wrench(lat, D, w, wake_rule=rule, wake_direction=direction)
            amp, phi0 = cmd.amplitudes, cmd.phi0
            assert np.all((amp >= 0.0) & (amp <= D.amplitude_max))
            assert set(phi0.tolist()) <= {0.0, math.pi}
            for col in lat.columns:
                assert len({phi0[lat.index_of(b)] for b in col}) == 1
            f = allocate(lat, w)
            assert np.array_equal(phi0 == math.pi, f < 0)


@given(lattices(min_columns=2))
def test_controller_commands_every_boat(lat):
    ctl = CollectiveController(lat, D, wake_rule="thrust", wake_direction="travel")
    for i, (v, th) in enumerate([(0.0, 0.0), (0.03, 0.4), (0.05, -0.2)]):
        cmd = ctl.step(Observation(v, th, 0.1, 1.5 * i), Setpoint(0.06, math.pi / 2))
        assert cmd.ids == lat.ids
        assert np.all(cmd.amplitudes <= D.amplitude_max)
