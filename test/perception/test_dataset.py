"""The dataset folder format and its loader on a tiny fabricated export: the paper's merge of raw
labels into the 14 classes, ignore ids, unknown names, resizing (nearest for labels), and clear
errors for broken folders."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from friction_walk.materials import NO_LABEL, load_materials
from friction_walk.perception.dataset import (DatasetError, LabelMap, load_dataset, parse_label_map, resize_labels,
                                              write_label_map, write_sample)

MAT = load_materials()
RAW = {0: "concrete", 3: "tile", 7: "rug", 9: "Fabric", 12: "cardboard", 40: "wood"}  # an export's raw names
EXPECTED = {0: "asphalt", 3: "ceramic", 7: "carpet", 9: "cloth", 12: "paper", 40: "wood"}


def fabricate(root, raw=RAW, ignore=(255,), extra_raw=None, size=(40, 30), n=3, mono16=False, jpg=False):
    """n images whose label PNGs are vertical stripes of every raw id (plus ignored and extra ids)."""
    ids = list(raw) + list(ignore) + ([extra_raw] if extra_raw is not None else [])
    w, h = size
    (root / "images").mkdir(parents=True)
    (root / "labels").mkdir()
    (root / "labels.yaml").write_text(yaml.safe_dump({**raw, "ignore": list(ignore)}))
    rng = np.random.default_rng(0)
    for k in range(n):
        cols = (np.arange(w) * len(ids) // w + k) % len(ids)
        lab = np.tile(np.array(ids)[cols], (h, 1)).astype(np.uint16 if mono16 else np.uint8)
        if mono16:
            lab[lab == 40] = 1000  # a raw id beyond 8 bits
        rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        cv2.imwrite(str(root / "images" / f"img{k}.{'jpg' if jpg else 'png'}"), rgb[:, :, ::-1])
        cv2.imwrite(str(root / "labels" / f"img{k}.png"), lab)
    return ids


def test_merge_maps_raw_names_to_the_14_classes(tmp_path):
    ids = fabricate(tmp_path)
    ds = load_dataset(tmp_path)
    assert ds.images.shape == (3, 30, 40, 3) and ds.images.dtype == np.uint8
    assert ds.labels.shape == (3, 30, 40) and ds.names == ("img0", "img1", "img2")
    raw = cv2.imread(str(tmp_path / "labels" / "img1.png"), cv2.IMREAD_UNCHANGED)
    for raw_id in ids:
        got = np.unique(ds.labels[1][raw == raw_id])
        want = NO_LABEL if raw_id == 255 else MAT.by_name(EXPECTED[raw_id]).id
        assert got.tolist() == [want], (raw_id, got)
    # the stored RGB comes back as RGB (not OpenCV's BGR)
    bgr = cv2.imread(str(tmp_path / "images" / "img0.png"))
    assert np.array_equal(ds.images[0], bgr[:, :, ::-1])


def test_unknown_names_are_an_error_or_ignored(tmp_path):
    fabricate(tmp_path, raw={**RAW, 20: "person"})
    with pytest.raises(DatasetError, match="person"):
        load_dataset(tmp_path)
    ds = load_dataset(tmp_path, unknown="ignore")
    raw = cv2.imread(str(tmp_path / "labels" / "img0.png"), cv2.IMREAD_UNCHANGED)
    assert (ds.labels[0][raw == 20] == NO_LABEL).all()
    assert (ds.labels[0][raw == 3] == MAT.by_name("ceramic").id).all()


def test_raw_ids_missing_from_labels_yaml(tmp_path):
    fabricate(tmp_path, extra_raw=77)
    with pytest.raises(DatasetError, match=r"raw ids \[77\]"):
        load_dataset(tmp_path)
    ds = load_dataset(tmp_path, unknown="ignore")
    raw = cv2.imread(str(tmp_path / "labels" / "img2.png"), cv2.IMREAD_UNCHANGED)
    assert (ds.labels[2][raw == 77] == NO_LABEL).all()


def test_resize_uses_area_for_images_and_nearest_for_labels(tmp_path):
    fabricate(tmp_path, size=(40, 30))
    ds = load_dataset(tmp_path, size=(20, 15), limit=2)
    assert ds.images.shape == (2, 15, 20, 3) and ds.labels.shape == (2, 15, 20) and ds.size == (20, 15)
    full = load_dataset(tmp_path, limit=2)
    assert set(np.unique(ds.labels)) <= set(np.unique(full.labels))  # never a blended id
    assert np.array_equal(ds.labels, full.labels[:, 1::2, 1::2])  # the centre pixel of each 2x2 block


def test_resize_labels_samples_centres():
    lab = np.arange(12, dtype=np.uint8).reshape(3, 4)
    assert np.array_equal(resize_labels(lab, (2, 3)), lab[:, [1, 3]])
    assert np.array_equal(resize_labels(lab, (8, 6)), np.repeat(np.repeat(lab, 2, 0), 2, 1))


def test_mono16_labels_and_jpeg_images(tmp_path):
    fabricate(tmp_path, raw={**{k: v for k, v in RAW.items() if k != 40}, 1000: "wood"}, mono16=True, jpg=True)
    ds = load_dataset(tmp_path)
    raw = cv2.imread(str(tmp_path / "labels" / "img0.png"), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16
    assert (ds.labels[0][raw == 1000] == MAT.by_name("wood").id).all()


def test_write_then_load_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    rgb = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    lab = rng.integers(0, 14, (24, 32)).astype(np.uint8)
    lab[:3] = NO_LABEL
    write_label_map(tmp_path, LabelMap({m.id: m.name for m in MAT}, (NO_LABEL,)))
    write_sample(tmp_path, "a", rgb, lab)
    ds = load_dataset(tmp_path)
    assert np.array_equal(ds.images[0], rgb) and np.array_equal(ds.labels[0], lab)


@pytest.mark.parametrize("data, match", [
    ([1, 2], "expected a mapping"),
    ({"x": "tile"}, "neither a raw id"),
    ({1: 5}, "must name a label"),
    ({1: "tile", "ignore": [1]}, "both named and ignored"),
    ({1: "tile", "ignore": "255"}, "'ignore' must be a list"),
    ({"ignore": [255]}, "names no raw label"),
])
def test_bad_labels_yaml(data, match):
    with pytest.raises(DatasetError, match=match):
        parse_label_map(data)


def test_broken_folders_give_one_line_errors(tmp_path):
    with pytest.raises(DatasetError, match="labels.yaml"):
        load_dataset(tmp_path)
    fabricate(tmp_path / "a")
    (tmp_path / "a" / "labels" / "img1.png").unlink()
    with pytest.raises(DatasetError, match="no label PNG"):
        load_dataset(tmp_path / "a")
    fabricate(tmp_path / "b")
    cv2.imwrite(str(tmp_path / "b" / "labels" / "img0.png"), np.zeros((5, 5), np.uint8))
    with pytest.raises(DatasetError, match="is 5x5 but its image is 40x30"):
        load_dataset(tmp_path / "b")
