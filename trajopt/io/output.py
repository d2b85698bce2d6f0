"""The one output formatter: the trajectory JSON, the CSV of samples and the top-view figure."""

from __future__ import annotations

import io
import json

import numpy as np
import orjson

from ..metrics import path_metrics
from ..mission import summary
from .plotting import plot_world_top
from .task import Solution

__all__ = ["output_document", "document_text", "csv_text", "figure_png"]


def output_document(sol: Solution, waypoints, dt: float) -> dict:
    """The output file's content (JSON-ready): see ``trajopt solve --help``."""
    traj, world, path, limits, planning_s = sol.trajectory, sol.world, sol.path, sol.limits, sol.planning_time_s
    s = traj.sample(dt)
    m = path_metrics(np.asarray(path, float))
    doc = {
        "status": "success",
        "duration_s": traj.duration,
        "length_m": traj.length(),
        "planning_time_s": planning_s,
        "waypoints": np.asarray(waypoints, float).tolist(),
        "dt": dt,
        "samples": {"t": s["t"].tolist(), "p": s["p"].tolist(), "v": s["v"].tolist(), "a": s["a"].tolist()},
        "constraints": traj.report.to_dict(),
        "metrics": {"L": m["L"], "N": m["N"], "T": planning_s, "S": m["S"], "1-S": 1.0 - m["S"], "C": m["C"], "A": m["A"]},
        "limits": limits.to_dict(),
        "segments": {"durations": traj.durations.tolist(), "coeffs": traj.coeffs.tolist(),
                     "basis": "p_i(s) = sum_k coeffs[i][axis][k] s^k, s = (t - t_i) / durations[i] in [0, 1]"},
        "path": np.asarray(path, float).tolist(),
    }
    if sol.mission is not None:
        doc["waypoints"] = sol.mission.visited_points().tolist()
        doc["mission"] = summary(sol.mission, dt)
    if world is not None:
        doc["world"] = {"name": world.name, "boxes": np.asarray(world.boxes, float).tolist(),
                        **({"polygons": [pr.to_dict() for pr in world.prisms]} if world.prisms else {}),
                        "domains": [{"name": d.name, "size": d.grid.size.tolist(), "resolution": d.grid.resolution,
                                     "origin": d.grid.origin.tolist()} for d in world.domains]}
    return doc


def document_text(doc: dict) -> str:
    """The output document as JSON text: one top-level field per line (readable at a glance),
    each value compact. orjson writes it: 0.027 s for the mission's 31 000 samples, against
    0.23 s with the standard library's C encoder (and 0.67 s with ``indent``); the same values
    (each float its shortest round-trip form)."""
    fields = [f"{json.dumps(k)}: {_compact(v)}" for k, v in doc.items()]
    return "{\n" + ",\n".join(fields) + "\n}\n"


def _compact(value) -> str:
    try:
        return orjson.dumps(value).decode()
    except TypeError:  # what orjson does not take (an integer beyond 64 bits): the standard encoder
        return json.dumps(value, separators=(",", ":"))


def csv_text(traj, dt: float) -> str:
    """The samples as CSV: t,x,y,z,vx,vy,vz,ax,ay,az."""
    s = traj.sample(dt)
    rows = np.column_stack([s["t"], s["p"], s["v"], s["a"]])
    buf = io.StringIO()
    buf.write("t,x,y,z,vx,vy,vz,ax,ay,az\n")
    np.savetxt(buf, rows, delimiter=",", fmt="%.9g")
    return buf.getvalue()


def figure_png(traj, world, dt: float) -> bytes:
    """A top view of the trajectory (in its world, when there is one) as PNG bytes."""
    from matplotlib.figure import Figure  # matplotlib: loaded only when a figure is asked for

    p = traj.sample(dt)["p"]
    if world is not None:
        fig = plot_world_top(world, path=p, title="trajopt: planned trajectory (top view)")
    else:
        fig = Figure(figsize=(6, 5))
        ax = fig.add_subplot()
        ax.plot(p[:, 0], p[:, 1], color="tab:red")
        w = traj.waypoints
        ax.plot(w[:, 0], w[:, 1], "ko", ms=4)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title("trajopt: planned trajectory (top view)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    return buf.getvalue()
