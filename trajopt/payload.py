"""A simulated slung load: a spherical pendulum hanging from the vehicle on a cable of length l.

The paper judges the payload by the quasi-static swing atan(v omega / g) (its Eq. 2 and Figures
25-27): the angle at which a load hanging in a steady turn would settle. A real load is a
pendulum: it lags the turn, overshoots it, and keeps swinging after the vehicle stops. Here the
load is a point mass at q (3,) m from the attachment point, |q| = l, in the vehicle's
(accelerating, not rotating) frame, where gravity appears as g_eff = g - a_vehicle:

    q'' = g_eff - c q' - lambda q,   lambda = (q . (g_eff - c q') + |q'|^2) / l^2,

the cable's tension keeping |q| = l (the Lagrange multiplier of the constraint) and c (1/s) an
optional linear damping (air drag; 0 by default: what a stop leaves swinging, swings on). The
swing angle is the angle between q and straight down. Integrated by
``scipy.integrate.solve_ivp`` (DOP853) on the trajectory's acceleration sampled every ``dt``
seconds and interpolated linearly between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from constraints import InputError, Kinematics
from constraints.jit import lazy_kernel
from constraints.kinematics import JUDGING_SPEED, G

__all__ = ["PendulumResult", "simulate_pendulum", "residual_swing", "pendulum_summary", "CABLE_LENGTH_M",
           "RESIDUAL_WINDOW_S"]

#: the default cable length, m
CABLE_LENGTH_M = 1.0
#: the widest sample spacing (s) the load's drive is interpolated from
MAX_DT_S = 0.1
#: seconds after a stop over which the residual swing is taken (the time a release takes)
RESIDUAL_WINDOW_S = 5.0


@dataclass
class PendulumResult:
    """t (M,) s; q (M, 3) m the load relative to the attachment point; swing (M,) rad the
    simulated swing angle; quasi_static (M,) rad the paper's atan(v omega / g) on the same
    samples (0 below the judging speed); cable_length m; damping 1/s."""

    t: np.ndarray
    q: np.ndarray
    swing: np.ndarray
    quasi_static: np.ndarray
    cable_length: float
    damping: float

    @property
    def worst_swing(self) -> float:
        """The largest simulated swing angle, rad."""
        return float(self.swing.max())

    @property
    def worst_at_t(self) -> float:
        return float(self.t[int(np.argmax(self.swing))])

    @property
    def worst_quasi_static(self) -> float:
        return float(self.quasi_static.max())


def _number(value, name, low=0.0, strict=True) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (value <= low if strict else value < low):
        raise InputError(name, f"expected a number {'>' if strict else '>='} {low:g}, got {value!r}")
    return float(value)


def simulate_pendulum(traj, cable_length: float = CABLE_LENGTH_M, damping: float = 0.0, dt: float = 0.01,
                      g: float = G, rtol: float = 1e-8) -> PendulumResult:
    """The load's motion under traj (a :class:`~trajopt.trajectory.Trajectory`), starting at rest
    hanging straight down, sampled every dt seconds (the last sample at the end)."""
    from scipy.integrate import solve_ivp  # heavy: imported on first use

    length = _number(cable_length, "cable_length")
    c = _number(damping, "damping", strict=False)
    dt = _number(dt, "dt")
    g = _number(g, "g")
    if dt > MAX_DT_S:
        raise InputError("dt", f"= {dt:g} s: at most {MAX_DT_S:g} s (the acceleration is interpolated between samples)",
                         sep=" ")
    if not hasattr(traj, "sample") or not hasattr(traj, "duration"):
        raise InputError("traj", f"expected a trajopt.Trajectory, got {type(traj).__name__}")
    s = traj.sample(dt)
    t, acc = s["t"], s["a"]
    kernel = _rhs_kernel()
    gvec = np.array([0.0, 0.0, -g])

    def rhs(time, y):
        return kernel(time, y, t, acc, gvec, c, length)

    y0 = np.array([0.0, 0.0, -length, 0.0, 0.0, 0.0])
    sol = solve_ivp(rhs, (t[0], t[-1]), y0, method="DOP853", t_eval=t, rtol=rtol, atol=1e-10 * length,
                    max_step=max(dt, 0.5))
    if not sol.success:  # not expected for a bounded acceleration; a fault, named
        raise RuntimeError(f"pendulum: the integration failed ({sol.message})")
    q = sol.y[:3].T
    q = q * (length / np.linalg.norm(q, axis=1))[:, None]  # the constraint's drift, removed
    swing = np.arccos(np.clip(-q[:, 2] / length, -1.0, 1.0))
    kin = Kinematics(s["v"], s["a"])
    quasi = np.where(kin.judged_horizontally(JUDGING_SPEED), kin.swing_angle(g), 0.0)
    return PendulumResult(t, q, swing, quasi, length, c)


def _rhs(time, y, t, acc, gvec, c, length):
    """The right-hand side compiled by numba on first use (solve_ivp calls it 10^5 times on a
    mission: 2 us a call against 20 us in numpy)."""
    k = min(max(np.searchsorted(t, time, side="right") - 1, 0), len(t) - 2)
    w = (time - t[k]) / (t[k + 1] - t[k])
    out = np.empty(6)
    f = np.empty(3)
    for i in range(3):
        f[i] = gvec[i] - ((1.0 - w) * acc[k, i] + w * acc[k + 1, i]) - c * y[3 + i]
    lam = (y[0] * f[0] + y[1] * f[1] + y[2] * f[2] + y[3] * y[3] + y[4] * y[4] + y[5] * y[5]) / (length * length)
    for i in range(3):
        out[i] = y[3 + i]
        out[3 + i] = f[i] - lam * y[i]
    return out


_rhs_kernel = lazy_kernel(_rhs)


def residual_swing(result: PendulumResult, t_stop: float, window_s: float) -> float:
    """The largest swing angle (rad) over window_s seconds from t_stop: what the load still
    swings where the vehicle has come to rest (at a delivery point, before the release)."""
    inside = (result.t >= t_stop) & (result.t <= t_stop + window_s)
    return float(result.swing[inside].max()) if inside.any() else 0.0


def pendulum_summary(result: PendulumResult, stops: dict, window_s: float = RESIDUAL_WINDOW_S) -> dict:
    """Plain data (degrees): the simulated worst swing and when, the quasi-static worst on the
    same samples, and the residual swing at each stop (``stops``: name -> [arrival times, s])."""
    return {
        "cable_length_m": result.cable_length, "damping_per_s": result.damping,
        "worst_swing_deg": math.degrees(result.worst_swing), "worst_at_t": result.worst_at_t,
        "quasi_static_worst_deg": math.degrees(result.worst_quasi_static),
        "residual_window_s": window_s,
        "residual_swing_deg": {name: [math.degrees(residual_swing(result, t, window_s)) for t in times]
                               for name, times in stops.items()},
    }
