"""The worlds the paper plans in (section 3.1, Table 2), and worlds from a task file.

A :class:`World` is one or more :class:`Domain` (an occupancy grid at its own resolution,
built from real obstacle boxes) joined by :class:`Boundary` regions, plus the named points
of the mission. Grids here are *not* inflated: inflating for the vehicle is the planner
caller's step (``domain.grid.inflate(limits.inflation_radius)``).

Choices the paper leaves open, kept in one place (the constants below):

* **Shelf footprint 12 m x 12 m, floor to roof.** Table 2 puts the 20 shelf groups at
  x in {20, 40, 60, 80}, y in {10, 30, 50, 70, 90} with adjacent shelves 8 m apart; centres
  20 m apart and 8 m aisles leave 12 m for the shelf along both axes (the README's example box
  ``[14, 4, 0, 26, 16, 5]`` is the first one). Full height, so the warehouse is the planar
  problem of Table 2. With this footprint the optimal 8-connected path from [5, 5] to [95, 95]
  (no corner cutting, raw grid) is 141.34 m, not the 135.48 m the paper reports for its A*;
  no centred footprint with 8 m aisles reproduces 135.48 m (docs/worlds.md;
  ``python benchmarks/warehouse_footprints.py`` tries them all).
* **Walls 1 m thick, roof a 0.2 m slab under the 5 m ceiling** (net height 4.8 m >= 4.5 m).
* **The exit is the open north-east corner**: the north and east walls stop at 88 m, and
  the 12 m x 12 m bay x, y in [88, 100] has no roof. The indoor goal [95, 95, 1] lies in the
  bay and the transition point [100, 100, 5] at its outer corner, 12 m from the building, so
  the ascent column to the take-off point [100, 100, 25] is clear of the warehouse. (With a
  solid 100 m x 100 m building the paper's transition point would sit on its roof edge.)
* **City**: 100 cuboid buildings, footprints 40-120 m a side, at least 15 m apart (Euclidean
  distance between footprints), none within 50 m (horizontally) of a delivery point, the
  transition point or the take-off column, nor within 50 m of the warehouse. Heights: 30 %
  towers of 80-98 m (above the highest delivery point, so a leg must go around them), the
  rest 12-60 m (a leg at 30-90 m can go over them).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from constraints import InputError, Obstacles
from constraints.budget import CAPS
from search import OccupancyGrid
from search.boxes import as_boxes

__all__ = [
    "World",
    "Domain",
    "Boundary",
    "warehouse",
    "city",
    "delivery",
    "world_from_spec",
    "SCENARIOS",
    "DELIVERY_POINTS",
    "WAREHOUSE_START",
    "WAREHOUSE_GOAL",
    "TRANSITION_POINT",
    "TAKEOFF_POINT",
]

log = logging.getLogger(__name__)

# --- Table 2 ---------------------------------------------------------------------------
WAREHOUSE_SIZE = (100.0, 100.0, 5.0)
WAREHOUSE_RESOLUTION = 1.0
SHELF_X = (20.0, 40.0, 60.0, 80.0)
SHELF_Y = (10.0, 30.0, 50.0, 70.0, 90.0)
WAREHOUSE_START = np.array([5.0, 5.0, 1.0])
WAREHOUSE_GOAL = np.array([95.0, 95.0, 1.0])
TRANSITION_POINT = np.array([100.0, 100.0, 5.0])
TAKEOFF_POINT = np.array([100.0, 100.0, 25.0])
WAREHOUSE_BAND = (0.5, 4.5)  # m, the altitude band under the 5 m roof (Table 4's h_min, h_max)
CITY_BAND = (10.0, 95.0)  # m, under the city model's 100 m ceiling, over the rooftop clutter
CITY_SIZE = (2000.0, 2000.0, 100.0)
CITY_RESOLUTION = 20.0
DELIVERY_POINTS = np.array(
    [
        [43.5, 849.5, 30.0],
        [538.5, 1504.5, 42.0],
        [1715.0, 1780.0, 50.0],
        [1660.0, 465.0, 65.0],
        [1115.0, 1053.0, 90.0],
        [850.0, 355.0, 45.0],
    ]
)

# --- our choices (see the module docstring) -------------------------------------------
SHELF_FOOTPRINT = (12.0, 12.0)  # m, x by y: 20 m spacing minus the 8 m aisle
WALL_THICKNESS = 1.0
ROOF_THICKNESS = 0.2
EXIT_BAY = 88.0  # north and east walls (and the roof) stop here: the corner bay is the exit
CITY_BUILDINGS = 100
CITY_FOOTPRINT = (40.0, 120.0)  # m, side range
CITY_MIN_SPACING = 15.0  # m, between footprints
CITY_KEEP_OUT = 50.0  # m, around protected points and the warehouse
CITY_TOWER_SHARE = 0.3
CITY_TOWER_HEIGHT = (80.0, 98.0)
CITY_LOW_HEIGHT = (12.0, 60.0)
#: attempts in a row without a placed building after which the city counts as full (about 370
#: buildings fit; each of the first 300 takes under 300 attempts)
CITY_STALL_ATTEMPTS = 20_000
CITY_BLOCK = 256  # attempts drawn at once


@dataclass(frozen=True)
class Domain:
    """One sub-domain W^(k): a grid at its own resolution over real obstacle boxes, and the
    altitude band (low, high) m flown in it (None: the grid's own extent)."""

    name: str
    grid: OccupancyGrid
    band: tuple | None = None

    @property
    def boxes(self) -> np.ndarray:
        """Real (not inflated) obstacle boxes (K, 6), metres."""
        return self.grid.boxes

    @property
    def resolution(self) -> float:
        return self.grid.resolution


@dataclass(frozen=True)
class Boundary:
    """A boundary region B^(k,k+1) joining two domains, as the polyline (K, 3) to fly through.

    The polyline is flown as given, not searched: it is checked against the real obstacle
    boxes (clearance), not against either grid. On the 20 m city grid the foot of the ascent
    column, (100, 100), is the corner of the warehouse's cell, so the grid's closed-cube line
    of sight calls it blocked although the nearest wall is 12 m away.
    """

    name: str
    between: tuple[str, str]
    path: np.ndarray


@dataclass(frozen=True)
class World:
    """Domains, the boundaries between them, the mission's named points (metres), and the
    obstacles that are not boxes (``prisms``: buildings with polygon footprints, rasterised
    into the grids; the clearance is measured to the polygons)."""

    name: str
    domains: tuple[Domain, ...]
    boundaries: tuple[Boundary, ...] = ()
    points: dict = field(default_factory=dict)
    seed: int | None = None
    prisms: tuple = ()
    source: str | None = None  # the map file a world was read from

    def domain(self, name: str) -> Domain:
        for d in self.domains:
            if d.name == name:
                return d
        raise KeyError(f"world {self.name!r} has no domain {name!r} (it has: {', '.join(d.name for d in self.domains)})")

    @property
    def grid(self) -> OccupancyGrid:
        """The grid of a single-domain world."""
        return self._single().grid

    @property
    def band(self) -> tuple | None:
        """The altitude band (low, high) m of a single-domain world, or None."""
        return self._single().band

    def _single(self) -> Domain:
        if len(self.domains) != 1:
            raise InputError("world", f"{self.name!r} has {len(self.domains)} domains "
                                      f"({', '.join(d.name for d in self.domains)}): use world.domain(name)")
        return self.domains[0]

    @property
    def boxes(self) -> np.ndarray:
        """Every real obstacle box of the world (K, 6), each once."""
        rows = np.vstack([d.boxes for d in self.domains if d.boxes is not None and len(d.boxes)] or [np.zeros((0, 6))])
        if len(rows) == 0:
            return rows
        _, keep = np.unique(np.round(rows, 9), axis=0, return_index=True)
        return rows[np.sort(keep)]

    @property
    def obstacles(self) -> Obstacles:
        """The real obstacles, boxes and prisms, that the clearance is measured to."""
        return Obstacles(self.boxes, self.prisms)

    @property
    def deliveries(self) -> np.ndarray:
        """Delivery points D1..Dn (n, 3) in visiting order (empty if the world has none)."""
        keys = sorted((k for k in self.points if k.startswith("D") and k[1:].isdigit()), key=lambda k: int(k[1:]))
        return np.array([self.points[k] for k in keys]).reshape(-1, 3)

    def to_dict(self) -> dict:
        """JSON-ready description: the real obstacle boxes and each domain's grid frame."""
        return {
            "name": self.name,
            "seed": self.seed,
            "boxes": self.boxes.tolist(),
            "domains": [
                {
                    "name": d.name,
                    "size": d.grid.size.tolist(),
                    "resolution": d.grid.resolution,
                    "origin": d.grid.origin.tolist(),
                }
                for d in self.domains
            ],
            "points": {k: np.asarray(v).tolist() for k, v in self.points.items()},
            **({"polygons": [pr.to_dict() for pr in self.prisms]} if self.prisms else {}),
        }


# ---------------------------------------------------------------------------- warehouse
def warehouse_boxes() -> np.ndarray:
    """Shelves, walls and roof of the warehouse (K, 6): 20 shelf groups, then 4 walls, 2 roof slabs."""
    H = WAREHOUSE_SIZE[2]
    sx, sy = SHELF_FOOTPRINT
    shelves = [(cx - sx / 2, cy - sy / 2, 0.0, cx + sx / 2, cy + sy / 2, H) for cx in SHELF_X for cy in SHELF_Y]
    t, W, D = WALL_THICKNESS, WAREHOUSE_SIZE[0], WAREHOUSE_SIZE[1]
    walls = [
        (0.0, 0.0, 0.0, W, t, H),  # south
        (0.0, 0.0, 0.0, t, D, H),  # west
        (0.0, D - t, 0.0, EXIT_BAY, D, H),  # north, open from EXIT_BAY on
        (W - t, 0.0, 0.0, W, EXIT_BAY, H),  # east, open from EXIT_BAY on
    ]
    z0 = H - ROOF_THICKNESS
    roof = [(0.0, 0.0, z0, W, EXIT_BAY, H), (0.0, EXIT_BAY, z0, EXIT_BAY, D, H)]
    return np.array(shelves + walls + roof, dtype=float)


def _warehouse_domain() -> Domain:
    return Domain("indoor", OccupancyGrid.from_boxes(WAREHOUSE_SIZE, WAREHOUSE_RESOLUTION, warehouse_boxes()),
                  WAREHOUSE_BAND)


def warehouse() -> World:
    """The indoor warehouse: 100 x 100 x 5 m at 1 m, start [5, 5, 1], goal [95, 95, 1] at the exit."""
    return World(
        name="warehouse",
        domains=(_warehouse_domain(),),
        points={"start": WAREHOUSE_START.copy(), "goal": WAREHOUSE_GOAL.copy()},
    )


# ---------------------------------------------------------------------------- city
def city_boxes(seed: int = 0, n_buildings: int = CITY_BUILDINGS) -> np.ndarray:
    """Seeded city buildings (n, 6): spacing, keep-outs and heights as in the module docstring.

    Raises :class:`InputError` (on ``n_buildings``) when the buildings cannot all be placed.
    """
    if isinstance(n_buildings, bool) or not isinstance(n_buildings, (int, np.integer)) or n_buildings < 0:
        raise InputError("n_buildings", f"expected a whole number >= 0, got {n_buildings!r}")
    if n_buildings > CAPS["n_buildings"]:
        raise InputError("n_buildings", f"= {n_buildings}: at most {CAPS['n_buildings']} (the 2 km city holds "
                                        "about 330-360 buildings 15 m apart)", sep=" ")
    rng = np.random.default_rng(seed)
    W, D, _ = CITY_SIZE
    protected = [TRANSITION_POINT[:2], TAKEOFF_POINT[:2]] + [p[:2] for p in DELIVERY_POINTS]
    warehouse_fp = (0.0, 0.0, WAREHOUSE_SIZE[0], WAREHOUSE_SIZE[1])
    placed = np.empty((n_buildings, 4))  # footprints (x0, y0, x1, y1) so far
    heights = np.empty(n_buildings)
    n = attempts = last = 0
    max_attempts = 200 * max(1, n_buildings)
    (f_lo, f_hi), (t_lo, t_hi), (l_lo, l_hi) = CITY_FOOTPRINT, CITY_TOWER_HEIGHT, CITY_LOW_HEIGHT
    keep_out = np.array([*protected]), np.array(warehouse_fp)
    while n < n_buildings:
        # each attempt takes six doubles in the order of one draw at a time (side, side, x0, y0,
        # tower or not, height), drawn a block at a time: the same city, at numpy's speed
        U = rng.random((CITY_BLOCK, 6))
        w, d = f_lo + (f_hi - f_lo) * U[:, 0], f_lo + (f_hi - f_lo) * U[:, 1]
        x0, y0 = (W - w) * U[:, 2], (D - d) * U[:, 3]
        h = np.where(U[:, 4] < CITY_TOWER_SHARE, t_lo + (t_hi - t_lo) * U[:, 5], l_lo + (l_hi - l_lo) * U[:, 5])
        fps = np.column_stack([x0, y0, x0 + w, y0 + d])
        clear = (_gaps(fps, keep_out[1][None]) >= CITY_KEEP_OUT)[:, 0]
        clear &= (_point_gaps(keep_out[0], fps) >= CITY_KEEP_OUT).all(axis=1)
        for k in range(CITY_BLOCK):
            attempts += 1
            if attempts > max_attempts or attempts - last > CITY_STALL_ATTEMPTS:
                raise InputError(
                    "n_buildings", f"could not place {n_buildings} buildings at least {CITY_MIN_SPACING:g} m apart "
                    f"(placed {n} in {attempts - 1} attempts, the last {attempts - 1 - last} in vain: the "
                    f"{CITY_SIZE[0]:g} m city is full)")
            if not clear[k] or n and (_gaps(fps[k][None], placed[:n]) < CITY_MIN_SPACING).any():
                continue
            placed[n], heights[n] = fps[k], h[k]
            n, last = n + 1, attempts
            if n == n_buildings:
                break
    return np.column_stack([placed[:, :2], np.zeros(n), placed[:, 2:], heights]).reshape(-1, 6)


def _gaps(a, b) -> np.ndarray:
    """Euclidean gaps (A, B) between footprints a (A, 4) and b (B, 4), (x0, y0, x1, y1) each."""
    dx = np.maximum(np.maximum(a[:, None, 0] - b[None, :, 2], b[None, :, 0] - a[:, None, 2]), 0.0)
    dy = np.maximum(np.maximum(a[:, None, 1] - b[None, :, 3], b[None, :, 1] - a[:, None, 3]), 0.0)
    return np.hypot(dx, dy)


def _point_gaps(p, fps) -> np.ndarray:
    """Euclidean gaps (F, P) from points p (P, 2) to footprints fps (F, 4)."""
    dx = np.maximum(np.maximum(fps[:, None, 0] - p[None, :, 0], p[None, :, 0] - fps[:, None, 2]), 0.0)
    dy = np.maximum(np.maximum(fps[:, None, 1] - p[None, :, 1], p[None, :, 1] - fps[:, None, 3]), 0.0)
    return np.hypot(dx, dy)


def _city_points() -> dict:
    pts = {"transition": TRANSITION_POINT.copy(), "takeoff": TAKEOFF_POINT.copy()}
    pts.update({f"D{i + 1}": p.copy() for i, p in enumerate(DELIVERY_POINTS)})
    return pts


def city(seed: int = 0, n_buildings: int = CITY_BUILDINGS) -> World:
    """The outdoor city: 2000 x 2000 x 100 m at 20 m, seeded buildings, six delivery points."""
    grid = OccupancyGrid.from_boxes(CITY_SIZE, CITY_RESOLUTION, city_boxes(seed, n_buildings))
    return World(name="city", domains=(Domain("outdoor", grid, CITY_BAND),), points=_city_points(), seed=seed)


# ---------------------------------------------------------------------------- delivery
def delivery(seed: int = 0, n_buildings: int = CITY_BUILDINGS) -> World:
    """Warehouse and city in one frame, each at its own resolution, joined at the exit.

    Domains: ``indoor`` (the warehouse grid, 1 m) and ``outdoor`` (the city grid, 20 m, in
    which the warehouse is a building). Boundary ``exit``: indoor goal [95, 95, 1] ->
    transition point [100, 100, 5] (through the open exit bay) -> take-off point
    [100, 100, 25] (the vertical ascent column).
    """
    indoor = _warehouse_domain()
    outdoor_boxes = np.vstack([city_boxes(seed, n_buildings), warehouse_boxes()[len(SHELF_X) * len(SHELF_Y):]])
    outdoor = Domain("outdoor", OccupancyGrid.from_boxes(CITY_SIZE, CITY_RESOLUTION, outdoor_boxes), CITY_BAND)
    exit_path = np.array([WAREHOUSE_GOAL, TRANSITION_POINT, TAKEOFF_POINT])
    points = {"start": WAREHOUSE_START.copy(), "indoor_goal": WAREHOUSE_GOAL.copy(), **_city_points()}
    return World(
        name="delivery",
        domains=(indoor, outdoor),
        boundaries=(Boundary("exit", ("indoor", "outdoor"), exit_path),),
        points=points,
        seed=seed,
    )


SCENARIOS = {"warehouse": warehouse, "city": city, "delivery": delivery}


def limits_in(world, limits):
    """The limits flown in a one-domain world: the world's altitude band (the warehouse's
    0.5-4.5 m, the city's 10-95 m) where the limits give none."""
    if limits.z_band is None and world.band is not None:
        return limits.with_band(world.band)
    return limits


# ---------------------------------------------------------------------------- task files
def world_from_spec(spec, name: str = "world") -> World:
    """A world from a task file's ``world`` value.

    Accepted forms: a scenario name (``"warehouse"``, ``"city"``, ``"delivery"``);
    ``{"scenario": "city", "seed": 3}``; or ``{"size": [x, y, z], "resolution": r,
    "origin": [x, y, z], "boxes": [[xmin, ymin, zmin, xmax, ymax, zmax], ...]}`` (only
    ``size`` is required; such a world has no altitude band). Errors are
    :class:`~constraints.errors.InputError` naming the field, e.g. ``world.size``.
    """
    if isinstance(spec, str):
        return _scenario(spec, {}, name)
    if not isinstance(spec, dict):
        raise InputError(name, f"expected a scenario name or an object, got {type(spec).__name__}")
    if "scenario" in spec:
        extra = dict(spec)
        scenario = extra.pop("scenario")
        return _scenario(scenario, extra, name)
    known = {"size", "resolution", "origin", "boxes"}
    unknown = sorted(set(spec) - known)
    if unknown:
        raise InputError((name, unknown[0]), f"unknown field (known: scenario, {', '.join(sorted(known))})")
    if "size" not in spec:
        raise InputError((name, "size"), "required (the world's extent in metres, [x, y, z])")
    try:
        boxes = as_boxes(spec.get("boxes", []), name="boxes")
        grid = OccupancyGrid.from_boxes(
            spec["size"], spec.get("resolution", 1.0), boxes, spec.get("origin", (0.0, 0.0, 0.0))
        )
    except InputError as exc:
        raise exc.prefixed(name) from None
    return World(name="custom", domains=(Domain("world", grid),))


def _scenario(scenario, options: dict, name: str) -> World:
    if not isinstance(scenario, str) or scenario not in SCENARIOS:
        raise InputError((name, "scenario"), f"unknown scenario {scenario!r} (known: {', '.join(SCENARIOS)})")
    allowed = {"warehouse": set(), "city": {"seed", "n_buildings"}, "delivery": {"seed", "n_buildings"}}[scenario]
    unknown = sorted(set(options) - allowed)
    if unknown:
        hint = ", ".join(sorted(allowed)) or "none"
        raise InputError((name, unknown[0]), f"not an option of scenario {scenario!r} (options: {hint})")
    seed = options.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError((name, "seed"), f"expected a whole number >= 0, got {seed!r}")
    try:
        return SCENARIOS[scenario](**options)
    except InputError as exc:
        raise exc.prefixed(name) from None
