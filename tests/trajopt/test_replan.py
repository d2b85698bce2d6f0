"""Moving obstacles, receding-horizon replanning and the section 5.4 scenarios: clearance to the
intruder's true motion at every sample, splices continuous in p, v and a, every bound held."""

import json

import numpy as np
import pytest

from constraints import InputError, Limits, MovingClearance, MovingObstacle, check, from_limits
from trajopt import optimize
from trajopt.corridor import build_corridor
from trajopt.disturbances import clean_leg, crossing_intruder, dynamic_obstacle, noisy_points, wind_gust
from trajopt.replan import first_conflict
from trajopt.route import limits_in
from trajopt.trajectory import Trajectory


# ------------------------------------------------------------------ the obstacle
def test_a_moving_obstacle_interpolates_its_track_and_waits_at_its_ends():
    ob = MovingObstacle.crossing([0, 0, 10], [100, 0, 10], 10.0, 5.0, t_start=2.0)
    assert np.allclose(ob.position([0.0, 2.0, 7.0, 12.0, 20.0]),
                       [[0, 0, 10], [0, 0, 10], [50, 0, 10], [100, 0, 10], [100, 0, 10]])
    assert np.allclose(ob.velocity(5.0), [10, 0, 0]) and np.allclose(ob.velocity(1.0), 0.0)
    pred = ob.predicted(5.0, 3.0)
    assert np.allclose(pred.position([5.0, 8.0, 9.0]), [[30, 0, 10], [60, 0, 10], [60, 0, 10]])


@pytest.mark.parametrize("kw, field", [({"radius": 0.0, "t": [0], "p": [[0, 0, 0]]}, "radius"),
                                       ({"radius": True, "t": [0], "p": [[0, 0, 0]]}, "radius"),
                                       ({"radius": 1.0, "t": ["a"], "p": [[0, 0, 0]]}, "t"),
                                       ({"radius": 1.0, "t": [float("nan")], "p": [[0, 0, 0]]}, "t"),
                                       ({"radius": 1.0, "t": [0, 1], "p": [[0, 0, 0]]}, "p"),
                                       ({"radius": 1.0, "t": [1, 0], "p": [[0, 0, 0], [1, 0, 0]]}, "t")])
def test_a_malformed_obstacle_names_the_field(kw, field):
    with pytest.raises(InputError) as e:
        MovingObstacle(**kw)
    assert str(e.value).startswith(field)


def test_the_moving_clearance_is_the_distance_at_each_samples_own_time():
    ob = MovingObstacle(2.0, [0.0, 10.0], [[0, 0, 0], [10, 0, 0]])
    t = np.linspace(0, 10, 11)
    p = np.column_stack([10 - t, np.full(11, 3.0), np.zeros(11)])  # flies towards it, 3 m to the side
    vals, _ = MovingClearance([ob], 1.0).values({"t": t, "p": p})
    assert np.allclose(vals, np.hypot(10 - 2 * t, 3.0) - 2.0)
    rep = check({"t": t, "p": p, "v": np.zeros((11, 3)), "a": np.zeros((11, 3)), "j": np.zeros((11, 3))},
                from_limits(Limits(), moving=[ob]))
    assert rep["moving_clearance"].worst == pytest.approx(1.0) and rep["moving_clearance"].at_t == pytest.approx(5.0)


def test_first_conflict_is_the_first_sample_inside_the_clearance():
    tr = optimize(np.array([[0, 0, 5.0], [60, 0, 5.0]]), Limits(h_min=1, h_max=10))
    t30 = float(np.interp(30.0, tr.position(np.linspace(0, tr.duration, 2001))[:, 0], np.linspace(0, tr.duration, 2001)))
    ob = MovingObstacle(3.0, [t30 - 2.0, t30 + 2.0], [[30, -20, 5], [30, 20, 5]])  # crosses where the vehicle is at t30
    hit = first_conflict(tr, 0.0, tr.duration, [ob], 2.0, dt=0.01)
    ts = np.arange(0.0, tr.duration, 0.01)
    d = np.linalg.norm(tr.position(ts) - ob.position(ts), axis=1) - 3.0
    assert hit is not None and hit[0] == pytest.approx(ts[np.argmax(d < 2.0)], abs=1e-9)
    assert (first_conflict(tr, 0.0, tr.duration, [ob], d.min() - 0.1, dt=0.01) is None)


def test_until_and_joined_keep_the_polynomials():
    tr = optimize(np.array([[0, 0, 2.0], [30, 0, 2], [30, 30, 6]]), Limits(h_min=0.5, h_max=20))
    for t in (0.3, tr.knots[2], 0.7 * tr.duration, tr.duration):
        part = tr.until(t)
        ts = np.linspace(0, t, 40)
        assert part.duration == pytest.approx(t)
        for d in range(4):
            assert np.allclose(part.evaluate(ts, d), tr.evaluate(ts, d), atol=1e-9)
    both = Trajectory.joined([tr.until(5.0), tr.until(3.0)])
    assert both.duration == pytest.approx(8.0)
    assert np.allclose(both.position([6.0]), tr.position([1.0]))
    with pytest.raises(InputError):
        tr.until(0.0)


# ------------------------------------------------------------- the scenarios
@pytest.fixture(scope="module")
def city_limits(city_world):
    return limits_in(city_world, Limits())


@pytest.fixture(scope="module")
def intruder_run(city_world, city_limits):
    return dynamic_obstacle(city_world, city_limits)


def test_without_replanning_the_first_plan_flies_into_the_intruder(city_world, city_limits):
    first = clean_leg(city_world, city_limits)
    ob = crossing_intruder(first)
    rep = check(first.sample(0.02), [MovingClearance([ob], city_limits.body_radius + city_limits.safety_distance)])
    assert rep["moving_clearance"].worst < 0.0  # inside the intruder's safety sphere


def test_with_replanning_the_clearance_holds_at_every_sample(intruder_run):
    tr, ours = intruder_run.trajectory, intruder_run.ours
    assert tr.report.ok, tr.report
    assert ours["replans_kept"] >= 1 and ours["without_replanning_clearance_m"] < 0
    # an independent dense check against the intruder's true motion
    ob = crossing_intruder(clean_leg(intruder_run.world, intruder_run.limits))
    t = np.linspace(0, tr.duration, 40001)
    d = np.linalg.norm(tr.position(t) - ob.position(t), axis=1) - ob.radius
    assert d.min() >= intruder_run.limits.body_radius + intruder_run.limits.safety_distance


def test_each_splice_is_continuous_in_position_velocity_and_acceleration(intruder_run):
    tr = intruder_run.trajectory
    kept = [e for e in intruder_run.ours["events"] if e["accepted"]]
    assert kept
    for e in kept:
        ts = e["t_splice"]
        k = int(np.argmin(np.abs(tr.knots - ts)))
        assert tr.knots[k] == pytest.approx(ts, abs=1e-9)  # the splice is a knot
        for d in range(3):  # across the knot: the old plan's last piece and the new plan's first
            a = tr.evaluate([ts - 1e-7], d)[0]
            b = tr.evaluate([ts + 1e-7], d)[0]
            assert np.allclose(a, b, atol=1e-4), (d, a, b)
        assert e["planning_time_s"] > 0


def test_with_only_a_sensor_the_darting_intruder_is_reported_not_hidden(intruder_run):
    # what a constant-velocity prediction cannot see coming: the intruder waits, then darts
    # across; whatever replans it keeps, the flight is reported as violated, with its clearance
    so = intruder_run.ours["sensor_only"]
    assert so["status"] == "violated" and so["clearance_m"] < 0
    assert so["replans"] >= 1 and so["first_seen_s"] is not None  # it saw the intruder and tried


@pytest.mark.parametrize("seed", [3, 4, 5, 11])
def test_noisy_fixes_give_a_trajectory_in_the_clean_corridor_under_every_bound(city_world, city_limits, seed):
    sc = noisy_points(city_world, city_limits, seed=seed)
    tr = sc.trajectory
    assert tr.report.ok, tr.report
    assert tr.report["curvature"].worst <= city_limits.kappa_max
    assert np.allclose(tr.position([tr.duration])[0], city_world.points["D1"], atol=1e-6)  # it gets there
    # inside the clean path's corridor at every dense sample (the union of its boxes)
    clean = clean_leg(city_world, city_limits)
    cor = build_corridor(city_world.grid.inflate(city_limits.inflation_radius), clean.route.path, city_limits.z_band)
    p = tr.sample(0.01)["p"]
    inside = np.zeros(len(p), bool)
    for b in cor.boxes:
        inside |= np.all((p >= b[:3] - 1e-6) & (p <= b[3:] + 1e-6), axis=1)
    assert inside.all()


@pytest.mark.parametrize("seed", [1, 6, 8])
def test_the_gust_recovery_starts_in_the_displaced_moving_state_and_holds_every_bound(city_world, city_limits, seed):
    sc = wind_gust(city_world, city_limits, seed=seed)
    tr = sc.trajectory
    assert tr.report.ok, tr.report
    assert np.allclose(tr.position([0.0])[0], sc.series["measured"], atol=1e-6)
    assert np.linalg.norm(tr.velocity([0.0])[0]) > 1.0  # moving, not from rest
    assert sc.ours["a_lat_max_g"] <= city_limits.a_lat_max / 9.80665 + 1e-9
    assert np.allclose(tr.position([tr.duration])[0], city_world.points["D1"], atol=1e-6)


@pytest.mark.parametrize("kw, field", [({"goal": [0, 0]}, "goal"), ({"goal": "D1"}, "goal"), ({"obstacles": [3]}, "obstacles"),
                                       ({"period_s": True}, "period_s"), ({"dt_check": 0.0}, "dt_check"),
                                       ({"prediction": "psychic"}, "prediction")])
def test_receding_horizon_names_a_bad_argument(city_world, kw, field):
    from trajopt.replan import receding_horizon

    tr = optimize(np.array([[100, 100, 25.0], [100, 300, 25.0]]), Limits(h_min=10, h_max=95))
    args = dict(traj=tr, world=city_world, goal=[100, 300, 25.0], limits=None,
                obstacles=[MovingObstacle(5.0, [0.0], [[0, 0, 50]])])
    args.update(kw)
    with pytest.raises(InputError) as e:
        receding_horizon(**args)
    assert str(e.value).startswith(field)


@pytest.mark.parametrize("args", [["--scenarios", ","], ["--scenarios", "storm"], ["--seed", "-1"], ["--seed", "2.5"]])
def test_the_robustness_command_refuses_bad_arguments_and_writes_nothing(tmp_path, capsys, args):
    from trajopt.robustness import main

    code = main(["--out", str(tmp_path / "rob"), *args])
    assert code == 2 and not (tmp_path / "rob").exists()
    assert capsys.readouterr().err.strip()


def test_the_robustness_command_without_figures_names_none(tmp_path, capsys):
    from trajopt.robustness import main

    assert main(["--out", str(tmp_path / "rob"), "--scenarios", "wind_gust", "--no-figures"]) == 0
    text = (tmp_path / "rob" / "summary.md").read_text()
    assert "figure.png" not in text and (tmp_path / "rob" / "wind_gust" / "trajectory.json").exists()
    doc = json.loads((tmp_path / "rob" / "wind_gust" / "trajectory.json").read_text())
    assert {"samples", "constraints", "limits"} <= set(doc) and doc["constraints"]["speed"]["ok"]
