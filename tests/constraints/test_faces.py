"""Every bound object has the faces it says it has, each with the one declared signature
(constraints.faces), and a face it lacks is not pretended."""

import inspect

import numpy as np
import pytest

from constraints import (
    Acceleration, Altitude, AscentAcceleration, AscentSpeed, CasadiFace, Checked, ClimbAngle, Clearance,
    CorridorContainment, Curvature, HeadingRate, InputTypeError, Jerk, LateralAcceleration, QPFace, QPIntervalFace,
    Range, Speed, ToppraFace,
)
from constraints.faces import Piece

BOUNDS = {
    "speed": Speed(5.0), "acceleration": Acceleration(2.5), "jerk": Jerk(10.0),
    "lateral_acceleration": LateralAcceleration(2.5), "heading_rate": HeadingRate(0.5), "curvature": Curvature(0.5),
    "climb_angle": ClimbAngle(0.5), "altitude": Altitude(0.5, 4.5), "ascent_speed": AscentSpeed(2.0, [(0, 1)]),
    "ascent_acceleration": AscentAcceleration(1.0, [(0, 1)]), "corridor": CorridorContainment(np.zeros((1, 6)), [0, 1]),
    "clearance": Clearance(np.zeros((1, 6)), 1.1), "range": Range(15000.0),
}
QP = {"altitude", "corridor", "climb_angle"}
QP_INTERVAL = {"altitude", "corridor"}  # rows in pairs: a box's two faces, the band's two ends
CASADI = {"lateral_acceleration", "curvature", "climb_angle"}
TOPPRA = {"speed", "acceleration", "lateral_acceleration", "heading_rate", "curvature", "ascent_speed",
          "ascent_acceleration"}
SIGNATURES = {"check": ["s"], "toppra": ["s_windows"], "qp_rows": ["piece"], "qp_interval_rows": ["piece"],
              "casadi": ["v", "a", "v_ref", "margin"]}


@pytest.mark.parametrize("name", sorted(BOUNDS))
def test_each_bound_has_its_faces_with_the_declared_signatures(name):
    bound = BOUNDS[name]
    assert isinstance(bound, Checked) and isinstance(bound.time_power, int)
    assert isinstance(bound, QPFace) == (name in QP)
    assert isinstance(bound, QPIntervalFace) == (name in QP_INTERVAL)
    assert isinstance(bound, CasadiFace) == (name in CASADI)
    for face, params in SIGNATURES.items():
        if hasattr(bound, face):
            assert list(inspect.signature(getattr(bound, face)).parameters) == params, (name, face)
    if isinstance(bound, ToppraFace):
        assert (bound.toppra() is not None) == (name in TOPPRA), name


def test_time_power_is_how_the_worst_value_scales_under_a_stretch():
    # a curve flown alpha times slower: speed / alpha, accelerations / alpha^2, jerk / alpha^3
    t = np.linspace(0, 1, 5)
    v, a, j = np.tile([3.0, 1, 0], (5, 1)), np.tile([0.5, 2, 0], (5, 1)), np.tile([1.0, 1, 1], (5, 1))
    s1 = {"t": t, "p": np.zeros((5, 3)), "v": v, "a": a, "j": j}
    alpha = 2.0
    s2 = {"t": alpha * t, "p": np.zeros((5, 3)), "v": v / alpha, "a": a / alpha**2, "j": j / alpha**3}
    for name in ("speed", "acceleration", "jerk", "lateral_acceleration", "heading_rate"):
        b = BOUNDS[name]
        w1, w2 = b.check(s1)[0].worst, b.check(s2)[0].worst
        assert w2 == pytest.approx(w1 / alpha**b.time_power), name


def test_the_qp_takes_only_bounds_with_a_qp_face():
    from trajopt.optim.qp import qp_matrices

    w = np.array([[0, 0, 1.0], [10, 0, 1.0]])
    with pytest.raises(InputTypeError, match=r"extra\[0\]: Speed has no qp_rows"):
        qp_matrices(w, [4.0], extra=[Speed(5.0)])
    assert qp_matrices(w, [4.0], extra=[Altitude(0.5, 4.5)])[4] is not None
    assert isinstance(Piece(0, np.eye(8), np.eye(7, 8), None), Piece)


def test_the_climb_rows_follow_the_bound_and_the_piece():
    # the rows' template is kept between pieces of one QP; the bound and the direction are not
    import math

    V = np.random.default_rng(0).normal(size=(7, 8))  # the velocity control points' map (any)
    M = np.eye(8)
    c = ClimbAngle(math.radians(17.0))
    R0, h0 = c.qp_rows(Piece(0, M, V, np.array([1.0, 0.0])))
    c.limit = 0.6
    R1, _ = c.qp_rows(Piece(1, M, V, np.array([0.0, 1.0])))
    assert np.allclose(R0[:, 0], -math.tan(math.radians(17.0)) * np.vstack([V, V])) and not R0[:, 1].any()
    assert np.allclose(R1[:, 1], -math.tan(0.6) * np.vstack([V, V])) and not R1[:, 0].any()
    assert np.array_equal(R0[:, 2], np.vstack([V, -V])) and not h0.any()



@pytest.mark.parametrize("name", sorted(QP_INTERVAL))
def test_a_bounds_one_sided_rows_are_its_two_sided_rows_one_side_each(name):
    """qp_rows and qp_interval_rows state the same rows: on seeded coefficients the worst
    violation is the same, and every finite side is one one-sided row."""
    from constraints.bound import one_sided
    from trajopt.trajectory import bernstein_matrix

    bound = {"altitude": Altitude(0.5, 4.5),
             "corridor": CorridorContainment(np.array([[0.0, -1, 0.5, 10, 1, 4.5], [9, -2, 1, 11, 8, 3]]), [0, 1, 2])}[name]
    M = bernstein_matrix(7)
    for i in range(2 if name == "corridor" else 1):
        piece = Piece(i, M, np.eye(7, 8), np.array([1.0, 0.0]))
        R, lo, hi = bound.qp_interval_rows(piece)
        R1, h1 = bound.qp_rows(piece)
        R2, h2 = one_sided(R, lo, hi)
        assert np.array_equal(R1, R2) and np.array_equal(h1, h2)
        assert len(h1) == np.isfinite(lo).sum() + np.isfinite(hi).sum()
        rng = np.random.default_rng(i)
        for _ in range(10):
            a = rng.normal(2.0, 3.0, (3, 8))
            g = np.einsum("mak,ak->m", R, a)
            worst_two = max((g - hi).max(), (lo - g).max())
            assert (np.einsum("mak,ak->m", R1, a) - h1).max() == pytest.approx(worst_two, abs=1e-12)
