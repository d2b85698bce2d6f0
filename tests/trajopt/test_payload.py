"""The simulated slung load against the small-angle analytic pendulum and physical invariants."""

import math

import numpy as np
import pytest

from constraints import InputError
from constraints.kinematics import G
from trajopt.payload import pendulum_summary, residual_swing, simulate_pendulum
from trajopt.trajectory import Trajectory


def _constant_acceleration(a, T, axis=0):
    """From rest, a constant acceleration a (m/s^2) along an axis for T s (p = a t^2 / 2)."""
    c = np.zeros((1, 3, 8))
    c[0, axis, 2] = a * T * T / 2.0  # normalised time: p(s) = c2 s^2, s = t / T
    return Trajectory(c, [T])


@pytest.mark.parametrize("a, length", [(0.5, 1.0), (1.0, 2.5), (0.3, 0.5)])
def test_an_acceleration_step_swings_the_load_between_0_and_twice_its_tilt(a, length):
    # in the accelerating frame gravity tilts by phi = atan(a / g): the load, hanging straight
    # down at the step, swings about the tilted vertical between 0 and 2 phi with the period
    # of a pendulum under sqrt(g^2 + a^2)
    r = simulate_pendulum(_constant_acceleration(a, 30.0), cable_length=length, dt=0.002)
    phi = math.atan(a / G)
    assert r.worst_swing == pytest.approx(2.0 * phi, rel=0.01)
    assert r.swing.min() == pytest.approx(0.0, abs=0.01 * phi)
    sw, t = r.swing, r.t
    lows = t[1:-1][(sw[1:-1] < sw[:-2]) & (sw[1:-1] <= sw[2:])]
    period = 2.0 * math.pi * math.sqrt(length / math.hypot(G, a))
    assert np.median(np.diff(lows)) == pytest.approx(period, rel=0.01)
    # the cable keeps its length; the swing is in the plane of the acceleration
    assert np.allclose(np.linalg.norm(r.q, axis=1), length)
    assert np.abs(r.q[:, 1]).max() < 1e-9


def test_the_load_lags_behind_the_acceleration_and_feels_a_vertical_one():
    # accelerating along +x the load swings back (-x); accelerating up as well makes gravity
    # stronger in the vehicle's frame, so the same horizontal step tilts it less: 2 atan(a / (g + a_z))
    c = np.zeros((1, 3, 8))
    T = 20.0
    c[0, 0, 2] = 1.0 * T * T / 2.0
    c[0, 2, 2] = 3.0 * T * T / 2.0
    r = simulate_pendulum(Trajectory(c, [T]), dt=0.002)
    assert r.q[:, 0].max() <= 1e-9 and r.q[:, 0].min() < -0.1
    assert r.worst_swing == pytest.approx(2.0 * math.atan(1.0 / (G + 3.0)), rel=0.01)


def test_a_hovering_vehicle_leaves_the_load_at_rest_and_the_quasi_static_figure_is_zero():
    c = np.zeros((1, 3, 8))
    c[0, :, 0] = [3.0, 4.0, 10.0]
    r = simulate_pendulum(Trajectory(c, [20.0]))
    assert r.worst_swing < 1e-9 and r.worst_quasi_static == 0.0
    assert residual_swing(r, 5.0, 5.0) < 1e-9


def test_damping_lets_the_residual_swing_die_out():
    tr = _constant_acceleration(0.8, 40.0)
    free, damped = simulate_pendulum(tr), simulate_pendulum(tr, damping=0.5)
    late = free.t > 30.0
    assert free.swing[late].max() > 0.9 * free.worst_swing
    phi = math.atan(0.8 / G)  # the damped load settles at the tilt itself
    assert np.abs(damped.swing[late] - phi).max() < 0.02 * phi


def test_the_summary_names_each_stop():
    tr = _constant_acceleration(0.5, 10.0)
    s = pendulum_summary(simulate_pendulum(tr), {"D1": [2.0, 6.0]}, window_s=1.0)
    assert set(s) >= {"worst_swing_deg", "quasi_static_worst_deg", "residual_swing_deg"}
    assert len(s["residual_swing_deg"]["D1"]) == 2


@pytest.mark.parametrize("kw, field", [({"cable_length": 0.0}, "cable_length"), ({"damping": -1.0}, "damping"),
                                       ({"dt": float("nan")}, "dt"), ({"cable_length": "1"}, "cable_length"),
                                       ({"g": float("nan")}, "g"), ({"g": -9.8}, "g"), ({"dt": 5.0}, "dt")])
def test_bad_parameters_name_the_field(kw, field):
    with pytest.raises(InputError) as e:
        simulate_pendulum(_constant_acceleration(0.5, 5.0), **kw)
    assert str(e.value).startswith(field)
