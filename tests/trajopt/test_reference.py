"""The examples keep their numbers: the four examples give the same samples as the reference
``tests/data/examples_reference.npz``, which ``python tests/data/make_reference.py`` writes.
The tolerance is 1e-6 (m, m/s, m/s^2) so that another CPU's last-bit rounding in BLAS cannot
fail CI; on the machine that made the file the samples agree bit for bit
(``python benchmarks/compare_outputs.py BEFORE AFTER`` compares two runs' full output files).

The reference is remade only for a change of the numbers that is meant, named here:
- the redesign (issue 10) kept them bit for bit (the file then came from commit 5aa0e58);
- issue 13: the delivery mission's columns are vertical, at rest at both ends
  (``mission.vertical_columns``); and a long segment cut into pieces gives each piece its own
  stretch of the segment's box (and a quarter piece either side), so the free knots of a long
  tube cannot bunch (the city and the
  delivery examples changed; free space and the warehouse did not); then the time allocation
  became one trapezoidal profile over the whole path (``optimize(allocation="path")``; every
  example changed, each flying faster); then the mission's knot where the indoor leg meets
  the exit bay became free within the two pieces' boxes (``trajopt.mission.plan.FREE_JOINTS``;
  the delivery example changed); then long segments are cut into pieces of at most 32 s first,
  8 s only where the corridor QP has no solution on those or a bound fails
  (``trajopt.optimizer.PIECE_SPLITS_S``; the city and delivery examples changed, each flying
  faster; free space and the warehouse moved by 1e-9, the rounding of the kinematics' new row
  norms); then the time map lowers its cap within two smoothing supports of a sample that
  needs more time and picks its round by the duration after the stretch or shrink
  (``trajopt.timing.time_map.NEED_SPREAD``; every example changed, each flying faster); then
  only a round whose worst need is at most 1.1 is lowered so, and a wide round that comes out
  worse does not count (``SPREAD_WORST_MAX``; the delivery example changed: its ascent and
  descent columns take three rounds instead of five, 0.02 s shorter in all); then the corridor
  QP went to PIQP's multistage KKT solver (``trajopt.optim.qp.PREFERRED_SOLVERS``; the same
  optima to the solvers' tolerances, which moved every example's samples by 6e-6 to 5e-3 s or
  m); then the time map's first build is tight (the accelerations' room at margin^2, short
  pieces at the ramps' corners, ``END_PIECE_SHARE``), a moving end's held timing stops at the
  acceleration bound, and every piece shorter than 0.48 s is sampled ``PIECE_SAMPLES`` times by the
  checks (every example changed: free space 16.85 -> 16.73 s, the warehouse 43.07 -> 42.49 s,
  the city 333.6 -> 334.2 s, the delivery mission 1509.7 -> 1512.5 s in 11 time-map rounds
  instead of 23); then PIQP gets the corridor's and the altitude band's rows with both sides
  in one row (``trajopt.optim.qp.qp_problem``, the faces' ``qp_interval_rows``): the same
  optima to the solver's tolerance, which moved the samples by 2e-9 (free space) to 2e-4
  (the delivery mission, 2.2e-5 s in its duration); then the kinematics are computed in one
  compiled pass (``constraints.kinematics._kinematics_pass``): the formulas' last-bit rounding,
  through the time map's caps and the uniform shrink, moved the samples by 2e-8 (free space,
  the city) to 2e-6 m (the warehouse) and 1e-4 m (the delivery mission, 2.1e-5 s in its
  duration). The mission's report reading the time map's own samples, the compiled corridor
  and the parallel search changed no trajectory; then the mission's way back indoors takes the
  way out's global path reversed (``reverse_of``, the same search objective, 157.74 cell
  lengths either way: the two searches had broken a tie differently), which changed the
  delivery example alone (1512.54 -> 1513.14 s); then the way back indoors became the way
  out's leg reversed whole (its path after the APF's corner rounding and RDP, and its boxes),
  and a flight that mirrors an earlier one (the way back, the descent) that flight's
  trajectory reversed (``trajopt.mission.plan.fly_mirrored``; the delivery example alone,
  1513.14 -> 1512.88 s: its way back flies the way out's curve, 42.849 s, where its own path
  had taken 43.1 s); then the time map's grid steps three times dtau in the middle of a
  segment longer than about 4 s (``trajopt.timing.time_map.LONG_SEGMENT_EDGE_S``; free space
  16.725 -> 16.705 s, the city 334.16 -> 333.50 s, the delivery mission 1512.88 -> 1506.93 s;
  the warehouse, all of whose segments are short, the same bit for bit); then PIQP solves a
  corridor QP whose chords climb gently without the climb rows first, its variables axis by
  axis, and keeps that optimum where it meets them (``trajopt.optim.qp._solve_apart``): the
  same optima to the solver's tolerance, which moved the samples by up to 1e-5 m (the
  warehouse), 5.2e-4 s (free space: 16.7046 -> 16.7040 s) and 3.8e-3 m (the delivery mission,
  9e-5 s in its duration; the city the same bit for bit); then the mission's legs drop the
  corridor knots that only split it (``trajopt.corridor.merge_knots``: where the chord over two
  segments lies in one of their boxes; the warehouse flight 36 -> 18 QP pieces), which changed
  the delivery example alone (1506.934 -> 1506.328 s)."""

from pathlib import Path

import numpy as np
import pytest

from trajopt.solve import read_task, solve

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = np.load(ROOT / "tests" / "data" / "examples_reference.npz")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["free_space", "warehouse", "city", "delivery"])
def test_the_example_gives_the_same_trajectory_as_before(name):
    traj = solve(read_task(str(ROOT / "examples" / f"{name}.json"))).trajectory
    s = traj.sample(float(REFERENCE[f"{name}_dt"]))
    for k in "tpva":
        ref = REFERENCE[f"{name}_{k}"]
        assert s[k].shape == ref.shape, k
        assert np.abs(s[k] - ref).max() <= 1e-6, (k, float(np.abs(s[k] - ref).max()))
