"""Training on a tiny two-class set lowers the loss, deterministically; median frequency weights;
evaluation metrics (global / class-average accuracy, IoU) and their JSON."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from friction_walk.materials import load_materials
from friction_walk.perception.segnet import build_segnet, predict_probabilities
from friction_walk.perception.training import (SegmentationMetrics, TrainConfig, TrainingError, confusion_matrix,
                                               evaluate_segnet, median_frequency_weights, metrics_from_confusion,
                                               train_segnet)

NAMES = load_materials().names
ASPHALT, GRASS = 0, 1


def two_class_set(n: int = 8, size: int = 64, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Noisy red 'asphalt' and green 'grass' split by a random line; a strip of 255 (unlabelled)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:size, :size]
    images = np.empty((n, size, size, 3), np.uint8)
    labels = np.empty((n, size, size), np.uint8)
    for i in range(n):
        a, b = rng.uniform(-1, 1, 2)
        side = a * (xx - size / 2) + b * (yy - size / 2) > rng.uniform(-0.3, 0.3) * size
        rgb = np.where(side[..., None], [200, 60, 50], [40, 170, 60]) + rng.integers(0, 40, (size, size, 3))
        images[i] = np.clip(rgb, 0, 255)
        labels[i] = np.where(side, ASPHALT, GRASS)
        labels[i, :2] = 255
    return images, labels


FAST = TrainConfig(iterations=60, batch_size=4, progress=False)  # the paper's SGD, lr 0.1, momentum 0.9


@pytest.fixture(scope="module")
def data():
    return two_class_set()


@pytest.fixture(scope="module")
def trained(data):
    model = build_segnet(14, 0.25, seed=0)
    history = train_segnet(model, *data, FAST)
    return model, history


def test_training_reduces_the_loss(trained):
    _, history = trained
    assert history.iterations == 60 and len(history.accuracies) == 60
    assert all(np.isfinite(history.losses))
    first, last = np.mean(history.losses[:5]), np.mean(history.losses[-5:])
    assert last < 0.2 * first
    assert np.mean(history.accuracies[-5:]) > 0.9


def test_trained_model_segments_the_set_in_fp32_and_bf16(trained, data):
    model, _ = trained
    images, labels = data
    metrics = evaluate_segnet(model, images, labels)
    assert metrics.class_names == tuple(NAMES)
    assert metrics.pixel_accuracy > 0.9 and metrics.mean_class_accuracy > 0.9
    assert metrics.class_accuracy[2] is None  # rock never appears in the truth
    bf16 = evaluate_segnet(model, images, labels, NAMES, bf16=True)
    assert abs(bf16.pixel_accuracy - metrics.pixel_accuracy) < 0.01
    p32, p16 = predict_probabilities(model, images[0]), predict_probabilities(model, images[0], bf16=True)
    # bf16 moves probabilities by ~1e-4 on average, but up to ~0.3 on a few class-boundary pixels
    assert (p32.argmax(-1) == p16.argmax(-1)).mean() > 0.99
    assert np.abs(p32 - p16).mean() < 0.005


def test_training_is_deterministic_for_a_seed(data):
    cfg = TrainConfig(iterations=4, batch_size=4, progress=False, seed=7)
    runs = [train_segnet(build_segnet(14, 0.25, seed=3), *data, cfg).losses for _ in range(2)]
    assert runs[0] == runs[1]
    other = train_segnet(build_segnet(14, 0.25, seed=3), *data, replace(cfg, seed=8))
    assert other.losses != runs[0]  # another batch order


def test_adam_also_trains(data):
    cfg = TrainConfig(iterations=8, batch_size=4, optimizer="adam", lr=1e-3, progress=False, class_balancing=False)
    history = train_segnet(build_segnet(14, 0.25, seed=0), *data, cfg)
    assert np.mean(history.losses[-3:]) < np.mean(history.losses[:3])
    assert history.class_weights == [1.0] * 14


def test_median_frequency_weights():
    labels = np.full((3, 4, 10), 255, np.uint8)
    labels[0, :, :8], labels[0, :, 8:] = 0, 1  # image 0: class 0 80 %, class 1 20 %
    labels[1, :, :5], labels[1, :, 5:] = 0, 2  # image 1: class 0 50 %, class 2 50 %
    labels[2, :2] = 2  # image 2: half unlabelled, class 2 on all labelled pixels
    w = median_frequency_weights(labels, 4)
    freq = np.array([(32 + 20) / 80, 8 / 40, (20 + 20) / 60])  # pixels / labelled pixels of images with c
    np.testing.assert_allclose(w[:3], np.median(freq) / freq)
    assert w[3] == 0.0  # absent: never weighs anything
    assert w[1] > w[0]  # the rare class counts more


def test_bad_data_and_options_are_refused(data):
    images, labels = data
    model = build_segnet(14, 0.25)
    with pytest.raises(TrainingError, match="labels must be uint8"):
        train_segnet(model, images, labels[:, :10], FAST)
    bad = labels.copy()
    bad[0, 5, 5] = 20
    with pytest.raises(TrainingError, match=r"ids \[20\]"):
        train_segnet(model, images, bad, FAST)
    with pytest.raises(TrainingError, match="optimizer"):
        TrainConfig(optimizer="rmsprop")
    with pytest.raises(TrainingError, match="all 255"):
        median_frequency_weights(np.full((1, 4, 4), 255, np.uint8), 14)


# ------------------------------------------------------------------------------------------------
# metrics


def test_metrics_from_a_known_confusion(tmp_path):
    truth = np.array([[0, 0, 0, 1], [1, 1, 255, 3]], np.uint8)
    pred = np.array([[0, 0, 1, 1], [1, 0, 2, 3]], np.uint8)
    conf = confusion_matrix(pred, truth, 4)
    assert conf.sum() == 7 and conf[0, 0] == 2 and conf[0, 1] == 1 and conf[1, 0] == 1 and conf[1, 1] == 2
    m = metrics_from_confusion(conf, ["a", "b", "c", "d"])
    assert m.pixel_accuracy == pytest.approx(5 / 7)
    assert m.class_accuracy == (pytest.approx(2 / 3), pytest.approx(2 / 3), None, 1.0)
    assert m.mean_class_accuracy == pytest.approx((2 / 3 + 2 / 3 + 1) / 3)
    assert m.class_iou[0] == pytest.approx(2 / 4) and m.class_iou[3] == 1.0
    assert m.mean_iou == pytest.approx((0.5 + 0.5 + 1) / 3)
    path = m.write_json(tmp_path / "eval.json", extra={"model_sha256": "abc"})
    back = json.loads(path.read_text())
    assert back["pixel_accuracy"] == pytest.approx(5 / 7) and back["model_sha256"] == "abc"
    assert back["per_class"]["c"] == {"accuracy": None, "iou": None, "pixels": 0}
    assert back["confusion"] == conf.tolist()
    assert isinstance(m, SegmentationMetrics) and m.n_pixels == 7


def test_random_crops_train_and_bad_crops_are_refused(data):
    from friction_walk.perception.trainer import RunConfig, train_resumable

    images, labels = data
    cfg = TrainConfig(iterations=40, batch_size=4, progress=False)
    model = build_segnet(14, 0.25, seed=0)
    history = train_resumable(model, images, labels, cfg, RunConfig(crop=(32, 48)))
    assert np.mean(history.losses[-5:]) < 0.5 * np.mean(history.losses[:5])
    assert evaluate_segnet(model, images, labels).pixel_accuracy > 0.8  # crops generalize to whole images
    with pytest.raises(TrainingError, match="larger than the images"):
        train_resumable(model, images, labels, cfg, RunConfig(crop=(96, 32)))
    with pytest.raises(TrainingError, match="too small"):
        RunConfig(crop=(16, 64))


def test_zoomed_crops_show_the_region_their_zoom_says():
    """A zoom of 2 shows a region half the crop's size, 0.5 one twice it (area-averaged), labels
    resampled nearest (no label a pixel does not have); a zoom too small for the image is raised."""
    from friction_walk.perception.trainer import zoomed_crops

    h, w = 64, 96
    yy, xx = np.mgrid[:h, :w]
    images = np.repeat(np.stack([xx * 2, yy * 3, np.zeros_like(xx)], -1)[None].astype(np.uint8), 3, 0)
    labels = np.repeat(((xx // 8 + yy // 8) % 2).astype(np.uint8)[None], 3, 0)
    labels[:, :, :4] = 255
    rng = np.random.default_rng(0)
    for zoom in (0.5, 1.0, 2.0):
        xb, yb = zoomed_crops(images, labels, np.array([0, 1, 2]), (32, 24), (zoom, zoom), rng)
        assert xb.shape == (3, 24, 32, 3) and yb.shape == (3, 24, 32)
        span = (xb[:, 0, -1, 0].astype(int) - xb[:, 0, 0, 0]) / 2.0  # columns covered (red = 2 x column)
        np.testing.assert_allclose(span, 31 / zoom, atol=2.5)
        assert set(np.unique(yb)) <= {0, 1, 255}
    xb, _ = zoomed_crops(images, labels, np.array([0]), (64, 48), (0.25, 0.25), rng)  # 256 px would not fit
    span = (int(xb[0, 0, -1, 0]) - int(xb[0, 0, 0, 0])) / 2.0
    assert abs(span - (64 / 0.75 - 1)) <= 2.5  # the zoom was raised to 48 / 64: the full height, 85 px wide


def test_zoomed_training_runs_is_deterministic_and_refuses_bad_ranges(data):
    from friction_walk.perception.trainer import RunConfig, train_resumable

    images, labels = data
    cfg = TrainConfig(iterations=30, batch_size=4, progress=False)
    runs = []
    for _ in range(2):
        model = build_segnet(14, 0.25, seed=0)
        runs.append(train_resumable(model, images, labels, cfg, RunConfig(crop=(32, 32), scale=(0.7, 1.5))).losses)
    assert runs[0] == runs[1]
    assert np.mean(runs[0][-5:]) < np.mean(runs[0][:5])
    with pytest.raises(TrainingError, match="needs crop"):
        RunConfig(scale=(0.5, 2.0))
    with pytest.raises(TrainingError, match="0 < min <= max"):
        RunConfig(crop=(32, 32), scale=(2.0, 0.5))


def test_the_zero_friction_loss_is_the_cross_entropy_of_the_zero_mass(rng=np.random.default_rng(5)):
    """Against a softmax written out: -log Σ_zero p where the label is zero-friction, -log(1 - Σ_zero p)
    elsewhere, unlabelled pixels left out; finite where a plain softmax would underflow."""
    import torch

    from friction_walk.perception.trainer import zero_friction_loss

    zero = torch.tensor([not m.traversable for m in load_materials()])
    logits = torch.tensor(rng.normal(0, 3, (2, 14, 5, 4)), dtype=torch.float64)
    labels = torch.tensor(rng.integers(0, 14, (2, 5, 4)))
    labels[0, 0, :] = 255
    p = torch.softmax(logits, dim=1).numpy()
    p0 = p[:, zero.numpy()].sum(axis=1)
    lab = labels.numpy()
    valid = lab != 255
    is_zero = zero.numpy()[np.where(valid, lab, 0)]
    expected = -np.where(is_zero, np.log(p0), np.log1p(-p0))[valid].mean()
    assert zero_friction_loss(logits, labels, zero).item() == pytest.approx(expected, rel=1e-9)
    extreme = torch.zeros((1, 14, 1, 1), dtype=torch.float32)
    extreme[0, int(np.flatnonzero(~zero.numpy())[0])] = 200.0  # sure of a traversable class ...
    label = torch.tensor([[[int(np.flatnonzero(zero.numpy())[0])]]])  # ... on a zero-friction pixel
    assert torch.isfinite(zero_friction_loss(extreme, label, zero))
    assert zero_friction_loss(extreme, torch.full((1, 1, 1), 255), zero).item() == 0.0


def test_training_with_the_zero_friction_term_runs_and_needs_its_classes(data):
    from friction_walk.perception.trainer import RunConfig, train_resumable

    zero = tuple(i for i, m in enumerate(load_materials()) if not m.traversable)
    model = build_segnet(14, 0.25, seed=0)
    losses = train_resumable(model, *data, TrainConfig(iterations=30, batch_size=4, progress=False),
                             RunConfig(zero_weight=1.0, zero_classes=zero)).losses
    assert all(np.isfinite(losses)) and np.mean(losses[-5:]) < np.mean(losses[:5])
    with pytest.raises(TrainingError, match="zero_weight"):
        RunConfig(zero_weight=1.0)
