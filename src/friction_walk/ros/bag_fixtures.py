"""Record the head camera of a scenario into a small bag, as the real Multisense topics would be.

Used by ``rosbag_fixtures/make_fixtures.py`` to make the bags that tests and demos replay. The robot
stands at the start stance and turns its head a little between frames, so frames differ.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rosbag
import rospy
from tf2_msgs.msg import TFMessage

from friction_walk.ros.conversions import camera_info_msg, image_to_msg, robot_transforms
from friction_walk.scenario import load_scenario
from friction_walk.sim.camera import CameraModel
from friction_walk.sim.world import LEFT_OPTICAL, SimWorld

#: Topics written to every fixture bag.
TOPICS = ("/multisense/left/image_rect_color", "/multisense/left/camera_info", "/multisense/depth",
          "/sim/material_labels", "/tf")


def record(scenario_path: Path, out: Path, frames: int = 8, rate: float = 2.0, width: int = 512, height: int = 272,
           neck_yaw: float = 0.08, compression: str = "bz2") -> Path:
    """Write ``frames`` frames at ``rate`` [Hz] of the scenario's head camera to the bag ``out``."""
    world = SimWorld.build(load_scenario(scenario_path))
    camera: CameraModel = world.config.camera.scaled(width, height)
    yaw_index = world.robot.q_index("neck_yaw")
    try:
        with rosbag.Bag(str(out), "w", compression=compression) as bag:
            for k in range(frames):
                stamp = rospy.Time.from_sec(1.0 + k / rate)
                q = world.q_start.copy()
                q[yaw_index] = neck_yaw * np.sin(np.pi * k / 2.0)
                world.body.reset(q)
                frame = world.render_camera("left", camera, q)
                bag.write("/tf", TFMessage(transforms=robot_transforms(world.robot, q, stamp)), stamp)
                bag.write(TOPICS[1], camera_info_msg(camera, stamp, LEFT_OPTICAL), stamp)
                bag.write(TOPICS[0], image_to_msg(frame.rgb, "rgb8", stamp, LEFT_OPTICAL), stamp)
                bag.write(TOPICS[2], image_to_msg(frame.depth, "32FC1", stamp, LEFT_OPTICAL), stamp)
                bag.write(TOPICS[3], image_to_msg(world.label_image(frame.segmentation), "mono8", stamp, LEFT_OPTICAL),
                          stamp)
    finally:
        world.close()
    return out
