"""One stereo frame as the ``multisense_ros`` driver publishes it (issue 23; DESIGN.md section 5):
the sim node publishes these, and the driver-layout fixture bag records them. One encoder, so the
live sim and the bag cannot drift apart.

| topic | type |
| --- | --- |
| ``/multisense/left/image_rect_color`` (+ ``/compressed``, JPEG) | sensor_msgs/Image rgb8 (CompressedImage) |
| ``/multisense/left/camera_info``, ``/multisense/left/image_rect_color/camera_info`` | sensor_msgs/CameraInfo |
| ``/multisense/right/image_rect_color``, ``/multisense/right/camera_info`` (P[3] = -fx·B) | rgb8, CameraInfo |
| ``/multisense/depth`` | Image 32FC1 [m] |
| ``/multisense/openni_depth`` | Image 16UC1 [mm] |
| ``/multisense/left/disparity`` | Image mono16 [1/16 px] |
| ``/multisense/left/disparity_image`` | stereo_msgs/DisparityImage 32FC1 [px] |
"""

from __future__ import annotations

import cv2
import numpy as np
import rospy
from sensor_msgs.msg import CompressedImage
from stereo_msgs.msg import DisparityImage

from friction_walk.perception.depth_sources import COLOR_TOPIC, COMPRESSED_TOPIC, DEPTH_SOURCES, DISPARITY_SCALE
from friction_walk.ros.conversions import camera_info_msg, image_to_msg
from friction_walk.sim.camera import CameraModel

LEFT_INFO = "/multisense/left/camera_info"
COLOR_INFO = COLOR_TOPIC + "/camera_info"
RIGHT_COLOR = "/multisense/right/image_rect_color"
RIGHT_INFO = "/multisense/right/camera_info"
#: every topic of the layout, in the order ``frame_messages`` yields them
TOPICS = (COLOR_TOPIC, COMPRESSED_TOPIC, LEFT_INFO, COLOR_INFO, RIGHT_COLOR, RIGHT_INFO,
          *(DEPTH_SOURCES[n][0] for n in ("depth", "openni_depth", "disparity", "disparity_image")))


def compressed_msg(rgb: np.ndarray, stamp: rospy.Time, frame_id: str, quality: int = 90) -> CompressedImage:
    ok, data = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    msg = CompressedImage(format="rgb8; jpeg compressed bgr8", data=data.tobytes())
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    return msg


def frame_messages(camera: CameraModel, left_rgb: np.ndarray, depth: np.ndarray, stamp: rospy.Time,
                   left_frame: str, right_frame: str, right_rgb: np.ndarray | None = None,
                   wanted: set[str] | None = None) -> dict:
    """topic -> message for one frame (``wanted``: only those topics; None: all). Depth [m] is NaN
    where stereo has none; every depth topic encodes the same depth in its own unit."""
    def want(t: str) -> bool:
        return wanted is None or t in wanted

    out: dict = {}
    if want(COLOR_TOPIC):
        out[COLOR_TOPIC] = image_to_msg(left_rgb, "rgb8", stamp, left_frame)
    if want(COMPRESSED_TOPIC):
        out[COMPRESSED_TOPIC] = compressed_msg(left_rgb, stamp, left_frame)
    for t in (LEFT_INFO, COLOR_INFO):
        if want(t):
            out[t] = camera_info_msg(camera, stamp, left_frame)
    if right_rgb is not None and want(RIGHT_COLOR):
        out[RIGHT_COLOR] = image_to_msg(right_rgb, "rgb8", stamp, right_frame)
    if want(RIGHT_INFO):
        out[RIGHT_INFO] = camera_info_msg(camera, stamp, right_frame, right=True)
    valid = np.isfinite(depth) & (depth > 0)
    z = np.where(valid, depth, np.nan).astype(np.float32)
    topic = {n: DEPTH_SOURCES[n][0] for n in DEPTH_SOURCES}
    if want(topic["depth"]):
        out[topic["depth"]] = image_to_msg(z, "32FC1", stamp, left_frame)
    if want(topic["openni_depth"]):
        mm = np.where(valid, np.clip(np.round(z * 1000.0), 1, 65535), 0).astype(np.uint16)
        out[topic["openni_depth"]] = image_to_msg(mm, "16UC1", stamp, left_frame)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(valid, camera.fx * camera.baseline / z, 0.0)
    if want(topic["disparity"]):
        sixteenths = np.clip(np.round(d / DISPARITY_SCALE), 0, 65535).astype(np.uint16)
        out[topic["disparity"]] = image_to_msg(sixteenths, "mono16", stamp, left_frame)
    if want(topic["disparity_image"]):
        msg = DisparityImage(f=camera.fx, T=camera.baseline, min_disparity=0.0, max_disparity=float(camera.width),
                             delta_d=DISPARITY_SCALE)
        msg.header.stamp, msg.header.frame_id = stamp, left_frame
        msg.image = image_to_msg(np.where(valid, d, -1.0).astype(np.float32), "32FC1", stamp, left_frame)
        out[topic["disparity_image"]] = msg
    return out
