"""ROS ``map_server`` occupancy maps (http://wiki.ros.org/map_server): a YAML file naming an
image (PGM, PNG, ...) with ``resolution`` (m per pixel), ``origin`` [x, y, yaw] (the lower-left
pixel's pose), ``negate``, ``occupied_thresh`` and ``free_thresh``.

Each pixel's occupancy probability is p = (255 - value) / 255 (value / 255 with ``negate: 1``;
colour images are averaged over their channels first): p > occupied_thresh is occupied,
p < free_thresh free, and everything between, **unknown, counts as occupied** (a drone does not
fly where the map does not know). The image's first row is the map's top (largest y). A
rotated map (yaw != 0) is refused: our grids are axis-aligned.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from constraints import InfeasibleError, InputError
from constraints.budget import check_memory

from search.grid import BYTES_PER_CELL

from .raster import MAX_MAP_CELLS, world_from_cells
from .source import as_path, check_file, read_text

__all__ = ["read_ros_map", "occupancy"]


#: what turning a decoded image into occupancy holds per pixel besides the image: the float32
#: grey plane, the comparison's bools and the flipped copy
IMAGE_BYTES_PER_PIXEL = 8


def occupancy(image: np.ndarray, negate: bool, occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """(rows, cols) bool occupied (unknown included) of a map_server image."""
    img = np.asarray(image)
    # one float32 plane (grey levels to 65535 are exact in it); p < free_thresh is compared as
    # a grey level, so no plane of p is made
    img = img[..., :3].mean(axis=2, dtype=np.float32) if img.ndim == 3 else img.astype(np.float32, copy=False)
    scale = 255.0 if img.max(initial=0) <= 255 else 65535.0
    if negate:  # p = img / scale
        return ~(img < free_thresh * scale)
    return ~(img > (1.0 - free_thresh) * scale)  # p = (scale - img) / scale; occupied or unknown


def _number(meta, key, path, default=None):
    value = meta.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(str(path), f"'{key}' must be a number, got {value!r}")
    return float(value)


def read_ros_map(yaml_path, height: float | None = None, name: str | None = None):
    """The :class:`~trajopt.worlds.World` of a map_server YAML and its image (extruded to
    ``height`` m when given); InputError naming the file and the problem otherwise."""
    import imageio.v3 as iio  # heavy: imported when a map is read

    path = as_path(yaml_path)
    try:
        meta = yaml.safe_load(read_text(path))
    except yaml.YAMLError as e:
        raise InputError(str(path), f"not valid YAML ({str(e).splitlines()[0]})") from None
    if not isinstance(meta, dict):
        raise InputError(str(path), "expected a YAML mapping with image, resolution and origin")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise InputError(str(path), f"missing '{key}'")
    r = _number(meta, "resolution", path)
    if r <= 0:
        raise InputError(str(path), f"'resolution' must be > 0, got {r!r}")
    origin = meta["origin"]
    if not (isinstance(origin, list) and len(origin) == 3 and all(isinstance(v, (int, float)) for v in origin)):
        raise InputError(str(path), f"'origin' must be [x, y, yaw], got {origin!r}")
    if abs(float(origin[2])) > 1e-9:
        raise InputError(str(path), f"a rotated map (yaw {origin[2]!r}) is not supported: grids are axis-aligned")
    occ_t, free_t = _number(meta, "occupied_thresh", path, 0.65), _number(meta, "free_thresh", path, 0.196)
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise InputError(str(path), f"need 0 <= free_thresh ({free_t:g}) <= occupied_thresh ({occ_t:g}) <= 1")
    image_path = Path(str(meta["image"]))
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    try:
        check_file(image_path)
    except InputError as e:
        raise InputError(str(path), f"its image {image_path}: {e.problem}") from None
    try:
        props = iio.improps(image_path)  # the header: the size before any pixel is decoded
        shape = tuple(props.shape)
        if len(shape) not in (2, 3) or shape[0] * shape[1] > MAX_MAP_CELLS:
            raise InputError(str(image_path), f"an image of shape {shape} is not a map or is too large")
        pixels = float(shape[0]) * shape[1]
        check_memory(pixels * (float(np.prod(shape[2:], dtype=float)) * props.dtype.itemsize + IMAGE_BYTES_PER_PIXEL
                               + BYTES_PER_CELL),
                     f"decoding the {shape[1]} x {shape[0]} map image", str(image_path))
        img = iio.imread(image_path)
    except (InputError, InfeasibleError):  # ours (the time limit among them), not the image's
        raise
    except Exception as e:  # a broken or truncated image: the reader's own words
        raise InputError(str(image_path), f"cannot be read as an image ({type(e).__name__}: {e})") from None
    if img.ndim not in (2, 3) or img.shape[0] * img.shape[1] > MAX_MAP_CELLS:
        raise InputError(str(image_path), f"an image of shape {img.shape} is not a map or is too large")
    occ_rows = occupancy(img, bool(meta.get("negate", 0)), occ_t, free_t)
    occ = occ_rows[::-1].T[:, :, None]  # row 0 is the top: (x, y, 1) with y up
    return world_from_cells(occ, r, (float(origin[0]), float(origin[1]), 0.0), name or path.stem, str(path), height)
