"""The whole-body planner as a ROS node: a footstep plan in, a joint trajectory out.

Subscribes ``/footstep_plan`` (friction_walk/FootstepPlan, as the footstep planner node publishes
it); for each found plan runs optimization → interpolation → stabilization in a worker thread and
publishes ``/whole_body_trajectory`` (trajectory_msgs/JointTrajectory, times from the plan's start)
and a one-line status on ``/whole_body_status`` ("ok: ..." or "failed: <reason>", both ending in
"collision environment: ...").

The collision environment is the floor, the obstacles of ``~scenario`` if one is given, and, with
``~use_mesh`` (default true), the newest ``/friction/mesh`` (pcl_msgs/PolygonMesh from the mesh
node) transformed by tf into ``~frame_id`` (default ``map``, the frame the footstep planner plans
in) at the mesh's stamp (a mesh stamped 0 in another frame is refused: tf would give the latest
pose, not the camera's at capture). Until a mesh arrives, plans use the floor (and scenario
obstacles). A mesh that cannot be used (empty, NaN vertices, no transform) gets one throttled error and is dropped;
plans keep the last good one.
"""

from __future__ import annotations

import threading

import rospy
import tf2_ros
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from friction_walk.errors import FrictionWalkError
from friction_walk.msg import FootstepPlan as FootstepPlanMsg
from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.ros.conversions import MessageError, pose_at_stamp, trajectory_to_msg
from friction_walk.ros.mesh_conversions import MESH_TYPE, mesh_from_serialized
from friction_walk.ros.params import get_param, run_node
from friction_walk.scenario import load_scenario
from friction_walk.wholebody.environment import Environment, TriangleMesh


def plan_from_msg(msg: FootstepPlanMsg) -> FootstepPlan:
    stances = []
    for s in msg.stances:
        left = FootPlacement(s.left.x, s.left.y, s.left.theta) if s.left_in_contact else None
        right = FootPlacement(s.right.x, s.right.y, s.right.theta) if s.right_in_contact else None
        stances.append(PlannedStance(left, right, (float(s.timing[0]), float(s.timing[1]))))
    return FootstepPlan(msg.plan_found, tuple(stances), msg.cost, msg.epsilon, msg.expansions, msg.planning_time,
                        msg.reason)


class WholeBodyNode:
    def __init__(self) -> None:
        from friction_walk.wholebody.pipeline import WholeBodyPlanner

        path = get_param("~scenario", "")
        self.frame_id = get_param("~frame_id", "map", lambda f: bool(f), "a frame name")
        self.use_mesh = get_param("~use_mesh", True)
        scenario = load_scenario(path) if path else None
        self.planner = WholeBodyPlanner(scenario=scenario)
        n = len(self.planner.environment.boxes) - 1
        self._obstacles = f" and {n} obstacles of {path}" if n else ""
        self._boxes = "the floor" + self._obstacles
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self._mesh: tuple[TriangleMesh, float] | None = None  # in ~frame_id, with the time it arrived
        self._mesh_lock = threading.Lock()
        self.pub_traj = rospy.Publisher("/whole_body_trajectory", JointTrajectory, queue_size=1, latch=True)
        self.pub_status = rospy.Publisher("/whole_body_status", String, queue_size=1, latch=True)
        self._pending: FootstepPlanMsg | None = None
        self._event = threading.Condition()
        if self.use_mesh:  # raw bytes: mesh_conversions.py says why
            rospy.Subscriber("/friction/mesh", rospy.AnyMsg, self._on_mesh, queue_size=1, buff_size=2 ** 27)
        rospy.Subscriber("/footstep_plan", FootstepPlanMsg, self._on_plan, queue_size=1)
        threading.Thread(target=self._run, name="wholebody", daemon=True).start()
        rospy.loginfo("wholebody: ready in frame %s (collision environment: %s%s)", self.frame_id, self._boxes,
                      "; the newest /friction/mesh once one arrives" if self.use_mesh else "; ~use_mesh is false")

    def _on_mesh(self, msg: rospy.AnyMsg) -> None:
        try:
            kind = getattr(msg, "_connection_header", {}).get("type", MESH_TYPE)
            if kind != MESH_TYPE:
                raise MessageError(f"/friction/mesh is a {kind}, expected a {MESH_TYPE}")
            mesh = mesh_from_serialized(msg._buff)
            if mesh.frame_id != self.frame_id:
                pose = pose_at_stamp(self.tf, self.frame_id, mesh.frame_id, rospy.Time.from_sec(mesh.stamp),
                                     rospy.Duration(0.5), "a mesh")
                mesh = mesh.transformed(pose, self.frame_id)
        except (FrictionWalkError, tf2_ros.TransformException) as exc:
            reason = str(exc).strip().rstrip(".")
            with self._mesh_lock:
                starting = self._mesh is None
            if starting and isinstance(exc, tf2_ros.TransformException):  # tf has not filled in yet
                rospy.logwarn_throttle(5.0, f"wholebody: waiting for tf; dropped a /friction/mesh: {reason}")
            else:
                rospy.logerr_throttle(5.0, f"wholebody: dropped a /friction/mesh: {reason}; plans keep "
                                           f"{self._environment()[1]}")
            return
        with self._mesh_lock:
            first, self._mesh = self._mesh is None, (mesh, rospy.get_time())
        if first:
            rospy.loginfo("wholebody: collision environment: %s", self._environment()[1])

    def _environment(self, plan_frame: str = "") -> tuple[Environment, str]:
        """The environment for a plan in ``plan_frame`` ('' = ~frame_id) and its one-line description."""
        with self._mesh_lock:
            latest = self._mesh
        base = self.planner.environment
        if latest is None:
            return base, self._boxes
        mesh, arrived = latest
        if plan_frame and plan_frame != self.frame_id:
            return base, f"{self._boxes} (the plan is in {plan_frame}, the mesh in {self.frame_id})"
        age = rospy.get_time() - (mesh.stamp or arrived)
        return base.with_meshes(mesh), f"mesh of {mesh.n_triangles} triangles (age {age:.1f} s){self._obstacles}"

    def _on_plan(self, msg: FootstepPlanMsg) -> None:
        with self._event:
            self._pending = msg  # newest wins
            self._event.notify()

    def _run(self) -> None:
        while not rospy.is_shutdown():
            with self._event:
                while self._pending is None and not rospy.is_shutdown():
                    self._event.wait(0.5)
                msg, self._pending = self._pending, None
            if msg is not None:
                self._plan(msg)

    def _plan(self, msg: FootstepPlanMsg) -> None:
        environment, described = self._environment(msg.header.frame_id)
        where = f"collision environment: {described}"
        if not msg.plan_found:
            self._status(f"failed: the footstep plan has no solution ({msg.reason}); {where}")
            return
        rospy.loginfo("wholebody: planning %d stances; %s", len(msg.stances), where)
        try:
            result = self.planner.plan(plan_from_msg(msg), environment=environment)
        except FrictionWalkError as exc:
            self._status(f"failed: {exc}; {where}")
            return
        self.pub_traj.publish(trajectory_to_msg(result.trajectory, rospy.Time.now()))
        self._status(f"ok: trajectory of {result.duration:.1f} s, {len(result.times)} points, "
                     f"cost {result.cost:.0f}, RCOF {result.rcof:.3f}, stabilized={result.stabilized}; {where}")

    def _status(self, text: str) -> None:
        (rospy.loginfo if text.startswith("ok") else rospy.logerr)("wholebody: %s", text)
        self.pub_status.publish(String(data=text))


def main() -> None:
    run_node("wholebody_planner", WholeBodyNode)
