"""The field's grid transforms (search.transforms) against scipy.ndimage, their oracle: the
feature transform against ``distance_transform_edt(..., return_indices=True)`` and the box
mean against ``uniform_filter(..., mode="constant")``, bit for bit on seeded random grids."""

import numpy as np
import pytest
from scipy import ndimage

from search.transforms import box_mean, feature_transform


def _grids(seed, count):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        shape = tuple(int(s) for s in rng.integers(1, 16, 3))
        occ = rng.random(shape) < rng.uniform(0.01, 0.95)
        if not occ.any():
            occ[tuple(int(rng.integers(0, s)) for s in shape)] = True
        yield rng, occ


@pytest.mark.parametrize("seed", range(4))
def test_the_feature_transform_is_scipys_ties_included(seed):
    # each grid's every free cell gets scipy's nearest obstacle cell, the same one where several
    # are as near (on a grid most cells have ties), and the distances read off it are scipy's
    for _, occ in _grids(seed, 60):
        dist, want = ndimage.distance_transform_edt(~occ, return_indices=True)
        got = feature_transform(~occ)
        assert got.dtype == np.int32 and np.array_equal(got, want), occ.shape
        here = np.indices(occ.shape)
        assert np.array_equal(np.sqrt(((got - here).astype(float) ** 2).sum(axis=0)), dist)


@pytest.mark.parametrize("shape", [(40, 30, 1), (3, 200, 2), (1, 1, 1), (64, 1, 9)])
def test_the_feature_transform_of_flat_and_elongated_grids(shape):
    rng = np.random.default_rng(sum(shape))
    occ = rng.random(shape) < 0.1
    occ.flat[0] = True
    want = ndimage.distance_transform_edt(~occ, return_indices=True)[1]
    assert np.array_equal(feature_transform(~occ), want)
    # a view in another memory order reads as the grid it shows
    assert np.array_equal(feature_transform(np.asfortranarray(~occ)), want)


def test_the_box_mean_of_an_empty_grid_is_empty():
    assert box_mean(np.zeros((0, 3, 3), np.float32), (3, 1, 1)).shape == (0, 3, 3)


def test_the_feature_transform_on_the_missions_grids():
    from constraints import Limits
    from trajopt.worlds import world_from_spec

    world = world_from_spec("delivery")
    for domain in ("indoor", "outdoor"):
        occ = world.domain(domain).grid.inflate(Limits().inflation_radius).occupied
        want = ndimage.distance_transform_edt(~occ, return_indices=True)[1]
        assert np.array_equal(feature_transform(~occ), want)


def test_the_feature_transform_without_obstacles_and_of_a_full_grid():
    empty = feature_transform(np.ones((4, 3, 2), bool))
    assert (empty[0] == -1).all()  # no feature anywhere, as scipy leaves it
    full = feature_transform(np.zeros((4, 3, 2), bool))
    assert np.array_equal(full, np.indices((4, 3, 2)))
    with pytest.raises(ValueError, match="3-D"):
        feature_transform(np.ones((4, 3), bool))


@pytest.mark.parametrize("seed", range(3))
def test_the_box_mean_is_scipys_uniform_filter(seed):
    for rng, occ in _grids(seed, 40):
        w = int(rng.integers(1, 5))
        size = (2 * w + 1, int(rng.choice([1, 2 * w + 1])), int(rng.choice([1, 2 * w + 1])))
        for a in (occ.astype(np.float32), np.ones(occ.shape, np.float32), rng.random(occ.shape).astype(np.float32)):
            want = ndimage.uniform_filter(a, size=size, mode="constant", cval=0.0)
            got = box_mean(a, size)
            assert got.dtype == np.float32 and np.array_equal(got.view(np.uint32), want.view(np.uint32)), size
    with pytest.raises(ValueError, match="three sizes"):
        box_mean(np.ones((2, 2, 2), np.float32), (3, 3))
