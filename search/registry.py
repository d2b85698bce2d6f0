"""The planner registry: each planner is a function ``(query: Query, **options) -> Found``
registered under its name with its options and their defaults. Read it through
:func:`algorithms` and :func:`planner_options`; :mod:`search.planners` fills it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from constraints.errors import InputError

__all__ = ["register", "algorithms", "planner_options", "get_planner"]


@dataclass(frozen=True)
class _Planner:
    run: Callable
    defaults: dict


_PLANNERS: dict[str, _Planner] = {}


def register(name: str, **defaults):
    """Register a planner ``fn(query, **options) -> Found`` under ``name`` with its options and
    their defaults."""

    def wrap(fn):
        _PLANNERS[name] = _Planner(fn, defaults)
        return fn

    return wrap


def algorithms() -> list[str]:
    """Names of the registered planners."""
    return sorted(_PLANNERS)


def planner_options(name: str) -> dict:
    """The options of planner ``name`` and their defaults (a copy)."""
    return dict(get_planner(name).defaults)


def get_planner(name: str) -> _Planner:
    """The registered planner ``name``; an :class:`~constraints.errors.InputError` on
    ``algorithm`` listing the valid names when there is none."""
    if not isinstance(name, str) or name not in _PLANNERS:
        raise InputError("algorithm", f"unknown {name!r} (valid: {', '.join(algorithms())})")
    return _PLANNERS[name]
