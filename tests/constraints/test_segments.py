"""Which segment each sample time falls in: numpy's binary search is the oracle."""

import numpy as np
import pytest

from constraints.segments import segment_of


def _by_search(knots, t):
    return np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)


@pytest.mark.parametrize("seed", range(40))
def test_the_walk_finds_the_segment_numpys_search_finds(seed):
    rng = np.random.default_rng(seed)
    knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 2.0, rng.integers(1, 40)))])
    kind = seed % 4
    if kind == 0:  # a flight's samples: increasing, every knot among them
        t = np.sort(np.concatenate([rng.uniform(0.0, knots[-1], 300), knots]))
    elif kind == 1:  # any order, before the start and after the end too
        t = rng.uniform(-1.0, knots[-1] + 1.0, 300)
    elif kind == 2:  # the knots forward and back, the end repeated, NaNs between
        t = np.concatenate([knots, knots[::-1], [knots[-1]] * 3, [-5.0, np.nan, 0.0, np.nan, knots[-1]]])
    else:  # increasing with NaNs in it
        t = np.sort(rng.uniform(0.0, knots[-1], 200))
        t[::17] = np.nan
    assert np.array_equal(segment_of(knots, t), _by_search(knots, t))


def test_one_segment_and_no_times():
    assert segment_of([0.0, 1.0], [-1.0, 0.0, 0.5, 1.0, 2.0]).tolist() == [0, 0, 0, 0, 0]
    assert segment_of([0.0, 1.0, 2.0], []).shape == (0,)


@pytest.mark.parametrize("knots", [None, [], [0.0], [[0.0, 1.0]]])
def test_knots_that_make_no_segment_are_an_input_error(knots):
    from constraints import InputError

    with pytest.raises(InputError, match="knots"):
        segment_of(knots, [0.5])


@pytest.mark.parametrize("seed", range(24))
def test_locate_is_the_clipped_search_and_the_normalised_time(seed):
    """locate against numpy's expressions (np.clip, the search, (t - knot) / duration, np.clip),
    bit for bit, NaN included: times in order, in any order, outside the trajectory, on knots."""
    from constraints.segments import locate

    rng = np.random.default_rng(seed)
    durations = rng.uniform(0.01, 2.0, rng.integers(1, 40))
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    t = {0: np.sort(np.concatenate([rng.uniform(0.0, knots[-1], 300), knots])),
         1: rng.uniform(-1.0, knots[-1] + 1.0, 300),
         2: np.concatenate([knots, knots[::-1], [-0.0, -5.0, np.nan, knots[-1] + 3.0, np.inf, -np.inf]])}[seed % 3]
    clipped = np.clip(t, 0.0, knots[-1])
    want_seg = _by_search(knots, clipped)
    want_s = np.clip((clipped - knots[want_seg]) / durations[want_seg], 0.0, 1.0)
    want_seg[np.isnan(t)] = len(durations) - 1
    seg, s = locate(knots, durations, t)
    assert np.array_equal(seg, want_seg)
    assert np.array_equal(s, want_s, equal_nan=True)
    assert np.array_equal(np.signbit(s), np.signbit(want_s))
