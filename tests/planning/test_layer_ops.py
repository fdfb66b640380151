"""The per-step path's stand-ins for scipy calls give scipy's answers (random masks, seeded)."""

import numpy as np
from scipy import ndimage

from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS, dilate8, labels_in


def test_dilate8_is_binary_dilation_by_the_eight_neighbours():
    rng = np.random.default_rng(0)
    for shape in [(1, 1), (1, 7), (5, 1), (13, 29), (40, 40)]:
        for density in (0.02, 0.2, 0.7):
            mask = rng.random(shape) < density
            assert np.array_equal(dilate8(mask),
                                  ndimage.binary_dilation(mask, EIGHT_NEIGHBOURS))


def test_labels_in_is_isin_over_the_labels():
    rng = np.random.default_rng(1)
    labels, n = ndimage.label(rng.random((60, 50)) < 0.45, structure=EIGHT_NEIGHBOURS)
    assert n > 5
    for ids in [np.array([], dtype=np.int64), np.array([0]), np.array([1, 3, n]),
                rng.integers(0, n + 1, 10), np.array([n + 4])]:
        assert np.array_equal(labels_in(labels, ids), np.isin(labels, ids))
