"""The NLP stage (CasADi + IPOPT): where the QP's curve breaks curvature or the climb angle,
the NLP warm-started from it meets them on dense samples."""

import numpy as np

from constraints import ClimbAngle, Curvature, LateralAcceleration, Limits, check
from trajopt.optim.minsnap import allocate_times
from trajopt.optim.qp import qp
from trajopt.optim.nlp import nlp

LIM = Limits(h_min=0.5, h_max=20.0)
CONS = [Curvature(LIM.kappa_max), ClimbAngle(LIM.gamma_max), LateralAcceleration(LIM.a_lat_max)]


def test_nlp_rounds_a_corner_the_qp_takes_too_tight():
    w = np.array([[0, 0, 2.0], [20, 0, 2.0], [20, 20, 2.0]])
    half = 0.6  # a narrow L-shaped corridor, the corner waypoint fixed
    boxes = np.array([[-half, -half, 1, 20 + half, half, 3.0], [20 - half, -half, 1, 20 + half, 20 + half, 3.0]])
    T = allocate_times(w, 5, 2.5) * 1.5
    tq, rq = qp(w, T, boxes=boxes, z_band=(0.5, 20), pass_waypoints=True)
    assert "curvature" in check(tq.sample(0.005), CONS).failed()
    tn, rn = nlp(w, T, LIM, boxes=boxes, z_band=(0.5, 20), x0=rq.x, pass_waypoints=True)
    assert tn is not None, rn
    s = tn.sample(0.002)
    assert check(s, CONS).ok
    assert np.allclose(tn.position(tn.knots), w, atol=1e-5)  # still through the waypoints
    lo, hi = boxes[:, :3], boxes[:, 3:]
    seg = np.clip(np.searchsorted(tn.knots, s["t"], side="right") - 1, 0, 1)
    assert ((s["p"] >= lo[seg] - 1e-6) & (s["p"] <= hi[seg] + 1e-6)).all()  # and inside the corridor


def test_nlp_meets_the_exact_climb_angle_the_qp_without_its_approximation_breaks():
    w = np.array([[0, 0, 1.0], [20, 0, 1.0], [50, 0, 9.0], [70, 0, 9.0]])  # 14.9 deg on average
    T = allocate_times(w, 5, 2.5)
    tq, rq = qp(w, T, z_band=(0.5, 20), pass_waypoints=True)
    assert "climb_angle" in check(tq.sample(0.005), CONS).failed()
    tn, rn = nlp(w, T, LIM, z_band=(0.5, 20), x0=rq.x, pass_waypoints=True)
    assert tn is not None and rn.ok and rn.detail == "Solve_Succeeded"
    assert check(tn.sample(0.002), CONS).ok


def test_optimize_with_method_nlp_and_auto():
    from trajopt import optimize

    w = np.array([[0, 0, 1.0], [20, 0, 1.0], [50, 0, 9.0], [70, 0, 9.0]])
    for method in ("nlp", "auto"):
        tr = optimize(w, LIM, method=method)
        assert tr.report.ok
        # "auto" needs no NLP here: the QP's inner approximation already keeps the climb
        assert tr.method == ("nlp" if method == "nlp" else "qp"), tr.method
        s = tr.sample(0.004)
        assert check(s, CONS).ok


def test_an_impossible_nlp_is_a_status():
    w = np.array([[0, 0, 2.0], [20, 0, 2.0], [20, 20, 2.0]])
    half = 0.05  # no room at all for a 2 m radius
    boxes = np.array([[-half, -half, 1, 20 + half, half, 3.0], [20 - half, -half, 1, 20 + half, 20 + half, 3.0]])
    T = allocate_times(w, 5, 2.5)
    tq, rq = qp(w, T, boxes=boxes, z_band=(0.5, 20), pass_waypoints=True)
    tn, rn = nlp(w, T, LIM, boxes=boxes, z_band=(0.5, 20), x0=rq.x, pass_waypoints=True)
    assert tn is None and rn.status
