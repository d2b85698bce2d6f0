"""The NLP stage (CasADi + IPOPT): the corridor QP plus the bounds that are not linear.

Same variables, energy and linear constraints as :func:`trajopt.optim.qp.qp` (waypoints,
continuity up to snap, corridor boxes on the Bernstein control points, the altitude band),
plus at collocation points of every piece:

- curvature kappa <= 1 / R_min (Eq. 38-39, 44) as |v x a|^2 <= kappa_max^2 |v|^6,
- the exact climb angle (Eq. 12-13) as v_z^2 <= tan^2(gamma) (v_x^2 + v_y^2),
- lateral acceleration |v x a|^2 <= a_lat^2 |v|^2 at the QP's timing,

squared so that no square root or division appears. It is warm-started from the QP solution,
with the objective scaled to O(1) by the QP's energy; the QP's linear inner approximation of
the climb bound is dropped, since the exact one replaces it. casadi is imported here only.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import time

import numpy as np

import scipy.sparse as sp

from constraints import ClimbAngle, Curvature, LateralAcceleration, check
from constraints.budget import check_time, time_left
from constraints.kinematics import slow_speed

from ..trajectory import Method, falling_factorial
from .minsnap import NC
from .qp import qp_matrices, to_trajectory
from .result import SolverResult, SolveStatus

__all__ = ["nlp"]

log = logging.getLogger(__name__)


def _sparse_dm(M):
    """A scipy sparse (or dense) matrix as a sparse casadi DM: dense products of the big
    constraint matrices would make CasADi's derivatives crawl."""
    import casadi as ca

    C = sp.coo_matrix(M)
    return ca.DM.triplet(C.row.tolist(), C.col.tolist(), C.data.tolist(), C.shape[0], C.shape[1])


def _collocation_rows(N, durations, n_points):
    """For each piece i and collocation point s_j, the maps x -> velocity and x -> acceleration
    per axis (real time), as 3 + 3 sparse (N * n_points, nx) matrices."""
    nx = N * 3 * NC
    s = (np.arange(n_points) + 0.5) / n_points
    k = np.arange(NC)
    dv = np.array([[falling_factorial(kk, 1) * sj ** (kk - 1) if kk >= 1 else 0.0 for kk in k] for sj in s])  # (n, NC)
    da = np.array([[falling_factorial(kk, 2) * sj ** (kk - 2) if kk >= 2 else 0.0 for kk in k] for sj in s])
    rows = (np.arange(N)[:, None, None] * n_points + np.arange(n_points)[None, :, None]) + 0 * k  # (N, n, NC)
    V, A = [], []
    for ax in range(3):
        cols = ((np.arange(N)[:, None, None] * 3 + ax) * NC + k[None, None, :]) + 0 * rows
        vals_v = dv[None] / durations[:, None, None]
        vals_a = da[None] / durations[:, None, None] ** 2
        shape = (N * n_points, nx)
        V.append(sp.csr_matrix((np.broadcast_to(vals_v, rows.shape).ravel(), (rows.ravel(), cols.ravel())), shape=shape))
        A.append(sp.csr_matrix((np.broadcast_to(vals_a, rows.shape).ravel(), (rows.ravel(), cols.ravel())), shape=shape))
    return V, A


def nlp(waypoints, durations, limits, boxes=None, z_band=None, x0=None, climb_exempt=(), pass_waypoints=True,
        n_points: int = 16, margin: float = 0.03, max_iter: int = 300, refine: int = 1, dt_check: float = 0.005,
        time_limit_s: float = 2.0):
    """Solve the NLP; returns (trajectory or None, its :class:`~trajopt.optim.result.SolverResult`;
    ``detail`` says why a solved point was refused).

    The bounds hold at n_points collocation points per piece (where the warm start moves at
    :func:`~constraints.kinematics.slow_speed` or more), tightened by ``margin`` so that they also hold between them. The result
    is checked on samples every dt_check s; while a bound still fails there, the collocation
    is doubled and the NLP solved again from the last point (``refine`` times at most). Each
    IPOPT run stops after max_iter iterations or time_limit_s seconds of CPU."""
    x, res, n = x0, None, int(n_points)
    spent = 0.0
    for _ in range(max(0, int(refine)) + 1):
        check_time()
        tr, res = _solve(waypoints, durations, limits, boxes, z_band, x, climb_exempt, pass_waypoints, n, margin, max_iter,
                         time_limit_s)
        spent += res.time_s
        if tr is None:
            res.time_s = spent
            return None, res
        # the curve's own bounds; lateral acceleration depends on the timing, which retiming sets
        times = [(tr.knots[i], tr.knots[i + 1]) for i in climb_exempt]
        rep = check(tr.sample(dt_check), [Curvature(limits.kappa_max), ClimbAngle(limits.gamma_max, exempt=times)])
        if rep.ok:
            res.time_s = spent
            return tr, res
        x, n = res.x, 2 * n
    return None, SolverResult(SolveStatus.NOT_SOLVED, "ipopt", spent, res.x,
                              f"bounds still fail between collocation points: {', '.join(rep.failed())}", res.iterations)


def _solve(waypoints, durations, limits, boxes, z_band, x0, climb_exempt, pass_waypoints, n_points, margin, max_iter,
           time_limit_s):
    import casadi as ca

    t0 = time.perf_counter()
    P, q, Aeq, beq, G, h = qp_matrices(waypoints, durations, boxes, z_band, None, (), pass_waypoints=pass_waypoints)
    T = np.asarray(durations, float)
    N = len(T)
    nx = P.shape[0]
    V, Acc = _collocation_rows(N, T, n_points)
    x = ca.MX.sym("x", nx)
    Pd = _sparse_dm(P)
    f0 = 0.5 * float(np.asarray(x0) @ (P @ np.asarray(x0))) if x0 is not None else 1.0
    f = 0.5 * ca.mtimes([x.T, Pd, x]) / max(f0, 1e-9)  # an O(1) objective: IPOPT's tolerances are absolute
    g_parts, lbg, ubg = [ca.mtimes(_sparse_dm(Aeq), x) - ca.DM(beq)], [np.zeros(len(beq))], [np.zeros(len(beq))]
    if G is not None:
        g_parts.append(ca.mtimes(_sparse_dm(G), x) - ca.DM(h))
        lbg.append(np.full(len(h), -np.inf))
        ubg.append(np.zeros(len(h)))
    if x0 is not None:
        # the bounds are judged above the judging speed; near rest their squared forms
        # degenerate (both sides vanish), which stalls IPOPT, so slow points are left out
        speed0 = np.linalg.norm(np.stack([V[a] @ np.asarray(x0) for a in range(3)], axis=1), axis=1)
        rows = np.flatnonzero(speed0 >= slow_speed())
        V, Acc = [m_[rows] for m_ in V], [m_[rows] for m_ in Acc]
        kept_piece = rows // n_points
    else:
        kept_piece = np.arange(V[0].shape[0]) // n_points
    v = [ca.mtimes(_sparse_dm(V[a]), x) for a in range(3)]
    acc = [ca.mtimes(_sparse_dm(Acc[a]), x) for a in range(3)]
    # the nonlinear bounds come from the constraint objects' casadi faces, scaled by the cruise
    # speed (see each face for its scale)
    m = V[0].shape[0]
    vs = max(limits.v_max, 1e-3)
    for bound in (Curvature(limits.kappa_max), LateralAcceleration(limits.a_lat_max)):
        g_parts.append(bound.casadi(v, acc, vs, margin))
        lbg.append(np.full(m, -np.inf))
        ubg.append(np.zeros(m))
    climb_rows = ~np.isin(kept_piece, list(climb_exempt))
    if limits.gamma_max < math.pi / 2 - 1e-9 and climb_rows.any():
        idx = np.flatnonzero(climb_rows).tolist()
        g_parts.append(ClimbAngle(limits.gamma_max).casadi(v, acc, vs, margin)[idx])
        lbg.append(np.full(len(idx), -np.inf))
        ubg.append(np.zeros(len(idx)))
    g = ca.vertcat(*g_parts)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": int(max_iter), "ipopt.tol": 1e-6,
            "ipopt.constr_viol_tol": 1e-6, "ipopt.sb": "yes", "ipopt.mu_strategy": "adaptive",
            "ipopt.warm_start_init_point": "yes", "ipopt.nlp_scaling_method": "gradient-based",
            "ipopt.max_cpu_time": float(time_limit_s)}
    left = time_left()
    if left is not None:  # IPOPT stops at the caller's time limit too (checked between its iterations)
        opts["ipopt.max_wall_time"] = max(1e-3, min(float(time_limit_s), left))
    solver = ca.nlpsol("trajopt_nlp", "ipopt", {"x": x, "f": f, "g": g}, opts)
    check_time()
    start = np.zeros(nx) if x0 is None else np.asarray(x0, float)
    chatter = io.StringIO()  # CasADi writes its warnings (an interrupt seen inside IPOPT) to sys.stderr
    with contextlib.redirect_stderr(chatter):
        sol = solver(x0=start, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    if chatter.getvalue():
        log.info("nlp: %s", chatter.getvalue().strip())
    check_time()  # IPOPT stopped by the time limit: that, not "not solved"
    stats = solver.stats()
    elapsed = time.perf_counter() - t0
    status = stats.get("return_status", "unknown")
    res = SolverResult(SolveStatus.SOLVED if status == "Solve_Succeeded" else SolveStatus.NOT_SOLVED, "ipopt", elapsed,
                       None, status, stats.get("iter_count"))
    xs = np.asarray(sol["x"]).ravel()
    # "Solved_To_Acceptable_Level" also reports success, with constraint violations up to 1e-2:
    # only a solved point that meets the linear rows (waypoints, continuity, corridor) to 1e-6 is taken
    scale = max(1.0, float(np.abs(beq).max()) if len(beq) else 1.0)
    resid = float(np.abs(Aeq @ xs - beq).max()) if len(beq) else 0.0
    if G is not None:
        resid = max(resid, float(np.maximum(G @ xs - h, 0.0).max()))
    if status != "Solve_Succeeded" or resid > 1e-6 * scale:
        if status == "Solve_Succeeded":
            res.status, res.detail = SolveStatus.NOT_SOLVED, f"solved but the linear rows are off by {resid:.1e}"
        log.info("nlp: IPOPT %s", res.detail)
        return None, res
    res.x = xs
    out = to_trajectory(xs, T, waypoints, Method.NLP, "ipopt")
    out.info["collocation"] = n_points
    return out, res
