"""Procedural textures: every material, seeded, varied, at physical scale."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.sim.textures import GENERATORS, TextureError, contact_sheet, make_texture

NAMES = load_materials().names


def test_every_material_has_a_generator():
    assert sorted(GENERATORS) == sorted(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_seeded_varied_and_structured(name):
    a = make_texture(name, (0.5, 0.25), seed=1, px_per_m=200)
    assert a.shape == (50, 100, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, make_texture(name, (0.5, 0.25), seed=1, px_per_m=200))  # deterministic
    b = make_texture(name, (0.5, 0.25), seed=2, px_per_m=200)
    assert np.abs(a.astype(int) - b.astype(int)).mean() > 1.0  # another sample, not the same picture
    assert a.std() > 1.0  # structure, not a flat colour


def test_materials_are_distinguishable_by_colour_statistics():
    means = np.array([make_texture(n, (0.5, 0.5), 0, 128).reshape(-1, 3).mean(axis=0) for n in NAMES])
    d = np.linalg.norm(means[:, None] - means[None], axis=-1) + np.eye(len(NAMES)) * 1e3
    assert d.min() > 3.0


def test_physical_scale_and_errors():
    assert make_texture("ceramic", (1.0, 0.5), 0, px_per_m=100).shape == (50, 100, 3)
    assert make_texture("ceramic", (10.0, 1.0), 0, px_per_m=256, max_px=1024).shape[1] == 1024
    with pytest.raises(TextureError, match="no texture for material 'lava'"):
        make_texture("lava", (1, 1), 0)
    with pytest.raises(TextureError, match="must be positive"):
        make_texture("wood", (0, 1), 0)
    assert contact_sheet(NAMES[:2], seeds=(0, 1), tile_m=0.25, px_per_m=100).shape[0] == 2 * (25 + 4)
