"""The footstep planner as a ROS node.

Fuses every ``/friction/cloud`` into a friction map in ``~frame_id`` (default ``map``;
planning/friction_map.py), answers ``~plan`` (friction_walk/PlanFootsteps: start and goal stances,
and optionally the sole the first step must lift, ``lift_first``: a walking robot's replan, or
for a standing robot the Q its last plan read under each start sole, ``start_*_friction``, which
the ground under a loaded sole keeps -> plan with status and reason), and publishes every plan on
``/footstep_plan`` and as sole polygons on ``/footstep_markers`` (visualization_msgs/MarkerArray,
coloured by the friction under each sole). A plan uses the map as it was when the request arrived (also published, latched, on
``~map_cloud``), even if clouds come in while it plans.

Each cloud, on arrival:

1. is dropped if it was taken while the neck moved: when the head joints (neck yaw and pitch, from
   ``/joint_states``) moved faster than ``~max_head_speed`` (default 0.2 rad/s; 0 = no check)
   within 0.1 s of its stamp (ros/live_cloud.py says why; one throttled info line). During a
   head scan the mission turns the neck at 0.8 rad/s and waits for a view taken after it settled;
2. is transformed by tf into ``~frame_id`` at its stamp (the camera's pose when it took the picture);
3. loses the robot's own body (``~self_filter``, default true): the points inside the URDF's
   visual primitives (perception/self_filter.py, grown by ``~self_filter_padding``, default
   0.03 m, and the pixels within ``~self_filter_image_margin`` of its silhouette, default 0.03 of
   the image width: SegNet reads them partly from the body) with the robot as it was at the
   cloud's stamp: the joint angles from ``/joint_states`` and the base pose from tf
   (ros/live_cloud.py, which says why this happens here and not in the perception node). Until
   a first joint state arrives (a cloud from a bag or a test, no robot) clouds are fused
   unfiltered (one warning); a cloud no joint state covers is dropped (one throttled error);
4. is fused into the map (planning/friction_map.py): per voxel, every cloud that observed it; a
   voxel no cloud observed for ``~map_max_age`` (default 60 s, by stamps) before the newest is
   forgotten, and at most ``~map_max_voxels`` (default 10^6) are kept; voxels of
   ``~map_voxel_size`` (default the planner's ``cloud_spacing``, 0.01 m) by ``~map_policy``:
   ``fuse`` (default) fuses the class probabilities of every view that saw the voxel (at the
   planner's ``eta``, config/planner.yaml), so one view's noise does not decide a voxel alone,
   each view weighing exp(-age / ``~map_recency``) behind the newest (default 2 s; 0 = all alike),
   so that where the world changed (a towel dropped) the new views outweigh the old ones, and
   ``~map_change_views`` (default 0 = off; e.g. 2) consecutive views that contradict a voxel's pool
   (total variation above ``~map_change_distance``, default 0.5) and agree with each other replace
   it, while a segmentation's flicker stays pooled (friction that comes back, a towel picked up,
   shows after 2 views instead of ~6 s of them; planning/friction_map.py says why it is off);
   ``nearest`` (to the camera), ``newest`` or ``lowest`` (friction) let one observation win. The
   ground a walking robot has left keeps its fused reading (the body hides it from the camera),
   so a halted robot or a replan's start is read on the views of it from before.

Plans read the friction under a sole by ``~sole_friction`` (default config/planner.yaml's
``terrain.sole_friction``; DESIGN.md section 4): ``mixture``, the (1-eta)-quantile of the class
probabilities averaged over the sole's points (a cloud without probabilities falls back to the
minimum), or ``minimum``, the lowest per-point quantile, optionally after a closing of radius
``~friction_closing`` (default config/planner.yaml's, 0 = none: planning/friction_closing.py) that
drops low-friction specks too small for a segmentation to resolve. The closing only makes sense
before a minimum (the mixture averages such specks already), so ``~friction_closing`` > 0 with
``~sole_friction`` ``mixture`` is a start-up error (one line), not silently changed. Under the
mixture a point whose zero-friction probability is at least ``~zero_veto`` (default
config/planner.yaml's ``terrain.zero_veto``, 1.0: certain ground only) gives every sole over it
Q = 0. Labels from the sim's ground truth are certain, so there the only mixing is a voxel that
straddles a border or a view taken before the world changed: bringup sets 0.5 with
``perception:=ground-truth`` (a voxel mostly cloth is cloth). ``~zero_border`` [m] (default
config/planner.yaml's ``terrain.zero_border``, 0 = off) grows every region the map reads as
zero-friction (planning/zero_border.py) by that much, and its points veto too: a segmentation's
soft probabilities blur a cloth's border, so bringup sets ``SEGMENTATION_ZERO_BORDER`` (0.03 m)
with ``perception:=segnet``.
Costs and timings come from ``~oracle`` (default config/planner.yaml's ``oracle.kind``: ``tables``,
the whole-body pipeline's tables at ``~oracle_tables``, default ``oracle.tables``; or ``physical``).

After each cloud fused the node publishes ``~map_info`` (friction_walk/FrictionMapInfo, latched:
the stamps of the clouds fused within ``~map_max_age``), which the mission node waits on during its head scan.

With ``~friction_memory`` (a file path; default '' = none; knowledge/friction_memory.py, created
where it does not exist) plans believe what executed steps taught: the material posteriors, and
caps where a place held less than its looks. Each ``/friction/contact_observations``
(friction_walk/ContactObservations, from the sim or a robot's contact estimator) is learned: the
class mixture under each sole is taken from the map where the message has none, the file is saved,
and ``~memory_markers`` (visualization_msgs/MarkerArray, latched) shows the capped cells and the
places soles touched in rviz.

Operator corrections (knowledge/corrections.py): ``/friction/set_region_material``
(friction_walk/SetRegionMaterial: a polygon in ``map`` and a material, or "clear") makes every map
point inside the region that material for sure until cleared; ``~corrections`` (a YAML file,
default '' = none) gives the ones to start with. A refused correction (unknown material, a polygon
that crosses itself or has no area, another frame) answers success false with one line and
changes nothing. Plans, ``~map_cloud`` and ``~correction_markers`` (visualization_msgs/MarkerArray,
latched: each region's outline and material) use them.

``~check`` (friction_walk/CheckFootsteps: the stances a running plan has yet to walk, from the one
the robot is in) judges them on the newest map as the search judged them (planning/plan_check.py)
and answers the first stance whose next step no longer holds, and why (-1: all hold): the mission
asks it after each new map while the robot walks, so a plan made a moment before the world changed
is replaced before the robot reaches the change.

With ``~failed_plan_dir`` (a folder; default '' = off) each failed plan's map and request are
written there (``failed_plan_<wall clock>_map<map stamp>.npz``, planning/plan_request.py), and
``python -m friction_walk replan FILE`` plans it again offline with a picture: a live failure
depends on the map of that instant, which no later run reproduces.
"""

from __future__ import annotations

import datetime
import threading
from dataclasses import fields
from pathlib import Path

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from friction_walk.errors import FrictionWalkError
from friction_walk.knowledge.corrections import apply_corrections
from friction_walk.model.dimensions import sole_size
from friction_walk.model.robot import RobotModel
from friction_walk.msg import FootstepPlan as FootstepPlanMsg
from friction_walk.msg import ContactObservations, FrictionMapInfo
from friction_walk.perception.self_filter import IMAGE_MARGIN, PADDING
from friction_walk.planning.config import ORACLE_KINDS, load_planner_config
from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.planning.friction_map import POLICIES, FrictionMap, FrictionMapParams
from friction_walk.planning.plan_check import check_plan
from friction_walk.planning.plan_request import PlanRequest, configured, save_plan_request
from friction_walk.planning.planner import FootstepPlanner
from friction_walk.planning.scenario_planning import PLANNERS, default_oracle, warm_up
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.ros.contact_messages import footsteps_from_msg
from friction_walk.ros.conversions import MessageError, stance_from_msg, stance_to_msg
from friction_walk.ros.correction_markers import correction_markers
from friction_walk.ros.memory_markers import memory_markers
from friction_walk.planning.terrain import SOLE_FRICTION_RULES
from friction_walk.receding_horizon import CapsBesides
from friction_walk.ros.live_cloud import MAX_HEAD_SPEED, HeadMoving, LiveCloud
from friction_walk.ros.params import ParameterError, get_param, run_node
from friction_walk.scenario import FootPose, Stance
from friction_walk.srv import (CheckFootsteps, CheckFootstepsResponse, PlanFootsteps, PlanFootstepsResponse,
                               SetRegionMaterial, SetRegionMaterialResponse)


def plan_to_msg(plan: FootstepPlan, frame_id: str) -> FootstepPlanMsg:
    msg = FootstepPlanMsg(plan_found=plan.plan_found, reason=plan.reason, cost=plan.cost if plan.plan_found else -1.0,
                          epsilon=plan.epsilon if plan.plan_found else -1.0, expansions=plan.expansions,
                          planning_time=plan.planning_time_s)
    msg.header.stamp, msg.header.frame_id = rospy.Time.now(), frame_id
    msg.stances = [stance_to_msg(s) for s in plan.stances]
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
        closing = get_param("~friction_closing", float(self.config.terrain.friction_closing), lambda r: r >= 0,
                            ">= 0 m")
        sole_rule = get_param("~sole_friction", str(self.config.terrain.sole_friction),
                              lambda r: r in SOLE_FRICTION_RULES, f"one of {', '.join(SOLE_FRICTION_RULES)}")
        zero_veto = get_param("~zero_veto", float(self.config.terrain.zero_veto), lambda v: v > 0.0,
                              "> 0 (> 1 turns the veto off)")
        zero_border = get_param("~zero_border", float(self.config.terrain.zero_border), lambda b: b >= 0.0,
                                ">= 0 m (0 = off)")
        if zero_border > 0.0 and zero_veto > 1.0:
            raise ParameterError(f"parameter {rospy.resolve_name('~zero_border')} = {zero_border} acts through the "
                                 f"zero-friction veto, which {rospy.resolve_name('~zero_veto')} = {zero_veto} turns "
                                 f"off: set one or the other")
        if closing > 0.0 and sole_rule != "minimum":
            raise ParameterError(f"parameter {rospy.resolve_name('~friction_closing')} = {closing} needs "
                                 f"{rospy.resolve_name('~sole_friction')} minimum (it closes the per-point quantiles "
                                 f"before their minimum; the sole {sole_rule} needs no closing): set one or the other")
        oracle_kind = get_param("~oracle", self.config.oracle_kind, lambda k: k in ORACLE_KINDS,
                                f"one of {', '.join(ORACLE_KINDS)}")
        tables = get_param("~oracle_tables", str(self.config.oracle_tables), lambda p: bool(p), "a file path")
        # the settings a failed request's file records (plan_request.py), applied in one place
        self.settings = {"planner": planner, "time_budget": budget, "friction_closing": closing,
                         "sole_friction": sole_rule, "zero_veto": zero_veto, "zero_border": zero_border,
                         "oracle": oracle_kind,
                         "oracle_tables": tables}
        self.config = configured(self.settings, self.config)
        self.blind = planner == "blind"
        # clouds from the robot's camera miss the ground its body hides around the feet (start_region.py)
        self.from_camera = get_param("~assume_ground_under_feet", True)
        self.settings["assume_ground_under_feet"] = self.from_camera
        # each failed plan's map and request to a file there, for `friction_walk replan` (off when '')
        self.failed_plan_dir = get_param("~failed_plan_dir", "", lambda p: isinstance(p, str), "a folder ('' = off)")
        self.sole = sole_size()
        self.oracle = default_oracle(config=self.config)
        try:  # a tiny plan at start-up: the compiled kernels load now, not in the first real plan
            rospy.loginfo("footstep_planner: planner kernels loaded in %.2f s", warm_up(self.oracle, self.config))
        except FrictionWalkError as exc:
            rospy.logwarn("footstep_planner: warm-up plan failed (%s); the first plan loads the kernels", exc)
        # the fusion's level is the planner's (a map field only where friction_map.py has one)
        eta = {"eta": self.config.eta} if "eta" in {f.name for f in fields(FrictionMapParams)} else {}
        defaults = FrictionMapParams(voxel_size=self.config.cloud_spacing, **eta)
        self.map = FrictionMap(FrictionMapParams(
            voxel_size=get_param("~map_voxel_size", defaults.voxel_size, lambda v: v > 0, "> 0 m"),
            max_voxels=get_param("~map_max_voxels", defaults.max_voxels, lambda n: n >= 1, ">= 1"),
            max_age=get_param("~map_max_age", defaults.max_age, lambda t: t > 0, "> 0 s"),
            policy=get_param("~map_policy", defaults.policy, lambda p: p in POLICIES, f"one of {', '.join(POLICIES)}"),
            recency=get_param("~map_recency", defaults.recency, lambda r: 0 <= r < float("inf"), ">= 0 s (0 = off)"),
            change_views=get_param("~map_change_views", defaults.change_views,
                                   lambda n: isinstance(n, int) and not isinstance(n, bool) and n >= 0, "a whole number >= 0 (0 = off)"),
            change_distance=get_param("~map_change_distance", defaults.change_distance, lambda d: 0 < d < 1,
                                      "in (0, 1)"),
            **eta,
        ), self.frame_id)
        if rospy.has_param("~map_max_clouds"):  # the map kept clouds until 2026-12-24
            rospy.logwarn("footstep_planner: ~map_max_clouds is no longer read: the map keeps voxels, each until no "
                          "cloud has seen it for ~map_max_age, at most ~map_max_voxels of them")
        self_filter = get_param("~self_filter", True)
        max_head_speed = get_param("~max_head_speed", MAX_HEAD_SPEED, lambda v: v >= 0, ">= 0 rad/s (0 = no check)")
        padding = get_param("~self_filter_padding", PADDING, lambda p: p >= 0, ">= 0 m")
        margin = get_param("~self_filter_image_margin", IMAGE_MARGIN, lambda m: 0 <= m < 0.5,
                           "a fraction of the image width in [0, 0.5)")
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        # urdf/wabian2.urdf: the URDF sim.launch loads as /robot_description
        watch_head = max_head_speed > 0.0
        self.live = LiveCloud(self.tf, self.frame_id, RobotModel() if self_filter or watch_head else None, padding,
                              image_margin=margin, max_head_speed=max_head_speed if watch_head else float("inf"),
                              filter_body=self_filter)
        self._lock = threading.Lock()
        self.pub_plan = rospy.Publisher("/footstep_plan", FootstepPlanMsg, queue_size=1, latch=True)
        self.pub_markers = rospy.Publisher("/footstep_markers", MarkerArray, queue_size=1, latch=True)
        self.pub_info = rospy.Publisher("~map_info", FrictionMapInfo, queue_size=1, latch=True)
        self.pub_map = rospy.Publisher("~map_cloud", PointCloud2, queue_size=1, latch=True)
        if self_filter or watch_head:
            rospy.Subscriber("/joint_states", JointState, self._on_joints, queue_size=50)
        rospy.Subscriber("/friction/cloud", PointCloud2, self._on_cloud, queue_size=1, buff_size=2 ** 26)
        self.memory, self.memory_path = None, None
        memory_file = get_param("~friction_memory", "", lambda p: isinstance(p, str), "a file path ('' = none)")
        self.pub_memory = rospy.Publisher("~memory_markers", MarkerArray, queue_size=1, latch=True)
        if memory_file:  # a friction memory: plans believe it, executed footsteps teach it (issue 21)
            from friction_walk.knowledge.friction_memory import FrictionMemory

            self.memory_path = Path(memory_file).expanduser()
            self.memory = (FrictionMemory.load(self.memory_path) if self.memory_path.exists() else FrictionMemory())
            rospy.Subscriber("/friction/contact_observations", ContactObservations, self._on_contacts, queue_size=5)
            rospy.loginfo("footstep_planner: friction memory %s (%d footsteps)", self.memory_path,
                          len(self.memory.observations))
        from friction_walk.knowledge.corrections import load_corrections
        from friction_walk.materials import load_materials

        self.materials = load_materials()
        corrections_file = get_param("~corrections", "", lambda p: isinstance(p, str), "a file path ('' = none)")
        self.corrections = load_corrections(Path(corrections_file).expanduser()) if corrections_file else []
        self.pub_corrections = rospy.Publisher("~correction_markers", MarkerArray, queue_size=1, latch=True)
        self._publish_corrections()
        self.correction_service = rospy.Service("/friction/set_region_material", SetRegionMaterial,
                                                self._on_set_region_material)
        self.service = rospy.Service("~plan", PlanFootsteps, self._on_plan)
        self.check_service = rospy.Service("~check", CheckFootsteps, self._on_check)
        p = self.map.params
        rospy.loginfo("footstep_planner: %s planner in frame %s, budget %.1f s, sole friction %s%s; map of at most "
                      "%d voxels (each kept %.0f s after it was last seen), %.3f m voxels, policy %s (recency "
                      "%.1f s, %s); self filter %s; clouds dropped above %s",
                      planner, self.frame_id, budget, sole_rule, f" (closing {closing:.3f} m)" if closing > 0 else "",
                      p.max_voxels, p.max_age, p.voxel_size, p.policy, p.recency,
                      f"a change after {p.change_views} views" if p.change_views else "no change rule",
                      "on" if self_filter else "off",
                      f"{max_head_speed:.2f} rad/s of the neck" if watch_head else "no head speed (check off)")

    def _on_joints(self, msg: JointState) -> None:
        try:
            self.live.add_joint_state(msg)
        except FrictionWalkError as exc:
            rospy.logerr_throttle(5.0, f"footstep_planner: dropped a joint state: {exc}")

    def _on_cloud(self, msg: PointCloud2) -> None:
        try:
            unfiltered = self.live.unfiltered
            cloud, origin = self.live.convert(msg)
            if self.live.unfiltered == 1 and unfiltered == 0:
                rospy.logwarn("footstep_planner: no /joint_states yet: clouds are fused without removing the "
                              "robot's body")
            with self._lock:
                self.map.add(cloud, origin)
                info = FrictionMapInfo(cloud_stamps=[rospy.Time.from_sec(s) for s in self.map.stamps],
                                       cloud_cells=list(self.map.cells_per_cloud), policy=self.map.params.policy)
        except HeadMoving as exc:
            rospy.loginfo_throttle(5.0, f"footstep_planner: dropped a cloud taken while the neck moved ({exc}; "
                                        f"{self.live.moving} so far)")
            return
        except tf2_ros.TransformException as exc:
            if self.map.stamps:
                rospy.logerr_throttle(5.0, f"footstep_planner: dropped a cloud: {exc}")
            else:  # at start-up tf has not filled in yet: expected, not an error
                rospy.logwarn_throttle(5.0, f"footstep_planner: waiting for tf; dropped a cloud: {exc}")
            return
        except FrictionWalkError as exc:
            rospy.logerr_throttle(5.0, f"footstep_planner: dropped a cloud: {exc}")
            return
        info.header.stamp, info.header.frame_id = msg.header.stamp, self.frame_id
        self.pub_info.publish(info)

    def _corrected_map(self):
        """The fused map with the operator's corrections (call with ``_lock`` held)."""
        return apply_corrections(self.map.cloud(), self.corrections, self.config.eta, self.materials)

    def _publish_corrections(self) -> None:
        self.pub_corrections.publish(correction_markers(self.corrections, self.materials, self.frame_id,
                                                        rospy.Time.now()))

    def _on_set_region_material(self, req) -> SetRegionMaterialResponse:
        from friction_walk.knowledge.corrections import (CorrectionError, checked_polygon, clear_corrections,
                                                         make_correction)

        frame = req.region.header.frame_id or self.frame_id
        vertices = [[p.x, p.y] for p in req.region.polygon.points]
        try:
            if frame != self.frame_id:
                raise CorrectionError(f"the region is in frame {frame!r}; corrections are in {self.frame_id!r}")
            if req.material == "clear":
                polygon = checked_polygon(vertices) if vertices else None
                with self._lock:
                    before = len(self.corrections)
                    self.corrections = clear_corrections(self.corrections, polygon)
                    text = f"cleared {before - len(self.corrections)} of {before} corrections"
            else:
                c = make_correction(req.material, vertices, "map", self.materials)
                with self._lock:
                    self.corrections = [*self.corrections, c]
                    text = (f"the region of {len(c.polygon)} vertices is {c.material} until cleared "
                            f"({len(self.corrections)} corrections)")
        except CorrectionError as exc:
            rospy.logwarn(f"footstep_planner: refused a correction: {exc}")
            return SetRegionMaterialResponse(success=False, message=str(exc))
        self._publish_corrections()
        rospy.loginfo(f"footstep_planner: {text}")
        return SetRegionMaterialResponse(success=True, message=text)

    def _on_contacts(self, msg: ContactObservations) -> None:
        """Executed footsteps: the class mixture under each sole from the map (where the message has
        none), into the memory, the memory saved; footsteps the map never saw are left out."""
        from friction_walk.contact_records import sole_mixture

        try:
            steps = footsteps_from_msg(msg, len(self.memory.materials))
            if msg.header.frame_id and msg.header.frame_id != self.frame_id:
                raise MessageError(f"they are in frame {msg.header.frame_id!r}; the map is in {self.frame_id!r}")
        except FrictionWalkError as exc:
            rospy.logerr_throttle(5.0, f"footstep_planner: dropped /friction/contact_observations: {exc}")
            return
        with self._lock:
            cloud = self._corrected_map()
            for s in steps:
                if s["probabilities"] is None and len(cloud.xyz):
                    s["probabilities"] = sole_mixture(cloud, s["x"], s["y"], s["yaw"], self.sole)
            added = self.memory.observe_contacts(steps, self.sole)
            try:
                self.memory.save(self.memory_path)
            except OSError as exc:
                rospy.logerr(f"footstep_planner: cannot save the friction memory {self.memory_path}: {exc}")
            memory = self.memory.copy()
        # the markers read every map point: drawn from a copy, without holding up fusion and plans
        self.pub_memory.publish(memory_markers(memory, cloud, self.config.eta, self.frame_id, msg.header.stamp))
        rospy.loginfo("footstep_planner: learned %d footsteps (%d slipped, %d unseen in the map left out); the memory "
                      "holds %d", added, sum(s["slipped"] for s in steps), len(steps) - added,
                      len(self.memory.observations))

    def _snapshot(self):
        """(map cloud, friction memory copy or None) as they are now: a plan or check uses them even
        if clouds arrive or the memory learns meanwhile."""
        with self._lock:
            return self._corrected_map(), self.memory.copy() if self.memory is not None else None

    def _beliefs(self, memory, soles: list[FootPose]):
        """(materials, caps) a plan or check reads from the memory (None, None without one): its
        caps, but not under the soles the robot stands on, which it must step off (a slip it just
        felt there would leave no plan at all; receding_horizon.CapsBesides)."""
        if memory is None:
            return None, None
        return memory.planning_materials(self.config.eta), CapsBesides(memory, soles, self.sole)

    def _on_plan(self, req) -> PlanFootstepsResponse:
        cloud, memory = self._snapshot()
        self.pub_map.publish(cloud_to_msg(cloud, rospy.Time.from_sec(cloud.stamp)))
        if len(cloud.xyz) == 0:
            plan = FootstepPlan(False, reason="no /friction/cloud received yet: start perception or publish a cloud")
        else:
            start = Stance(FootPose(req.start_left.x, req.start_left.y, req.start_left.theta),
                           FootPose(req.start_right.x, req.start_right.y, req.start_right.theta))
            goal = Stance(FootPose(req.goal_left.x, req.goal_left.y, req.goal_left.theta),
                          FootPose(req.goal_right.x, req.goal_right.y, req.goal_right.theta))
            lift = getattr(req, "lift_first", "") or None
            stood = (float(req.start_left_friction), float(req.start_right_friction))
            try:
                if lift not in (None, "l", "r"):
                    raise FrictionWalkError(f"lift_first must be 'l', 'r' or empty, got {lift!r}")
                materials, caps = self._beliefs(memory, [start.left, start.right])
                planner = FootstepPlanner(cloud, self.oracle, self.config, self.sole, blind=self.blind,
                                          fill_start=self.from_camera, materials=materials, caps=caps)
                plan = planner.plan(start, goal, lift_first=lift, stood_friction=stood)
            except FrictionWalkError as exc:
                plan = FootstepPlan(False, reason=str(exc))
        if not plan.plan_found and self.failed_plan_dir and len(cloud.xyz):
            self._save_failed(PlanRequest(cloud, start, goal, lift, stood, self.settings, plan.reason))
        msg = plan_to_msg(plan, self.frame_id)
        self.pub_plan.publish(msg)
        self.pub_markers.publish(plan_markers(plan, self.frame_id, self.sole))
        log = rospy.loginfo if plan.plan_found else rospy.logwarn
        log("footstep_planner: %s", f"{len(plan.stances)} stances, cost {plan.cost:.0f}" if plan.plan_found
            else f"no plan: {plan.reason}")
        return PlanFootstepsResponse(plan=msg)

    def _on_check(self, req) -> CheckFootstepsResponse:
        """The running plan's steps judged on the newest map (planning/plan_check.py); a request the
        check cannot read answers broken -1 with the reason."""
        cloud, memory = self._snapshot()
        out = CheckFootstepsResponse(broken=-1, map_stamp=rospy.Time.from_sec(cloud.stamp))
        try:
            stances = [stance_from_msg(s) for s in req.stances]
            if not stances or len(cloud.xyz) == 0:
                return out
            down = [FootPose(f.x, f.y, f.yaw) for f in stances[0].contacts().values()]
            materials, caps = self._beliefs(memory, down)
            check = check_plan(cloud, stances, self.oracle, self.config, self.sole, blind=self.blind,
                               materials=materials, caps=caps, first=int(req.first))
        except FrictionWalkError as exc:
            rospy.logwarn_throttle(5.0, f"footstep_planner: cannot check the footsteps: {exc}")
            out.reason = f"not checked: {exc}"
            return out
        if check.broken is not None:
            out.broken, out.reason = check.broken, check.reason
            rospy.logwarn(f"footstep_planner: the running plan no longer holds: {check.reason}")
        return out

    def _save_failed(self, request: PlanRequest) -> None:
        wall = datetime.datetime.now().strftime("%Y%m%d-%H%M%S-%f")[:-3]  # names the run: sim time restarts
        path = Path(self.failed_plan_dir) / f"failed_plan_{wall}_map{request.cloud.stamp:.3f}.npz"
        try:
            save_plan_request(path, request)
            rospy.loginfo(f"footstep_planner: the failed request is in {path} (`friction_walk replan` it"
                          f"{'; the friction memory is not in it' if self.memory is not None else ''})")
        except OSError as exc:
            rospy.logerr(f"footstep_planner: cannot write the failed request to {path}: {exc}")


def main() -> None:
    run_node("footstep_planner", FootstepPlannerNode)
