"""Training and evaluation of SegNet on in-memory arrays (datasets are built elsewhere).

Images are uint8 (N, H, W, 3) RGB, labels uint8 (N, H, W) class ids with 255 = ignore
(materials.NO_LABEL). The loss is cross entropy weighted by median frequency balancing, as
SegNet's authors trained it; the paper's optimizer is SGD with lr 0.1 and momentum 0.9.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from friction_walk.errors import FrictionWalkError
from friction_walk.materials import NO_LABEL, load_materials
from friction_walk.perception.segnet import SegNet, images_to_tensor, predict_logits

if TYPE_CHECKING:
    from friction_walk.perception.traversability import TraversabilityReport


class TrainingError(FrictionWalkError):
    """Training or evaluation data, or a training option, is unusable."""


@dataclass(frozen=True)
class TrainConfig:
    iterations: int = 1000
    batch_size: int = 5  # the paper's (the most its 4 GB GPU held)
    optimizer: str = "sgd"  # "sgd" (paper) or "adam"
    lr: float = 0.1  # paper, with SGD; Adam wants ~1e-3
    momentum: float = 0.9  # paper (SGD only)
    weight_decay: float = 5e-4  # SegNet's
    class_balancing: bool = True  # median frequency balancing
    seed: int = 0
    device: str = "cpu"
    progress: bool = True  # tqdm bar with loss and batch accuracy

    def __post_init__(self) -> None:
        if self.iterations < 1 or self.batch_size < 1:
            raise TrainingError(f"iterations and batch_size must be >= 1, got {self.iterations}, {self.batch_size}")
        if self.optimizer not in ("sgd", "adam"):
            raise TrainingError(f"optimizer must be 'sgd' or 'adam', got {self.optimizer!r}")
        if not self.lr > 0 or self.weight_decay < 0 or not 0 <= self.momentum < 1:
            raise TrainingError("need lr > 0, weight_decay >= 0 and momentum in [0, 1)")


@dataclass
class TrainHistory:
    """Per-iteration loss and pixel accuracy of the training batch, and what produced them."""

    losses: list[float] = field(default_factory=list)
    accuracies: list[float] = field(default_factory=list)
    class_weights: list[float] = field(default_factory=list)
    seconds: float = 0.0
    config: dict = field(default_factory=dict)

    @property
    def iterations(self) -> int:
        return len(self.losses)


def check_dataset(images: np.ndarray, labels: np.ndarray, n_classes: int) -> None:
    """TrainingError naming the problem if images/labels do not fit together or hold bad ids."""
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise TrainingError(f"images must be uint8 (N, H, W, 3), got {images.dtype} {images.shape}")
    if labels.dtype != np.uint8 or labels.shape != images.shape[:3]:
        raise TrainingError(f"labels must be uint8 {images.shape[:3]} (one id per pixel), got {labels.dtype} "
                            f"{labels.shape}")
    if images.shape[0] == 0:
        raise TrainingError("the dataset is empty")
    ids = np.unique(labels)
    bad = ids[(ids >= n_classes) & (ids != NO_LABEL)]
    if bad.size:
        raise TrainingError(f"labels hold ids {bad.tolist()} but the model has {n_classes} classes "
                            f"(0..{n_classes - 1}, {NO_LABEL} = ignore)")


def median_frequency_weights(labels: np.ndarray, n_classes: int) -> np.ndarray:
    """SegNet's class weights: median(freq) / freq(c), freq(c) = pixels of c / pixels of the images
    where c appears. Rare classes weigh more; classes absent from the labels get 0 (never used)."""
    labels = np.asarray(labels)
    flat = labels.reshape(labels.shape[0], -1)
    counts = np.stack([np.bincount(row[row != NO_LABEL], minlength=n_classes)[:n_classes] for row in flat])
    pixels = (flat != NO_LABEL).sum(axis=1)
    present = counts > 0
    seen = (pixels[:, None] * present).sum(axis=0)
    freq = np.where(seen > 0, counts.sum(axis=0) / np.maximum(seen, 1), 0.0)
    if not (freq > 0).any():
        raise TrainingError("no labelled pixel in the dataset (all 255)")
    med = np.median(freq[freq > 0])
    return np.where(freq > 0, med / np.where(freq > 0, freq, 1.0), 0.0)


def train_segnet(model: SegNet, images: np.ndarray, labels: np.ndarray, config: TrainConfig = TrainConfig()
                 ) -> TrainHistory:
    """Train ``model`` in place with the paper's plain recipe (constant rate, no augmentation) on
    shuffled mini-batches (an epoch is one pass in random order). Deterministic for a given model
    state, data and config.seed. The one training loop is ``trainer.train_resumable``; this is it
    without checkpoints, schedules or flips."""
    from friction_walk.perception.trainer import RunConfig, train_resumable  # trainer builds on this module

    return train_resumable(model, images, labels, config, RunConfig(flip=False))


# ------------------------------------------------------------------------------------------------
# evaluation


@dataclass(frozen=True)
class SegmentationMetrics:
    """The paper's figures (global accuracy 0.7929, class-average accuracy 0.4776 on its test set)
    plus IoU. Per-class values are None for classes absent from the ground truth."""

    class_names: tuple[str, ...]
    confusion: np.ndarray  # (K, K) int64, rows = true class, columns = predicted
    pixel_accuracy: float  # "global accuracy": correct / labelled pixels
    class_accuracy: tuple[float | None, ...]  # recall per class
    class_iou: tuple[float | None, ...]
    mean_class_accuracy: float  # "class-average accuracy", over classes present
    mean_iou: float
    # what the planner reads (perception/traversability.py), when evaluate_segnet was given an η
    traversability: TraversabilityReport | None = None

    @property
    def n_pixels(self) -> int:
        return int(self.confusion.sum())

    def to_dict(self) -> dict:
        return {"class_names": list(self.class_names), "n_pixels": self.n_pixels,
                "pixel_accuracy": self.pixel_accuracy, "mean_class_accuracy": self.mean_class_accuracy,
                "mean_iou": self.mean_iou,
                "per_class": {n: {"accuracy": a, "iou": i, "pixels": int(c)} for n, a, i, c in
                              zip(self.class_names, self.class_accuracy, self.class_iou, self.confusion.sum(1))},
                "confusion": self.confusion.tolist(),
                **({"traversability": self.traversability.to_dict()} if self.traversability is not None else {})}

    def write_json(self, path: str | Path, extra: dict | None = None) -> Path:
        """Write to_dict() (plus ``extra``, e.g. the model's checksum) as JSON."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({**self.to_dict(), **(extra or {})}, indent=2) + "\n")
        return path


def confusion_matrix(pred: np.ndarray, truth: np.ndarray, n_classes: int) -> np.ndarray:
    """(K, K) counts of (true, predicted) over pixels whose truth is not 255."""
    pred, truth = np.asarray(pred).ravel(), np.asarray(truth).ravel()
    if pred.shape != truth.shape:
        raise TrainingError(f"predictions and labels differ in size: {pred.size} vs {truth.size}")
    keep = truth != NO_LABEL
    t, p = truth[keep].astype(np.int64), pred[keep].astype(np.int64)
    if t.size and (t.max() >= n_classes or p.max() >= n_classes or p.min() < 0):
        raise TrainingError(f"class ids outside 0..{n_classes - 1} in labels or predictions")
    return np.bincount(t * n_classes + p, minlength=n_classes * n_classes).reshape(n_classes, n_classes)


def metrics_from_confusion(confusion: np.ndarray, class_names: list[str] | tuple[str, ...]) -> SegmentationMetrics:
    conf = np.asarray(confusion, np.int64)
    if conf.ndim != 2 or conf.shape[0] != conf.shape[1] or conf.shape[0] != len(class_names):
        raise TrainingError(f"confusion {conf.shape} does not fit {len(class_names)} class names")
    if conf.sum() == 0:
        raise TrainingError("no labelled pixel to evaluate on (all 255)")
    tp = np.diag(conf).astype(np.float64)
    truth, predicted = conf.sum(1).astype(np.float64), conf.sum(0).astype(np.float64)
    present = truth > 0
    acc = np.where(present, tp / np.maximum(truth, 1), np.nan)
    iou = np.where(present, tp / np.maximum(truth + predicted - tp, 1), np.nan)

    def plain(v):
        return tuple(None if np.isnan(x) else float(x) for x in v)

    return SegmentationMetrics(class_names=tuple(class_names), confusion=conf,
                               pixel_accuracy=float(tp.sum() / conf.sum()), class_accuracy=plain(acc),
                               class_iou=plain(iou), mean_class_accuracy=float(np.nanmean(acc)),
                               mean_iou=float(np.nanmean(iou)))


def evaluate_segnet(model: SegNet, images: np.ndarray, labels: np.ndarray,
                    class_names: list[str] | tuple[str, ...] | None = None, batch_size: int = 4, device: str = "cpu",
                    bf16: bool = False, flip_average: bool = True,
                    traversability_eta: float | None = None) -> SegmentationMetrics:
    """Most-likely-class metrics of ``model`` on a labelled set (pixels labelled 255 skipped).
    ``class_names`` default: the materials table's, for a model with as many classes.
    ``traversability_eta``: also what the planner would read at that η (``metrics.traversability``;
    needs the materials table's classes)."""
    n_classes = model.config.n_classes
    check_dataset(images, labels, n_classes)
    if class_names is None:
        names = load_materials().names
        class_names = names if len(names) == n_classes else [f"class_{i}" for i in range(n_classes)]
    if len(class_names) != n_classes:
        raise TrainingError(f"{len(class_names)} class names for a {n_classes}-class model")
    model.to(device)
    conf = np.zeros((n_classes, n_classes), np.int64)
    tally = None
    if traversability_eta is not None:
        from friction_walk.perception.traversability import TraversabilityTally

        tally = TraversabilityTally(traversability_eta)
        if len(tally.materials) != n_classes:
            raise TrainingError(f"a {n_classes}-class model has no friction table (the materials have "
                                f"{len(tally.materials)} classes)")
    for i in range(0, images.shape[0], batch_size):
        logits = predict_logits(model, images_to_tensor(images[i:i + batch_size], device), bf16=bf16,
                                flip_average=flip_average)
        pred = logits.argmax(1).cpu().numpy()
        conf += confusion_matrix(pred, labels[i:i + batch_size], n_classes)
        if tally is not None:
            probs = torch.softmax(logits.float(), dim=1).permute(0, 2, 3, 1).cpu().numpy()
            tally.add(probs, labels[i:i + batch_size])
    metrics = metrics_from_confusion(conf, class_names)
    return metrics if tally is None else replace(metrics, traversability=tally.report())
