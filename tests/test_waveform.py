"""The paper's waveform: phi(t) within one cycle and the boundary angles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from modboat_verify import CycleCommand, boundary_angles, motor_angles

CMD = CycleCommand.from_arrays([1, 2, 3], [0.0, math.pi, 0.0], [1.0, 0.5, 0.0], 1.5)


def test_quarter_points():
    """Paper Thm 1 proof: phi0 + A cos(phi0) at t0, phi0 at T/4 and 3T/4, phi0 - A cos(phi0) at T/2."""
    T = CMD.period_s
    assert np.allclose(motor_angles(CMD, 0.0), [1.0, math.pi - 0.5, 0.0])
    assert np.allclose(motor_angles(CMD, T / 4), [0.0, math.pi, 0.0], atol=1e-15)
    assert np.allclose(motor_angles(CMD, T / 2), [-1.0, math.pi + 0.5, 0.0])
    assert np.allclose(motor_angles(CMD, 3 * T / 4), [0.0, math.pi, 0.0], atol=1e-15)
    assert np.allclose(motor_angles(CMD, T), boundary_angles(CMD))


def test_boundary_angles_exact():
    b = boundary_angles(CMD)
    assert b.tolist() == [1.0, math.pi - 0.5, 0.0]
    assert np.array_equal(b, motor_angles(CMD, 0.0))


def test_array_time_shape():
    t = np.linspace(0, 1.5, 7)
    out = motor_angles(CMD, t)
    assert out.shape == (7, 3)
    assert np.array_equal(out[3], motor_angles(CMD, t[3]))


@pytest.mark.parametrize("t, match", [(-0.1, r"t=-0.1 s is outside"), (1.6, "t=1.6"), (float("nan"), "finite")])
def test_time_outside_the_cycle(t, match):
    with pytest.raises(ValueError, match=match):
        motor_angles(CMD, t)


@given(
    st.lists(st.tuples(st.sampled_from([0.0, math.pi]), st.floats(0.0, 2.5)), min_size=1, max_size=6),
    st.floats(0.0, 1.0),
)
def test_angles_stay_within_the_unwrapped_band(boats, u):
    """phi0 = pi stays in [pi - A, pi + A] (unwrapped); catches a wrap or a missing cos(phi0)."""
    c = CycleCommand.from_arrays(range(1, len(boats) + 1), [b[0] for b in boats], [b[1] for b in boats], 1.5)
    phi = motor_angles(c, u * 1.5)
    for (p0, a), v in zip(boats, phi):
        assert p0 - a - 1e-12 <= v <= p0 + a + 1e-12
    b = boundary_angles(c)
    for (p0, a), v in zip(boats, b):
        assert v == (p0 + a if p0 == 0.0 else p0 - a)
