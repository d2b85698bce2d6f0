"""The boundary between the domains, flown as given: a verified box around each segment."""

from __future__ import annotations

import numpy as np

from constraints import InfeasibleError

__all__ = ["boundary_box"]


def _box_gap(box, boxes) -> np.ndarray:
    """Euclidean distance (K,) from one box (6,) to each of boxes (K, 6)."""
    if len(boxes) == 0:
        return np.zeros(0)
    gap = np.maximum(np.maximum(boxes[:, :3] - box[3:], box[:3] - boxes[:, 3:]), 0.0)
    return np.linalg.norm(gap, axis=1)


def boundary_box(a, b, obstacles, radius: float, margin: float, z_band) -> np.ndarray:
    """The box (6,) around segment a-b grown by up to ``margin`` m on every side (halved until it
    keeps ``radius`` from every real obstacle box) and clipped to z_band; raises
    :class:`InfeasibleError` when the segment itself comes closer than radius to an obstacle."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    obstacles = np.asarray(obstacles, float).reshape(-1, 6)
    m = float(margin)
    while True:
        box = np.concatenate([lo - m, hi + m])
        box[2], box[5] = max(box[2], z_band[0]), min(box[5], z_band[1])
        gap = _box_gap(box, obstacles)
        if not len(gap) or gap.min() >= radius:
            return box
        if m < 1e-3:
            k = int(np.argmin(gap))
            raise InfeasibleError(
                f"boundary: the segment {a.tolist()} -> {b.tolist()} passes {gap[k]:.2f} m from obstacle box "
                f"{obstacles[k].tolist()}, closer than the {radius:.2f} m the vehicle needs", failed=["clearance"])
        m = m / 2 if m > 0.05 else 0.0
