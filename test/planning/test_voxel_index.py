"""The voxel index: packed keys to dense slots, through growth and compaction, against a dict."""

from __future__ import annotations

import numpy as np

from friction_walk.planning.voxel_index import VoxelIndex


def test_slots_match_a_dict_through_growth_and_compaction(rng=np.random.default_rng(2)):
    index, reference = VoxelIndex(capacity=4), {}
    for step in range(40):
        keys = np.unique(rng.integers(0, 5000, int(rng.integers(1, 400))))
        slots, before = index.insert(keys)
        assert before == len(reference)
        for k, s in zip(keys.tolist(), slots.tolist()):
            assert reference.setdefault(k, len(reference)) == s  # new keys appended in order
        assert len(index) == len(reference) and (index.keys[:len(index)] == list(reference)).all()
        if step % 7 == 6:  # drop a random half, keeping the order of the rest
            mask = rng.random(len(index)) < 0.5
            old = index.keep(mask)
            assert old.tolist() == np.flatnonzero(mask).tolist()
            reference = {k: i for i, k in enumerate(np.array(list(reference))[mask].tolist())}
    assert index.capacity >= len(index) > 0
