"""A live ``/friction/cloud`` made ready for the friction map: into the map frame, the robot's own
body removed, both at the cloud's stamp.

The camera took the picture at the cloud's stamp; by the time the cloud arrives the robot may have
moved its head (a head scan) or walked on. So the camera pose is tf's at that stamp, and the body
to remove is the robot as it was then: the base pose from tf (``frame_id`` -> ``base_link``) and
the joint angles from a short history of ``/joint_states`` (model/joint_history.py), given to
``SelfFilter`` (perception/self_filter.py: the URDF's visual primitives, grown by ``padding``).

This runs in the footstep planner node, where the cloud meets tf anyway (the map frame and the
robot's pose at one stamp): the perception node stays free of the robot model, and no separate
filter node has to copy every multi-megabyte cloud once more over ROS.

A cloud stamped 0 is refused when it needs tf (``conversions.pose_at_stamp``): to tf, time 0
means "the latest transform", the camera's pose now, not when it took the picture.
"""

from __future__ import annotations

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import JointState, PointCloud2

from friction_walk.cloud import FrictionCloud
from friction_walk.model.joint_history import JointStateHistory
from friction_walk.model.robot import RobotModel
from friction_walk.perception.self_filter import IMAGE_MARGIN, PADDING, SelfFilter
from friction_walk.ros.cloud_conversions import msg_to_cloud
from friction_walk.ros.conversions import pose_at_stamp


class LiveCloud:
    """Clouds into ``frame_id`` by ``tf`` at their stamp, without the robot's body when ``robot`` is
    given (and once a joint state has arrived: until then, e.g. a cloud from a bag or a test with no
    robot, they pass as they are and ``unfiltered`` counts them)."""

    def __init__(self, tf: tf2_ros.Buffer, frame_id: str, robot: RobotModel | None = None, padding: float = PADDING,
                 timeout: float = 0.5, base_frame: str = "base_link", image_margin: float = IMAGE_MARGIN) -> None:
        self.tf, self.frame_id, self.base_frame = tf, frame_id, base_frame
        self.timeout = rospy.Duration.from_sec(timeout)
        self.robot = robot
        self.filter = SelfFilter(robot, padding, image_margin) if robot is not None else None
        self.history = JointStateHistory(robot.joint_names) if robot is not None else None
        self.unfiltered = 0

    def add_joint_state(self, msg: JointState) -> None:
        """One ``/joint_states`` message (``JointHistoryError`` if it does not fit)."""
        if self.history is not None:
            self.history.add(msg.header.stamp.to_sec(), msg.name, msg.position)

    def _pose(self, child: str, stamp: rospy.Time) -> np.ndarray:
        return pose_at_stamp(self.tf, self.frame_id, child, stamp, self.timeout, "a cloud")

    def convert(self, msg: PointCloud2) -> tuple[FrictionCloud, np.ndarray]:
        """The cloud in ``frame_id`` without the robot's body, and the camera's position there ((3,)
        [m]; the origin for a cloud published in ``frame_id`` itself). Raises ``FrictionWalkError``
        (a bad cloud, no joint state at its stamp) or ``tf2_ros.TransformException``."""
        cloud = msg_to_cloud(msg)
        origin = np.zeros(3)
        if cloud.frame_id != self.frame_id:
            camera = self._pose(cloud.frame_id, msg.header.stamp)
            cloud, origin = cloud.transformed(camera, self.frame_id), camera[:3, 3].copy()
        if self.filter is None:
            return cloud, origin
        if not len(self.history):
            self.unfiltered += 1
            return cloud, origin
        base = self._pose(self.base_frame, msg.header.stamp)
        q = self.robot.configuration(base, self.history.at(msg.header.stamp.to_sec()))
        return self.filter.apply(cloud, q), origin
