"""Real maps in: Moving AI grid and voxel maps (:mod:`.movingai`), ROS map_server maps
(:mod:`.ros`), GeoJSON building footprints (:mod:`.geojson`), each read into a
:class:`~trajopt.worlds.World`, and :func:`world_from_map` for a task file's ``world``:
``{"movingai": PATH, "resolution": R, "height": H}``, ``{"ros_map": PATH, "height": H}``,
``{"geojson": PATH, "resolution": R, "origin": [lat, lon, alt], "height_property": NAME}``.
A relative path is taken from the task file's folder (``base``)."""

from __future__ import annotations

from pathlib import Path

import yaml

from constraints import InputError
from constraints.errors import is_unicode_text

from .geojson import enu_transformer, read_geojson
from .movingai import Query, read_movingai, read_scenarios
from .raster import cell_boxes
from .ros import read_ros_map

__all__ = ["world_from_map", "map_files", "MAP_KEYS", "read_movingai", "read_scenarios", "Query", "read_ros_map", "read_geojson",
           "enu_transformer", "cell_boxes"]

#: map kind -> (reader, the options it takes besides the path)
MAP_KEYS = {
    "movingai": (read_movingai, {"resolution", "height"}),
    "ros_map": (read_ros_map, {"height"}),
    "geojson": (read_geojson, {"resolution", "origin", "height_property", "ceiling"}),
}


def world_from_map(spec: dict, name: str = "world", base=None):
    """The world of a map spec (one of :data:`MAP_KEYS` with its options); InputError naming
    the field (``world.resolution``) or the file."""
    kinds = [k for k in MAP_KEYS if k in spec]
    if len(kinds) != 1:
        raise InputError(name, f"give one map kind of {', '.join(MAP_KEYS)}, got {kinds or 'none'}")
    kind = kinds[0]
    reader, options = MAP_KEYS[kind]
    unknown = sorted(set(spec) - options - {kind})
    if unknown:
        raise InputError((name, unknown[0]), f"not an option of a {kind} map (options: {', '.join(sorted(options))})")
    path = spec[kind]
    if not isinstance(path, str) or not path:
        raise InputError((name, kind), f"expected the map file's path, got {path!r}")
    p = Path(path)
    if not p.is_absolute() and base is not None:
        p = Path(base) / p
    kw = {k: spec[k] for k in options if k in spec}
    for key in ("resolution", "height", "ceiling"):
        if key in kw and (isinstance(kw[key], bool) or not isinstance(kw[key], (int, float)) or not kw[key] > 0):
            raise InputError((name, key), f"expected a number > 0 (m), got {kw[key]!r}")
    if "origin" in kw:
        o = kw["origin"]
        if not (isinstance(o, list) and len(o) == 3 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                           for v in o)) or not (-90 <= o[0] <= 90 and -180 <= o[1] <= 180):
            raise InputError((name, "origin"), f"expected [lat, lon, alt] (degrees, degrees, m), got {o!r}")
    return reader(p, **kw)


def map_files(spec: dict) -> list[str]:
    """The files a map spec reads (its map file; a ROS map's YAML also names its image),
    for a fingerprint of what a result was made from; files that cannot be read are left to
    the reader's errors."""
    files = [spec[k] for k in MAP_KEYS if isinstance(spec.get(k), str)]
    if isinstance(spec.get("ros_map"), str):
        try:
            meta = yaml.safe_load(Path(spec["ros_map"]).read_text())
            image = Path(str(meta["image"]))
            files.append(str(image if image.is_absolute() else Path(spec["ros_map"]).parent / image))
        except (OSError, ValueError, TypeError, KeyError, yaml.YAMLError):
            pass
    return [f for f in files if is_unicode_text(f)]  # a name no file system holds: the reader says "no such file"

