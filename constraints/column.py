"""The ascent (and descent) column's own bounds: vertical speed and vertical acceleration,
judged only inside its time windows, where the climb angle is exempt."""

from __future__ import annotations

import numpy as np

from .bound import Windowed, in_windows
from .toppra_form import toppra_constraint

__all__ = ["AscentSpeed", "AscentAcceleration"]


class AscentSpeed(Windowed):
    """|v_z| <= ascent_speed_max inside the ascent and descent columns (the climb-angle bound
    is exempt there)."""

    name, unit, time_power = "ascent_speed", "m/s", 1

    def toppra(self, s_windows=()):
        """|q_z'| sdot <= limit where the path parameter is in s_windows [(s0, s1), ...]."""
        s_ranges = s_windows
        lim = self.limit

        def x_max(d1, d2, s):
            return np.where(in_windows(s, s_ranges), lim**2 / np.maximum(d1[:, 2] ** 2, 1e-12), 1e12)

        return toppra_constraint(x_max=x_max, gridded=True)

    def values(self, s):
        m = self._mask(s["t"])
        return np.abs(s["v"][m, 2]), s["t"][m]

    def stretch_need(self, s, kin, slow):
        return np.where(self._mask(s["t"]), np.abs(s["v"][:, 2]) / self.limit, 0.0)


class AscentAcceleration(Windowed):
    """|a_z| <= ascent_accel_max inside the ascent and descent columns."""

    name, unit, time_power = "ascent_acceleration", "m/s^2", 2

    def toppra(self, s_windows=()):
        """|q_z' sddot + q_z'' sdot^2| <= limit where the path parameter is in s_windows."""
        s_ranges = s_windows
        lim = self.limit

        def accel(d1, d2, s):
            return d1[:, 2], d2[:, 2], np.where(in_windows(s, s_ranges), lim, 1e9)

        return toppra_constraint(accel=accel, gridded=True)

    def values(self, s):
        m = self._mask(s["t"])
        return np.abs(s["a"][m, 2]), s["t"][m]

    def stretch_need(self, s, kin, slow):
        return np.where(self._mask(s["t"]), np.sqrt(np.abs(s["a"][:, 2]) / self.limit), 0.0)
