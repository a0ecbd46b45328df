"""rviz markers of the operator's corrections (issue 21): each region's outline on the floor and its
material's name, in the material's display colour."""

from __future__ import annotations

from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from friction_walk.knowledge.corrections import RegionCorrection
from friction_walk.materials import MaterialTable


def correction_markers(corrections: list[RegionCorrection], materials: MaterialTable, frame_id: str,
                       stamp) -> MarkerArray:
    out = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
    for i, c in enumerate(corrections):
        rgb = [v / 255.0 for v in materials.by_name(c.material).color]
        line = Marker(ns="friction_corrections", id=2 * i, type=Marker.LINE_STRIP, action=Marker.ADD)
        text = Marker(ns="friction_corrections", id=2 * i + 1, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD)
        for m in (line, text):
            m.header.frame_id, m.header.stamp = frame_id, stamp
            m.pose.orientation.w = 1.0
            m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
        line.scale = Vector3(x=0.015, y=0.0, z=0.0)
        line.points = [Point(x=float(x), y=float(y), z=0.01) for x, y in [*c.polygon, c.polygon[0]]]
        centre = c.polygon.mean(axis=0)
        text.pose.position = Point(x=float(centre[0]), y=float(centre[1]), z=0.08)
        text.scale = Vector3(x=0.0, y=0.0, z=0.06)
        text.text = f"{c.material} (operator)"
        out.markers += [line, text]
    return out
