"""The delivery mission: warehouse -> exit -> ascent -> D1 ... D6 -> back, checked on dense samples
against the world's real boxes, the points it must visit and the continuity of the joined
trajectory (issue 5's "Done when")."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from constraints import Limits, check, from_limits
from trajopt.mission import MissionOptions, plan_mission, summary
from trajopt.timing.stretch import BETWEEN_SAMPLES
from trajopt.trajectory import falling_factorial
from trajopt.worlds import DELIVERY_POINTS, WAREHOUSE_START

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow  # the whole delivery mission, planned once per module


@pytest.fixture(scope="module")
def world(delivery_world):
    return delivery_world


@pytest.fixture(scope="module")
def mission(world):
    return plan_mission(world)


def _brute_clearance(p, boxes):
    best = np.full(len(p), np.inf)
    for k in range(0, len(p), 2000):
        q = p[k:k + 2000, None, :]
        d = np.maximum(np.maximum(boxes[None, :, :3] - q, q - boxes[None, :, 3:]), 0.0)
        best[k:k + 2000] = np.linalg.norm(d, axis=2).min(axis=1)
    return best


def test_keeps_the_safety_distance_from_every_box_indoors_and_out(mission, world):
    lim = Limits()
    s = mission.trajectory.sample(0.01)
    d = _brute_clearance(s["p"], np.asarray(world.boxes, float))
    assert d.min() >= lim.body_radius + lim.safety_distance - 1e-9
    indoor = (s["p"][:, 0] < 100) & (s["p"][:, 1] < 100) & (s["p"][:, 2] < 5)
    assert indoor.sum() > 1000 and (~indoor).sum() > 1000  # both domains were flown


def test_visits_the_deliveries_in_order_and_returns_to_the_start(mission):
    tr = mission.trajectory
    s = tr.sample(0.01)
    first, closest = [], []
    for d in DELIVERY_POINTS:
        near = np.flatnonzero(np.linalg.norm(s["p"] - d, axis=1) <= 0.5)
        assert len(near), f"never within 0.5 m of {d}"
        first.append(s["t"][near[0]])
        k = near[np.argmin(np.linalg.norm(s["p"][near] - d, axis=1))]
        closest.append(s["t"][k])
        assert np.linalg.norm(s["v"][k]) < 0.05  # a stop: the parcel is released there
    assert np.all(np.diff(first) > 0)
    assert np.allclose(tr.position([0.0])[0], WAREHOUSE_START) and np.allclose(tr.position([tr.duration])[0], WAREHOUSE_START)
    arrive = [mission.arrivals[f"D{i}"][0] for i in range(1, 7)]
    assert np.all(np.diff(arrive) > 0) and np.allclose(arrive, closest, atol=0.02)
    assert np.allclose(mission.arrivals["start"], [0.0, tr.duration])


def test_every_bound_holds_on_dense_samples(mission):
    tr = mission.trajectory
    assert mission.status == "success" and mission.report.ok, mission.report
    # independently of the planner's own check: finer samples, the same bounds
    cons = from_limits(mission.limits, boxes=None, climb_exempt=mission.columns)
    rep = check(tr.sample(0.005), cons)
    failed = [n for n in rep.failed() if not n.startswith("altitude")]
    assert not failed, rep
    # the column is exempt from the climb angle only: its own vertical bounds hold there
    assert rep["ascent_speed"].ok and rep["ascent_acceleration"].ok
    assert len(mission.columns) == 2
    # the exempt windows are exactly the ascent (transition -> take-off) and the descent
    # (take-off -> transition), and the flight stays in the column's box while in them
    (up0, up1), (down0, down1) = mission.columns
    assert np.isclose(up0, mission.arrivals["transition"][0]) and np.isclose(up1, mission.arrivals["takeoff"][0])
    assert np.isclose(down0, mission.arrivals["takeoff"][1]) and np.isclose(down1, mission.arrivals["transition"][1])
    margin = mission.options.boundary_margin
    for a, b in mission.columns:
        p = tr.position(np.linspace(a, b, 2001))
        assert np.abs(p[:, :2] - [100.0, 100.0]).max() <= margin + 1e-9
        assert p[:, 2].min() >= 5.0 - margin - 1e-9 and p[:, 2].max() <= 25.0 + margin + 1e-9
    assert sum(b - a for a, b in mission.columns) < 0.1 * tr.duration
    # outside the columns the climb angle holds; inside, the flight really is steep
    s = tr.sample(0.01)
    vh = np.hypot(s["v"][:, 0], s["v"][:, 1])
    steep = np.arctan2(np.abs(s["v"][:, 2]), vh) > mission.limits.gamma_max + 1e-6
    fast = np.linalg.norm(s["v"], axis=1) >= 0.5
    inside = np.zeros(len(s["t"]), bool)
    for a, b in mission.columns:
        inside |= (s["t"] >= a) & (s["t"] <= b)
    assert not (steep & fast & ~inside).any()
    assert (steep & fast & inside).any()


def test_the_mission_report_is_the_joined_trajectory_checked_once(mission):
    # the report is merged from the flights' own checks (each on its own dense samples); a
    # single check of the joined trajectory, on samples of another phase, finds the same, its
    # worst values to within what the stretch allows for a peak between samples
    tr = mission.trajectory
    i = np.clip(np.searchsorted([w.t_start for w in mission.altitude_bands], tr.knots[:-1], side="right") - 1, 0, None)
    bands = np.array([[mission.altitude_bands[k].low, mission.altitude_bands[k].high] for k in i])
    cons = from_limits(mission.limits, boxes=mission.obstacles, corridor=tr.corridor, knots=tr.knots,
                       climb_exempt=mission.columns, bands=bands)
    once = check(tr.sample_with_knots(0.02), cons)
    assert list(once) == list(mission.report)
    for name, c in once.items():
        got = mission.report[name]
        assert got.ok == c.ok, (name, got, c)
        assert got.worst == pytest.approx(c.worst, rel=BETWEEN_SAMPLES, abs=1e-6), name


def test_altitude_bands_of_each_domain(mission):
    s = mission.trajectory.sample(0.01)
    p = s["p"]
    indoor = (p[:, 0] < 88) & (p[:, 1] < 88)  # under the roof
    assert p[indoor, 2].min() >= 0.5 - 1e-9 and p[indoor, 2].max() <= 4.5 + 1e-9
    far = (p[:, 0] > 130) | (p[:, 1] > 130)  # well away from the warehouse
    assert p[far, 2].min() >= 10.0 - 1e-9 and p[far, 2].max() <= 95.0 + 1e-9
    # in between (the exit bay and the column) the boundary's band: indoor floor to outdoor ceiling
    assert p[:, 2].min() >= 0.5 - 1e-9 and p[:, 2].max() <= 95.0 + 1e-9
    assert mission.report["altitude_min"].ok and mission.report["altitude_max"].ok
    # the bands over time, as the output lists them, hold on the samples on their own
    windows = summary(mission)["altitude_bands"]
    assert windows[0]["t_start"] == 0 and np.isclose(windows[-1]["t_end"], mission.trajectory.duration)
    assert {(w["low"], w["high"]) for w in windows} == {(0.5, 4.5), (0.5, 95.0), (10.0, 95.0)}
    t = s["t"]
    for w in windows:
        m = (t >= w["t_start"]) & (t <= w["t_end"])
        assert p[m, 2].min() >= w["low"] - 1e-9 and p[m, 2].max() <= w["high"] + 1e-9


def test_position_velocity_acceleration_are_continuous_at_every_knot(mission):
    tr = mission.trajectory
    c, T = tr.coeffs, tr.durations
    for d in range(3):
        k = np.arange(d, 8)
        w = np.array([falling_factorial(j, d) for j in k])
        left = (c[:-1, :, d:] * w).sum(axis=2) / T[:-1, None] ** d  # end of segment i - 1
        right = c[1:, :, d] * math.factorial(d) / T[1:, None] ** d  # start of segment i
        scale = max(1.0, float(np.abs(left).max()))
        assert np.abs(left - right).max() <= 1e-6 * scale, f"derivative {d} jumps"
    # the indoor-boundary junctions lie inside a flight (the exit bay is flown through without a
    # stop); the boundary-outdoor ones are the top of a vertical column, where the drone is at rest
    names = [j.between for j in mission.junctions]
    assert names == ["indoor -> boundary", "boundary -> outdoor", "outdoor -> boundary", "boundary -> indoor"]
    speeds = [np.linalg.norm(tr.velocity([j.t])[0]) for j in mission.junctions]
    assert speeds[0] > 0.1 and speeds[3] > 0.1 and speeds[1] < 1e-6 and speeds[2] < 1e-6


def test_the_columns_are_vertical(mission):
    # the ascent and descent start and end at rest and fly straight up and down the column's axis
    tr = mission.trajectory
    axis = mission.points["start"] * 0 + [100.0, 100.0, 0.0]
    drift = 0.0
    for a, b in mission.columns:
        p = tr.position(np.linspace(a, b, 4001))
        drift = max(drift, float(np.abs(p[:, :2] - axis[:2]).max()))
        assert np.linalg.norm(tr.velocity([a])[0]) < 1e-9 and np.linalg.norm(tr.velocity([b])[0]) < 1e-9
        assert abs(p[-1, 2] - p[0, 2]) == pytest.approx(20.0)
    assert drift <= 0.5 and drift < 1e-6  # the bound, and what a straight rest-to-rest min snap gives
    assert summary(mission)["column_drift_m"] == pytest.approx(drift, abs=1e-9)


def test_curvature_is_held_by_the_curve_not_by_crawling(mission):
    # the paper's curvature bound (Eq. 39) wherever the drone moves at the judging speed or more,
    # and walking pace only near the stops (the target: under 2 s in mid-air)
    from constraints.kinematics import JUDGING_SPEED
    from trajopt.metrics import slow_in_mid_air_s

    tr = mission.trajectory
    s = tr.sample(0.01)
    v, a = s["v"], s["a"]
    speed = np.linalg.norm(v, axis=1)
    moving = speed >= JUDGING_SPEED
    kappa = np.linalg.norm(np.cross(v[moving], a[moving]), axis=1) / speed[moving] ** 3
    assert kappa.max() <= 1.0 / mission.limits.r_min + 1e-9
    stops = np.array(list(mission.points.values()) + [tr.position([t])[0] for col in mission.columns for t in col])
    assert slow_in_mid_air_s(s, 0.01, stops) < 2.0
    # the indoor goal ends the indoor leg's search; the flight rounds the turn into the exit
    # near it, at the knot between the two pieces (in both of their boxes)
    t_goal = mission.arrivals["indoor_goal"][0]
    assert t_goal == pytest.approx(next(j.t for j in mission.junctions if j.between == "indoor -> boundary"))


def test_the_city_flights_never_idle_at_walking_pace(mission):
    # in the city the curve is smooth enough to be flown above the judging speed everywhere but
    # at the stops (the pieces of a long street keep their stretch of its box: their free knots
    # once bunched up in one, a near-stop flown at walking pace, 19 s over three flights)
    from trajopt.metrics import slow_in_mid_air_s

    city = [(f, t) for f, t in zip(mission.flights, mission.flight_trajectories)
            if f.name.startswith(("takeoff", "D")) and "transition" not in f.name]
    assert len(city) == 7
    for f, traj in city:
        s = traj.sample(0.05)
        ends = traj.position([0.0, traj.duration])
        assert slow_in_mid_air_s(s, 0.05, ends) == 0.0, f.name


def test_the_way_back_indoors_is_the_way_out_reversed(mission):
    """The return indoor leg is the outbound leg reversed (no search of its own): its path is
    the outbound's in reverse order, and no states were expanded for it."""
    legs = {leg.name: leg for leg in mission.legs}
    out, back = legs["start -> indoor_goal"], legs["indoor_goal -> start"]
    assert out.nodes_expanded > 0 and back.nodes_expanded == 0
    assert np.array_equal(back.path, out.path[::-1])


def test_the_way_back_is_the_way_out_flown_backwards(mission, world):
    """The descent and the way back indoors mirror the ascent and the way out: each is the other
    flight's trajectory reversed (positions equal at mirrored times, velocities opposite), and
    its own optimisation (the oracle: the QP and the retiming run on the mirrored problem,
    which are symmetric under time reversal) flies it in the same time to within 1e-4."""
    import trajopt.mission.plan as plan
    from constraints import Limits

    flights = {f.name: (f, t) for f, t in zip(mission.flights, mission.flight_trajectories)}
    m = plan.validate(world, Limits(), MissionOptions(), None)
    indoor_back = plan.search_legs(m, None)[2]
    _, _, descent, entry = plan.boundary_pieces(m)
    for there, back, pieces in [("start -> transition", "transition -> start", [entry, *indoor_back]),
                                ("transition -> takeoff", "takeoff -> transition", [descent])]:
        (_, a), (_, b) = flights[there], flights[back]
        assert b.info.get("mirror_of") == there and b.report.ok
        t = np.linspace(0.0, a.duration, 4001)
        assert b.duration == pytest.approx(a.duration, rel=1e-12)
        assert np.abs(b.position(a.duration - t) - a.position(t)).max() < 1e-9
        assert np.abs(b.velocity(a.duration - t) + a.velocity(t)).max() < 1e-9
        own = plan.fly(m, pieces, 0.02, "qp").trajectory
        assert "mirror_of" not in own.info and own.report.ok
        assert own.duration == pytest.approx(b.duration, rel=1e-4), back
        assert np.abs(own.position(own.knots[own.knot_map]) - b.position(b.knots[b.knot_map])).max() < 0.05


def test_the_whole_mission_is_within_range(mission):
    L = mission.trajectory.length()
    assert L <= Limits().range_max
    assert mission.report["range"].ok and abs(mission.report["range"].worst - L) < 0.01 * L


def test_summary_has_the_papers_parts(mission):
    doc = summary(mission)
    assert set(doc["parts"]) == {"indoor", "outdoor", "overall", "whole mission"}
    assert doc["parts"]["indoor"]["L"] > 130 and doc["parts"]["outdoor"]["L"] > 6000
    assert doc["paper_hybrid"]["overall"]["L"] == 6770.94
    # the paper's overall is indoor + outdoor; ours adds the exit (8.12 m) and the 20 m ascent
    parts = doc["parts"]
    exit_m = float(np.linalg.norm(np.array([100.0, 100.0, 5.0]) - [95.0, 95.0, 1.0]))
    assert np.isclose(parts["overall"]["L"], parts["indoor"]["L"] + exit_m + 20.0 + parts["outdoor"]["L"])
    assert parts["whole mission"]["L"] > parts["overall"]["L"] + parts["indoor"]["L"]  # and back again
    json.dumps(doc)  # plain data


def test_hover_and_a_shorter_route(world):
    m = plan_mission(world, options=MissionOptions(route=("D1",), hover_s=3.0))
    t_arrive = m.arrivals["D1"][0]
    p = m.trajectory.position(np.linspace(t_arrive, t_arrive + 3.0, 31))
    assert np.allclose(p, DELIVERY_POINTS[0], atol=1e-9)
    assert m.report.ok
    # start -> transition, the ascent, take-off -> D1, D1 -> take-off, the descent, transition -> start
    assert len(m.flights) == 6
    hovers = [k for k in range(len(m.trajectory.durations)) if m.trajectory.coeffs[k, :, 1:].any() == 0]
    assert len(hovers) == 1  # the hover is at the delivery point, not at the columns' ends


def test_bad_options_name_the_field(world):
    with pytest.raises(ValueError, match="mission.route"):
        plan_mission(world, options=MissionOptions(route=("D9",)))
    with pytest.raises(ValueError, match="mission.hover_s"):
        MissionOptions(hover_s=-1)
    with pytest.raises(ValueError, match="mission.hover_s"):
        MissionOptions(hover_s=2, stop_at_deliveries=False)
    with pytest.raises(ValueError, match="mission.outdoor_band"):
        MissionOptions(outdoor_band=(50, 20))
    with pytest.raises(ValueError, match="mission.vertical_columns"):
        MissionOptions(vertical_columns="yes")
    with pytest.raises(ValueError, match="mission.colour"):
        MissionOptions.from_dict({"colour": "red"})


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "trajopt.solve", *args], cwd=cwd, capture_output=True, text=True)


def test_cli_plans_the_delivery_example(tmp_path):
    out = tmp_path / "d.json"
    r = _cli("examples/delivery.json", "-o", str(out), "--dt", "0.1")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert doc["status"] == "success" and all(v["ok"] for v in doc["constraints"].values())
    assert doc["waypoints"][0] == list(WAREHOUSE_START) and len(doc["waypoints"]) == 8
    t, p, v = (np.array(doc["samples"][k]) for k in ("t", "p", "v"))
    assert np.allclose(np.diff(t)[:-1], 0.1)
    # positions follow from velocities (trapezoid rule over 0.1 s)
    assert np.abs(p[1:] - p[:-1] - 0.5 * (v[1:] + v[:-1]) * np.diff(t)[:, None]).max() < 0.01
    assert doc["mission"]["climb_exempt"] and doc["world"]["name"] == "delivery"


def test_cli_mission_input_errors(tmp_path):
    cases = [
        ({"world": "delivery", "mission": {"route": ["D1", "nowhere"]}}, "mission.route"),
        ({"world": "delivery", "limits": {"h_max": 50}}, "limits.h_max"),
        ({"world": "city", "waypoints": [[100, 100, 25], [43.5, 849.5, 30]], "mission": {}}, "mission"),
        ({"world": "delivery", "mission": {"hover_s": "long"}}, "mission.hover_s"),
    ]
    for task, field in cases:
        f = tmp_path / "t.json"
        f.write_text(json.dumps(task))
        out = tmp_path / "o.json"
        r = _cli(str(f), "-o", str(out))
        assert r.returncode == 2, (task, r.stderr)
        assert r.stderr.startswith("error: ") and field in r.stderr and r.stderr.count("\n") == 1
        assert not out.exists()


def test_fly_through_without_stops(world):
    m = plan_mission(world, options=MissionOptions(route=("D1", "D2"), stop_at_deliveries=False, vertical_columns=False))
    assert len(m.flights) == 1 and m.report.ok
    # without the stops the columns are flown at speed, inside the column's box
    for a, b in m.columns:
        p = m.trajectory.position(np.linspace(a, b, 1001))
        assert np.abs(p[:, :2] - [100.0, 100.0]).max() <= m.options.boundary_margin + 1e-9
    t = m.arrivals["D1"][0]
    assert np.allclose(m.trajectory.position([t])[0], DELIVERY_POINTS[0], atol=1e-6)
    assert np.linalg.norm(m.trajectory.velocity([t])[0]) > 1.0  # flown through, not stopped at


def test_vertical_columns_without_stops_at_the_deliveries(world):
    # the outdoor loop is one flight (take-off -> D1 -> D2 -> take-off), the columns stay vertical
    m = plan_mission(world, options=MissionOptions(route=("D1", "D2"), stop_at_deliveries=False))
    assert [f.name for f in m.flights] == ["start -> transition", "transition -> takeoff", "takeoff -> takeoff",
                                           "takeoff -> transition", "transition -> start"]
    assert m.report.ok and np.linalg.norm(m.trajectory.velocity([m.arrivals["D1"][0]])[0]) > 1.0
    for a, b in m.columns:
        p = m.trajectory.position(np.linspace(a, b, 501))
        assert np.abs(p[:, :2] - [100.0, 100.0]).max() < 1e-6


def test_cli_waypoints_are_the_delivery_points(tmp_path, delivery_world):
    task = tmp_path / "t.json"
    out = tmp_path / "o.json"
    task.write_text(json.dumps({"world": "delivery", "waypoints": [[53.5, 859.5, 30.0]]}))
    r = _cli(str(task), "-o", str(out), "--dt", "0.5")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert doc["waypoints"] == [list(WAREHOUSE_START), [53.5, 859.5, 30.0], list(WAREHOUSE_START)]
    assert "waypoints[0]" in doc["mission"]["arrivals"]
    # a delivery point inside a building cannot be flown to: exit 3, one line, no file
    out.unlink()
    w = delivery_world
    boxes = w.domain("outdoor").boxes
    inside = next(b for b in boxes if b[5] > 12.0)  # a building taller than the band's floor + 2 m
    centre = [float((inside[0] + inside[3]) / 2) + 1.0, float((inside[1] + inside[4]) / 2) + 1.0, 11.0]
    task.write_text(json.dumps({"world": "delivery", "waypoints": [centre]}))
    r = _cli(str(task), "-o", str(out))
    assert r.returncode == 3, r.stderr
    assert "inside an obstacle" in r.stderr and r.stderr.count("\n") == 1 and not out.exists()


def test_render_delivery_writes_the_results(tmp_path):
    from trajopt.io.render import render_delivery

    task = tmp_path / "task.json"
    task.write_text(json.dumps({"world": "delivery", "mission": {"route": ["D1"]}}))
    written, short = render_delivery(task, tmp_path / "out", dt=0.5, cold=False)
    names = {p.name for p in written}
    assert {"trajectory.json", "trajectory.csv", "overview_3d.png", "top.png", "indoor.png", "exit_3d.png",
            "profiles.png", "summary.md"} <= names
    text = (tmp_path / "out" / "summary.md").read_text()
    assert "paper (hybrid, Table 5)" in text and "planning time" in short
    doc = json.loads((tmp_path / "out" / "trajectory.json").read_text())
    assert doc["mission"]["planning_time_cold_s"] > 0 and doc["planning_time_s"] > 0
    # the stage split of a plan with the flights in line adds up to its planning time
    # the default way of flying the flights and the other one, each with its stage split; the
    # one in line adds up to plan_mission's own time
    from trajopt.mission import plan as mission_plan

    modes = doc["mission"]["flights_modes"]
    assert len(modes) == 2 and modes[0]["flights_on_a_thread"] == doc["mission"]["flights_on_a_thread"]
    for mode in modes:
        if not mode["flights_on_a_thread"]:
            stages = mode["stages_s"]
            assert sum(v for k, v in stages.items() if k != "flights_s") == pytest.approx(mode["plan_mission_s"])
        assert mode["plan_mission_s"] <= mode["planning_time_s"]
    assert "with the flights in line after the search" in text
    threaded = sum(m["flights_on_a_thread"] for m in modes)
    assert ("on a thread beside the search" in text) == bool(threaded)
    assert text.count(") (s): inflate 0.") == 2 and "{" not in text  # the stage splits written out
    assert mission_plan.FLIGHTS_ON_A_THREAD is False  # put back


def test_the_mission_flies_a_sampling_planners_legs(delivery_world):
    pytest.importorskip("ompl")
    m = plan_mission(delivery_world, planner={"algorithm": "rrt_star", "iterations": 1500, "seed": 0})
    assert m.report.ok, m.report
    assert all(leg.search_s >= 0 for leg in m.legs) and {leg.kind.value for leg in m.legs} >= {"indoor", "outdoor"}


def test_a_flight_below_its_own_band_fails_the_mission_whatever_the_others_margins():
    # each flight checks its domains' bands against its own baseline; the mission compares the
    # margins on its own: 0.2 m under the outdoor floor is not hidden by an indoor flight that
    # keeps 3 mm above the indoor floor
    from constraints import Altitude, Report
    from trajopt.mission.plan import mission_report

    t = np.linspace(0.0, 1.0, 11)
    indoor = Altitude(None, None, [[0.5, 4.5]], [0.0, 1.0]).check({"t": t, "p": np.column_stack([t, t, 0.503 + t])})
    outdoor = Altitude(None, None, [[10.0, 95.0]], [0.0, 1.0]).check({"t": t, "p": np.column_stack([t, t, 9.8 + t])})
    mission = Altitude(None, None, [[0.5, 4.5], [10.0, 95.0]], [0.0, 1.0, 2.0])
    rep = mission_report([Report(), Report()], [indoor, outdoor], [0.0, 1.0], [mission])
    low = rep["altitude_min"]
    assert not low.ok and low.worst == pytest.approx(0.5 - 0.2) and low.at_t == pytest.approx(1.0)
    # the same as one check of the joined samples (the first flight's last one, at the knot,
    # belongs to the second's segment there)
    joined = mission.check({"t": np.r_[t[:-1], 1.0 + t], "p": np.vstack([np.column_stack([t, t, 0.503 + t])[:-1],
                                                                           np.column_stack([t, t, 9.8 + t])])})
    assert joined[0].name == "altitude_min" and joined[0].worst == pytest.approx(low.worst)
