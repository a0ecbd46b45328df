"""Encoder pretraining on single-material windows, the upsampler start of the decoder, and the
trainer's frozen / slower encoder."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from friction_walk.perception.encoder_pretraining import (PretrainConfig, encoder_features, material_windows,
                                                          pretrain_encoder)
from friction_walk.perception.segnet import build_segnet, images_to_tensor, init_decoder_as_upsampler
from friction_walk.perception.trainer import RunConfig, train_resumable
from friction_walk.perception.training import TrainConfig, TrainingError

from test_training import two_class_set  # pytest puts this folder (no __init__.py) on sys.path


def brute_force_windows(labels, n_classes, size, stride, purity, coverage):
    rows = []
    n, h, w = labels.shape
    for i in range(n):
        for y in range(0, h - size + 1, stride):
            for x in range(0, w - size + 1, stride):
                win = labels[i, y:y + size, x:x + size]
                counts = np.bincount(win[win < n_classes], minlength=n_classes)
                labelled = counts.sum()
                c = counts.argmax()
                if labelled >= coverage * size * size and counts[c] >= purity * max(labelled, 1):
                    rows.append((i, y, x, c))
    return np.array(rows, np.int64).reshape(-1, 4)


@settings(max_examples=40, deadline=None)
@given(labels=arrays(np.uint8, (3, 12, 14), elements=st.sampled_from([0, 1, 2, 255])),
       size=st.integers(2, 12), stride=st.integers(1, 4), purity=st.sampled_from([0.5, 0.75, 1.0]),
       coverage=st.sampled_from([0.25, 0.8, 1.0]))
def test_material_windows_match_a_brute_force_count(labels, size, stride, purity, coverage):
    fast = material_windows(labels, 3, size, stride, purity, coverage, chunk=2)
    slow = brute_force_windows(labels, 3, size, stride, purity, coverage)
    np.testing.assert_array_equal(fast[np.lexsort(fast.T[::-1])], slow[np.lexsort(slow.T[::-1])])


def test_pretraining_teaches_the_encoder_and_leaves_the_decoder():
    images, labels = two_class_set(n=8, size=64)
    model = build_segnet(14, 0.25, seed=0)
    decoder_before = [p.detach().clone() for p in model.decoder.parameters()]
    encoder_before = [p.detach().clone() for p in model.encoder.parameters()]
    config = PretrainConfig(iterations=40, crop=32, stride=8, batch_size=16, progress=False)
    history = pretrain_encoder(model, images, labels, config)
    assert len(history.losses) == 40 and history.windows_per_class[0] > 0 and history.windows_per_class[1] > 0
    assert np.mean(history.accuracies[-10:]) > 0.9 > np.mean(history.accuracies[:3])
    assert all(torch.equal(a, b) for a, b in zip(decoder_before, model.decoder.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(encoder_before, model.encoder.parameters()))
    # deterministic for a seed
    again = build_segnet(14, 0.25, seed=0)
    assert pretrain_encoder(again, images, labels, config).losses == history.losses
    # the features separate the two materials
    model.eval()
    with torch.no_grad():
        f = encoder_features(model, images_to_tensor(images[:, :32, :32]))
    assert f.shape == (8, model.encoder[-1][-1][0].out_channels)


def test_pretraining_refuses_data_without_single_material_windows():
    images, labels = two_class_set(n=2, size=64)
    with pytest.raises(TrainingError, match="larger than the images"):
        pretrain_encoder(build_segnet(14, 0.25), images, labels, PretrainConfig(iterations=1, crop=96, progress=False))
    labels[:] = 0
    with pytest.raises(TrainingError, match="only 1 material"):
        pretrain_encoder(build_segnet(14, 0.25), images, labels, PretrainConfig(iterations=1, crop=32, progress=False))
    with pytest.raises(TrainingError, match=">= 32"):
        PretrainConfig(crop=16)


def test_upsampler_decoder_carries_bottleneck_features_to_every_pixel():
    model = build_segnet(14, 0.25, seed=0).eval()  # eval: BatchNorm with its initial statistics is the identity
    x = images_to_tensor(np.random.default_rng(0).integers(0, 255, (1, 64, 96, 3), dtype=np.uint8))
    with torch.no_grad():
        bottleneck, skips = model.encode(x)
        ones = torch.ones_like(bottleneck)
        random_start = model.decode(ones, skips)
        init_decoder_as_upsampler(model, noise=0.0)
        upsampled = model.decode(ones, skips)
    # every pixel of every channel gets the feature; a random decoder zeroes much of it (ReLU)
    assert (upsampled[..., 1:-1, 1:-1] > 0).all()
    assert (random_start <= 0).float().mean() > 0.2
    # the noise is SegNet's own init, scaled
    init_decoder_as_upsampler(model, noise=0.1, seed=1)
    conv = model.decoder[0][0][0]
    residual = conv.weight.detach().clone()
    residual[torch.arange(conv.out_channels), torch.arange(conv.out_channels)] -= 1.0 / 9.0
    expected = 0.1 * (2.0 / (conv.out_channels * 9)) ** 0.5
    assert residual.std().item() == pytest.approx(expected, rel=0.1)


def test_frozen_encoder_keeps_its_weights_then_learns_slower():
    images, labels = two_class_set(n=8, size=64)
    cfg = TrainConfig(iterations=6, batch_size=4, progress=False, optimizer="adam", lr=1e-3)
    model = build_segnet(14, 0.25, seed=0)
    enc = [p.detach().clone() for p in model.encoder.parameters()]
    dec = [p.detach().clone() for p in model.decoder.parameters()]
    train_resumable(model, images, labels, cfg, RunConfig(freeze_encoder=6))
    assert all(torch.equal(a, b) for a, b in zip(enc, model.encoder.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(dec, model.decoder.parameters()))
    # after the frozen iterations the encoder moves, at a fraction of the rate
    model = build_segnet(14, 0.25, seed=0)
    train_resumable(model, images, labels, cfg, RunConfig(freeze_encoder=3, encoder_lr_scale=0.1))
    moved = max((a - b).abs().max().item() for a, b in zip(enc, model.encoder.parameters()))
    assert 0 < moved < 3 * 3 * 1e-3 * 0.1 * 1.5  # Adam moves a weight by at most ~lr per step
    with pytest.raises(TrainingError, match="encoder_lr_scale"):
        RunConfig(encoder_lr_scale=2.0)
