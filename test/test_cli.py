"""The command line, run as a user runs it: through the launch_scripts/friction_walk wrapper."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CMD = str(ROOT / "launch_scripts" / "friction_walk")


def _run(*args):
    return subprocess.run([CMD, *args], capture_output=True, text=True, timeout=300)


def test_help_lists_the_commands():
    res = _run("--help")
    assert res.returncode == 0
    assert "stand" in res.stdout and "generate-urdf" in res.stdout


def test_stand_writes_a_picture_and_a_report(tmp_path):
    res = _run("stand", "--duration", "1", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    report = json.loads((tmp_path / "stand.json").read_text())
    assert report["fell"] is False and report["pelvis_height_range_m"] < 0.02
    import cv2

    img = cv2.imread(str(tmp_path / "stand.png"))
    assert img is not None and img.shape[2] == 3 and img.std() > 10  # a picture, not a blank
    assert (tmp_path / "stand_plot.png").stat().st_size > 1000


def test_bad_input_is_one_line_and_nonzero(tmp_path):
    res = _run("stand", "--duration", "-1", "--out", str(tmp_path))
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == ["friction_walk stand: error: --duration must be positive, got -1.0"]
    bad = tmp_path / "robot.yaml"
    bad.write_text("standing: [1, 2\n")
    res = _run("stand", "--config", str(bad), "--out", str(tmp_path))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "is not valid YAML" in res.stderr
    towel = str(ROOT / "scenarios" / "towel_dropped.yaml")
    for args, words in ((("--replan", "--horizon", "0"), "at least one step"),
                        (("--replan", "--perception", "segnet"), "ground-truth perception only")):
        res = _run("run-scenario", towel, "--out", str(tmp_path / "run"), *args)
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and words in res.stderr, res.stderr


def test_urdf_is_up_to_date():
    res = _run("generate-urdf", "--check")
    assert res.returncode == 0, res.stderr


def test_build_oracle_pictures_the_shipped_tables_and_refuses_a_missing_file_in_one_line(tmp_path):
    res = _run("build-oracle", "--plot-only", "--plot", str(tmp_path / "oracle.png"))
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "oracle.png").stat().st_size > 10000
    res = _run("build-oracle", "--plot-only", "--out", str(tmp_path / "none.npz"), "--plot", str(tmp_path / "x.png"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "build-oracle" in res.stderr and not (tmp_path / "x.png").exists()
    res = _run("build-oracle", "--plot-only")  # nothing to do: says so rather than building for 12 min
    assert res.returncode == 2 and "--plot" in res.stderr
