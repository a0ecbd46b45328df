"""Record the head camera of a scenario into a small bag, as the real Multisense topics would be.

Used by ``rosbag_fixtures/make_fixtures.py`` to make the bags that tests and demos replay. The robot
stands at the start stance and turns its head a little between frames, so frames differ. Two
layouts:
- ``record``: the project's first layout (raw rgb8 colour, 32FC1 ``/multisense/depth``, one
  ``/tf`` message per frame);
- ``record_driver_layout``: what ``rosbag record`` on a robot running the ``multisense_ros`` driver
  holds (issue 23): JPEG ``/compressed`` colour, the mono16 ``/multisense/left/disparity``, the
  left, colour and right camera infos, ``/tf`` (the moving joints) and a latched ``/tf_static``
  (the fixed ones), and ``/joint_states``.
Both add ``/sim/material_labels`` (the ground truth, which no robot has) for the tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rosbag
import rospy
from tf2_msgs.msg import TFMessage

import xml.etree.ElementTree as ET

from sensor_msgs.msg import JointState

from friction_walk.ros.conversions import camera_info_msg, image_to_msg, robot_transforms
from friction_walk.ros.multisense_layout import COLOR_INFO, LEFT_INFO, RIGHT_INFO, frame_messages
from friction_walk.scenario import load_scenario
from friction_walk.sim.camera import CameraModel
from friction_walk.sim.world import LEFT_OPTICAL, RIGHT_OPTICAL, SimWorld

#: Topics written to every fixture bag.
TOPICS = ("/multisense/left/image_rect_color", "/multisense/left/camera_info", "/multisense/depth",
          "/sim/material_labels", "/tf")


def _standing_frames(scenario_path: Path, frames: int, rate: float, width: int, height: int, neck_yaw: float):
    """(world, camera, k, stamp, q, frame) per frame: the robot at its start stance, the neck turned a
    little more each frame, and the left camera's render; the world is closed at the end."""
    world = SimWorld.build(load_scenario(scenario_path))
    camera: CameraModel = world.config.camera.scaled(width, height)
    yaw_index = world.robot.q_index("neck_yaw")
    try:
        for k in range(frames):
            stamp = rospy.Time.from_sec(1.0 + k / rate)
            q = world.q_start.copy()
            q[yaw_index] = neck_yaw * np.sin(np.pi * k / 2.0)
            world.body.reset(q)
            yield world, camera, k, stamp, q, world.render_camera("left", camera, q)
    finally:
        world.close()


def record(scenario_path: Path, out: Path, frames: int = 8, rate: float = 2.0, width: int = 512, height: int = 272,
           neck_yaw: float = 0.08, compression: str = "bz2") -> Path:
    """Write ``frames`` frames at ``rate`` [Hz] of the scenario's head camera to the bag ``out``."""
    with rosbag.Bag(str(out), "w", compression=compression) as bag:
        for world, camera, _, stamp, q, frame in _standing_frames(scenario_path, frames, rate, width, height, neck_yaw):
            bag.write("/tf", TFMessage(transforms=robot_transforms(world.robot, q, stamp)), stamp)
            bag.write(TOPICS[1], camera_info_msg(camera, stamp, LEFT_OPTICAL), stamp)
            bag.write(TOPICS[0], image_to_msg(frame.rgb, "rgb8", stamp, LEFT_OPTICAL), stamp)
            bag.write(TOPICS[2], image_to_msg(frame.depth, "32FC1", stamp, LEFT_OPTICAL), stamp)
            bag.write(TOPICS[3], image_to_msg(world.label_image(frame.segmentation), "mono8", stamp, LEFT_OPTICAL),
                      stamp)
    return out


#: Topics of the driver-layout fixture (what a robot's rosbag record keeps).
DRIVER_TOPICS = ("/multisense/left/image_rect_color/compressed", LEFT_INFO, COLOR_INFO, RIGHT_INFO,
                 "/multisense/left/disparity", "/tf", "/tf_static", "/joint_states", "/sim/material_labels")


def _fixed_children(urdf_text: str) -> set[str]:
    """The links hung on fixed joints (their transforms go to /tf_static)."""
    root = ET.fromstring(urdf_text)
    return {j.find("child").get("link") for j in root.iter("joint") if j.get("type") == "fixed"}


def record_driver_layout(scenario_path: Path, out: Path, frames: int = 8, rate: float = 2.0, width: int = 512,
                         height: int = 272, neck_yaw: float = 0.08, compression: str = "bz2") -> Path:
    """Write ``frames`` frames at ``rate`` [Hz] in the ``multisense_ros`` driver's layout to ``out``."""
    wanted = set(DRIVER_TOPICS[:5])
    fixed: set[str] | None = None
    with rosbag.Bag(str(out), "w", compression=compression) as bag:
        for world, camera, k, stamp, q, frame in _standing_frames(scenario_path, frames, rate, width, height, neck_yaw):
            fixed = _fixed_children(world.robot.urdf_path.read_text()) if fixed is None else fixed
            tfs = robot_transforms(world.robot, q, stamp)
            if k == 0:
                static = TFMessage(transforms=[t for t in tfs if t.child_frame_id in fixed])
                header = {"latching": "1", "callerid": "/robot_state_publisher", "topic": "/tf_static",
                          "type": static._type, "md5sum": static._md5sum, "message_definition": static._full_text}
                bag.write("/tf_static", static, stamp, connection_header=header)
            bag.write("/tf", TFMessage(transforms=[t for t in tfs if t.child_frame_id not in fixed]), stamp)
            bag.write("/joint_states", JointState(header=rospy.Header(stamp=stamp), name=list(world.robot.joint_names),
                                                  position=list(q[7:])), stamp)
            for topic, msg in frame_messages(camera, frame.rgb, frame.depth, stamp, LEFT_OPTICAL, RIGHT_OPTICAL,
                                             wanted=wanted).items():
                bag.write(topic, msg, stamp)
            bag.write("/sim/material_labels", image_to_msg(world.label_image(frame.segmentation), "mono8", stamp,
                                                           LEFT_OPTICAL), stamp)
    return out
