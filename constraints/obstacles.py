"""The real obstacles and the exact distance to them: boxes (:func:`nearest_box_distance`),
vertical prisms over polygon footprints (buildings from a GeoJSON map), and the obstacle set the
clearance is measured to.

A :class:`Prism` is a simple polygon (its outer ring, (V, 2) m, in the horizontal plane) from
z_low to z_high. The distance from a point to it is exact: horizontally 0 inside the footprint,
else the distance to the nearest edge; vertically the gap to [z_low, z_high]; combined as
sqrt(dh^2 + dz^2). :class:`Obstacles` joins boxes and prisms; the clearance bound takes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .jit import lazy_kernel

__all__ = ["Prism", "Obstacles", "nearest_box_distance"]


@dataclass(frozen=True)
class Prism:
    """ring (V, 2) m: the footprint's outer boundary (closed or not; holes are not modelled:
    a courtyard counts as built); z_low, z_high m; name for messages."""

    ring: np.ndarray
    z_low: float
    z_high: float
    name: str = ""

    def __post_init__(self):
        ring = np.asarray(self.ring, float)
        if ring.ndim != 2 or ring.shape[1] != 2 or not np.isfinite(ring).all():
            raise InputError("ring", f"expected (V, 2) finite vertices, got shape {ring.shape}")
        if len(ring) > 1 and np.allclose(ring[0], ring[-1]):
            ring = ring[:-1]
        if len(ring) < 3:
            raise InputError("ring", f"a footprint needs at least 3 vertices, got {len(ring)}")
        if not (math.isfinite(self.z_low) and math.isfinite(self.z_high) and self.z_high > self.z_low):
            raise InputError("height", f"expected z_low < z_high, got {self.z_low!r}, {self.z_high!r}")
        object.__setattr__(self, "ring", ring)
        object.__setattr__(self, "z_low", float(self.z_low))
        object.__setattr__(self, "z_high", float(self.z_high))

    @property
    def bounds(self) -> np.ndarray:
        """(6,) the bounding box (xmin, ymin, zmin, xmax, ymax, zmax)."""
        lo, hi = self.ring.min(axis=0), self.ring.max(axis=0)
        return np.array([lo[0], lo[1], self.z_low, hi[0], hi[1], self.z_high])

    def contains_xy(self, xy) -> np.ndarray:
        """(M,) bool: inside the footprint (even-odd rule; on an edge counts either way)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        a, b = self.ring, np.roll(self.ring, -1, axis=0)
        x, y = xy[:, 0:1], xy[:, 1:2]
        crosses = ((a[:, 1] > y) != (b[:, 1] > y))
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        return (crosses & (x < x_at)).sum(axis=1) % 2 == 1

    def distance(self, points) -> np.ndarray:
        """(M,) m from each point (M, 3) to the prism (0 inside)."""
        p = np.asarray(points, float).reshape(-1, 3)
        a, b = self.ring, np.roll(self.ring, -1, axis=0)
        d = b - a
        rel = p[:, None, :2] - a[None]
        f = np.clip(np.einsum("mvk,vk->mv", rel, d) / np.maximum(np.einsum("vk,vk->v", d, d), 1e-300), 0.0, 1.0)
        edge = np.linalg.norm(rel - f[:, :, None] * d[None], axis=2).min(axis=1)
        dh = np.where(self.contains_xy(p[:, :2]), 0.0, edge)
        dz = np.maximum(np.maximum(self.z_low - p[:, 2], p[:, 2] - self.z_high), 0.0)
        return np.hypot(dh, dz)

    def to_dict(self) -> dict:
        return {"name": self.name, "footprint": self.ring.tolist(), "z_low": self.z_low, "z_high": self.z_high}


@dataclass(frozen=True)
class Obstacles:
    """The real obstacles a clearance is measured to: boxes (K, 6) m and prisms."""

    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    prisms: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "boxes", np.asarray(self.boxes, float).reshape(-1, 6))
        object.__setattr__(self, "prisms", tuple(self.prisms))

    @classmethod
    def coerce(cls, value) -> "Obstacles | None":
        """Obstacles from None, an Obstacles, or boxes (K, 6)."""
        if value is None or isinstance(value, Obstacles):
            return value
        return cls(np.asarray(value, float).reshape(-1, 6))

    def __len__(self) -> int:
        return len(self.boxes) + len(self.prisms)

    def distance(self, points, chunk: int = 256) -> np.ndarray:
        """(M,) m from each point to the nearest obstacle (inf without any). Prisms are culled
        by their bounding boxes: a prism farther from a chunk's bounding box than the chunk's
        worst current distance cannot be any of its points' nearest."""
        p = np.asarray(points, float).reshape(-1, 3)
        best = nearest_box_distance(p, self.boxes) if len(self.boxes) else np.full(len(p), math.inf)
        if not self.prisms:
            return best
        bounds = np.array([pr.bounds for pr in self.prisms])
        for k in range(0, len(p), chunk):
            q = p[k:k + chunk]
            lo, hi = q.min(axis=0), q.max(axis=0)
            gap = np.linalg.norm(np.maximum(np.maximum(bounds[:, :3] - hi, lo - bounds[:, 3:]), 0.0), axis=1)
            cur = best[k:k + chunk]
            for j in np.argsort(gap):
                if gap[j] > cur.max():
                    break
                cur = np.minimum(cur, self.prisms[j].distance(q))
            best[k:k + chunk] = cur
        return best


def nearest_box_distance(points, boxes, chunk: int = 64) -> np.ndarray:
    """(M,) m: the Euclidean distance from each point (M, 3) to its nearest box (K, 6) (0
    inside one; inf without boxes). Exact, with culling: points are taken chunk by chunk, and
    every point of a chunk is within the chunk's diameter of its first point, so a box farther
    from the chunk's bounding box than that point's nearest box plus the diameter is nobody's
    nearest. Compiled by numba on first use (:func:`_box_kernel`); consecutive samples of a
    flight make tight chunks, so few boxes survive the culling."""
    p = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3))
    boxes = np.ascontiguousarray(np.asarray(boxes, float).reshape(-1, 6))
    if len(boxes) == 0:
        return np.full(len(p), math.inf)
    return _box_kernel()(p, boxes, int(max(1, chunk)))


def _nearest(p, boxes, chunk):
    """The compiled nearest-box distance (numba, cached on disk; imported on first use so that
    ``import constraints`` loads no compiler)."""
    M, K = p.shape[0], boxes.shape[0]
    out = np.empty(M)
    near = np.empty(K, np.int64)
    for k0 in range(0, M, chunk):
        k1 = min(M, k0 + chunk)
        lo = p[k0].copy()
        hi = p[k0].copy()
        for m in range(k0 + 1, k1):
            for a in range(3):
                lo[a] = min(lo[a], p[m, a])
                hi[a] = max(hi[a], p[m, a])
        diam = math.sqrt((hi[0] - lo[0]) ** 2 + (hi[1] - lo[1]) ** 2 + (hi[2] - lo[2]) ** 2)
        first = math.inf  # squared distance from the chunk's first point to its nearest box
        for b in range(K):
            d2 = 0.0
            for a in range(3):
                g = max(boxes[b, a] - p[k0, a], p[k0, a] - boxes[b, 3 + a], 0.0)
                d2 += g * g
            first = min(first, d2)
        reach = math.sqrt(first) + diam + 1e-9
        reach2 = reach * reach
        n = 0
        for b in range(K):  # the boxes within reach of the chunk's bounding box
            d2 = 0.0
            for a in range(3):
                g = max(boxes[b, a] - hi[a], lo[a] - boxes[b, 3 + a], 0.0)
                d2 += g * g
            if d2 <= reach2:
                near[n] = b
                n += 1
        for m in range(k0, k1):
            best = math.inf
            for j in range(n):
                b = near[j]
                d2 = 0.0
                for a in range(3):
                    g = max(boxes[b, a] - p[m, a], p[m, a] - boxes[b, 3 + a], 0.0)
                    d2 += g * g
                best = min(best, d2)
            out[m] = math.sqrt(best)
    return out


_box_kernel = lazy_kernel(_nearest)
