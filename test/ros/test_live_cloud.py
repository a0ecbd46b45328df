"""A live cloud into the map frame without the robot's body, by tf and /joint_states at the cloud's
stamp (no master: a tf buffer filled by hand with the sim's transforms)."""

from __future__ import annotations

import numpy as np
import pytest
import rospy
import tf2_ros
from sensor_msgs.msg import JointState

from friction_walk.cloud import FrictionCloud
from friction_walk.config import load_robot_config
from friction_walk.errors import FrictionWalkError
from friction_walk.model.leg_ik import LegIK
from friction_walk.model.posture import standing_configuration
from friction_walk.perception.self_filter import visual_primitives
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.ros.conversions import pose_at_stamp, robot_transforms
from friction_walk.ros.live_cloud import HeadMoving, LiveCloud
from friction_walk.sim.world import LEFT_OPTICAL

ARM = "l_shoulder_pitch"


@pytest.fixture(scope="module")
def poses(robot):
    """The standing robot at stamps 10, 11, 12 s, its left arm swinging forward from 10 to 12 s."""
    q10 = standing_configuration(LegIK(robot), load_robot_config().standing)
    q12 = q10.copy()
    q12[robot.q_index(ARM)] -= 1.2
    return {10.0: q10, 11.0: (q10 + q12) / 2.0, 12.0: q12}


def _centre(robot, q, link: str) -> np.ndarray:
    """The centre of ``link``'s first visual primitive at ``q`` (a point on the robot's body), world frame."""
    prim = next(p for p in visual_primitives(robot.urdf_path.read_text()) if p.link == link)
    return (robot.link_poses(q)[link] @ prim.origin)[:3, 3]


def _tf(robot, poses) -> tf2_ros.Buffer:
    buffer = tf2_ros.Buffer(debug=False)
    for stamp, q in poses.items():
        for t in robot_transforms(robot, q, rospy.Time.from_sec(stamp)):
            buffer.set_transform(t, "test")
    return buffer


def _joint_state(robot, q, stamp: float) -> JointState:
    msg = JointState(name=list(robot.joint_names), position=list(q[7:]))
    msg.header.stamp = rospy.Time.from_sec(stamp)
    return msg


def _cloud_msg(robot, q, stamp: float, world_points: np.ndarray):
    """The points (world frame) as the camera at ``q`` would publish them: in its optical frame."""
    camera = robot.frame_pose(q, LEFT_OPTICAL)
    local = (world_points - camera[:3, 3]) @ camera[:3, :3]
    n = len(local)
    q_ = np.full(n, 0.5, np.float32)
    cloud = FrictionCloud(local.astype(np.float32), np.zeros((n, 3), np.uint8), np.zeros(n, np.uint8), q_, q_,
                          LEFT_OPTICAL, stamp)
    return cloud_to_msg(cloud, rospy.Time.from_sec(stamp)), camera[:3, 3]


def _floor_points(q) -> np.ndarray:
    """Floor 0.3-0.6 m ahead of the pelvis (no body there)."""
    x0, y0 = q[0], q[1]
    return np.array([[x0 + dx, y0 + dy, 0.0] for dx in (0.3, 0.45, 0.6) for dy in (-0.2, 0.0, 0.2)])


def test_the_body_at_the_cloud_stamp_is_removed_and_the_floor_kept(robot, poses):
    live = LiveCloud(_tf(robot, poses), "map", robot, padding=0.03, timeout=0.0)
    for stamp in (10.0, 10.5, 11.5, 12.0):
        live.add_joint_state(_joint_state(robot, poses[10.0] if stamp < 11 else poses[12.0], stamp))
    # stamps 10.5 and 11.5 pin the arm; the history interpolates 11.0 to the mid-swing posture
    arm = {s: _centre(robot, q, "l_forearm") for s, q in poses.items()}
    assert np.linalg.norm(arm[10.0] - arm[12.0]) > 0.2  # the swing moves the forearm well out of itself
    for stamp, q in poses.items():
        others = [arm[s] for s in poses if s != stamp and np.linalg.norm(arm[s] - arm[stamp]) > 0.15]
        body = np.array([_centre(robot, q, "l_foot"), _centre(robot, q, "r_foot"), arm[stamp]])
        points = np.vstack([body, np.array(others), _floor_points(q)])
        msg, camera = _cloud_msg(robot, q, stamp, points)
        cloud, origin = live.convert(msg)
        assert cloud.frame_id == "map" and cloud.stamp == pytest.approx(stamp)
        np.testing.assert_allclose(origin, camera, atol=1e-6)
        removed = ~np.isfinite(cloud.xyz).all(axis=-1)
        assert removed[:3].all(), f"the body at {stamp} s was not removed"
        assert not removed[3:].any(), f"at {stamp} s, where the arm was at another time, or the floor, was removed"
        np.testing.assert_allclose(cloud.xyz[3:], points[3:], atol=1e-5)  # the rest, in the map frame
    assert live.unfiltered == 0


def test_without_joint_states_clouds_pass_and_a_stamp_they_miss_is_an_error(robot, poses):
    live = LiveCloud(_tf(robot, poses), "map", robot, timeout=0.0)
    q = poses[10.0]
    msg, _ = _cloud_msg(robot, q, 10.0, np.array([_centre(robot, q, "l_foot")]))
    cloud, _ = live.convert(msg)
    assert np.isfinite(cloud.xyz).all() and live.unfiltered == 1  # no robot heard of yet: nothing to remove
    live.add_joint_state(_joint_state(robot, q, 11.5))
    with pytest.raises(FrictionWalkError, match="no joint state near 10.000 s"):
        live.convert(msg)


def test_no_transform_at_the_stamp_is_a_tf_error(robot, poses):
    live = LiveCloud(_tf(robot, poses), "map", None, timeout=0.0)
    msg, _ = _cloud_msg(robot, poses[10.0], 30.0, np.zeros((1, 3)))
    with pytest.raises(tf2_ros.TransformException):
        live.convert(msg)


def test_a_cloud_in_the_map_frame_is_kept_as_is(robot, poses):
    live = LiveCloud(_tf(robot, poses), "map", None, timeout=0.0)
    q_ = np.full(2, 0.5, np.float32)
    cloud = FrictionCloud(np.array([[1.0, 0.0, 0.0], [1.1, 0.0, 0.0]], np.float32), np.zeros((2, 3), np.uint8),
                          np.zeros(2, np.uint8), q_, q_, "map", 5.0)
    out, origin = live.convert(cloud_to_msg(cloud))
    np.testing.assert_allclose(out.xyz, cloud.xyz)
    np.testing.assert_array_equal(origin, np.zeros(3))


def test_a_cloud_stamped_zero_that_needs_tf_is_refused(robot, poses):
    """tf reads stamp 0 as "the latest": the camera pose of now, not of the picture."""
    live = LiveCloud(_tf(robot, poses), "map", robot, timeout=0.0)
    msg, _ = _cloud_msg(robot, poses[10.0], 10.0, np.zeros((1, 3)))
    msg.header.stamp = rospy.Time(0)
    with pytest.raises(FrictionWalkError, match="stamped 0 cannot be placed"):
        live.convert(msg)
    q_ = np.full(1, 0.5, np.float32)
    in_map = FrictionCloud(np.array([[1.0, 0.0, 0.0]], np.float32), np.zeros((1, 3), np.uint8), np.zeros(1, np.uint8),
                           q_, q_, "map", 0.0)
    out, _ = live.convert(cloud_to_msg(in_map, rospy.Time(0)))  # no tf needed (no joint state yet): kept
    np.testing.assert_allclose(out.xyz, in_map.xyz)
    live.add_joint_state(_joint_state(robot, poses[10.0], 10.0))
    with pytest.raises(FrictionWalkError, match="stamped 0 cannot be placed"):
        live.convert(cloud_to_msg(in_map, rospy.Time(0)))  # the body to remove is that of stamp 0


def test_pose_at_stamp_refuses_stamp_zero_for_any_data(robot, poses):
    """The whole-body node places meshes with the same helper: a mesh stamped 0 is refused too."""
    tf = _tf(robot, poses)
    with pytest.raises(FrictionWalkError, match="a mesh stamped 0 cannot be placed"):
        pose_at_stamp(tf, "map", LEFT_OPTICAL, rospy.Time(0), rospy.Duration(0.0), "a mesh")
    pose = pose_at_stamp(tf, "map", LEFT_OPTICAL, rospy.Time.from_sec(10.0), rospy.Duration(0.0), "a mesh")
    np.testing.assert_allclose(pose, robot.link_poses(poses[10.0])[LEFT_OPTICAL], atol=1e-6)


def _neck_states(robot, q, live, pitch_at, stamps):
    """Joint states of the robot at ``q`` with the neck pitch ``pitch_at(t)`` at each stamp."""
    for t in stamps:
        qt = q.copy()
        qt[robot.q_index("neck_pitch")] = pitch_at(t)
        live.add_joint_state(_joint_state(robot, qt, t))


def _map_cloud(stamp: float):
    q_ = np.full(3, 0.5, np.float32)
    cloud = FrictionCloud(np.array([[5.0, 0.0, 0.0], [5.1, 0.0, 0.0], [5.2, 0.0, 0.0]], np.float32),
                          np.zeros((3, 3), np.uint8), np.zeros(3, np.uint8), q_, q_, "map", stamp)
    return cloud_to_msg(cloud, rospy.Time.from_sec(stamp))


def test_a_cloud_taken_while_the_neck_moves_is_dropped(robot, poses):
    """The mission turns the neck at 0.8 rad/s; the map must not take the views of the turn."""
    live = LiveCloud(_tf(robot, poses), "map", robot, timeout=0.0, max_head_speed=0.2)
    q = poses[10.0]
    # held at 1.0 rad until 10.5 s, turning down at 0.8 rad/s until 11.0 s, held again after
    pitch = lambda t: 1.0 + 0.8 * float(np.clip(t - 10.5, 0.0, 0.5))  # noqa: E731
    _neck_states(robot, q, live, pitch, np.arange(10.0, 12.0001, 0.02))  # 50 Hz, as the sim
    for stamp in (10.7, 10.9, 10.45, 11.05):  # within the turn, or within the window (0.1 s) of its ends
        with pytest.raises(HeadMoving, match="the head moved at 0.8"):
            live.convert(_map_cloud(stamp))
    assert live.moving == 4
    assert live.head_speed(10.7) == pytest.approx(0.8, rel=1e-6)
    for stamp in (10.2, 11.5):  # held: kept
        out, _ = live.convert(_map_cloud(stamp))
        assert np.isfinite(out.xyz).all() and live.head_speed(stamp) == pytest.approx(0.0, abs=1e-9)
    assert live.moving == 4


def test_a_slow_neck_or_a_moving_arm_keeps_the_cloud(robot, poses):
    live = LiveCloud(_tf(robot, poses), "map", robot, timeout=0.0, max_head_speed=0.2)
    q = poses[10.0]
    _neck_states(robot, q, live, lambda t: 1.0 + 0.1 * (t - 10.0), np.arange(10.0, 11.0001, 0.02))  # 0.1 rad/s
    live.convert(_map_cloud(10.5))
    assert live.head_speed(10.5) == pytest.approx(0.1, rel=1e-6)
    arm = LiveCloud(_tf(robot, poses), "map", robot, timeout=0.0, max_head_speed=0.2)
    for t in np.arange(10.0, 12.0001, 0.02):  # the arm swings at 0.6 rad/s, the neck is still
        arm.add_joint_state(_joint_state(robot, poses[10.0] + (t - 10.0) / 2.0 * (poses[12.0] - poses[10.0]), t))
    arm.convert(_map_cloud(11.0))
    assert arm.moving == 0 and arm.head_speed(11.0) == pytest.approx(0.0, abs=1e-9)


def test_the_head_speed_check_needs_joint_states_and_can_be_off(robot, poses):
    tf = _tf(robot, poses)
    live = LiveCloud(tf, "map", robot, timeout=0.0)
    assert live.head_speed(10.0) is None
    live.convert(_map_cloud(10.0))  # no joint state yet: nothing to judge
    off = LiveCloud(tf, "map", robot, timeout=0.0, max_head_speed=float("inf"))
    fast = lambda t: 4.0 * (t - 10.0)  # noqa: E731
    for lc in (live, off):
        _neck_states(robot, poses[10.0], lc, fast, np.arange(10.0, 11.0001, 0.02))
    with pytest.raises(HeadMoving):
        live.convert(_map_cloud(10.5))
    off.convert(_map_cloud(10.5))
    with pytest.raises(FrictionWalkError, match="no joint state near 20.000 s"):
        live.head_speed(20.0)
    # without the body filter the speed is still checked
    unfiltered = LiveCloud(tf, "map", robot, timeout=0.0, filter_body=False)
    assert unfiltered.filter is None
    _neck_states(robot, poses[10.0], unfiltered, fast, np.arange(10.0, 11.0001, 0.02))
    with pytest.raises(HeadMoving):
        unfiltered.convert(_map_cloud(10.5))
    with pytest.raises(FrictionWalkError, match="must be > 0"):
        LiveCloud(tf, "map", robot, max_head_speed=0.0)
