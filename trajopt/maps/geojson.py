"""GeoJSON building footprints: a FeatureCollection of Polygon or MultiPolygon features, each
with a height property (``"height"`` by default, or the name the task gives), in metres.

Coordinates are either metres in a local frame (x east, y north) or longitude/latitude (WGS84)
when the task gives a geodetic ``origin`` [lat, lon, alt]; those are projected to local ENU
metres around the origin by ``pyproj`` (an azimuthal equidistant projection centred there:
distances from the origin exact, and within 1e-4 relative over a few km). Each footprint is a
:class:`~constraints.Prism` from the ground to its height (holes count as built), kept in the
world so that the clearance is measured to the polygon itself; the grid marks every cell whose
square the footprint overlaps (``shapely``), up to the building's height.
"""

from __future__ import annotations

import json
import math

import numpy as np

from constraints import InputError, Prism
from search import OccupancyGrid

from ..worlds import Domain, World
from .raster import MAX_MAP_CELLS
from .source import as_path, read_text

__all__ = ["read_geojson", "enu_transformer"]

#: the margin (m) the world extends beyond the buildings on each side, and above the tallest
MARGIN_M = 50.0


def enu_transformer(origin):
    """(to_enu, to_geodetic): functions between (lon, lat) degrees and local (east, north) m
    around origin [lat, lon, alt] (an azimuthal equidistant projection, WGS84)."""
    from pyproj import Transformer  # heavy: imported when geodetic coordinates are used

    lat0, lon0 = float(origin[0]), float(origin[1])
    local = f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m +no_defs"
    fwd = Transformer.from_crs("EPSG:4326", local, always_xy=True)
    inv = Transformer.from_crs(local, "EPSG:4326", always_xy=True)
    return (lambda lon, lat: fwd.transform(lon, lat)), (lambda e, n: inv.transform(e, n))


def _rings(geometry, where) -> list:
    kind = geometry.get("type") if isinstance(geometry, dict) else None
    coords = geometry.get("coordinates") if isinstance(geometry, dict) else None
    if kind == "Polygon":
        polys = [coords]
    elif kind == "MultiPolygon":
        polys = coords
    else:
        raise InputError(where, f"geometry type {kind!r} is not a Polygon or MultiPolygon")
    try:
        return [np.asarray(p[0], float)[:, :2] for p in polys]
    except (TypeError, IndexError, ValueError):
        raise InputError(where, "polygon coordinates must be rings of [x, y] positions") from None


#: the tallest building and the highest ceiling a footprint map may have (m): far above any
#: building or drone flight (a 1e300 m tower made a grid of 1e300 cells)
MAX_HEIGHT_M = 10_000.0


def read_geojson(path, resolution: float = 5.0, origin=None, height_property: str = "height", name: str | None = None,
                 ceiling: float | None = None):
    """The :class:`~trajopt.worlds.World` of a GeoJSON of buildings at ``resolution`` m:
    footprints as prisms, a grid over them with :data:`MARGIN_M` around (its lower corner a whole
    number of cells from the local origin), ``ceiling`` m high (default the tallest building
    plus the margin). origin [lat, lon, alt]: the coordinates are lon/lat, projected to ENU."""
    import shapely  # heavy: imported when a GeoJSON map is read

    path = as_path(path)
    try:
        doc = json.loads(read_text(path))
    except json.JSONDecodeError as e:
        raise InputError(str(path), f"not valid JSON (line {e.lineno}: {e.msg})") from None
    feats = doc.get("features") if isinstance(doc, dict) and doc.get("type") == "FeatureCollection" else None
    if not isinstance(feats, list) or not feats:
        raise InputError(str(path), "expected a FeatureCollection with at least one feature")
    to_enu = enu_transformer(origin)[0] if origin is not None else None
    prisms = []
    for i, f in enumerate(feats):
        where = f"{path}: features[{i}]"
        props = (f or {}).get("properties") or {}
        h = props.get(height_property)
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not math.isfinite(h) or not 0 < h <= MAX_HEIGHT_M:
            raise InputError(where, f"needs a height property {height_property!r} in (0, {MAX_HEIGHT_M:g}] m, got {h!r}")
        for k, ring in enumerate(_rings(f.get("geometry"), where)):
            if to_enu is not None:
                e, n = to_enu(ring[:, 0], ring[:, 1])
                ring = np.column_stack([e, n])
            try:
                prisms.append(Prism(ring, 0.0, float(h), f"{props.get('name', i)}" + (f"[{k}]" if k else "")))
            except InputError as e:
                raise InputError(where, e.problem) from None
    r = float(resolution)
    if not (math.isfinite(r) and r > 0):
        raise InputError("resolution", f"expected a number > 0, got {resolution!r}")
    lo = np.min([p.ring.min(axis=0) for p in prisms], axis=0) - MARGIN_M
    hi = np.max([p.ring.max(axis=0) for p in prisms], axis=0) + MARGIN_M
    lo = np.floor(lo / r) * r
    n_xy = np.ceil((hi - lo) / r).astype(int)
    if ceiling is not None and not float(ceiling) <= MAX_HEIGHT_M:
        raise InputError("ceiling", f"expected at most {MAX_HEIGHT_M:g} m, got {ceiling!r}")
    top = max(p.z_high for p in prisms) + MARGIN_M if ceiling is None else float(ceiling)
    nz = max(1, int(math.ceil(top / r)))
    if float(n_xy[0]) * n_xy[1] * nz > MAX_MAP_CELLS:
        raise InputError("resolution", f"{r:g} m over {(hi - lo).round(1).tolist()} m makes more than "
                                       f"{MAX_MAP_CELLS:.3g} cells; use a coarser resolution")
    occ = np.zeros((n_xy[0], n_xy[1], nz), bool)
    xs, ys = lo[0] + r * np.arange(n_xy[0]), lo[1] + r * np.arange(n_xy[1])
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    cells = shapely.box(X.ravel(), Y.ravel(), X.ravel() + r, Y.ravel() + r)
    tree = shapely.STRtree(cells)
    for p in prisms:
        poly = shapely.Polygon(p.ring)
        if not poly.is_valid:
            poly = poly.buffer(0)
        hit = tree.query(poly, predicate="intersects")
        # a cell only touching the footprint's edge is not overlapped
        hit = hit[shapely.area(shapely.intersection(cells[hit], poly)) > 1e-9 * r * r]
        ix, iy = np.unravel_index(hit, n_xy)
        occ[ix, iy, :int(math.ceil(p.z_high / r - 1e-9))] = True
    grid = OccupancyGrid(occ, r, (lo[0], lo[1], 0.0))
    domain = Domain("world", grid)
    return World(name=name or path.stem, domains=(domain,), prisms=tuple(prisms), source=str(path))
