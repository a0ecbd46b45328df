"""The shipped model's evaluation record, models/segnet_default_eval.json, and the check that it
belongs to the committed model file.

The record holds the model file's sha256, its metrics on the full held-out test split, its
calibration on lab scenes, and the metrics on a small *CI subset*: a few test-split images that
``make_ci_subset`` renders deterministically in seconds, so a test can recompute them and compare
(test/perception/test_shipped_model.py). Write the record with::

    python -m friction_walk.perception.release --model models/segnet_default.pt \\
        --test-data data/synthetic_test --out models/segnet_default_eval.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from friction_walk.errors import FrictionWalkError
from friction_walk.paths import DEFAULT_MODEL, SCENARIO_DIR

#: The issue's bar on the held-out synthetic test split.
BAR = {"pixel_accuracy": 0.90, "mean_class_accuracy": 0.80}
#: The bar on robot views (the standing robot's own head camera, body in view and unlabelled):
#: the live chain's kind of image; the shipped model's record holds 0.900 / 0.880 on 300 of them.
ROBOT_VIEW_BAR = {"pixel_accuracy": 0.88, "mean_class_accuracy": 0.80}
#: The chance-constraint level the calibration must meet.
ETA = 0.95
#: How lab calibration scenes are drawn (test-split textures; a seed no test dataset uses).
CALIBRATION = {"scenes": 4, "views": 3, "seed": 1000}


@dataclass(frozen=True)
class CiSubset:
    """A fixed slice of the test split: ``count`` images, ``views_per_scene`` per scene, so that
    few images still cover many scenes (materials)."""

    split: str = "test"
    seed: int = 500  # no full test split uses this seed
    count: int = 16
    views_per_scene: int = 2


CI_SUBSET = CiSubset()
#: The held-out slice ``make test`` recomputes the bar on: large enough to mean something (100 images
#: of 25 scenes, about 1.9 M pixels; rendered with 2 workers, about a minute on 2 cores), with the full
#: test split left to the release command.
CI_BAR_SUBSET = CiSubset(seed=600, count=100, views_per_scene=4)


def make_ci_subset(out: Path | str, width: int, height: int, subset: CiSubset = CI_SUBSET, workers: int = 1) -> Path:
    """Render the CI subset at (width, height) into the new folder ``out`` (``workers`` processes:
    the same images)."""
    from friction_walk.perception.synthetic import GeneratorConfig, make_dataset

    config = GeneratorConfig(width=width, height=height, views_per_scene=subset.views_per_scene)
    make_dataset(out, subset.count, subset.split, subset.seed, config, progress=False, workers=workers)
    return Path(out)


def summary(metrics) -> dict:
    """The figures compared between the record and a recomputation."""
    out = {"pixel_accuracy": metrics.pixel_accuracy, "mean_class_accuracy": metrics.mean_class_accuracy,
           "mean_iou": metrics.mean_iou, "n_pixels": metrics.n_pixels}
    if metrics.traversability is not None:  # what the planner reads at ETA
        t = metrics.traversability
        out.update(traversable_read_zero=t.traversable_read_zero,
                   untraversable_read_positive=t.untraversable_read_positive)
    return out


def calibration_record(perception) -> dict:
    from friction_walk.perception.calibration import calibrate, render_lab_frames

    frames = render_lab_frames(perception, CALIBRATION["scenes"], CALIBRATION["views"], CALIBRATION["seed"])
    return {**CALIBRATION, "eta": ETA, **calibrate(frames).to_dict()}


#: The live walk's scenario: its head-scan views are reported (block-0 textures, in no split).
HEAD_SCAN_SCENARIO = SCENARIO_DIR / "lab_cloth.yaml"


def head_scan_record(perception, scenario: Path | str) -> dict:
    """Accuracy, per-material recall and the 10/50/90th percentiles of the friction quantile per
    true material on the robot's own head-scan views of ``scenario``: what the planner gets."""
    import numpy as np

    from friction_walk.materials import NO_LABEL, load_materials
    from friction_walk.perception.calibration import render_head_scan

    materials = load_materials()
    views = []
    for pitch, truth, pred, q in render_head_scan(perception, scenario):
        known = truth != NO_LABEL
        present = [int(m) for m in np.unique(truth[known])]
        views.append({"neck_pitch": pitch, "pixel_accuracy": float((pred[known] == truth[known]).mean()),
                      "recall": {materials[m].name: float((pred[truth == m] == m).mean()) for m in present},
                      "quantile_p10_p50_p90": {materials[m].name: [round(float(v), 4) for v in
                                                                   np.percentile(q[truth == m], [10, 50, 90])]
                                               for m in present}})
    return {"scenario": Path(scenario).name, "views": views}


def write_record(model_path: Path | str, test_data: Path | str, out: Path | str, work: Path | str,
                 robot_test_data: Path | str | None = None) -> dict:
    """Evaluate ``model_path`` on the test split folder, the CI subset, lab calibration scenes, the
    robot-view test folder (``make-dataset --robot-views 1``) if given and the live walk's head
    scan, and write the JSON record ``out``."""
    from friction_walk.perception.commands import evaluate_model, file_sha256
    from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams
    from friction_walk.perception.synthetic import read_manifest
    from friction_walk.perception.training import evaluate_segnet

    t0 = time.perf_counter()
    metrics, model, meta, ds = evaluate_model(model_path, test_data, progress=True, traversability_eta=ETA)
    full_seconds = time.perf_counter() - t0
    single_pass = evaluate_segnet(model, ds.images, ds.labels, metrics.class_names, batch_size=8, flip_average=False)
    manifest = read_manifest(test_data)
    w, h = meta.input_size[1], meta.input_size[0]
    ci_dir = make_ci_subset(Path(work) / "ci_subset", w, h)
    ci_metrics, *_ = evaluate_model(model_path, ci_dir, traversability_eta=ETA)
    perception = FrictionPerception(model_path, PerceptionParams(eta=ETA))  # the lab scenes, as the node sees them
    record = {
        "model": Path(model_path).name,
        "model_sha256": file_sha256(model_path),
        "model_bytes": Path(model_path).stat().st_size,
        "input_size": [w, h],
        "bar": BAR,
        "test_split": {"data": str(test_data), "split": manifest.get("split"), "seed": manifest.get("seed"),
                       "n_images": len(ds), "seconds": round(full_seconds, 1)},
        "flip_average": True,  # the figures below, as the perception node runs by default
        **metrics.to_dict(),
        "single_pass": summary(single_pass),  # without the mirror average
        "ci_subset": {"split": CI_SUBSET.split, "seed": CI_SUBSET.seed, "count": CI_SUBSET.count,
                      "views_per_scene": CI_SUBSET.views_per_scene, "size": [w, h], **summary(ci_metrics)},
        "calibration": calibration_record(perception),
        "head_scan": head_scan_record(perception, HEAD_SCAN_SCENARIO),
        "training": meta.training,
    }
    if robot_test_data is not None:
        robot_metrics, *_ = evaluate_model(model_path, robot_test_data, progress=True, traversability_eta=ETA)
        robot_manifest = read_manifest(robot_test_data)
        record["robot_views"] = {"data": str(robot_test_data), "split": robot_manifest.get("split"),
                                 "seed": robot_manifest.get("seed"), "n_images": robot_manifest.get("count"),
                                 **summary(robot_metrics), "per_class": robot_metrics.to_dict()["per_class"]}
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=2) + "\n")
    return record


def main(argv: list[str] | None = None) -> int:
    import tempfile

    p = argparse.ArgumentParser(prog="python -m friction_walk.perception.release", description=write_record.__doc__)
    p.add_argument("--model", default=str(DEFAULT_MODEL))
    p.add_argument("--test-data", required=True, help="the held-out test split folder (make-dataset --split test)")
    p.add_argument("--out", default=str(DEFAULT_MODEL.with_name(DEFAULT_MODEL.stem + "_eval.json")))
    p.add_argument("--robot-test-data", default=None,
                   help="a robot-view test folder (make-dataset --split test --robot-views 1) to report too")
    args = p.parse_args(argv)
    try:
        with tempfile.TemporaryDirectory() as work:
            r = write_record(args.model, args.test_data, args.out, work, args.robot_test_data)
    except FrictionWalkError as exc:
        print(f"release: error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: test global {r['pixel_accuracy']:.4f}, class-average {r['mean_class_accuracy']:.4f}, mIoU "
          f"{r['mean_iou']:.4f}; CI subset {r['ci_subset']['pixel_accuracy']:.4f} / "
          f"{r['ci_subset']['mean_class_accuracy']:.4f}; calibration {r['calibration']['fraction_below_true']:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
