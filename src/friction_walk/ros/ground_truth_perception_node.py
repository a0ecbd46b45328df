"""Perception with a perfect segmentation, for checking the live chain apart from SegNet.

Subscribes the simulator's ground-truth ``/sim/material_labels`` (mono8 material ids, 255 = none),
``/multisense/depth`` (32FC1 m or 16UC1 mm) and ``/multisense/left/camera_info``, pairs them by
exact stamp (the sim stamps all three alike) and publishes the organized ``/friction/cloud`` in
the camera's optical frame, as the perception node does, with each pixel's friction that of its
true material (``planning/ground_truth.label_friction_tables``; no material, e.g. the robot's own body,
is friction 0). Everything downstream (self filter, map fusion, planning) runs unchanged;
``bringup.launch perception:=ground-truth`` starts this node instead of SegNet.

``~probabilities`` (default false here; bringup.launch ``ground_truth_probabilities``, default
true there): also publish one-hot class probabilities (none where no material), so that the map
and the planner read soles by the mixture rule, as from SegNet and as run-scenario's ground truth
(planning/ground_truth.py), and a friction memory can learn from the footsteps. False: quantiles
alone (the planner then takes the minimum rule). Bringup runs the planner's map on the lowest
observation per voxel for ground truth (``map_policy`` lowest): true labels have no noise to pool,
and pooled views filled a dropped towel in over several views, which a replan made at its first
sign walked beside (README, "Friction that improves with experience" and "Walking with eyes open").
"""

from __future__ import annotations

import message_filters
import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from friction_walk.errors import FrictionWalkError
from friction_walk.materials import NO_LABEL, load_materials
from friction_walk.perception.cloud_builder import organized_cloud
from friction_walk.planning.ground_truth import label_friction_tables
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.ros.conversions import camera_model_from_info, depth_to_meters, msg_to_image
from friction_walk.ros.params import get_param, run_node

BUFF = 2 ** 24


class GroundTruthPerceptionNode:
    def __init__(self) -> None:
        self.eta = get_param("~eta", 0.95, lambda e: 0.0 < e < 1.0, "in (0, 1)")
        self.materials = load_materials()
        self.mean_lut, self.quantile_lut = label_friction_tables(self.eta, self.materials)
        self.colors = np.vstack([self.materials.colors, np.full((256 - len(self.materials), 3), 128)]).astype(np.uint8)
        k = len(self.materials)
        self.one_hot = np.vstack([np.eye(k), np.zeros((256 - k, k))]).astype(np.float32) \
            if get_param("~probabilities", False) else None
        self.pub_cloud = rospy.Publisher("/friction/cloud", PointCloud2, queue_size=1)
        subs = [message_filters.Subscriber("/sim/material_labels", Image, queue_size=2, buff_size=BUFF),
                message_filters.Subscriber("/multisense/depth", Image, queue_size=2, buff_size=BUFF),
                message_filters.Subscriber("/multisense/left/camera_info", CameraInfo, queue_size=2)]
        self.sync = message_filters.TimeSynchronizer(subs, 4)
        self.sync.registerCallback(self._on_frame)
        what = "one-hot class probabilities" if self.one_hot is not None else "quantiles alone, no probabilities"
        rospy.loginfo("ground_truth_perception: /sim/material_labels + /multisense/depth -> /friction/cloud "
                      "(eta %.2f, %s)", self.eta, what)

    def _on_frame(self, labels_msg: Image, depth_msg: Image, info: CameraInfo) -> None:
        try:
            labels = msg_to_image(labels_msg, ("mono8", "8UC1"))
            depth = depth_to_meters(depth_msg)
            camera = camera_model_from_info(info)
            mean, quantile = self.mean_lut[labels], self.quantile_lut[labels]
            rgb = self.colors[labels]
            cloud = organized_cloud(depth, camera, rgb, labels.astype(np.uint8), mean, quantile,
                                    labels_msg.header.frame_id or info.header.frame_id,
                                    labels_msg.header.stamp.to_sec(),
                                    None if self.one_hot is None else self.one_hot[labels])
        except FrictionWalkError as exc:
            rospy.logerr_throttle(5.0, f"ground_truth_perception: dropped a frame: {exc}")
            return
        self.pub_cloud.publish(cloud_to_msg(cloud, labels_msg.header.stamp))
        rospy.logdebug("ground_truth_perception: frame %.3f, %.0f %% labelled", labels_msg.header.stamp.to_sec(),
                       100.0 * float(np.mean(labels != NO_LABEL)))


def main() -> None:
    run_node("ground_truth_perception", GroundTruthPerceptionNode)
