"""The result of checking a trajectory against its constraints: one :class:`Check` per bound."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Check", "Report"]

#: relative slack a sampled value may exceed its limit by and still hold (rounding, not physics)
RTOL = 1e-6


@dataclass(frozen=True)
class Check:
    """One bound checked over samples.

    worst: the worst sampled value (the largest for an upper bound, the smallest for a lower
    one), in ``unit``; limit: the bound; at_t: when the worst value occurs, s (None when not
    tied to a time); note: how the value is computed or what was exempt.
    """

    name: str
    worst: float
    limit: float
    upper: bool = True
    unit: str = ""
    at_t: float | None = None
    note: str = ""

    @property
    def ok(self) -> bool:
        slack = RTOL * max(1.0, abs(self.limit))
        return self.worst <= self.limit + slack if self.upper else self.worst >= self.limit - slack

    @property
    def margin(self) -> float:
        """How far inside the bound the worst value is (negative when it fails)."""
        return self.limit - self.worst if self.upper else self.worst - self.limit

    def to_dict(self) -> dict:
        d = {"worst": self.worst, "limit": self.limit, "ok": self.ok, "bound": "upper" if self.upper else "lower",
             "unit": self.unit}
        if self.upper:
            d["max"] = self.worst
        else:
            d["min"] = self.worst
        if self.at_t is not None:
            d["at_t"] = self.at_t
        if self.note:
            d["note"] = self.note
        return d

    def __str__(self) -> str:
        op = "<=" if self.upper else ">="
        return f"{self.name}: {self.worst:.4g} {op} {self.limit:.4g} {self.unit} {'ok' if self.ok else 'FAILS'}"


class Report(dict):
    """name -> :class:`Check`, in the order checked. ``ok`` when every check holds."""

    def __init__(self, checks=()):
        super().__init__((c.name, c) for c in checks)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.values())

    def failed(self) -> list[str]:
        """Names of the checks that fail, worst margin first."""
        bad = [c for c in self.values() if not c.ok]
        return [c.name for c in sorted(bad, key=lambda c: c.margin / max(1e-12, abs(c.limit)))]

    def to_dict(self) -> dict:
        return {name: c.to_dict() for name, c in self.items()}

    def __str__(self) -> str:
        return "\n".join(str(c) for c in self.values())
