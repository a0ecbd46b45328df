"""The compiled step tests of the stance graph: reach region (mirrored for the right sole) and the
clearance between the two soles."""

from __future__ import annotations

import math

import numpy as np

from friction_walk.planning.step_geometry import step_mask

SOLE = (0.24, 0.13)
CLEARANCE = 0.02
REACH = np.array([-0.08, 0.12, 0.0, 0.30, -0.25, 0.25])  # x, y (from 0: the clearance test decides), yaw


def _mask(stance, placements, mirror):
    """``placements`` (x, y, yaw) of the new sole next to ``stance`` (x, y, yaw)."""
    poses = np.array([stance, *placements], float)
    px, py, pyaw = poses[:, 0].copy(), poses[:, 1].copy(), poses[:, 2].copy()
    hl, hw = SOLE[0] / 2.0, SOLE[1] / 2.0
    probe = np.array([[hl, hw], [hl, -hw], [-hl, hw], [-hl, -hw], [hl, 0], [-hl, 0], [0, hw], [0, -hw], [0, 0]])
    keys = np.arange(1, len(poses))
    return step_mask(0, keys, px, py, pyaw, np.cos(pyaw), np.sin(pyaw), math.cos(pyaw[0]), math.sin(pyaw[0]),
                     mirror, REACH, probe, hl + CLEARANCE, hw + CLEARANCE).tolist()


def test_left_sole_beside_the_right_one():
    right = (0.0, 0.0, 0.0)
    # beside, 1 cm gap (< clearance), too far, too far ahead, behind the limit, turned too much
    got = _mask(right, [(0.05, 0.22, 0.1), (0.0, 0.14, 0.0), (0.0, 0.35, 0.0), (0.15, 0.22, 0.0),
                        (-0.1, 0.22, 0.0), (0.0, 0.22, 0.3)], 1.0)
    assert got == [True, False, False, False, False, False]
    assert _mask(right, [(0.0, 0.16, 0.0)], 1.0) == [True]  # 3 cm gap


def test_right_sole_mirrors_the_region():
    left = (1.0, 0.5, 0.0)
    got = _mask(left, [(1.0, 0.28, -0.1), (1.0, 0.72, 0.0), (1.0, 0.28, 0.3)], -1.0)
    assert got == [True, False, False]


def test_region_turns_with_the_stance_sole():
    right = (0.0, 0.0, math.pi / 2)  # facing +y: its left is -x
    assert _mask(right, [(-0.22, 0.0, math.pi / 2), (0.0, 0.22, math.pi / 2)], 1.0) == [True, False]
