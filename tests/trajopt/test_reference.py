"""The redesign kept the numbers: the four examples give the same samples as the code before
it (``tests/data/examples_before_redesign.npz``, sampled from commit 5aa0e58). Here the
tolerance is 1e-6 (m, m/s, m/s^2) so that another CPU's last-bit rounding in BLAS cannot fail
CI; on the machine that made the file the samples agree bit for bit, which
``python benchmarks/compare_outputs.py BEFORE AFTER`` shows on the full output files.

Behaviour changed on purpose since then is run with the old setting: the delivery mission's vertical
columns (``mission.vertical_columns``, True since issue 13) are switched off here, so the
rest of the mission is still held to the numbers from before."""

from pathlib import Path

import numpy as np
import pytest

from trajopt.solve import read_task, solve

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = np.load(ROOT / "tests" / "data" / "examples_before_redesign.npz")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["free_space", "warehouse", "city", "delivery"])
def test_the_example_gives_the_same_trajectory_as_before(name):
    task = read_task(str(ROOT / "examples" / f"{name}.json"))
    if name == "delivery":
        task["mission"] = dict(task.get("mission") or {}, vertical_columns=False)
    traj = solve(task).trajectory
    s = traj.sample(float(REFERENCE[f"{name}_dt"]))
    for k in "tpva":
        ref = REFERENCE[f"{name}_{k}"]
        assert s[k].shape == ref.shape, k
        assert np.abs(s[k] - ref).max() <= 1e-6, (k, float(np.abs(s[k] - ref).max()))
