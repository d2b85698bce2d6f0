"""One source for the kinematics: the formulas against closed forms, and each formula and
threshold written once in the packages (everything else calls constraints.kinematics)."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from constraints import Kinematics
from constraints.kinematics import CORNER_PACE_FACTOR, JUDGING_SPEED, SLOW_FACTOR, corner_pace, slow_speed

ROOT = Path(__file__).resolve().parents[2]
SOURCES = {p.relative_to(ROOT).as_posix(): p.read_text()
           for pkg in ("constraints", "search", "trajopt") for p in (ROOT / pkg).rglob("*.py")}


def test_a_circle_and_a_climb_in_closed_form():
    r, w, vz = 20.0, 0.25, 1.0  # a helix: radius 20 m, 0.25 rad/s, climbing 1 m/s
    t = np.linspace(0, 10, 11)
    v = np.column_stack([-r * w * np.sin(w * t), r * w * np.cos(w * t), np.full_like(t, vz)])
    a = np.column_stack([-r * w**2 * np.cos(w * t), -r * w**2 * np.sin(w * t), np.zeros_like(t)])
    k = Kinematics(v, a)
    vh = r * w
    assert np.allclose(k.speed, math.hypot(vh, vz)) and np.allclose(k.horizontal_speed, vh)
    assert np.allclose(k.lateral_acceleration, r * w**2)  # the acceleration is all normal to the path
    assert np.allclose(k.curvature, r / (r**2 + (vz / w) ** 2))  # a helix's curvature
    assert np.allclose(k.heading_rate, w) and np.allclose(k.heading_rate_signed, w)
    assert np.allclose(k.climb_angle, math.atan2(vz, vh)) and np.allclose(k.tangential_acceleration, 0, atol=1e-12)
    assert np.allclose(k.swing_angle(), math.atan(vh * w / 9.80665))


def test_at_rest_nothing_is_undefined():
    k = Kinematics(np.zeros((2, 3)), np.array([[0, 0, 1.0], [1, 0, 0]]))
    assert np.all(np.isfinite([k.lateral_acceleration, k.heading_rate, k.climb_angle, k.tangential_acceleration]))
    assert np.allclose(k.tangential_acceleration, 1.0) and not k.judged().any()


def test_the_thresholds_keep_their_order():
    # a corner flown at the pace counts as slow, and slow is under the judging speed
    assert corner_pace() < slow_speed() < JUDGING_SPEED
    assert (CORNER_PACE_FACTOR, SLOW_FACTOR, JUDGING_SPEED) == (0.8, 0.85, 0.5)


@pytest.mark.parametrize("what, pattern", [
    ("the judging speed", r"^JUDGING_SPEED\s*="),
    ("the slow-sample factor", r"^SLOW_FACTOR\s*="),
    ("the corner pace", r"^CORNER_PACE_FACTOR\s*="),
    ("standard gravity", r"9\.80665"),
    # each in numpy's form over columns and in the compiled pass's over a sample's components
    ("the heading rate", r"\w+\[:, 0\] \* \w+\[:, 1\] - \w+\[:, 1\] \* \w+\[:, 0\]|\bv0 \* a1 - v1 \* a0\b"),
    ("the climb angle", r"arctan2\(np\.abs\(|atan2\(abs\(|\babs\(v2\) / max\("),
    ("the tangential acceleration", r"(\([\w.]+ \* [\w.]+\)\.sum\(axis=1\)|einsum\(\"ij,ij->i\", [\w.]+, [\w.]+\)) /"
                                    r"|\(a0 \* v0 \+ a1 \* v1 \+ a2 \* v2\) /"),
    ("the cross product v x a (lateral acceleration, curvature)",
     r"np\.cross\(|\w+\[:, 1\] \* \w+\[:, 2\], \w+\[:, 2\] \* \w+\[:, 1\]|\bv1 \* a2 - v2 \* a1\b"),
])
def test_each_formula_and_threshold_is_written_once(what, pattern):
    where = [f for f, text in SOURCES.items() if re.search(pattern, text, re.M)]
    if "cross" in what:  # the turning angle between a polyline's segments is geometry, not kinematics
        where = [f for f in where if f != "trajopt/metrics.py" or SOURCES[f].count("np.cross(") > 1]
    assert where == ["constraints/kinematics.py"], f"{what}: {where}"


def test_no_other_module_defines_a_judging_threshold():
    for f, text in SOURCES.items():
        assert not re.search(r"\b(V_MIN|v_min)\s*=\s*0\.\d", text), f
        assert not re.search(r"speed_eps\s*:\s*float\s*=\s*0\.\d", text), f


def test_toppras_reference_flies_a_too_tight_corner_at_the_corner_pace():
    """The reference models the problem the time map solves: where the curve is tighter than
    R_min, x = sdot^2 is capped at corner_pace^2 / |q'|^2 (the same pace, not a pace of its own)."""
    ta = pytest.importorskip("toppra")
    from constraints import Curvature

    s = np.linspace(0, 1, 9)
    corner = np.column_stack([np.cos(3 * s), np.sin(3 * s), np.zeros_like(s)])  # radius 1 m, R_min 2 m
    path = ta.SplineInterpolator(s, corner)
    grid = np.linspace(0, 1, 21)
    xbound = Curvature(0.5).toppra().compute_constraint_params(path, grid)[-1]
    speed_at_cap = np.sqrt(xbound[:, 1]) * np.linalg.norm(path(grid, 1), axis=1)
    assert np.allclose(speed_at_cap, corner_pace(), rtol=1e-9)


def test_payload_metrics_judge_directions_at_the_judging_speed():
    from trajopt.metrics import payload_metrics

    # spinning on the spot at 0.1 m/s: no heading rate, swing or climb is judged there
    v = np.array([[0.1, 0, 0.05], [0, 0.1, 0.05]])
    a = np.array([[0, 1.0, 0], [-1.0, 0, 0]])
    m = payload_metrics({"p": np.zeros((2, 3)), "v": v, "a": a})
    assert m["heading_rate_max"] == 0 and m["swing_angle_max"] == 0 and m["climb_angle_max"] == 0
    m = payload_metrics({"p": np.zeros((2, 3)), "v": 10 * v, "a": a})
    assert m["heading_rate_max"] == pytest.approx(1.0) and m["climb_angle_max"] == pytest.approx(math.atan(0.5))


def test_the_compiled_pass_against_numpy_on_random_samples():
    rng = np.random.default_rng(11)
    v, a = rng.normal(size=(500, 3)), rng.normal(size=(500, 3))
    v[:5] = 0.0  # at rest
    v[5:10, :2] = 0.0  # straight up or down
    a_view = np.asfortranarray(a)  # another layout, and read-only, come in as well
    a_view.flags.writeable = False
    k = Kinematics(v[:, :], a_view)
    cross = np.cross(v, a)
    speed = np.linalg.norm(v, axis=1)
    hs = np.linalg.norm(v[:, :2], axis=1)
    moving = speed > 1e-9
    safe = np.maximum(speed, 1e-12)
    assert np.allclose(k.cross, cross, rtol=1e-14, atol=1e-14)
    assert np.allclose(k.speed, speed, rtol=1e-15) and np.allclose(k.horizontal_speed, hs, rtol=1e-15)
    assert np.allclose(k.curvature[moving], np.linalg.norm(cross, axis=1)[moving] / speed[moving] ** 3, rtol=1e-13)
    assert np.allclose(k.lateral_acceleration, np.where(moving, np.linalg.norm(cross, axis=1) / safe, 0), rtol=1e-13)
    along = np.where(moving, (a * v).sum(axis=1) / safe, 0)
    assert np.allclose(k.along_path_acceleration, along, rtol=1e-13, atol=1e-15)
    assert np.allclose(k.tangential_acceleration, np.where(moving, np.abs(along), np.linalg.norm(a, axis=1)), rtol=1e-13)
    assert np.allclose(k.heading_rate, np.abs(cross[:, 2]) / np.maximum(hs, 1e-12) ** 2, rtol=1e-13)
    assert np.allclose(k.climb_angle, np.arctan2(np.abs(v[:, 2]), np.maximum(hs, 1e-300)), rtol=1e-15)
    with pytest.raises(Exception, match="accelerations"):
        _ = Kinematics(v).curvature
    assert np.allclose(Kinematics(v).climb_angle, k.climb_angle)


@pytest.mark.parametrize("alpha", [0.9, 1.0, 1.3])
def test_stretched_kinematics_are_those_of_the_stretched_samples(alpha):
    rng = np.random.default_rng(4)
    v, a = rng.normal(size=(300, 3)), rng.normal(size=(300, 3))
    k = Kinematics(v, a)
    _ = k.speed  # computed, then scaled
    got, want = k.stretched(alpha), Kinematics(v / alpha, a / alpha**2)
    for name in ("speed", "horizontal_speed", "climb_angle", "cross_norm", "along_path_acceleration",
                 "tangential_acceleration", "lateral_acceleration", "curvature", "heading_rate", "heading_rate_signed"):
        assert np.allclose(getattr(got, name), getattr(want, name), rtol=1e-12, atol=1e-14), name
    assert np.allclose(got.cross, want.cross, rtol=1e-12, atol=1e-14)
    assert np.array_equal(got.moving, want.moving)


def test_the_stretch_powers_are_the_bounds_time_powers():
    # one rule: a bound's value scales under a uniform stretch as alpha^-time_power
    from constraints import Acceleration, HeadingRate, LateralAcceleration, Speed
    from constraints import kinematics as K

    for bound, row in ((Speed(1), K._SPEED), (Acceleration(1), K._TANGENTIAL), (LateralAcceleration(1), K._LATERAL),
                       (HeadingRate(1), K._HEADING)):
        assert K._STRETCH_POWERS[row] == bound.time_power, type(bound).__name__
    assert K._STRETCH_POWERS[K._CURVATURE] == K._STRETCH_POWERS[K._CLIMB_SLOPE] == 0  # properties of the curve


@pytest.mark.parametrize("gamma_deg", [5.0, 30.0, 45.0, 89.0, 90.0])
def test_steeper_than_is_the_angle_compared_with_the_bound(gamma_deg):
    rng = np.random.default_rng(int(gamma_deg))
    v = rng.normal(size=(2000, 3))
    v[:50, :2] = 0.0  # straight up or down: exactly pi / 2
    v[50:100, 2] = 0.0  # level
    gamma = math.radians(gamma_deg)
    on_bound = rng.normal(size=(500, 2))  # climbs exactly at the bound's slope, to rounding
    v = np.vstack([v, np.column_stack([on_bound, np.hypot(on_bound[:, 0], on_bound[:, 1]) * math.tan(gamma)])])
    k = Kinematics(v)
    angle = np.array([math.atan2(abs(z), max(math.hypot(x, y), 1e-300)) for x, y, z in v])  # scalar by scalar
    assert np.allclose(k.climb_angle, angle, rtol=0, atol=1e-15)
    # the same verdict as the angle's, on the bound too
    assert np.array_equal(k.steeper_than(gamma), k.climb_angle > gamma)
    if gamma_deg == 90.0:  # nothing is steeper than vertical
        assert not k.steeper_than(gamma).any()


@pytest.mark.parametrize("seed", range(12))
def test_the_steepest_sample_is_argmax_of_every_angle(seed):
    """Kinematics.steepest (the arctangent only near the steepest slope) against np.argmax over
    every sample's angle: the same sample and angle bit for bit, on climbs that are flat, near
    vertical, vertical, tied (one velocity repeated) or a few ulps apart, under random masks."""
    rng = np.random.default_rng(seed)
    n = 3000
    v = rng.normal(size=(n, 3)) * rng.choice([1e-3, 1.0, 30.0], size=(n, 1))
    kind = seed % 4
    if kind == 1:
        v[rng.integers(0, n, 20), :2] = 0.0  # straight up or down
    elif kind == 2:
        v[:, :2] *= 1e-9  # all near vertical: the angles crowd at pi / 2
    elif kind == 3:
        v[:, 2] *= 1e-12  # all near level
    top = rng.integers(0, n)
    v[rng.integers(0, n, 5)] = v[top]  # ties
    v[rng.integers(0, n, 5)] = v[top] * (1.0 + 4e-16 * rng.integers(1, 4, (5, 1)))  # an ulp or two off
    k = Kinematics(v)
    for where in (np.ones(n, bool), rng.random(n) < 0.3, np.zeros(n, bool)):
        got = k.steepest(where)
        if not where.any():
            assert got is None
            continue
        idx = np.flatnonzero(where)
        i = int(idx[np.argmax(k.climb_angle[idx])])
        assert got == (i, float(k.climb_angle[i]))


def test_the_steepest_sample_of_an_infinite_velocity_is_the_angles_argmax():
    v = np.array([[1.0, 0.0, 0.2], [np.inf, 0.0, np.inf], [3.0, 0.0, 0.1]])  # inf / inf: a NaN slope
    k = Kinematics(v)
    assert k.steepest(np.ones(3, bool)) == (1, float(k.climb_angle[1]))
