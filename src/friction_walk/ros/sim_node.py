"""The simulated robot as a ROS node: PyBullet physics, the Multisense-style head camera, execution.

Publishes (DESIGN.md section 5): ``/clock`` (sim time), ``/joint_states``, ``/tf`` (map -> odom ->
base_link -> every link), the camera topics in the ``multisense_ros`` driver's layout and types
(ros/multisense_layout.py: colour raw and JPEG-compressed, the camera infos, depth as 32FC1 m,
openni 16UC1 mm, mono16 disparity and stereo_msgs/DisparityImage; the optional ones are encoded
only while someone subscribes), plus the ground-truth ``/sim/material_labels`` (mono8), ``/sim/execution_report`` and, after each
walk, ``/friction/contact_observations`` (friction_walk/ContactObservations: each footstep found from
the contact forces alone, its touch-down pose in ``map``, the largest sustained force ratio and its
slip; no class mixture: the sim holds no map; a footstep that slips is sent at once, so a friction
memory learns it before the replan it triggers, and not again after the walk). While a walk runs,
``/sim/sole_states`` (friction_walk/SoleStates, at ``~monitor_rate``) says per sole what a contact
estimator would: its touch-down count, whether it is loaded, its slip since touch-down and its
held force ratio (the mission's execution monitor watches them). Executes
trajectory_msgs/JointTrajectory from ``/whole_body_trajectory``: its time 0 is its header.stamp
(0: on arrival; a stamp ahead is waited for, up to ``~max_start_wait`` s: one further ahead is on
another clock and starts at once, with a warning, as does one behind). The
newest one wins, and the execution report follows each walk. A trajectory with the *same* stamp
as the one running is a replan of it (receding horizon, issue 22): it is spliced in, on the
running trajectory's clock, when it agrees with the running one up to now (wholebody/stitching.py
joins them so); otherwise it is dropped with an error and the running one goes on. While no
whole-body trajectory runs, head motions from ``/head_trajectory`` are executed (neck joints
only; the other joints keep their targets; no execution report: a head scan is not a walk).

The scenario's ``changes`` (DESIGN.md section 6) count from the start of the first whole-body
trajectory: that many seconds into the walk, the patches and boxes appear, in the physics and
in the camera.

Physics runs in this process, paced to the wall clock; the camera renders in a worker process at
``~camera_rate``, so rendering never blocks physics.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import rospy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState
from stereo_msgs.msg import DisparityImage
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from friction_walk.errors import FrictionWalkError
from friction_walk.contact_records import CONTACT_SLIP, executed_footsteps
from friction_walk.msg import ContactObservations, SoleState, SoleStates
from friction_walk.msg import ExecutionReport as ExecutionReportMsg
from friction_walk.ros.contact_messages import footsteps_to_msg
from friction_walk.ros.multisense_layout import TOPICS as CAMERA_TOPICS
from friction_walk.ros.multisense_layout import frame_messages
from friction_walk.ros.conversions import MessageError, image_to_msg, robot_transforms, trajectory_from_msg
from friction_walk.ros.params import ParameterError, get_param, run_node
from friction_walk.receding_horizon import RecedingHorizonParams, sole_states
from friction_walk.scenario import load_scenario
from friction_walk.sim.execution import Executor, ExecutionReport
from friction_walk.sim.render_worker import RenderWorker, RenderWorkerError, StereoFrame
from friction_walk.sim.world import LEFT_OPTICAL, RIGHT_OPTICAL, SimWorld

IMAGE_QUEUE = 2
#: the joints a /head_trajectory may move
HEAD_JOINTS = ("neck_yaw", "neck_pitch")


class SimNode:
    def __init__(self) -> None:
        path = get_param("~scenario", "")
        if not path:
            raise ParameterError("parameter ~scenario is not set: give a scenario YAML file (e.g. scenarios/lab_cloth.yaml)")
        self.scenario = load_scenario(Path(path))
        self.camera_rate = get_param("~camera_rate", 2.0, lambda r: 0.0 < r <= 30.0, "in (0, 30] Hz")
        self.state_rate = get_param("~state_rate", 50.0, lambda r: 0.0 < r <= 500.0, "in (0, 500] Hz")
        self.real_time_factor = get_param("~real_time_factor", 1.0, lambda r: r >= 0.0, ">= 0 (0 = as fast as possible)")
        width = get_param("~image_width", 0, lambda v: v == 0 or v >= 8, "0 (config default) or >= 8 px")
        height = get_param("~image_height", 0, lambda v: v == 0 or v >= 8, "0 (config default) or >= 8 px")
        publish_right = get_param("~publish_right", True)
        self.world = SimWorld.build(self.scenario)
        self.camera = self.world.config.camera
        if width or height:
            if not (width and height):
                raise ParameterError("set both ~image_width and ~image_height, or neither")
            self.camera = self.camera.scaled(width, height)
        self.executor = Executor(self.world)
        self.dt = self.world.robot_config.simulation.time_step
        self._render_args = (path, self.camera, publish_right)
        self.renderer = RenderWorker(path, self.camera, with_right=publish_right)

        self.pub_clock = rospy.Publisher("/clock", Clock, queue_size=10)
        self.pub_joints = rospy.Publisher("/joint_states", JointState, queue_size=10)
        self.pub_tf = rospy.Publisher("/tf", TFMessage, queue_size=10)
        kinds = {"compressed": CompressedImage, "camera_info": CameraInfo, "disparity_image": DisparityImage}
        self.pub_camera = {t: rospy.Publisher(t, next((k for key, k in kinds.items() if t.endswith(key)), Image),
                                              queue_size=IMAGE_QUEUE) for t in CAMERA_TOPICS}
        self.pub_labels = rospy.Publisher("/sim/material_labels", Image, queue_size=IMAGE_QUEUE)
        self.pub_report = rospy.Publisher("/sim/execution_report", ExecutionReportMsg, queue_size=1, latch=True)
        self.pub_contacts = rospy.Publisher("/friction/contact_observations", ContactObservations, queue_size=5,
                                            latch=True)
        self.pub_soles = rospy.Publisher("/sim/sole_states", SoleStates, queue_size=20)
        self.monitor_rate = get_param("~monitor_rate", 100.0, lambda r: 0.0 < r <= 200.0, "in (0, 200] Hz")
        self.monitor = RecedingHorizonParams()  # its load share and window for the held force ratio
        self._sent: list[tuple[str, float]] = []  # (foot, touch-down [s]) of footsteps sent while walking
        self._slipped: set[tuple[str, int]] = set()  # (foot, touch-down count) already sent as slipping
        self._started = 0.0  # sim time the running whole-body trajectory began [s]
        self._stamp = -1.0  # header stamp of the running whole-body trajectory [s]; replans carry it too
        self.max_start_wait = get_param("~max_start_wait", 5.0, lambda v: v >= 0, ">= 0 s")
        self.world.changes_from = None  # the changes wait for the walk
        self._pending: JointTrajectoryMsg | None = None
        self._pending_head: JointTrajectoryMsg | None = None
        self._lock = threading.Lock()
        self._running = ""  # "" (holding the posture), "whole_body" or "head"
        rospy.Subscriber("/whole_body_trajectory", JointTrajectoryMsg, self._on_trajectory, queue_size=1)
        rospy.Subscriber("/head_trajectory", JointTrajectoryMsg, self._on_head_trajectory, queue_size=1)
        rospy.loginfo("sim: scenario %s, %dx%d camera at %.1f Hz, physics step %.1f ms", self.scenario.name,
                      self.camera.width, self.camera.height, self.camera_rate, 1e3 * self.dt)

    # -- input ----------------------------------------------------------------------------------
    def _on_trajectory(self, msg: JointTrajectoryMsg) -> None:
        with self._lock:
            self._pending = msg  # newest wins

    def _on_head_trajectory(self, msg: JointTrajectoryMsg) -> None:
        with self._lock:
            self._pending_head = msg  # newest wins

    def _start_pending(self, sim_time: float) -> None:
        with self._lock:
            msg, self._pending = self._pending, None
            head, self._pending_head = self._pending_head, None
        if msg is not None:
            self._start_trajectory(msg, sim_time)
        if head is None:
            return
        try:
            if self._running == "whole_body":
                raise MessageError("a whole-body trajectory is running; send head motions while the robot stands")
            other = sorted(set(head.joint_names) - set(HEAD_JOINTS))
            if other:
                raise MessageError(f"it names {', '.join(other)}; a head trajectory moves only {', '.join(HEAD_JOINTS)}")
            self.executor.begin(trajectory_from_msg(head), keep_targets=True)
            self._running = "head"
            rospy.loginfo("sim: moving the head (%s) for %.2f s at t = %.2f s", ", ".join(head.joint_names),
                          head.points[-1].time_from_start.to_sec(), sim_time)
        except FrictionWalkError as exc:
            rospy.logerr("sim: dropped /head_trajectory: %s", exc)

    def _start_trajectory(self, msg: JointTrajectoryMsg, sim_time: float) -> None:
        stamp = msg.header.stamp.to_sec()
        replan = stamp > 0 and abs(stamp - self._stamp) < 1e-6
        if not replan and sim_time + 1e-6 < stamp <= sim_time + self.max_start_wait:
            with self._lock:  # it starts later: wait for it (unless a newer one comes)
                self._pending = self._pending or msg
            return
        if stamp > sim_time + self.max_start_wait:
            rospy.logwarn_throttle(10.0, f"sim: a /whole_body_trajectory stamped {stamp:.2f} s, {stamp - sim_time:.0f} s "
                                         "ahead of the sim clock, starts now: are its stamps on another clock "
                                         "(use_sim_time unset)?")
        try:
            if replan and self._running != "whole_body":
                raise MessageError(f"it replans the walk stamped {stamp:.2f} s, which has ended")
            traj = trajectory_from_msg(msg)
            if replan:
                self.executor.splice(traj)
                rospy.loginfo("sim: joined a replanned trajectory (%.2f s in all) at %.2f s into the walk",
                              traj.duration, self.executor.time)
                return
            self.executor.begin(traj, settle=1.0)
        except FrictionWalkError as exc:
            rospy.logerr("sim: dropped /whole_body_trajectory: %s", exc)
            return
        if stamp > 0 and sim_time - stamp > 0.1:
            rospy.logwarn("sim: a /whole_body_trajectory stamped %.2f s came %.2f s late: it starts now, and "
                          "replans of it are timed %.2f s early", stamp, sim_time - stamp, sim_time - stamp)
        self._running, self._started, self._stamp = "whole_body", sim_time, stamp if stamp > 0 else sim_time
        self._sent, self._slipped = [], set()
        if self.world.changes_from is None:
            self.world.changes_from = self.world.time
            if self.scenario.changes:
                rospy.loginfo("sim: the walk has begun; %d world change(s) due in %s s", len(self.scenario.changes),
                              ", ".join(f"{c.at_s:g}" for c in self.scenario.changes))
        rospy.loginfo("sim: executing a %d-point trajectory of %.2f s at t = %.2f s", len(msg.points),
                      traj.duration, sim_time)

    # -- output ---------------------------------------------------------------------------------
    def _publish_state(self, stamp: rospy.Time) -> None:
        q = self.world.body.configuration()
        names = self.world.robot.joint_names
        self.pub_joints.publish(JointState(header=Header(stamp=stamp), name=list(names), position=list(q[7:])))
        self.pub_tf.publish(TFMessage(transforms=robot_transforms(self.world.robot, q, stamp)))

    def _publish_frame(self, frame: StereoFrame) -> None:
        stamp = rospy.Time.from_sec(frame.stamp)
        # the raw colour, the infos and the metric depth always; the other encodings only when asked for
        always = {"/multisense/left/image_rect_color", "/multisense/left/camera_info", "/multisense/right/camera_info",
                  "/multisense/right/image_rect_color", "/multisense/depth"}
        wanted = {t for t, pub in self.pub_camera.items() if t in always or pub.get_num_connections() > 0}
        messages = frame_messages(frame.camera, frame.left_rgb, frame.depth, stamp, LEFT_OPTICAL, RIGHT_OPTICAL,
                                  frame.right_rgb, wanted)
        for topic, msg in messages.items():
            self.pub_camera[topic].publish(msg)
        self.pub_labels.publish(image_to_msg(frame.labels, "mono8", stamp, LEFT_OPTICAL))

    def _publish_report(self, report: ExecutionReport, stamp: rospy.Time) -> None:
        msg = ExecutionReportMsg(fell=report.fell, fall_reason=report.fall_reason,
                                 fall_time=-1.0 if report.fall_time is None else report.fall_time,
                                 duration=float(report.times[-1]) if len(report.times) else 0.0,
                                 max_slip=report.max_slip, max_measured_rcof=report.max_sustained_rcof)
        msg.header.stamp = stamp
        self.pub_report.publish(msg)
        steps = executed_footsteps(report)
        unsent = [f for f in steps if not any(f.foot == foot and abs(f.touchdown - t) < 0.06 for foot, t in self._sent)]
        self.pub_contacts.publish(footsteps_to_msg(unsent, self._started, "map", stamp))
        log = rospy.logwarn if report.fell else rospy.loginfo
        log("sim: execution done: fell=%s %s max slip %.4f m, max RCOF %.3f, %d footsteps (%d slipped)", report.fell,
            report.fall_reason, report.max_slip, report.max_sustained_rcof, len(steps), sum(s.slipped for s in steps))

    def _publish_soles(self, stamp: rospy.Time) -> None:
        """The soles as the contact estimator sees them; a sole that just slipped past 5 mm sends
        its footstep so far to /friction/contact_observations at once."""
        soles = sole_states(self.executor, self.monitor)
        msg = SoleStates(header=Header(stamp=stamp), load_share=self.monitor.force_load_share,
                         window=self.monitor.force_window_s)
        msg.soles = [SoleState(foot=s, touchdown=n, loaded=self.executor.loaded(s), slip=d,
                               held_ratio=r) for s, (n, d, r) in soles.items()]
        self.pub_soles.publish(msg)
        for s, (n, d, _) in soles.items():
            if d > CONTACT_SLIP and (s, n) not in self._slipped:
                self._slipped.add((s, n))
                report = self.executor.report()
                mine = [f for f in executed_footsteps(report) if f.foot == s]
                # the footstep under way: loaded to the end of the record (one shorter than a
                # footstep yet is not listed, and the last one listed has lifted: it goes out after the walk)
                if mine and len(report.times) and abs(mine[-1].liftoff - float(report.times[-1])) < 1e-9:
                    self._sent.append((s, mine[-1].touchdown))
                    self.pub_contacts.publish(footsteps_to_msg(mine[-1:], self._started, "map", stamp))
                    rospy.logwarn("sim: the %s sole slips (%.1f mm since its touch-down); its footstep sent",
                                  "left" if s == "l" else "right", 1e3 * d)

    # -- main loop ------------------------------------------------------------------------------
    def spin(self) -> None:
        chunk = max(1, int(round(0.005 / self.dt)))  # 5 ms of physics between checks
        state_every = 1.0 / self.state_rate
        monitor_every, next_monitor = 1.0 / self.monitor_rate, 0.0
        frame_every = 1.0 / self.camera_rate
        # nothing is stamped 0: to tf, time 0 means "the latest transform" (ros/live_cloud.py)
        sim_time, next_state, next_frame = 0.0, chunk * self.dt, chunk * self.dt
        wall0 = time.monotonic()
        try:
            while not rospy.is_shutdown():
                self._start_pending(sim_time)
                stamp = rospy.Time.from_sec(sim_time)
                self.pub_clock.publish(Clock(clock=stamp))
                if sim_time >= next_state:
                    self._publish_state(stamp)
                    next_state += state_every
                try:
                    since = self.world.changes_from
                    changes_clock = -1.0 if since is None else self.world.time - since
                    if sim_time >= next_frame and self.renderer.request(sim_time, self.world.body.configuration(),
                                                                        changes_clock):
                        next_frame = max(next_frame + frame_every, sim_time)
                    frame = self.renderer.poll()
                    if frame is not None:
                        self._publish_frame(frame)
                except RenderWorkerError as exc:
                    if rospy.is_shutdown():
                        break
                    rospy.logerr("sim: %s; restarting the renderer", exc)
                    self.renderer.close()
                    path, camera, right = self._render_args
                    self.renderer = RenderWorker(path, camera, with_right=right)
                self.executor.advance(chunk)
                sim_time += chunk * self.dt
                if self._running == "whole_body" and not self.executor.finished and sim_time >= next_monitor:
                    self._publish_soles(rospy.Time.from_sec(sim_time))
                    next_monitor = sim_time + monitor_every
                if self._running and self.executor.finished:
                    if self._running == "whole_body":
                        self._publish_report(self.executor.report(), rospy.Time.from_sec(sim_time))
                    self._running = ""
                if self.real_time_factor > 0:
                    ahead = wall0 + sim_time / self.real_time_factor - time.monotonic()
                    if ahead > 0:
                        time.sleep(ahead)
        finally:
            self.renderer.close()
            self.world.close()


def main() -> None:
    run_node("friction_walk_sim", SimNode, lambda node: node.spin())
