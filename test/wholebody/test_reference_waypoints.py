"""The optimizer's answer is pinned: the SQP's waypoints of fixed plans (a straight walk, a walk
past a low box) equal the committed reference within 1e-4 (rad or m). Speed work must keep them;
a change meant to alter them regenerates the file (tools/make_wholebody_reference.py says how)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from friction_walk.paths import PACKAGE_ROOT

_spec = importlib.util.spec_from_file_location("make_wholebody_reference",
                                               PACKAGE_ROOT / "tools" / "make_wholebody_reference.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)
STORED = np.load(PACKAGE_ROOT / "test" / "wholebody" / "data" / "reference_waypoints.npz")


@pytest.mark.parametrize("name", sorted(reference.CASES))
def test_waypoints_equal_the_reference(name):
    Q, _ = reference.reference_waypoints(name)
    assert Q.shape == STORED[name].shape
    np.testing.assert_allclose(Q, STORED[name], atol=1e-4, rtol=0)
