"""One self-contained interactive page per result (plotly, its JavaScript embedded: it opens
offline, with no server): the world's obstacles as light 3-D solids at true aspect ratio, the
trajectory as a line coloured by the quantity picked from the page's menu (speed, lateral
acceleration, swing angle, heading rate, climb angle), the waypoints and named points labelled,
the ascent and descent columns marked, hovering a point showing its time, position, speed,
lateral acceleration and swing; below, the time profiles with their bounds, and the report as a
table.

The line is decimated to at most :data:`MAX_LINE_POINTS` points, keeping every sample that is
the worst of a quantity over its stretch (so the worst speed and lateral acceleration shown are
the trajectory's own on its samples); the mission's page stays well under 10 MB.
"""

from __future__ import annotations

import json
import math

import numpy as np

from constraints import Kinematics
from constraints.kinematics import JUDGING_SPEED

__all__ = ["trajectory_page", "decimate", "QUANTITIES", "MAX_LINE_POINTS"]

#: the most points of the 3-D line (a 1600 s flight sampled every 0.05 s has 32 000)
MAX_LINE_POINTS = 4000

#: the quantities the line can be coloured by: name -> (label, unit)
QUANTITIES = {"speed": ("speed", "m/s"), "lateral": ("lateral acceleration", "m/s^2"), "swing": ("swing angle", "deg"),
              "heading_rate": ("heading rate", "deg/s"), "climb": ("climb angle", "deg")}


def _quantities(s) -> dict:
    k = Kinematics(s["v"], s["a"])
    judged_h, judged = k.judged_horizontally(JUDGING_SPEED), k.judged(JUDGING_SPEED)
    return {"speed": k.speed, "lateral": k.lateral_acceleration,
            "swing": np.degrees(np.where(judged_h, k.swing_angle(), 0.0)),
            "heading_rate": np.degrees(np.where(judged_h, k.heading_rate, 0.0)),
            "climb": np.degrees(np.where(judged, k.climb_angle, 0.0))}


def decimate(values: dict, n: int, max_points: int = MAX_LINE_POINTS) -> np.ndarray:
    """Sorted sample indices (at most about max_points): evenly spaced, plus in each of the
    stretches between them the sample where each quantity (name -> (n,) array) is largest, and
    the first and last."""
    if n <= max_points:
        return np.arange(n)
    stride = int(math.ceil(n * (1 + len(values)) / max_points))
    keep = set(range(0, n, stride)) | {n - 1}
    for arr in values.values():
        for a in range(0, n, stride):
            keep.add(a + int(np.argmax(arr[a:a + stride])))
    return np.array(sorted(keep))


def _box_mesh(boxes) -> dict:
    """One Mesh3d of every box (8 vertices, 12 triangles each)."""
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])
    tri = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                    [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    b = np.asarray(boxes, float).reshape(-1, 6)
    v = b[:, None, :3] + corners[None] * (b[:, None, 3:] - b[:, None, :3])
    f = tri[None] + 8 * np.arange(len(b))[:, None, None]
    v, f = v.reshape(-1, 3), f.reshape(-1, 3)
    return dict(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2])


def _prism_mesh(prisms) -> dict:
    """One Mesh3d of every prism: its walls and a fan roof (and floor)."""
    xs, ys, zs, ii, jj, kk = [], [], [], [], [], []
    base = 0
    for pr in prisms:
        r = pr.ring
        m = len(r)
        for z in (pr.z_low, pr.z_high):
            xs.extend(r[:, 0])
            ys.extend(r[:, 1])
            zs.extend([z] * m)
        for q in range(m):  # walls
            a, b = base + q, base + (q + 1) % m
            ii += [a, a]
            jj += [b, b + m]
            kk += [b + m, a + m]
        for q in range(1, m - 1):  # floor and roof fans
            ii += [base, base + m]
            jj += [base + q, base + m + q]
            kk += [base + q + 1, base + m + q + 1]
        base += 2 * m
    return dict(x=xs, y=ys, z=zs, i=ii, j=jj, k=kk)


def trajectory_page(traj, world=None, limits=None, points: dict | None = None, waypoints=None, columns=(),
                    dt: float = 0.05, title: str = "trajopt") -> str:
    """The page's HTML text. traj: the trajectory (its ``report`` in the table); world: its
    obstacles (boxes and prisms); limits: the bounds drawn on the profiles; points: named
    points (start, delivery points) to label; waypoints (M, 3); columns: (t0, t1) windows of
    the exempt ascent and descent columns."""
    import plotly.graph_objects as go  # heavy: imported when a page is asked for
    from plotly.subplots import make_subplots

    s = traj.sample(dt)
    q = _quantities(s)
    idx = decimate({"speed": q["speed"], "lateral": q["lateral"], "swing": q["swing"]}, len(s["t"]))
    t, p = s["t"][idx], s["p"][idx]
    qd = {k: v[idx] for k, v in q.items()}
    fig = make_subplots(rows=4, cols=1, row_heights=[0.58, 0.14, 0.14, 0.14], vertical_spacing=0.04,
                        specs=[[{"type": "scene"}], [{"type": "xy"}], [{"type": "xy"}], [{"type": "xy"}]],
                        subplot_titles=("", "speed (m/s)", "lateral acceleration (m/s^2)", "swing angle (deg)"))
    if world is not None:
        if len(world.boxes):
            fig.add_trace(go.Mesh3d(**_box_mesh(world.boxes), color="lightsteelblue", opacity=0.35, name="obstacles",
                                    hoverinfo="skip", flatshading=True), row=1, col=1)
        if getattr(world, "prisms", ()):
            fig.add_trace(go.Mesh3d(**_prism_mesh(world.prisms), color="burlywood", opacity=0.4, name="buildings",
                                    hoverinfo="skip", flatshading=True), row=1, col=1)
    hover = np.column_stack([t, qd["speed"], qd["lateral"], qd["swing"]])
    first = "speed"
    fig.add_trace(go.Scatter3d(
        x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name="trajectory",
        line=dict(width=6, color=qd[first], colorscale="Turbo", colorbar=dict(title=QUANTITIES[first][1], x=1.02, len=0.55,
                                                                             y=0.72)),
        customdata=hover,
        hovertemplate="t %{customdata[0]:.2f} s<br>x %{x:.1f} y %{y:.1f} z %{z:.1f} m<br>speed %{customdata[1]:.2f} "
                      "m/s<br>lateral %{customdata[2]:.2f} m/s^2<br>swing %{customdata[3]:.1f} deg<extra></extra>"),
        row=1, col=1)
    line_index = len(fig.data) - 1
    for a, b in columns:
        inside = (s["t"] >= a) & (s["t"] <= b)
        if inside.any():
            c = s["p"][inside]
            fig.add_trace(go.Scatter3d(x=c[:, 0], y=c[:, 1], z=c[:, 2], mode="lines", name="ascent/descent column",
                                       line=dict(width=12, color="purple"), opacity=0.5, hoverinfo="skip",
                                       showlegend=False), row=1, col=1)
    labels = dict(points or {})
    if waypoints is not None:
        for i, w in enumerate(np.asarray(waypoints, float).reshape(-1, 3)):
            labels.setdefault(f"waypoints[{i}]", w)
    if labels:
        xyz = np.array([np.asarray(v, float) for v in labels.values()])
        fig.add_trace(go.Scatter3d(x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2], mode="markers+text", text=list(labels),
                                   name="points", marker=dict(size=4, color="black"), textposition="top center"),
                      row=1, col=1)
    bounds = {"speed": getattr(limits, "v_max", None), "lateral": getattr(limits, "a_lat_max", None), "swing": None}
    for row, key in ((2, "speed"), (3, "lateral"), (4, "swing")):
        fig.add_trace(go.Scatter(x=t, y=qd[key], mode="lines", name=QUANTITIES[key][0], line=dict(width=1),
                                 showlegend=False), row=row, col=1)
        if bounds[key] is not None:
            fig.add_hline(y=bounds[key], line=dict(color="red", dash="dash", width=1), row=row, col=1)
        for a, b in columns:
            fig.add_vrect(x0=a, x1=b, fillcolor="purple", opacity=0.12, line_width=0, row=row, col=1)
    buttons = [dict(label=QUANTITIES[k][0], method="restyle",
                    args=[{"line.color": [qd[k].tolist()], "line.colorbar.title.text": QUANTITIES[k][1]}, [line_index]])
               for k in QUANTITIES]
    fig.update_layout(title=title, height=1200, scene=dict(aspectmode="data", xaxis_title="x (m)", yaxis_title="y (m)",
                                                           zaxis_title="z (m)"),
                      updatemenus=[dict(buttons=buttons, direction="down", x=0.55, y=1.05, xanchor="left",
                                        showactive=True)],
                      margin=dict(l=20, r=20, t=60, b=20))
    fig.update_xaxes(title_text="time (s)", row=4, col=1)
    report = getattr(traj, "report", None) or {}
    rows = "".join(f"<tr><td>{name}</td><td>{c.worst:.4g}</td><td>{c.limit:.4g}</td><td>{'yes' if c.ok else 'NO'}</td></tr>"
                   for name, c in report.items())
    table = ("<table id='report' style='border-collapse:collapse;font:13px sans-serif;margin:10px'>"
             "<tr><th>bound</th><th>worst</th><th>limit</th><th>ok</th></tr>" + rows + "</table>")
    data = json.dumps({"report": {n: c.to_dict() for n, c in report.items()},
                       "worst": {"speed": float(q["speed"].max()), "lateral": float(q["lateral"].max())}})
    body = fig.to_html(full_html=False, include_plotlyjs=True, div_id="trajectory")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>" + title + "</title></head><body>" + body
            + table + "<script type='application/json' id='trajopt-data'>" + data + "</script></body></html>")
