"""Binary min-heaps of (float key, int value) pairs in numpy arrays, for the compiled Dijkstras of
the planner's heuristics (numba has no heapq over typed tuples that is as fast). Two kinds:

- lazy deletion (``new_heap``, ``push``, ``pop``): a value may be pushed again with a smaller key;
  the caller skips the stale entries it pops;
- indexed (``new_indexed_heap``, ``push_or_lower``, ``pop_indexed``): each value is held once and
  its key lowered in place, for values in [0, n) (the search's states)."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def new_heap(capacity):
    return np.empty(capacity), np.empty(capacity, np.int64)


@nb.njit(cache=True)
def push(hk, hv, n, key, val):
    """Push (key, val) onto the n entries of (hk, hv), doubling the arrays when full: (hk, hv, n + 1)."""
    hk, hv = _room(hk, hv, n)
    return hk, hv, _heap_push(hk, hv, n, key, val)


@nb.njit(cache=True)
def _room(hk, hv, n):
    """The arrays, doubled when their n entries fill them."""
    if n == len(hk):
        hk = np.concatenate((hk, np.empty(len(hk))))
        hv = np.concatenate((hv, np.empty(len(hv), np.int64)))
    return hk, hv


@nb.njit(cache=True)
def _heap_push(hk, hv, n, key, val):
    i = n
    hk[i], hv[i] = key, val
    while i > 0:
        p = (i - 1) // 2
        if hk[p] <= hk[i]:
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        i = p
    return n + 1


@nb.njit(cache=True)
def pop(hk, hv, n):
    key, val = hk[0], hv[0]
    n -= 1
    hk[0], hv[0] = hk[n], hv[n]
    i = 0
    while True:
        a, b, m = 2 * i + 1, 2 * i + 2, i
        if a < n and hk[a] < hk[m]:
            m = a
        if b < n and hk[b] < hk[m]:
            m = b
        if m == i:
            break
        hk[m], hk[i] = hk[i], hk[m]
        hv[m], hv[i] = hv[i], hv[m]
        i = m
    return key, val, n


# ------------------------------------------------------------------------------------------------
# an indexed heap: one entry per value, its key lowered in place (no stale entries)
#
# Why: the backward stance search pushes each state ~4 times before it is settled; with lazy
# deletion every push is later popped (a sift-down through a heap of ~10^5 entries), with an index
# of where each value sits only the settled states are. Values are ints in [0, n).


@nb.njit(cache=True)
def new_indexed_heap(n, capacity):
    """(keys, values, where): ``where[v]`` is v's slot, -1 when v is not in the heap."""
    return np.empty(capacity), np.empty(capacity, np.int64), np.full(n, -1, np.int64)


@nb.njit(cache=True)
def _sift_up(hk, hv, where, i):
    key, val = hk[i], hv[i]
    while i > 0:
        p = (i - 1) // 2
        if hk[p] <= key:
            break
        hk[i], hv[i] = hk[p], hv[p]
        where[hv[i]] = i
        i = p
    hk[i], hv[i] = key, val
    where[val] = i


@nb.njit(cache=True)
def push_or_lower(hk, hv, where, n, key, val):
    """Insert ``val`` with ``key``, or lower its key if it is in the heap with a larger one (a larger
    key leaves it as it is): (hk, hv, n)."""
    i = where[val]
    if i >= 0:
        if key < hk[i]:
            hk[i] = key
            _sift_up(hk, hv, where, i)
        return hk, hv, n
    hk, hv = _room(hk, hv, n)
    hk[n], hv[n] = key, val
    _sift_up(hk, hv, where, n)
    return hk, hv, n + 1


@nb.njit(cache=True)
def pop_indexed(hk, hv, where, n):
    """(key, value, n - 1) of the least key; the value leaves the index."""
    key, val = hk[0], hv[0]
    where[val] = -1
    n -= 1
    if n == 0:
        return key, val, n
    lk, lv = hk[n], hv[n]  # the last entry sinks from the root
    i = 0
    while True:
        a = 2 * i + 1
        if a >= n:
            break
        b = a + 1
        m = b if b < n and hk[b] < hk[a] else a
        if hk[m] >= lk:
            break
        hk[i], hv[i] = hk[m], hv[m]
        where[hv[i]] = i
        i = m
    hk[i], hv[i] = lk, lv
    where[lv] = i
    return key, val, n
