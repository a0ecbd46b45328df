"""The on-disk format of material-segmentation datasets, and its loader.

One format serves the synthetic renders (``friction_walk make-dataset``) and user exports of real
datasets (PASCAL-Context, OpenSurfaces), so that training never needs to know where data came from::

    DIR/images/NAME.png     RGB image (.png, .jpg or .jpeg)
    DIR/labels/NAME.png     raw label ids, mono8 or mono16 PNG (lossless), same size as the image
    DIR/labels.yaml         raw id -> raw name, plus the ids to ignore:
                                0: asphalt
                                3: tile
                                7: rug
                                ignore: [255]

The loader folds raw names into the 14 classes through the materials table's merges (the paper's
section V-A: tile -> ceramic, rug -> carpet, ...). Raw names that are no material (person, dog)
are an error by default, so a typo never silently removes a class; ``unknown="ignore"`` makes them
255 (not trained on), which is what a PASCAL-Context export with its 459 classes needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml
from tqdm import tqdm

from friction_walk.config import ConfigError
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import NO_LABEL, MaterialTable, load_materials

IMAGE_DIR, LABEL_DIR, LABELS_FILE = "images", "labels", "labels.yaml"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
UNKNOWN_POLICIES = ("error", "ignore")


class DatasetError(FrictionWalkError):
    """A dataset folder is missing files, or its labels do not fit the materials table."""


@dataclass(frozen=True)
class LabelMap:
    """The content of labels.yaml: raw id -> raw name, and ids that carry no label."""

    names: dict[int, str]
    ignore: tuple[int, ...] = (NO_LABEL,)

    def class_lut(self, materials: MaterialTable, unknown: str = "error", source: str = "") -> np.ndarray:
        """(65536,) uint8 table raw id -> class id (NO_LABEL for ignored, unnamed or, with
        ``unknown="ignore"``, non-material raw names)."""
        if unknown not in UNKNOWN_POLICIES:
            raise DatasetError(f"unknown-label policy must be one of {UNKNOWN_POLICIES}, got {unknown!r}")
        lut = np.full(1 << 16, NO_LABEL, np.uint8)
        bad = []
        for raw_id, raw_name in self.names.items():
            try:
                lut[raw_id] = materials.id_of_raw_label(raw_name)
            except ConfigError:
                bad.append(f"{raw_id}: {raw_name}")
        if bad and unknown == "error":
            known = sorted({r for m in materials for r in m.merges})
            raise DatasetError(f"{source}labels.yaml names raw labels that are no material ({', '.join(bad[:5])}"
                               f"{', ...' if len(bad) > 5 else ''}); list them under 'ignore' or load with "
                               f"unknown='ignore' (--ignore-unknown); materials know: {', '.join(known)}")
        return lut

    def to_yaml(self) -> str:
        body = {int(k): str(v) for k, v in sorted(self.names.items())}
        body["ignore"] = [int(i) for i in self.ignore]
        return yaml.safe_dump(body, sort_keys=False)


def parse_label_map(data: object, source: str = "labels.yaml") -> LabelMap:
    """Validate a loaded labels.yaml mapping."""
    if not isinstance(data, dict):
        raise DatasetError(f"{source}: expected a mapping 'raw id: raw name' plus 'ignore: [ids]'")
    names: dict[int, str] = {}
    ignore: list[int] = []
    for key, value in data.items():
        if key == "ignore":
            if not isinstance(value, list) or not all(isinstance(v, int) and 0 <= v < 1 << 16 for v in value):
                raise DatasetError(f"{source}: 'ignore' must be a list of raw ids in 0..65535, got {value!r}")
            ignore = list(value)
        elif isinstance(key, int) and not isinstance(key, bool) and 0 <= key < 1 << 16:
            if not isinstance(value, str) or not value.strip():
                raise DatasetError(f"{source}: raw id {key} must name a label (a string), got {value!r}")
            names[key] = value.strip().lower()
        else:
            raise DatasetError(f"{source}: key {key!r} is neither a raw id (0..65535) nor 'ignore'")
    clash = sorted(set(names) & set(ignore))
    if clash:
        raise DatasetError(f"{source}: raw ids {clash} are both named and ignored")
    if not names:
        raise DatasetError(f"{source}: names no raw label")
    return LabelMap(names, tuple(ignore))


def read_label_map(root: Path | str) -> LabelMap:
    path = Path(root) / LABELS_FILE
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise DatasetError(f"cannot read {path} ({exc.strerror}); a dataset folder needs images/, labels/ and "
                           f"labels.yaml (see doc/perception.md)") from None
    except yaml.YAMLError as exc:
        raise DatasetError(f"{path} is not valid YAML: {str(exc).splitlines()[0]}") from None
    return parse_label_map(data, str(path))


@dataclass(frozen=True)
class Dataset:
    """Images and class-id labels in memory, all resized to one size."""

    images: np.ndarray  # (N, H, W, 3) uint8 RGB
    labels: np.ndarray  # (N, H, W) uint8 class ids, NO_LABEL = ignore
    names: tuple[str, ...]  # sample names (file stems)
    root: Path

    def __len__(self) -> int:
        return int(self.images.shape[0])

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) [px]."""
        return int(self.images.shape[2]), int(self.images.shape[1])


def sample_names(root: Path | str) -> list[str]:
    """Stems of the images that have a label PNG, sorted; DatasetError if images lack labels."""
    root = Path(root)
    img_dir, lab_dir = root / IMAGE_DIR, root / LABEL_DIR
    if not img_dir.is_dir() or not lab_dir.is_dir():
        raise DatasetError(f"{root} is not a dataset folder: it needs {IMAGE_DIR}/ and {LABEL_DIR}/ "
                           f"(see doc/perception.md)")
    images = {p.stem: p for p in img_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES}
    labels = {p.stem for p in lab_dir.iterdir() if p.suffix.lower() == ".png"}
    missing = sorted(set(images) - labels)
    if missing:
        raise DatasetError(f"{root}: {len(missing)} images have no label PNG in {LABEL_DIR}/ (e.g. {missing[0]})")
    if not images:
        raise DatasetError(f"{root}/{IMAGE_DIR} holds no image")
    return sorted(images)


def resize_image(rgb: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """RGB to (width, height): area averaging when shrinking (as the perception pipeline does)."""
    w, h = size
    if rgb.shape[1] == w and rgb.shape[0] == h:
        return rgb
    shrink = w <= rgb.shape[1] and h <= rgb.shape[0]
    return cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def resize_labels(labels: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Nearest-neighbour resize sampling each target pixel's centre (ids are never blended)."""
    w, h = size
    sh, sw = labels.shape[:2]
    if (sw, sh) == (w, h):
        return labels
    rows = np.minimum(((np.arange(h) + 0.5) * sh / h).astype(np.int64), sh - 1)
    cols = np.minimum(((np.arange(w) + 0.5) * sw / w).astype(np.int64), sw - 1)
    return np.ascontiguousarray(labels[rows[:, None], cols[None, :]])


def _image_path(root: Path, name: str) -> Path:
    for suffix in IMAGE_SUFFIXES:
        for s in (suffix, suffix.upper()):
            p = root / IMAGE_DIR / f"{name}{s}"
            if p.is_file():
                return p
    raise DatasetError(f"{root}/{IMAGE_DIR}/{name}.* is missing")


def read_sample(root: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(RGB uint8, raw ids uint8/uint16) of one sample, as stored."""
    img_path, lab_path = _image_path(root, name), root / LABEL_DIR / f"{name}.png"
    bgr = cv2.imread(str(img_path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise DatasetError(f"{img_path} is not a readable image")
    raw = cv2.imread(str(lab_path), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.ndim != 2 or raw.dtype not in (np.uint8, np.uint16):
        raise DatasetError(f"{lab_path} must be a single-channel 8- or 16-bit PNG of raw label ids")
    if raw.shape != bgr.shape[:2]:
        raise DatasetError(f"{lab_path} is {raw.shape[1]}x{raw.shape[0]} but its image is "
                           f"{bgr.shape[1]}x{bgr.shape[0]}")
    return np.ascontiguousarray(bgr[:, :, ::-1]), raw


def load_dataset(root: Path | str, size: tuple[int, int] | None = None, unknown: str = "error",
                 materials: MaterialTable | None = None, limit: int | None = None,
                 progress: bool = False) -> Dataset:
    """Read a dataset folder, merge raw labels into material classes and resize every sample to
    ``size`` = (width, height) (default: the first image's size). ``limit`` keeps the first samples
    in name order (a deterministic subset)."""
    root = Path(root)
    materials = materials or load_materials()
    label_map = read_label_map(root)
    lut = label_map.class_lut(materials, unknown, f"{root}/")
    known = np.zeros(1 << 16, bool)
    known[list(label_map.names)] = True
    known[list(label_map.ignore)] = True
    names = sample_names(root)
    if limit is not None:
        if limit < 1:
            raise DatasetError(f"limit must be >= 1, got {limit}")
        names = names[:limit]
    images, labels = [], []
    for name in tqdm(names, desc=f"load {root.name}", disable=not progress, leave=False):
        rgb, raw = read_sample(root, name)
        ids = np.unique(raw)
        stray = ids[~known[ids]]
        if stray.size and unknown == "error":
            raise DatasetError(f"{root}/{LABEL_DIR}/{name}.png holds raw ids {stray[:8].tolist()} that "
                               f"{LABELS_FILE} neither names nor ignores")
        if size is None:
            size = (rgb.shape[1], rgb.shape[0])
        if size[0] < 1 or size[1] < 1:
            raise DatasetError(f"bad target size {size}")
        images.append(resize_image(rgb, size))
        labels.append(resize_labels(lut[raw], size))
    return Dataset(np.stack(images), np.stack(labels), tuple(names), root)


def write_label_map(root: Path | str, label_map: LabelMap) -> Path:
    path = Path(root) / LABELS_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(label_map.to_yaml())
    return path


def write_sample(root: Path | str, name: str, rgb: np.ndarray, raw_labels: np.ndarray) -> None:
    """Write images/NAME.png and labels/NAME.png (mono8 if ids fit, else mono16)."""
    root = Path(root)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8 or raw_labels.shape != rgb.shape[:2]:
        raise DatasetError(f"sample {name}: need uint8 RGB (H, W, 3) and labels (H, W), got {rgb.shape} "
                           f"{rgb.dtype} and {raw_labels.shape}")
    (root / IMAGE_DIR).mkdir(parents=True, exist_ok=True)
    (root / LABEL_DIR).mkdir(parents=True, exist_ok=True)
    lab = raw_labels.astype(np.uint8 if raw_labels.max(initial=0) < 256 else np.uint16)
    if not (cv2.imwrite(str(root / IMAGE_DIR / f"{name}.png"), np.ascontiguousarray(rgb[:, :, ::-1]))
            and cv2.imwrite(str(root / LABEL_DIR / f"{name}.png"), lab)):
        raise DatasetError(f"cannot write sample {name} under {root}")


def material_label_map(materials: MaterialTable | None = None) -> LabelMap:
    """Raw ids = class ids: the label map of data written directly in material classes."""
    materials = materials or load_materials()
    return LabelMap({m.id: m.name for m in materials}, (NO_LABEL,))
