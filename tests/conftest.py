"""Fixtures every part of the suite shares: the seeded random query and the paper's worlds.

Run the suite in parts: ``pytest tests/search``, ``tests/constraints``, ``tests/trajopt``;
``-m "not slow"`` leaves out the long tests (the whole delivery mission). The only data
outside the repository is the optional Moving AI benchmark set (``tests/search/movingai.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from trajopt import worlds


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: a long test (the whole delivery mission); deselect with -m 'not slow'")


@pytest.fixture(scope="session")
def random_query():
    """``make(seed, shape, density) -> (occupied, start cell, goal cell)``: a seeded random
    grid (cells blocked with probability density) and two free cells of it. ``seed`` may be a
    ``numpy.random.Generator`` (its stream continues)."""

    def make(seed, shape, density):
        rng = np.random.default_rng(seed)
        occ = rng.random(shape) < density
        free = np.argwhere(~occ)
        s, t = free[rng.integers(len(free))], free[rng.integers(len(free))]
        return occ, s, t

    return make


@pytest.fixture(scope="session")
def warehouse_world():
    """The paper's warehouse (Table 2); worlds are immutable, so one serves every test."""
    return worlds.warehouse()


@pytest.fixture(scope="session")
def city_world():
    """The city, seed 0."""
    return worlds.city(0)


@pytest.fixture(scope="session")
def delivery_world():
    """Warehouse and city joined at the exit, seed 0."""
    return worlds.delivery(0)
