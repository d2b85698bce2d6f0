"""Limits: the paper's defaults and field-by-field validation."""

import math

import pytest

from constraints import Limits


def test_defaults_are_the_papers():
    lim = Limits()
    assert (lim.v_max, lim.a_lat_max, lim.yaw_rate_max_deg, lim.gamma_max_deg) == (5.0, 2.5, 30.0, 30.0)
    assert (lim.r_min, lim.range_max, lim.safety_distance, lim.uav_size) == (2.0, 15000.0, 0.5, (0.8, 0.8, 0.4))
    assert lim.gamma_max == pytest.approx(math.radians(30))
    assert lim.kappa_max == 0.5
    assert lim.body_radius == pytest.approx(0.6)
    assert lim.inflation_radius == pytest.approx(1.1)
    assert lim.z_band is None and (lim.h_min, lim.h_max) == (None, None)  # a band belongs to a world or the task


def test_round_trip_through_a_dict():
    lim = Limits.from_dict({"v_max": 3, "uav_size": [1, 1, 0.5]})
    assert lim.v_max == 3.0 and lim.uav_size == (1.0, 1.0, 0.5)
    assert Limits.from_dict(lim.to_dict()) == lim
    assert Limits.from_dict(None) == Limits()


@pytest.mark.parametrize(
    "data, message",
    [
        ({"v_mx": 3}, r"limits.v_mx: unknown limit"),
        ({"v_max": 0}, r"limits.v_max: must be > 0, got 0"),
        ({"v_max": "fast"}, r"limits.v_max: expected a number, got 'fast'"),
        ({"a_max": float("inf")}, r"limits.a_max: expected a finite number"),
        ({"gamma_max_deg": 95}, r"limits.gamma_max_deg: must be <= 90"),
        ({"safety_distance": -0.1}, r"limits.safety_distance: must be >= 0"),
        ({"h_min": 5, "h_max": 4}, r"limits.h_min \(5\) must be below h_max \(4\)"),
        ({"h_min": 5}, r"limits.h_max: an altitude band needs both ends: h_min is given, h_max is not"),
        ({"uav_size": [1, 1]}, r"limits.uav_size: expected 3 numbers in \(0, 100\] m"),
        ({"v_max": True}, r"limits.v_max: expected a number, got True"),
        ([1, 2], r"limits: expected an object"),
    ],
)
def test_bad_limits_name_the_field(data, message):
    with pytest.raises(ValueError, match=message):
        Limits.from_dict(data)
