"""The uniform time stretch: the curve kept, every duration scaled by alpha.

Speed scales as alpha^-1, accelerations as alpha^-2, jerk as alpha^-3 (each bound's
``time_power``); curvature and the climb angle do not change, but they are judged only above
the judging speed, so a sample also passes once it is slow enough. Each bound says what
stretch a sample needs (``bound.stretch_need``); this module takes the worst.
"""

from __future__ import annotations

import numpy as np

from constraints import (
    Acceleration, AscentAcceleration, AscentSpeed, ClimbAngle, Curvature, HeadingRate, Jerk, LateralAcceleration, Speed,
    check, from_limits, time_dependent,
)
from constraints.kinematics import SharedSamples, kinematics_of, slow_speed

from ..trajectory import MAX_SAMPLES, Trajectory

__all__ = ["BETWEEN_SAMPLES", "stretch_need", "stretch_bounds", "required_stretch", "stretch_of", "segment_need", "report_of",
           "stretched_samples", "fit_time"]


def stretch_need(s, limits, climb_exempt_times=()) -> np.ndarray:
    """(n,) per sample: the uniform stretch alpha that sample needs (see
    :func:`required_stretch`); below 1 where it has room to spare. Each bound says what it
    needs (``bound.stretch_need``)."""
    kin = kinematics_of(s)
    slow = slow_speed()
    worst = None
    for b in stretch_bounds(limits, climb_exempt_times):
        need = b.stretch_need(s, kin, slow) if worst is None else b.stretch_need_over(s, kin, slow, worst)
        if need is None:
            continue
        # the largest so far, in place (np.maximum.reduce over the list stacked them into a copy first)
        worst = np.array(need, float) if worst is None else np.maximum(worst, need, out=worst)
    return worst


def stretch_bounds(limits, climb_exempt_times=()) -> list:
    """The bounds a uniform stretch can help: the time-dependent ones, plus curvature and the
    climb angle (passed once slow enough); the ascent column's inside climb_exempt_times."""
    bounds = [Speed(limits.v_max), Acceleration(limits.a_max), LateralAcceleration(limits.a_lat_max),
              Jerk(limits.jerk_max), HeadingRate(limits.yaw_rate_max), Curvature(limits.kappa_max),
              ClimbAngle(limits.gamma_max, exempt=climb_exempt_times)]
    if len(climb_exempt_times):
        bounds += [AscentSpeed(limits.ascent_speed_max, climb_exempt_times),
                   AscentAcceleration(limits.ascent_accel_max, climb_exempt_times)]
    return bounds


def required_stretch(s, limits, climb_exempt_times=()) -> float:
    """The least alpha such that stretching every duration by alpha meets the time-dependent
    bounds on these samples: speed, acceleration, jerk and lateral acceleration scale as
    alpha^-1, -2, -3, -2; heading rate (alpha^-1), curvature and climb angle (unchanged) are
    judged only above the judging speed, so a sample also passes once stretching brings it
    below :func:`~constraints.kinematics.slow_speed`. May be below 1 (a trajectory with room to
    spare is sped up)."""
    need = stretch_need(s, limits, climb_exempt_times)
    return stretch_of(float(need.max()) if len(need) else 0.0)


#: what the stretch adds for a peak between samples (relative): a sample every 0.02 s sees a
#: jerk peak of the mission's flights to within 0.3 % (two phases of the samples differ by that)
BETWEEN_SAMPLES = 5e-3


def stretch_of(worst_need: float) -> float:
    """The uniform stretch for samples whose worst :func:`stretch_need` is worst_need: that
    need, :data:`BETWEEN_SAMPLES` more for a peak between samples (at least 1e-3)."""
    return max(worst_need, 1e-3) * (1.0 + BETWEEN_SAMPLES)


def segment_need(traj: Trajectory, limits, climb_exempt=(), dt: float = 0.02) -> np.ndarray:
    """(N,) the stretch each segment of traj needs on its own (its samples' worst
    :func:`stretch_need`, with at least 16 samples per segment)."""
    n = np.maximum(16, np.ceil(traj.durations / dt).astype(int))
    seg = np.repeat(np.arange(traj.n_segments), n)
    frac = np.concatenate([np.arange(k) / k for k in n])
    t = traj.knots[seg] + frac * traj.durations[seg]
    s = {"t": t, "v": traj.evaluate(t, 1), "a": traj.evaluate(t, 2), "j": traj.evaluate(t, 3)}
    times = [(traj.knots[i], traj.knots[i + 1]) for i in climb_exempt]
    need = stretch_need(s, limits, times)
    return np.maximum.reduceat(need, np.concatenate([[0], np.cumsum(n)[:-1]]))


def report_of(traj: Trajectory, limits, obstacles, corridor, exempt, dt_check: float, samples=None, bands=None):
    """The report of traj under every bound of the limits (corridor boxes per segment,
    exempt segments of an ascent column, bands (N, 2) an altitude band per segment or None),
    on samples every dt_check s with every knot (or on ``samples`` of traj, at most dt_check s
    apart with every knot, when given)."""
    times = [(traj.knots[i], traj.knots[i + 1]) for i in exempt]
    cons = from_limits(limits, boxes=obstacles, corridor=corridor, knots=traj.knots, climb_exempt=times, bands=bands)
    return check(traj.sample_with_knots(dt_check) if samples is None else samples, cons), cons


def stretched_samples(samples: dict, alpha: float, knots, stretched_knots, in_place: bool = False) -> dict:
    """The samples (t, p, v, a, j) of a trajectory with these knots (each one of the samples'
    times), as those of the same trajectory stretched uniformly by alpha (whose knots are
    stretched_knots): times alpha t (each knot at its stretched knot time exactly),
    velocities / alpha, accelerations / alpha^2, jerks / alpha^3, positions the same.
    in_place: scale the arrays themselves (no copy; the samples given are then the stretched
    ones: for a caller that has no more use for them, at up to 2 million samples 0.2 GB)."""
    at_knot = np.searchsorted(samples["t"], knots)
    if in_place:
        t, v, a, j = samples["t"], samples["v"], samples["a"], samples["j"]
        t *= alpha
        v /= alpha
        a /= alpha**2
        j /= alpha**3
    else:
        t, v, a, j = samples["t"] * alpha, samples["v"] / alpha, samples["a"] / alpha**2, samples["j"] / alpha**3
    t[at_knot] = stretched_knots
    out = SharedSamples(t=t, p=samples["p"], v=v, a=a, j=j)
    if isinstance(samples, SharedSamples) and "kinematics" in samples.__dict__:  # read already: scaled, not computed
        out.__dict__["kinematics"] = samples.kinematics.stretched(alpha, v, a, in_place=in_place)
    return out


def fit_time(traj: Trajectory, limits, obstacles, corridor, exempt, dt_check: float, stretch: bool = True,
             worst_need: float | None = None, samples: dict | None = None, bands=None):
    """traj stretched (or shrunk) uniformly just enough for its samples, a little more while a
    bound a stretch can help still fails (the samples moved): (trajectory, report, alpha);
    None when the stretch would make a flight too long to check (more than MAX_SAMPLES samples).
    stretch=False: traj as it is (alpha 1), checked; a flight from a moving state keeps its
    timing at that end. worst_need: the worst :func:`stretch_need` of traj's samples every
    dt_check s with every knot (exempt as here), when the caller has it (the time map computes
    it for the trajectory it returns); otherwise it is computed. samples: those samples
    (t, p, v, a, j), when the caller has them: where the stretch shrinks (alpha <= 1), the
    report is read on them, stretched (:func:`stretched_samples`: at most dt_check s apart, with
    every knot; in place, so the caller is not to read them again), instead of sampling the
    result again; a stretch that lengthens would space them wider than dt_check, so it
    samples anew, as does a further stretch after the first. bands: (N, 2) an altitude band per
    segment of traj for the report (:func:`report_of`)."""
    if not stretch:
        out = traj.retimed(traj.durations)
        return out, report_of(out, limits, obstacles, corridor, exempt, dt_check, bands=bands)[0], 1.0
    if worst_need is None:
        times = [(traj.knots[i], traj.knots[i + 1]) for i in exempt]
        alpha = required_stretch(traj.sample_with_knots(dt_check), limits, times)
    else:
        alpha = stretch_of(worst_need)
    for attempt in range(6):
        if attempt:
            alpha *= 1.05
        if traj.duration * alpha / dt_check > MAX_SAMPLES:  # slower than any flight that can be checked
            return None
        out = traj.retimed(traj.durations * alpha)
        reuse = samples is not None and attempt == 0 and alpha <= 1.0  # read once: scaled in place
        rep, cons = report_of(out, limits, obstacles, corridor, exempt, dt_check,
                              stretched_samples(samples, alpha, traj.knots, out.knots, in_place=True) if reuse else None,
                              bands)
        helped = set(time_dependent(cons)) | {"curvature", "climb_angle"}
        if not helped & set(rep.failed()):
            break
    return out, rep, alpha
