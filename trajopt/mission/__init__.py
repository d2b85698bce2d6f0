"""The delivery mission end to end (paper sections 1, 3.1 and 5.1): warehouse -> exit -> ascent
-> the delivery points in order -> back to the take-off point -> descent -> back through the
warehouse to the start, as one trajectory.

How the pieces join:

* **Legs** are searched on the grid of their own domain, inflated by the vehicle's bounding
  sphere plus the safety distance: indoors (1 m) start -> indoor goal; outdoors (20 m)
  take-off -> D1 -> ... -> D6 -> take-off. Each leg is simplified by the collision-aware RDP
  and wrapped in a corridor of free boxes grown in its own grid and clipped to that domain's
  altitude band. A leg whose opposite came before it (the way back indoors, indoor goal ->
  start; outdoors a route that goes back along a leg) is that leg reversed, its path and its
  boxes, where the opposite's search was exact with a symmetric objective; else it is searched.
* **The boundary** (the world's ``exit``: indoor goal [95, 95, 1] -> transition point
  [100, 100, 5] -> take-off point [100, 100, 25]) is flown as given, not searched: a box
  around each of its two segments, as wide as ``boundary_margin`` allows while keeping the
  clearance from every real obstacle box, verified exactly (box-to-box distance). The
  transition and take-off points are knots the trajectory passes through; the indoor goal ends
  the indoor leg's search, and the knot there is free within the two pieces' boxes (held to
  the point, the turn into the 29.5 deg exit climb was flown at walking pace).
* **The ascent column** (transition -> take-off, and the descent back) is vertical, so the
  climb-angle bound cannot apply there: the column's segment is exempt from it (in the QP and
  in the report) and has its own bounds instead, ``ascent_speed_max`` on |v_z| and
  ``ascent_accel_max`` on |a_z| (``constraints.AscentSpeed``, ``AscentAcceleration``). The
  report's climb-angle row names the exempt windows. With ``vertical_columns`` (the default)
  the column is flown from rest to rest, straight up (and down): outside it the climb bound
  leaves no steeper velocity, so a drone entering it at speed would turn inside it, sideways in
  its box. With ``vertical_columns=False`` it is flown through at speed, inside its box.
* **Flights**: the trajectory stops at each delivery point (a parcel is released there; a
  hover time can be added) and at the foot and top of each column, so the mission is a chain of
  rest-to-rest flights, each one corridor QP + retiming over every domain it crosses (a flight
  whose problem mirrors an earlier one's, the descent and the way back, is that flight reversed
  in time and checked on its own samples): the
  first runs start -> indoor goal -> transition in one optimisation, so it is continuous up to
  jerk across the indoor-boundary junction (the retiming writes C^3 pieces), with no stop
  there. With ``stop_at_deliveries=False`` the outdoor loop (take-off -> the delivery points
  -> take-off) is one flight; with ``vertical_columns=False`` too, the whole mission is.
* **The report** is computed on the joined trajectory: every bound of the limits on dense
  samples, the altitude band of each segment's domain, the clearance from every real obstacle
  box indoors and out, the corridor, the range (15 km) over the whole mission, and the ascent
  bounds in the columns.

The paper's Tables 5-7 report the indoor leg (start -> indoor goal), the outdoor route and
"overall" = indoor + outdoor; our mission also flies back through the warehouse, so the
summary gives the paper's parts and the whole mission separately.
"""

from .options import DEFAULT_ROUTE, MissionOptions
from .plan import plan_mission
from .result import BandWindow, Flight, Junction, Leg, LegKind, MissionResult, PlanStatus
from .summary import PAPER_HYBRID, add_reference, summary

__all__ = ["plan_mission", "MissionOptions", "MissionResult", "Leg", "LegKind", "Flight", "Junction", "BandWindow",
           "PlanStatus", "summary", "add_reference", "DEFAULT_ROUTE", "PAPER_HYBRID"]
