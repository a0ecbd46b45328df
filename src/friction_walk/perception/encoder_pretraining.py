"""Encoder pretraining: SegNet's VGG16 encoder first learns to name the material of image crops.

The original SegNet never trained its encoder from scratch: it started from VGG16 weights trained
on ImageNet classification. Nothing is downloaded here, so the same start is made on the training
data itself: windows whose pixels are (almost) all one material become classification samples,
and the 13 encoder convs plus a throw-away linear head learn them (class-balanced, Adam, poly
schedule). Measured on the synthetic set (width 0.25, 160x120, doc/perception.md): trained from
scratch, SegNet's batch accuracy stalls near 0.6 even on 16 images, because the material has to
travel through the 1/32 bottleneck and five unpoolings before anything is learnt about it; with
the encoder pretrained (0.97 on crops) and the decoder started as an upsampler
(``segnet.init_decoder_as_upsampler``), validation accuracy passes 0.74 within 250 iterations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm import tqdm

from friction_walk.perception.segnet import SegNet, images_to_tensor
from friction_walk.perception.training import TrainHistory, TrainingError, check_dataset


@dataclass(frozen=True)
class PretrainConfig:
    iterations: int = 1500
    crop: int = 64  # [px] side of the square windows
    stride: int = 16  # [px] between candidate windows
    purity: float = 0.85  # the window's main material covers at least this share of its labelled pixels
    coverage: float = 0.8  # and at least this share of the window is labelled
    batch_size: int = 64
    lr: float = 1e-3  # Adam, poly decay to 0
    seed: int = 0
    bf16: bool = False
    device: str = "cpu"
    progress: bool = True

    def __post_init__(self) -> None:
        if self.iterations < 1 or self.batch_size < 1:
            raise TrainingError("pretraining iterations and batch size must be >= 1")
        if self.crop < 32 or self.stride < 1:
            raise TrainingError(f"pretraining crop must be >= 32 px (SegNet pools 5 times) and stride >= 1, got "
                                f"{self.crop}, {self.stride}")
        if not (0 < self.purity <= 1 and 0 < self.coverage <= 1) or not self.lr > 0:
            raise TrainingError("purity and coverage must lie in (0, 1] and lr must be > 0")


@dataclass
class PretrainHistory(TrainHistory):
    """TrainHistory of the crop classifier (accuracies per batch of crops), plus the windows found."""

    windows_per_class: list[int] = field(default_factory=list)

    def summary(self, last: int = 100) -> dict:
        """Plain values for a model's metadata."""
        return {"iterations": len(self.losses), "seconds": round(self.seconds, 1),
                "last_loss": round(float(np.mean(self.losses[-last:])), 4),
                "last_accuracy": round(float(np.mean(self.accuracies[-last:])), 4),
                "windows_per_class": self.windows_per_class}


def material_windows(labels: np.ndarray, n_classes: int, size: int, stride: int = 16, purity: float = 0.85,
                     coverage: float = 0.8, chunk: int = 256) -> np.ndarray:
    """Windows of ``size`` x ``size`` px (on a ``stride`` grid) that show one material: rows
    (image, y, x, class), where ``class`` covers >= ``purity`` of the window's labelled pixels and
    labelled pixels cover >= ``coverage`` of the window. Counted with integral images, chunk by chunk."""
    labels = np.asarray(labels)
    n, h, w = labels.shape
    if size > h or size > w:
        raise TrainingError(f"pretraining crop {size} px is larger than the images ({w}x{h})")
    ys, xs = np.arange(0, h - size + 1, stride), np.arange(0, w - size + 1, stride)
    rows = []
    for start in range(0, n, chunk):
        lab = labels[start:start + chunk]
        counts = np.empty((n_classes, lab.shape[0], ys.size, xs.size), np.int32)
        for c in range(n_classes):
            integral = np.zeros((lab.shape[0], h + 1, w + 1), np.int32)
            integral[:, 1:, 1:] = (lab == c).cumsum(1, dtype=np.int32).cumsum(2, dtype=np.int32)
            y0, x0 = ys[:, None], xs[None, :]
            counts[c] = (integral[:, y0 + size, x0 + size] - integral[:, y0, x0 + size]
                         - integral[:, y0 + size, x0] + integral[:, y0, x0])
        labelled = counts.sum(0)
        best = counts.argmax(0)
        top = np.take_along_axis(counts, best[None], 0)[0]
        keep = (labelled >= coverage * size * size) & (top >= purity * np.maximum(labelled, 1))
        i, a, b = np.nonzero(keep)
        rows.append(np.stack([i + start, ys[a], xs[b], best[i, a, b]], axis=1))
    return np.concatenate(rows).astype(np.int64) if rows else np.zeros((0, 4), np.int64)


def encoder_features(model: SegNet, x: torch.Tensor) -> torch.Tensor:
    """(N, C) global average of the encoder's bottleneck: what the pretraining head classifies."""
    bottleneck, _ = model.encode(x)
    return bottleneck.mean(dim=(2, 3))


def pretrain_encoder(model: SegNet, images: np.ndarray, labels: np.ndarray,
                     config: PretrainConfig = PretrainConfig()) -> PretrainHistory:
    """Train ``model.encoder`` in place to classify single-material windows of the training set
    (the decoder is untouched). Deterministic for a given model state, data and ``config.seed``."""
    n_classes = model.config.n_classes
    check_dataset(images, labels, n_classes)
    windows = material_windows(labels, n_classes, config.crop, config.stride, config.purity, config.coverage)
    per_class = np.bincount(windows[:, 3], minlength=n_classes) if windows.size else np.zeros(n_classes, np.int64)
    present = np.flatnonzero(per_class)
    if present.size < 2:
        raise TrainingError(f"only {present.size} material(s) fill a {config.crop} px window in the training data; "
                            f"pretraining needs two or more (lower --pretrain-crop)")
    by_class = {int(c): windows[windows[:, 3] == c] for c in present}
    device = torch.device(config.device)
    memory_format = torch.channels_last if config.bf16 else torch.contiguous_format
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        head = nn.Linear(model.encoder[-1][-1][0].out_channels, n_classes)
    model.to(device, memory_format=memory_format).train()
    head.to(device)
    params = list(model.encoder.parameters()) + list(head.parameters())
    opt = torch.optim.Adam(params, lr=config.lr)
    rng = np.random.default_rng(config.seed)
    history = PretrainHistory(windows_per_class=[int(c) for c in per_class])
    s = config.crop
    t0 = time.perf_counter()
    bar = tqdm(range(config.iterations), desc="pretrain encoder", disable=not config.progress, dynamic_ncols=True)
    for it in bar:
        for group in opt.param_groups:
            group["lr"] = config.lr * (1.0 - it / config.iterations) ** 0.9
        classes = present[rng.integers(0, present.size, config.batch_size)]
        picks = [by_class[int(c)][rng.integers(0, len(by_class[int(c)]))] for c in classes]
        xb = np.stack([images[i, y:y + s, x:x + s] for i, y, x, _ in picks])
        flips = rng.random(len(picks)) < 0.5
        xb[flips] = xb[flips][:, :, ::-1]
        x = images_to_tensor(xb, device).contiguous(memory_format=memory_format)
        y = torch.from_numpy(classes.astype(np.int64)).to(device)
        with torch.autocast(device_type=device.type, dtype=torch.bfloat16, enabled=config.bf16):
            logits = head(encoder_features(model, x))
        logits = logits.float()
        loss = F.cross_entropy(logits, y)
        if not torch.isfinite(loss):
            raise TrainingError(f"encoder pretraining diverged at iteration {it}; lower --pretrain-lr")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        history.losses.append(float(loss.item()))
        history.accuracies.append(float((logits.argmax(1) == y).float().mean().item()))
        k = min(50, len(history.losses))
        bar.set_postfix(loss=f"{np.mean(history.losses[-k:]):.3f}", acc=f"{np.mean(history.accuracies[-k:]):.3f}")
    bar.close()
    history.seconds = time.perf_counter() - t0
    model.to(memory_format=torch.contiguous_format)
    return history


__all__ = ["PretrainConfig", "PretrainHistory", "encoder_features", "material_windows", "pretrain_encoder"]
