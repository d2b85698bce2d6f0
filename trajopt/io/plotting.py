"""Figures of worlds and paths. matplotlib is imported here, lazily, never by the library core.

Functions draw into a given Axes (or make their own Figure, without pyplot, so nothing depends
on a display or a global backend) and return the Figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from constraints import Kinematics
from constraints.kinematics import G

__all__ = ["plot_world_3d", "plot_world_top", "world_figures", "plot_profiles", "mission_figures"]

_POINT_STYLE = {
    "start": ("o", "tab:green"),
    "goal": ("*", "tab:red"),
    "indoor_goal": ("*", "tab:red"),
    "transition": ("s", "tab:purple"),
    "takeoff": ("^", "tab:purple"),
}


def _figure(ax, projection=None, figsize=(7, 6)):
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=110)
    ax = fig.add_subplot(111, projection=projection)
    return fig, ax


def _box_faces(b):
    x0, y0, z0, x1, y1, z1 = b
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    idx = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 3, 7, 4]]
    return [v[i] for i in idx]


def _is_roof(b) -> bool:
    return b[2] > 0 and (b[5] - b[2]) < 0.5


def _select(boxes, bounds):
    if bounds is None:
        return boxes
    (x0, y0), (x1, y1) = bounds
    keep = (boxes[:, 3] > x0) & (boxes[:, 0] < x1) & (boxes[:, 4] > y0) & (boxes[:, 1] < y1)
    return boxes[keep]


def _points(world, bounds):
    out = {}
    for name, p in world.points.items():
        p = np.asarray(p, float)
        if bounds is not None:
            (x0, y0), (x1, y1) = bounds
            if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1):
                continue
        out[name] = p
    return out


def plot_world_3d(world, ax=None, path=None, bounds=None, zlim=None, z_scale=None, title=None):
    """3-D view of the world's obstacle boxes (coloured by height), points and an optional path (M, 3).

    bounds: ((xmin, ymin), (xmax, ymax)) to zoom on part of the world; zlim: (zmin, zmax);
    z_scale: vertical exaggeration of the box aspect (default: keeps a flat city readable).
    """
    import matplotlib
    from matplotlib import colors
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig, ax = _figure(ax, projection="3d")
    boxes = _select(world.boxes, bounds)
    zmax = float(max(boxes[:, 5].max(), 1.0)) if len(boxes) else 1.0
    norm = colors.Normalize(0, 1.25 * zmax)
    cmap = matplotlib.colormaps["viridis"]
    solid = [b for b in boxes if not _is_roof(b)]
    faces, face_colors = [], []
    for b in solid:
        f = _box_faces(b)
        thin = min(b[3] - b[0], b[4] - b[1]) < 1.5  # walls: see through them
        rgba = cmap(norm(b[5]))
        faces.extend(f)
        face_colors.extend([(*rgba[:3], 0.12 if thin else 0.8)] * len(f))
    if faces:
        ax.add_collection3d(Poly3DCollection(faces, facecolors=face_colors, edgecolors=(0, 0, 0, 0.25), linewidths=0.2))
    roofs = [f for b in boxes if _is_roof(b) for f in _box_faces(b)[1:2]]
    if roofs:
        ax.add_collection3d(Poly3DCollection(roofs, facecolors=(0.6, 0.6, 0.6, 0.08), edgecolors=(0.3, 0.3, 0.3, 0.4), linewidths=0.3))
    for name, p in _points(world, bounds).items():
        marker, color = _POINT_STYLE.get(name, ("D", "tab:orange"))
        ax.scatter(*p, marker=marker, color=color, s=40, depthshade=False, zorder=5)
        ax.text(p[0], p[1], p[2], f" {name}", fontsize=7)
    for boundary in world.boundaries:
        q = boundary.path
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color="tab:purple", lw=1.2, ls="--")
    if path is not None:
        path = np.asarray(path, float)
        ax.plot(path[:, 0], path[:, 1], path[:, 2], color="tab:red", lw=1.4)
    lo, hi = _extent(world, bounds)
    if zlim is not None:
        lo[2], hi[2] = zlim
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    span = hi - lo
    if z_scale is None:
        z_scale = max(1.0, 0.25 * max(span[0], span[1]) / span[2])
    ax.set_box_aspect((span[0], span[1], span[2] * z_scale))
    ax.view_init(elev=35, azim=-60)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title or f"{world.name}: 3-D view")
    return fig


def plot_world_top(world, ax=None, path=None, bounds=None, title=None):
    """Top view: footprints coloured by height, points labelled, optional path (M, 3)."""
    from matplotlib import colors
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    import matplotlib

    fig, ax = _figure(ax, figsize=(7, 6.2))
    boxes = _select(world.boxes, bounds)
    solid = np.array([b for b in boxes if not _is_roof(b)]).reshape(-1, 6)
    zmax = float(max(solid[:, 5].max(), 1.0)) if len(solid) else 1.0
    norm = colors.Normalize(0, 1.25 * zmax)
    cmap = matplotlib.colormaps["viridis"]
    rects = [Rectangle((b[0], b[1]), b[3] - b[0], b[4] - b[1]) for b in solid]
    pc = PatchCollection(rects, cmap=cmap, norm=norm, edgecolor="k", linewidth=0.3)
    pc.set_array(solid[:, 5])
    ax.add_collection(pc)
    fig.colorbar(pc, ax=ax, label="obstacle top (m)", shrink=0.8)
    for name, p in _points(world, bounds).items():
        marker, color = _POINT_STYLE.get(name, ("D", "tab:orange"))
        ax.plot(p[0], p[1], marker=marker, color=color, ms=7, mec="k", mew=0.5)
        ax.annotate(name, p[:2], textcoords="offset points", xytext=(4, 4), fontsize=7)
    for boundary in world.boundaries:
        ax.plot(boundary.path[:, 0], boundary.path[:, 1], color="tab:purple", lw=1.2, ls="--")
    if path is not None:
        path = np.asarray(path, float)
        ax.plot(path[:, 0], path[:, 1], color="tab:red", lw=1.4)
    lo, hi = _extent(world, bounds)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{world.name}: top view")
    return fig


def _extent(world, bounds):
    lo = np.min([d.grid.bounds[0] for d in world.domains], axis=0)
    hi = np.max([d.grid.bounds[1] for d in world.domains], axis=0)
    if bounds is not None:
        (x0, y0), (x1, y1) = bounds
        lo = np.array([x0, y0, lo[2]])
        hi = np.array([x1, y1, hi[2]])
    return lo, hi


def world_figures(world, out_dir) -> list:
    """Write ``<name>_3d.png`` and ``<name>_top.png`` (and, for the delivery world, the exit
    close-up ``delivery_exit_3d.png``) into out_dir; return the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    figs = [(f"{world.name}_3d.png", plot_world_3d(world)), (f"{world.name}_top.png", plot_world_top(world))]
    if world.name == "delivery":
        zoom = ((-10.0, -10.0), (140.0, 140.0))
        figs.append(("delivery_exit_3d.png", plot_world_3d(world, bounds=zoom, zlim=(0.0, 30.0), z_scale=1.0, title="delivery: warehouse, exit bay and ascent column")))
        figs.append(("delivery_exit_top.png", plot_world_top(world, bounds=zoom, title="delivery: warehouse and exit (top)")))
    for name, fig in figs:
        fig.tight_layout()
        fig.savefig(out / name)
        written.append(out / name)
    return written


def plot_profiles(samples, limits, exempt=(), stops=(), title=None, pendulum=None):
    """Time profiles of what the payload feels, each with its bound: speed, lateral
    acceleration, heading rate, climb angle and payload swing angle atan(v omega / g).

    samples: ``t``, ``v``, ``a`` (M, 3) as from ``Trajectory.sample``; limits: a
    ``constraints.Limits``; exempt: (t0, t1) windows where the climb angle is not judged (the
    ascent column, shaded); stops: times of the delivery stops (dotted lines). Heading rate,
    climb angle and swing are drawn where the report judges them (at the judging speed and
    above: directions are meaningless at rest). pendulum: a
    :class:`~trajopt.payload.PendulumResult`, whose simulated swing is drawn beside the
    quasi-static one.
    """
    from matplotlib.figure import Figure

    t = samples["t"]
    k = Kinematics(samples["v"], samples["a"])
    rate = np.where(k.judged_horizontally(), k.heading_rate_signed, np.nan)
    climb = np.where(k.judged(), np.degrees(k.climb_angle_signed), np.nan)
    for lo, hi in exempt:
        climb[(t >= lo) & (t <= hi)] = np.nan
    swing = np.degrees(np.where(k.judged_horizontally(), k.swing_angle(), 0.0))
    rows = [("speed (m/s)", k.speed, limits.v_max, None),
            ("lateral acc. (m/s$^2$)", k.lateral_acceleration, limits.a_lat_max, None),
            ("heading rate (deg/s)", np.degrees(rate), limits.yaw_rate_max_deg, -limits.yaw_rate_max_deg),
            ("climb angle (deg)", climb, limits.gamma_max_deg, -limits.gamma_max_deg),
            ("swing angle (deg)", swing, None, None)]
    fig = Figure(figsize=(9, 9), dpi=110)
    axes = fig.subplots(len(rows), 1, sharex=True)
    for ax, (label, y, hi, lo) in zip(axes, rows):
        ax.plot(t, y, lw=0.7, color="tab:blue")
        for bound in (hi, lo):
            if bound is not None:
                ax.axhline(bound, color="tab:red", lw=0.8, ls="--")
        for a0, a1 in exempt:
            ax.axvspan(a0, a1, color="tab:purple", alpha=0.15, lw=0)
        for ts in stops:
            ax.axvline(ts, color="k", lw=0.5, ls=":")
        if pendulum is not None and label.startswith("swing"):
            ax.plot(pendulum.t, np.degrees(pendulum.swing), lw=0.5, color="tab:orange",
                    label=f"simulated pendulum, l = {pendulum.cable_length:g} m")
            ax.lines[0].set_label("quasi-static atan(v omega / g)")
            ax.legend(fontsize=7, loc="upper right")
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title or "what the payload feels (dashed: bounds; shaded: ascent and descent columns)", fontsize=9)
    return fig


def mission_figures(m, world, out_dir, dt: float = 0.05, pendulum=None) -> list:
    """The delivery mission's figures into out_dir: ``overview_3d.png`` (the whole mission
    over the buildings), ``top.png``, ``indoor.png`` (warehouse close-up, out and back),
    ``exit_3d.png`` (exit bay and ascent column) and ``profiles.png``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p = m.trajectory.sample(dt)["p"]
    zoom = ((-5.0, -5.0), (125.0, 125.0))
    stops = [ts[0] for name, ts in m.arrivals.items() if name not in ("start", "takeoff", "transition", "indoor_goal")]
    figs = [
        ("overview_3d.png", plot_world_3d(world, path=p, title="delivery mission: warehouse -> D1 ... D6 -> warehouse")),
        ("top.png", plot_world_top(world, path=p, title="delivery mission (top view)")),
        ("indoor.png", plot_world_top(world, path=p, bounds=zoom, title="warehouse: out and back (top view)")),
        ("exit_3d.png", plot_world_3d(world, path=p, bounds=zoom, zlim=(0.0, 40.0), z_scale=1.0,
                                      title="exit bay and ascent column")),
        ("profiles.png", plot_profiles(m.trajectory.sample(dt), m.limits, m.columns, sorted(stops), pendulum=pendulum)),
    ]
    written = []
    for name, fig in figs:
        fig.tight_layout()
        fig.savefig(out / name)
        written.append(out / name)
    return written


def robustness_figure(scenario, pendulum=None):
    """A section 5.4 scenario like the paper's Figures 25-27: the top view (the clean leg, what
    disturbed it, what was flown), the scenario's own profile (distance to the intruder,
    curvature, or lateral load) and the payload swing over time, quasi-static and, with
    ``pendulum`` (a :class:`~trajopt.payload.PendulumResult`), simulated."""
    from matplotlib.figure import Figure

    s, name = scenario.series, scenario.name
    fig = Figure(figsize=(12, 7), dpi=110)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.0, 1.3])
    top = fig.add_subplot(grid[:, 0])
    lo = np.min(np.vstack([s.get("clean", s.get("first")), s.get("flown", s.get("recovery"))]), axis=0)[:2] - 120.0
    hi = np.max(np.vstack([s.get("clean", s.get("first")), s.get("flown", s.get("recovery"))]), axis=0)[:2] + 120.0
    plot_world_top(scenario.world, ax=top, bounds=(tuple(lo), tuple(hi)), title=name.replace("_", " "))
    upper = fig.add_subplot(grid[0, 1])
    middle = fig.add_subplot(grid[1, 1], sharex=upper)
    lower = fig.add_subplot(grid[2, 1], sharex=upper)
    tr = scenario.trajectory
    smp = tr.sample(0.05)
    middle.plot(smp["t"], smp["p"][:, 2], color="tab:red", lw=1.0, label="flown")
    middle.set_ylabel("altitude (m)", fontsize=8)
    k = Kinematics(smp["v"], smp["a"])
    if name == "dynamic_obstacle":
        top.plot(s["first"][:, 0], s["first"][:, 1], color="0.4", lw=1.0, ls="--", label="first plan")
        top.plot(s["flown"][:, 0], s["flown"][:, 1], color="tab:red", lw=1.4, label="flown (replanned)")
        top.plot(s["intruder"][:, 0], s["intruder"][:, 1], color="tab:purple", lw=1.0, label="intruder's centre")
        middle.plot(s["first_t"], s["first"][:, 2], color="0.4", lw=0.8, ls="--",
                    label="first plan")
        middle.axhspan(s["intruder"][0, 2] - s["intruder_radius"], s["intruder"][0, 2] + s["intruder_radius"],
                       color="tab:purple", alpha=0.12, lw=0, label="the intruder's altitudes")
        d = np.linalg.norm(s["flown"] - s["intruder"], axis=1) - s["intruder_radius"]
        upper.plot(s["t"], d, color="tab:purple", lw=0.8)
        upper.set_ylabel("to the intruder's surface (m)", fontsize=8)
        upper.set_yscale("symlog", linthresh=10.0)
        for ts in s["splices"]:
            for ax in (upper, middle, lower):
                ax.axvline(ts, color="k", lw=0.6, ls=":")
    elif name == "noisy_points":
        top.plot(s["clean"][:, 0], s["clean"][:, 1], color="0.4", lw=1.0, ls="--", label="clean leg")
        top.plot(s["noisy"][:, 0], s["noisy"][:, 1], ".", color="tab:gray", ms=2.5, label="noisy fixes")
        top.plot(s["flown"][:, 0], s["flown"][:, 1], color="tab:red", lw=1.4, label="flown")
        upper.plot(smp["t"], np.where(k.judged(), k.curvature, np.nan), color="tab:blue", lw=0.8)
        upper.axhline(scenario.limits.kappa_max, color="tab:red", lw=0.8, ls="--")
        upper.set_ylabel("curvature (1/m)", fontsize=8)
    else:
        top.plot(s["clean"][:, 0], s["clean"][:, 1], color="0.4", lw=1.0, ls="--", label="clean leg")
        top.plot(s["pushed"][:, 0], s["pushed"][:, 1], color="tab:cyan", lw=1.2, label="pushed by the gust")
        top.plot(s["recovery"][:, 0], s["recovery"][:, 1], color="tab:red", lw=1.4, label="recovery (replanned)")
        top.plot(*s["measured"][:2], "x", color="k", ms=6, label="measured position")
        upper.plot(s["t"], s["a_lat_g"], color="tab:blue", lw=0.8)
        upper.axhline(scenario.limits.a_lat_max / G, color="tab:red", lw=0.8, ls="--")
        upper.set_ylabel("lateral load (g)", fontsize=8)
    top.legend(fontsize=7, loc="lower right")
    swing = np.degrees(np.where(k.judged_horizontally(), k.swing_angle(), 0.0))
    lower.plot(smp["t"], swing, color="tab:blue", lw=0.8, label="quasi-static atan(v omega / g)")
    if pendulum is not None:
        lower.plot(pendulum.t, np.degrees(pendulum.swing), color="tab:orange", lw=0.5,
                   label=f"simulated pendulum, l = {pendulum.cable_length:g} m")
    lower.set_ylabel("swing (deg)", fontsize=8)
    lower.set_xlabel("time (s)" + (" from the gust's peak" if name == "wind_gust" else ""))
    lower.legend(fontsize=7, loc="upper right")
    middle.legend(fontsize=7, loc="lower right")
    for ax in (upper, middle, lower):
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    return fig
