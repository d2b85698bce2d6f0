"""Which shelf footprints reproduce the paper's standard-A* warehouse path (135.48 m)?

    python benchmarks/warehouse_footprints.py

The paper's 135.48 m is 76 diagonal + 28 straight 1 m moves from [5, 5] to [95, 95]. This
script tries every shelf that covers cells [c - a, c + b] x [c' - lo, c' + hi] around the
Table 2 centres (a, b, lo, hi in 2..8, cell centres on the integer coordinates as in a MATLAB
grid), with the 1 m walls, and prints those whose optimal 8-connected path has that length,
with and without corner cutting. It then prints the length our 12 m x 12 m layout gives.
"""

import itertools
import math
import time

import numpy as np

from search.graph import shortest_length
from trajopt import worlds

TARGET = 76 * math.sqrt(2) + 28


def layout(a, b, lo, hi):
    occ = np.zeros((101, 101), bool)
    for cx, cy in itertools.product(worlds.SHELF_X, worlds.SHELF_Y):
        cx, cy = int(cx), int(cy)
        occ[cx - a : cx + b + 1, cy - lo : cy + hi + 1] = True
    occ[0, :] = occ[:, 0] = occ[100, :] = occ[:, 100] = True
    return occ


def main():
    t0 = time.perf_counter()
    print(f"target {TARGET:.2f} m (76 diagonal + 28 straight)")
    print("corner_cutting  x cells        y cells        width x depth  centred")
    for cut in (False, True):
        for a, b, lo, hi in itertools.product(range(2, 9), repeat=4):
            occ = layout(a, b, lo, hi)
            if abs(shortest_length(occ, (5, 5), (95, 95), corner_cutting=cut) - TARGET) < 1e-6:
                centred = abs(a - b) <= 1 and abs(lo - hi) <= 1
                print(f"{str(cut):14s}  [c-{a}, c+{b}]  [c'-{lo}, c'+{hi}]  {a + b + 1:2d} x {hi + lo + 1:2d}       {centred}")
    g = worlds.warehouse().grid.layer(1.0)
    ours = shortest_length(g.occupied, g.world_to_cell(worlds.WAREHOUSE_START), g.world_to_cell(worlds.WAREHOUSE_GOAL))
    print(f"ours (12 m x 12 m shelves, trajopt.worlds): {ours:.2f} m; searched in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
