"""A binary min-heap of (float key, int value) pairs in two numpy arrays, for the compiled Dijkstras
of the planner's heuristics (numba has no heapq over typed tuples that is as fast). Lazy deletion:
a value may be pushed again with a smaller key; the caller skips the stale entries it pops."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def new_heap(capacity):
    return np.empty(capacity), np.empty(capacity, np.int64)


@nb.njit(cache=True)
def push(hk, hv, n, key, val):
    """Push (key, val) onto the n entries of (hk, hv), doubling the arrays when full: (hk, hv, n + 1)."""
    if n == len(hk):
        hk = np.concatenate((hk, np.empty(len(hk))))
        hv = np.concatenate((hv, np.empty(len(hv), np.int64)))
    return hk, hv, _heap_push(hk, hv, n, key, val)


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
