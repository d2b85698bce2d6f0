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
def test_the_two_sided_rows_hold_the_control_points_between_the_faces(name):
    """Against an independent statement: on seeded coefficients a (3, 8), the rows' margins
    (lo - g and g - hi for qp_interval_rows, R a - h for qp_rows) are, as a set, the margins of
    the piece's Bernstein control points M a to the faces of box i on each axis (the corridor)
    or to the band [h_min, h_max] on z (the altitude)."""
    from trajopt.trajectory import bernstein_matrix

    boxes = np.array([[0.0, -1, 0.5, 10, 1, 4.5], [9, -2, 1, 11, 8, 3]])
    bound = {"altitude": Altitude(0.5, 4.5), "corridor": CorridorContainment(boxes, [0, 1, 2])}[name]
    M = bernstein_matrix(7)
    rng = np.random.default_rng(3)
    for i in range(2):
        piece = Piece(i, M, np.eye(7, 8), np.array([1.0, 0.0]))
        R, lo, hi = bound.qp_interval_rows(piece)
        R1, h1 = bound.qp_rows(piece)
        assert len(h1) == np.isfinite(lo).sum() + np.isfinite(hi).sum()
        for _ in range(10):
            a = rng.normal(2.0, 3.0, (3, 8))
            cp = (M @ a.T)  # (8, 3) control points
            if name == "corridor":
                margins = np.concatenate([(boxes[i, :3] - cp).ravel(), (cp - boxes[i, 3:]).ravel()])
            else:
                margins = np.concatenate([0.5 - cp[:, 2], cp[:, 2] - 4.5])
            g = np.einsum("mak,ak->m", R, a)
            assert np.allclose(np.sort(np.concatenate([lo - g, g - hi])), np.sort(margins), atol=1e-9)
            assert np.allclose(np.sort(np.einsum("mak,ak->m", R1, a) - h1), np.sort(margins), atol=1e-9)


def test_the_corridor_rows_follow_the_boxes_and_cannot_be_changed_behind_them():
    """The corridor keeps its own read-only copy of the boxes (the caller's array changed
    afterwards does not move it, and it cannot be changed in place); new boxes assigned give
    new rows; the rows it hands out are read-only (every piece shares them)."""
    from trajopt.trajectory import bernstein_matrix

    boxes = np.array([[0.0, 0, 0, 1, 1, 1]])
    c = CorridorContainment(boxes)
    piece = Piece(0, bernstein_matrix(7), np.eye(7, 8), None)
    assert c.qp_interval_rows(piece)[2].max() == 1.0
    boxes[0, 3:] = 5.0
    assert c.qp_interval_rows(piece)[2].max() == 1.0
    with pytest.raises(ValueError):
        c.boxes[0, 3:] = 5.0
    c.boxes = boxes
    assert c.qp_interval_rows(piece)[2].max() == 5.0
    R, lo, hi = c.qp_interval_rows(piece)
    for a in (R, lo, hi):
        with pytest.raises(ValueError):
            a[..., 0] = 3.0


def _pieces(rng, n):
    from constraints.faces import Pieces

    d = rng.normal(size=(n, 2))
    d /= np.linalg.norm(d, axis=1)[:, None]
    d[rng.random(n) < 0.2] = np.nan  # vertical pieces
    return Pieces(n, rng.normal(size=(8, 8)), rng.normal(size=(7, 8)), d)


@pytest.mark.parametrize("seed", range(6))
def test_every_pieces_rows_at_once_are_the_per_piece_rows(seed):
    """qp_rows_all (QPBatchFace) of the corridor, the band and the climb against their
    per-piece faces, piece by piece: the same rows, sides and order, bit for bit."""
    from constraints import QPBatchFace
    from trajopt.optim.qp import _rows_piece_by_piece

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    pieces = _pieces(rng, n)
    boxes = np.sort(rng.normal(size=(n, 2, 3)), axis=1).reshape(n, 6)
    faces = [CorridorContainment(boxes), Altitude(0.5, 4.5), Altitude(None, 3.0),
             ClimbAngle(0.4, exempt_pieces=rng.integers(0, n, 2)), ClimbAngle(np.pi / 2)]
    for face in faces:
        assert isinstance(face, QPBatchFace)
        got, want = face.qp_rows_all(pieces), _rows_piece_by_piece(face, pieces)
        if want is None:
            assert len(got[0]) == 0
            continue
        for g, w in zip(got, want):
            assert np.array_equal(g, w), type(face).__name__


def test_a_subclass_that_changes_its_per_piece_rows_is_read_piece_by_piece():
    from trajopt.optim.qp import _batch_face

    class Tighter(CorridorContainment):
        def qp_interval_rows(self, piece):
            R, lo, hi = super().qp_interval_rows(piece)
            return R, lo + 0.1, hi - 0.1

    assert _batch_face(CorridorContainment(np.zeros((1, 6))))
    assert not _batch_face(Tighter(np.zeros((1, 6))))
