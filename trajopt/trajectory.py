"""A piecewise polynomial trajectory in 3-D, sampled or evaluated at any time.

Segment i lasts ``durations[i]`` seconds and is stored in its normalised time
``s = (t - t_i) / T_i`` in [0, 1]: ``p_i(s) = sum_k coeffs[i, :, k] s^k`` (metres). Normalised
coefficients keep the numbers O(1) whatever the durations (a 200 s city leg in the power basis
of real time would need T^7 ~ 1e16). Derivative r in real time is ``T_i^-r d^r p_i / ds^r``.

Bernstein control points of the same polynomial (``bernstein``) bound it: the curve of a
segment lies in the convex hull of its control points, and so do its derivatives (of their
own control points), which is how the corridor and the altitude band become guarantees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum
from functools import lru_cache

import numpy as np

from constraints.errors import InputError
from constraints.jit import lazy_kernel
from constraints.segments import locate

__all__ = ["Trajectory", "Method", "Retiming", "bernstein_matrix", "falling_factorial"]


def _sorted_union(parts) -> np.ndarray:
    """The sorted distinct values of sorted arrays (np.union1d's result): a stable sort of
    their concatenation merges the runs in linear time (half of union1d's on 77 000 samples)."""
    x = np.concatenate(parts)
    x.sort(kind="stable")
    keep = np.empty(len(x), bool)
    keep[:1] = True
    np.not_equal(x[1:], x[:-1], out=keep[1:])
    return x[keep]


#: samples evaluated together (in one segment): the Horner chains run over them as vectors
HORNER_BLOCK = 128


def _horner(coeffs, durations, seg, s, derivs):
    """Derivatives ``derivs`` of every sample at once, compiled by numba on first use (not at
    import: a Trajectory needs no compiler until it is evaluated)."""
    # position to snap (Horner's scheme for the Taylor coefficients: b_j = p^(j)(x) / j!),
    # only the chains up to the highest derivative asked for. The samples come segment by
    # segment: each chain steps over a block of up to HORNER_BLOCK samples of one segment at a
    # time, which the compiler turns into vector operations (a chain of 7 multiply-adds per
    # sample is latency-bound: 3-4x faster than sample by sample, the same operations in the
    # same order, so the same numbers)
    n = coeffs.shape[2] - 1
    M = len(s)
    out = np.empty((len(derivs), M, 3))
    fact = np.array([1.0, 1.0, 2.0, 6.0, 24.0])
    scale = np.empty(len(derivs))
    top = 0
    for q in range(len(derivs)):
        top = max(top, derivs[q])
    b = np.empty((5, HORNER_BLOCK))
    m = 0
    while m < M:
        i = seg[m]
        e = m + 1
        while e < M and e - m < HORNER_BLOCK and seg[e] == i:
            e += 1
        L = e - m
        x = s[m:e]
        inv = 1.0 / durations[i]
        for q in range(len(derivs)):
            scale[q] = fact[derivs[q]] * inv ** derivs[q] if derivs[q] <= n else 0.0
        for a in range(3):
            cn = coeffs[i, a, n]
            for r in range(L):
                b[0, r] = cn
                b[1, r] = 0.0
                b[2, r] = 0.0
                b[3, r] = 0.0
                b[4, r] = 0.0
            for k in range(n - 1, -1, -1):
                c = coeffs[i, a, k]
                # one loop per highest derivative, written out: a loop over the chains inside the
                # loop over the samples is not vectorised (position to jerk 3.3x slower)
                if top >= 4:
                    for r in range(L):
                        xr = x[r]
                        b[4, r] = b[4, r] * xr + b[3, r]
                        b[3, r] = b[3, r] * xr + b[2, r]
                        b[2, r] = b[2, r] * xr + b[1, r]
                        b[1, r] = b[1, r] * xr + b[0, r]
                        b[0, r] = b[0, r] * xr + c
                elif top == 3:
                    for r in range(L):
                        xr = x[r]
                        b[3, r] = b[3, r] * xr + b[2, r]
                        b[2, r] = b[2, r] * xr + b[1, r]
                        b[1, r] = b[1, r] * xr + b[0, r]
                        b[0, r] = b[0, r] * xr + c
                elif top == 2:
                    for r in range(L):
                        xr = x[r]
                        b[2, r] = b[2, r] * xr + b[1, r]
                        b[1, r] = b[1, r] * xr + b[0, r]
                        b[0, r] = b[0, r] * xr + c
                elif top == 1:
                    for r in range(L):
                        xr = x[r]
                        b[1, r] = b[1, r] * xr + b[0, r]
                        b[0, r] = b[0, r] * xr + c
                else:
                    for r in range(L):
                        b[0, r] = b[0, r] * x[r] + c
            for q in range(len(derivs)):
                d, sc = derivs[q], scale[q]
                for r in range(L):
                    out[q, m + r, a] = b[d, r] * sc
        m = e
    return out


_horner_kernel = lazy_kernel(_horner)


class Method(str, Enum):
    """What made a trajectory's curve (a ``str``: ``Method.QP == "qp"``)."""

    UNKNOWN = ""
    CLOSED_FORM = "closed_form"  # min snap through the waypoints, continuity only
    QP = "qp"  # the corridor QP (corridor, altitude band, linear climb bound)
    NLP = "nlp"  # CasADi + IPOPT (curvature, exact climb, lateral acceleration)
    TIME_MAP = "time_map"  # Hermite pieces of a smooth time map of another curve
    HOVER = "hover"  # at rest
    JOINED = "joined"  # consecutive flights stacked (the mission)


class Retiming(str, Enum):
    """Which candidate of :func:`trajopt.timing.retime` was delivered."""

    TIME_MAP = "time_map"  # the curve kept, under a smooth time map
    RESOLVED_CLOSED_FORM = "resolved_closed_form"  # min snap re-solved through pinned knots
    RESOLVED_QP = "resolved_qp"  # the corridor QP re-solved on toppra's timing
    UNIFORM = "uniform"  # the curve kept, every duration stretched alike

DERIVATIVES = ("p", "v", "a", "j", "s")  # position, velocity, acceleration, jerk, snap
MAX_SAMPLES = 2_000_000  # what sample() will produce at most (about 100 MB of arrays)
#: the fewest samples a check reads on one piece (sample_with_knots): the time map's quarter
#: pieces at a rest end hold jerk peaks 0.05 s wide, which samples every 0.02 s read 0.8 %
#: low, and two phases of them differed by as much; every 0.01 s they read them to 1e-5.
#: Pieces of at least PIECE_SAMPLES * dt (0.48 s at 0.02 s) get no more (48 added 55 % to the
#: samples of a 541-piece flight, whose 0.9 s pieces needed none)
PIECE_SAMPLES = 24


@lru_cache(maxsize=None)
def _reversal_matrix(n: int) -> np.ndarray:
    """(n + 1, n + 1) R with sum_k c_k (1 - s)^k = sum_j (c R)_j s^j: R[k, j] = (-1)^j C(k, j)
    for j <= k (read-only: cached)."""
    r = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k + 1):
            r[k, j] = (-1) ** j * math.comb(k, j)
    r.flags.writeable = False
    return r


def falling_factorial(k: int, r: int) -> float:
    """k (k - 1) ... (k - r + 1): the factor d^r/ds^r brings down from s^k."""
    out = 1.0
    for i in range(r):
        out *= k - i
    return out


@lru_cache(maxsize=None)
def bernstein_matrix(n: int) -> np.ndarray:
    """(n + 1, n + 1) M with Bernstein control points b = M @ a for power coefficients a on
    [0, 1]: b_j = sum_{k <= j} C(j, k) / C(n, k) a_k. Cached, so read-only."""
    M = np.zeros((n + 1, n + 1))
    for j in range(n + 1):
        for k in range(j + 1):
            M[j, k] = math.comb(j, k) / math.comb(n, k)
    M.setflags(write=False)
    return M


@dataclass
class Trajectory:
    """coeffs: (n_seg, 3, n + 1) normalised power coefficients (metres); durations: (n_seg,)
    seconds; waypoints: (n_seg + 1, 3) the points the segments join (metres).

    What the optimiser and the retiming record (typed, for code that depends on it):
    report: the constraint check on dense samples (a :class:`constraints.Report`); method:
    the :class:`Method` that made the curve, with its ``solver``; retiming: the
    :class:`Retiming` candidate delivered; knot_map: (K,) int, the knot of each input waypoint
    (waypoint i is at ``knots[knot_map[i]]``); corridor: (n_seg, 6) the box each segment is held
    in, or None; climb_exempt: segments exempt from the climb bound (an ascent column);
    reference_duration_s: toppra's time-optimal duration along the same curve; timings:
    stage -> wall seconds (``qp``, ``nlp``, ``toppra``, ``time_map``, ``retime``, ``optimize``,
    ...); route: a :class:`trajopt.route.Route` when planned in a world. info: diagnostics
    only (candidates tried, solver iterations), for people, not for code."""

    coeffs: np.ndarray
    durations: np.ndarray
    waypoints: np.ndarray | None = None
    report: object = None
    info: dict = field(default_factory=dict)
    method: Method = Method.UNKNOWN
    solver: str = ""
    retiming: Retiming | None = None
    knot_map: np.ndarray | None = None
    corridor: np.ndarray | None = None
    climb_exempt: tuple = ()
    reference_duration_s: float | None = None
    timings: dict = field(default_factory=dict)
    route: object = None

    def __post_init__(self):
        self.coeffs = np.ascontiguousarray(self.coeffs, float)  # the evaluation kernel reads it in place
        self.durations = np.asarray(self.durations, float).reshape(-1)
        if self.coeffs.ndim != 3 or self.coeffs.shape[1] != 3 or self.coeffs.shape[0] != len(self.durations):
            raise InputError("coeffs", f"expected (n_seg, 3, n + 1) for {len(self.durations)} segments, got {self.coeffs.shape}")
        if not (np.isfinite(self.durations).all() and (self.durations > 0).all()):
            raise InputError("durations", "every segment must last a finite time > 0")
        self._knots = np.concatenate([[0.0], np.cumsum(self.durations)])
        self.method = Method(self.method)

    def retimed(self, durations, **changes) -> "Trajectory":
        """The same curve over new segment durations (s), with what it records carried over
        (``changes`` replace fields: report, knot_map, ...)."""
        changes.setdefault("info", dict(self.info))
        changes.setdefault("timings", dict(self.timings))
        return replace(self, durations=np.asarray(durations, float), **changes)

    def until(self, t: float) -> "Trajectory":
        """The part of this trajectory over [0, t] s (0 < t <= duration): the segment t falls
        in is cut there (its normalised coefficients rescaled, c_k r^k with r the kept
        fraction), the same polynomial."""
        t = float(t)
        if not (0.0 < t <= self.duration + 1e-12):
            raise InputError("t", f"expected a time in (0, {self.duration:g}] s, got {t!r}")
        i = int(np.clip(np.searchsorted(self._knots, t, side="left") - 1, 0, self.n_segments - 1))
        r = (t - self._knots[i]) / self.durations[i]
        coeffs = self.coeffs[:i + 1].copy()
        coeffs[i] *= r ** np.arange(self.degree + 1)
        durations = np.concatenate([self.durations[:i], [t - self._knots[i]]])
        return Trajectory(coeffs, durations, method=self.method)

    def reversed(self) -> "Trajectory":
        """The same curve flown backwards in time: q(t) = p(T - t) over the segments in
        reverse order (each segment's normalised polynomial at 1 - s, a fixed matrix of
        binomial coefficients). Positions and accelerations are the same at mirrored times,
        velocities and jerks change sign; so a bound on a magnitude (every bound of
        :func:`constraints.from_limits` without moving obstacles) holds on the reversed curve
        exactly where it holds on this one, and a rest-to-rest flight's mirror image, flown
        back, is this one reversed. What is recorded per segment or knot (waypoints, corridor,
        climb_exempt, knot_map) is mirrored; the report and timings are not carried (the
        caller checks the reversed curve on its own samples)."""
        n_seg = self.n_segments
        knot_map = None if self.knot_map is None else n_seg - np.asarray(self.knot_map)[::-1]
        return Trajectory(self.coeffs[::-1] @ _reversal_matrix(self.degree), self.durations[::-1].copy(),
                          waypoints=None if self.waypoints is None else self.waypoints[::-1].copy(),
                          info={"reversed": True}, method=self.method, solver=self.solver, retiming=self.retiming,
                          knot_map=knot_map, corridor=None if self.corridor is None else np.asarray(self.corridor)[::-1].copy(),
                          climb_exempt=tuple(sorted(n_seg - 1 - int(i) for i in self.climb_exempt)),
                          reference_duration_s=self.reference_duration_s)

    @staticmethod
    def joined(parts) -> "Trajectory":
        """One trajectory flying the parts one after another (each starting where the last
        ends; coefficients are per segment in normalised time, so joining is stacking); its
        waypoints are every part's knots."""
        parts = list(parts)
        # each part's knots in one block (row by row into one list, the mission's 5 000 took a ms)
        w = [parts[0].position([0.0])] + [p.position(p.knots[1:]) for p in parts]
        return Trajectory(np.concatenate([p.coeffs for p in parts]), np.concatenate([p.durations for p in parts]),
                          waypoints=np.concatenate(w), method=Method.JOINED)

    @staticmethod
    def hover(p, seconds: float) -> "Trajectory":
        """At rest at p (3,) m for ``seconds``."""
        coeffs = np.zeros((1, 3, 8))
        coeffs[0, :, 0] = p
        return Trajectory(coeffs, [seconds], waypoints=np.array([p, p]), method=Method.HOVER)

    # ------------------------------------------------------------------ shape
    @property
    def degree(self) -> int:
        return self.coeffs.shape[2] - 1

    @property
    def n_segments(self) -> int:
        return len(self.durations)

    @property
    def duration(self) -> float:
        """Total time, s."""
        return float(self._knots[-1])

    @property
    def knots(self) -> np.ndarray:
        """(n_seg + 1,) segment start times and the end time, s."""
        return self._knots.copy()

    # ------------------------------------------------------------- evaluation
    def _locate(self, t):
        return locate(self._knots, self.durations, t)

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """Derivative ``derivative`` (0 position ... 4 snap) at times t (M,) s -> (M, 3);
        times outside [0, duration] are clamped to it."""
        return self._evaluate_many(t, (derivative,))[0]

    def _evaluate_many(self, t, derivatives):
        """[(M, 3) for each derivative] at times t, locating the segments once: a compiled
        Horner kernel up to snap (the checks sample every flight several times, 10^4 samples
        each), numpy beyond."""
        i, s = self._locate(t)
        if max(derivatives) <= 4:
            return list(_horner_kernel()(np.ascontiguousarray(self.coeffs), self.durations, i, s,
                                         np.asarray(derivatives, np.int64)))
        C = self.coeffs[i]  # (M, 3, n + 1)
        n = self.degree
        out = []
        for d in derivatives:
            if d > n:
                out.append(np.zeros((len(s), 3)))
                continue
            acc = falling_factorial(n, d) * C[:, :, n]
            for k in range(n - 1, d - 1, -1):
                acc = acc * s[:, None] + falling_factorial(k, d) * C[:, :, k]
            out.append(acc / (self.durations[i] ** d)[:, None] if d else acc)
        return out

    def position(self, t):
        return self.evaluate(t, 0)

    def velocity(self, t):
        return self.evaluate(t, 1)

    def acceleration(self, t):
        return self.evaluate(t, 2)

    def jerk(self, t):
        return self.evaluate(t, 3)

    def snap(self, t):
        return self.evaluate(t, 4)

    def sample(self, dt: float = 0.05) -> dict:
        """Samples every dt seconds, the first at 0 and the last at the end (which may follow
        the previous one by less than dt): a dict of ``t`` (M,) and ``p``, ``v``, ``a``, ``j``
        (M, 3)."""
        t = self._sample_times(dt)
        p, v, a, j = self._evaluate_many(t, (0, 1, 2, 3))
        return {"t": t, "p": p, "v": v, "a": a, "j": j}

    def sample_with_knots(self, dt: float = 0.02, quantities: str = "pvaj") -> dict:
        """:meth:`sample` every dt seconds with every knot added (in time order), and each piece
        shorter than :data:`PIECE_SAMPLES` dt at PIECE_SAMPLES points: what the checks read,
        since a piece's extreme values often sit at its ends, and a short piece's features are as
        short. quantities: which of ``p``, ``v``, ``a``, ``j`` (and ``s``, snap) to evaluate
        (``"p"`` for a check of positions alone)."""
        names = [q for q in quantities]
        if not names or any(q not in DERIVATIVES for q in names):
            raise InputError("quantities", f"expected letters of {''.join(DERIVATIVES)!r}, got {quantities!r}")
        parts = [self._sample_times(dt), self._knots]
        short = np.flatnonzero(self.durations < PIECE_SAMPLES * dt)
        if len(short):  # a short piece read as finely as a long one
            inner = self._knots[short, None] + self.durations[short, None] * (np.arange(1, PIECE_SAMPLES) / PIECE_SAMPLES)
            parts.append(inner.ravel())
        t = _sorted_union(parts)
        values = self._evaluate_many(t, tuple(DERIVATIVES.index(q) for q in names))
        return {"t": t, **dict(zip(names, values))}

    def _sample_times(self, dt) -> np.ndarray:
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise InputError("dt", f"expected a number of seconds > 0, got {dt!r}")
        n = int(math.floor(self.duration / dt + 1e-9))
        if n > MAX_SAMPLES:
            raise InputError("dt", f"sampling {self.duration:.6g} s every {dt:g} s needs {n + 1} samples, more than "
                             f"{MAX_SAMPLES}; use a larger dt (or check the limits: a tiny v_max makes a very long flight)")
        t = np.arange(n + 1) * dt
        if self.duration - t[-1] > 1e-9 * max(1.0, self.duration):
            t = np.append(t, self.duration)
        else:
            t[-1] = self.duration
        return t

    def bernstein(self, derivative: int = 0) -> np.ndarray:
        """Control points (n_seg, n + 1 - derivative, 3) of the derivative in real time (so
        derivative 1 bounds the velocity in m/s)."""
        n = self.degree - derivative
        factors = np.array([falling_factorial(k, derivative) for k in range(derivative, self.degree + 1)])
        a = self.coeffs[:, :, derivative:] * factors  # (n_seg, 3, n + 1) power coefficients of the derivative
        scale = self.durations ** -float(derivative)
        # b[s, j, a] = sum_k M[j, k] a[s, a, k] (matmul: einsum takes 3.5x as long)
        return np.ascontiguousarray(np.matmul(a, bernstein_matrix(n).T).transpose(0, 2, 1)) * scale[:, None, None]

    def length(self, n: int = 64) -> float:
        """Arc length, m (Gauss-Legendre quadrature of the speed, n points per segment)."""
        x, w = np.polynomial.legendre.leggauss(n)
        seg = np.repeat(np.arange(self.n_segments), n)
        s = np.tile(0.5 * (x + 1.0), self.n_segments)  # interior points: each in its own segment
        v = _horner_kernel()(self.coeffs, self.durations, seg, s, np.array([1], np.int64))[0]
        speed = np.linalg.norm(v, axis=1).reshape(self.n_segments, n)
        return float(np.sum(0.5 * self.durations * (speed @ w)))

    def __repr__(self) -> str:
        return f"Trajectory({self.n_segments} segments, degree {self.degree}, {self.duration:.2f} s)"
