"""numpy <-> ROS message conversions (no cv_bridge: it breaks with numpy 2).

Incoming images are checked: an unsupported encoding, a size that does not match the data, or a
row step that is too short raises ``MessageError`` with one line saying what arrived.
"""

from __future__ import annotations

import numpy as np
import rospy
from geometry_msgs.msg import Transform, TransformStamped
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, Image

from friction_walk.errors import FrictionWalkError
from friction_walk.perception.depth_sources import ENCODINGS, DepthSourceError, image_array
from friction_walk.sim.camera import CameraModel


class MessageError(FrictionWalkError):
    """A message this node cannot use."""


def image_to_msg(array: np.ndarray, encoding: str, stamp: rospy.Time, frame_id: str) -> Image:
    dtype, channels = ENCODINGS[encoding]
    a = np.ascontiguousarray(array, dtype=dtype)
    if a.ndim != (2 if channels == 1 else 3):
        raise MessageError(f"{encoding} image must be {'2' if channels == 1 else '3'}-D, got shape {a.shape}")
    msg = Image(height=a.shape[0], width=a.shape[1], encoding=encoding, is_bigendian=0,
                step=a.shape[1] * channels * a.itemsize, data=a.tobytes())
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    return msg


def msg_to_image(msg: Image, accept: tuple[str, ...] | None = None) -> np.ndarray:
    """The image as an (H, W) or (H, W, C) array (a copy), checked against ``accept`` encodings
    (perception/depth_sources.image_array, which bag-to-clouds reads bags with too)."""
    try:
        return image_array(msg, accept)
    except DepthSourceError as exc:
        raise MessageError(str(exc)) from None


def depth_to_meters(msg: Image) -> np.ndarray:
    """Depth in meters (float32, NaN = no data) from 32FC1 [m] or 16UC1/mono16 [mm] (0 = no data)."""
    a = msg_to_image(msg, ("32FC1", "16UC1", "mono16"))
    if a.dtype == np.uint16:
        out = a.astype(np.float32) / 1000.0
        out[a == 0] = np.nan
        return out
    out = a.astype(np.float32, copy=True)
    out[~np.isfinite(out) | (out <= 0)] = np.nan
    return out


def camera_info_msg(camera: CameraModel, stamp: rospy.Time, frame_id: str, right: bool = False) -> CameraInfo:
    info = camera.camera_info(frame_id, right)
    msg = CameraInfo(height=info["image_height"], width=info["image_width"], distortion_model=info["distortion_model"],
                     D=info["distortion_coefficients"]["data"], K=info["camera_matrix"]["data"],
                     R=info["rectification_matrix"]["data"], P=info["projection_matrix"]["data"])
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    return msg


def camera_model_from_info(msg: CameraInfo) -> CameraModel:
    """The pinhole model of a (rectified) CameraInfo; ``MessageError`` if it has no intrinsics."""
    k = list(msg.K)
    if msg.width == 0 or msg.height == 0 or len(k) != 9 or k[0] <= 0 or k[4] <= 0:
        raise MessageError(f"camera_info has no usable intrinsics (size {msg.width}x{msg.height}, K={k})")
    baseline = -msg.P[3] / msg.P[0] if len(msg.P) == 12 and msg.P[0] > 0 and msg.P[3] != 0 else 0.07
    return CameraModel(width=msg.width, height=msg.height, fx=k[0], fy=k[4], cx=k[2], cy=k[5], baseline=baseline)


def transform_msg(pose: np.ndarray, stamp: rospy.Time, parent: str, child: str) -> TransformStamped:
    qx, qy, qz, qw = Rotation.from_matrix(pose[:3, :3]).as_quat()
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform = Transform()
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in pose[:3, 3])
    t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = (
        float(qx), float(qy), float(qz), float(qw))
    return t


def transform_matrix(t: TransformStamped) -> np.ndarray:
    """The 4x4 pose of a TransformStamped (the child frame in the parent frame): ``transform_msg``'s inverse."""
    q, p = t.transform.rotation, t.transform.translation
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    m[:3, 3] = [p.x, p.y, p.z]
    return m


class UnstampedError(MessageError):
    """Data stamped 0 that must be placed by tf at its capture time."""


def pose_at_stamp(tf, target: str, source: str, stamp: rospy.Time, timeout: rospy.Duration, what: str) -> np.ndarray:
    """The 4x4 pose of frame ``source`` in ``target`` when ``what`` (a cloud, a mesh) was captured,
    from a ``tf2_ros.Buffer``. Stamp 0 is refused (``UnstampedError``): to tf it means "the latest
    transform", the pose of now, not of the capture (a frame rendered at sim time 0 and fused after
    the head had moved once put a ghost floor into the map). tf's own failures raise
    ``tf2_ros.TransformException``."""
    if stamp.is_zero():
        raise UnstampedError(f"{what} stamped 0 cannot be placed ({source} in {target}): tf would give the "
                             "latest pose, not the one it was taken at; stamp it with its capture time")
    return transform_matrix(tf.lookup_transform(target, source, stamp, timeout))


def robot_transforms(robot, q: np.ndarray, stamp: rospy.Time) -> list[TransformStamped]:
    """The robot's tf tree at configuration ``q``: map -> odom (identity) -> base_link -> every link."""
    poses = robot.link_poses(q)
    tfs = [transform_msg(np.eye(4), stamp, "map", "odom"), transform_msg(poses["base_link"], stamp, "odom", "base_link")]
    for child, parent in robot.link_parent.items():
        tfs.append(transform_msg(np.linalg.solve(poses[parent], poses[child]), stamp, parent, child))
    return tfs


def trajectory_from_msg(msg) -> "JointTrajectory":
    """A ``JointTrajectory`` from trajectory_msgs/JointTrajectory (times from time_from_start)."""
    from friction_walk.sim.execution import JointTrajectory

    if not msg.points or not msg.joint_names:
        raise MessageError("trajectory has no points or no joint names")
    n = len(msg.joint_names)
    bad = [i for i, p in enumerate(msg.points) if len(p.positions) != n]
    if bad:
        raise MessageError(f"trajectory point {bad[0]} has {len(msg.points[bad[0]].positions)} positions for {n} joints")
    times = np.array([p.time_from_start.to_sec() for p in msg.points])
    return JointTrajectory(times, tuple(msg.joint_names), np.array([p.positions for p in msg.points], dtype=float))


def trajectory_to_msg(traj, stamp: rospy.Time):
    """trajectory_msgs/JointTrajectory of a ``JointTrajectory``."""
    from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
    from trajectory_msgs.msg import JointTrajectoryPoint

    msg = JointTrajectoryMsg(joint_names=list(traj.joint_names))
    msg.header.stamp = stamp
    msg.points = [JointTrajectoryPoint(positions=list(map(float, q)), time_from_start=rospy.Duration.from_sec(float(t)))
                  for t, q in zip(traj.times, traj.positions)]
    return msg


def stance_to_msg(stance, timing=None):
    """A plan's stance (planning/footsteps.PlannedStance) as a friction_walk/FootstepStance: the feet
    down, the Q under each (0 where the plan did not evaluate one) and ``timing`` (default the
    stance's own (Δt, Δt'))."""
    from friction_walk.msg import FootstepStance

    out = FootstepStance(left_in_contact=stance.left is not None, right_in_contact=stance.right is not None,
                         timing=[float(t) for t in (stance.timing if timing is None else timing)])
    for side, foot in (("left", stance.left), ("right", stance.right)):
        if foot is not None:
            pose = getattr(out, side)
            pose.x, pose.y, pose.theta = foot.x, foot.y, foot.yaw
            setattr(out, f"{side}_friction", float(foot.friction) if np.isfinite(foot.friction) else 0.0)
    return out


def stance_from_msg(msg):
    """A friction_walk/FootstepStance as the library's PlannedStance (a Q of 0 or less, or not
    finite, reads as not evaluated)."""
    from friction_walk.planning.footsteps import FootPlacement, PlannedStance

    def foot(down: bool, pose, q: float):
        if not down:
            return None
        return FootPlacement(pose.x, pose.y, pose.theta, friction=float(q) if np.isfinite(q) and q > 0 else np.inf)

    return PlannedStance(foot(msg.left_in_contact, msg.left, msg.left_friction),
                         foot(msg.right_in_contact, msg.right, msg.right_friction),
                         (float(msg.timing[0]), float(msg.timing[1])))
