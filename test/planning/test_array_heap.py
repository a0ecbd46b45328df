"""The compiled heaps of the planner's Dijkstras (planning/array_heap.py) against a plain model:
every pop gives the least key held, and the indexed heap holds each value once, at its least key."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.planning.array_heap import new_heap, new_indexed_heap, pop, pop_indexed, push, push_or_lower

OPS = st.lists(st.tuples(st.booleans(), st.integers(0, 30), st.floats(0.0, 100.0, allow_nan=False)),
               min_size=1, max_size=300)


@settings(max_examples=200, deadline=None)
@given(OPS)
def test_the_indexed_heap_pops_each_value_once_at_its_least_key(ops):
    n = 31
    hk, hv, where = new_indexed_heap(n, 2)  # tiny: it must grow
    size = 0
    model: dict[int, float] = {}
    for is_pop, val, key in ops:
        if is_pop and size:
            k, v, size = pop_indexed(hk, hv, where, size)
            assert k == min(model.values())
            assert model.pop(v) == k
            assert where[v] == -1
        else:
            hk, hv, size = push_or_lower(hk, hv, where, size, key, val)
            model[val] = min(model.get(val, np.inf), key)
        assert size == len(model)
        for v in range(n):  # the index says where each value sits, and only those held
            assert (where[v] >= 0) == (v in model)
            if v in model:
                assert hv[where[v]] == v and hk[where[v]] == model[v]
    while size:
        k, v, size = pop_indexed(hk, hv, where, size)
        assert model.pop(v) == k and all(k <= other for other in model.values())
    assert not model


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0.0, 100.0, allow_nan=False), min_size=1, max_size=200))
def test_the_lazy_heap_pops_its_keys_in_order(keys):
    hk, hv = new_heap(2)
    size = 0
    for i, k in enumerate(keys):
        hk, hv, size = push(hk, hv, size, k, i)
    out = []
    while size:
        k, v, size = pop(hk, hv, size)
        assert keys[v] == k
        out.append(k)
    assert out == sorted(keys)
