"""Per-key lookup tables the search indexes one state at a time, made in a memory copy.

Why: the search reads a few entries per state (a heuristic value, a node, a goal flag) from
arrays of one entry per placement key (hundreds of thousands). Indexing a numpy array from Python
costs about three times a list's, so these were lists; but ``tolist`` of every such array took a
fifth of a lab plan's time (~30 ms), for the few thousand entries a lab search reads. The standard
library's ``array`` (and ``bytes`` for flags) index as fast as a list and are made by one copy.
"""

from __future__ import annotations

from array import array

import numpy as np


def float_table(values: np.ndarray) -> array:
    return array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def int_table(values: np.ndarray) -> array:
    return array("q", np.ascontiguousarray(values, dtype=np.int64).tobytes())


def flag_table(mask: np.ndarray) -> bytes:
    """Truthy (1) where ``mask`` is set, 0 elsewhere."""
    return np.ascontiguousarray(mask, dtype=np.uint8).tobytes()


def unknown_floats(n: int) -> array:
    """n entries not computed yet (NaN: ``v != v``)."""
    return array("d", [float("nan")]) * n
