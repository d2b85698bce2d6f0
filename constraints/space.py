"""The bounds on where the vehicle may be: the altitude band (Eq. 14), the corridor, the
clearance from obstacles and the range (Eq. 11)."""

from __future__ import annotations

import math

import numpy as np

from .bound import Bound, norm, one_sided, qp_rows_of, worst
from .errors import InputError
from .jit import lazy_kernel
from .segments import segment_of
from .obstacles import Obstacles
from .report import Check

__all__ = ["Altitude", "CorridorContainment", "Clearance", "Range"]


class Altitude:
    """h_min <= z <= h_max (Eq. 14): two checks, ``altitude_min`` and ``altitude_max``.

    bands (N, 2) with knots (N + 1,) s: a band per segment instead (a mission flies indoors
    and out, each domain with its own band); the checks then report the worst margin, as
    ``altitude_min`` = h_min + min(z - band low) and ``altitude_max`` = h_max + max(z - band
    high), against h_min and h_max, the lowest low and the highest high."""

    time_power = 0
    names = ("altitude_min", "altitude_max")  # the checks it makes

    def __init__(self, h_min, h_max, bands=None, knots=None):
        self.h_min = None if h_min is None else float(h_min)
        self.h_max = None if h_max is None else float(h_max)
        self.bands = None if bands is None else np.asarray(bands, float).reshape(-1, 2)
        self.knots = None if knots is None else np.asarray(knots, float)
        if self.bands is not None:
            if self.knots is None or len(self.knots) != len(self.bands) + 1:
                raise InputError("bands", "need knots, one more than bands (one band per segment)")
            self.h_min, self.h_max = float(self.bands[:, 0].min()), float(self.bands[:, 1].max())

    def qp_interval_rows(self, piece):
        """Every position control point's z in [h_min, h_max] (so the whole piece is)."""
        M = piece.position
        m = len(M)
        lo = -math.inf if self.h_min is None else self.h_min
        hi = math.inf if self.h_max is None else self.h_max
        return qp_rows_of(rz=M, h=np.zeros(m), n=M.shape[1])[0], np.full(m, lo), np.full(m, hi)

    def qp_rows_all(self, pieces):
        """The rows of :meth:`qp_interval_rows` for every piece (the same for each)."""
        R, lo, hi = self.qp_interval_rows(pieces.piece(0))
        n = pieces.count
        return np.tile(R, (n, 1, 1)), np.tile(lo, n), np.tile(hi, n), np.repeat(np.arange(n), len(R))

    def qp_rows(self, piece):
        """The rows of :meth:`qp_interval_rows`, one side each."""
        return one_sided(*self.qp_interval_rows(piece))

    def check(self, s):
        z, t = s["p"][:, 2], s["t"]
        if self.bands is not None:
            i = segment_of(self.knots, t)
            b = np.take(self.bands, i, axis=0)  # whole rows (bands[i, 0] gathers slower)
            lo, tlo = worst(self.h_min + z - b[:, 0], t, upper=False)
            hi, thi = worst(self.h_max + z - b[:, 1], t, upper=True)
            return [Check("altitude_min", lo, self.h_min, False, "m", tlo, "worst margin over the segment bands"),
                    Check("altitude_max", hi, self.h_max, True, "m", thi, "worst margin over the segment bands")]
        lo, tlo = worst(z, t, upper=False)
        hi, thi = worst(z, t, upper=True)
        return [Check("altitude_min", lo, self.h_min, False, "m", tlo), Check("altitude_max", hi, self.h_max, True, "m", thi)]


class CorridorContainment(Bound):
    """Every sample inside the box of its segment: the largest distance outside (m) <= 0.

    boxes: (N, 6) (xmin, ymin, zmin, xmax, ymax, zmax), kept as a read-only copy (the QP rows
    of every piece are made from it once; assign new boxes to change them); knots: (N + 1,)
    segment times, s.
    """

    name, unit = "corridor", "m"

    def __init__(self, boxes, knots=None):
        self.boxes = boxes
        self.knots = None if knots is None else np.asarray(knots, float)
        self.limit = 0.0

    @property
    def boxes(self) -> np.ndarray:
        return self._boxes

    @boxes.setter
    def boxes(self, boxes):
        b = np.array(boxes, float).reshape(-1, 6)
        b.setflags(write=False)
        self._boxes = b

    def qp_interval_rows(self, piece):
        """Every position control point of piece i inside box i (convex hull: the piece is):
        rows axis by axis, each between the box's two faces on that axis."""
        R, lo, hi = self._rows_template(piece.position)
        return R, lo[piece.index], hi[piece.index]

    def qp_rows_all(self, pieces):
        """The rows of :meth:`qp_interval_rows` for every piece at once."""
        R, lo, hi = self._rows_template(pieces.position)
        at = np.arange(pieces.count)
        return (np.broadcast_to(R, (pieces.count,) + R.shape).reshape(-1, *R.shape[1:]), lo[at].reshape(-1),
                hi[at].reshape(-1), np.repeat(at, len(R)))

    def _rows_template(self, M):
        """(R (3 m, 3, n), lo (N, 3 m), hi (N, 3 m)): the rows, the same for every piece, and
        each box's sides (read-only, made once per position map and boxes)."""
        n, m = M.shape[1], len(M)
        made = getattr(self, "_template", (None, None))
        if made[0] is not M or made[1] is not self._boxes:
            R = np.zeros((3 * m, 3, n))
            for axis in range(3):
                R[m * axis:m * (axis + 1), axis] = M
            lo, hi = np.repeat(self._boxes[:, :3], m, axis=1), np.repeat(self._boxes[:, 3:], m, axis=1)
            for a in (R, lo, hi):
                a.setflags(write=False)  # shared by every piece: a caller must not write into them
            self._template = (M, self._boxes, R, lo, hi)
        return self._template[2:]

    def qp_rows(self, piece):
        """The rows of :meth:`qp_interval_rows`, one side each."""
        return one_sided(*self.qp_interval_rows(piece))

    def values(self, s):
        t, p = s["t"], s["p"]
        if self.knots is None or len(self.knots) != len(self._boxes) + 1:
            raise InputError("knots", f"the corridor check needs a box per segment: {len(self._boxes)} boxes, "
                                      f"{'no' if self.knots is None else len(self.knots)} knots")
        return _outside_kernel()(np.ascontiguousarray(p, float), segment_of(self.knots, t), self._boxes), t


def _outside_boxes(p, box_of, boxes):
    """(M,) m: how far each point p (M, 3) lies outside its box boxes[box_of] (0 inside),
    compiled by numba on first use (five numpy passes and a gather of the boxes before: a
    third of a flight's report)."""
    out = np.empty(p.shape[0])
    for m in range(p.shape[0]):
        b = box_of[m]
        d2 = 0.0
        for a in range(3):
            g = max(boxes[b, a] - p[m, a], p[m, a] - boxes[b, 3 + a], 0.0)
            d2 += g * g
        out[m] = math.sqrt(d2)
    return out


_outside_kernel = lazy_kernel(_outside_boxes)


class Clearance(Bound):
    """The distance from every sample to every real obstacle >= radius (m): the vehicle's
    bounding sphere plus the safety distance. obstacles: boxes (K, 6) or an
    :class:`~constraints.obstacles.Obstacles` (boxes and prisms)."""

    name, unit, upper = "clearance", "m", False

    def __init__(self, obstacles, radius):
        self.obstacles = Obstacles.coerce(obstacles)
        self.boxes = self.obstacles.boxes
        self.limit = float(radius)

    def values(self, s):
        return self.obstacles.distance(s["p"]), s["t"]


class Range(Bound):
    """The flown length (sum of |dp| over the samples) <= range_max (Eq. 11)."""

    name, unit = "range", "m"
    over_pieces = "sum"

    def __init__(self, range_max):
        self.limit = float(range_max)

    def values(self, s):
        return np.array([float(norm(np.diff(s["p"], axis=0)).sum())]), np.array([float(s["t"][-1])])
