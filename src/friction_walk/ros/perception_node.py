"""The perception node: Multisense camera topics in, friction images and the friction cloud out.

Inputs, as the Carnegie Robotics ``multisense_ros`` driver publishes them (DESIGN.md section 5):
- colour: ``/multisense/left/image_rect_color`` (rgb8/bgr8) or its ``/compressed`` (JPEG/PNG, as a
  recorded bag usually holds it); ``~image_transport`` ``auto`` (default: raw while raw arrives,
  compressed when no raw came for a second), ``raw`` or ``compressed``;
- depth, one of (perception/depth_sources.py) ``/multisense/depth`` (32FC1 m),
  ``/multisense/openni_depth`` (16UC1 mm), ``/multisense/left/disparity`` (mono16, 1/16 px; f from
  the camera_info, the baseline from ``/multisense/right/camera_info`` or ``~baseline``) and
  ``/multisense/left/disparity_image`` (stereo_msgs/DisparityImage). ``~depth_source``: ``auto``
  (default: for each image, the first of depth, openni_depth, disparity_image, disparity that has
  a depth of its stamp) or a name. Other layouts (another namespace, a ZED or RealSense) are remapped in the launch file;
- intrinsics: ``/multisense/left/camera_info`` or ``/multisense/left/image_rect_color/camera_info``.

Image, depth and camera_info are paired by stamp (within ``~max_stamp_difference``, default 20 ms;
topics arrive on separate connections in any order; a camera_info with another stamp, e.g. a
latched static one, is used once no matching one can come); an image whose depth never comes is
dropped with a throttled line. Publishes
``/friction/material_labels`` (mono8 ids), ``/friction/material_image`` (rgb8 class colours),
``/friction/quantile_image`` (32FC1 Q) and the organized ``/friction/cloud`` in the camera's optical
frame. ``~workers`` threads (default 2) each take the newest complete frame and drop older ones,
so latency stays bounded under load; a result older than one already published is dropped, so
clouds go out in stamp order. Why several: SegNet on one frame uses a 2-core CPU's second core
only ~40 % of the time (1.4x faster on 2 threads than on 1), and the quantiles, the cloud and
the messages run on one core; two frames at once, one torch thread each, keep both cores busy
(bench/bench_latency.py). Anything unusable gets one throttled error line and is dropped.
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque

import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, PointCloud2
from stereo_msgs.msg import DisparityImage

from friction_walk.errors import FrictionWalkError
from friction_walk.paths import DEFAULT_MODEL
from friction_walk.perception.depth_sources import (COLOR_TOPIC, COMPRESSED_TOPIC, DEPTH_PREFERENCE, DEPTH_SOURCES,
                                                    baseline_from_right_info, color_array, depth_meters)
from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.ros.conversions import MessageError, camera_model_from_info, image_to_msg
from friction_walk.ros.params import get_param, run_node

BUFF = 2 ** 24
#: [s] a frame stamped this much before the newest published one means time jumped back
STAMP_JUMP = 1.0


class PerceptionNode:
    def __init__(self) -> None:
        model = get_param("~model", str(DEFAULT_MODEL), lambda p: bool(p), "a model file")
        eta = get_param("~eta", 0.95, lambda e: 0.0 < e < 1.0, "in (0, 1)")
        width = get_param("~input_width", 0, lambda v: v == 0 or v >= 32, "0 (the model's size) or >= 32 px")
        height = get_param("~input_height", 0, lambda v: v == 0 or v >= 32, "0 (the model's size) or >= 32 px")
        device = get_param("~device", "cpu", lambda d: d == "cpu" or d.startswith("cuda"), "cpu or cuda[:N]")
        bf16 = get_param("~bf16", False)
        flip_average = get_param("~flip_average", True)
        self.max_dt = get_param("~max_stamp_difference", 0.02, lambda t: t >= 0.0, ">= 0 s")
        self.info_wait = get_param("~camera_info_wait", 0.5, lambda t: t >= 0.0, ">= 0 s")
        self.depth_source = get_param("~depth_source", "auto", lambda v: v == "auto" or v in DEPTH_SOURCES,
                                      f"auto or one of {', '.join(DEPTH_SOURCES)}")
        self.transport = get_param("~image_transport", "auto", lambda v: v in ("auto", "raw", "compressed"),
                                   "auto, raw or compressed")
        self.baseline = get_param("~baseline", 0.0, lambda b: b >= 0.0, ">= 0 m (0 = from the right camera_info)")
        workers = get_param("~workers", 2, lambda n: isinstance(n, int) and 1 <= n <= 16, "an integer in 1..16")
        threads = get_param("~torch_threads", 0, lambda n: isinstance(n, int) and n >= 0,
                            "0 (the CPU's cores shared among the workers) or >= 1")
        if device.startswith("cuda"):
            import torch

            if not torch.cuda.is_available():
                rospy.logwarn("perception: ~device %s requested but CUDA is not available; using cpu", device)
                device = "cpu"
        self.perception = FrictionPerception(model, PerceptionParams(eta, (width, height), device, bf16,
                                                                               flip_average))
        import torch

        torch.set_num_threads(threads or max(1, (os.cpu_count() or 1) // workers))  # each worker's ops use this many
        warm = self.perception.warm_up()  # before subscribing: the first live frame must not stall
        self._lock = threading.Condition()
        self._image: Image | None = None
        self._image_arrival = 0.0  # wall clock (monotonic) when the newest image arrived
        self._depths: deque = deque(maxlen=16)  # (stamp, (source, msg), arrival [monotonic s]) of every depth source
        self._raw_arrival = -1e9  # wall clock (monotonic) of the newest raw colour image
        self._right_info: CameraInfo | None = None
        self._infos: deque = deque(maxlen=8)  # (stamp, msg) of camera_info
        self._info_misses = 0  # images in a row without a camera_info of their stamp
        self.frames = self.dropped = self.stale = 0
        self._publish_lock = threading.Lock()
        self._last_published = -1.0  # stamp [s] of the newest frame published
        self.pub_labels = rospy.Publisher("/friction/material_labels", Image, queue_size=1)
        self.pub_material = rospy.Publisher("/friction/material_image", Image, queue_size=1)
        self.pub_quantile = rospy.Publisher("/friction/quantile_image", Image, queue_size=1)
        self.pub_cloud = rospy.Publisher("/friction/cloud", PointCloud2, queue_size=1)
        if self.transport in ("auto", "raw"):
            rospy.Subscriber(COLOR_TOPIC, Image, self._on_image, queue_size=1, buff_size=BUFF)
        if self.transport in ("auto", "compressed"):
            rospy.Subscriber(COMPRESSED_TOPIC, CompressedImage, self._on_image, queue_size=1, buff_size=BUFF)
        for name, (topic, kind) in DEPTH_SOURCES.items():
            if self.depth_source in ("auto", name):
                rospy.Subscriber(topic, DisparityImage if kind.startswith("stereo_msgs") else Image,
                                 self._on_depth, callback_args=name, queue_size=2, buff_size=BUFF)
        rospy.Subscriber("/multisense/left/camera_info", CameraInfo, self._on_info, queue_size=4)
        rospy.Subscriber(COLOR_TOPIC + "/camera_info", CameraInfo, self._on_info, queue_size=4)
        rospy.Subscriber("/multisense/right/camera_info", CameraInfo, self._on_right_info, queue_size=1)
        self._workers = [threading.Thread(target=self._run, name=f"perception-{i}", daemon=True)
                         for i in range(workers)]
        for w in self._workers:
            w.start()
        rospy.loginfo("perception: model %s (width %.2f), input %dx%d, eta %.2f, %s%s, %d workers x %d torch "
                      "threads; warm-up %.1f s", model, self.perception.meta.width, *self.perception.input_size, eta,
                      device, " bf16" if bf16 else "", workers, torch.get_num_threads(), warm)

    # -- inputs: keep the newest -----------------------------------------------------------------
    def _on_image(self, msg) -> None:
        raw = isinstance(msg, Image)
        with self._lock:
            now = time.monotonic()
            if raw:
                self._raw_arrival = now
            elif self.transport == "auto" and now - self._raw_arrival < 1.0:
                return  # the same frames come raw too: decoding them twice buys nothing
            if self._image is not None:
                self.dropped += 1  # the previous one never got processed: newest wins
            self._image = msg
            self._image_arrival = time.monotonic()
            self._lock.notify()

    def _on_depth(self, msg, source: str) -> None:
        with self._lock:
            self._depths.append((msg.header.stamp.to_sec(), (source, msg), time.monotonic()))
            self._lock.notify()

    def _on_right_info(self, msg: CameraInfo) -> None:
        self._right_info = msg

    def _on_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self._infos.append((msg.header.stamp.to_sec(), msg))
            self._lock.notify()

    def _camera_info(self, t: float):
        """(ready, info) for an image stamped t: the camera_info of the same stamp; else, once none
        can come any more (a newer one arrived, ~camera_info_wait passed, or the last 3 images had
        none of their stamp: a static camera_info), the newest one."""
        match = [m for s, m in self._infos if abs(s - t) <= self.max_dt]
        if match:
            self._info_misses = 0
            return True, match[-1]
        newest = self._infos[-1] if self._infos else None
        if ((newest is not None and newest[0] > t) or self._info_misses >= 3
                or time.monotonic() - self._image_arrival >= self.info_wait):
            self._info_misses += 1
            return True, newest[1] if newest is not None else None
        return False, None

    def _take(self):
        """The newest image with its depth and camera_info (same stamp within max_stamp_difference), or None."""
        if self._image is None:
            return None
        t = self._image.header.stamp.to_sec()
        # the preferred source among those with a depth of this stamp (~depth_source: that one only)
        match = sorted((m for s, m, _ in self._depths if abs(s - t) <= self.max_dt
                        and self.depth_source in ("auto", m[0])), key=lambda m: -DEPTH_PREFERENCE.index(m[0]))
        source = self.depth_source if self.depth_source != "auto" else "any"
        if not match:
            # its depth was lost once depths a second newer arrived *after* it; depths that came before
            # it with later stamps are from before time jumped back (a bag in a loop): wait for its own
            if any(s > t + STAMP_JUMP and a >= self._image_arrival for s, _, a in self._depths):
                rospy.logerr_throttle(5.0, f"perception: dropped an image: no {source} depth with its stamp arrived "
                                           f"(within {self.max_dt} s)")
                self._image = None
            return None
        ready, info = self._camera_info(t)
        if not ready:
            return None
        image, self._image = self._image, None
        return image, match[-1], info

    def _run(self) -> None:
        while not rospy.is_shutdown():
            with self._lock:
                job = self._take()
                while job is None and not rospy.is_shutdown():
                    self._lock.wait(0.2)
                    job = self._take()
            if job is not None:
                self._process(*job)

    # -- processing ------------------------------------------------------------------------------
    def _process(self, image, depth: tuple, info: CameraInfo | None) -> None:
        source, depth_msg = depth
        try:
            if info is None:
                raise MessageError("no camera_info received yet on /multisense/left/camera_info")
            camera = camera_model_from_info(info)
            rgb = color_array(image)
            baseline = None
            if source == "disparity":
                baseline = self.baseline or (baseline_from_right_info(self._right_info) if self._right_info else None)
            depth = depth_meters(source, depth_msg, camera.fx, baseline)
            if depth.shape != rgb.shape[:2] or (camera.width, camera.height) != (rgb.shape[1], rgb.shape[0]):
                raise MessageError(f"sizes disagree: image {rgb.shape[1]}x{rgb.shape[0]}, depth "
                                   f"{depth.shape[1]}x{depth.shape[0]}, camera_info {camera.width}x{camera.height}")
            if not np.isfinite(depth).any():
                raise MessageError("depth image has no valid pixel (all NaN or zero)")
            frame_id = image.header.frame_id or info.header.frame_id or depth_msg.header.frame_id
            friction, cloud = self.perception.cloud(rgb, depth, camera, frame_id, image.header.stamp.to_sec())
        except FrictionWalkError as exc:
            rospy.logerr_throttle(5.0, f"perception: dropped a frame: {exc}")
            return
        stamp = image.header.stamp
        messages = (image_to_msg(friction.labels, "mono8", stamp, frame_id),
                    image_to_msg(friction.material_image(self.perception.materials), "rgb8", stamp, frame_id),
                    image_to_msg(friction.friction_quantile, "32FC1", stamp, frame_id), cloud_to_msg(cloud, stamp))
        with self._publish_lock:
            t = stamp.to_sec()
            # another worker published a newer frame first; a stamp a second or more back is time that
            # jumped (a bag replayed in a loop, a simulation restarted), not a late frame
            if self._last_published - STAMP_JUMP < t <= self._last_published:
                self.stale += 1
                return
            self._last_published = t
            for pub, msg in zip((self.pub_labels, self.pub_material, self.pub_quantile, self.pub_cloud), messages):
                pub.publish(msg)
            self.frames += 1
        rospy.logdebug("perception: frame %.3f in %s", stamp.to_sec(),
                       ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in friction.timings.items()))


def main() -> None:
    run_node("perception", PerceptionNode)
