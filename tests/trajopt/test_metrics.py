"""Paper metrics (section 3.3) against hand-computed polylines and tables."""

import math

import numpy as np
import pytest

from trajopt.metrics import PAPER_WEIGHTS, composite_score, path_metrics, payload_metrics, turning_angles


def test_straight_line_and_collinear_points_are_not_turns():
    m = path_metrics([[0, 0, 0], [1, 0, 0], [2, 0, 0], [5, 0, 0]])
    assert m == {"L": 5.0, "N": 4, "S": 1.0, "C": 0, "A": 0.0}
    assert path_metrics([[0, 0, 0], [3, 4, 0]]) == {"L": 5.0, "N": 2, "S": 1.0, "C": 0, "A": 0.0}


def test_right_angle_and_45_degree_turns_by_hand():
    # (0,0) -> (1,0) -> (1,1) -> (2,2): turns of 90 and 45 degrees
    m = path_metrics([[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 2, 0]])
    assert m["L"] == pytest.approx(2 + math.sqrt(2))
    assert m["N"] == 4
    assert m["C"] == 2
    assert m["A"] == pytest.approx(67.5)
    assert m["S"] == pytest.approx(1 - ((1 - 0) + (1 - math.cos(math.pi / 4))) / 2)


def test_small_turns_count_in_S_but_not_in_C_or_A():
    # a 3 degree kink: below the 5 degree threshold
    th = math.radians(3)
    m = path_metrics([[0, 0, 0], [1, 0, 0], [1 + math.cos(th), math.sin(th), 0]])
    assert m["C"] == 0 and m["A"] == 0.0
    assert m["S"] == pytest.approx(math.cos(th))


def test_3d_turn_and_duplicates():
    # climb then level: turn of 45 degrees in the vertical plane; the duplicate point is dropped
    pts = [[0, 0, 0], [1, 0, 1], [1, 0, 1], [2, 0, 1]]
    assert np.degrees(turning_angles(pts)) == pytest.approx([45.0])
    m = path_metrics(pts)
    assert m["N"] == 4 and m["C"] == 1 and m["A"] == pytest.approx(45.0)
    assert m["L"] == pytest.approx(1 + math.sqrt(2))


def test_u_turn_is_180_degrees():
    assert np.degrees(turning_angles([[0, 0, 0], [1, 0, 0], [0, 0, 0]])) == pytest.approx([180.0])


def test_staircase_like_the_paper_astar():
    # 8-connected staircase: every turn 45 degrees -> A = 45, as in Table 5's standard A*
    pts = np.array([[0, 0], [1, 1], [2, 1], [3, 2], [4, 2]], float)
    m = path_metrics(pts)
    assert m["C"] == 3 and m["A"] == pytest.approx(45.0)
    assert m["S"] == pytest.approx(1 - (1 - math.cos(math.pi / 4)))


@pytest.mark.parametrize(
    "pts, message",
    [
        ([[0, 0, 0]], "at least 2 points, got 1"),
        ([[0, 0, 0], [1, float("nan"), 0]], r"points\[1\] = .*finite"),
        ([[0, 0, 0, 0], [1, 1, 1, 1]], r"expected an \(M, 3\) array"),
        ([["a", "b", "c"], [1, 2, 3]], r"expected an \(M, 3\) array of numbers"),
    ],
)
def test_path_metrics_rejects_bad_input(pts, message):
    with pytest.raises(ValueError, match=message):
        path_metrics(pts)


def test_composite_score_against_a_hand_computed_table():
    rows = [
        {"L": 100, "N": 10, "T": 1.0, "S": 0.9, "C": 4, "A": 30},
        {"L": 120, "N": 30, "T": 3.0, "S": 0.8, "C": 2, "A": 50},
        {"L": 110, "N": 20, "T": 2.0, "S": 0.7, "C": 6, "A": 40},
    ]
    # min-max per metric (S aligned as 1 - S: 0.1, 0.2, 0.3)
    # row0: L0 N0 T0 S0 C.5 A0 -> 0.05*0.5 = 0.025
    # row1: L1 N1 T1 S.5 C0 A1 -> 0.30+0.15+0.10+0.125+0+0.15 = 0.825
    # row2: L.5 N.5 T.5 S1 C1 A.5 -> 0.15+0.075+0.05+0.25+0.05+0.075 = 0.65
    assert composite_score(rows) == pytest.approx([0.025, 0.825, 0.65])
    only_L = {k: 0.0 for k in PAPER_WEIGHTS} | {"L": 1.0}
    assert composite_score(rows, only_L) == pytest.approx([0.0, 1.0, 0.5])
    as_numpy = {k: np.float32(v) if k != "L" else np.float64(v) for k, v in PAPER_WEIGHTS.items()}
    as_numpy["L"] = 1.0 - sum(float(v) for k, v in as_numpy.items() if k != "L")
    assert composite_score(rows, as_numpy) == pytest.approx([0.025, 0.825, 0.65], abs=1e-6)


def test_composite_score_constant_metric_and_single_row():
    rows = [{"L": 5, "N": 3, "T": 1, "S": 1, "C": 0, "A": 0}, {"L": 5, "N": 3, "T": 2, "S": 1, "C": 0, "A": 0}]
    assert composite_score(rows) == pytest.approx([0.0, 0.10])
    assert composite_score(rows[:1]) == [0.0]


@pytest.mark.parametrize(
    "weights, message",
    [
        ({"L": 0.5, "N": 0.5, "T": 0, "S": 0, "C": 0, "A": 0.1}, "must sum to 1"),
        ({"L": 1.0}, "missing"),
        ({**PAPER_WEIGHTS, "X": 0.0}, "unknown"),
        ({**PAPER_WEIGHTS, "L": -0.1, "N": 0.55}, r"weights\['L'\]"),
        ({"L": 0, "N": 0, "T": 0, "S": 0, "C": True, "A": 0}, r"weights\['C'\] = True"),
    ],
)
def test_composite_score_checks_weights(weights, message):
    rows = [{"L": 1, "N": 1, "T": 1, "S": 1, "C": 1, "A": 1}]
    with pytest.raises(ValueError, match=message):
        composite_score(rows, weights)


def test_composite_score_checks_rows():
    with pytest.raises(ValueError, match="at least one row"):
        composite_score([])
    with pytest.raises(ValueError, match=r"rows\[0\]: missing metric 'T'"):
        composite_score([{"L": 1, "N": 1, "S": 1, "C": 1, "A": 1}])
    with pytest.raises(ValueError, match=r"rows\[1\]\['A'\] = nan"):
        composite_score([{"L": 1, "N": 1, "T": 1, "S": 1, "C": 1, "A": 1}, {"L": 1, "N": 1, "T": 1, "S": 1, "C": 1, "A": float("nan")}])


def test_payload_metrics_on_a_circle():
    # level circle of radius R at speed V: a_lat = V^2/R, heading rate V/R, curvature 1/R
    R, V = 10.0, 2.0
    t = np.linspace(0, 2 * np.pi * R / V, 400)
    w = V / R
    p = np.column_stack([R * np.cos(w * t), R * np.sin(w * t), np.full_like(t, 5.0)])
    v = np.column_stack([-R * w * np.sin(w * t), R * w * np.cos(w * t), np.zeros_like(t)])
    a = np.column_stack([-R * w**2 * np.cos(w * t), -R * w**2 * np.sin(w * t), np.zeros_like(t)])
    boxes = np.array([[-1, -1, 0, 1, 1, 100]])  # a pole in the middle
    m = payload_metrics({"t": t, "p": p, "v": v, "a": a}, boxes=boxes)
    assert m["a_lat_max"] == pytest.approx(V**2 / R)
    assert m["heading_rate_max"] == pytest.approx(V / R)
    assert m["curvature_max"] == pytest.approx(1 / R)
    assert m["swing_angle_max"] == pytest.approx(math.atan(V**2 / R / 9.80665))
    assert m["climb_angle_max"] == pytest.approx(0.0)
    assert m["speed_max"] == pytest.approx(V)
    assert m["clearance_min"] == pytest.approx(R - math.sqrt(2), abs=1e-3)  # nearest: the square's corner


def test_payload_metrics_on_a_straight_climb_and_at_rest():
    # climbing straight at 30 degrees, accelerating along the path: no lateral acceleration
    d = np.array([math.cos(math.radians(30)), 0, math.sin(math.radians(30))])
    t = np.linspace(0, 2, 50)
    p = np.outer(0.5 * t**2, d)
    v = np.outer(t, d)
    a = np.tile(d, (len(t), 1))
    m = payload_metrics({"p": p, "v": v, "a": a})
    assert m["a_lat_max"] == pytest.approx(0.0, abs=1e-12)
    assert m["climb_angle_max"] == pytest.approx(math.radians(30))
    assert m["clearance_min"] == math.inf
    # vertical ascent: climb angle 90 degrees, heading undefined (and not reported)
    up = {"p": np.zeros((3, 3)), "v": np.array([[0, 0, 0.0], [0, 0, 1.0], [0, 0, 2.0]]), "a": np.tile([0.3, 0.0, 1.0], (3, 1))}
    m = payload_metrics(up)
    assert m["climb_angle_max"] == pytest.approx(math.pi / 2)
    assert m["heading_rate_max"] == 0.0


def test_a_pull_up_is_lateral_acceleration_but_no_swing():
    # level flight at 4 m/s pulling up at 2 m/s^2: normal acceleration 2, no heading change
    samples = {"p": np.zeros((1, 3)), "v": np.array([[4.0, 0, 0]]), "a": np.array([[0, 0, 2.0]])}
    m = payload_metrics(samples)
    assert m["a_lat_max"] == pytest.approx(2.0)
    assert m["heading_rate_max"] == 0.0 and m["swing_angle_max"] == 0.0


def test_payload_metrics_rejects_bad_samples():
    with pytest.raises(ValueError, match="missing 'v'"):
        payload_metrics({"p": np.zeros((3, 3)), "a": np.zeros((3, 3))})
    with pytest.raises(ValueError, match=r"samples\['a'\]: has 2 rows"):
        payload_metrics({"p": np.zeros((3, 3)), "v": np.zeros((3, 3)), "a": np.zeros((2, 3))})
