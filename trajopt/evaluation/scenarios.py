"""The paper's three scenarios as the evaluation searches and flies them.

* ``warehouse`` (Table 5): start -> goal on the warehouse inflated for the vehicle, on the
  layer of the start (the paper's indoor map is a floor plan); flown on the 3-D warehouse.
* ``city`` (Table 6): take-off -> D1 ... D6 -> take-off on the delivery world's outdoor grid
  (the city, with the warehouse in it as a building), inflated, 26-connected, the band 10-95 m.
* ``mission`` (Table 7): the delivery mission as the paper adds it up (see
  :func:`trajopt.mission.summary`): the indoor leg on the 3-D warehouse in its band, the exit
  and the ascent column as given, and the city tour.

Built once per process (a Dask worker builds each scenario on its first task).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from constraints import Limits

from ..route import limits_in
from ..worlds import World, delivery, warehouse

__all__ = ["Scenario", "SearchLeg", "scenario", "SCENARIOS", "CITY_STOPS"]

SCENARIOS = ("warehouse", "city", "mission")
CITY_STOPS = ("takeoff", "D1", "D2", "D3", "D4", "D5", "D6", "takeoff")


@dataclass(frozen=True)
class SearchLeg:
    """One leg to search: on ``grid`` (inflated) from ``start`` to ``goal`` (3,) m under
    ``limits``, in ``domain`` ("indoor" or "outdoor"); or, with ``given`` set, a boundary
    piece flown as given (no search)."""

    grid: object
    start: np.ndarray
    goal: np.ndarray
    limits: Limits
    name: str
    domain: str
    given: bool = False


@dataclass(frozen=True)
class Scenario:
    """A scenario: its legs in order; for flights, the world, the grid to fly on (inflated)
    and the limits (None: the scenario is not flown, as the mission's Table 7)."""

    name: str
    legs: tuple
    world: World | None = None
    flight_grid: object = None
    flight_limits: Limits | None = None

    @property
    def stops(self) -> np.ndarray:
        """(K, 3) m: the visited points (start, the legs' ends)."""
        return np.array([self.legs[0].start] + [leg.goal for leg in self.legs])


def _warehouse() -> Scenario:
    w = warehouse()
    lim = limits_in(w, Limits())
    grid3 = w.grid.inflate(lim.inflation_radius)
    s, g = w.points["start"], w.points["goal"]
    leg = SearchLeg(grid3.layer(float(s[2])), s, g, lim, "start -> goal", "indoor")
    return Scenario("warehouse", (leg,), w, grid3, lim)


def _city() -> Scenario:
    d = delivery(0)
    outdoor = d.domain("outdoor")
    w = World("city", (outdoor,), points=dict(d.points), seed=0)
    lim = limits_in(w, Limits())
    grid = outdoor.grid.inflate(lim.inflation_radius)
    legs = tuple(SearchLeg(grid, d.points[a], d.points[b], lim, f"{a} -> {b}", "outdoor") for a, b in zip(CITY_STOPS[:-1], CITY_STOPS[1:]))
    return Scenario("city", legs, w, grid, lim)


def _mission() -> Scenario:
    d = delivery(0)
    base = Limits()
    indoor = d.domain("indoor")
    lim_in = base.with_band(indoor.band)
    g_in = indoor.grid.inflate(base.inflation_radius)
    p = d.points
    legs = [SearchLeg(g_in, p["start"], p["indoor_goal"], lim_in, "start -> indoor_goal", "indoor"),
            SearchLeg(None, p["indoor_goal"], p["transition"], lim_in, "exit", "boundary", given=True),
            SearchLeg(None, p["transition"], p["takeoff"], lim_in, "ascent", "boundary", given=True)]
    return Scenario("mission", tuple(legs) + scenario("city").legs, None, None, None)


@lru_cache(maxsize=None)
def scenario(name: str) -> Scenario:
    """The scenario by name (one of :data:`SCENARIOS`), built once per process."""
    return {"warehouse": _warehouse, "city": _city, "mission": _mission}[name]()
