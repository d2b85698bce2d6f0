"""optimize and retime: every bound on dense samples, acceleration continuous, jerk bounded;
random waypoints give a trajectory whose report holds or an error naming the constraint."""


import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from constraints import Limits, check, from_limits
from trajopt import InfeasibleError, optimize


def _dense_report(traj, limits, dt=0.004, **kw):
    return check(traj.sample(dt), from_limits(limits, knots=traj.knots, **kw))


def _assert_smooth(traj, limits, dt=0.004):
    s = traj.sample(dt)
    step = np.linalg.norm(np.diff(s["a"], axis=0), axis=1)
    dts = np.diff(s["t"])
    # acceleration is continuous: no step larger than jerk_max * dt allows
    assert (step <= limits.jerk_max * dts * 1.05 + 1e-9).all()


def test_free_space_waypoints_retimed_meet_every_bound_on_dense_samples():
    lim = Limits(h_min=0.5, h_max=20.0)
    w = np.array([[0, 0, 2.0], [30, 0, 2.0], [30, 30, 6.0], [0, 40, 6.0]])
    tr = optimize(w, lim)
    assert tr.report.ok
    rep = _dense_report(tr, lim)
    assert rep.ok, rep
    _assert_smooth(tr, lim)
    assert np.allclose(tr.position(tr.knots[[0, -1]]), w[[0, -1]])
    # within twice toppra's time-optimal profile along the curve it retimed
    assert tr.duration <= 2.0 * tr.reference_duration_s


def test_warehouse_corridor_trajectory_is_collision_free_and_within_bounds(warehouse_world):
    from search import plan
    from trajopt.corridor import build_corridor

    w = warehouse_world
    lim = Limits()
    grid = w.grid.inflate(lim.inflation_radius)
    path = plan(grid, w.points["start"], w.points["goal"], "hybrid").path
    cor = build_corridor(grid, path, lim.z_band)
    tr = optimize(None, lim, corridor=cor, obstacles=w.boxes)
    rep = _dense_report(tr, lim, boxes=w.boxes, corridor=tr.corridor)
    assert rep.ok, rep
    assert rep["clearance"].worst >= lim.inflation_radius
    _assert_smooth(tr, lim)


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="waypoints"):
        optimize([[0, 0, 1]])
    with pytest.raises(ValueError, match=r"waypoints\[1\]"):
        optimize([[0, 0, 1], [1, float("nan"), 1]])
    with pytest.raises(ValueError, match="method"):
        optimize([[0, 0, 1], [5, 0, 1]], method="magic")
    with pytest.raises(ValueError, match="corridor"):
        optimize([[0, 0, 1], [5, 0, 1]], corridor=np.zeros((3, 6)))
    with pytest.raises(ValueError, match=r"climb_exempt\[0\]"):
        optimize([[0, 0, 1], [5, 0, 1]], climb_exempt=[3])
    with pytest.raises(InfeasibleError, match="altitude") as e:
        optimize([[0, 0, 1], [50, 0, 9]], Limits(h_min=0.5, h_max=4.5))  # above the band the limits give
    assert e.value.failed == ["altitude"]


def test_free_space_has_no_altitude_band_unless_the_limits_give_one():
    tr = optimize([[0, 0, 10], [80, 0, 40], [160, 30, 80]])
    assert tr.report.ok and "altitude_min" not in tr.report
    assert np.allclose(tr.position([0.0, tr.duration]), [[0, 0, 10], [160, 30, 80]], atol=1e-9)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 6))
def test_random_waypoints_hold_everywhere_or_name_the_constraint(seed, n):
    rng = np.random.default_rng(seed)
    lim = Limits(h_min=0.5, h_max=30.0)
    w = np.c_[rng.uniform(0, 60, (n, 2)), rng.uniform(1, 9, n)]  # mostly gentle climbs, some too steep
    try:
        tr = optimize(w, lim)
    except InfeasibleError as e:
        assert e.failed and all(isinstance(f, str) for f in e.failed)
        assert all(f in e.reason for f in e.failed)
        return
    rep = _dense_report(tr, lim)
    # the report was made on 0.02 s samples; 0.004 s ones may find a sliver between them, no more
    for c in rep.values():
        assert c.ok or -c.margin <= 2e-3 * max(1.0, abs(c.limit)), c


def test_out_and_back_is_not_stretched_by_a_sample_at_walking_pace(warehouse_world):
    """Review regression: one slow sample with a high heading rate once set the stretch of the
    whole flight (429 s). A sample below the speed threshold is not judged on heading."""
    from trajopt import plan_route

    tr = plan_route(warehouse_world, [[5, 5, 1], [50, 50, 1.5], [5, 5, 1]], Limits())
    assert tr.report.ok and tr.duration < 3.5 * tr.reference_duration_s


def test_a_chord_steeper_than_the_climb_bound_is_named():
    with pytest.raises(InfeasibleError, match=r"climb_angle: waypoints\[0\] -> waypoints\[1\] climbs at 45.0 deg") as e:
        optimize([[0, 0, 1.0], [3, 0, 4.0]], Limits())
    assert e.value.failed == ["climb_angle"]
    tr = optimize([[0, 0, 1.0], [0, 0, 4.0]], Limits(), climb_exempt=[0])  # a vertical ascent, exempt
    assert tr.report.ok
