"""Connected components of positions under jumps of at most one step, against scipy's on all pairs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from friction_walk.planning.reachability import connected_labels


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(0, 300), step=st.floats(0.02, 0.5))
def test_components_equal_scipys_over_all_pairs(seed, n, step):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1.0, 1.0, (n, 2)) * rng.uniform(0.1, 2.0, 2)
    got = connected_labels(xy, step)
    if n == 0:
        assert got.size == 0
        return
    pairs = cKDTree(xy).query_pairs(step, output_type="ndarray")
    _, ref = connected_components(coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)),
                                  directed=False)
    # the same partition: equal labels exactly where scipy's are equal
    np.testing.assert_array_equal(got[:, None] == got[None, :], ref[:, None] == ref[None, :])


def test_a_gap_wider_than_a_step_separates():
    xy = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.55, 0.0], [0.6, 0.0]])
    labels = connected_labels(xy, 0.3)
    assert labels[0] == labels[2] != labels[3] == labels[4]
    assert len(set(connected_labels(xy, 0.4).tolist())) == 1
    with pytest.raises(ValueError, match="step"):
        connected_labels(xy, 0.0)
