"""Each constraint's check against hand-computed values and uniform circular motion."""

import math

import numpy as np
import pytest

from constraints import (
    Acceleration, Altitude, ClimbAngle, Clearance, CorridorContainment, Curvature, HeadingRate, Jerk, LateralAcceleration, Limits,
    Range, Report, Speed, check, from_limits,
)


def _one(v, a=(0, 0, 0), p=(0, 0, 0), j=(0, 0, 0), t=0.0):
    return {"t": np.array([t]), "p": np.array([p], float), "v": np.array([v], float), "a": np.array([a], float),
            "j": np.array([j], float)}


def test_hand_computed_values():
    s = _one(v=(1, 0, 0), a=(2, 3, 0), j=(0, 6, 8))
    assert Speed(5).check(_one(v=(3, 4, 0)))[0].worst == pytest.approx(5.0)
    assert Acceleration(5).check(s)[0].worst == pytest.approx(2.0)  # along the path only
    assert LateralAcceleration(5).check(s)[0].worst == pytest.approx(3.0)
    assert HeadingRate(5, v_min=0.5).check(s)[0].worst == pytest.approx(3.0)
    assert Curvature(5, v_min=0.5).check(s)[0].worst == pytest.approx(3.0)
    assert Jerk(5).check(s)[0].worst == pytest.approx(10.0)
    c = ClimbAngle(math.radians(45), v_min=0.5).check(_one(v=(3, 0, math.sqrt(3))))[0]
    assert c.worst == pytest.approx(math.radians(30)) and c.ok
    assert Acceleration(5).check(_one(v=(0, 0, 0), a=(0, 3, 4)))[0].worst == pytest.approx(5.0)  # at rest: |a|


def test_circle_gives_v2_over_r_and_v_over_r():
    R, v = 4.0, 2.0
    t = np.linspace(0, 10, 200)
    w = v / R
    s = {"t": t, "p": np.c_[R * np.cos(w * t), R * np.sin(w * t), np.ones_like(t)],
         "v": np.c_[-v * np.sin(w * t), v * np.cos(w * t), 0 * t],
         "a": np.c_[-v * w * np.cos(w * t), -v * w * np.sin(w * t), 0 * t], "j": np.zeros((200, 3))}
    rep = check(s, [LateralAcceleration(1.0), Curvature(0.5), HeadingRate(0.5), Acceleration(1.0)])
    assert rep["lateral_acceleration"].worst == pytest.approx(v * v / R)
    assert rep["curvature"].worst == pytest.approx(1 / R)
    assert rep["heading_rate"].worst == pytest.approx(v / R)
    assert rep["acceleration"].worst == pytest.approx(0.0, abs=1e-12)
    assert rep.ok  # every value sits on or inside its limit
    tight = check(s, [LateralAcceleration(0.9), HeadingRate(0.6)])
    assert tight.failed() == ["lateral_acceleration"]


def test_low_speed_samples_are_not_judged_on_direction():
    s = _one(v=(0.1, 0, 0.3), a=(0, 5, 5))  # steep, turning hard, but at 0.32 m/s
    assert HeadingRate(0.1).check(s)[0].ok and Curvature(0.1).check(s)[0].ok and ClimbAngle(0.1).check(s)[0].ok
    fast = _one(v=(1.0, 0, 3.0), a=(0, 5, 5))
    assert not ClimbAngle(0.1).check(fast)[0].ok and not Curvature(0.1).check(fast)[0].ok


def test_climb_exemption_by_time():
    s = {"t": np.array([0.0, 1.0, 2.0]), "v": np.array([[1, 0, 0], [0, 0, 2], [1, 0, 0]], float)}
    assert not ClimbAngle(math.radians(30)).check(s)[0].ok
    c = ClimbAngle(math.radians(30), exempt=[(0.5, 1.5)]).check(s)[0]
    assert c.ok and "exempt" in c.note


def test_altitude_corridor_clearance_range():
    s = {"t": np.array([0.0, 1.0, 2.0]), "p": np.array([[0, 0, 1], [1, 0, 5], [2, 0, 0.2]], float)}
    lo, hi = Altitude(0.5, 4.5).check(s)
    assert (lo.worst, lo.ok, hi.worst, hi.ok) == (0.2, False, 5.0, False)
    c = CorridorContainment([[0, -1, 0, 1.5, 1, 4], [-1, -1, 0, 1, 1, 2]], [0.0, 1.5, 3.0]).check(s)[0]
    assert c.worst == pytest.approx(1.0)  # the third sample is 1 m beyond its box in x
    cl = Clearance([[3, 2, 2, 4, 4, 4]], 1.1).check({"t": np.array([0.0]), "p": np.array([[0.0, 0, 0]])})[0]
    assert cl.worst == pytest.approx(math.sqrt(9 + 4 + 4)) and cl.ok and not cl.upper
    assert Range(2.0).check(s)[0].worst == pytest.approx(math.sqrt(17) + math.sqrt(1 + 4.8**2))


def test_report_from_limits_and_to_dict():
    lim = Limits()
    s = _one(v=(6, 0, 0), p=(0, 0, 1))
    rep = check(s, from_limits(lim, boxes=[[10, 10, 0, 11, 11, 5]]))
    assert isinstance(rep, Report) and not rep.ok and "speed" in rep.failed()
    d = rep.to_dict()
    assert d["speed"]["max"] == 6.0 and d["speed"]["limit"] == 5.0 and d["speed"]["ok"] is False
    assert d["clearance"]["bound"] == "lower" and d["clearance"]["ok"]


def test_casadi_faces_agree_with_the_checks():
    """g <= 0 exactly when the sampled check holds (the faces are the same bound, squared)."""
    import casadi as ca

    for v, a in [((1, 0, 0), (2, 3, 0)), ((3, 0, math.sqrt(3)), (0, 1, 0)), ((2, 1, 0.5), (0.3, -1, 0.2))]:
        V = [ca.DM(x) for x in v]
        A = [ca.DM(x) for x in a]
        s = _one(v=v, a=a)
        for obj in (Curvature(0.9), Curvature(4.0), LateralAcceleration(1.0), LateralAcceleration(5.0),
                    ClimbAngle(math.radians(20)), ClimbAngle(math.radians(40))):
            g = float(obj.casadi(V, A, 5.0))
            assert (g <= 1e-12) == obj.check(s)[0].ok, (obj.name, v, a)


@pytest.mark.parametrize("seed", range(4))
def test_clearance_culling_equals_the_distance_to_every_box(seed):
    # the chunked check skips boxes that cannot be any sample's nearest: compare with brute force
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0, 400, (150, 3))
    boxes = np.hstack([lo, lo + rng.uniform(2, 40, (150, 3))])
    p = 200 + np.cumsum(rng.normal(0, 0.3, (3000, 3)), axis=0)
    got, _ = Clearance(boxes, 1.0).values({"t": np.arange(len(p)), "p": p})
    d = np.maximum(np.maximum(boxes[None, :, :3] - p[:, None], p[:, None] - boxes[None, :, 3:]), 0.0)
    assert np.array_equal(got, np.linalg.norm(d, axis=2).min(axis=1))


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("chunk", [1, 7, 64, 5000])
def test_compiled_box_distance_equals_brute_force_on_scattered_points_inside_and_flat_boxes(seed, chunk):
    # scattered points make wide chunks (little culling); points inside boxes give 0; flat
    # boxes (zero thickness on an axis) are closed sets too
    from constraints.obstacles import nearest_box_distance

    rng = np.random.default_rng(100 + seed)
    lo = rng.uniform(0, 100, (60, 3))
    size = rng.uniform(0, 15, (60, 3))
    size[::5, rng.integers(0, 3)] = 0.0
    boxes = np.hstack([lo, lo + size])
    p = np.vstack([rng.uniform(-20, 120, (500, 3)), lo[:20] + 0.5 * size[:20]])
    got = nearest_box_distance(p, boxes, chunk=chunk)
    d = np.maximum(np.maximum(boxes[None, :, :3] - p[:, None], p[:, None] - boxes[None, :, 3:]), 0.0)
    np.testing.assert_allclose(got, np.linalg.norm(d, axis=2).min(axis=1), rtol=1e-14, atol=0)
    assert np.all(got[-20:] == 0.0)
    assert np.all(np.isinf(nearest_box_distance(p, np.zeros((0, 6)))))


def test_merged_reports_take_each_bounds_worst_and_add_up_the_range():
    # two pieces flown one after the other, each checked on its own samples, against the whole
    # checked at once: the same worst values (the samples are the same), the range summed
    from constraints import Clearance, Range, Speed, check, merged

    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 10.0, 401)
    p = np.cumsum(rng.normal(0, 0.2, (401, 3)), axis=0) + 50
    v = rng.normal(0, 2, (401, 3))
    boxes = np.array([[0, 0, 0, 10, 10, 10], [60, 60, 40, 70, 70, 60]], float)
    cons = [Speed(5.0), Clearance(boxes, 1.0), Range(1e4)]
    whole = check({"t": t, "p": p, "v": v}, cons)
    k = 200  # the pieces share the sample at t[k], as flights share the point where one ends
    first = check({"t": t[:k + 1], "p": p[:k + 1], "v": v[:k + 1]}, cons)
    second = check({"t": t[k:] - t[k], "p": p[k:], "v": v[k:]}, cons)
    got = merged([first, second], [0.0, t[k]], cons)
    assert list(got) == list(whole)
    for name in ("speed", "clearance"):
        assert got[name].worst == whole[name].worst and got[name].at_t == pytest.approx(whole[name].at_t, abs=1e-12)
    assert got["range"].worst == pytest.approx(whole["range"].worst, rel=1e-12)
    assert got["clearance"].upper is False and got.ok == whole.ok


@pytest.mark.parametrize("seed", range(3))
def test_the_corridor_distance_is_each_samples_distance_outside_its_segments_box(seed):
    from constraints import CorridorContainment

    rng = np.random.default_rng(seed)
    lo = rng.uniform(-10.0, 10.0, (7, 3))
    boxes = np.hstack([lo, lo + rng.uniform(0.5, 5.0, (7, 3))])
    knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 3.0, 7))])
    t = np.sort(rng.uniform(-1.0, knots[-1] + 1.0, 500))  # before the start and after the end too
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, 6)
    p = rng.uniform(-15.0, 15.0, (500, 3))
    p[::2] = rng.uniform(boxes[seg[::2], :3], boxes[seg[::2], 3:])  # half of them inside their box
    got, at = CorridorContainment(boxes, knots).values({"t": t, "p": p})
    outside = np.maximum(np.maximum(boxes[seg, :3] - p, p - boxes[seg, 3:]), 0.0)
    assert np.allclose(got, np.linalg.norm(outside, axis=1), rtol=1e-15, atol=0) and np.array_equal(at, t)
    assert (got == 0).any() and (got > 0).any()


@pytest.mark.parametrize("knots", [None, [0.0, 1.0], [0.0, 1.0, 2.0, 3.0]])
def test_a_corridor_check_without_a_box_per_segment_names_the_knots(knots):
    from constraints import CorridorContainment, InputError

    boxes = [[0, 0, 0, 1, 1, 1], [1, 0, 0, 2, 1, 1]]
    with pytest.raises(InputError, match="knots"):
        CorridorContainment(boxes, knots).values({"t": np.array([0.5]), "p": np.zeros((1, 3))})


@pytest.mark.parametrize("seed", range(4))
def test_a_bounds_need_over_the_others_keeps_their_maximum(seed):
    """stretch_need_over (the jerk's cube root only where it can count) against the full need
    (the oracle): max(worst, over) equals max(worst, full) bit for bit, at ties and near them."""
    from constraints import Jerk, Speed
    from constraints.kinematics import Kinematics

    rng = np.random.default_rng(seed)
    n = 5000
    s = {"t": np.arange(n) * 0.02, "v": rng.normal(0.0, 3.0, (n, 3)), "a": rng.normal(0.0, 1.0, (n, 3)),
         "j": rng.normal(0.0, 4.0, (n, 3)) * (rng.random((n, 1)) < 0.3)}
    kin = Kinematics(s["v"], s["a"])
    jerk = Jerk(10.0)
    worst = Speed(5.0).stretch_need(s, kin, 0.1)
    full = jerk.stretch_need(s, kin, 0.1)
    worst[:50] = full[:50]  # ties
    worst[50:100] = np.nextafter(full[50:100], 0.0)  # a hair below
    over = jerk.stretch_need_over(s, kin, 0.1, worst)
    assert np.array_equal(np.maximum(worst, over), np.maximum(worst, full))
    assert (over >= 0).all() and ((over == full) | (over <= worst)).all()
