"""Write ``examples_reference.npz``: the four examples' trajectories sampled (t, p, v, a) at a
coarse dt, which ``tests/trajopt/test_reference.py`` holds later code to. Run it only when a
change of the numbers is intended, and say which change in the commit and in the test's
docstring:

    python tests/data/make_reference.py
"""

from pathlib import Path

import numpy as np

from trajopt.solve import read_task, solve

ROOT = Path(__file__).resolve().parents[2]
DT = {"free_space": 0.25, "warehouse": 0.25, "city": 1.0, "delivery": 2.0}


def main():
    out = {}
    for name, dt in DT.items():
        traj = solve(read_task(str(ROOT / "examples" / f"{name}.json"))).trajectory
        s = traj.sample(dt)
        out.update({f"{name}_{k}": s[k] for k in "tpva"})
        out[f"{name}_dt"] = np.float64(dt)
    path = Path(__file__).with_name("examples_reference.npz")
    np.savez_compressed(path, **out)
    print(path)


if __name__ == "__main__":
    main()
