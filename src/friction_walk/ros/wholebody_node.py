"""The whole-body planner as a ROS node: a footstep plan in, a joint trajectory out.

Subscribes ``/footstep_plan`` (friction_walk/FootstepPlan, as the footstep planner node publishes
it); for each found plan runs optimization → interpolation → stabilization in a worker thread and
publishes ``/whole_body_trajectory`` (trajectory_msgs/JointTrajectory; header.stamp = its time 0,
``~start_delay`` s ahead, so that the robot starts it on time), the footsteps it walks on
``/whole_body_segment`` (friction_walk/WalkSegment: each stance's (dt, dt') as executed, stamped
when the first begins) and a one-line status on ``/whole_body_status`` ("ok: ..." or "failed:
<reason>", both ending in "collision environment: ...").

**Replans of a walk** (receding horizon, issue 22; receding_horizon.py): a plan whose first stance
is a later double support of the walk running now (same feet within 1 mm and 1 mrad) continues
that walk. Its whole body is planned from the running one's waypoint at that stance, over its first
``~wholebody_steps`` footsteps (0: all), stitched on (continuous in position and velocity,
``~blend`` s of blend) and published with the running trajectory's stamp, which the sim splices in.
A replan ready late is joined on later in its seam's double support, at least ``~seam_margin``
s ahead and before its midstance; one that is later still is refused ("failed: the replan ...
is not joined on"): the running plan goes on. While a walk runs, a plan that does not continue it
is refused too ("failed: the robot is walking ..."): a new walk is planned from standing on its
first stance, and started mid-step it threw the robot over (a second replan from a seam already
passed did, live).

**Halting** (``~halt``, std_srvs/Trigger; receding_horizon.halt): the running walk stops in the
first double support it can still stop in and stands (``~halt_hold_s``) there; replans from that
stance join on while it stands. The mission calls it when a replan finds no plan: the ground
ahead may have become unusable, and the next step of the running plan may lead there.

With ``~look_ahead`` (default false; bringup sets it with ``replan``) the head looks at the steps
ahead while walking (wholebody/gaze.py), so that the map the replans plan on keeps improving.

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

import numpy as np
import rospy
import tf2_ros
from std_msgs.msg import String
from std_srvs.srv import Trigger, TriggerResponse
from trajectory_msgs.msg import JointTrajectory

from friction_walk.errors import FrictionWalkError
from friction_walk.model.leg_ik import LegIKError
from friction_walk.msg import FootstepPlan as FootstepPlanMsg
from friction_walk.msg import WalkSegment
from friction_walk.planning.footsteps import FootstepPlan, PlannedStance
from friction_walk.ros.conversions import MessageError, pose_at_stamp, stance_from_msg, stance_to_msg, trajectory_to_msg
from friction_walk.ros.mesh_conversions import MESH_TYPE, mesh_from_serialized
from friction_walk.ros.params import get_param, run_node
from friction_walk.receding_horizon import (RecedingHorizonParams, Segment, both_soles_until, halt, join,
                                            timings_of, truncated)
from friction_walk.scenario import load_scenario
from friction_walk.wholebody.environment import Environment, TriangleMesh
from friction_walk.wholebody.stitching import StitchError


def plan_from_msg(msg: FootstepPlanMsg) -> FootstepPlan:
    return FootstepPlan(msg.plan_found, tuple(stance_from_msg(s) for s in msg.stances), msg.cost, msg.epsilon,
                        msg.expansions, msg.planning_time, msg.reason)


def _same_stance(a: PlannedStance, b: PlannedStance) -> bool:
    """Both feet down at the same poses (1 mm, 1 mrad)."""
    def close(p, q) -> bool:
        return abs(p.x - q.x) < 1e-3 and abs(p.y - q.y) < 1e-3 and abs(np.angle(np.exp(1j * (p.yaw - q.yaw)))) < 1e-3

    return a.double_support and b.double_support and close(a.left, b.left) and close(a.right, b.right)


class _Walk:
    """The walk the robot executes: its trajectory's stamp (time 0), the trajectory as published
    and the segment of the plan that runs last in it."""

    def __init__(self, stamp: rospy.Time, trajectory, segment: Segment) -> None:
        self.stamp, self.trajectory, self.segment = stamp, trajectory, segment

    def clock(self) -> float:
        """[s] now on the trajectory's clock."""
        return rospy.get_time() - self.stamp.to_sec()

    def continued_at(self, plan: FootstepPlan, margin: float) -> int | None:
        """The stance of the running segment that ``plan`` starts from, if it continues this walk:
        a later double support (or a halted robot's stance) whose both soles are down for at least
        ``margin`` s more."""
        now = self.clock()
        if not plan.stances or now > self.trajectory.duration:
            return None
        stances = self.segment.plan.stances
        # stance 0 of a walking segment is where it took over (or the walk's start): a plan from there
        # is a new walk; a halted robot stands on its stance 0, and replans start there
        first = 0 if "halt" in self.segment.plan.extra else 1
        return next((k for k in range(first, len(stances)) if _same_stance(stances[k], plan.stances[0])
                     and both_soles_until(self.segment, k) > now + margin), None)


class WholeBodyNode:
    def __init__(self) -> None:
        from friction_walk.wholebody.params import load_wholebody_params
        from friction_walk.wholebody.pipeline import WholeBodyPlanner

        path = get_param("~scenario", "")
        self.frame_id = get_param("~frame_id", "map", lambda f: bool(f), "a frame name")
        self.use_mesh = get_param("~use_mesh", True)
        self.start_delay = get_param("~start_delay", 0.5, lambda v: v >= 0, ">= 0 s")
        steps = get_param("~wholebody_steps", 4, lambda v: v >= 0, ">= 0 (0: the whole plan)")
        self.wholebody_steps = steps or None
        self.blend = get_param("~blend", 0.6, lambda v: v >= 0, ">= 0 s")
        self.seam_margin = get_param("~seam_margin", 0.25, lambda v: v >= 0, ">= 0 s")
        self.halting = RecedingHorizonParams(
            blend_s=self.blend, halt_hold_s=get_param("~halt_hold_s", 3.0, lambda v: v > 0, "> 0 s"),
            halt_lead_s=self.seam_margin)
        self._walk: _Walk | None = None
        self._planner_lock = threading.Lock()  # plans and halts take turns with the planner
        scenario = load_scenario(path) if path else None
        look = get_param("~look_ahead", False)
        self.planner = WholeBodyPlanner(params=load_wholebody_params().looking_ahead(look), scenario=scenario)
        n = len(self.planner.environment.boxes) - 1
        self._obstacles = f" and {n} obstacles of {path}" if n else ""
        self._boxes = "the floor" + self._obstacles
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self._mesh: tuple[TriangleMesh, float] | None = None  # in ~frame_id, with the time it arrived
        self._mesh_lock = threading.Lock()
        self.pub_traj = rospy.Publisher("/whole_body_trajectory", JointTrajectory, queue_size=1, latch=True)
        self.pub_status = rospy.Publisher("/whole_body_status", String, queue_size=1, latch=True)
        self.pub_segment = rospy.Publisher("/whole_body_segment", WalkSegment, queue_size=1, latch=True)
        self._pending: FootstepPlanMsg | None = None
        self._event = threading.Condition()
        if self.use_mesh:  # raw bytes: mesh_conversions.py says why
            rospy.Subscriber("/friction/mesh", rospy.AnyMsg, self._on_mesh, queue_size=1, buff_size=2 ** 27)
        rospy.Subscriber("/footstep_plan", FootstepPlanMsg, self._on_plan, queue_size=1)
        rospy.Service("~halt", Trigger, self._on_halt)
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
                with self._planner_lock:
                    self._plan(msg)

    def _plan(self, msg: FootstepPlanMsg) -> None:
        environment, described = self._environment(msg.header.frame_id)
        where = f"collision environment: {described}"
        if not msg.plan_found:
            self._status(f"failed: the footstep plan has no solution ({msg.reason}); {where}")
            return
        plan = plan_from_msg(msg)
        walk = self._walk
        k = walk.continued_at(plan, self.seam_margin) if walk is not None else None
        if k is not None:
            self._replan(msg.header.frame_id, walk, k, plan, environment, where)
            return
        left = walk.trajectory.duration - walk.clock() if walk is not None else 0.0
        if left > 0.0:
            self._status(f"failed: the robot is walking ({left:.1f} s of its trajectory left) and this plan does not "
                         f"start from a double support of it ahead; plan again from where it will stand; {where}")
            return
        rospy.loginfo("wholebody: planning %d stances; %s", len(msg.stances), where)
        try:
            result = self.planner.plan(plan, environment=environment)
        except FrictionWalkError as exc:
            self._status(f"failed: {exc}; {where}")
            return
        stamp = rospy.Time.now() + rospy.Duration.from_sec(self.start_delay)
        self.pub_traj.publish(trajectory_to_msg(result.trajectory, stamp))
        self._walk = _Walk(stamp, result.trajectory, Segment(plan, result, 0.0))
        self._publish_segment(self._walk, msg.header.frame_id)
        self._status(f"ok: trajectory of {result.duration:.1f} s, {len(result.times)} points, "
                     f"cost {result.cost:.0f}, RCOF {result.rcof:.3f}, stabilized={result.stabilized}; {where}")

    def _replan(self, frame: str, walk: _Walk, k: int, plan: FootstepPlan, environment, where: str) -> None:
        """Continue ``walk`` from stance ``k`` of its segment with ``plan`` (module docstring)."""
        running = walk.segment
        plan = truncated(plan, self.wholebody_steps)
        rospy.loginfo("wholebody: replanning %d stances from stance %d (%.2f s ahead); %s", len(plan.stances), k,
                      running.replan_from(k).at - walk.clock(), where)
        try:
            start = running.replan_from(k)
            result = self.planner.plan(plan, q_start=start.q, environment=environment, running=start.waist)
            if not result.sqp.converged:
                raise FrictionWalkError(f"the whole-body optimization did not converge ({result.sqp.status})")
            nxt = join(walk.trajectory, running, k, plan, result, self.blend, self.planner.ik,
                       earliest=walk.clock() + self.seam_margin)  # ready late: later in that double support
            seam = nxt.joined_at
            ahead = seam - walk.clock()
        except (FrictionWalkError, StitchError, LegIKError) as exc:
            self._status(f"failed: the replan from stance {k} is not joined on (the running plan goes on): "
                         f"{str(exc).rstrip('.')}; {where}")
            return
        self.pub_traj.publish(trajectory_to_msg(nxt.trajectory, walk.stamp))
        self._walk = _Walk(walk.stamp, nxt.trajectory, nxt)
        self._publish_segment(self._walk, frame)
        self._status(f"ok: replan of {len(plan.stances)} stances joined on {ahead:.2f} s ahead, at {seam:.2f} s "
                     f"into the walk (trajectory of {nxt.trajectory.duration:.1f} s in all), RCOF {result.rcof:.3f}; "
                     f"{where}")

    def _on_halt(self, _req) -> TriggerResponse:
        with self._planner_lock:
            walk = self._walk
            if walk is None or walk.clock() > walk.trajectory.duration:
                return TriggerResponse(success=False, message="no walk is running")

            def stand(held, q):
                body = self.planner.plan(held, q_start=q)
                return body if body.sqp.converged else f"cannot plan standing ({body.sqp.status})"

            made = halt(walk.trajectory, walk.segment, walk.clock(), stand, self.planner.ik, self.halting)
            if isinstance(made, str):
                self._status(f"failed: cannot halt: {made}")
                return TriggerResponse(success=False, message=made)
            self.pub_traj.publish(trajectory_to_msg(made.trajectory, walk.stamp))
            self._walk = _Walk(walk.stamp, made.trajectory, made)
            self._publish_segment(self._walk, self.frame_id)
        text = f"halting at {made.offset:.2f} s into the walk, standing {self.halting.halt_hold_s:.1f} s"
        self._status(f"ok: {text}")
        return TriggerResponse(success=True, message=text)

    def _publish_segment(self, walk: _Walk, frame: str) -> None:
        seg = walk.segment
        msg = WalkSegment(trajectory_stamp=walk.stamp, truncated="truncated_from" in seg.plan.extra)
        msg.header.stamp = walk.stamp + rospy.Duration.from_sec(seg.stance_start(0))
        msg.header.frame_id = frame or self.frame_id
        msg.stances = [stance_to_msg(st, timing) for st, timing in zip(seg.plan.stances, timings_of(seg.wholebody))]
        self.pub_segment.publish(msg)

    def _status(self, text: str) -> None:
        (rospy.loginfo if text.startswith("ok") else rospy.logerr)("wholebody: %s", text)
        self.pub_status.publish(String(data=text))


def main() -> None:
    run_node("wholebody_planner", WholeBodyNode)
