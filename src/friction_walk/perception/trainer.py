"""SegNet's training loop, resumable: periodic checkpoints hold everything needed to continue
bit-for-bit (weights, optimizer momentum, iteration, the batch order still to come, numpy and torch
RNG states); a learning-rate schedule, flip and crop augmentation. ``training.train_segnet`` is
this loop with the paper's plain recipe; the pieces it shares (TrainConfig, the dataset check,
median frequency weights) live in ``training``.

A checkpoint is a valid SegNet model file (``segnet.load_checkpoint`` reads it) with one more key,
``train_state``, made of tensors and plain values only, so ``torch.load(weights_only=True)``
reads it: resuming never unpickles code.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from friction_walk.materials import NO_LABEL
from friction_walk.perception.segnet import SegNet, images_to_tensor, save_checkpoint
from friction_walk.perception.training import (TrainConfig, TrainHistory, TrainingError, check_dataset,
                                               median_frequency_weights)

TRAIN_STATE_VERSION = 1
SCHEDULES = ("constant", "poly")


@dataclass(frozen=True)
class RunConfig:
    """What the paper's TrainConfig does not cover: schedule, augmentation, checkpoints."""

    schedule: str = "constant"  # "constant" (the paper) or "poly": lr (1 - t/T)^0.9 (DeepLab, SegNet ports)
    warmup: int = 0  # iterations of linear warm-up from lr/10 (stabilizes lr 0.1 at the start)
    flip: bool = True  # random horizontal flips (a mirrored floor is still the same material)
    bf16: bool = False  # bfloat16 autocast + channels_last: ~3x faster on CPUs with AMX; weights stay fp32
    crop: tuple[int, int] | None = None  # (width, height) random crops: more distinct images per FLOP
    # (min, max) random zoom of each crop (log-uniform; > 1 = closer): a material seen nearer or
    # farther than the training views still looks like itself (a robot's head camera looks at the
    # floor a metre away, the synthetic views from metres off)
    scale: tuple[float, float] | None = None
    # weight of the zero-friction term: the binary cross-entropy of the probability mass a pixel
    # puts on the ``zero_classes`` (the point masses at μ = 0) against whether its label is one.
    # The planner acts on that mass (a sole whose mixture holds >= 1 - η of it reads Q = 0), and
    # the 14-class loss spreads a pixel's doubt over look-alikes without caring which side of
    # that line they fall; a proper scoring rule for the one event that matters keeps the mass
    # calibrated and sharpens it. 0: the plain class loss (the paper's)
    zero_weight: float = 0.0
    zero_classes: tuple[int, ...] = ()
    freeze_encoder: int = 0  # iterations at the start with the encoder's weights fixed (a pretrained encoder)
    encoder_lr_scale: float = 1.0  # the encoder's learning rate relative to the decoder's afterwards
    checkpoint: Path | None = None  # periodic training checkpoint (written atomically)
    checkpoint_every: int = 500  # iterations
    class_names: tuple[str, ...] = ()
    input_size: tuple[int, int] = (0, 0)  # (H, W) recorded in the checkpoint
    metadata: dict = field(default_factory=dict)  # plain values stored with the model (dataset, command)

    def __post_init__(self) -> None:
        if self.schedule not in SCHEDULES:
            raise TrainingError(f"schedule must be one of {', '.join(SCHEDULES)}, got {self.schedule!r}")
        if self.warmup < 0 or self.checkpoint_every < 1:
            raise TrainingError("warmup must be >= 0 and checkpoint_every >= 1")
        if self.freeze_encoder < 0 or not 0.0 <= self.encoder_lr_scale <= 1.0:
            raise TrainingError("freeze_encoder must be >= 0 and encoder_lr_scale in [0, 1]")
        if self.crop is not None and min(self.crop) < 32:
            raise TrainingError(f"crop {self.crop} is too small for SegNet (>= 32x32)")
        if self.zero_weight < 0 or (self.zero_weight > 0 and not self.zero_classes):
            raise TrainingError("zero_weight must be >= 0, and > 0 needs the zero-friction classes")
        if self.scale is not None:
            if self.crop is None:
                raise TrainingError("a zoom range (scale) needs crop: the zoomed region is cropped to that size")
            if not 0.0 < self.scale[0] <= self.scale[1]:
                raise TrainingError(f"scale must be (min, max) with 0 < min <= max, got {self.scale}")


def zoomed_crops(images: np.ndarray, labels: np.ndarray, batch: np.ndarray, crop: tuple[int, int],
                 scale: tuple[float, float], rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random ``crop``-sized (W, H) views of ``images[batch]`` zoomed by a log-uniform factor in
    ``scale``: a region of crop / zoom pixels, resized to the crop (area averaging when it
    shrinks, bilinear when it grows; labels nearest). A zoom too small for the image is raised
    to the smallest that fits."""
    cw, ch = crop
    h, w = images.shape[1:3]
    zoom = np.exp(rng.uniform(np.log(scale[0]), np.log(scale[1]), batch.size))
    zoom = np.maximum(zoom, max(cw / w, ch / h))
    xb = np.empty((batch.size, ch, cw, 3), images.dtype)
    yb = np.empty((batch.size, ch, cw), labels.dtype)
    for j, (i, z) in enumerate(zip(batch.tolist(), zoom.tolist())):
        rw, rh = min(w, max(1, round(cw / z))), min(h, max(1, round(ch / z)))
        y, x = int(rng.integers(0, h - rh + 1)), int(rng.integers(0, w - rw + 1))
        region, lab = images[i, y:y + rh, x:x + rw], labels[i, y:y + rh, x:x + rw]
        xb[j] = cv2.resize(region, (cw, ch), interpolation=cv2.INTER_AREA if z < 1.0 else cv2.INTER_LINEAR)
        yb[j] = cv2.resize(lab, (cw, ch), interpolation=cv2.INTER_NEAREST)
    return xb, yb


def learning_rate(config: TrainConfig, run: RunConfig, iteration: int) -> float:
    """The rate used at ``iteration`` (0-based) of ``config.iterations``."""
    lr = config.lr
    if run.schedule == "poly":
        lr *= (1.0 - iteration / config.iterations) ** 0.9
    if iteration < run.warmup:
        lr *= 0.1 + 0.9 * iteration / run.warmup
    return lr


def group_rates(config: TrainConfig, run: RunConfig, iteration: int) -> tuple[float, float]:
    """(encoder, decoder and classifier) learning rates at ``iteration``."""
    lr = learning_rate(config, run, iteration)
    return (0.0 if iteration < run.freeze_encoder else lr * run.encoder_lr_scale), lr


def _optimizer(model: SegNet, config: TrainConfig) -> torch.optim.Optimizer:
    """Two parameter groups, the encoder's first, so a pretrained encoder can learn slower."""
    groups = [{"params": list(model.encoder.parameters())},
              {"params": list(model.decoder.parameters()) + list(model.classifier.parameters())}]
    if config.optimizer == "sgd":
        return torch.optim.SGD(groups, lr=config.lr, momentum=config.momentum, weight_decay=config.weight_decay)
    return torch.optim.Adam(groups, lr=config.lr, weight_decay=config.weight_decay)


@dataclass
class _State:
    iteration: int
    order: np.ndarray  # sample indices still to come in this epoch
    rng: np.random.Generator
    history: TrainHistory


def _fingerprint(images: np.ndarray, labels: np.ndarray, weights: np.ndarray) -> dict:
    """Plain values identifying the training data, so a resume on other data is refused."""
    return {"n": int(images.shape[0]), "shape": list(images.shape[1:3]),
            "label_sum": int(labels.astype(np.int64).sum()), "class_weights": [float(w) for w in weights]}


#: What a checkpoint written before an option existed meant by its absence.
_RUN_RECORD_DEFAULTS = {"bf16": False, "crop": None, "freeze_encoder": 0, "encoder_lr_scale": 1.0, "scale": None,
                        "zero_weight": 0.0, "zero_classes": []}


def _run_record(run: RunConfig) -> dict:
    """The RunConfig options a resumed run must share with its checkpoint, as JSON values."""
    return {"schedule": run.schedule, "warmup": run.warmup, "flip": run.flip, "bf16": run.bf16,
            "crop": list(run.crop) if run.crop else None, "freeze_encoder": run.freeze_encoder,
            "encoder_lr_scale": run.encoder_lr_scale, "scale": list(run.scale) if run.scale else None,
            "zero_weight": run.zero_weight, "zero_classes": list(run.zero_classes)}


def save_train_checkpoint(path: Path, model: SegNet, opt: torch.optim.Optimizer, state: _State, config: TrainConfig,
                          run: RunConfig, fingerprint: dict) -> Path:
    """A model file (fp32) that also holds the training state."""
    path = Path(path)
    meta_training = {**run.metadata, "iterations_done": state.iteration, "checkpoint": True}
    save_checkpoint(path, model, run.class_names, run.input_size, meta_training, half=False)
    blob = torch.load(path, map_location="cpu", weights_only=True)
    blob["train_state"] = {
        "version": TRAIN_STATE_VERSION,
        "iteration": state.iteration,
        "order": torch.from_numpy(state.order.astype(np.int64)),
        "numpy_rng": json.dumps(state.rng.bit_generator.state),  # 128-bit ints: kept as JSON text
        "torch_rng": torch.get_rng_state(),
        "optimizer": opt.state_dict(),
        "config": json.dumps(asdict(config)),
        "run": json.dumps(_run_record(run)),
        "fingerprint": json.dumps(fingerprint),
        "history": {"losses": torch.tensor(state.history.losses, dtype=torch.float64),
                    "accuracies": torch.tensor(state.history.accuracies, dtype=torch.float64),
                    "seconds": float(state.history.seconds)},
    }
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)
    return path


def load_train_state(path: Path | str) -> dict:
    """The ``train_state`` of a checkpoint (safe loading); TrainingError if it has none."""
    path = Path(path)
    if not path.is_file():
        raise TrainingError(f"resume checkpoint {path} does not exist")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # corrupt file or one holding Python objects
        raise TrainingError(f"{path} is not a loadable training checkpoint ({type(exc).__name__})") from exc
    ts = blob.get("train_state") if isinstance(blob, dict) else None
    if not isinstance(ts, dict) or ts.get("version") != TRAIN_STATE_VERSION:
        raise TrainingError(f"{path} holds no training state (a shipped model cannot be resumed; resume from the "
                            f"--checkpoint file a training run writes)")
    ts["state_dict"] = blob["state_dict"]
    return ts


def _restore(path: Path, model: SegNet, opt: torch.optim.Optimizer, config: TrainConfig, run: RunConfig,
             fingerprint: dict) -> _State:
    ts = load_train_state(path)
    saved_cfg = json.loads(ts["config"])
    for key in ("batch_size", "optimizer", "lr", "momentum", "weight_decay", "class_balancing", "seed"):
        if saved_cfg[key] != getattr(config, key):
            raise TrainingError(f"{path} was trained with {key} = {saved_cfg[key]!r}, now {getattr(config, key)!r}; "
                                f"resume with the same options")
    saved_run = json.loads(ts["run"])
    for key, value in _run_record(run).items():
        if saved_run.get(key, _RUN_RECORD_DEFAULTS.get(key)) != value:
            raise TrainingError(f"{path} was trained with {key} = {saved_run.get(key)!r}, now {value!r}")
    if json.loads(ts["fingerprint"]) != fingerprint:
        raise TrainingError(f"{path} was trained on other data (size, labels or class weights differ); resume on "
                            f"the same dataset")
    if ts["iteration"] > config.iterations:
        raise TrainingError(f"{path} has already done {ts['iteration']} iterations, more than --iterations "
                            f"{config.iterations}")
    model.load_state_dict(ts["state_dict"])
    try:
        opt.load_state_dict(ts["optimizer"])
    except ValueError:
        raise TrainingError(f"{path} was written by an older trainer (one optimizer parameter group); it cannot "
                            f"be resumed, start the run again") from None
    rng = np.random.default_rng()
    rng.bit_generator.state = json.loads(ts["numpy_rng"])
    torch.set_rng_state(ts["torch_rng"])
    hist = ts["history"]
    history = TrainHistory(losses=hist["losses"].tolist(), accuracies=hist["accuracies"].tolist(),
                           seconds=float(hist["seconds"]))
    return _State(int(ts["iteration"]), ts["order"].numpy().astype(np.int64), rng, history)


def zero_friction_loss(logits: torch.Tensor, labels: torch.Tensor, zero: torch.Tensor) -> torch.Tensor:
    """Mean binary cross-entropy, over the labelled pixels, of P(zero-friction class) =
    Σ softmax over ``zero`` (a (K,) bool mask) against the label being one of them; computed from
    log-sum-exps (no softmax underflow). (N, K, H, W) logits, (N, H, W) labels (NO_LABEL: left out)."""
    valid = labels != NO_LABEL
    if not valid.any():
        return logits.sum() * 0.0
    total = torch.logsumexp(logits, dim=1)
    log_zero = torch.logsumexp(logits[:, zero], dim=1) - total
    log_rest = torch.logsumexp(logits[:, ~zero], dim=1) - total
    is_zero = zero[labels.clamp(0, zero.numel() - 1)]
    return -torch.where(is_zero, log_zero, log_rest)[valid].mean()


def train_resumable(model: SegNet, images: np.ndarray, labels: np.ndarray, config: TrainConfig = TrainConfig(),
                    run: RunConfig = RunConfig(), resume: Path | str | None = None,
                    on_checkpoint: Callable[[int, SegNet], dict | None] | None = None) -> TrainHistory:
    """Train ``model`` in place; with ``run.checkpoint`` write a checkpoint every
    ``run.checkpoint_every`` iterations and at the end. ``resume``: continue a checkpoint's run up
    to ``config.iterations`` (same data and options), giving the same weights as an uninterrupted
    run. ``on_checkpoint(iteration, model)`` may return plain values to show (e.g. val accuracy)."""
    n_classes = model.config.n_classes
    check_dataset(images, labels, n_classes)
    if run.crop is not None and (run.crop[0] > images.shape[2] or run.crop[1] > images.shape[1]):
        raise TrainingError(f"crop {run.crop[0]}x{run.crop[1]} is larger than the images "
                            f"({images.shape[2]}x{images.shape[1]})")
    device = torch.device(config.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise TrainingError("--device cuda asked for, but torch sees no CUDA device; use --device cpu")
    weights = (median_frequency_weights(labels, n_classes) if config.class_balancing else np.ones(n_classes))
    fingerprint = _fingerprint(images, labels, weights)
    memory_format = torch.channels_last if run.bf16 else torch.contiguous_format
    model.to(device, memory_format=memory_format).train()
    opt = _optimizer(model, config)
    if resume is not None:
        state = _restore(Path(resume), model, opt, config, run, fingerprint)
        model.to(device, memory_format=memory_format).train()
    else:
        torch.manual_seed(config.seed)
        state = _State(0, np.empty(0, np.int64), np.random.default_rng(config.seed), TrainHistory())
    state.history.class_weights = weights.tolist()
    state.history.config = asdict(config)
    w_t = torch.tensor(weights, dtype=torch.float32, device=device)
    zero_mask = torch.zeros(n_classes, dtype=torch.bool, device=device)
    zero_mask[list(run.zero_classes)] = True
    t0 = time.perf_counter() - state.history.seconds
    bar = tqdm(total=config.iterations, initial=state.iteration, desc="train", disable=not config.progress,
               dynamic_ncols=True)
    while state.iteration < config.iterations:
        if state.order.size < config.batch_size:
            state.order = np.concatenate([state.order, state.rng.permutation(images.shape[0])])
        batch, state.order = state.order[:config.batch_size], state.order[config.batch_size:]
        flips = state.rng.random(batch.size) < 0.5 if run.flip else np.zeros(batch.size, bool)
        if run.scale is not None:
            xb, yb = zoomed_crops(images, labels, batch, run.crop, run.scale, state.rng)
        elif run.crop is not None:
            cw, ch = run.crop
            ys = state.rng.integers(0, images.shape[1] - ch + 1, batch.size)
            xs = state.rng.integers(0, images.shape[2] - cw + 1, batch.size)
            xb = np.stack([images[i, y:y + ch, x:x + cw] for i, y, x in zip(batch, ys, xs)])
            yb = np.stack([labels[i, y:y + ch, x:x + cw] for i, y, x in zip(batch, ys, xs)])
        else:
            xb, yb = images[batch], labels[batch]
        if flips.any():
            xb, yb = xb.copy(), yb.copy()
            xb[flips], yb[flips] = xb[flips][:, :, ::-1], yb[flips][:, :, ::-1]
        rates = group_rates(config, run, state.iteration)
        for group, rate in zip(opt.param_groups, rates):
            group["lr"] = rate
        lr = rates[1]
        x = images_to_tensor(xb, device).contiguous(memory_format=memory_format)
        y = torch.from_numpy(yb.astype(np.int64)).to(device)
        with torch.autocast(device_type=device.type, dtype=torch.bfloat16, enabled=run.bf16):
            logits = model(x)
        logits = logits.float()
        loss = F.cross_entropy(logits, y, weight=w_t, ignore_index=NO_LABEL)
        if run.zero_weight > 0:
            loss = loss + run.zero_weight * zero_friction_loss(logits, y, zero_mask)
        if not torch.isfinite(loss):
            raise TrainingError(f"the loss diverged ({loss.item()}) at iteration {state.iteration}; lower the "
                                f"learning rate (now {lr:g}) or add --warmup")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        with torch.no_grad():
            valid = y != NO_LABEL
            acc = (logits.argmax(1)[valid] == y[valid]).float().mean().item() if valid.any() else float("nan")
        state.history.losses.append(float(loss.item()))
        state.history.accuracies.append(acc)
        state.iteration += 1
        k = min(50, len(state.history.losses))
        bar.set_postfix(loss=f"{np.mean(state.history.losses[-k:]):.3f}",
                        acc=f"{np.nanmean(state.history.accuracies[-k:]):.3f}", lr=f"{lr:.3g}")
        bar.update(1)
        done = state.iteration == config.iterations
        if run.checkpoint is not None and (state.iteration % run.checkpoint_every == 0 or done):
            state.history.seconds = time.perf_counter() - t0
            save_train_checkpoint(run.checkpoint, model, opt, state, config, run, fingerprint)
        if on_checkpoint is not None and (state.iteration % run.checkpoint_every == 0 or done):
            shown = on_checkpoint(state.iteration, model) or {}
            if shown and config.progress:
                bar.write(f"iteration {state.iteration}: " + ", ".join(
                    f"{k} {v:.4f}" if isinstance(v, float) else f"{k} {v}" for k, v in shown.items()))
            model.train()
    bar.close()
    state.history.seconds = time.perf_counter() - t0
    model.to(memory_format=torch.contiguous_format).eval()
    return state.history


def plain_history(history: TrainHistory, every: int = 50) -> dict:
    """A short JSON-friendly summary: mean loss and accuracy per block of ``every`` iterations."""
    n = history.iterations
    blocks = [(i, min(n, i + every)) for i in range(0, n, every)]
    return {"iterations": n, "seconds": round(history.seconds, 1),
            "loss": [round(float(np.mean(history.losses[a:b])), 4) for a, b in blocks],
            "accuracy": [round(float(np.nanmean(history.accuracies[a:b])), 4) for a, b in blocks],
            "every": every}
