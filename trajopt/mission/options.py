"""What the delivery mission flies: the task file's ``mission`` object."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from constraints import InputError
from constraints.errors import check_numbers, known_fields

from ..worlds import CITY_BAND, WAREHOUSE_BAND

__all__ = ["MissionOptions", "DEFAULT_ROUTE"]

DEFAULT_ROUTE = ("D1", "D2", "D3", "D4", "D5", "D6")


@dataclass(frozen=True)
class MissionOptions:
    """What the mission flies (the task file's ``mission`` object).

    route: names of the world's points to deliver to, in order (default D1 ... D6, Table 2);
    stop_at_deliveries: come to rest at each delivery point (default True: a parcel is released
    there); hover_s: seconds to hover there (default 0; needs the stop); vertical_columns: the
    ascent and descent start and end at rest and fly straight up and down (default True;
    False: they pass through at speed, and the drone may drift sideways in the column's box,
    up to ``boundary_margin``); indoor_band,
    outdoor_band: altitude bands (m) of the two domains (the warehouse's 0.5-4.5 m under its
    5 m roof; outdoors 10-95 m, under the 100 m ceiling of the city model and over the lowest
    buildings' rooftop clutter); boundary_margin: how far (m) the boxes of the exit and the
    ascent column may reach around their segments.
    """

    route: tuple = DEFAULT_ROUTE
    stop_at_deliveries: bool = True
    hover_s: float = 0.0
    vertical_columns: bool = True
    indoor_band: tuple = WAREHOUSE_BAND
    outdoor_band: tuple = CITY_BAND
    boundary_margin: float = 4.0

    def __post_init__(self):
        if not isinstance(self.route, (list, tuple)) or not self.route or not all(isinstance(r, str) for r in self.route):
            raise InputError(("mission", "route"), f"expected a list of point names such as [\"D1\", \"D2\"], got {self.route!r}")
        for i in range(1, len(self.route)):
            if self.route[i] == self.route[i - 1]:
                raise InputError(("mission", "route", i), f"{self.route[i]!r} again right after itself (one visit is one stop)")
        object.__setattr__(self, "route", tuple(self.route))
        for name in ("stop_at_deliveries", "vertical_columns"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(("mission", name), f"expected true or false, got {getattr(self, name)!r}")
        for name, lo, hi in (("hover_s", 0.0, 86_400.0), ("boundary_margin", 0.5, 1_000.0)):  # a day; a km
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                why = "the column needs room to turn between vertical and level flight" if lo else ""
                raise InputError(("mission", name), f"expected a number in [{lo:g}, {hi:g}], got {v!r}"
                                 + (f" ({why})" if why and v < lo else ""))
            object.__setattr__(self, name, float(v))
        if self.hover_s > 0 and not self.stop_at_deliveries:
            raise InputError(("mission", "hover_s"), "a hover needs stop_at_deliveries true")
        for name in ("indoor_band", "outdoor_band"):
            band = getattr(self, name)
            check_numbers(band, ("mission", name))
            try:
                lo, hi = (float(x) for x in band)
            except (TypeError, ValueError):
                raise InputError(("mission", name), f"expected [low, high] in metres, got {band!r}") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise InputError(("mission", name), f"expected low < high, got {band!r}")
            object.__setattr__(self, name, (lo, hi))

    @classmethod
    def from_dict(cls, data, name: str = "mission") -> "MissionOptions":
        if data is None:
            return cls()
        kwargs = known_fields(data, cls, name)
        try:
            return cls(**kwargs)
        except InputError as e:
            raise e.at(name) from None

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(route=list(self.route), indoor_band=list(self.indoor_band), outdoor_band=list(self.outdoor_band))
        return d
