"""The re-solve candidates of the retiming: the min snap solved again on toppra's timing,
through knots pinned on the curve (closed form, then the corridor QP), each piece's duration
then scaled by what its own samples need and solved again, a few rounds."""

from __future__ import annotations

import logging
import math

import numpy as np

from constraints.budget import check_time

from ..optim.minsnap import closed_form
from ..optim.qp import qp
from .stretch import segment_need

__all__ = ["subdivide", "local_fit", "resolve"]

log = logging.getLogger(__name__)


def _groups(traj, new_time, piece_s, corridor, climb_exempt, fixed, keep=()):
    """Runs of consecutive segments of traj to re-solve as one stretch, with the box that holds
    the old curve over the whole run: a segment the profile crosses in under piece_s / 2 joins
    its neighbour when one of their boxes holds both (a piece much shorter in time than the
    others makes the QP ill-conditioned: its snap weight grows as 1 / T^7). Knots in fixed or
    keep, and exempt segments, are never merged. Returns [(first, last, box or None)]."""
    T_new = np.diff(new_time(traj.knots))
    keep_knot = np.zeros(traj.n_segments + 1, bool)
    keep_knot[[0, -1]] = True
    for k in (*(fixed or ()), *keep):
        keep_knot[int(k)] = True
    for i in climb_exempt:
        keep_knot[[int(i), int(i) + 1]] = True
    corridor = None if corridor is None else np.asarray(corridor, float)

    def holds(box, a, b):
        p = traj.position(np.linspace(traj.knots[a], traj.knots[b + 1], 16 * (b - a + 1) + 1))
        return bool(np.all(p >= box[:3] - 1e-9) and np.all(p <= box[3:] + 1e-9))

    groups = []
    for i in range(traj.n_segments):
        if groups and not keep_knot[i]:
            a, b, box = groups[-1]
            short = min(T_new[a:b + 1].sum(), T_new[i]) < 0.5 * piece_s
            if short:
                if corridor is None:
                    groups[-1] = (a, i, None)
                    continue
                for cand in (box, corridor[i]):
                    if holds(cand, a, i):
                        groups[-1] = (a, i, cand)
                        break
                else:
                    groups.append((i, i, corridor[i]))
                continue
        groups.append((i, i, None if corridor is None else corridor[i]))
    return groups


def subdivide(traj, new_time, piece_s, min_spacing, corridor, climb_exempt, fixed=None, keep=()):
    """Knots every ~piece_s seconds of the new timing, but no closer than min_spacing metres
    along the curve (dense knots where the flight is slow make the min-snap wiggle), over the
    runs of :func:`_groups` (fixed and keep: knots of traj never merged away): old-curve positions there (M + 1, 3), their durations (M,), each
    piece's box, the exempt pieces and the new index of each knot of traj (a knot merged
    away maps to the next kept one)."""
    pts, dur, box, parent = [traj.position([0.0])[0]], [], [], []
    knot_map = np.zeros(traj.n_segments + 1, int)
    for i, j, gbox in _groups(traj, new_time, piece_s, corridor, climb_exempt, fixed, keep):
        a, b = traj.knots[i], traj.knots[j + 1]
        ta_, tb_ = new_time(np.array([a, b]))
        seg_len = float(np.linalg.norm(np.diff(traj.position(np.linspace(a, b, 33)), axis=0), axis=1).sum())
        n = max(1, min(int(math.ceil((tb_ - ta_) / piece_s)), int(seg_len // min_spacing)))
        # the old times whose new times are evenly spaced over the run
        old = np.linspace(a, b, 64)
        want = np.linspace(ta_, tb_, n + 1)
        t_old = np.interp(want, new_time(old), old)
        knot_map[i:j + 1] = len(dur)
        pts.extend(traj.position(t_old[1:]))
        dur.extend(np.maximum(np.diff(want), 1e-3))
        box.extend([gbox] * n)
        parent.extend([i] * n)
    knot_map[-1] = len(dur)
    parent = np.array(parent)
    boxes = None if corridor is None else np.array(box)
    exempt = tuple(int(j) for j in np.flatnonzero(np.isin(parent, list(climb_exempt))))
    return np.array(pts), np.array(dur), boxes, exempt, knot_map


def local_fit(limits, durations, climb_exempt, resolve, dt, rounds: int = 10, target: float = 0.95):
    """Re-solve on durations (N,), then scale each piece's duration by the stretch it needs on
    its own (:func:`segment_need`, aiming at target) and re-solve again, up to rounds times; a
    local, not uniform, stretch. Changing one duration reshapes its neighbours too, so each
    step is damped (power 0.8, factor within [0.5, 2]). Returns the round whose duration
    after the final uniform stretch (sum T * worst need) is least, how it was solved and the
    rounds taken; (None, reason, 0) when the first re-solve fails."""
    T = np.asarray(durations, float).copy()
    best, best_est, how_best, how = None, math.inf, "", ""
    T_ok, step, retried = None, None, False
    for k in range(rounds):
        out, how = resolve(T)
        if out is None:
            if T_ok is None or retried:
                return best, (how_best if best is not None else how), k
            T, retried = T_ok * np.sqrt(step), True  # a smaller step from the last solved durations
            continue
        retried = False
        need = segment_need(out, limits, climb_exempt, dt)
        est = float(T.sum() * need.max())
        log.debug("local fit round %d: %.1f s, worst need %.2f at piece %d", k, T.sum(), need.max(), need.argmax())
        if est > 2.0 * best_est:  # diverging: the re-solved curves bend harder each round
            break
        if est < best_est:
            improved = est < 0.99 * best_est
            best, best_est, how_best = out, est, how
            if not improved and k >= 2 and need.max() <= 1.05:  # converged
                return best, how_best, k + 1
        # a piece over its bounds drags its neighbours' time up with it: slowing one piece alone
        # bends it and them harder (the knots stay put), so the pieces next to it stretch too
        over = np.where(need > target, need, 0.0)
        near = np.maximum(np.r_[over[1:], 0.0], np.r_[0.0, over[:-1]])
        step = np.clip(np.maximum(need, near) / target, 0.5, 2.0) ** 0.8
        T_ok, T = T, T * step
    return best, how_best, rounds


def resolve(waypoints, durations, corridor, z_band, tan_gamma, climb_exempt, pass_waypoints):
    """The min snap through waypoints on durations: the closed form when nothing but
    continuity is imposed, else the corridor QP; (trajectory or None, what solved it)."""
    if corridor is None and z_band is None and tan_gamma is None:
        return closed_form(waypoints, durations), "closed_form"
    check_time("retiming (re-solve QP)")
    out, res = qp(waypoints, durations, boxes=corridor, z_band=z_band, tan_gamma=tan_gamma, climb_exempt=climb_exempt,
                  pass_waypoints=pass_waypoints)
    return out, f"qp ({res})"
