"""Draw an operator correction in rviz (issue 21): pick rviz's "Publish Point" tool and click the
corners of a region on the floor, in order; a click within ``~close_radius`` (default 0.05 m) of the
first corner closes the polygon, and the node asks ``/friction/set_region_material`` to make it
``~material`` (default cloth; read at each close, so ``rosparam set /correction_tool/material
carpet`` changes the next one; "clear" clears the corrections the polygon overlaps). The answer is
logged in one line. ``~draft`` (visualization_msgs/Marker) shows the corners clicked so far.

Clicks come on ``/clicked_point`` (geometry_msgs/PointStamped) in rviz's fixed frame, which must
be ``map`` (config/friction.rviz); a click in another frame is dropped with a warning.
"""

from __future__ import annotations

import math

import rospy
from geometry_msgs.msg import Point, Point32, PointStamped, PolygonStamped, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker

from friction_walk.ros.params import get_param, run_node
from friction_walk.srv import SetRegionMaterial


class CorrectionToolNode:
    def __init__(self) -> None:
        self.close_radius = get_param("~close_radius", 0.05, lambda r: r > 0, "> 0 m")
        self.corners: list[tuple[float, float]] = []
        self.pub_draft = rospy.Publisher("~draft", Marker, queue_size=1, latch=True)
        self.set_region = rospy.ServiceProxy("/friction/set_region_material", SetRegionMaterial)
        rospy.Subscriber("/clicked_point", PointStamped, self._on_click, queue_size=10)
        rospy.loginfo("correction_tool: click corners with rviz's Publish Point tool; click the first again to "
                      "close (material from ~material, now %s)", rospy.get_param("~material", "cloth"))

    def _on_click(self, msg: PointStamped) -> None:
        if msg.header.frame_id not in ("map", "/map"):
            rospy.logwarn("correction_tool: dropped a click in frame %r: set rviz's fixed frame to map",
                          msg.header.frame_id)
            return
        x, y = msg.point.x, msg.point.y
        if len(self.corners) >= 3 and math.hypot(x - self.corners[0][0], y - self.corners[0][1]) <= self.close_radius:
            self._submit()
        else:
            self.corners.append((x, y))
        self._draw()

    def _submit(self) -> None:
        material = str(rospy.get_param("~material", "cloth"))
        region = PolygonStamped()
        region.header.frame_id, region.header.stamp = "map", rospy.Time.now()
        region.polygon.points = [Point32(x=x, y=y, z=0.0) for x, y in self.corners]
        self.corners = []
        try:
            self.set_region.wait_for_service(timeout=5.0)
            res = self.set_region(region, material)
        except (rospy.ServiceException, rospy.ROSException) as exc:
            rospy.logerr("correction_tool: /friction/set_region_material did not answer: %s", exc)
            return
        (rospy.loginfo if res.success else rospy.logwarn)("correction_tool: %s", res.message)

    def _draw(self) -> None:
        m = Marker(ns="correction_draft", id=0, type=Marker.LINE_STRIP,
                   action=Marker.ADD if self.corners else Marker.DELETE)
        m.header.frame_id, m.header.stamp = "map", rospy.Time.now()
        m.pose.orientation.w = 1.0
        m.scale = Vector3(x=0.01, y=0.0, z=0.0)
        m.color = ColorRGBA(r=1.0, g=0.8, b=0.0, a=1.0)
        m.points = [Point(x=x, y=y, z=0.012) for x, y in self.corners]
        self.pub_draft.publish(m)


def main() -> None:
    run_node("correction_tool", CorrectionToolNode)
