"""The planners behind ``search.plan``, one registered function each; kernels live in their own
modules (astar, improved_astar, jps, theta_star, apf, rdp)."""

from __future__ import annotations

import logging
import math

import numpy as np

from constraints import Limits
from constraints.budget import CAPS, MAX_TIME_LIMIT_S, check_count
from constraints.errors import InputError, InputTypeError, NoPathError, UnreachablePointError

from .registry import register
from .result import Found, Query, SearchResult, SearchStatus, path_through
from .sampling import sampling_path

log = logging.getLogger(__name__)

#: What the search filters read when no ``limits`` is given: the paper's Table 4 defaults
#: (no altitude band: the grid's own vertical extent bounds the search).
DEFAULT_LIMITS = Limits()


#: the largest value of any numeric planner option without a cap of its own: a float at most
#: 1e9 (influence 1e300 overflowed the field's filters), an integer at most 2^53 (beyond 2^63 the
#: compiled kernels and OMPL's seed refuse it)
NUMBER_CAP, INTEGER_CAP = 1e9, 2**53


def number(name, v, lo=None, hi=None, integer=False, above=False, none_ok=False):
    """v as a float (int when integer), or a ValueError naming the option and the value; at
    most ``hi`` (default :data:`NUMBER_CAP`, :data:`INTEGER_CAP` for integers)."""
    if v is None and none_ok:
        return None
    if hi is None:
        hi = INTEGER_CAP if integer else NUMBER_CAP
    kinds = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    what = "an integer" if integer else "a finite number"
    if lo is not None:
        what += f" {'>' if above else '>='} {lo:g}"
    if hi is not None:
        what += f" and at most {hi}" if integer else f" and at most {hi:g}"
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, kinds) or not (integer or math.isfinite(float(v))):
        raise InputError(name, f"expected {what}, got {v!r}"[:200])
    if lo is not None and (v < lo or (above and v == lo)) or hi is not None and v > hi:
        raise InputError(name, f"expected {what}, got {v!r}"[:200])
    return int(v) if integer else float(v)


def flag(name, v) -> bool:
    """v as a bool, or a TypeError naming the option."""
    if not isinstance(v, (bool, np.bool_)):
        raise InputTypeError(name, f"expected True or False, got {v!r}")
    return bool(v)


def connectivity_level(grid, connectivity) -> int:
    """Max number of axes a move may change, from the connectivity (2-D: 4, 8; 3-D: 6, 18, 26)."""
    table = {4: 1, 8: 2} if grid.is_2d else {6: 1, 18: 2, 26: 3}
    if connectivity is None:
        return 2 if grid.is_2d else 3
    if isinstance(connectivity, (bool, np.bool_)) or not isinstance(connectivity, (int, np.integer)) or connectivity not in table:
        kind = "a 2-D map" if grid.is_2d else "a 3-D grid"
        raise InputError("connectivity", f"{connectivity!r} is not valid on {kind} (valid: {', '.join(map(str, table))})")
    return table[connectivity]


def read_limits(limits):
    """The altitude band, climb bound and range the search filters use, from any object with
    ``h_min``, ``h_max`` (m, or None for no band), ``gamma_max`` (rad) and ``range_max`` (m),
    e.g. ``constraints.Limits``; None: :data:`DEFAULT_LIMITS`."""
    if limits is None:
        return DEFAULT_LIMITS
    missing = [a for a in ("h_min", "h_max", "gamma_max", "range_max") if not hasattr(limits, a)]
    if missing:
        raise InputTypeError("limits", f"expected an object with h_min, h_max, gamma_max, range_max (constraints.Limits); "
                        f"{type(limits).__name__} has no {', '.join(missing)}")
    return limits


def _band(lim):
    """(h_min, h_max) of any limits object, or None when it has no band."""
    return None if lim.h_min is None else (lim.h_min, lim.h_max)


def altitude_mask(query: Query, lim) -> np.ndarray:
    """(nz,) bool: the levels whose cell centres lie in [h_min, h_max] (Eq. 14), every level
    when the limits have no band. Raises :class:`UnreachablePointError` when the start or goal
    is outside the band."""
    grid = query.grid
    z = grid.origin[2] + (np.arange(grid.shape[2]) + 0.5) * grid.resolution
    if lim.h_min is None:
        return np.ones(len(z), bool)
    allowed = (z >= lim.h_min - 1e-9) & (z <= lim.h_max + 1e-9)
    for name, p, c in (("start", query.start, query.start_cell), ("goal", query.goal, query.goal_cell)):
        if not (lim.h_min - 1e-9 <= p[2] <= lim.h_max + 1e-9) or not allowed[c[2]]:
            raise UnreachablePointError(
                name, f"{p.tolist()}: altitude {p[2]:g} m (cell centre {z[c[2]]:g} m) is outside the altitude band "
                f"[{lim.h_min:g}, {lim.h_max:g}] m of limits; pass limits with a band that contains it"
            )
    return allowed


def path_length(query: Query, cells) -> float:
    """Length (m) of the path through these cells, start and goal included."""
    p = path_through(query.grid.cell_to_world(cells), query.start, query.goal)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


# ------------------------------------------------------------------------------- A*
@register("astar", connectivity=None, corner_cutting=False, unit_cost=False)
def _plan_astar(query: Query, connectivity, corner_cutting, unit_cost):
    from .astar import astar_cells

    level = connectivity_level(query.grid, connectivity)
    cells, _, expanded = astar_cells(query.grid.occupied, query.start_cell, query.goal_cell,
                                     corner_cutting=flag("corner_cutting", corner_cutting), level=level,
                                     padded_grid=padded_grid(query.grid), unit_cost=flag("unit_cost", unit_cost))
    return Found(cells, expanded)


def padded_grid(grid):
    """The grid's padded flat copy for the A* kernel, kept with the (immutable) grid."""
    from .astar import padded

    return grid.cached("padded", lambda: padded(grid.occupied))


# ---------------------------------------------------------------------- improved A*
IMPROVED_ASTAR_OPTIONS = dict(
    connectivity=None, corner_cutting=False, lam=1.0, k=0.5, turn_kernel="cosine", adaptive_heuristic=False,
    variable_step=False, step_divisor=5, jps=False, exact=True, limits=None, reverse_of=None,
)

#: Exact mode allocates (cells x (moves + 1)) states; above this it asks for exact=False.
EXACT_STATE_BUDGET_BYTES = 3 * 2**30


def plan_improved_astar(query: Query, connectivity, corner_cutting, lam, k, turn_kernel, adaptive_heuristic,
                   variable_step, step_divisor, jps, exact, limits, reverse_of) -> Found:
    """Improved A* (section 4.1): f = g + (1 - P) h + lambda C_turn (Eq. 21-24).

    lam, k: the smoothness weight and scale (Eq. 21-22); turn_kernel: "cosine" (Eq. 22) or
    "step" (Eq. 10); adaptive_heuristic: weight h by (1 - P), P the coverage ratio of the
    start-goal box (Eq. 23); variable_step: Eq. 25 with the rollback of Algorithm 1, divisor
    ``step_divisor``; jps: jump-point pruning (4.1.4) on the lattice; exact: search over (cell,
    incoming move) states, which minimises length + lambda k sum f(theta) exactly when
    variable_step and jps are off (False: the paper's greedy cell-state variant); limits: altitude
    band and climb bound as hard filters (3-D only) and the range bound (Eq. 11) on the result,
    re-planning with lambda halved (then 0) when the path is too long. The filters act on the
    moves between cell centres; the connectors from the exact start and goal to their cells'
    centres (within one cell) are not filtered, the trajectory layer smooths them.
    reverse_of: the cells (M, 3) this search found for the opposite query (goal to start) on
    the same grid with the same options (``info["global_cells"]`` of its result, None where
    they may not be taken reversed: after a re-plan for the range, from a search that is not
    exact, or with moves or a turn penalty that are not symmetric): where they are symmetric
    (:func:`search.moves.reversible`: the reverse of every path is a path of the same
    objective), the exact search's least-objective path reversed is one of this query's, so it
    is taken, checked move by move, without a search (``nodes_expanded`` 0,
    ``info["reversed"]``); otherwise the search runs as usual.
    """
    from .moves import move_set, reversible, turn_costs  # numba: compiled on first use

    grid = query.grid
    lam, k = number("lam", lam, 0.0), number("k", k, 0.0)
    step_divisor = number("step_divisor", step_divisor, 1, integer=True)
    corner_cutting, adaptive_heuristic = flag("corner_cutting", corner_cutting), flag("adaptive_heuristic", adaptive_heuristic)
    variable_step, jps, exact = flag("variable_step", variable_step), flag("jps", jps), flag("exact", exact)
    if not isinstance(turn_kernel, str):
        raise InputError("turn_kernel", f"expected a name, got {turn_kernel!r}")
    lim = read_limits(limits)
    level = connectivity_level(grid, connectivity)
    if grid.is_2d:
        allowed, gamma = None, None
    else:
        allowed, gamma = altitude_mask(query, lim), float(lim.gamma_max)
    moves = move_set(grid.is_2d, corner_cutting, level, gamma)
    P = grid.coverage_ratio(query.start, query.goal) if adaptive_heuristic else 0.0
    info = {"coverage_ratio": P, "moves": len(moves), "exact": bool(exact) and not variable_step and not jps}
    _check_lattice(grid, moves, level, connectivity, gamma, jps, exact)

    def search(turn):
        return _turn_search(query, moves, turn, allowed, 1.0 - P, jps, exact, step_divisor if variable_step else 0,
                            corner_cutting)

    back = None if reverse_of is None else _opposite_cells(query, reverse_of)
    lam_try = lam
    replans = []
    expanded_total = 0
    while True:
        turn = turn_costs(moves, lam_try, k, turn_kernel)
        reused = None
        if back is not None and lam_try == lam and info["exact"] and reversible(moves, turn):
            reused = _path_objective(grid, moves, turn, allowed, back)
        if reused is not None:
            (cells, obj), expanded = reused, 0
            info["reversed"] = True
        else:
            cells, obj, expanded = search(turn)
        expanded_total += expanded
        if len(cells) == 0:
            filters = ""
            if allowed is not None:
                band = "" if lim.h_min is None else f"with the altitude band [{lim.h_min:g}, {lim.h_max:g}] m and "
                filters = f"{band}climbs of at most {math.degrees(gamma):g} deg"
            return Found(cells, expanded_total, info=info, filters=filters)
        length = path_length(query, cells)
        if length <= lim.range_max:
            break
        replans.append({"lam": lam_try, "length_m": length})
        if lam_try == 0.0:
            raise NoPathError(
                f"improved_astar: the shortest path found is {length:.1f} m, longer than the range bound "
                f"{lim.range_max:g} m (Eq. 11), after re-planning with lam = {', '.join(str(r['lam']) for r in replans)}",
                status="range",
            )
        lam_try = lam_try / 2 if lam_try > 1e-3 else 0.0
        log.info("improved_astar: path %.1f m exceeds the range %.1f m; re-planning with lam=%g", length, lim.range_max, lam_try)
    # the cells the opposite query may take reversed: those of an exact search whose moves and
    # turn penalty are symmetric, not after a re-plan for the range (they are the least
    # objective at a smaller lam, not at lam)
    may_reverse = not replans and info["exact"] and reversible(moves, turn)
    info.update(objective_cells=obj, lam_used=lam_try, replans=replans,
                global_cells=np.asarray(cells) if may_reverse else None)
    return Found(cells, expanded_total, info=info)


register("improved_astar", **IMPROVED_ASTAR_OPTIONS)(plan_improved_astar)


def _opposite_cells(query: Query, cells) -> np.ndarray:
    """The cells (M, 3) of the opposite query's path, reversed: from this query's start cell
    to its goal cell (InputError naming ``reverse_of`` otherwise)."""
    try:
        c = np.asarray(cells, dtype=np.int64)
    except (TypeError, ValueError):
        raise InputError("reverse_of", f"expected the cells (M, 3) of the opposite query's path, got {cells!r}") from None
    if c.ndim != 2 or c.shape[1] != 3 or len(c) == 0:
        raise InputError("reverse_of", f"expected the cells (M, 3) of the opposite query's path, got shape {c.shape}")
    if not (np.array_equal(c[0], query.goal_cell) and np.array_equal(c[-1], query.start_cell)):
        raise InputError("reverse_of", f"the path runs from cell {c[0].tolist()} to {c[-1].tolist()}, not from this "
                                       f"query's goal {np.asarray(query.goal_cell).tolist()} to its start "
                                       f"{np.asarray(query.start_cell).tolist()}")
    return c[::-1].copy()


def _path_objective(grid, moves, turn, allowed, cells):
    """(cells, objective in cell lengths: length + turn penalties) of a cell path when every
    step is a legal move (a move of the set, every cell it needs inside and free, its
    destination on an allowed level), else None."""
    occ = grid.occupied
    index = {tuple(o): m for m, o in enumerate(moves.offsets.tolist())}
    K = len(moves)
    prev, obj = K, 0.0
    for a, b in zip(cells[:-1].tolist(), cells[1:].tolist()):
        m = index.get((b[0] - a[0], b[1] - a[1], b[2] - a[2]))
        if m is None or (allowed is not None and not allowed[b[2]]):
            return None
        for g in moves.guards[moves.guard_start[m]:moves.guard_start[m + 1]].tolist():
            q = (a[0] + g[0], a[1] + g[1], a[2] + g[2])
            if not all(0 <= q[i] < occ.shape[i] for i in range(3)) or occ[q]:
                return None
        obj += float(moves.cost[m]) + float(turn[prev, m])
        prev = m
    return cells, obj


def _check_lattice(grid, moves, level, connectivity, gamma, jps, exact):
    """JPS needs the full lattice; the exact search must fit the memory budget."""
    from .improved_astar import state_bytes

    if jps:
        full = 2 if grid.is_2d else 3
        if level != full:
            raise InputError("jps", f"jump-point pruning needs the full lattice (connectivity {8 if grid.is_2d else 26}), "
                                    f"got connectivity={connectivity!r}")
        if len(moves) != (8 if grid.is_2d else 26):
            raise InputError(
                "jps", "jump-point pruning needs the 26-connected lattice, but the climb bound of "
                f"{math.degrees(gamma):g} deg (limits.gamma_max) removes or replaces its steep moves; "
                "use jps=False, or limits with gamma_max_deg=90"
            )
    elif exact and state_bytes(grid.occupied.size, len(moves), True) > EXACT_STATE_BUDGET_BYTES:
        need = state_bytes(grid.occupied.size, len(moves), True) / 2**30
        raise InputError(
            "exact", f"the (cell, incoming move) search would need {need:.1f} GiB for {grid.occupied.size} cells x "
            f"{len(moves) + 1} directions; use exact=False (the paper's cell-state search) or a coarser grid"
        )


def _turn_search(query, moves, turn, allowed, h_weight, jps, exact, step_div, corner_cutting):
    """One search with the turn penalty: JPS on the lattice, or the (cell, incoming move) A*."""
    from .improved_astar import turn_astar_cells
    from .jps import jps_cells

    grid = query.grid
    if jps:
        return jps_cells(grid.occupied, query.start_cell, query.goal_cell, moves, turn=turn, allowed_z=allowed,
                         h_weight=h_weight, corner_cutting=corner_cutting)
    return turn_astar_cells(grid.occupied, query.start_cell, query.goal_cell, moves, turn, allowed, h_weight, exact,
                            step_div)


# ------------------------------------------------------------------------------ JPS
@register("jps", corner_cutting=False)
def _plan_jps(query: Query, corner_cutting):
    """Jump Point Search (Eq. 26) on the full lattice; optimal, like astar."""
    from .jps import jps_cells
    from .moves import move_set

    cc = flag("corner_cutting", corner_cutting)
    moves = move_set(query.grid.is_2d, cc)
    cells, _, expanded = jps_cells(query.grid.occupied, query.start_cell, query.goal_cell, moves, corner_cutting=cc)
    return Found(cells, expanded)


# --------------------------------------------------------------------------- Theta*
@register("theta_star", connectivity=None, corner_cutting=False)
def _plan_theta_star(query: Query, connectivity, corner_cutting):
    """Any-angle Theta*; every segment of the path has grid line of sight."""
    from .moves import move_set
    from .theta_star import theta_star_cells

    moves = move_set(query.grid.is_2d, flag("corner_cutting", corner_cutting), connectivity_level(query.grid, connectivity))
    cells, length, expanded = theta_star_cells(query.grid.occupied, query.start_cell, query.goal_cell, moves)
    return Found(cells, expanded, info={"length_cells": length})


# ------------------------------------------------------------------------------ APF
def _path_cells(grid, path) -> np.ndarray:
    """The cells (K, 3) of a polyline's points, consecutive repeats dropped."""
    cells = grid.world_to_cell(path)
    keep = np.ones(len(cells), bool)
    keep[1:] = np.any(np.diff(cells, axis=0) != 0, axis=1)
    return cells[keep]


def _run_field(query: Query, enhanced: bool, limits, **params) -> Found:
    from .apf import apf_path

    grid = query.grid
    lim = read_limits(limits)
    z_band = gamma = None
    if not grid.is_2d:
        altitude_mask(query, lim)
        z_band, gamma = _band(lim), float(lim.gamma_max)
    for name in ("influence", "step", "eta"):
        if name in params:
            params[name] = number(name, params[name], 0.0, above=True)
    if "step" in params and params["step"] > 0.8:
        raise InputError("step", f"expected at most 0.8 cells (the field's steps stay inside a cell's reach), got {params['step']!r}")
    params["patience"] = number("patience", params["patience"], 1, integer=True)
    params["max_iter"] = number("max_iter", params["max_iter"], 1, CAPS["iterations"], integer=True, none_ok=True)
    for name in ("memory_weight", "turn_weight"):
        if name in params:
            params[name] = number(name, params[name], 0.0)
    if "seed" in params:
        params["seed"] = number("seed", params["seed"], 0, integer=True)
    path, status, iters, n_virtual, n_jumps = apf_path(grid, query.start, query.goal, enhanced, z_band=z_band,
                                                        gamma_max=gamma, **params)
    info = {"iterations": iters, "virtual_targets": n_virtual, "random_jumps": n_jumps}
    if status != "success":
        name = "enhanced_apf" if enhanced else "apf"
        partial = SearchResult(path, _path_cells(grid, path), iters, 0.0, name, params, SearchStatus.STALLED, info)
        raise NoPathError(
            f"{name}: {status} at {np.round(path[-1], 3).tolist()} after {iters} iterations "
            f"({np.linalg.norm(path[-1] - query.goal):.2f} m from the goal)",
            status="stalled", partial=partial,
        )
    return Found(_path_cells(grid, path), iters, path=path, info=info)


@register("apf", influence=3.0, eta=2.0, step=0.5, patience=40, max_iter=None, limits=None)
def _plan_apf(query: Query, limits, **params):
    """The classic potential field (distances in cells). Stalls raise NoPathError(status="stalled")."""
    return _run_field(query, False, limits, **params)


@register("enhanced_apf", influence=3.0, eta=2.0, patience=40, max_iter=None, memory_weight=1.0,
          turn_weight=0.2, seed=0, limits=None)
def _plan_enhanced_apf(query: Query, limits, **params):
    """The enhanced potential field of section 4.2 (distances in cells); seeded."""
    return _run_field(query, True, limits, **params)


# --------------------------------------------------------------------------- hybrid
HYBRID_OPTIONS = dict(IMPROVED_ASTAR_OPTIONS, global_planner="improved_astar", local_planner="enhanced_apf",
                      refine=True, corner_radius=2.0, rdp_epsilon=1.0, influence=3.0, eta=2.0, seed=0)
#: the hybrid's stages (the paper's ablation, Table 8, swaps each for its standard form)
GLOBAL_PLANNERS = ("improved_astar", "astar")
LOCAL_PLANNERS = ("enhanced_apf", "apf")


def _corner_pieces(grid, waypoints, radius_cells, gamma, z_band, influence, eta, seed, enhanced=True):
    """Round every interior corner of the waypoints with the enhanced field: from a point
    ``radius`` before the corner, pursue the corner, hand over to a point ``radius`` after it.
    A refined piece replaces the two straight pieces only when the field reaches its end and the
    piece is no longer than they are; otherwise the global corner is kept. Returns the path and
    the number of corners refined."""
    from .apf import corner_field, field_problem

    # the corners' geometry on floats: numpy's per-call cost on 3-vectors was most of a
    # corner's time outside the field's kernel (the same arithmetic, element by element:
    # a 3-vector's norm is sqrt(x^2 + y^2 + z^2) summed in order, as numpy sums it)
    pts = np.asarray(waypoints, float).tolist()
    out = [pts[0]]
    refined = 0
    problem = field_problem(grid, enhanced, influence=influence, eta=eta, z_band=z_band, gamma_max=gamma)
    for i in range(1, len(pts) - 1):
        a, w, b = pts[i - 1], pts[i], pts[i + 1]
        wa = [a[0] - w[0], a[1] - w[1], a[2] - w[2]]
        wb = [b[0] - w[0], b[1] - w[1], b[2] - w[2]]
        la = math.sqrt(wa[0] * wa[0] + wa[1] * wa[1] + wa[2] * wa[2])
        lb = math.sqrt(wb[0] * wb[0] + wb[1] * wb[1] + wb[2] * wb[2])
        r = min(radius_cells * grid.resolution, 0.5 * la, 0.5 * lb)
        if r < 0.5 * grid.resolution:
            out.append(w)
            continue
        fa, fb = r / la, r / lb
        e = [w[0] + wa[0] * fa, w[1] + wa[1] * fa, w[2] + wa[2] * fa]
        x = [w[0] + wb[0] * fb, w[1] + wb[1] * fb, w[2] + wb[2] * fb]
        out.append(e)
        try:
            piece, status, *_ = corner_field(grid, problem, e, w, x, switch_radius=0.7 * r / grid.resolution,
                                             seed=seed + i, max_iter=int(40 * r / grid.resolution) + 200)
        except ValueError:
            status = "error"
        if status == "success" and np.linalg.norm(np.diff(piece, axis=0), axis=1).sum() <= 2 * r + 1e-9:
            out.extend(piece[1:-1].tolist())
            refined += 1
        else:
            out.append(w)
        out.append(x)
    out.append(pts[-1])
    return np.array(out), refined


@register("hybrid", **HYBRID_OPTIONS)
def _plan_hybrid(query: Query, global_planner, local_planner, refine, corner_radius, rdp_epsilon, influence, eta, seed,
                 **astar_options):
    """The paper's hybrid (Figure 3): improved A* for the global path, collision-aware RDP, the
    enhanced APF rounding its corners (the global waypoints as successive targets), RDP again.

    Every piece of the result has line of sight on the grid: the global pieces because RDP keeps
    only free chords, the refined ones because the field takes only free steps; a refined corner
    that stalls or comes out longer than the global one is dropped for the global corner.
    global_planner: ``"improved_astar"`` (the paper's, with its turn penalty ``lam``) or
    ``"astar"`` (standard A*: the same search with ``lam = 0``, so the band and the climb bound
    still hold); local_planner: ``"enhanced_apf"`` (section 4.2) or ``"apf"`` (the classic
    field, no memory, virtual targets or jumps): the ablation's variants (Table 8).
    corner_radius (cells): how far before and after a corner the refinement starts and ends;
    rdp_epsilon (cells): the RDP tolerance (Eq. 33).
    """
    from .rdp import simplify

    for name, value, valid in (("global_planner", global_planner, GLOBAL_PLANNERS),
                               ("local_planner", local_planner, LOCAL_PLANNERS)):
        if value not in valid:
            raise InputError(name, f"expected one of {', '.join(valid)}, got {value!r}")
    refine = flag("refine", refine)
    corner_radius = number("corner_radius", corner_radius, 0.0, above=True)
    rdp_epsilon = number("rdp_epsilon", rdp_epsilon, 0.0)
    influence, eta = number("influence", influence, 0.0, above=True), number("eta", eta, 0.0, above=True)
    seed = number("seed", seed, 0, integer=True)
    if global_planner == "astar":
        astar_options = dict(astar_options, lam=0.0)
    found = plan_improved_astar(query, **astar_options)
    if len(found.cells) == 0:
        return found
    grid = query.grid
    lim = read_limits(astar_options["limits"])
    gamma = None if grid.is_2d else float(lim.gamma_max)
    global_path = path_through(grid.cell_to_world(found.cells), query.start, query.goal)
    waypoints = simplify(grid, global_path, rdp_epsilon, gamma)
    info = dict(found.info, global_planner=global_planner, local_planner=local_planner,
                global_length=float(np.linalg.norm(np.diff(global_path, axis=0), axis=1).sum()),
                global_waypoints=len(waypoints), corners_refined=0)
    path = waypoints
    if refine and len(waypoints) > 2:
        z_band = None if grid.is_2d else _band(lim)
        rounded, info["corners_refined"] = _corner_pieces(grid, waypoints, float(corner_radius), gamma, z_band,
                                                          float(influence), float(eta), int(seed),
                                                          enhanced=local_planner == "enhanced_apf")
        path = simplify(grid, rounded, rdp_epsilon, gamma)
    return Found(_path_cells(grid, path), found.nodes_expanded, path=path, info=info)


# ------------------------------------------------------------------ sampling (OMPL)
SAMPLING_OPTIONS = dict(time_limit_s=1.0, iterations=None, seed=0, limits=None, planner_params=None)


def _run_sampling(query: Query, planner_name, time_limit_s, iterations, seed, limits, planner_params) -> Found:
    """An OMPL planner on the query (see :mod:`search.sampling`)."""
    grid = query.grid
    time_limit_s = number("time_limit_s", time_limit_s, 0.0, MAX_TIME_LIMIT_S, above=True)
    iterations = number("iterations", iterations, 1, CAPS["iterations"], integer=True, none_ok=True)
    seed = number("seed", seed, 0, integer=True)
    if planner_params is not None and not isinstance(planner_params, dict):
        raise InputTypeError("planner_params", f"expected an object of parameter -> value, got {planner_params!r}")
    lim = read_limits(limits)
    z_band = gamma = None
    if not grid.is_2d:
        altitude_mask(query, lim)  # the start and goal must be in the band
        z_band, gamma = _band(lim), float(lim.gamma_max)
    path, vertices = sampling_path(grid, query.start, query.goal, planner_name, time_limit_s, iterations, seed,
                                   z_band=z_band, gamma_max=gamma, params=planner_params)
    return Found(_path_cells(grid, path), vertices, path=path, info={"planner": planner_name, "tree_vertices": vertices})


@register("rrt_star", **SAMPLING_OPTIONS)
def _plan_rrt_star(query: Query, **options):
    """OMPL's RRT* with the path-length objective (the paper's RRT*). ``nodes_expanded``: the
    tree's vertices. Reproducible with ``iterations`` (see :mod:`search.sampling`)."""
    return _run_sampling(query, "RRTstar", **options)


@register("informed_rrt_star", **SAMPLING_OPTIONS)
def _plan_informed_rrt_star(query: Query, **options):
    """OMPL's Informed RRT* (samples the ellipse of the best path so far once there is one)."""
    return _run_sampling(query, "InformedRRTstar", **options)


@register("ompl", planner="RRTConnect", **SAMPLING_OPTIONS)
def _plan_ompl(query: Query, planner, **options):
    """Any geometric planner of OMPL by name (``planner="BITstar"``), its parameters through
    ``planner_params`` ({"range": 5.0} calls ``setRange(5.0)``); an unknown planner or
    parameter is an input error listing the valid ones."""
    if not isinstance(planner, str):
        raise InputTypeError("planner", f"expected an OMPL planner name, got {planner!r}")
    return _run_sampling(query, planner, **options)


# ------------------------------------------------------------------ metaheuristics
VIA_OPTIONS = dict(via_points=8, collision=50.0, lam=0.0, shortcut=True, seed=0, limits=None)
GA_OPTIONS = dict(VIA_OPTIONS, population=50, generations=99, tournament=3, crossover_rate=0.9, mutation_rate=0.2,
                  mutation_scale=0.05, elite=2)
PSO_OPTIONS = dict(VIA_OPTIONS, via_points=6, particles=40, iterations=150, inertia=0.9, inertia_end=0.4,
                   cognitive=1.5, social=1.5, max_velocity=0.1, neighbours=2)


def _via_problem(query: Query, limits, via_points, collision, lam, seed):
    """What the via-point searches share, validated: the grid in cell units, its box, the band and
    climb bound as cell-unit filters."""
    grid = query.grid
    lim = read_limits(limits)
    lo = np.zeros(3)
    hi = np.asarray(grid.shape, float)
    z_lo, z_hi, tan_g = -1e18, 1e18, -1.0
    if not grid.is_2d:
        altitude_mask(query, lim)
        band = _band(lim)
        if band is not None:
            z_lo = (band[0] - grid.origin[2]) / grid.resolution
            z_hi = (band[1] - grid.origin[2]) / grid.resolution
            lo[2], hi[2] = max(lo[2], z_lo), min(hi[2], z_hi)
        tan_g = math.tan(min(float(lim.gamma_max), math.pi / 2 - 1e-9))
    start, goal = grid.to_units(query.start), grid.to_units(query.goal)
    if grid.is_2d:
        start[2] = goal[2] = 0.5
    common = dict(collision=number("collision", collision, 0.0, above=True), lam=number("lam", lam, 0.0),
                  z_lo=float(z_lo), z_hi=float(z_hi), tan_g=float(tan_g), seed=number("seed", seed, 0, integer=True))
    return np.ascontiguousarray(grid.occupied), start, goal, lo, hi, number("via_points", via_points, 1, CAPS["via_points"], integer=True), common


def _shortened(query: Query, path, shortcut, limits):
    """The path after line-of-sight shortcutting (:func:`search.rdp.shortcut`) when asked for:
    the standard post-smoothing of metaheuristic and grid-walk paths (the paper's GA, PSO and
    ACO rows have 1.5-15 turns, not a raw walk's 60)."""
    if not flag("shortcut", shortcut):
        return path
    from .rdp import shortcut as shorten  # numba

    grid = query.grid
    return shorten(grid, path, None if grid.is_2d else float(read_limits(limits).gamma_max))


def _via_found(query: Query, name, via, feasible, evaluations, budget, shortcut, limits) -> Found:
    grid = query.grid
    if not feasible:
        raise NoPathError(f"{name}: no feasible path from start {query.start.tolist()} to goal {query.goal.tolist()} "
                          f"after {budget} ({evaluations} fitness evaluations)", status="no_path")
    path = np.vstack([query.start, via * grid.resolution + grid.origin, query.goal])
    if grid.is_2d:
        path[:, 2] = query.start[2]
    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12])
    path = _shortened(query, path[keep], shortcut, limits)
    return Found(_path_cells(grid, path), evaluations, path=path, info={"fitness_evaluations": evaluations})


@register("ga", **GA_OPTIONS)
def _plan_ga(query: Query, limits, via_points, collision, lam, shortcut, seed, population, generations, tournament,
             crossover_rate, mutation_rate, mutation_scale, elite):
    """The genetic algorithm over via-point paths (:mod:`search.ga`): via_points K (8),
    population (50), generations (99: 50 x 100 = the 5000 fitness evaluations of the paper's
    Table 5 GA), tournament size (3), crossover_rate (0.9),
    mutation_rate per via point (0.2), mutation_scale (0.05 of the world's extent), elite (2),
    collision weight per cell of depth in obstacles (50), lam the turn penalty weight (0),
    shortcut (True: the best path shortened by line of sight, :func:`search.rdp.shortcut`),
    seed. ``nodes_expanded``: fitness evaluations (population x (generations + 1)). No feasible path
    after the generations is ``NoPathError(status="no_path")``."""
    from .ga import ga_path  # numba fitness: compiled on first use

    occ, s, t, lo, hi, k, common = _via_problem(query, limits, via_points, collision, lam, seed)
    population = number("population", population, 4, CAPS["population"], integer=True)
    elite = number("elite", elite, 0, population - 1, integer=True)
    generations = number("generations", generations, 0, CAPS["iterations"], integer=True)
    check_count("generations", population * (generations + 1), "evaluations")
    via, _, feasible, evals = ga_path(
        occ, s, t, lo, hi, query.grid.is_2d, population=population, generations=generations, via_points=k,
        tournament=number("tournament", tournament, 1, integer=True),
        crossover_rate=number("crossover_rate", crossover_rate, 0.0, 1.0),
        mutation_rate=number("mutation_rate", mutation_rate, 0.0, 1.0),
        mutation_scale=number("mutation_scale", mutation_scale, 0.0), elite=elite, **common)
    return _via_found(query, "ga", via, feasible, evals, f"{generations} generations", shortcut, limits)


@register("pso", **PSO_OPTIONS)
def _plan_pso(query: Query, limits, via_points, collision, lam, shortcut, seed, particles, iterations, inertia, inertia_end,
              cognitive, social, max_velocity, neighbours):
    """Particle swarm optimisation over via-point paths (:mod:`search.pso`): via_points K (6),
    particles (40), iterations (150), inertia falling linearly from ``inertia`` (0.9) to
    ``inertia_end`` (0.4), cognitive and social coefficients (1.5 each), max_velocity (0.1 of
    the world's extent per iteration), neighbours n (2: each particle follows the best of the
    ring i - n .. i + n; 0: the global best), collision (50), lam (0), shortcut (True, as for
    GA), seed. ``nodes_expanded``: fitness evaluations (particles x (iterations + 1)). No feasible
    path after the iterations is ``NoPathError(status="no_path")``."""
    from .pso import pso_path  # numba fitness: compiled on first use

    occ, s, t, lo, hi, k, common = _via_problem(query, limits, via_points, collision, lam, seed)
    particles = number("particles", particles, 2, CAPS["population"], integer=True)
    iterations = number("iterations", iterations, 0, CAPS["iterations"], integer=True)
    check_count("iterations", particles * (iterations + 1), "evaluations")
    via, _, feasible, evals = pso_path(
        occ, s, t, lo, hi, query.grid.is_2d, particles=particles, iterations=iterations, via_points=k,
        inertia=number("inertia", inertia, 0.0), inertia_end=number("inertia_end", inertia_end, 0.0), cognitive=number("cognitive", cognitive, 0.0),
        social=number("social", social, 0.0), max_velocity=number("max_velocity", max_velocity, 0.0, above=True),
        neighbours=number("neighbours", neighbours, 0, integer=True), **common)
    return _via_found(query, "pso", via, feasible, evals, f"{iterations} iterations", shortcut, limits)


ACO_OPTIONS = dict(ants=20, iterations=50, alpha=1.0, beta=16.0, rho=0.3, q=100.0, elite=5.0, max_steps=None,
                   corner_cutting=False, shortcut=True, seed=0, limits=None)


@register("aco", **ACO_OPTIONS)
def _plan_aco(query: Query, ants, iterations, alpha, beta, rho, q, elite, max_steps, corner_cutting, shortcut, seed,
              limits):
    """Ant colony optimisation on the move graph (:mod:`search.aco`): ants (20) per iteration,
    iterations (50), alpha (1, the pheromone's weight), beta (16, the heuristic's: the goal
    pull that keeps 26-connected walks from wandering), rho (0.3, evaporation), q (100, the
    deposit scale: q / path length in cells), elite (5, the best walk's extra deposits),
    max_steps per ant (default 10 x the grid's largest side), corner_cutting, shortcut (True:
    the best walk shortened by line of sight, :func:`search.rdp.shortcut`; False: the bare
    walk), seed, limits (the band and climb bound in 3-D, as for improved A*).
    ``nodes_expanded``: ant steps over all ants and iterations. No ant reaching the goal is
    ``NoPathError(status="no_path")``."""
    from .aco import aco_cells  # numba: compiled on first use
    from .moves import move_set

    grid = query.grid
    lim = read_limits(limits)
    allowed, gamma = (None, None) if grid.is_2d else (altitude_mask(query, lim), float(lim.gamma_max))
    moves = move_set(grid.is_2d, flag("corner_cutting", corner_cutting), None, gamma)
    ants = number("ants", ants, 1, CAPS["population"], integer=True)
    iterations = number("iterations", iterations, 1, CAPS["iterations"], integer=True)
    check_count("iterations", ants * iterations, "evaluations")
    if max_steps is not None:  # a walk never enters a cell twice: more steps than cells add nothing
        max_steps = number("max_steps", max_steps, 1, grid.occupied.size, integer=True)
    cells, _, steps = aco_cells(
        grid.occupied, query.start_cell, query.goal_cell, moves, allowed, ants=ants, iterations=iterations,
        alpha=number("alpha", alpha, 0.0),
        beta=number("beta", beta, 0.0), rho=number("rho", rho, 0.0, 1.0), q=number("q", q, 0.0, above=True),
        elite=number("elite", elite, 0.0),
        max_steps=10 * max(grid.shape) if max_steps is None else max_steps,
        seed=number("seed", seed, 0, integer=True))
    if len(cells) == 0:
        raise NoPathError(f"aco: no ant reached goal {query.goal.tolist()} from start {query.start.tolist()} in "
                          f"{iterations} iterations of {ants} ants ({steps} steps)", status="no_path")
    path = _shortened(query, path_through(grid.cell_to_world(cells), query.start, query.goal), shortcut, limits)
    return Found(_path_cells(grid, path), steps, path=path, info={"ant_steps": steps})
