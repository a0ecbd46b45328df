"""The mission: look around, then ask the footstep planner for a plan from the robot's stance to a
goal stance; the planner publishes the plan, the whole-body planner turns it into a trajectory, the
robot (or the sim) executes it.

Goal: ``~goal`` ([xl, yl, yawl, xr, yr, yawr], map frame) or the goal of ``~scenario``; a new goal
may come any time on ``/mission/goal`` (friction_walk/FootstepStance, both feet). The start is the
robot's sole frames from tf (map -> l_sole / r_sole), or ``~scenario``'s start before tf has them.

Each attempt at a goal:

1. **Head scan.** One camera view does not show both the ground at the feet and the goal. The
   neck is sent through the pitches of ``~head_scan`` (default config/world.yaml ``head_scan``:
   first at the feet, then ahead) on ``/head_trajectory`` (trajectory_msgs/JointTrajectory of
   ``neck_pitch``, at ``~head_speed`` rad/s). At each pitch the node waits until ``/joint_states``
   says the neck is there (within ``~head_tolerance``, then ``~head_settle`` s), then until the
   planner's map (``/footstep_planner/map_info``) holds a cloud stamped since: that view is in.
   Afterwards the neck goes back to where it was (the posture the whole-body trajectory starts
   from) and the node checks that every view is still held. ``~scan_timeout`` [s] bounds each wait.
2. **Plan** on ``/footstep_planner/plan``.

A failed attempt (no plan, no answer, a view that never reached the map; with ``~replan``, a walk
that halted short of the goal and could not plan on) is retried with a new head scan from where the
robot stands after ``~retry_period`` s, ``~max_attempts`` times in all. ``/mission/status``
(std_msgs/String, latched) says what is happening in one line; failures start with "failed".

3. **Walking with the eyes open** (``~replan``, default false; issue 22, receding_horizon.py).
   While the robot walks, the camera keeps feeding the planner's map. The node follows the
   running trajectory by its timetable (``/whole_body_segment``). It asks the planner for a plan
   from the double support ``~horizon_steps`` footsteps further on (the newest map), and the
   whole-body planner joins that plan on there. Each replan is asked for ``~replan_lead`` s before
   the robot reaches the seam before it (where the plan before takes over), so that a replan that
   fails is known while the robot can still stop before the step it was to start from. A replan
   that fails leaves the running plan going on, and the next seam tries again. When the running
   plan was cut short (the whole-body node plans replans ``~wholebody_steps`` footsteps ahead) and
   every replan failed, one more is asked for from its last stance. The status then says how many
   replans were made, joined and refused, and the walk ends with the sim's execution report.
4. **Execution monitoring** (with ``~replan``; receding_horizon.monitor_alarms). The node watches
   the soles as the robot's contact estimator reports them (``~sole_states``, default the sim's
   ``/sim/sole_states``, friction_walk/SoleStates). A loaded sole that slid more than
   ``~slip_limit`` (5 mm) since its touch-down makes it ask a replan from the next double support
   at once (the sim sends that footstep to the friction memory first); a loaded sole whose held
   force ratio reaches ``~force_alarm`` (0.95) of the Q its plan counted on there halts the robot
   (the whole-body planner's ``~halt``), which then plans on standing. Each alarm once per
   touch-down; after a halt, a sole that has not lifted since the robot stood alarms only on more
   than it held standing (receding_horizon.StoodSoles: halting again where it stands would change
   nothing). ``/mission/status`` says what the monitor saw.
5. **Map check** (with ``~replan`` and ``~map_check``, default false; planning/plan_check.py). A
   replan is made on the map of its instant, and the world may change just after it (a towel that
   reached the map a moment after the replan that led the robot beside it). So after each new map
   (at most every ``~map_check_period`` s, default 0.5; not while a replan found is being joined
   on) the node has the planner judge the steps the running plan has yet to take
   (``/footstep_planner/check``). A step that no longer holds and comes before the next seam's
   replan can take over makes it replan at once from the next double support before that step
   that begins at least ``~map_check_lead`` s ahead (default 1.0: the footstep and whole-body
   planners both plan it before it can be joined on; halting if none is found, as at a seam), or
   halt when there is none (the halt stops in the first double support it still can).
   A step the next seam's replan takes over before is left to that replan. Off by default here,
   on in bringup (``map_check``), with either perception: the check acts on nothing a later seam
   replan would not read from the same map, only sooner (on a fused map the one-hot towel walk
   failed 5 of 5 with the old 0.5 s lead and passed 3 of 3 with the 1 s one).
"""

from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from friction_walk.msg import ExecutionReport, FootstepStance, FrictionMapInfo, SoleStates, WalkSegment
from friction_walk.ros.conversions import stance_from_msg
from friction_walk.ros.params import ParameterError, get_param, run_node
from friction_walk.receding_horizon import (Alarm, RecedingHorizonParams, StoodSoles, answer_to_broken_step,
                                            kept_sole_friction, monitor_alarms, next_lift, next_seam_in,
                                            quantile_under, running_stance, stance_starts)
from friction_walk.planning.footsteps import PlannedStance
from friction_walk.scenario import FootPose, Stance, load_scenario
from friction_walk.sim.world_config import load_world_config
from friction_walk.srv import CheckFootsteps, PlanFootsteps

NECK = "neck_pitch"
#: [s] how long after a replan was found the map check waits for its timetable (the whole-body
#: planner joins it on within about a second; a refusal ends the wait at once)
JOIN_WAIT = 3.0


def _pose2d(p: FootPose):
    from geometry_msgs.msg import Pose2D

    return Pose2D(x=p.x, y=p.y, theta=p.yaw)


class ScanFailed(Exception):
    """A head scan that could not be completed (the reason is the message)."""


class MissionNode:
    def __init__(self) -> None:
        path = get_param("~scenario", "")
        scenario = load_scenario(path) if path else None
        goal = get_param("~goal", [], lambda g: len(g) in (0, 6), "[xl, yl, yawl, xr, yr, yawr]")
        if goal:
            self.goal = Stance(FootPose(*goal[:3]), FootPose(*goal[3:]))
        elif scenario is not None:
            self.goal = scenario.goal
        else:
            raise ParameterError("set ~goal [xl, yl, yawl, xr, yr, yawr] or ~scenario")
        self.fallback_start = scenario.start if scenario is not None else None
        self.frame = get_param("~frame_id", "map")
        self.retry = get_param("~retry_period", 2.0, lambda t: t > 0, "> 0 s")
        self.max_attempts = get_param("~max_attempts", 3, lambda n: n >= 1, ">= 1")
        self.scan = [float(p) for p in get_param("~head_scan", list(load_world_config().head_scan),
                                                 lambda s: all(isinstance(p, (int, float)) for p in s),
                                                 "a list of neck pitches [rad]")]
        self.head_speed = get_param("~head_speed", 0.8, lambda v: v > 0, "> 0 rad/s")
        self.head_tolerance = get_param("~head_tolerance", 0.03, lambda v: v > 0, "> 0 rad")
        self.head_settle = get_param("~head_settle", 0.3, lambda v: v >= 0, ">= 0 s")
        self.scan_timeout = get_param("~scan_timeout", 60.0, lambda v: v > 0, "> 0 s")
        self.replan = bool(get_param("~replan", False))
        self.horizon_steps = get_param("~horizon_steps", 1, lambda v: v >= 1, ">= 1 footstep")
        self.halt_on_failure = bool(get_param("~halt_on_failure", True))
        self.replan_lead = get_param("~replan_lead", 0.5, lambda v: v >= 0, ">= 0 s")
        self.goal_tolerance = get_param("~goal_tolerance", 0.05, lambda v: v > 0, "> 0 m")
        self.map_check = bool(get_param("~map_check", False))
        self.map_check_period = get_param("~map_check_period", 0.5, lambda v: v >= 0, ">= 0 s")
        # a replan from a nearer double support may not be joined on in time: the footstep and the
        # whole-body planners both plan it first (0.5 s and more on the 2-core machine)
        self.map_check_lead = get_param("~map_check_lead", 1.0, lambda v: v >= 0, ">= 0 s")
        self.monitor = RecedingHorizonParams(
            slip_limit=get_param("~slip_limit", 0.005, lambda v: v > 0, "> 0 m"),
            force_ratio_share=get_param("~force_alarm", 0.95, lambda v: v >= 0, ">= 0 (0: off)"))
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self.pub_status = rospy.Publisher("/mission/status", String, queue_size=1, latch=True)
        self.pub_head = rospy.Publisher("/head_trajectory", JointTrajectory, queue_size=1)
        self._state = threading.Condition()
        self._neck: tuple[float, float] | None = None  # (stamp, angle) of the newest joint state
        self._map_stamps: tuple[float, ...] = ()
        self._map_count = 0  # map_info messages so far: the map check runs on each new one
        self._joining = -1.0  # [s] when a replan was found that no timetable has joined on yet (-1: none)
        self._segment: WalkSegment | None = None  # the newest timetable of the running trajectory
        self._timetable: tuple[list[PlannedStance], list[float]] = ([], [])  # its stances and their starts
        self._report_stamp = -1.0  # [s] the newest execution report's stamp
        self._joined = self._refused = 0  # replans the whole-body planner joined on / refused
        self._alarms: list[Alarm] = []  # the monitor's, not yet acted on
        self._alarmed: set[tuple[str, str, int]] = set()  # (kind, foot, touch-down) seen this walk
        # what the soles held standing after the last halt, kept across walks until each lifts: the
        # walk planned on from a halt starts its soles' held ratios afresh, standing demand included
        self._stood = StoodSoles()
        self._watching = False  # a walk is being followed
        self._new_goal = threading.Event()
        self._new_goal.set()
        rospy.Subscriber("/mission/goal", FootstepStance, self._on_goal, queue_size=1)
        rospy.Subscriber("/joint_states", JointState, self._on_joints, queue_size=1)
        rospy.Subscriber("/footstep_planner/map_info", FrictionMapInfo, self._on_map, queue_size=5)
        if self.replan:
            rospy.Subscriber("/whole_body_segment", WalkSegment, self._on_segment, queue_size=5)
            rospy.Subscriber("/sim/execution_report", ExecutionReport, self._on_report, queue_size=5)
            rospy.Subscriber("/whole_body_status", String, self._on_wholebody_status, queue_size=10)
            rospy.Subscriber(get_param("~sole_states", "/sim/sole_states"), SoleStates, self._on_soles, queue_size=20)

    # -- inputs ------------------------------------------------------------------------------------
    def _on_goal(self, msg: FootstepStance) -> None:
        if not (msg.left_in_contact and msg.right_in_contact):
            rospy.logerr("mission: a goal stance needs both feet; dropped")
            return
        self.goal = Stance(FootPose(msg.left.x, msg.left.y, msg.left.theta),
                           FootPose(msg.right.x, msg.right.y, msg.right.theta))
        self._new_goal.set()

    def _on_joints(self, msg: JointState) -> None:
        if NECK in msg.name and len(msg.position) == len(msg.name):
            with self._state:
                self._neck = (msg.header.stamp.to_sec(), float(msg.position[msg.name.index(NECK)]))
                self._state.notify_all()

    def _on_map(self, msg: FrictionMapInfo) -> None:
        with self._state:
            self._map_stamps = tuple(s.to_sec() for s in msg.cloud_stamps)
            self._map_count += 1
            self._state.notify_all()

    def _on_segment(self, msg: WalkSegment) -> None:
        with self._state:
            self._segment = msg
            self._joining = -1.0
            self._timetable = (_planned(msg), _starts(msg))  # what the monitor reads at every sole state
            self._state.notify_all()

    def _on_soles(self, msg: SoleStates) -> None:
        """The execution monitor: new alarms against the running timetable's Q (``_follow`` acts)."""
        with self._state:
            if not self._watching or self._segment is None:
                return
            now = msg.header.stamp.to_sec()
            stances, starts = self._timetable
            soles = {s.foot: (int(s.touchdown), float(s.slip) if s.loaded else 0.0, float(s.held_ratio))
                     for s in msg.soles}
            if _halted(self._segment) and starts and now >= starts[0] - 1e-6:
                self._stood.stand()
            self._stood.observe({s.foot: (bool(s.loaded), float(s.held_ratio)) for s in msg.soles})
            seen = monitor_alarms(soles, lambda f: quantile_under(stances, starts, f, now), now, self.monitor)
            new = [a for a in self._stood.keep(seen) if (a.kind, a.foot, a.touchdown) not in self._alarmed]
            if new:
                self._alarmed.update((a.kind, a.foot, a.touchdown) for a in new)
                self._alarms.extend(new)
                self._state.notify_all()

    def _on_report(self, msg: ExecutionReport) -> None:
        with self._state:
            self._report_stamp = msg.header.stamp.to_sec()
            self._state.notify_all()

    def _on_wholebody_status(self, msg: String) -> None:
        with self._state:
            self._joined += msg.data.startswith("ok: replan")
            self._refused += msg.data.startswith("failed: the replan")
            if msg.data.startswith("failed: the replan"):
                self._joining = -1.0  # that replan will not come

    def _wait(self, ready, timeout: float) -> bool:
        """Wait (ROS time) until ``ready()`` holds (checked under the state lock)."""
        deadline = rospy.get_time() + timeout
        with self._state:
            while not ready():
                if rospy.is_shutdown() or rospy.get_time() > deadline:
                    return False
                self._state.wait(0.1)
        return True

    def _stance(self) -> Stance | None:
        feet = []
        for link in ("l_sole", "r_sole"):
            try:
                t = self.tf.lookup_transform(self.frame, link, rospy.Time(0), rospy.Duration(0.5))
            except tf2_ros.TransformException:
                return self.fallback_start
            q = t.transform.rotation
            yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
            feet.append(FootPose(t.transform.translation.x, t.transform.translation.y, yaw))
        return Stance(*feet)

    def _say(self, text: str) -> None:
        (rospy.loginfo if not text.startswith("failed") else rospy.logwarn)("mission: %s", text)
        self.pub_status.publish(String(data=text))

    # -- head scan ---------------------------------------------------------------------------------
    def _move_head(self, pitch: float) -> float:
        """Send the neck to ``pitch`` and wait until it is there; returns the stamp it settled at."""
        if not self._wait(lambda: self._neck is not None, self.scan_timeout):
            raise ScanFailed(f"no /joint_states with {NECK} within {self.scan_timeout:.0f} s (is the robot running?)")
        if not self._wait(lambda: self.pub_head.get_num_connections() > 0, self.scan_timeout):
            raise ScanFailed(f"nobody executes /head_trajectory (is the robot running?) within {self.scan_timeout:.0f} s")
        with self._state:
            now = self._neck[1]
        duration = max(0.5, abs(pitch - now) / self.head_speed)
        msg = JointTrajectory(joint_names=[NECK], points=[
            JointTrajectoryPoint(positions=[now], time_from_start=rospy.Duration(0.0)),
            JointTrajectoryPoint(positions=[pitch], time_from_start=rospy.Duration.from_sec(duration))])
        msg.header.stamp = rospy.Time.now()
        self.pub_head.publish(msg)
        start = rospy.get_time()
        arrived: list[float] = []  # the stamp since which the neck has been within tolerance

        def there() -> bool:
            t, angle = self._neck
            if t < start + duration or abs(angle - pitch) > self.head_tolerance:
                arrived.clear()
                return False
            if not arrived:
                arrived.append(t)
            return t >= arrived[0] + self.head_settle

        if not self._wait(there, duration + self.scan_timeout):
            with self._state:
                angle = self._neck[1]
            raise ScanFailed(f"the neck did not reach pitch {pitch:.2f} rad (it is at {angle:.2f} rad)")
        with self._state:
            return self._neck[0]

    def _head_scan(self) -> list[tuple[float, float]]:
        """The scan of the module docstring; returns the stamp span the neck held each view."""
        if not self.scan:  # no scan configured: any cloud in the map will do
            if not self._wait(lambda: bool(self._map_stamps), self.scan_timeout):
                raise ScanFailed(f"no friction cloud reached the planner's map within {self.scan_timeout:.0f} s "
                                 "(is perception running?)")
            return []
        self._wait(lambda: self._neck is not None, self.scan_timeout)
        home = self._neck[1] if self._neck is not None else None
        views = []
        for i, pitch in enumerate(self.scan):
            self._say(f"head scan: view {i + 1}/{len(self.scan)}, neck pitch {pitch:.2f} rad")
            since = self._move_head(pitch)
            if not self._wait(lambda: any(s >= since for s in self._map_stamps), self.scan_timeout):
                raise ScanFailed(f"no friction cloud of view {i + 1} (neck pitch {pitch:.2f} rad) reached the "
                                 f"planner's map within {self.scan_timeout:.0f} s (is perception running?)")
            with self._state:
                views.append((since, self._neck[0]))
        if home is not None and abs(home - self.scan[-1]) > self.head_tolerance:
            self._move_head(home)
        with self._state:
            stamps = self._map_stamps
        lost = [i + 1 for i, (a, b) in enumerate(views) if not any(a <= s <= b for s in stamps)]
        if lost:
            raise ScanFailed(f"view(s) {', '.join(map(str, lost))} left the planner's map before planning "
                             "(raise the footstep planner's ~map_max_age)")
        return views

    # -- the mission -------------------------------------------------------------------------------
    def _attempt(self, plan, goal: Stance, k: int) -> str:
        """One head scan and plan; returns '' when planned, else why not."""
        start = self._stance()
        if start is None:
            return "the robot's stance is unknown (no tf map -> l_sole / r_sole and no ~scenario)"
        try:
            views = self._head_scan()
        except ScanFailed as exc:
            return f"head scan: {exc}"
        if views:
            self._say(f"head scan done: {len(views)} views in the map; planning (attempt {k}/{self.max_attempts})")
        try:
            res = plan(_pose2d(start.left), _pose2d(start.right), _pose2d(goal.left), _pose2d(goal.right), "",
                       0.0, 0.0).plan
        except rospy.ServiceException as exc:
            return f"the planner did not answer ({exc})"
        if not res.plan_found:
            return res.reason
        self._say(f"planned {len(res.stances)} stances to ({np.mean([goal.left.x, goal.right.x]):.2f}, "
                  f"{np.mean([goal.left.y, goal.right.y]):.2f})")
        return ""

    # -- receding horizon --------------------------------------------------------------------------
    def _follow(self, plan, goal: Stance, since: float) -> str:
        """Replan at each seam of the walk that the plan asked for at ``since`` began, until it ends.
        Returns '' at the goal (or when a new goal came), else why the walk ended short of it."""
        if not self._wait(lambda: self._segment is not None and self._segment.trajectory_stamp.to_sec() >= since,
                          self.scan_timeout):
            self._say("failed: no whole-body trajectory came for the plan; not replanning")
            return ""
        with self._state:
            self._joined = self._refused = 0
            self._alarms, self._alarmed, self._watching = [], set(), True
            seg = self._segment
        k, _ = self._seam(seg, rospy.get_time())
        # the plan was made from this very view: it serves up to the first seam, and the first replan,
        # for the seam after, is asked for ~replan_lead before the robot gets there (receding_horizon.walk
        # asks at the seam: its planning takes no sim time); each later one likewise before the robot
        # reaches the seam where the one before takes over
        ref = -np.inf if k is None else _starts(seg)[k]  # the first replan is for the seam after this one
        when = ref - self.replan_lead
        made, last, seen = 0, "", seg
        asked: set[tuple[float, float]] = set()  # (trajectory stamp, when the stance begins): one replan a seam

        def ended() -> bool:
            return self._report_stamp >= self._segment.trajectory_stamp.to_sec()

        checked, check_after = self._map_count, -np.inf  # the map check: the map it last ran on, and when next

        def map_new() -> bool:  # a map the running plan was not checked on (and no replan about to join)
            t = rospy.get_time()
            return (self.map_check and self._map_count != checked and t >= check_after
                    and (self._joining < 0 or t > self._joining + JOIN_WAIT))

        alarms_seen = 0
        while not rospy.is_shutdown():
            self._wait(lambda: ended() or self._new_goal.is_set() or self._segment is not seen or bool(self._alarms) or
                       (when is not None and rospy.get_time() >= when - 1e-3) or map_new(), 1e9)
            with self._state:
                seg, over = self._segment, ended()
                alarms, self._alarms = self._alarms, []
                check = map_new()
                counted = self._map_count
            if over or self._new_goal.is_set():
                break
            now = rospy.get_time()
            if alarms:
                alarms_seen += len(alarms)
                made, last = self._on_alarms(alarms, seg, plan, goal, asked, made, last)
                continue
            if seg is not seen:  # a replan (or a halt) was joined on: it takes over at its first stance
                seen, ref = seg, _starts(seg)[0]
                when = ref - self.replan_lead
            if when is None or now < when - 1e-3:  # no seam's replan is due: check the plan on the new map
                if check:
                    checked, check_after = counted, now + self.map_check_period
                    regular = None if when is None else self._seam(seg, max(now, ref))[0]
                    made, last, k = self._on_map_check(seg, plan, goal, asked, made, last, regular)
                    if k is not None:  # that replan stands for this seam's: wait for it, as after a seam's
                        when, ref = _starts(seg)[k], -np.inf
                continue
            k, trigger = self._seam(seg, max(now, ref))
            when, ref = None, -np.inf
            if k is None:
                continue  # nothing left to replan: wait for the walk to end
            seam = (seg.trajectory_stamp.to_sec(), round(_starts(seg)[k], 3))
            if seam in asked:
                continue  # asked already (a halt's stop replan whose timetable came late): wait for it
            asked.add(seam)
            when = _starts(seg)[k]
            made += 1
            self._say(f"replan {made} ({trigger}) from stance {k}, {when - now:.2f} s ahead")
            last = self._replan(plan, goal, seg, k, made, now) or last
        with self._state:
            joined, refused, self._watching = self._joined, self._refused, False
        counts = (f"{made} replans asked for, {joined} joined on, {refused} refused by the whole-body planner; "
                  f"{alarms_seen} monitor alarms")
        stance = self._stance()
        off = max(np.hypot(a.x - b.x, a.y - b.y) for a, b in ((stance.left, goal.left), (stance.right, goal.right))) \
            if stance is not None else np.inf
        if off <= self.goal_tolerance or self._new_goal.is_set():
            if off <= self.goal_tolerance:
                self._say(f"walk done: reached the goal; {counts}")
            return ""
        why = f"the walk ended {off:.2f} m short of the goal ({last or 'the last plan ended there'})"
        self._say(f"failed: {why}; {counts}")
        return why

    def _replan(self, plan, goal: Stance, seg: WalkSegment, k: int, made: int, now: float) -> str:
        """Ask for replan ``made`` from stance ``k`` of ``seg``; if none is found, halt (``_halt``).
        Returns why none was found ('' when one was)."""
        st = seg.stances[k]
        try:
            halted = _halted(seg)  # a halted robot stands still: either sole
            lift = "" if halted else next_lift(_planned(seg), k) or ""
            # standing, its soles keep the ground its plan read under them (the map may have let
            # those views go, and the camera sees around the feet at best); walking, the soles
            # that are down now and stay down until stance k do (receding_horizon.kept_sole_friction)
            stood = (st.left_friction, st.right_friction) if halted else \
                kept_sole_friction(_planned(seg), _starts(seg), now, k)
            res = plan(st.left, st.right, _pose2d(goal.left), _pose2d(goal.right), lift, *stood).plan
        except rospy.ServiceException as exc:
            self._say(f"replan {made} got no answer from the planner ({exc}); the running plan goes on")
            return ""
        if res.plan_found:
            with self._state:
                self._joining = rospy.get_time()  # the whole-body planner joins it on: its timetable comes next
            return ""
        if not self._halt(seg, f"replan {made} found no plan ({res.reason})"):
            self._say(f"replan {made} found no plan ({res.reason}); the running plan goes on")
        return res.reason

    def _on_map_check(self, seg: WalkSegment, plan, goal: Stance, asked: set, made: int, last: str,
                      regular: int | None) -> tuple[int, str, int | None]:
        """The map check (module docstring, 5): the running plan's steps from the stance the robot
        is in, judged on the newest map. A step that no longer holds before ``regular`` (the stance
        where the next seam's replan takes over; None: no replan is to come) makes a replan from the
        next double support before it (halting if none is found), or a halt when none is left
        before it; one at or after it is left to that replan, which reads the newest map then.
        Returns the replans made so far, the last failure's reason and the stance a replan was
        asked for from (None: none was)."""
        stances, starts, now = _planned(seg), _starts(seg), rospy.get_time()
        current = running_stance(starts, now)
        if current >= len(stances) - 1:
            return made, last, None  # standing in the plan's last stance: nothing left to walk
        try:
            res = rospy.ServiceProxy("/footstep_planner/check", CheckFootsteps)(stances=seg.stances[current:],
                                                                                 first=current)
        except rospy.ServiceException as exc:
            rospy.logwarn_throttle(10.0, f"mission: the map check got no answer from the planner ({exc})")
            return made, last, None
        if res.broken < 0:
            return made, last, None
        broken = current + int(res.broken)
        why = f"map check: {res.reason}"
        now = rospy.get_time()
        action, k = answer_to_broken_step(stances, starts, now, broken, regular, self.map_check_lead)
        if action == "leave":
            return made, last, None  # the seam's replan takes over before that step, on a newer map
        if action == "halt":
            key = (seg.trajectory_stamp.to_sec(), broken, "map halt")
            if key not in asked:
                asked.add(key)
                if not self._halt(seg, f"{why}; no double support before it is far enough ahead to plan again "
                                       f"from ({self.map_check_lead:g} s)"):
                    self._say(f"{why}; the running plan goes on")
            return made, res.reason, None
        key = (seg.trajectory_stamp.to_sec(), round(starts[k], 3), "map")
        if key in asked:
            return made, last, None
        asked.add(key)
        made += 1
        self._say(f"{why}; replan {made} (map) from stance {k}, {starts[k] - now:.2f} s ahead")
        return made, self._replan(plan, goal, seg, k, made, now) or last, k

    def _on_alarms(self, alarms: list[Alarm], seg: WalkSegment, plan, goal: Stance, asked: set, made: int,
                   last: str) -> tuple[int, str]:
        """Act on the monitor's alarms (module docstring, 4): after a slip, replan from the next
        double support (not halting: standing on the sole that slid, it slid on); after a force
        alarm, halt and plan on standing (or, if the robot cannot halt, replan as after a slip).
        Returns the replans made so far and the last failure's reason."""
        words = []
        for a in alarms:
            side = "left" if a.foot == "l" else "right"
            words.append(f"the {side} sole slid {1e3 * a.value:.1f} mm" if a.kind == "slip" else
                         f"the {side} sole's held force ratio {a.value:.2f} reached {a.limit:.2f} "
                         f"({self.monitor.force_ratio_share:g} Q)")
        why = "monitor: " + "; ".join(words)
        if all(a.kind == "force" for a in alarms):
            if _halted(seg):
                self._say(f"{why}; the robot is halted already")
                return made, last
            if self._halt(seg, why, force=True):
                return made, last
        stances, starts, now = _planned(seg), _starts(seg), rospy.get_time()
        k = next_seam_in(stances, starts, now, 0)
        if k is None:
            self._say(f"{why}; no double support is left to replan from; the running plan goes on")
            return made, last
        key = (seg.trajectory_stamp.to_sec(), round(starts[k], 3), "alarm")
        if key in asked:
            return made, last
        asked.add(key)
        made += 1
        self._say(f"{why}; replan {made} (slip) from stance {k}, {starts[k] - now:.2f} s ahead")
        st = seg.stances[k]
        try:
            res = plan(st.left, st.right, _pose2d(goal.left), _pose2d(goal.right), next_lift(stances, k) or "",
                       0.0, 0.0).plan
            if not res.plan_found:
                last = res.reason
                self._say(f"replan {made} found no plan ({res.reason}); the running plan goes on")
        except rospy.ServiceException as exc:
            self._say(f"replan {made} got no answer from the planner ({exc}); the running plan goes on")
        return made, last

    def _halt(self, seg: WalkSegment, why: str, force: bool = False) -> bool:
        """Halt the robot (the whole-body planner's ~halt) unless it is halted already (or, unless
        ``force``, halting on failure is off); True when it will stop, after the new timetable has
        come."""
        if (not self.halt_on_failure and not force) or _halted(seg):
            return False
        try:
            res = rospy.ServiceProxy("/wholebody_planner/halt", Trigger)()
        except rospy.ServiceException as exc:
            self._say(f"{why}; cannot halt ({exc}); the running plan goes on")
            return False
        if not res.success:
            self._say(f"{why}; cannot halt ({res.message}); the running plan goes on")
            return False
        self._say(f"{why}; {res.message}")
        self._wait(lambda: self._segment is not seg, 2.0)  # the halt's timetable
        return True

    def _seam(self, seg: WalkSegment, now: float) -> tuple[int | None, str]:
        """Where the next replan starts in ``seg`` (receding_horizon.next_seam_in) and why."""
        stances = _planned(seg)
        starts = _starts(seg)
        k = next_seam_in(stances, starts, now, self.horizon_steps)
        if k is None and seg.truncated and starts[-1] >= now - 1e-6:
            return len(stances) - 1, "stop"  # the cut plan ends with the robot standing: plan on from there
        return k, "seam"

    def spin(self) -> None:
        rospy.wait_for_service("/footstep_planner/plan")
        plan = rospy.ServiceProxy("/footstep_planner/plan", PlanFootsteps)
        while not rospy.is_shutdown():
            if not self._new_goal.wait(0.5):
                continue
            self._new_goal.clear()
            goal = self.goal
            for k in range(1, self.max_attempts + 1):
                asked = rospy.get_time()
                why = self._attempt(plan, goal, k)
                if not why and self.replan:
                    # halted short of the goal with every replan refused: the map around the robot may
                    # miss the way on (the neck looked where the old plan went), so look again from here
                    why = self._follow(plan, goal, asked)
                if not why or rospy.is_shutdown():
                    break
                if k == self.max_attempts:
                    self._say(f"failed: no plan after {k} attempts: {why}")
                    break
                self._say(f"failed (attempt {k}/{self.max_attempts}): {why}; retrying with a new head scan "
                          f"in {self.retry:.1f} s")
                rospy.sleep(self.retry)
                if self._new_goal.is_set():
                    break  # a new goal replaces this one


def _halted(seg: WalkSegment) -> bool:
    """Is ``seg`` the timetable of a halt (the whole-body planner's ~halt): the robot standing?"""
    return bool(seg.truncated) and len(seg.stances) == 1


def _planned(seg: WalkSegment) -> list[PlannedStance]:
    """``seg``'s stances as the library's (the feet down and the Q under them; ``_starts`` times them)."""
    return [stance_from_msg(s) for s in seg.stances]


def _starts(seg: WalkSegment) -> list[float]:
    """[s] ROS time at which each stance of ``seg`` begins."""
    return stance_starts([(float(s.timing[0]), float(s.timing[1])) for s in seg.stances], seg.header.stamp.to_sec())


def main() -> None:
    run_node("mission", MissionNode, lambda node: node.spin())
