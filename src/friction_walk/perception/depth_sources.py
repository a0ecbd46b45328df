"""Every depth a Multisense head publishes, decoded to metres (issue 23; DESIGN.md section 5).

The Carnegie Robotics ``multisense_ros`` driver gives the same stereo depth four ways:

| source | topic | type | unit |
| --- | --- | --- | --- |
| ``depth`` | ``/multisense/depth`` | sensor_msgs/Image 32FC1 | m |
| ``openni_depth`` | ``/multisense/openni_depth`` | sensor_msgs/Image 16UC1 | mm |
| ``disparity`` | ``/multisense/left/disparity`` | sensor_msgs/Image mono16 | 1/16 px |
| ``disparity_image`` | ``/multisense/left/disparity_image`` | stereo_msgs/DisparityImage 32FC1 | px |

Disparity d becomes depth f·B/d; a mono16 disparity carries neither f nor the baseline B, so they
come from the camera_info (f = fx) and the right camera's projection (B = -P[3]/fx) or a given
baseline. Invalid pixels (0, NaN, negative) become NaN. The functions read only the messages'
fields, so the rospy messages of the node and the ``rosbags`` ones of ``bag-to-clouds`` both work.
Colour comes as sensor_msgs/Image (rgb8, bgr8) or CompressedImage (JPEG or PNG, decoded with
OpenCV).
"""

from __future__ import annotations

import numpy as np

from friction_walk.errors import FrictionWalkError

#: source name -> (default topic, message type)
DEPTH_SOURCES = {
    "depth": ("/multisense/depth", "sensor_msgs/Image"),
    "openni_depth": ("/multisense/openni_depth", "sensor_msgs/Image"),
    "disparity": ("/multisense/left/disparity", "sensor_msgs/Image"),
    "disparity_image": ("/multisense/left/disparity_image", "stereo_msgs/DisparityImage"),
}
#: the order a default picks among what is published: metres first, then what needs no calibration
DEPTH_PREFERENCE = ("depth", "openni_depth", "disparity_image", "disparity")
#: the driver's mono16 disparity unit [px]
DISPARITY_SCALE = 1.0 / 16.0
COLOR_TOPIC = "/multisense/left/image_rect_color"
COMPRESSED_TOPIC = COLOR_TOPIC + "/compressed"


class DepthSourceError(FrictionWalkError):
    """A depth or colour message that cannot be decoded (one line: what arrived)."""


#: encoding -> (dtype, channels): every image encoding this project reads or writes
ENCODINGS = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "mono8": (np.uint8, 1), "8UC1": (np.uint8, 1),
             "32FC1": (np.float32, 1), "16UC1": (np.uint16, 1), "mono16": (np.uint16, 1), "rgba8": (np.uint8, 4),
             "bgra8": (np.uint8, 4)}


def _buffer(data) -> np.ndarray:
    """A message's ``data`` as uint8, without a copy where it is bytes (rospy) or an array (rosbags)."""
    if isinstance(data, (bytes, bytearray, memoryview)):
        return np.frombuffer(data, dtype=np.uint8)
    return np.asarray(data, dtype=np.uint8)


def image_array(msg, accept: tuple[str, ...] | None = None) -> np.ndarray:
    """The pixels of a sensor_msgs/Image of one of the ``accept`` encodings (default: any of
    ``ENCODINGS``) as a copy, (H, W) or (H, W, C); row padding and big-endian data handled."""
    if msg.encoding not in (accept or ENCODINGS) or msg.encoding not in ENCODINGS:
        raise DepthSourceError(f"image encoding {msg.encoding!r}, expected {' or '.join(accept or ENCODINGS)}")
    dtype, ch = ENCODINGS[msg.encoding]
    dt = np.dtype(dtype).newbyteorder(">" if getattr(msg, "is_bigendian", 0) else "<")
    row = msg.width * ch * dt.itemsize
    buf = _buffer(msg.data)
    if msg.width == 0 or msg.height == 0 or msg.step < row or buf.size < msg.step * msg.height:
        raise DepthSourceError(f"{msg.width}x{msg.height} {msg.encoding} image with too little data "
                               f"({buf.size} bytes, step {msg.step})")
    a = buf[: msg.step * msg.height].reshape(msg.height, msg.step)[:, :row].copy().view(dt).astype(dtype, copy=False)
    return a.reshape(msg.height, msg.width, ch) if ch > 1 else a.reshape(msg.height, msg.width)


def color_array(msg) -> np.ndarray:
    """(H, W, 3) uint8 RGB from an Image (rgb8, bgr8) or a CompressedImage (JPEG/PNG)."""
    if hasattr(msg, "format"):  # sensor_msgs/CompressedImage
        import cv2

        data = _buffer(msg.data)
        bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
        if bgr is None:
            raise DepthSourceError(f"compressed image ({msg.format!r}, {data.size} bytes) could not be decoded "
                                   f"as JPEG or PNG")
        return np.ascontiguousarray(bgr[:, :, ::-1])
    rgb = image_array(msg, ("rgb8", "bgr8"))
    return np.ascontiguousarray(rgb[:, :, ::-1]) if msg.encoding == "bgr8" else rgb


def _from_disparity(d: np.ndarray, f: float, baseline: float) -> np.ndarray:
    if not (f > 0 and baseline > 0):
        raise DepthSourceError(f"disparity needs a focal length and baseline > 0, got f = {f}, B = {baseline}")
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d > 0, f * baseline / d, np.nan).astype(np.float32)


def depth_meters(source: str, msg, fx: float | None = None, baseline: float | None = None) -> np.ndarray:
    """(H, W) float32 depth [m] of a ``source`` message, NaN where there is none. ``fx`` [px] and
    ``baseline`` [m] are needed for ``disparity`` (mono16) only."""
    if source == "depth":
        z = image_array(msg, ("32FC1",)).astype(np.float32)
        return np.where(np.isfinite(z) & (z > 0), z, np.nan).astype(np.float32)
    if source == "openni_depth":
        mm = image_array(msg, ("16UC1",))
        return np.where(mm > 0, mm.astype(np.float32) / 1000.0, np.nan).astype(np.float32)
    if source == "disparity":
        if fx is None or baseline is None:
            raise DepthSourceError("a mono16 disparity needs the camera's fx and the stereo baseline (the right "
                                   "camera_info, or a baseline parameter)")
        d = image_array(msg, ("mono16",)).astype(np.float32) * DISPARITY_SCALE
        return _from_disparity(d, fx, baseline)
    if source == "disparity_image":
        d = image_array(msg.image, ("32FC1",)).astype(np.float32)
        return _from_disparity(d, float(msg.f), float(msg.T))
    raise DepthSourceError(f"unknown depth source {source!r}; choose one of {', '.join(DEPTH_SOURCES)}")


def baseline_from_right_info(info) -> float:
    """The stereo baseline [m] from the right camera_info's projection: P[3] = -fx·B."""
    p = info.P if hasattr(info, "P") else info.p
    if not p[0] > 0 or not -p[3] > 0:
        raise DepthSourceError(f"the right camera_info's projection has no baseline (P[0] = {p[0]}, P[3] = {p[3]})")
    return float(-p[3] / p[0])


def pick_depth_source(published: set[str]) -> str:
    """The default ``depth_source``: the first of ``DEPTH_PREFERENCE`` whose topic is in ``published``."""
    for name in DEPTH_PREFERENCE:
        if DEPTH_SOURCES[name][0] in published:
            return name
    topics = ", ".join(DEPTH_SOURCES[n][0] for n in DEPTH_PREFERENCE)
    raise DepthSourceError(f"no depth is published: expected one of {topics}")
