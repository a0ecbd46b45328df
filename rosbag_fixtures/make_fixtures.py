#!/usr/bin/env python3
"""Regenerate the bag fixtures: the head camera of the two lab scenarios, a few frames each.

    make fixtures        (= source launch_scripts/env.sh && python rosbag_fixtures/make_fixtures.py)

Each bag holds 8 frames at 2 Hz (512x272, bz2-compressed) of /multisense/left/image_rect_color,
/multisense/left/camera_info, /multisense/depth (32FC1 m), /sim/material_labels (ground truth,
mono8) and /tf. ``lab_cloth_multisense.bag`` holds the same lab_cloth frames in the Multisense
driver's layout, as a robot's ``rosbag record`` would (issue 23): JPEG-compressed colour, the
mono16 disparity, the left, colour and right camera infos, /tf, a latched /tf_static,
/joint_states (and the ground-truth labels). Rendering is deterministic, so the bags are
reproducible.
"""

from pathlib import Path

from friction_walk.paths import SCENARIO_DIR
from friction_walk.ros.bag_fixtures import record, record_driver_layout

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    for name in ("lab_wood_ceramic", "lab_cloth"):
        out = record(SCENARIO_DIR / f"{name}.yaml", HERE / f"{name}.bag")
        print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB)")
    out = record_driver_layout(SCENARIO_DIR / "lab_cloth.yaml", HERE / "lab_cloth_multisense.bag")
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB)")
