"""A tiny suite on a real local Dask cluster of 2 workers: every run comes back with the fields the
issue names, the same seed gives the same outcomes, --resume runs only what is missing, and the
report is written."""

from __future__ import annotations

import json

import pytest

from friction_walk.suite.report import wilson_interval
from friction_walk.suite.runner import RUN_FIELDS, run_suite


def test_wilson_interval():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(19, 20)
    assert lo == pytest.approx(0.7639, abs=1e-3) and hi == pytest.approx(0.9911, abs=1e-3)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-3)


@pytest.mark.slow
def test_a_tiny_suite_on_two_dask_workers(tmp_path):
    out = tmp_path / "suite"
    suite = run_suite(3, 10, out, perceptions=("ground-truth",), workers=2, progress=False)
    runs = suite["runs"]
    assert suite["seed"] == 10 and len(runs) == 6
    # seed 10: a 2.9 m walk past two boxes, a start on sky, a strip of paper across the floor
    assert [r["feasible"] for r in runs if r["planner"] == "friction"] == [True, False, False]
    assert {(r["index"], r["planner"]) for r in runs} == {(i, p) for i in range(3) for p in ("friction", "blind")}
    for r in runs:
        assert set(RUN_FIELDS) <= set(r), set(RUN_FIELDS) - set(r)
        if r["planner"] == "friction":
            if r["feasible"]:  # crossed safely, every executed contact recorded
                assert r["safe"], (r["reason"], r["max_slip_m"], r["fell"])
                cal = r["contact_calibration"]
                assert cal["contacts"] == len(r["contacts"]) > 10 and cal["slipped"] == 0
            else:
                assert not r["plan_found"] and r["reason"]  # refused, with a reason (the blind one may try)
    report = (out / "report.md").read_text()
    assert report.startswith("# Suite, seed 10") and "## Executed contacts" in report
    for picture in ("success.png", "planning_time.png", "calibration.png"):
        assert (out / picture).stat().st_size > 1000, picture
    assert len((out / "suite.jsonl").read_text().splitlines()) == 6
    # resume: the logged runs are kept and nothing runs again; the same seed gives the same outcomes
    lines = (out / "suite.jsonl").read_text().splitlines()
    (out / "suite.jsonl").write_text("\n".join(lines[:5]) + "\n{\"cut off")  # one run lost, one line cut
    again = run_suite(3, 10, out, perceptions=("ground-truth",), workers=2, progress=False, resume=True)
    key = ("index", "planner", "perception", "plan_found", "reached_goal", "fell", "safe")
    assert [[r[k] for k in key] for r in again["runs"]] == [[r[k] for k in key] for r in runs]
    assert json.loads((out / "suite.json").read_text())["runs"] == again["runs"]
