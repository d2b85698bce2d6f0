"""The one error hierarchy of trajopt, search and constraints (a leaf: it imports nothing).

::

    TrajoptError
    ├── InputError (also ValueError)            the input is wrong: exit 2 on the command line
    │   └── InputTypeError (also TypeError) a value of the wrong kind, or an option
    │                                       name the callee does not take
    └── InfeasibleError (also RuntimeError)     well formed, but it cannot be done: exit 3
        ├── NoPathError                         no path between two points
        └── UnreachablePointError (also ValueError)  a point inside an obstacle, on its
                                                boundary, or outside the altitude band

An :class:`InputError` carries the field it is about as data (``path``, a tuple of names and
indices, shown as ``mission.route[2]``): a caller that knows where the value came from adds
that with :meth:`InputError.prefixed` or :meth:`InputError.at`, never by editing the message.
An :class:`InfeasibleError` carries the bounds that fail (``failed``) and, when there is one,
the best attempt (``trajectory``).
"""

from __future__ import annotations

__all__ = [
    "TrajoptError", "InputError", "InputTypeError", "InfeasibleError", "NoPathError", "UnreachablePointError",
    "field_name", "known_fields", "check_numbers", "is_unicode_text",
]


def field_name(path) -> str:
    """``("mission", "route", 2)`` -> ``"mission.route[2]"``; a string is one part as written."""
    out = ""
    for part in path:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        elif part:
            part = str(part)
            out += f".{part}" if out and not part.startswith("[") else part
    return out


def known_fields(data, cls, name: str, what: str = "field", expected: str = "an object") -> dict:
    """A copy of the mapping ``data`` for the dataclass ``cls``: an :class:`InputError` under
    ``name`` when it is not a mapping, or on its first key that is not a field of ``cls``."""
    if not isinstance(data, dict):
        raise InputError(name, f"expected {expected}, got {type(data).__name__}")
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError((name, unknown[0]), f"unknown {what} (known: {', '.join(sorted(known))})")
    return dict(data)


def check_numbers(value, name):
    """InputTypeError under ``name`` when a (nested) list of numbers holds something else: a
    string, true/false or null, which numpy would turn into a number ("1" -> 1.0, true -> 1.0)
    or an error of its own. Arrays and plain numbers pass; their own checks follow."""
    stack = [(value, ())]
    while stack:
        v, at = stack.pop()
        if isinstance(v, (list, tuple)):
            stack.extend((x, at + (i,)) for i, x in enumerate(v))
        elif isinstance(v, (str, bool, type(None), dict)):
            raise InputTypeError((*_path(name), *at), f"expected a number, got {v!r}"[:120])


def is_unicode_text(text: str) -> bool:
    """Whether text encodes as UTF-8 (JSON allows an escaped lone surrogate, which no file name
    or output can hold)."""
    try:
        text.encode("utf-8")
        return True
    except UnicodeEncodeError:
        return False


def _path(field) -> tuple:
    if field is None:
        return ()
    return tuple(field) if isinstance(field, (tuple, list)) else (field,)


class TrajoptError(Exception):
    """Base of every error trajopt raises on purpose."""


class InputError(TrajoptError, ValueError):
    """The input is wrong. ``path``: the field (a tuple of names and indices); ``problem``:
    what is wrong with it, naming the value; ``sep``: between the two in the message (": " by
    default; " " where the problem starts with the value, as in "start [1, 2, 3] is inside")."""

    context = ""

    def __init__(self, field, problem: str, sep: str = ": "):
        self.path = _path(field)
        self.problem = str(problem)
        self.sep = sep
        super().__init__(str(self))

    @property
    def field(self) -> str:
        return field_name(self.path)

    def __str__(self) -> str:
        text = f"{self.field}{self.sep}{self.problem}" if self.path else self.problem
        return f"{self.context}: {text}" if self.context else text

    def _copy(self, path):
        err = self.__class__.__new__(self.__class__)
        err.__dict__.update(self.__dict__)
        err.path = _path(path)
        err.args = (str(err),)
        return err

    def prefixed(self, *prefix) -> "InputError":
        """The same error one level further out: ``e.prefixed("mission")`` on ``route[2]``
        gives ``mission.route[2]``."""
        return self._copy((*prefix, *self.path))

    def at(self, *field, drop: int = 1) -> "InputError":
        """The same error with its first ``drop`` parts replaced: ``e.at("waypoints", 3)`` on
        ``start`` gives ``waypoints[3]`` (a planner's start is the caller's fourth waypoint)."""
        return self._copy((*field, *self.path[drop:]))

    def within(self, context: str) -> "InputError":
        """The same error (the same field) with where it happened in front: "outdoor: D3 ..."."""
        err = self._copy(self.path)
        err.context = f"{context}: {err.context}" if err.context else context
        err.args = (str(err),)
        if hasattr(err, "reason"):
            err.reason = str(err)
        return err


class InputTypeError(InputError, TypeError):
    """A value of the wrong kind (``exact="yes"``), or an option name the callee does not take."""


class InfeasibleError(TrajoptError, RuntimeError):
    """The task is well formed but cannot be done. ``failed``: names of the bounds that fail
    (report names such as ``"curvature"``); ``trajectory``: the best attempt, when there is one
    (its report says by how much)."""

    def __init__(self, reason: str, failed=(), trajectory=None):
        super().__init__(reason)
        self.reason = str(reason)
        self.failed = list(failed)
        self.trajectory = trajectory

    def within(self, context: str) -> "InfeasibleError":
        """The same error with ``context`` ("flight D1 -> D2") in front of the reason."""
        err = self.__class__.__new__(self.__class__)
        err.__dict__.update(self.__dict__)
        err.reason = f"{context}: {self.reason}"
        err.args = (err.reason,)
        return err


class NoPathError(InfeasibleError):
    """No path was found; ``reason`` says why.

    status: ``"no_path"`` (the goal is not connected to the start under the planner's moves
    and filters), ``"stalled"`` (a potential-field planner stopped in a local minimum or ran
    out of iterations) or ``"range"`` (every path found is longer than the range bound, Eq. 11).
    partial: for ``"stalled"``, the search result of the path flown up to the stall.
    """

    def __init__(self, reason: str, status: str = "no_path", partial=None):
        super().__init__(reason, failed=["path"])
        self.status = status
        self.partial = partial


class UnreachablePointError(InfeasibleError, ValueError):
    """A point the task names cannot be flown to: inside an (inflated) obstacle, on the
    boundary of one, or outside the altitude band. It is also a ``ValueError`` (the point is
    an argument the caller gave) and carries the field like an :class:`InputError`."""

    def __init__(self, field, problem: str, sep: str = " "):
        self.path = _path(field)
        self.problem = str(problem)
        self.sep = sep
        super().__init__(str(self), failed=["point"])

    field = InputError.field
    __str__ = InputError.__str__

    def _copy(self, path):
        err = InputError._copy(self, path)
        err.reason = str(err)
        return err

    context = ""
    prefixed = InputError.prefixed
    at = InputError.at
    within = InputError.within
