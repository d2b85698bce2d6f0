"""Planning from a moving state (issue 14, part 1): the start (or end) state is kept exactly,
a replan splices onto the trajectory it replaces continuously up to jerk, and every bound holds
on dense samples, or the call raises."""

import numpy as np
import pytest

from constraints import InfeasibleError, InputError, Limits, check, from_limits
from trajopt import optimize
from trajopt.optim.minsnap import allocate_times
from trajopt.state import REST, MotionState

LIM = Limits(h_min=0.5, h_max=20.0)
W = np.array([[0, 0, 2.0], [30, 0, 2.0], [30, 30, 6.0], [0, 40, 6.0]])


@pytest.fixture(scope="module")
def flown():
    return optimize(W, LIM)


def _dense_ok(traj, limits, dt=0.004):
    rep = check(traj.sample(dt), from_limits(limits, knots=traj.knots))
    # a peak between the 0.02 s samples of the report may exceed a bound by rounding only
    return all(c.ok or -c.margin <= 2e-3 * max(1.0, abs(c.limit)) for c in rep.values()), rep


@pytest.mark.parametrize("t", [3.0, 8.0, 12.0])
def test_a_replan_at_t_splices_on_continuously_up_to_jerk(flown, t):
    p, state = flown.position([t])[0], MotionState.of(flown, t)
    new = optimize(np.vstack([p, W[2:]]), LIM, start_state=state)
    for d in range(4):  # position, velocity, acceleration, jerk
        assert np.allclose(new.evaluate([0.0], d)[0], flown.evaluate([t], d)[0], rtol=0, atol=1e-6), d
    assert new.report.ok
    ok, rep = _dense_ok(new, LIM)
    assert ok, rep
    assert np.allclose(new.position([new.duration])[0], W[-1], atol=1e-6)
    assert np.allclose(new.velocity([new.duration])[0], 0.0, atol=1e-6)


def test_a_replan_from_any_point_of_the_flight_holds_every_bound(flown):
    # every half second along the flight, at up to 4.97 m/s of 5 and accelerating (a base
    # curve that passed v_max within its held half second failed 3 of these 30)
    for t in np.arange(1.0, 16.0, 0.5):
        new = optimize(np.vstack([flown.position([t])[0], W[2:]]), LIM, start_state=MotionState.of(flown, t))
        assert new.report.ok, t
        assert _dense_ok(new, LIM)[0], t


@pytest.mark.parametrize("t", [1.4, 1.6, 1.8])
def test_a_replan_at_full_acceleration_holds_every_bound(flown, t):
    """Replans from the flight's climb to cruise, at up to a_max: the base's own timing is held
    near the moving start only while its acceleration keeps within the bound (held for half a
    second regardless, the base went on to 2.64 m/s^2 and no round could lower it there; the
    closed form these replans then fell back to passed v_max: 1.5-1.9 s failed)."""
    state = MotionState.of(flown, t)
    assert np.linalg.norm(state.a) > 0.9 * LIM.a_max
    new = optimize(np.vstack([flown.position([t])[0], W[2:]]), LIM, start_state=state)
    assert new.report.ok
    assert _dense_ok(new, LIM)[0]


def test_a_moving_start_and_end_are_kept():
    start, end = MotionState([4.0, 0.0, 0.0], [0.5, 0.3, 0.0]), MotionState([-4.5, 1.5, 0.0])
    tr = optimize(W, LIM, start_state=start, end_state={"v": end.v.tolist()})
    assert np.allclose(tr.velocity([0.0])[0], start.v) and np.allclose(tr.acceleration([0.0])[0], start.a)
    assert np.allclose(tr.velocity([tr.duration])[0], end.v, atol=1e-6)
    assert np.allclose(tr.acceleration([tr.duration])[0], 0.0, atol=1e-6)
    assert _dense_ok(tr, LIM)[0]


def test_a_start_state_that_breaks_a_bound_raises_naming_it():
    with pytest.raises(InfeasibleError) as e:
        optimize(W, LIM, start_state={"v": [9.0, 0.0, 0.0]})
    assert "speed" in e.value.failed


@pytest.mark.parametrize("state, field", [({"v": [1, 2]}, "start_state"), ({"w": [0, 0, 0]}, "start_state"),
                                          ("fast", "start_state"), ({"v": "abc"}, "start_state")])
def test_a_malformed_state_is_an_input_error_naming_the_field(state, field):
    with pytest.raises(InputError) as e:
        optimize(W, LIM, start_state=state)
    assert str(e.value).startswith(field)


def test_the_nlp_refuses_a_moving_state():
    with pytest.raises(InputError, match="method"):
        optimize(W, LIM, start_state={"v": [1.0, 0, 0]}, method="nlp")


def test_rest_is_the_default_and_gives_the_same_trajectory():
    a, b = optimize(W, LIM), optimize(W, LIM, start_state=REST, end_state={"v": [0, 0, 0]})
    assert np.array_equal(a.coeffs, b.coeffs) and np.array_equal(a.durations, b.durations)


def test_the_path_allocation_from_a_cruising_state_is_the_cruise():
    # at v_max on both ends of a straight line there is nothing to accelerate: L / v_max
    w = np.array([[0, 0, 0], [10, 0, 0], [50, 0, 0.0]])
    T = allocate_times(w, 5.0, 2.5, strategy="path", v_start=5.0, v_end=5.0)
    assert T == pytest.approx([2.0, 8.0], rel=1e-9)
    # from rest it is the old allocation, untouched
    assert np.array_equal(allocate_times(w, 5.0, 2.5, strategy="path"),
                          allocate_times(w, 5.0, 2.5, strategy="path", v_start=0.0, v_end=0.0))


def test_a_route_in_the_warehouse_can_start_under_way(warehouse_world):
    # from six points along a first flight: each replan starts in the state the first flight is
    # in there and holds every bound, or raises; most succeed (measured 4 of 6 here, 23 of 28 on
    # random 3-D flights: the base timing near a moving start is the min snap's own, see
    # docs/trajectories.md)
    from trajopt import plan_route

    lim = Limits(h_min=0.5, h_max=4.5)
    first = plan_route(warehouse_world, [[5, 5, 1], [50, 50, 1.5]], lim)
    done = 0
    for frac in (0.2, 0.3, 0.4, 0.5, 0.6, 0.7):
        t = frac * first.duration
        p, state = first.position([t])[0], MotionState.of(first, t)
        try:
            again = plan_route(warehouse_world, [p, [95, 95, 1]], lim, start_state=state)
        except InfeasibleError as e:
            assert e.failed
            continue
        done += 1
        assert again.report.ok and _dense_ok(again, lim)[0]
        for d in range(3):
            assert np.allclose(again.evaluate([0.0], d)[0], first.evaluate([t], d)[0], atol=1e-6), d
    assert done >= 4
