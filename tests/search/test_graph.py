"""The test oracle itself, on cases small enough to count by hand."""

import math

import numpy as np
import pytest

from search.graph import shortest_length


def test_move_graph_by_hand():
    free = np.zeros((3, 3), bool)
    assert shortest_length(free, (0, 0), (2, 2)) == pytest.approx(2 * math.sqrt(2))
    block = free.copy()
    block[1, 1] = True
    # without corner cutting every diagonal here touches the blocked centre: 4 straight steps
    assert shortest_length(block, (0, 0), (2, 2)) == pytest.approx(4.0)
    assert shortest_length(block, (0, 0), (2, 2), corner_cutting=True) == pytest.approx(2 + math.sqrt(2))
    cube = np.zeros((3, 3, 3), bool)
    assert shortest_length(cube, (0, 0, 0), (2, 2, 2)) == pytest.approx(2 * math.sqrt(3))
    wall = np.zeros((3, 3), bool)
    wall[1, :] = True
    assert shortest_length(wall, (0, 0), (2, 2)) == math.inf
