#!/usr/bin/env python3
"""rostest: a footstep plan on /footstep_plan becomes a /whole_body_trajectory; a failed plan
gives a clear status and no trajectory. With a /friction/mesh (in the camera's optical frame, tf
to map from a static transform), plans use the mesh: the status says so and the swing foot clears
the box the mesh shows; a mesh with a NaN vertex or in a frame tf does not know is dropped with
one error line, and plans keep what they had (the floor, then the last good mesh)."""

import sys
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from pcl_msgs.msg import PolygonMesh, Vertices
from rosgraph_msgs.msg import Log
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from friction_walk.model.robot import RobotModel
from friction_walk.msg import FootstepPlan
from friction_walk.planning.footsteps import FootstepPlan as Plan
from friction_walk.ros.conversions import transform_msg
from friction_walk.ros.footstep_planner_node import plan_to_msg
from friction_walk.ros.mesh_conversions import mesh_to_msg
from friction_walk.wholebody.meshes import box_on_floor_mesh
from friction_walk.wholebody.plans import straight_plan

CAMERA = "multisense/left_camera_optical_frame"
NODE = "/wholebody_planner"
#: the camera in map: 1.42 m up, looking forward and 37° down (optical axes: x right, y down, z ahead)
CAMERA_POSE = np.array([[0.0, -0.6, 0.8, 0.05], [-1.0, 0.0, 0.0, 0.0], [0.0, -0.8, -0.6, 1.42], [0.0, 0.0, 0.0, 1.0]])
BOX_CENTER, BOX_SIZE = (0.17, 0.1, 0.025), (0.04, 0.2, 0.05)  # 5 cm, between the left foot's placements
THROTTLE = 5.0  # [s] the node's error throttle


def wait(predicate, timeout):
    deadline = time.time() + timeout
    while not predicate() and time.time() < deadline and not rospy.is_shutdown():
        time.sleep(0.1)
    return predicate()


def left_sole_height(robot, traj):
    """Highest left sole over the trajectory, in the right sole's frame (the stance foot on z = 0
    while the left one swings): joint positions alone give it."""
    q = robot.neutral()
    index = [robot.q_index(n) for n in traj.joint_names]
    out = -np.inf
    for point in traj.points[::5]:
        q[index] = point.positions
        rel = np.linalg.solve(robot.frame_pose(q, "r_sole"), robot.frame_pose(q, "l_sole"))
        out = max(out, rel[2, 3])
    return out


class WholeBodyNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_wholebody_node", anonymous=True)
        cls.trajs, cls.status, cls.logs = [], [], []
        rospy.Subscriber("/whole_body_trajectory", JointTrajectory, cls.trajs.append)
        rospy.Subscriber("/whole_body_status", String, lambda m: cls.status.append(m.data))
        rospy.Subscriber("/rosout", Log, lambda m: m.name == NODE and cls.logs.append(m))
        cls.plans = rospy.Publisher("/footstep_plan", FootstepPlan, queue_size=1, latch=True)
        cls.meshes = rospy.Publisher("/friction/mesh", PolygonMesh, queue_size=1)
        cls.tf = tf2_ros.StaticTransformBroadcaster()
        cls.tf.sendTransform(transform_msg(CAMERA_POSE, rospy.Time.now(), "map", CAMERA))
        cls.robot = RobotModel()

    def plan(self, plan, timeout=120, refused=False):
        n_traj, n_status = len(self.trajs), len(self.status)
        self.plans.publish(plan_to_msg(plan, "map"))
        self.assertTrue(wait(lambda: len(self.status) > n_status, timeout), "no status")
        if plan.plan_found and not refused:
            self.assertTrue(wait(lambda: len(self.trajs) > n_traj, 10), f"no trajectory; status {self.status[-1]}")
        return self.status[-1]

    def log_line(self, since, text, timeout=20):
        """The node's first log line after the ``since``-th containing ``text``."""
        found = lambda: any(text in m.msg for m in self.logs[since:])  # noqa: E731
        self.assertTrue(wait(found, timeout), f"no log '{text}' in {[m.msg for m in self.logs[since:]]}")
        return next(m for m in self.logs[since:] if text in m.msg)

    def test_plan_becomes_a_trajectory(self):
        self.assertTrue(wait(lambda: self.plans.get_num_connections() > 0, 60), "the node did not subscribe")
        status = self.plan(Plan(False, reason="goal on cloth"))
        self.assertTrue(status.startswith("failed") and "goal on cloth" in status, status)
        self.assertIn("collision environment: the floor", status)
        self.assertEqual(self.trajs, [])
        plan = straight_plan(3)
        status = self.plan(plan)
        traj = self.trajs[-1]
        self.assertEqual(len(traj.joint_names), 24)
        self.assertGreater(len(traj.points), 100)
        times = [p.time_from_start.to_sec() for p in traj.points]
        self.assertTrue(all(b > a for a, b in zip(times, times[1:])))
        self.assertGreaterEqual(times[-1], plan.duration)
        self.assertTrue(status.startswith("ok") and "collision environment: the floor" in status, status)
        self.assertLess(left_sole_height(self.robot, traj), 0.05)  # over a bare floor: d_safe and a little
        # while that walk runs, a plan that does not continue it is no new walk: refused, nothing published
        n = len(self.trajs)
        status = self.plan(straight_plan(2, 0.1, first="r"), refused=True)
        self.assertTrue(status.startswith("failed: the robot is walking"), status)
        self.assertEqual(len(self.trajs), n)

    def walk_over(self):
        """Wait until the last trajectory's timetable has run out (no robot here tells the node)."""
        if self.trajs:
            last = self.trajs[-1]
            end = last.header.stamp.to_sec() + last.points[-1].time_from_start.to_sec()
            rospy.sleep(max(0.0, end - rospy.get_time() + 0.1))

    def test_plans_use_the_mesh(self):
        self.assertTrue(wait(lambda: self.meshes.get_num_connections() > 0, 60), "the node did not subscribe the mesh")
        mark = len(self.logs)
        self.plan(Plan(False, reason="no path"))
        self.log_line(mark, "failed: the footstep plan has no solution (no path)")  # its /rosout reaches us
        mesh = box_on_floor_mesh(BOX_CENTER, BOX_SIZE, spacing=0.02, frame_id="map")
        in_camera = mesh.transformed(np.linalg.inv(CAMERA_POSE), CAMERA)
        # a triangle on a NaN vertex: dropped, plans keep the floor
        bad = mesh_to_msg(in_camera, rospy.Time.now())
        bad.cloud.data = bytes(bad.cloud.data[:-16]) + np.full(4, np.nan, "<f4").tobytes()
        mark = len(self.logs)
        self.meshes.publish(bad)
        first_error = self.log_line(mark, "dropped a /friction/mesh")
        self.assertEqual(first_error.level, Log.ERROR)
        self.assertIn("not finite", first_error.msg)
        self.assertIn("plans keep the floor", first_error.msg)
        # a good one: plans use it
        mark = len(self.logs)
        self.meshes.publish(mesh_to_msg(in_camera, rospy.Time.now()))
        used = self.log_line(mark, "collision environment: mesh of")
        self.assertIn(f"mesh of {mesh.n_triangles} triangles (age", used.msg)
        plan = straight_plan(3, 0.17, first="r")  # the left foot steps over the box
        self.walk_over()
        status = self.plan(plan)
        self.assertTrue(status.startswith("ok"), status)
        self.assertIn(f"collision environment: mesh of {mesh.n_triangles} triangles (age", status)
        traj = self.trajs[-1]
        self.assertGreaterEqual(traj.points[-1].time_from_start.to_sec(), plan.duration)
        self.assertGreater(left_sole_height(self.robot, traj), BOX_SIZE[2] + 0.02)  # over the box, with d_safe
        # a mesh in a frame tf does not know: dropped, plans keep the last good mesh
        rospy.sleep(max(0.0, THROTTLE + 0.5 - (rospy.get_time() - first_error.header.stamp.to_sec())))
        mark = len(self.logs)
        self.meshes.publish(mesh_to_msg(box_on_floor_mesh(BOX_CENTER, BOX_SIZE, frame_id="nowhere"), rospy.Time.now()))
        self.assertIn("nowhere", self.log_line(mark, "dropped a /friction/mesh").msg)
        empty = PolygonMesh(cloud=bad.cloud, polygons=[])
        empty.header.frame_id = CAMERA
        self.meshes.publish(empty)
        status = self.plan(Plan(False, reason="no path"))
        self.assertIn(f"collision environment: mesh of {mesh.n_triangles} triangles (age", status)


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "wholebody_node", WholeBodyNodeTest, sys.argv)
