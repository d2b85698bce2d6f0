"""Axis-aligned boxes: the obstacle geometry the worlds are built from.

A box is a row ``(xmin, ymin, zmin, xmax, ymax, zmax)`` in metres; a set of boxes is a
``(K, 6)`` float array. Boxes are closed sets; a box may be flat (``min == max`` on an axis).
"""

from __future__ import annotations

import numpy as np

from constraints.errors import InputError, check_numbers
from constraints.obstacles import nearest_box_distance

__all__ = ["as_boxes", "point_box_distance", "box_gap", "boxes_overlap_interior"]


def as_boxes(boxes, name: str = "boxes") -> np.ndarray:
    """Validate and return boxes as a ``(K, 6)`` float array.

    Raises ``ValueError`` naming the offending box when a row is not six finite numbers
    or its minimum exceeds its maximum on some axis.
    """
    if boxes is None:
        return np.zeros((0, 6))
    check_numbers(boxes, name)
    try:
        arr = np.asarray(boxes, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(name, f"expected rows of 6 numbers (xmin, ymin, zmin, xmax, ymax, zmax): {exc}") from None
    if arr.size == 0:
        return np.zeros((0, 6))
    if arr.ndim == 1 and arr.shape[0] == 6:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise InputError(name, f"expected rows of 6 numbers (xmin, ymin, zmin, xmax, ymax, zmax), got shape {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError((name, i), f"= {arr[i].tolist()}: every coordinate must be a finite number", sep=" ")
    inverted = arr[:, :3] > arr[:, 3:]
    if inverted.any():
        i, ax = (int(v) for v in np.argwhere(inverted)[0])
        axis = "xyz"[ax]
        raise InputError((name, i), f"= {arr[i].tolist()}: {axis}min {arr[i, ax]:g} exceeds {axis}max {arr[i, ax + 3]:g}",
                         sep=" ")
    return arr


def point_box_distance(points, boxes) -> np.ndarray:
    """Euclidean distance from each point to the nearest box (0 inside a box).

    points: (M, 3) or (3,); boxes: (K, 6). Returns (M,) metres (a float for one point);
    ``inf`` when there are no boxes.
    """
    p = np.asarray(points, dtype=float)
    single = p.ndim == 1
    p = np.atleast_2d(p)
    out = nearest_box_distance(p, as_boxes(boxes))
    return float(out[0]) if single else out


def box_gap(a, b) -> float:
    """Euclidean distance between two closed boxes (0 when they touch or overlap)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    gap = np.maximum(np.maximum(a[:3] - b[3:], b[:3] - a[3:]), 0.0)
    return float(np.sqrt((gap**2).sum()))


def boxes_overlap_interior(a, b) -> bool:
    """True when the open interiors of two boxes intersect (touching faces do not count)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return bool(np.all(a[:3] < b[3:]) and np.all(b[:3] < a[3:]))
