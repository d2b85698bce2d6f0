"""The corridor QP of the minimum snap (paper section 4.3): the snap energy over the power
coefficients (:mod:`trajopt.optim.minsnap`), waypoint, boundary and continuity equalities, and
the inequality rows every constraint object emits for each piece (its ``qp_rows`` face, or
``qp_interval_rows`` where the rows have two sides: the corridor, the altitude band, the linear
climb bound). Solved by PIQP with its multistage KKT solver by default, called directly with the
two-sided rows (:data:`DIRECT_BACKENDS`), then by Clarabel through qpsolvers (any installed
qpsolvers backend by name, given each row's sides as two rows); :func:`qp_cvxpy` states the same
problem in cvxpy.
"""

from __future__ import annotations

import importlib.util
import logging
import math
import re
import time
import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from constraints import (
    Altitude, ClimbAngle, CorridorContainment, InputTypeError, Pieces, QPFace,
)
from constraints.budget import check_memory, check_time, time_left
from constraints.jit import lazy_kernel

from ..trajectory import Method, Trajectory, bernstein_matrix
from .minsnap import DEGREE, NC, boundary_state, snap_gram
from .result import SolverResult, SolveStatus

__all__ = ["qp", "qp_cvxpy", "qp_matrices", "qp_problem", "CorridorQP", "to_trajectory", "default_solver", "DEFAULT_SOLVER", "FAST_OPTIONS",
           "PREFERRED_SOLVERS"]

log = logging.getLogger(__name__)


def _equality_rows(w, T, fixed, start, end):
    """(A (me, N * 3 * 8) CSC, b (me,)): boundary states, interior knots (at their waypoint or
    merely continuous) and continuity up to snap, over x ordered (segment, axis, coefficient).
    Rows in the order: per axis the boundary rows (per derivative d the start's, then the
    end's), then per axis the knot rows (the fixed knots' left ends, their right starts, the
    free knots' junctions, then continuity d = 1..4 scaled by (T_i / T_{i-1}) ** (d / 2));
    the entries written by one compiled pass (:func:`_equality_entries`: a hundred numpy calls
    a QP before, half of its matrices' time)."""
    T = np.ascontiguousarray(T, float)
    N = len(T)
    is_fixed = np.zeros(max(N - 1, 0), np.bool_)
    is_fixed[[i - 1 for i in fixed if 0 < i < N]] = True
    mf, m = int(is_fixed.sum()), N - 1
    n_rows = 24 + (3 * (2 * mf + (m - mf) + 4 * m) if N > 1 else 0)
    # entries: the boundary rows' 3 * (4 + 26), each fixed knot 3 * 9, each free knot 3 * 9, each knot's continuity 3 * 26
    n_entries = 3 * 30 + 27 * mf + 27 * (m - mf) + 78 * m
    r, c, v = np.empty(n_entries, np.int64), np.empty(n_entries, np.int64), np.empty(n_entries)
    b = np.zeros(n_rows)
    _equality_kernel()(T, is_fixed, np.ascontiguousarray(w, float), np.ascontiguousarray(np.asarray(start, float)[:4]),
                       np.ascontiguousarray(np.asarray(end, float)[:4]), r, c, v, b)
    return _csc(r, c, v, (n_rows, N * 3 * NC)), b


def _csc(r, c, v, shape) -> sp.csc_matrix:
    """The (shape) CSC matrix of the entries (r, c, v) (M,): scipy's ``csc_matrix((v, (r, c)))``
    (rows ascending within a column, duplicates summed), its arrays made by one compiled pass
    (:func:`_column_entries`) instead of scipy's COO matrix, conversion and checks."""
    # 32-bit indices where they fit, as scipy would make them (it reads 64-bit ones' contents first)
    index = np.int32 if max(len(r), *shape) < 2**31 else np.int64
    indptr = np.empty(shape[1] + 1, index)
    indices, data = np.empty(len(r), index), np.empty(len(r))
    nnz = _column_kernel()(np.ascontiguousarray(r, np.int64), np.ascontiguousarray(c, np.int64),
                           np.ascontiguousarray(v, float), shape[0], indptr, indices, data)
    if nnz < 0:
        raise ValueError(f"qp: an entry outside the {shape[0]} x {shape[1]} matrix")
    return sp.csc_matrix((data[:nnz], indices[:nnz], indptr), shape=shape)


def _column_entries(r, c, v, n_rows, indptr, indices, data) -> int:
    """CSC arrays (indptr (n + 1,), indices, data) of the entries (r, c, v) of an (n_rows, n)
    matrix: column by column, rows ascending within a column (entries of one column kept in
    their order, then sorted by insertion: a column holds a few), entries at one place summed;
    returns the count kept, or -1 (nothing written) for an entry outside the matrix (compiled
    by numba on first use)."""
    n = len(indptr) - 1
    for k in range(len(c)):
        if c[k] < 0 or c[k] >= n or r[k] < 0 or r[k] >= n_rows:
            return -1
    for j in range(n + 1):
        indptr[j] = 0
    for k in range(len(c)):
        indptr[c[k] + 1] += 1
    for j in range(n):
        indptr[j + 1] += indptr[j]
    fill = indptr[:-1].copy()
    for k in range(len(c)):
        q = fill[c[k]]
        indices[q], data[q] = r[k], v[k]
        fill[c[k]] += 1
    out = 0
    for j in range(n):
        a, e = indptr[j], indptr[j + 1]
        for q in range(a + 1, e):  # insertion sort by row, stable
            row, val = indices[q], data[q]
            p = q - 1
            while p >= a and indices[p] > row:
                indices[p + 1], data[p + 1] = indices[p], data[p]
                p -= 1
            indices[p + 1], data[p + 1] = row, val
        start = out
        for q in range(a, e):
            if out > start and indices[out - 1] == indices[q]:
                data[out - 1] += data[q]
            else:
                indices[out], data[out] = indices[q], data[q]
                out += 1
        indptr[j] = start
    indptr[n] = out
    return out


def _equality_entries(T, is_fixed, w, start, end, r, c, v, b):
    """The entries (r, c, v) and right-hand side b of :func:`_equality_rows` (compiled by numba
    on first use). The d-th derivative at s = 1 takes coefficient k times k! / (k - d)!; a
    knot's continuity rows are scaled by (T_i / T_{i-1}) ** (d / 2) on the left and its inverse
    on the right, so every row is O(1) whatever the durations."""
    N = len(T)
    fact = np.array([1.0, 1.0, 2.0, 6.0, 24.0])
    q = 0
    for a in range(3):  # the boundary rows: axis a, derivative d -> rows 8 a + 2 d (start), + 1 (end)
        for d in range(4):
            r[q], c[q], v[q] = 8 * a + 2 * d, a * 8 + d, fact[d]
            q += 1
            for k in range(d, 8):
                ff = 1.0
                for j in range(d):
                    ff *= k - j
                r[q], c[q], v[q] = 8 * a + 2 * d + 1, ((N - 1) * 3 + a) * 8 + k, ff
                q += 1
            b[8 * a + 2 * d] = start[d, a]
            b[8 * a + 2 * d + 1] = end[d, a]
    if N == 1:
        return
    m = N - 1
    mf = 0
    for i in range(m):
        mf += is_fixed[i]
    mfree = m - mf
    per_axis = 2 * mf + mfree + 4 * m
    for a in range(3):
        base = 24 + per_axis * a
        jf = jfree = 0
        for i in range(m):  # knot i + 1, between segments i and i + 1
            left = (i * 3 + a) * 8
            right = ((i + 1) * 3 + a) * 8
            if is_fixed[i]:  # p_i(1) = w = p_{i+1}(0)
                for k in range(8):
                    r[q], c[q], v[q] = base + jf, left + k, 1.0
                    q += 1
                r[q], c[q], v[q] = base + mf + jf, right, 1.0
                q += 1
                b[base + jf] = b[base + mf + jf] = w[i + 1, a]
                jf += 1
            else:  # p_i(1) = p_{i+1}(0)
                for k in range(8):
                    r[q], c[q], v[q] = base + 2 * mf + jfree, left + k, 1.0
                    q += 1
                r[q], c[q], v[q] = base + 2 * mf + jfree, right, -1.0
                q += 1
                jfree += 1
            ratio, inverse = T[i + 1] / T[i], T[i] / T[i + 1]
            for d in range(1, 5):
                # (T_i / T_{i-1}) ** (d / 2) as numpy's power takes it: a square root, the ratio itself, the
                # general power, a square
                if d == 1:
                    lf, rf = math.sqrt(ratio), math.sqrt(inverse)
                elif d == 2:
                    lf, rf = ratio, inverse
                elif d == 3:
                    lf, rf = ratio ** 1.5, inverse ** 1.5
                else:
                    lf, rf = ratio * ratio, inverse * inverse
                row = base + 2 * mf + mfree + (d - 1) * m + i
                for k in range(d, 8):
                    ff = 1.0
                    for j in range(d):
                        ff *= k - j
                    r[q], c[q], v[q] = row, left + k, lf * ff
                    q += 1
                r[q], c[q], v[q] = row, right + d, -fact[d] * rf
                q += 1


_equality_kernel = lazy_kernel(_equality_entries)
_column_kernel = lazy_kernel(_column_entries)


def qp_matrices(waypoints, durations, boxes=None, z_band=None, tan_gamma=None, climb_exempt=(),
                v0=None, a0=None, vT=None, aT=None, pass_waypoints=True, extra=(), j0=None, jT=None):
    """P, q, A, b, G, h of the corridor QP (sparse) over x (N * 3 * 8,): minimise
    x' P x / 2 + q' x subject to A x = b and G x <= h (the one-sided form the qpsolvers
    backends take; :func:`qp_problem` gives the same QP with two-sided rows, PIQP's form).

    boxes: (N, 6) one axis-aligned box per segment (xmin, ymin, zmin, xmax, ymax, zmax) that
    every position control point of that segment must lie in; z_band (lo, hi); tan_gamma: the
    climb bound as tan(gamma_max), applied to the velocity control points of every segment not
    in climb_exempt, along the segment's horizontal direction (a linear inner approximation:
    |v_z| <= tan(gamma) v . d_h implies |v_z| <= tan(gamma) |v_h|). pass_waypoints: True (every
    interior knot at its waypoint), False (knots free inside the boxes) or the interior knot
    indices to fix. extra: more constraint objects with a ``qp_rows(piece)`` face. The rows
    come from the constraint objects' QP faces: corridor, altitude, climb. The
    altitude rows are left out when every box already lies inside the band (they would repeat
    the corridor's).
    """
    return _Forms(*_qp_parts(waypoints, durations, boxes, z_band, tan_gamma, climb_exempt, v0, a0, vT, aT,
                             pass_waypoints, extra, j0, jT)).one_sided()


def qp_problem(waypoints, durations, boxes=None, z_band=None, tan_gamma=None, climb_exempt=(),
               v0=None, a0=None, vT=None, aT=None, pass_waypoints=True, extra=(), j0=None, jT=None) -> "CorridorQP":
    """The corridor QP of :func:`qp_matrices` with two-sided rows ``lo <= g x <= hi``, as the
    faces with ``qp_interval_rows`` emit them (a control point between a box's two faces, the
    altitude band; a one-sided row has an infinite side). PIQP takes that form and solves the
    100-piece corridor about a fifth faster than with each row's sides as two rows."""
    return _Forms(*_qp_parts(waypoints, durations, boxes, z_band, tan_gamma, climb_exempt, v0, a0, vT, aT,
                             pass_waypoints, extra, j0, jT)).two_sided()


def _qp_parts(waypoints, durations, boxes=None, z_band=None, tan_gamma=None, climb_exempt=(),
              v0=None, a0=None, vT=None, aT=None, pass_waypoints=True, extra=(), j0=None, jT=None):
    """P, q, A, b and the inequality rows lo (m,) <= R (m, 3, 8) <= hi (m,) of pieces own (m,)."""
    w = np.asarray(waypoints, float)
    T = np.asarray(durations, float).reshape(-1)
    N = len(T)
    nx = N * 3 * NC
    if pass_waypoints is True:
        fixed = set(range(1, N))
    elif pass_waypoints is False or pass_waypoints is None:
        fixed = set()
    else:
        fixed = {int(k) for k in pass_waypoints}
    # objective: scaled by Tref^7 so that it is O(1)
    Tref = float(np.exp(np.log(T).mean()))
    P = _block_diagonal(np.repeat((Tref / T) ** 7, 3), snap_gram())
    q = np.zeros(nx)
    start = boundary_state([w[0], v0, a0, j0], T[0], "start")
    end = boundary_state([w[-1], vT, aT, jT], T[-1], "end")
    A, b = _equality_rows(w, T, fixed, start, end)

    # the inequality faces: each constraint object emits its rows for each piece
    faces = []
    box = None if boxes is None else np.asarray(boxes, float).reshape(-1, 6)
    if box is not None:
        faces.append(CorridorContainment(box))
    if z_band is not None and not (box is not None and np.all(box[:, 2] >= z_band[0]) and np.all(box[:, 5] <= z_band[1])):
        faces.append(Altitude(*z_band))
    if tan_gamma is not None:
        faces.append(ClimbAngle(math.atan(tan_gamma), exempt_pieces=climb_exempt))
    for j, face in enumerate(extra):
        if not isinstance(face, QPFace):
            raise InputTypeError(("extra", j), f"{type(face).__name__} has no qp_rows(piece) face")
        faces.append(face)
    M, Mv = bernstein_matrix(DEGREE), _velocity_points()
    dh = w[1:, :2] - w[:-1, :2]
    Lh = np.linalg.norm(dh, axis=1)
    vertical = Lh <= 1e-9
    pieces = Pieces(N, M, Mv, np.where(vertical[:, None], np.nan, dh / np.where(vertical, 1.0, Lh)[:, None]))
    # each face's rows for every piece (in one call where it has a batch face), then piece by
    # piece in the faces' order: a face with two-sided rows gives them so (each row once)
    Rs, los, his, owns = [], [], [], []
    for face in faces:
        out = face.qp_rows_all(pieces) if _batch_face(face) else _rows_piece_by_piece(face, pieces)
        if out is not None and len(out[0]):
            for acc, part in zip((Rs, los, his, owns), out):
                acc.append(part)
    # whether the rows that couple the axes are worth setting aside first (:func:`_solve_apart`):
    # the climb rows are the mission's only ones, and they press where a chord climbs steeply
    # (one piece is one stage either way: its reordering cost more than it saved, 1.58 against
    # 1.27 ms a call on the ascent column)
    apart = N > 1 and not extra and (tan_gamma is None or _gentle_chords(w, Lh, climb_exempt, tan_gamma))
    if not Rs:
        return P, q, A, b, np.zeros((0, 3, NC)), np.zeros(0), np.zeros(0), np.zeros(0, np.int64), apart
    own = np.concatenate(owns)
    order = np.argsort(own, kind="stable")
    R, lo, hi, own = np.concatenate(Rs)[order], np.concatenate(los).astype(float)[order], \
        np.concatenate(his).astype(float)[order], own[order]
    known = np.zeros(N + 1, bool)
    known[[0, N]] = True
    known[sorted(k for k in fixed if 0 < k < N)] = True
    # a row with no finite side bounds nothing (an unbounded box face, a band without an end)
    keep = _not_implied(R, lo, hi, own, w, known) & (np.isfinite(lo) | np.isfinite(hi))
    return P, q, A, b, R[keep], lo[keep], hi[keep], own[keep], apart


#: the climb rows are set aside first (:func:`_solve_apart`) when no chord of a piece they
#: bind climbs more than this share of the bound. On the delivery mission's QPs the rows held
#: at the relaxed optimum wherever the steepest chord climbed at most 0.76 of the bound, and
#: bound it at 0.82 (the climb to D1) and 0.98 (the warehouse's exit); a guess that sets them
#: aside where they bind costs the relaxed solve (about half the whole one's time), one that
#: keeps them where they would hold costs nothing against solving the whole QP
GENTLE_CLIMB_SHARE = 0.5


def _gentle_chords(w, Lh, climb_exempt, tan_gamma) -> bool:
    """Whether every chord (waypoints w (N + 1, 3), horizontal lengths Lh (N,) m) of a piece
    with climb rows climbs at most :data:`GENTLE_CLIMB_SHARE` of tan_gamma: the exempt pieces
    and the vertical ones have none (the climb face leaves them out)."""
    judged = Lh > 1e-9
    judged[[i for i in climb_exempt if 0 <= i < len(Lh)]] = False
    dz = np.abs(w[1:, 2] - w[:-1, 2])
    return bool(np.all(dz[judged] <= GENTLE_CLIMB_SHARE * tan_gamma * Lh[judged]))


@lru_cache(maxsize=1)
def _velocity_points() -> np.ndarray:
    """(NC - 1, NC) power coefficients -> T times the velocity's Bernstein control points (read-only)."""
    out = bernstein_matrix(DEGREE - 1) @ np.array([[(k + 1) if c == k + 1 else 0.0 for c in range(NC)]
                                                   for k in range(NC - 1)])
    out.setflags(write=False)
    return out


def _batch_face(face) -> bool:
    """Whether the QP reads the face's rows for every piece at once (:class:`QPBatchFace`): only
    where that method comes with the class's own per-piece face (a subclass that changes its
    per-piece rows without it is read piece by piece). By the class (a protocol's isinstance
    took a tenth of a QP's rows)."""
    return _batch_class(type(face))


@lru_cache(maxsize=64)
def _batch_class(cls) -> bool:
    if not callable(getattr(cls, "qp_rows_all", None)):
        return False
    name = "qp_interval_rows" if callable(getattr(cls, "qp_interval_rows", None)) else "qp_rows"
    mro = cls.__mro__
    owner = next(k for k in mro if name in k.__dict__)
    return issubclass(next(k for k in mro if "qp_rows_all" in k.__dict__), owner)


def _rows_piece_by_piece(face, pieces):
    """(R, lo, hi, piece) of a face's per-piece rows (``qp_interval_rows`` where it has them,
    else ``qp_rows`` with lower sides -inf), or None."""
    two = callable(getattr(face, "qp_interval_rows", None))
    Rs, los, his, owns = [], [], [], []
    for i in range(pieces.count):
        out = face.qp_interval_rows(pieces.piece(i)) if two else face.qp_rows(pieces.piece(i))
        if out is None:
            continue
        Rs.append(out[0])
        los.append(np.asarray(out[1], float) if two else np.full(len(out[0]), -np.inf))
        his.append(out[2] if two else out[1])
        owns.append(np.full(len(out[0]), i, np.int64))
    return None if not Rs else (np.concatenate(Rs), np.concatenate(los), np.concatenate(his), np.concatenate(owns))


@dataclass(frozen=True)
class CorridorQP:
    """The corridor QP in two-sided form: minimise x' P x / 2 + q' x subject to A x = b and
    lo <= G x <= hi. P (n, n), A (me, n), G (mi, n) sparse CSC over x (N * 3 * 8,); b (me,);
    lo, hi (mi,) with -inf / +inf on a row's missing side; G None when there are no rows."""

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    G: sp.csc_matrix | None
    lo: np.ndarray
    hi: np.ndarray


def _sparse_rows(R, own, nx, new=None):
    """The rows R (m, 3, 8) of pieces own (m,) as a sparse (m, nx) CSC matrix (None if m = 0),
    over x ordered (piece, axis, coefficient), or with each variable at its place new (nx,)
    (:func:`_axis_major`)."""
    if len(R) == 0:
        return None
    flat = R.reshape(-1)
    at = np.flatnonzero(flat != 0)  # row by row, columns ascending: (axis, coefficient) of the row's piece
    r, col = np.divmod(at, 3 * NC)
    col = own[r] * (3 * NC) + col
    return _csc(r, col if new is None else new[col], flat[at], (len(R), nx))


@lru_cache(maxsize=64)
def _axis_major(N: int) -> tuple[np.ndarray, np.ndarray]:
    """(new, old) (N * 3 * NC,): the place of each variable (piece, axis, coefficient) in the
    order (axis, piece, coefficient), and the variable at each place (read-only)."""
    i, a, k = np.meshgrid(np.arange(N), np.arange(3), np.arange(NC), indexing="ij")
    new = ((a * N + i) * NC + k).reshape(-1)
    old = np.argsort(new)
    for m in (new, old):
        m.setflags(write=False)
    return new, old


def _blocks_moved(P, N: int) -> sp.csc_matrix:
    """The objective of :func:`_block_diagonal` (one 8 x 8 block per (piece, axis), each of
    the same pattern) with its blocks in the order (axis, piece): the pattern stays, the
    blocks' values move."""
    assert P.nnz % (3 * N) == 0 and P.shape == (3 * N * NC,) * 2, "not one block per (piece, axis)"
    data = P.data.reshape(N, 3, -1).transpose(1, 0, 2).reshape(-1)
    return sp.csc_matrix((data, P.indices, P.indptr), shape=P.shape)


def _columns_moved(M, old) -> sp.csc_matrix:
    """CSC M with its columns in the order old (the old column of each new one), by one
    compiled pass (:func:`_move_columns`; a dozen numpy calls took 0.11 ms a city QP)."""
    indptr, indices, data = np.empty_like(M.indptr), np.empty_like(M.indices), np.empty_like(M.data)
    _move_kernel()(M.indptr, M.indices, M.data, old, indptr, indices, data)
    return sp.csc_matrix((data, indices, indptr), shape=M.shape)


def _move_columns(indptr, indices, data, old, out_indptr, out_indices, out_data):
    """The CSC arrays of the matrix (indptr, indices, data) with column j of the result its
    column old[j] (compiled by numba on first use)."""
    out_indptr[0] = 0
    q = 0
    for j in range(len(old)):
        for p in range(indptr[old[j]], indptr[old[j] + 1]):
            out_indices[q] = indices[p]
            out_data[q] = data[p]
            q += 1
        out_indptr[j + 1] = q


_move_kernel = lazy_kernel(_move_columns)


def _block_diagonal(scale, G) -> sp.csc_matrix:
    """The (n * 8, n * 8) CSC matrix diag(scale[0] G, scale[1] G, ...) (the value sparse.kron
    gives, built directly: G's nonzero pattern is the snap's 4 x 4 block)."""
    rows, counts, values = _block_pattern(G.tobytes(), G.shape[0])
    nb, nc = len(scale), G.shape[0]
    nnz = len(rows)
    index = np.int32 if nb * max(nnz, nc) < 2**31 else np.int64  # scipy's choice, without its reading them
    indptr = np.empty(nb * nc + 1, index)
    indptr[0] = 0
    # each block's column pointers, offset by the blocks before it (np.cumsum of the tiled counts)
    indptr[1:] = (np.arange(nb)[:, None] * nnz + np.cumsum(counts)[None, :]).ravel()
    indices = (np.arange(nb)[:, None] * nc + rows[None, :]).ravel().astype(index, copy=False)
    data = (scale[:, None] * values[None, :]).ravel()
    return sp.csc_matrix((data, indices, indptr), shape=(nb * nc, nb * nc))


@lru_cache(maxsize=4)
def _block_pattern(G_bytes: bytes, nc: int) -> tuple:
    """(rows, counts per column, values) of G's nonzeros column by column, rows ascending
    (G as bytes: the cache's key; read-only arrays, shared by every QP)."""
    G = np.frombuffer(G_bytes).reshape(nc, nc)
    cols, rows = np.nonzero(G.T)  # column by column, rows ascending within a column
    out = rows, np.bincount(cols, minlength=nc), G[rows, cols]
    for a in out:
        a.setflags(write=False)
    return out


def _not_implied(R, lo, hi, piece, w, known):
    """(m,) bool: the rows lo <= R (m, 3, 8) <= hi (m,) of pieces piece (m,) to keep. A row
    on a piece's first control point alone (p(0)) or on its last alone (p(1): equal weights on
    all coefficients of one axis) is implied by the equalities when that knot is fixed (known
    (N + 1,) bool, at w (N + 1, 3)) and holds there; leaving those out shrinks the KKT system
    by a fifth on corridor QPs. One compiled pass over the rows (:func:`_implied_pass`)."""
    keep = np.empty(len(R), np.bool_)
    _implied_kernel()(np.ascontiguousarray(R, float), np.ascontiguousarray(lo, float), np.ascontiguousarray(hi, float),
                      np.ascontiguousarray(piece, np.int64), np.ascontiguousarray(w, float),
                      np.ascontiguousarray(known, np.bool_), keep)
    return keep


def _implied_pass(R, lo, hi, piece, w, known, keep):
    """keep[i] = False where row i of :func:`_not_implied` is implied (compiled by numba on
    first use). Such a row has one nonzero weight at p(0), or the same weight on all of one
    axis's coefficients: its value at the knot is that weight times one coordinate, exact."""
    m, nc = R.shape[0], R.shape[2]
    for i in range(m):
        keep[i] = True
        p = piece[i]
        if not (known[p] or known[p + 1]):
            continue
        nnz = 0
        for a in range(3):
            for k in range(nc):
                if R[i, a, k] != 0.0:
                    nnz += 1
        at = -1  # the knot the row bounds alone: p (its first control point) or p + 1 (its last)
        if nnz == 1 and known[p]:
            n0 = 0
            for a in range(3):
                if R[i, a, 0] != 0.0:
                    n0 += 1
            if n0 == 1:
                at = p
        elif nnz == nc and known[p + 1]:
            for a in range(3):
                if R[i, a, 0] != 0.0:
                    same = True
                    for k in range(1, nc):
                        if R[i, a, k] != R[i, a, 0]:
                            same = False
                    if same:
                        at = p + 1
        if at < 0:
            continue
        value = 0.0
        for a in range(3):
            value += R[i, a, 0] * w[at, a]
        # an infinite side holds (its tolerance is infinite too)
        if value <= hi[i] + 1e-12 * max(1.0, abs(hi[i])) and value >= lo[i] - 1e-12 * max(1.0, abs(lo[i])):
            keep[i] = False


_implied_kernel = lazy_kernel(_implied_pass)


def to_trajectory(x, durations, waypoints, method: Method, solver: str = "") -> Trajectory:
    """The trajectory of a solution vector x (N * 3 * NC,) over durations (N,) s."""
    N = len(durations)
    coeffs = np.asarray(x).reshape(N, 3, NC)
    return Trajectory(coeffs, np.asarray(durations, float), waypoints=np.asarray(waypoints, float), method=method,
                      solver=solver)


def qp(waypoints, durations, boxes=None, z_band=None, tan_gamma=None, climb_exempt=(), solver: str | None = None,
       solver_options: dict | None = None, **boundary) -> tuple[Trajectory | None, SolverResult]:
    """Solve the corridor QP; returns the trajectory (None when the solver did not solve it)
    and a :class:`~trajopt.optim.result.SolverResult` naming the backend that solved it.
    solver: a qpsolvers backend name (PIQP is called directly, the others through qpsolvers;
    default: the first installed of :data:`PREFERRED_SOLVERS`, the others tried in turn when it
    does not solve the QP; a named backend is the only one tried); solver_options: passed to
    that backend (for instance a time or iteration limit), over :data:`FAST_OPTIONS`. An option
    the backend does not have is an error when the backend is named, else left out (logged)."""
    check_memory(QP_BYTES_PER_PIECE * len(durations), f"the corridor QP of {len(durations)} pieces", "waypoints")
    t0 = time.perf_counter()  # the QP's time: its matrices and the solve (the summary's qp stage)
    forms = _Forms(*_qp_parts(waypoints, durations, boxes, z_band, tan_gamma, climb_exempt, **boundary))
    name = solver or default_solver()
    given = dict(solver_options or {})
    x, status, detail, used = None, SolveStatus.NOT_SOLVED, "", name
    for used, options in _attempts(name, given, named=bool(solver)):
        x, status, detail = _solve(forms, used, _within_time_limit(used, options), named=bool(solver))
        check_time()  # a solver stopped by the time limit: that, not "not solved"
        if x is not None or _INFEASIBLE.search(detail):
            break
        log.info("qp: %s with %s: %s (%s)", used, options, status.value, detail)
    res = SolverResult(status, used, time.perf_counter() - t0, x, detail)
    if x is None:
        return None, res
    return to_trajectory(x, durations, waypoints, Method.QP, used), res


def _attempts(name: str, given: dict, named: bool):
    """(backend, options) to try in turn until one solves: each backend with its measured
    :data:`FAST_OPTIONS`, then with its own defaults; the first backend gets the caller's
    options over both. When the caller named no backend, the others installed of
    :data:`PREFERRED_SOLVERS` follow the default (PIQP's structured factorisation stopping
    short must not cost the plan its QP); under a time limit only those that take the time
    left as their own limit (:data:`TIME_LIMIT_OPTION`: PIQP has none, so Clarabel solves
    then, with the caller's options)."""
    backends = [name]
    if not named:
        backends += [b for b in PREFERRED_SOLVERS if b != name and _installed(b)]
        if time_left() is not None:  # under a time limit, only backends that can be stopped by it
            backends = [b for b in backends if b in TIME_LIMIT_OPTION] or backends
    seen = []
    for k, backend in enumerate(backends):
        mine = given if k == 0 else {}
        for options in ({**FAST_OPTIONS.get(backend, {}), **mine}, mine):
            if (backend, options) not in seen:
                seen.append((backend, options))
    return seen


#: peak memory of a corridor QP per piece (bytes): the matrices and Clarabel's factorisation,
#: measured at 120 kB a piece on 500-8000 pieces (it grows linearly: the KKT system is banded)
QP_BYTES_PER_PIECE = 128_000

#: each backend's own wall-time limit (s), set from the caller's time limit (constraints.time_limit)
TIME_LIMIT_OPTION = {"clarabel": "time_limit", "osqp": "time_limit", "highs": "time_limit", "scs": "time_limit_secs"}


def _within_time_limit(name: str, options: dict) -> dict:
    """options with the backend's time limit no later than the caller's (a long solve in C
    cannot be interrupted between the stages' checks)."""
    left, key = time_left(), TIME_LIMIT_OPTION.get(name)
    if left is None or key is None:
        return options
    return {**options, key: max(1e-3, min(float(options.get(key, math.inf)), left))}


class _Forms:
    """The QP's parts (:func:`_qp_parts`) and, built when a backend first asks, its one-sided
    matrices (the qpsolvers backends) and its two-sided :class:`CorridorQP` (PIQP's own call)."""

    def __init__(self, P, q, A, b, R, lo, hi, own, apart=False):
        self.P, self.q, self.A, self.b, self._rows = P, q, A, b, (R, lo, hi, own)
        self._one = self._two = None
        self.apart = apart  # the hint of _qp_parts: set the rows coupling the axes aside first

    def axes_apart(self):
        """(the QP without the rows that couple the axes, its variables ordered (axis, piece,
        coefficient); new (n,): each variable's place in that order; the rows set aside as
        (R, lo, hi, own)). Without those rows the axes are three chains of 8-variable stages
        instead of one of 24, which PIQP's multistage solver factors several times faster."""
        R, lo, hi, own = self._rows
        coupled = np.count_nonzero(R.any(axis=2), axis=1) > 1
        n = len(self.q)
        N = n // (3 * NC)
        new, old = _axis_major(N)
        free = ~coupled
        G = _sparse_rows(R[free], own[free], n, new)
        qp = CorridorQP(_blocks_moved(self.P, N), self.q[old], _columns_moved(self.A, old), self.b, G, lo[free],
                        hi[free])
        return qp, new, (R[coupled], lo[coupled], hi[coupled], own[coupled])

    def one_sided(self):
        """P, q, A, b, G, h with G x <= h (G, h None without rows)."""
        if self._one is None:
            R, lo, hi, own = self._rows
            up, down = np.isfinite(hi), np.isfinite(lo)
            G = _sparse_rows(np.concatenate([R[up], -R[down]]), np.concatenate([own[up], own[down]]), len(self.q))
            h = np.concatenate([hi[up], -lo[down]])
            self._one = (self.P, self.q, self.A, self.b, G, h if len(h) else None)
        return self._one

    def two_sided(self) -> CorridorQP:
        if self._two is None:
            R, lo, hi, own = self._rows
            self._two = CorridorQP(self.P, self.q, self.A, self.b, _sparse_rows(R, own, len(self.q)), lo, hi)
        return self._two


def _solve(forms: _Forms, name: str, options: dict, named: bool = True):
    """(x or None, :class:`SolveStatus`, the solver's words): the backend's own call where
    :data:`DIRECT_BACKENDS` has one, else qpsolvers. named: the caller chose this backend, so
    an option it does not have is an error (else it is left out, as qpsolvers does, and logged:
    options written for another backend must not cost the default its solve)."""
    direct = DIRECT_BACKENDS.get(name)
    if direct is not None:
        try:
            options = _OPTION_FORMS.get(name, dict)(options)
        except Exception as exc:
            log.info("qp: %s failed: %s", name, exc)
            return None, SolveStatus.FAILED, str(exc)
        if forms.apart and _by_stages(name, options):
            try:
                x = _solve_apart(forms, direct, options, named)
            except Exception as exc:  # the whole QP still gets its solve
                log.debug("qp: %s without the rows that couple the axes failed: %s; the whole QP", name, exc)
                x = None
            if x is not None:
                return x, SolveStatus.SOLVED, ""
        try:
            return direct(forms.two_sided(), options, named)
        except Exception as exc:  # a backend failing is a status, not a crash
            log.info("qp: %s failed: %s", name, exc)
            return None, SolveStatus.FAILED, str(exc)
    return _solve_qpsolvers(*forms.one_sided(), name, options)


#: the backends and settings whose solve factors the QP stage by stage in the variables'
#: order (PIQP's multistage KKT solver), which :func:`_solve_apart` orders axis by axis
STAGE_SOLVERS = {"piqp": ("kkt_solver", "sparse_multistage")}


def _by_stages(name: str, options: dict) -> bool:
    """Whether backend name with these (backend-form) options factors stage by stage."""
    setting = STAGE_SOLVERS.get(name)
    if setting is None:
        return False
    value = options.get(setting[0])
    return getattr(value, "name", value) == setting[1]


#: a row set aside holds at the relaxed optimum when it is within this of its sides, relative
#: to the larger of 1 and the row's value (PIQP's default feasibility tolerance, eps_abs 1e-8;
#: the climb rows' sides are 0, so it is about absolute there)
APART_TOL = 1e-8


def _solve_apart(forms: _Forms, direct, options: dict, named: bool):
    """x when the QP without the rows that couple the axes (the climb rows) has an optimum
    that meets them, else None (the caller solves the whole QP). That optimum is then the
    whole QP's: it lies in the whole QP's feasible set, which lies inside the relaxation's,
    so nothing feasible costs less. Solved with the variables ordered axis by axis, three
    chains of 8-variable stages instead of one of 24 (:meth:`_Forms.axes_apart`): PIQP's
    setup and solve on the delivery mission's gentle city QPs 1.8-5.0 ms instead of 2.9-7.9
    ms, at 100 pieces 32 ms instead of 54 ms, the same iterations within two."""
    qp, new, (R, lo, hi, own) = forms.axes_apart()
    x, status, detail = direct(qp, options, named)
    if x is None:
        log.debug("qp: without the rows that couple the axes: %s (%s); the whole QP", status.value, detail)
        return None
    x = x[new]
    if len(R):
        N = len(x) // (3 * NC)
        value = np.einsum("rak,rak->r", R, x.reshape(N, 3, NC)[own])
        tol = APART_TOL * np.maximum(1.0, np.abs(value))
        broken = int(np.count_nonzero((value > hi + tol) | (value < lo - tol)))
        if broken:
            log.debug("qp: %d of the %d rows set aside do not hold; the whole QP", broken, len(R))
            return None
    log.debug("qp: the optimum without the %d rows that couple the axes meets them", len(R))
    return x


def _solve_piqp(qp: CorridorQP, options: dict, strict: bool = True):
    """PIQP on the two-sided rows (qpsolvers would pass each row's two sides as two rows).
    strict: a setting PIQP does not have raises ValueError (else it is logged and left out)."""
    import piqp

    solver = piqp.SparseSolver()
    for key, value in options.items():
        if not hasattr(solver.settings, key):
            if strict:
                raise ValueError(f"piqp: no setting {key!r}")
            log.info("qp: piqp has no setting %r; left out", key)
            continue
        setattr(solver.settings, key, value)
    solver.setup(qp.P, qp.q, A=qp.A, b=qp.b, G=qp.G, h_l=qp.lo if qp.G is not None else None,
                 h_u=qp.hi if qp.G is not None else None)
    status = solver.solve()
    if status == piqp.PIQP_SOLVED:
        return np.array(solver.result.x), SolveStatus.SOLVED, ""
    return None, SolveStatus.NOT_SOLVED, getattr(status, "name", str(status))


#: backends called directly, with the two-sided rows, instead of through qpsolvers
DIRECT_BACKENDS = {"piqp": _solve_piqp}


def _solve_qpsolvers(P, q, A, b, G, h, name, options):
    """(x or None, :class:`SolveStatus`, the solver's words) from a qpsolvers backend."""
    import qpsolvers

    with warnings.catch_warnings(record=True) as caught:  # solver chatter becomes the status
        warnings.simplefilter("always")
        try:
            options = _OPTION_FORMS.get(name, dict)(options)
            sol = qpsolvers.solve_problem(qpsolvers.Problem(P, q, G, h, A, b), solver=name, **options)
        except Exception as exc:  # a backend failing is a status, not a crash
            log.info("qp: %s failed: %s", name, exc)
            return None, SolveStatus.FAILED, str(exc)
    x = getattr(sol, "x", None)
    if sol.found:
        return x, SolveStatus.SOLVED, ""
    why = "; ".join([str(w.message) for w in caught] + _status_words(sol)) or "no solution returned"
    # an interior-point method that stalls just short of its tolerances ("AlmostSolved")
    # often has a usable point: take it when it satisfies the constraints to 1e-6
    scale = max(1.0, float(np.abs(b).max()) if len(b) else 1.0)
    if x is not None and np.all(np.isfinite(x)) and "Almost" in why:
        eq = float(np.abs(A @ x - b).max()) if A is not None else 0.0
        ineq = float(np.maximum(G @ x - h, 0.0).max()) if G is not None else 0.0
        if max(eq, ineq) <= 1e-6 * scale:
            return x, SolveStatus.ALMOST_SOLVED, f"residual {max(eq, ineq):.1e}"
    return None, SolveStatus.NOT_SOLVED, why


#: a backend's certificate that no point meets the constraints (Clarabel: PrimalInfeasible,
#: PIQP: PIQP_PRIMAL_INFEASIBLE); no other backend is tried after it. Not "AlmostPrimal
#: Infeasible" nor dual infeasibility (an unbounded objective), which prove nothing of the kind
_INFEASIBLE = re.compile(r"(?<!Almost)PrimalInfeasible|PIQP_PRIMAL_INFEASIBLE")


def _status_words(sol) -> list[str]:
    """The name of the backend's own status when it gave one without a warning (PIQP's)."""
    extras = getattr(sol, "extras", None) or {}
    status = getattr(extras.get("info"), "status", None)
    return [] if status is None else [getattr(status, "name", str(status))]


def _piqp_options(options: dict) -> dict:
    """PIQP's settings with its KKT solver named by a string ("sparse_multistage")."""
    out = dict(options)
    if isinstance(out.get("kkt_solver"), str):
        import piqp

        members = piqp.KKTSolver.__members__
        if out["kkt_solver"] not in members:
            raise ValueError(f"piqp: no KKT solver {out['kkt_solver']!r}; one of {', '.join(members)}")
        out["kkt_solver"] = members[out["kkt_solver"]]
    return out


#: per backend, the conversion of options written as plain values into its own types
_OPTION_FORMS = {"piqp": _piqp_options}


def qp_cvxpy(waypoints, durations, boxes=None, z_band=None, tan_gamma=None, climb_exempt=(), **boundary):
    """The same QP stated in cvxpy (the cross-check); returns the trajectory or None."""
    import cvxpy as cp

    P, q, A, b, G, h = qp_matrices(waypoints, durations, boxes, z_band, tan_gamma, climb_exempt, **boundary)
    x = cp.Variable(P.shape[0])
    cons = [A @ x == b]
    if G is not None:
        cons.append(G @ x <= h)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(x, cp.psd_wrap(P)) + q @ x), cons)
    prob.solve(solver=cp.CLARABEL)
    if x.value is None:
        return None
    return to_trajectory(x.value, durations, waypoints, Method.QP, "cvxpy/clarabel")


#: the backends in order of preference (measured by ``benchmarks/trajectory.py`` on corridor
#: QPs of 10 / 50 / 100 segments and on the mission's QPs): the first installed one is the
#: default, and when it does not solve a QP the others are tried in turn
PREFERRED_SOLVERS = ("piqp", "clarabel")
DEFAULT_SOLVER = PREFERRED_SOLVERS[0]

#: settings tried first (measured by ``benchmarks/trajectory.py``). PIQP's multistage KKT
#: solver factors the block-tridiagonal system a chain of pieces gives (each piece's
#: coefficients coupled only to its neighbours' by the knots' rows): at 100 pieces 1.5 ms an
#: iteration against 2.1 ms for its general sparse LDL, and on one mission QP 39 iterations
#: where the general LDL stopped at its 250. Clarabel's iterative refinement of every KKT
#: solve costs about 40 % of its time on corridor QPs and changes the optimum by less than
#: 1e-9 there; the termination tests still use the true residuals. A failure retries with
#: the backend's defaults
FAST_OPTIONS = {"piqp": {"kkt_solver": "sparse_multistage"}, "clarabel": {"iterative_refinement_enable": False}}


#: the package each preferred backend comes in (qpsolvers' names)
_BACKEND_PACKAGES = {"piqp": "piqp", "clarabel": "clarabel"}


@lru_cache(maxsize=None)
def _installed(name: str) -> bool:
    """Whether a preferred backend's package is installed: found, not imported (qpsolvers'
    own list imports every backend it knows: 0.17-0.19 s of the cold command beside the
    libraries it shares with it, where the default path calls PIQP directly). A backend found
    but failing to import fails its solve, a status."""
    return importlib.util.find_spec(_BACKEND_PACKAGES.get(name, name)) is not None


def default_solver() -> str:
    for name in PREFERRED_SOLVERS:
        if _installed(name):
            return name
    import qpsolvers

    available = qpsolvers.available_solvers
    if not available:
        raise RuntimeError("qp: no QP solver is installed (pip install piqp, clarabel or osqp)")  # an installation fault
    return available[0]
