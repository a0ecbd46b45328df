"""The shipped model meets the issue's bar (global >= 0.90, class-average >= 0.80) on the full
held-out test split (the committed record) and on the CI subset recomputed here, with the
perception's default inference (the mirror average; the record also keeps the single-pass figures)."""

from __future__ import annotations

import json

import pytest

from friction_walk.paths import DEFAULT_MODEL
from friction_walk.perception.commands import evaluate_model
from friction_walk.perception.release import BAR, make_ci_subset

RECORD = DEFAULT_MODEL.with_name(DEFAULT_MODEL.stem + "_eval.json")


@pytest.fixture(scope="module")
def record() -> dict:
    return json.loads(RECORD.read_text())


def test_record_meets_the_bar_on_the_held_out_test_split(record):
    assert record["test_split"]["split"] == "test"
    assert record["pixel_accuracy"] >= BAR["pixel_accuracy"]
    assert record["mean_class_accuracy"] >= BAR["mean_class_accuracy"]


def test_ci_subset_meets_the_bar(record, tmp_path):
    metrics, *_ = evaluate_model(DEFAULT_MODEL, make_ci_subset(tmp_path / "ci", *record["ci_subset"]["size"]))
    assert metrics.pixel_accuracy >= BAR["pixel_accuracy"]
    assert metrics.mean_class_accuracy >= BAR["mean_class_accuracy"]
