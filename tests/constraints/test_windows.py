"""Whether times fall in a bound's windows (an ascent column's pieces): one pass per window,
as the windows were read before, is the oracle."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from constraints.bound import in_windows


def _window_by_window(x, windows):
    m = np.zeros(len(x), bool)
    for a, b in windows:
        m |= (x >= a) & (x <= b)
    return m


_ends = st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, 3.0, -1.0, np.nan]) | st.floats(-5.0, 5.0)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_ends, _ends), max_size=8), st.integers(0, 2**32 - 1))
def test_the_merged_lookup_is_the_window_by_window_mask(windows, seed):
    rng = np.random.default_rng(seed)
    edges = np.array([e for w in windows for e in w] + [0.0], float)
    # the windows' own ends (closed: an end is inside), points near them, anywhere, a NaN
    x = np.concatenate([edges, np.nextafter(edges, np.inf), np.nextafter(edges, -np.inf),
                        rng.uniform(-6.0, 6.0, 50), [np.nan, np.inf, -np.inf]])
    assert np.array_equal(in_windows(x, windows), _window_by_window(x, windows))


def test_pieces_end_to_end_are_one_window_and_a_gap_stays_out():
    pieces = [(0.0, 1.0), (1.0, 2.5), (2.5, 3.0), (4.0, 5.0)]
    x = np.array([-0.1, 0.0, 1.0, 2.7, 3.0, 3.5, 4.0, 5.0, 5.1])
    assert in_windows(x, pieces).tolist() == [False, True, True, True, True, False, True, True, False]
    assert in_windows(x, []).tolist() == [False] * len(x)
    assert in_windows(x, np.array([[3.0, 2.0]])).tolist() == [False] * len(x)  # an empty window
