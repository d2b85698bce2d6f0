"""The mission as plain data (JSON-ready), beside the paper's hybrid rows of Tables 5-7."""

from __future__ import annotations

import math

import numpy as np

from ..metrics import path_metrics, payload_metrics, slow_in_mid_air_s
from ..paper import TABLE5, TABLE6, TABLE7
from ..timing.toppra_reference import reference_duration
from .result import LegKind, MissionResult

__all__ = ["summary", "add_reference", "PAPER_HYBRID"]


#: the paper's hybrid A*-APF rows (mean over its runs): Table 5 indoor, Table 6 outdoor,
#: Table 7 overall; "1-S" is the tables' smoothness column (it falls as paths get smoother).
PAPER_HYBRID = {part: {k: cell[0] for k, cell in table["hybrid"].items()}
                for part, table in (("indoor", TABLE5), ("outdoor", TABLE6), ("overall", TABLE7))}


def add_reference(m: MissionResult) -> float:
    """toppra's time-optimal duration on each flight's own curve, recorded in the flights'
    ``reference_duration_s`` (planning does not run it: it is the yardstick the summary's
    ``reference_flight_time_s`` and the 1.05x target are measured by); returns the mission's
    reference flight time (s), the hovers added."""
    for t in m.flight_trajectories:
        if t.reference_duration_s is None:
            t.reference_duration_s = reference_duration(t, m.limits)
    return _reference_flight_time(m)


def _reference_flight_time(m: MissionResult):
    if not all(t.reference_duration_s for t in m.flight_trajectories):
        return None
    return (sum(t.reference_duration_s for t in m.flight_trajectories)
            + m.trajectory.duration - sum(t.duration for t in m.flight_trajectories))


def summary(m: MissionResult, dt: float = 0.05) -> dict:
    """The mission as plain data (JSON-ready): options, flights, arrivals, junctions, the climb-
    exempt columns, the altitude band in force over time (so the output can be re-checked per
    domain without trajopt), each leg with its metrics, the paper's parts (indoor: start -> indoor goal;
    outdoor: take-off -> deliveries -> take-off; overall: indoor + exit + ascent + outdoor, as
    the paper's Table 7 adds them) and the whole mission, and the payload figures on samples
    every dt seconds. Metrics are on the planner's polylines after RDP; T of a part is its
    legs' search time, T of the whole mission every stage (search, corridor, QP, NLP, retiming,
    checks)."""

    def row(points, T):
        r = path_metrics(points)
        return {"L": r["L"], "N": r["N"], "T": T, "S": r["S"], "1-S": 1.0 - r["S"], "C": r["C"], "A": r["A"]}

    indoor = m.legs_of(LegKind.INDOOR, start="start")  # the paper's indoor leg: start -> indoor goal
    outdoor = m.legs_of(LegKind.OUTDOOR)
    overall = [leg for leg in m.legs if leg in indoor + m.legs_of(LegKind.EXIT, LegKind.ASCENT) + outdoor]
    parts = {
        "indoor": row(m.leg_path(indoor), sum(leg.search_s for leg in indoor)),
        "outdoor": row(m.leg_path(outdoor), sum(leg.search_s for leg in outdoor)),
        "overall": row(m.leg_path(overall), sum(leg.search_s for leg in indoor + outdoor)),
        "whole mission": row(m.path(), m.planning_time_s),
    }
    s = m.trajectory.sample(dt)
    pay = payload_metrics(s, m.obstacles)
    stops = np.array(list(m.points.values()) + [m.trajectory.position([a])[0] for a, _ in m.columns])
    slow_s = slow_in_mid_air_s(s, dt, stops)
    drift = 0.0
    for a, b in m.columns:
        p = m.trajectory.position(np.linspace(a, b, 2001))
        axis = m.trajectory.position([a])[0][:2]
        drift = max(drift, float(np.abs(p[:, :2] - axis).max()))  # per axis, as the box bounds it
    return {
        "options": m.options.to_dict(),
        "flights": [{"name": f.name, "t_start": f.t_start, "t_end": f.t_end} for f in m.flights],
        "arrivals": m.arrivals,
        "junctions": [{"between": j.between, "t": j.t} for j in m.junctions],
        "climb_exempt": [{"t_start": a, "t_end": b, "note": "vertical column: climb angle not judged; ascent_speed and "
                          "ascent_acceleration bound it"} for a, b in m.columns],
        "altitude_bands": [{"t_start": w.t_start, "t_end": w.t_end, "low": w.low, "high": w.high} for w in m.altitude_bands],
        "legs": [{"name": leg.name, "domain": leg.domain, "search_s": leg.search_s, "nodes_expanded": leg.nodes_expanded,
                  **row(leg.path, leg.search_s)} for leg in m.legs],
        "parts": parts,
        "paper_hybrid": PAPER_HYBRID,
        "payload": {"a_lat_max": pay["a_lat_max"], "swing_angle_max_deg": math.degrees(pay["swing_angle_max"]),
                    "heading_rate_max_deg_s": math.degrees(pay["heading_rate_max"]),
                    "climb_angle_max_deg": math.degrees(m.report["climb_angle"].worst),
                    "clearance_min": m.report["clearance"].worst, "speed_max": pay["speed_max"]},
        "slow_in_mid_air_s": slow_s,
        "column_drift_m": drift,
        "stages_s": m.stages,
        "workers": m.workers,
        "flight_time_s": m.trajectory.duration,
        # toppra's time-optimal profile on each flight's own curve (the hovers added): a lower
        # bound, there when add_reference ran (None otherwise)
        "reference_flight_time_s": _reference_flight_time(m),
        "planning_time_s": m.planning_time_s,
    }
