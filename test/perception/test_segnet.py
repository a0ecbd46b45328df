"""SegNet: the paper's layer structure and size, pooling indices feeding the unpooling, any input
size, probabilities, and checkpoints that load with weights_only=True only."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch
from torch import nn

from friction_walk.materials import load_materials
from friction_walk.perception.segnet import (CheckpointError, SegNetError, build_segnet, count_parameters,
                                             images_to_tensor, inference_net, load_checkpoint, padded_size, predict_logits,
                                             predict_probabilities, save_checkpoint)

#: SegNet at width 1.0 with the 14 materials: VGG16's conv weights twice over (conv + BN, no conv
#: bias before BN), minus the decoder's last block mirrored into the 14-class classifier.
PAPER_PARAMETERS = 29_443_150
NAMES = load_materials().names


@pytest.fixture(scope="module")
def paper_net():
    return build_segnet(14, 1.0, seed=0)


@pytest.fixture(scope="module")
def small_net():
    return build_segnet(14, 0.25, seed=1).eval()


def test_width_one_is_the_papers_network(paper_net):
    enc, dec = paper_net.conv_layers()
    assert len(enc) == 13 and len(dec) == 13
    assert len([m for m in paper_net.modules() if isinstance(m, nn.Conv2d)]) == 26
    assert [len(b) for b in paper_net.encoder] == [2, 2, 3, 3, 3]  # VGG16's five blocks
    assert [c.out_channels for c in enc] == [64, 64, 128, 128, 256, 256, 256, 512, 512, 512, 512, 512, 512]
    # the decoder mirrors the encoder and ends in the classifier (conv1_1_D of the original SegNet)
    assert [c.out_channels for c in dec] == [512, 512, 512, 512, 512, 256, 256, 256, 128, 128, 64, 64, 14]
    assert all(c.kernel_size == (3, 3) for c in enc + dec)
    bns = [m for m in paper_net.modules() if isinstance(m, nn.BatchNorm2d)]
    assert len(bns) == 25  # every conv but the classifier has BN + ReLU
    assert count_parameters(paper_net) == PAPER_PARAMETERS  # ~29.4 M, the paper's "~29.5 M"


def test_widths_scale_channels():
    assert count_parameters(build_segnet(14, 0.5)) == 7_367_214
    assert count_parameters(build_segnet(14, 0.25)) == 1_845_022
    with pytest.raises(SegNetError, match="width"):
        build_segnet(14, 0.0)


def test_unpooling_uses_the_encoders_pooling_indices(small_net):
    pooled, unpooled = [], []
    h1 = small_net.pool.register_forward_hook(lambda m, i, o: pooled.append(o[1]))
    h2 = small_net.unpool.register_forward_hook(lambda m, i, o: unpooled.append((i[1], o)))
    try:
        with torch.inference_mode():
            small_net(torch.randn(1, 3, 64, 96))
    finally:
        h1.remove()
        h2.remove()
    assert small_net.pool.return_indices and len(pooled) == 5 and len(unpooled) == 5
    for idx, (used, out) in zip(reversed(pooled), unpooled):
        assert used is idx  # the same tensor, in mirrored order
        # max-unpooling writes only where the encoder's maxima were: 1 of each 2x2 window
        assert (out != 0).flatten(2).sum(-1).max() <= out[0, 0].numel() // 4


@pytest.mark.parametrize("hw", [(64, 64), (37, 50), (240, 320)])
def test_any_input_size_is_padded_and_cropped(small_net, hw):
    with torch.inference_mode():
        out = small_net(torch.randn(1, 3, *hw))
    assert out.shape == (1, 14, *hw)


def test_padded_sizes():
    assert padded_size(240, 320) == (256, 320)
    assert padded_size(360, 480) == (384, 480)
    assert padded_size(480, 640) == (480, 640)


def test_predict_probabilities_fp32_and_bf16(small_net, rng):
    rgb = rng.integers(0, 256, (45, 70, 3), dtype=np.uint8)
    p = predict_probabilities(small_net, rgb)
    assert p.shape == (45, 70, 14) and p.dtype == np.float32
    np.testing.assert_allclose(p.sum(-1), 1.0, atol=1e-5)
    pb = predict_probabilities(small_net, rgb, bf16=True)
    assert pb.shape == p.shape and pb.dtype == np.float32
    np.testing.assert_allclose(pb.sum(-1), 1.0, atol=1e-5)
    assert np.abs(pb - p).mean() < 0.01  # bf16 keeps 8 mantissa bits; see the trained-model test too
    with pytest.raises(SegNetError, match="uint8"):
        predict_probabilities(small_net, rgb.astype(np.float32))


def test_flip_average_is_the_mean_over_the_mirror_image(small_net, rng):
    rgb = rng.integers(0, 256, (40, 64, 3), dtype=np.uint8)
    x = images_to_tensor(rgb)
    one = predict_logits(small_net, x, flip_average=False)
    mirrored = predict_logits(small_net, x.flip(-1), flip_average=False).flip(-1)
    both = predict_logits(small_net, x)  # the default
    torch.testing.assert_close(both, 0.5 * (one + mirrored))
    assert not torch.allclose(one, mirrored)  # a random net is not mirror symmetric: the average matters
    # averaged over the mirror, the prediction of a mirrored image is the mirrored prediction
    torch.testing.assert_close(predict_logits(small_net, x.flip(-1)), both.flip(-1), atol=1e-5, rtol=1e-5)


def test_the_inference_net_folds_each_batch_norm_into_its_conv(rng):
    """Same logits as the model in eval mode (random batch-norm statistics, so folding matters), no
    batch norm left, and the model itself untouched."""
    net = build_segnet(14, 0.25, seed=2)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
    net.eval()
    folded = inference_net(net)
    assert not any(isinstance(m, nn.BatchNorm2d) for m in folded.modules())
    assert sum(isinstance(m, nn.BatchNorm2d) for m in net.modules()) == 25
    x = images_to_tensor(rng.integers(0, 256, (2, 48, 64, 3), dtype=np.uint8))
    want = predict_logits(net, x)
    torch.testing.assert_close(predict_logits(folded, x), want, atol=1e-4, rtol=1e-4)
    assert folded.classifier.weight.is_contiguous(memory_format=torch.channels_last)


# ------------------------------------------------------------------------------------------------
# checkpoints


def test_checkpoint_round_trip_with_weights_only(small_net, tmp_path, rng):
    path = save_checkpoint(tmp_path / "m.pt", small_net, NAMES, (64, 64), training={"iterations": 3, "lr": 0.1})
    blob = torch.load(path, weights_only=True)  # plain data and tensors: the safe loader accepts it
    assert blob["meta"]["width"] == 0.25 and blob["meta"]["class_names"] == NAMES
    model, meta = load_checkpoint(path, expected_classes=NAMES)
    assert meta.input_size == (64, 64) and meta.training == {"iterations": 3, "lr": 0.1}
    assert not model.training
    saved = small_net.state_dict()
    assert all(torch.equal(v, saved[k]) for k, v in model.state_dict().items())
    x = torch.randn(1, 3, 32, 32)
    with torch.inference_mode():
        torch.testing.assert_close(model(x), small_net(x), rtol=1e-5, atol=1e-6)
    half = save_checkpoint(tmp_path / "h.pt", small_net, NAMES, (64, 64), half=True)
    assert half.stat().st_size < 0.6 * path.stat().st_size
    model_h, _ = load_checkpoint(half)
    rgb = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)
    assert np.abs(predict_probabilities(model_h, rgb) - predict_probabilities(small_net, rgb)).max() < 1e-2


def _assert_refused(path, match, **kw):
    with pytest.raises(CheckpointError, match=match) as info:
        load_checkpoint(path, **kw)
    assert "\n" not in str(info.value)


class _Payload:
    def __reduce__(self):
        return (exec, ("import pathlib; pathlib.Path('PWNED').write_text('x')",))


def test_bad_checkpoints_give_clear_errors(small_net, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    good = save_checkpoint(tmp_path / "good.pt", small_net, NAMES, (64, 64))
    _assert_refused(tmp_path / "missing.pt", "does not exist")
    (tmp_path / "garbage.pt").write_bytes(np.random.default_rng(0).bytes(4096))
    _assert_refused(tmp_path / "garbage.pt", "not a loadable SegNet checkpoint")
    (tmp_path / "cut.pt").write_bytes(good.read_bytes()[:5000])
    _assert_refused(tmp_path / "cut.pt", "not a loadable SegNet checkpoint")
    with open(tmp_path / "evil.pt", "wb") as f:  # a pickle that would run code if unpickled
        pickle.dump({"format": "friction_walk.segnet", "payload": _Payload()}, f, protocol=2)
    _assert_refused(tmp_path / "evil.pt", "not a loadable SegNet checkpoint")
    torch.save(small_net, tmp_path / "module.pt")  # a whole pickled Module: refused too
    _assert_refused(tmp_path / "module.pt", "not a loadable SegNet checkpoint")
    assert not (tmp_path / "PWNED").exists()
    torch.save({"weights": torch.zeros(3)}, tmp_path / "foreign.pt")
    _assert_refused(tmp_path / "foreign.pt", "not a friction_walk.segnet checkpoint")
    _assert_refused(good, "trained on classes", expected_classes=NAMES[::-1])
    blob = torch.load(good, weights_only=True)
    blob["meta"]["width"] = 0.5
    torch.save(blob, tmp_path / "wrong_width.pt")
    _assert_refused(tmp_path / "wrong_width.pt", "do not fit a width-0.5")
    blob["meta"] = {"width": 0.25}
    torch.save(blob, tmp_path / "no_meta.pt")
    _assert_refused(tmp_path / "no_meta.pt", "malformed checkpoint metadata")
    blob = torch.load(good, weights_only=True)
    blob["version"] = 99
    torch.save(blob, tmp_path / "future.pt")
    _assert_refused(tmp_path / "future.pt", "version 99")
