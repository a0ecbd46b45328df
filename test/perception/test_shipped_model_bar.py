"""The shipped model meets the issue's bar (global >= 0.90, class-average >= 0.80): on the full
held-out test split and on robot views (the committed record, written by the release command),
and recomputed here on 100 held-out test-split images rendered afresh (``CI_BAR_SUBSET``: a seed
no dataset uses), with the perception's default inference (the mirror average)."""

from __future__ import annotations

import json

import pytest

from friction_walk.paths import DEFAULT_MODEL
from friction_walk.perception.commands import evaluate_model
from friction_walk.perception.release import BAR, CI_BAR_SUBSET, ROBOT_VIEW_BAR, make_ci_subset

RECORD = DEFAULT_MODEL.with_name(DEFAULT_MODEL.stem + "_eval.json")


@pytest.fixture(scope="module")
def record() -> dict:
    return json.loads(RECORD.read_text())


def test_record_meets_the_bar_on_the_held_out_test_split(record):
    assert record["test_split"]["split"] == "test"
    assert record["pixel_accuracy"] >= BAR["pixel_accuracy"]
    assert record["mean_class_accuracy"] >= BAR["mean_class_accuracy"]


def test_record_meets_the_robot_view_bar(record):
    robot = record["robot_views"]
    assert robot["split"] == "test" and robot["n_images"] >= 100
    assert robot["pixel_accuracy"] >= ROBOT_VIEW_BAR["pixel_accuracy"]
    assert robot["mean_class_accuracy"] >= ROBOT_VIEW_BAR["mean_class_accuracy"]


def test_bar_recomputed_on_100_held_out_images(record, tmp_path):
    assert CI_BAR_SUBSET.count >= 100 and CI_BAR_SUBSET.split == "test"
    data = make_ci_subset(tmp_path / "bar", *record["ci_subset"]["size"], subset=CI_BAR_SUBSET, workers=2)
    metrics, *_ = evaluate_model(DEFAULT_MODEL, data, traversability_eta=record["calibration"]["eta"])
    print(f"CI bar subset: global {metrics.pixel_accuracy:.4f}, class average {metrics.mean_class_accuracy:.4f}, "
          f"traversable read as 0 {metrics.traversability.traversable_read_zero:.3f}")
    assert metrics.pixel_accuracy >= BAR["pixel_accuracy"]
    assert metrics.mean_class_accuracy >= BAR["mean_class_accuracy"]
