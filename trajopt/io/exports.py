"""Flight-stack files out: a QGroundControl ``.plan`` mission, the same mission as a QGC WPL 110
waypoint file (what MAVLink tools and ArduPilot load), PX4 setpoints (CSV), and a GeoJSON track.

Coordinate conventions:

* **Our world is local ENU**: x east, y north, z up, metres, from an origin the caller places on
  the globe with ``origin`` = (lat, lon, alt): the world point (0, 0, 0) is at latitude lat,
  longitude lon, alt metres above mean sea level. Geodetic points come from an azimuthal
  equidistant projection centred there (:func:`trajopt.maps.enu_transformer`).
* **QGC .plan and WPL altitudes are relative to home** (MAV_FRAME_GLOBAL_RELATIVE_ALT, frame 3):
  home is the origin, so a point's altitude is its z; the home line itself (WPL index 0, the
  .plan's ``plannedHomePosition``) carries the origin's altitude above mean sea level.
* **PX4 is local NED**: x north = y_ENU, y east = x_ENU, z down = -z_ENU (the same for
  velocities and accelerations); yaw is the heading of the horizontal velocity, clockwise from
  north, atan2(v_east, v_north), held where the vehicle hovers; timestamps in microseconds.
* **GeoJSON** is [lon, lat, alt] (RFC 7946 order; alt above mean sea level); without an origin,
  local [x, y, z] metres.
"""

from __future__ import annotations

import io
import json

import numpy as np

from constraints import InputError

from ..maps.geojson import enu_transformer

__all__ = ["parse_origin", "to_geodetic", "qgc_plan", "wpl_text", "px4_csv", "geojson_track", "MAV_CMD", "MAV_FRAME"]

#: MAVLink commands used
MAV_CMD = {"waypoint": 16, "land": 21, "takeoff": 22}
#: MAVLink frames used: global (AMSL altitude) and global relative to home's altitude
MAV_FRAME = {"global": 0, "relative": 3}


def parse_origin(text, name: str = "--origin") -> tuple[float, float, float]:
    """(lat, lon, alt) from "LAT,LON,ALT" (degrees, degrees, metres above mean sea level)."""
    try:
        lat, lon, alt = (float(v) for v in str(text).split(","))
    except ValueError:
        raise InputError(name, f"expected LAT,LON,ALT (degrees, degrees, metres), got {text!r}") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and abs(alt) <= 1e5):
        raise InputError(name, f"latitude in [-90, 90], longitude in [-180, 180], an altitude in [-1e5, 1e5] m; got "
                               f"{text!r}"[:200])
    return lat, lon, alt


def to_geodetic(points, origin) -> np.ndarray:
    """(M, 3) [lat, lon, alt_AMSL] of local ENU points (M, 3) m."""
    p = np.asarray(points, float).reshape(-1, 3)
    lon, lat = enu_transformer(origin)[1](p[:, 0], p[:, 1])
    return np.column_stack([lat, lon, origin[2] + p[:, 2]])


def _item(seq, command, lat, lon, alt, hold=0.0):
    return {"type": "SimpleItem", "autoContinue": True, "command": int(command), "doJumpId": int(seq),
            "frame": MAV_FRAME["relative"], "params": [hold, 0, 0, None, float(lat), float(lon), float(alt)],
            "Altitude": float(alt), "AltitudeMode": 1, "AMSLAltAboveTerrain": None}


def _mission_points(points, origin, delivery: bool):
    """[(command, lat, lon, rel_alt)]: the path's waypoints, with takeoff and land items for a
    delivery mission (take off over the first point, land on the last)."""
    geo = to_geodetic(points, origin)
    rel = np.asarray(points, float)[:, 2]
    rows = [(MAV_CMD["waypoint"], g[0], g[1], z) for g, z in zip(geo, rel)]
    if delivery:
        rows[0] = (MAV_CMD["takeoff"], *rows[0][1:])
        rows[-1] = (MAV_CMD["land"], *rows[-1][1:])
    return rows


def qgc_plan(points, origin, cruise_speed: float, delivery: bool = False) -> dict:
    """A QGroundControl ``.plan`` (JSON-ready) flying the waypoints (M, 3) ENU m in order."""
    items = [_item(k + 1, cmd, lat, lon, alt) for k, (cmd, lat, lon, alt) in enumerate(_mission_points(points, origin,
                                                                                                         delivery))]
    return {
        "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": float(cruise_speed),
                    "hoverSpeed": float(cruise_speed), "globalPlanAltitudeMode": 1,
                    "plannedHomePosition": [float(origin[0]), float(origin[1]), float(origin[2])], "items": items},
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }


def wpl_text(points, origin, delivery: bool = False) -> str:
    """The same mission as a QGC WPL 110 file: index 0 is home (frame 0, AMSL), then one line
    per item (frame 3: altitude relative to home)."""
    lines = ["QGC WPL 110",
             f"0\t1\t{MAV_FRAME['global']}\t{MAV_CMD['waypoint']}\t0\t0\t0\t0\t{origin[0]:.8f}\t{origin[1]:.8f}\t"
             f"{origin[2]:.3f}\t1"]
    for k, (cmd, lat, lon, alt) in enumerate(_mission_points(points, origin, delivery), start=1):
        lines.append(f"{k}\t0\t{MAV_FRAME['relative']}\t{cmd}\t0\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t{alt:.3f}\t1")
    return "\n".join(lines) + "\n"


def px4_csv(traj, dt: float) -> str:
    """Setpoints every dt s in PX4's local NED frame: timestamp (us), x, y, z, vx, vy, vz,
    ax, ay, az, yaw (rad, along the horizontal velocity; held while it is under 0.1 m/s)."""
    s = traj.sample(dt)
    p, v, a = s["p"], s["v"], s["a"]

    def ned(x):
        return np.column_stack([x[:, 1], x[:, 0], -x[:, 2]])

    vn = ned(v)
    yaw = np.arctan2(vn[:, 1], vn[:, 0])
    moving = np.hypot(vn[:, 0], vn[:, 1]) >= 0.1
    if moving.any():  # hold the last heading where the vehicle hovers (the first one before it moves)
        idx = np.where(moving, np.arange(len(yaw)), -1)
        idx = np.maximum.accumulate(idx)
        idx[idx < 0] = int(np.flatnonzero(moving)[0])
        yaw = yaw[idx]
    else:
        yaw = np.zeros(len(yaw))
    rows = np.column_stack([np.rint(s["t"] * 1e6), ned(p), vn, ned(a), yaw])
    buf = io.StringIO()
    buf.write("timestamp,x,y,z,vx,vy,vz,ax,ay,az,yaw\n")
    np.savetxt(buf, rows, delimiter=",", fmt=["%d"] + ["%.6f"] * 10)
    return buf.getvalue()


def geojson_track(traj, dt: float, points: dict, origin=None) -> dict:
    """A FeatureCollection: the flown track as a LineString and the named points (delivery
    points) as Points, [lon, lat, alt] with an origin, else local [x, y, z] m."""
    p = traj.sample(dt)["p"]

    def coords(x):
        x = np.asarray(x, float).reshape(-1, 3)
        if origin is None:
            return x.tolist()
        g = to_geodetic(x, origin)
        return g[:, [1, 0, 2]].tolist()

    feats = [{"type": "Feature", "properties": {"name": "track", "duration_s": traj.duration},
              "geometry": {"type": "LineString", "coordinates": coords(p)}}]
    for name, q in points.items():
        feats.append({"type": "Feature", "properties": {"name": name},
                      "geometry": {"type": "Point", "coordinates": coords(q)[0]}})
    out = {"type": "FeatureCollection", "features": feats}
    if origin is None:
        out["properties"] = {"crs": "local ENU metres (no --origin given)"}
    return out


def dumps(doc) -> str:
    return json.dumps(doc, indent=1) + "\n"
