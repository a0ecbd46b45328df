"""The footstep planner as a ROS node.

Keeps the newest ``/friction/cloud`` (transformed into ``~frame_id``, default ``map``), answers
``~plan`` (friction_walk/PlanFootsteps: start and goal stances -> plan with status and reason), and
publishes every plan on ``/footstep_plan`` and as sole polygons on ``/footstep_markers``
(visualization_msgs/MarkerArray, coloured by the friction under each sole). A plan uses the cloud
that was newest when the request arrived, even if another one comes in while it plans.
"""

from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.model.dimensions import sole_size
from friction_walk.msg import FootstepPlan as FootstepPlanMsg
from friction_walk.msg import FootstepStance
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.planning.planner import FootstepPlanner
from friction_walk.planning.scenario_planning import PLANNERS, default_oracle
from friction_walk.ros.cloud_conversions import msg_to_cloud
from friction_walk.ros.conversions import transform_matrix
from friction_walk.ros.params import get_param, run_node
from friction_walk.scenario import FootPose, Stance
from friction_walk.srv import PlanFootsteps, PlanFootstepsResponse


def plan_to_msg(plan: FootstepPlan, frame_id: str) -> FootstepPlanMsg:
    msg = FootstepPlanMsg(plan_found=plan.plan_found, reason=plan.reason, cost=plan.cost if plan.plan_found else -1.0,
                          epsilon=plan.epsilon if plan.plan_found else -1.0, expansions=plan.expansions,
                          planning_time=plan.planning_time_s)
    msg.header.stamp, msg.header.frame_id = rospy.Time.now(), frame_id
    for s in plan.stances:
        st = FootstepStance(left_in_contact=s.left is not None, right_in_contact=s.right is not None,
                            timing=list(s.timing))
        if s.left:
            st.left.x, st.left.y, st.left.theta = s.left.x, s.left.y, s.left.yaw
        if s.right:
            st.right.x, st.right.y, st.right.theta = s.right.x, s.right.y, s.right.yaw
        msg.stances.append(st)
    return msg


def plan_markers(plan: FootstepPlan, frame_id: str, sole: tuple[float, float]) -> MarkerArray:
    out = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
    for i, (side, f) in enumerate(plan.footsteps()):
        m = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns=f"{side}_soles", id=i + 1)
        m.header.frame_id = frame_id
        m.pose.orientation.w = 1.0
        m.scale.x = 0.01
        q = min(1.0, f.friction) if np.isfinite(f.friction) else 1.0
        m.color = ColorRGBA(r=1.0 - q, g=q, b=0.2 if side == "l" else 0.8, a=1.0)
        corners = FootPose(f.x, f.y, f.yaw).corners(sole)
        m.points = [Point(x=float(c[0]), y=float(c[1]), z=f.z + 0.005) for c in [*corners, corners[0]]]
        out.markers.append(m)
    return out


class FootstepPlannerNode:
    def __init__(self) -> None:
        self.frame_id = get_param("~frame_id", "map", lambda f: bool(f), "a frame name")
        planner = get_param("~planner", "friction", lambda p: p in PLANNERS, f"one of {', '.join(PLANNERS)}")
        self.config = load_planner_config()
        budget = get_param("~time_budget", float(self.config.search.time_budget), lambda t: t > 0, "> 0 s")
        from dataclasses import replace

        self.config = replace(self.config, search=replace(self.config.search, time_budget=budget))
        self.blind = planner == "blind"
        # clouds from the robot's camera miss the ground its body hides around the feet (start_region.py)
        self.from_camera = get_param("~assume_ground_under_feet", True)
        self.sole = sole_size()
        self.oracle = default_oracle(config=self.config)
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self._cloud: FrictionCloud | None = None
        self._lock = threading.Lock()
        self.pub_plan = rospy.Publisher("/footstep_plan", FootstepPlanMsg, queue_size=1, latch=True)
        self.pub_markers = rospy.Publisher("/footstep_markers", MarkerArray, queue_size=1, latch=True)
        rospy.Subscriber("/friction/cloud", PointCloud2, self._on_cloud, queue_size=1, buff_size=2 ** 26)
        self.service = rospy.Service("~plan", PlanFootsteps, self._on_plan)
        rospy.loginfo("footstep_planner: %s planner in frame %s, budget %.1f s", planner, self.frame_id, budget)

    def _on_cloud(self, msg: PointCloud2) -> None:
        try:
            cloud = msg_to_cloud(msg)
            if cloud.frame_id != self.frame_id:
                t = self.tf.lookup_transform(self.frame_id, cloud.frame_id, msg.header.stamp, rospy.Duration(0.5))
                cloud = cloud.transformed(transform_matrix(t), self.frame_id)
        except (FrictionWalkError, tf2_ros.TransformException) as exc:
            rospy.logerr_throttle(5.0, f"footstep_planner: dropped a cloud: {exc}")
            return
        with self._lock:
            self._cloud = cloud

    def _on_plan(self, req) -> PlanFootstepsResponse:
        with self._lock:
            cloud = self._cloud  # the plan uses this cloud even if a newer one arrives meanwhile
        if cloud is None:
            plan = FootstepPlan(False, reason="no /friction/cloud received yet: start perception or publish a cloud")
        else:
            start = Stance(FootPose(req.start_left.x, req.start_left.y, req.start_left.theta),
                           FootPose(req.start_right.x, req.start_right.y, req.start_right.theta))
            goal = Stance(FootPose(req.goal_left.x, req.goal_left.y, req.goal_left.theta),
                          FootPose(req.goal_right.x, req.goal_right.y, req.goal_right.theta))
            try:
                planner = FootstepPlanner(cloud, self.oracle, self.config, self.sole, blind=self.blind,
                                          fill_start=self.from_camera)
                plan = planner.plan(start, goal)
            except FrictionWalkError as exc:
                plan = FootstepPlan(False, reason=str(exc))
        msg = plan_to_msg(plan, self.frame_id)
        self.pub_plan.publish(msg)
        self.pub_markers.publish(plan_markers(plan, self.frame_id, self.sole))
        log = rospy.loginfo if plan.plan_found else rospy.logwarn
        log("footstep_planner: %s", f"{len(plan.stances)} stances, cost {plan.cost:.0f}" if plan.plan_found
            else f"no plan: {plan.reason}")
        return PlanFootstepsResponse(plan=msg)


def main() -> None:
    run_node("footstep_planner", FootstepPlannerNode)
