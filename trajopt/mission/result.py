"""What :func:`trajopt.mission.plan_mission` returns: the joined trajectory and, as typed
fields, everything the summary, the figures and the output file read from it."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from constraints import Limits

from ..trajectory import Trajectory
from .options import MissionOptions

__all__ = ["PlanStatus", "LegKind", "Leg", "Flight", "Junction", "BandWindow", "MissionResult"]


class PlanStatus(str, Enum):
    """How planning ended; a mission that cannot be flown raises instead of returning."""

    SUCCESS = "success"


class LegKind(str, Enum):
    """What a leg is: searched inside one domain, or one of the boundary's given segments."""

    INDOOR = "indoor"  # searched on the warehouse grid
    OUTDOOR = "outdoor"  # searched on the city grid
    EXIT = "exit"  # indoor goal -> transition point, flown as given
    ASCENT = "ascent"  # transition -> take-off, the vertical column (climb angle exempt)
    DESCENT = "descent"  # take-off -> transition, the column again
    ENTRY = "entry"  # transition -> indoor goal, the exit flown back in

    @property
    def domain(self) -> str:
        """"indoor", "outdoor" or "boundary": whose altitude band holds on the leg."""
        return self.value if self in (LegKind.INDOOR, LegKind.OUTDOOR) else "boundary"

    @property
    def in_column(self) -> bool:
        return self in (LegKind.ASCENT, LegKind.DESCENT)


@dataclass
class Leg:
    """One searched (or, for the boundary, given) part of the mission between two named
    points: ``path`` (M, 3) m after RDP, ``search_s`` and ``nodes_expanded`` of its search."""

    kind: LegKind
    start: str
    end: str
    path: np.ndarray
    search_s: float = 0.0
    nodes_expanded: int = 0

    @property
    def name(self) -> str:
        """"start -> indoor_goal", "transition -> takeoff (ascent)", ..."""
        return f"{self.start} -> {self.end}" + (f" ({self.kind.value})" if self.kind.in_column else "")

    @property
    def domain(self) -> str:
        return self.kind.domain


@dataclass(frozen=True)
class Flight:
    """One rest-to-rest flight: its name ("start -> D1") and when it starts and ends (s)."""

    name: str
    t_start: float
    t_end: float


@dataclass(frozen=True)
class Junction:
    """Where the trajectory passes from one domain to another ("indoor -> boundary"), s."""

    between: str
    t: float


@dataclass(frozen=True)
class BandWindow:
    """The altitude band [low, high] m in force over [t_start, t_end] s."""

    t_start: float
    t_end: float
    low: float
    high: float


@dataclass
class MissionResult:
    """The planned mission.

    trajectory: the joined :class:`Trajectory` (its ``report`` is the whole mission's); legs:
    the :class:`Leg` list in flight order; flights: each rest-to-rest :class:`Flight`, and
    ``flight_trajectories`` the trajectory of each (what its optimiser and retiming recorded);
    arrivals: point name -> [times, s] at that point (the take-off point, visited twice, has
    two; for the indoor goal, which ends the indoor leg's search but is not held, the time at
    the knot between the indoor leg and the exit, within a few metres of it); junctions: where the domain changes; columns: (t0, t1) s of the ascent and descent
    columns (exempt from the climb angle); altitude_bands: the band in force over time;
    route: the delivery points' names in order, ``points`` name -> (3,) m; obstacles: the
    world's real boxes (K, 6); planning_time_s: wall time of every stage, ``stages`` stage ->
    seconds (``flights_s`` the flights' wall time; on more than one worker the flights' own
    stages are summed over the workers); limits: the limits flown under (their band the union
    of the domains'); workers: the processes the flights were planned on; info: what else
    the plan records (``flights_on_a_thread``: in one process, whether the flights flew on a
    thread beside the search).
    """

    trajectory: Trajectory
    legs: list
    flights: list
    flight_trajectories: list
    arrivals: dict
    junctions: list
    columns: list
    altitude_bands: list
    route: list
    points: dict
    obstacles: np.ndarray
    planning_time_s: float
    stages: dict
    options: MissionOptions
    limits: Limits
    status: PlanStatus = PlanStatus.SUCCESS
    workers: int = 1
    info: dict = field(default_factory=dict)

    @property
    def report(self):
        return self.trajectory.report

    def visited_points(self) -> np.ndarray:
        """(K, 3) m: start, the delivery points in order, start."""
        return np.array([self.points[n] for n in ["start", *self.route, "start"]])

    def legs_of(self, *kinds: LegKind, start: str | None = None) -> list:
        """The legs of these kinds (and from ``start``, when given), in flight order."""
        return [leg for leg in self.legs if leg.kind in kinds and (start is None or leg.start == start)]

    def leg_path(self, legs) -> np.ndarray:
        """The polyline (M, 3) over these legs, in flight order (shared end points once)."""
        rows = []
        for leg in legs:
            p = np.asarray(leg.path, float)
            rows.append(p if not rows else p[1:])
        return np.vstack(rows)

    def path(self, domain: str | None = None) -> np.ndarray:
        """The planner's polyline (after RDP) over the legs of one domain (or all), (M, 3) m."""
        rows = []
        for leg in self.legs:
            if domain is not None and leg.domain != domain:
                continue
            p = np.asarray(leg.path, float)
            rows.append(p if not rows or not np.allclose(rows[-1][-1], p[0]) else p[1:])
        return np.vstack(rows) if rows else np.zeros((0, 3))
