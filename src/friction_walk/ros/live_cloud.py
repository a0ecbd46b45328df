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

A cloud taken while the neck moves is dropped (``HeadMoving``) when its head joints (``HEAD_JOINTS``,
the neck's yaw and pitch) moved faster than ``max_head_speed`` [rad/s] around its stamp: a real
camera's exposure and rolling shutter smear over the motion, its stamp is only approximately the
moment the picture was taken, and tf's interpolated camera pose is wrong by speed x timing error
(0.8 rad/s x 20 ms = 1.6 cm on the floor 1 m away), so such a view would put friction in the wrong
place in a map that fuses it with others. The speed is the largest finite difference of the joint
angles (``/joint_states``, the history the body filter uses) over ``head_speed_window`` either
side of the stamp (clipped to what the history covers), in 4 steps, so a motion that starts or
stops within the window counts. Without any joint state yet, nothing can be judged and the cloud
passes (a bag without /joint_states).
"""

from __future__ import annotations

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import JointState, PointCloud2

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.model.joint_history import JointStateHistory
from friction_walk.model.robot import RobotModel
from friction_walk.perception.self_filter import IMAGE_MARGIN, PADDING, SelfFilter
from friction_walk.ros.cloud_conversions import msg_to_cloud
from friction_walk.ros.conversions import pose_at_stamp


#: the joints that move the camera relative to the body (urdf/wabian2.urdf)
HEAD_JOINTS = ("neck_yaw", "neck_pitch")
MAX_HEAD_SPEED = 0.2  # [rad/s] default: the mission turns the neck at 0.8 rad/s; a held neck reads ~0
HEAD_SPEED_WINDOW = 0.1  # [s] either side of a cloud's stamp (joint states come at 50 Hz in the sim)


class HeadMoving(FrictionWalkError):
    """A cloud taken while the neck moved too fast to place it (dropped, not an error)."""


class LiveCloud:
    """Clouds into ``frame_id`` by ``tf`` at their stamp, without the robot's body when ``robot`` is
    given and ``filter_body`` (and once a joint state has arrived: until then, e.g. a cloud from a
    bag or a test with no robot, they pass as they are and ``unfiltered`` counts them), and none
    taken while the head moved faster than ``max_head_speed`` [rad/s] (needs ``robot`` for the
    joint names; ``inf`` = no check; ``moving`` counts the clouds dropped)."""

    def __init__(self, tf: tf2_ros.Buffer, frame_id: str, robot: RobotModel | None = None, padding: float = PADDING,
                 timeout: float = 0.5, base_frame: str = "base_link", image_margin: float = IMAGE_MARGIN,
                 max_head_speed: float = MAX_HEAD_SPEED, head_speed_window: float = HEAD_SPEED_WINDOW,
                 filter_body: bool = True) -> None:
        if not (max_head_speed > 0.0 and head_speed_window > 0.0):
            raise FrictionWalkError(f"max_head_speed and head_speed_window must be > 0, got {max_head_speed} rad/s "
                                    f"and {head_speed_window} s")
        self.tf, self.frame_id, self.base_frame = tf, frame_id, base_frame
        self.timeout = rospy.Duration.from_sec(timeout)
        self.robot = robot
        self.filter = SelfFilter(robot, padding, image_margin) if robot is not None and filter_body else None
        self.history = JointStateHistory(robot.joint_names) if robot is not None else None
        names = robot.joint_names if robot is not None else ()
        self._head = [list(names).index(j) for j in HEAD_JOINTS if j in names]
        self.max_head_speed, self.head_speed_window = float(max_head_speed), float(head_speed_window)
        self.unfiltered = 0
        self.moving = 0

    def head_speed(self, stamp: float) -> float | None:
        """The head joints' largest speed [rad/s] within ``head_speed_window`` of ``stamp`` [s] (see
        the module docstring); None without joint states or head joints. ``JointHistoryError`` if
        the history does not reach the stamp."""
        if self.history is None or not self._head or not len(self.history):
            return None
        span = self.history.span
        h = self.head_speed_window
        a, b = max(stamp - h, span[0]), min(stamp + h, span[1])
        self.history.at(stamp)  # the stamp itself must be covered (a clear error if not)
        if not b > a:  # one sample near the stamp: no motion seen
            return 0.0
        times = np.linspace(a, b, 5)
        q = np.array([self.history.at(t)[self._head] for t in times])
        return float(np.max(np.abs(np.diff(q, axis=0)) / np.diff(times)[:, None]))

    def add_joint_state(self, msg: JointState) -> None:
        """One ``/joint_states`` message (``JointHistoryError`` if it does not fit)."""
        if self.history is not None:
            self.history.add(msg.header.stamp.to_sec(), msg.name, msg.position)

    def _pose(self, child: str, stamp: rospy.Time) -> np.ndarray:
        return pose_at_stamp(self.tf, self.frame_id, child, stamp, self.timeout, "a cloud")

    def convert(self, msg: PointCloud2) -> tuple[FrictionCloud, np.ndarray]:
        """The cloud in ``frame_id`` without the robot's body, and the camera's position there ((3,)
        [m]; the origin for a cloud published in ``frame_id`` itself). Raises ``FrictionWalkError``
        (a bad cloud, no joint state at its stamp; ``HeadMoving`` for a cloud taken while the head
        moved) or ``tf2_ros.TransformException``."""
        if np.isfinite(self.max_head_speed) and not msg.header.stamp.is_zero():  # stamp 0: tf refuses it below
            speed = self.head_speed(msg.header.stamp.to_sec())
            if speed is not None and speed > self.max_head_speed:
                self.moving += 1
                raise HeadMoving(f"the head moved at {speed:.2f} rad/s around the cloud's stamp "
                                 f"{msg.header.stamp.to_sec():.3f} s (> {self.max_head_speed:.2f} rad/s)")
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
