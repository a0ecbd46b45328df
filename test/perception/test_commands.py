"""The perception subcommands end to end on a tiny dataset: make-dataset, train (with a resume that
matches an uninterrupted run exactly), evaluate and segment; errors end in one line and exit 2."""

from __future__ import annotations

import argparse
import json

import cv2
import numpy as np
import pytest
import torch

from friction_walk.errors import FrictionWalkError
from friction_walk.perception.commands import register
from friction_walk.perception.segnet import build_segnet, load_checkpoint
from friction_walk.perception.trainer import load_train_state


def run(argv: list[str], capsys=None) -> tuple[int, str]:
    """Parse and run like the friction_walk CLI: a FrictionWalkError is one line and exit code 2."""
    parser = argparse.ArgumentParser(prog="friction_walk")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    try:
        return args.func(args), ""
    except FrictionWalkError as exc:
        return 2, str(exc)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("cmd")
    code, _ = run(["make-dataset", "--out", str(root / "train"), "--count", "4", "--split", "train", "--width", "64",
                   "--height", "48", "--views-per-scene", "4", "--supersample", "1", "--seed", "3", "--quiet"])
    assert code == 0
    return root


TRAIN = ["--width-mult", "0.25", "--batch", "2", "--lr", "0.01", "--class-balance", "--seed", "1", "--fp32",
         "--quiet", "--checkpoint-every", "2", "--device", "cpu"]


def test_make_dataset_writes_the_folder_format(data):
    train = data / "train"
    assert sorted(p.name for p in (train / "images").iterdir()) == [f"s00000_v0{k}.png" for k in range(4)]
    assert (train / "labels.yaml").is_file() and (train / "dataset.yaml").is_file()
    lab = cv2.imread(str(train / "labels" / "s00000_v00.png"), cv2.IMREAD_UNCHANGED)
    assert lab.dtype == np.uint8 and lab.shape == (48, 64)


def test_train_resume_equals_an_uninterrupted_run(data, tmp_path):
    d = str(data / "train")
    code, _ = run(["train", "--data", d, "--out", str(tmp_path / "full.pt"), "--iterations", "4",
                   "--checkpoint", str(tmp_path / "full.ckpt.pt"), *TRAIN])
    assert code == 0
    code, _ = run(["train", "--data", d, "--out", str(tmp_path / "half.pt"), "--iterations", "2",
                   "--checkpoint", str(tmp_path / "half.ckpt.pt"), *TRAIN])
    assert code == 0
    state = load_train_state(tmp_path / "half.ckpt.pt")
    assert state["iteration"] == 2 and isinstance(state["optimizer"], dict)
    code, _ = run(["train", "--data", d, "--out", str(tmp_path / "resumed.pt"), "--iterations", "4",
                   "--checkpoint", str(tmp_path / "resumed.ckpt.pt"), "--resume", str(tmp_path / "half.ckpt.pt"),
                   *TRAIN])
    assert code == 0
    full, meta = load_checkpoint(tmp_path / "full.pt")
    resumed, _ = load_checkpoint(tmp_path / "resumed.pt")
    for (k, a), b in zip(full.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), k
    assert meta.input_size == (48, 64) and meta.training["iterations"] == 4
    # the checkpoint is itself a model file, and safe to load
    torch.load(tmp_path / "full.ckpt.pt", weights_only=True)
    load_checkpoint(tmp_path / "full.ckpt.pt")
    # a resume with other options is refused in one line
    code, msg = run(["train", "--data", d, "--out", str(tmp_path / "x.pt"), "--iterations", "4", "--resume",
                     str(tmp_path / "half.ckpt.pt"), "--checkpoint", str(tmp_path / "x.ckpt.pt"),
                     *[("3" if a == "2" and i == 3 else a) for i, a in enumerate(TRAIN)]])
    assert code == 2 and "batch_size" in msg and "\n" not in msg


def test_train_with_a_pretrained_encoder_records_it(data, tmp_path):
    d = str(data / "train")
    code, _ = run(["train", "--data", d, "--out", str(tmp_path / "p.pt"), "--iterations", "2", "--pretrain-encoder",
                   "3", "--pretrain-crop", "32", "--pretrain-batch", "4", "--freeze-encoder", "1",
                   "--encoder-lr-scale", "0.5", "--checkpoint", str(tmp_path / "p.ckpt.pt"), *TRAIN])
    assert code == 0
    _, meta = load_checkpoint(tmp_path / "p.pt")
    pre = meta.training["encoder_pretraining"]
    assert pre["iterations"] == 3 and pre["crop"] == 32 and len(pre["windows_per_class"]) == 14
    assert meta.training["options"]["freeze_encoder"] == 1
    # a resume must keep the encoder options
    code, msg = run(["train", "--data", d, "--out", str(tmp_path / "q.pt"), "--iterations", "3", "--resume",
                     str(tmp_path / "p.ckpt.pt"), "--checkpoint", str(tmp_path / "q.ckpt.pt"), *TRAIN])
    assert code == 2 and "freeze_encoder" in msg


def test_train_init_fine_tunes_a_model_file(data, tmp_path):
    d = str(data / "train")
    assert run(["train", "--data", d, "--out", str(tmp_path / "a.pt"), "--iterations", "2",
                "--checkpoint", str(tmp_path / "a.ckpt.pt"), *TRAIN])[0] == 0
    start, _ = load_checkpoint(tmp_path / "a.pt")
    slow = [("1e-6" if a == "0.01" else a) for a in TRAIN]  # a tiny rate: the weights must stay the start's
    assert run(["train", "--data", d, "--out", str(tmp_path / "b.pt"), "--iterations", "2", "--init",
                str(tmp_path / "a.pt"), "--checkpoint", str(tmp_path / "b.ckpt.pt"), *slow])[0] == 0
    tuned, meta = load_checkpoint(tmp_path / "b.pt")
    assert meta.training["options"]["init"] == str(tmp_path / "a.pt")
    # fine-tuning starts from the model file, not from a fresh init
    fresh = build_segnet(14, 0.25, seed=1)
    w = "encoder.0.0.0.weight"
    near = (tuned.state_dict()[w] - start.state_dict()[w]).abs().max()
    far = (fresh.state_dict()[w] - start.state_dict()[w]).abs().max()
    assert 0 < near < 1e-3 < 0.01 < far
    wide = [("0.5" if a == "0.25" else a) for a in TRAIN]
    code, msg = run(["train", "--data", d, "--out", str(tmp_path / "c.pt"), "--iterations", "2", "--init",
                     str(tmp_path / "a.pt"), *wide])
    assert code == 2 and "width" in msg
    code, msg = run(["train", "--data", d, "--out", str(tmp_path / "c.pt"), "--iterations", "2", "--init",
                     str(tmp_path / "a.pt"), "--resume", str(tmp_path / "a.ckpt.pt"), *TRAIN])
    assert code == 2 and "exclude" in msg


def test_evaluate_and_segment(data, tmp_path):
    d = str(data / "train")
    model = tmp_path / "m.pt"
    assert run(["train", "--data", d, "--out", str(model), "--iterations", "2", "--val", d, "--bf16",
                "--checkpoint", str(tmp_path / "m.ckpt.pt"), *TRAIN])[0] == 0
    out = tmp_path / "eval"
    assert run(["evaluate", "--model", str(model), "--data", d, "--out", str(out), "--examples", "2", "--quiet"])[0] == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert {"pixel_accuracy", "mean_class_accuracy", "mean_iou", "per_class", "confusion", "model_sha256"} <= set(metrics)
    assert len(metrics["per_class"]) == 14 and metrics["n_images"] == 4
    trav = metrics["traversability"]  # what the planner reads, over the same labelled pixels
    assert trav["eta"] == 0.95 and trav["n_traversable"] + trav["n_untraversable"] == metrics["n_pixels"]
    assert sum(b["pixels"] for b in trav["p0_reliability"]) == metrics["n_pixels"]
    for png in ("confusion.png", "examples.png", "traversability.png"):
        assert cv2.imread(str(out / png)) is not None
    image = data / "train" / "images" / "s00000_v01.png"
    seg = tmp_path / "seg"
    assert run(["segment", str(image), "--model", str(model), "--out", str(seg)])[0] == 0
    labels = cv2.imread(str(seg / "labels.png"), cv2.IMREAD_UNCHANGED)
    q = np.load(seg / "quantile.npy", allow_pickle=False)
    assert labels.shape == (48, 64) and labels.dtype == np.uint8 and labels.max() < 14
    assert q.dtype == np.float32 and q.shape == (48, 64) and 0.0 <= q.min() and q.max() <= 1.0
    gray = cv2.imread(str(seg / "quantile.png"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(gray, (255.0 * (1.0 - q) + 0.5).astype(np.uint8))  # white μ = 0, black μ = 1
    assert cv2.imread(str(seg / "material.png")).shape == (48, 64, 3)


def test_errors_are_one_line(tmp_path):
    for argv, match in [
        (["evaluate", "--model", str(tmp_path / "none.pt"), "--data", str(tmp_path)], "does not exist"),
        (["segment", str(tmp_path / "none.png")], "cannot read image"),
        (["train", "--data", str(tmp_path), "--out", str(tmp_path / "m.pt"), "--quiet"], "labels.yaml"),
        (["make-dataset", "--out", str(tmp_path / "d"), "--count", "0", "--split", "val", "--quiet"], "--count"),
    ]:
        code, msg = run(argv)
        assert code == 2 and match in msg and "\n" not in msg, (argv, msg)
