"""A growable index from packed voxel keys to dense slots 0..n-1 (open addressing, numba).

Why: the friction map keeps one accumulator per voxel for as long as the voxel is remembered, and
each new cloud must find its voxels' slots without touching the others. A sorted key array would
copy every slot on each insertion; a hash table costs a probe or two per key, and the slots stay
dense (parallel numpy arrays), so the map's sums are plain vectorized arrays.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_GOLDEN = np.uint64(11400714819323198485)  # Fibonacci hashing's multiplier (2^64 / φ)


@nb.njit(cache=True)
def _probe(shift, key):
    return np.int64((np.uint64(key) * _GOLDEN) >> shift)


@nb.njit(cache=True)
def _insert_kernel(table, log_size, slot_keys, n, keys):
    """Slots of ``keys`` (new ones appended at ``n``, ``slot_keys`` filled); returns (slots, n)."""
    mask = (1 << log_size) - 1
    shift = np.uint64(64 - log_size)
    out = np.empty(len(keys), np.int64)
    for r in range(len(keys)):
        key = keys[r]
        h = _probe(shift, key)
        while True:
            s = table[h]
            if s < 0:
                table[h] = n
                slot_keys[n] = key
                out[r] = n
                n += 1
                break
            if slot_keys[s] == key:
                out[r] = s
                break
            h = (h + 1) & mask
    return out, n


@nb.njit(cache=True)
def _rebuild_kernel(table, log_size, slot_keys, n):
    mask = (1 << log_size) - 1
    shift = np.uint64(64 - log_size)
    for s in range(n):
        h = _probe(shift, slot_keys[s])
        while table[h] >= 0:
            h = (h + 1) & mask
        table[h] = s


class VoxelIndex:
    """Packed int64 keys (≥ 0) to dense slots in order of first insertion."""

    def __init__(self, capacity: int = 1024) -> None:
        self._log = max(4, int(np.ceil(np.log2(max(2 * capacity, 2)))))
        self._table = np.full(1 << self._log, -1, np.int64)
        self.keys = np.empty(max(capacity, 1), np.int64)  # slot -> key; valid in [:len(self)]
        self._n = 0

    def __len__(self) -> int:
        return self._n

    @property
    def capacity(self) -> int:
        return len(self.keys)

    def insert(self, keys: np.ndarray) -> tuple[np.ndarray, int]:
        """Slots of ``keys`` (unique, ≥ 0), new keys appended; returns (slots, slots before)."""
        keys = np.ascontiguousarray(keys, np.int64)
        before = self._n
        need = before + len(keys)
        if need > len(self.keys):
            grown = np.empty(max(need, 2 * len(self.keys)), np.int64)
            grown[:before] = self.keys[:before]
            self.keys = grown
        if 2 * need > len(self._table):
            self._log = int(np.ceil(np.log2(4 * need)))
            self._rebuild()
        slots, self._n = _insert_kernel(self._table, self._log, self.keys, before, keys)
        return slots, before

    def keep(self, mask: np.ndarray) -> np.ndarray:
        """Keep only the slots where ``mask`` (over the current slots) holds, in their order;
        returns the old slot of each new one (to compact the caller's arrays with)."""
        old = np.flatnonzero(mask[:self._n])
        self._n = len(old)
        self.keys[:self._n] = self.keys[old]
        self._rebuild()
        return old

    def _rebuild(self) -> None:
        self._table = np.full(1 << self._log, -1, np.int64)
        _rebuild_kernel(self._table, self._log, self.keys, self._n)
