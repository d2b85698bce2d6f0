"""The faces a constraint object may have, each with one declared signature, and what the QP
face is given about a polynomial piece.

A bound implements :class:`Checked` always and any of the others where it applies. The
protocols are runtime-checkable: the QP accepts extra bounds only when ``isinstance(bound,
QPFace)``, and ``tests/constraints/test_faces.py`` holds every bound to the signature of each
face it has. Nothing dispatches on a bound's name.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Piece", "Pieces", "Checked", "ToppraFace", "QPFace", "QPIntervalFace", "QPBatchFace", "CasadiFace"]


class Piece:
    """What a QP face needs about piece i of a polynomial trajectory: ``index``; ``position``
    (n + 1, n + 1), the power coefficients -> Bernstein control points map; ``velocity``
    (n, n + 1), power coefficients -> control points of the derivative in normalised time
    (T times the velocity's); ``direction`` (2,) the unit horizontal direction of the piece's
    chord (None when it is vertical)."""

    def __init__(self, index: int, position: np.ndarray, velocity: np.ndarray, direction):
        self.index, self.position, self.velocity, self.direction = index, position, velocity, direction


class Pieces:
    """All N pieces of a QP at once, for a face that emits every piece's rows in one call
    (:class:`QPBatchFace`): ``count``; ``position`` and ``velocity`` as :class:`Piece`'s (the
    same for every piece); ``directions`` (N, 2) each piece's unit horizontal chord direction
    (NaN where it is vertical)."""

    def __init__(self, count: int, position: np.ndarray, velocity: np.ndarray, directions: np.ndarray):
        self.count, self.position, self.velocity, self.directions = int(count), position, velocity, directions

    def piece(self, i: int) -> Piece:
        """Piece i, as a per-piece face reads it."""
        d = self.directions[i]
        return Piece(i, self.position, self.velocity, None if np.isnan(d[0]) else d)


@runtime_checkable
class Checked(Protocol):
    """Every bound: its report rows over a sampled trajectory (``t`` (M,), ``p``, ``v``, ``a``,
    ``j`` (M, 3), SI units). ``time_power``: its worst value scales as alpha^-time_power when
    every duration is stretched by alpha (0: a property of the curve alone)."""

    time_power: int

    def check(self, samples) -> list: ...


@runtime_checkable
class ToppraFace(Protocol):
    """A bound on the speed profile along a fixed path, as a toppra constraint (or None where
    it does not bound it). s_windows: path-parameter ranges [(s0, s1), ...] a windowed bound
    (the ascent column's) applies in; the others ignore it."""

    def toppra(self, s_windows=()): ...


@runtime_checkable
class QPFace(Protocol):
    """Linear rows over one piece's power coefficients: (R (m, 3, n + 1), h (m,)) meaning
    sum_axis R[:, axis] @ a_axis <= h, or None where the bound does not apply to the piece."""

    def qp_rows(self, piece: Piece): ...


@runtime_checkable
class QPIntervalFace(Protocol):
    """A QP face whose rows come with two sides: (R (m, 3, n + 1), lo (m,), hi (m,)) meaning
    lo <= sum_axis R[:, axis] @ a_axis <= hi (an infinite side is absent), or None. A bound
    with it has ``qp_rows`` too (the same rows, one side each); the QP reads this one, so a
    solver that takes two-sided rows gets each row once. The QP reads only this face of a bound
    that has both: a subclass that changes its rows overrides this one (``qp_rows`` follows)."""

    def qp_interval_rows(self, piece: Piece): ...


@runtime_checkable
class QPBatchFace(Protocol):
    """Every piece's rows of a bound's QP face in one call: (R (m, 3, n + 1), lo (m,), hi (m,),
    piece (m,) int64), two-sided (lo is -inf for the rows of a one-sided ``qp_rows``), each
    piece's rows in the order and with the values its per-piece face gives (a call per piece
    and face was a thousand calls a mission). The QP reads it only where the class that
    defines it also defines the per-piece face, or derives from the one that does: a subclass
    that changes its per-piece rows without it is read piece by piece."""

    def qp_rows_all(self, pieces: Pieces): ...


@runtime_checkable
class CasadiFace(Protocol):
    """g <= 0 at collocation points, for casadi expressions v, a (three each), scaled by the
    reference speed v_ref, with the bound tightened by ``margin`` (a fraction)."""

    def casadi(self, v, a, v_ref: float, margin: float = 0.0): ...
