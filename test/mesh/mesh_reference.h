// The mesh node's former path, kept as the reference that test_mesh_messages compares the node's
// messages to and that bench_friction_mesh times: the cloud message read into a
// pcl::PointCloud<PointXYZI> with PointCloud2 iterators, pcl::OrganizedFastMesh, the mesh message
// made with pcl::toPCLPointCloud2 + pcl_conversions, the marker built point by point. Plus a
// friction cloud message in the perception node's layout (cloud_conversions.py) for both.
#pragma once

#include <pcl/conversions.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_msgs/PolygonMesh.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <visualization_msgs/Marker.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "../../src/mesh/friction_mesh.h"

namespace friction_walk {
namespace reference {

// x y z rgb friction_mean friction_quantile (FLOAT32) material (UINT8), 28-byte points, as the
// perception node publishes /friction/cloud. point(u, v, xyzq) fills one pixel.
inline sensor_msgs::PointCloud2 perceptionCloud(int width, int height,
                                                const std::function<void(int, int, float*)>& point) {
  sensor_msgs::PointCloud2 msg;
  msg.header.frame_id = "camera";
  msg.header.stamp.sec = 12, msg.header.stamp.nsec = 345;
  msg.height = height, msg.width = width;
  const char* names[7] = {"x", "y", "z", "rgb", "friction_mean", "friction_quantile", "material"};
  for (int k = 0; k < 7; ++k) {
    sensor_msgs::PointField f;
    f.name = names[k];
    f.offset = 4 * k;
    f.datatype = k < 6 ? sensor_msgs::PointField::FLOAT32 : sensor_msgs::PointField::UINT8;
    f.count = 1;
    msg.fields.push_back(f);
  }
  msg.point_step = 28;
  msg.row_step = 28 * width;
  msg.is_dense = false;
  msg.data.assign(static_cast<std::size_t>(msg.row_step) * height, 0);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      float xyzq[4];
      point(u, v, xyzq);
      std::uint8_t* p = &msg.data[static_cast<std::size_t>(v) * msg.row_step + 28 * u];
      std::memcpy(p, xyzq, 12);
      std::memcpy(p + 16, &xyzq[3], 4);  // friction_mean = quantile here
      std::memcpy(p + 20, &xyzq[3], 4);
      p[24] = 3;
    }
  return msg;
}

// The node's former toFrictionCloud (for the well-formed clouds the tests give it).
inline void toPclCloud(const sensor_msgs::PointCloud2& msg, FrictionPointCloud* out) {
  out->width = msg.width;
  out->height = msg.height;
  out->is_dense = false;
  out->points.resize(static_cast<std::size_t>(msg.width) * msg.height);
  sensor_msgs::PointCloud2ConstIterator<float> x(msg, "x"), y(msg, "y"), z(msg, "z"), q(msg, "friction_quantile");
  for (auto& p : out->points) {
    p.x = *x, p.y = *y, p.z = *z, p.intensity = *q;
    ++x, ++y, ++z, ++q;
  }
}

inline pcl_msgs::PolygonMesh meshMsg(const std_msgs::Header& header, FrictionPointCloud& cloud,
                                     std::vector<pcl::Vertices> polygons) {
  pcl_conversions::toPCL(header, cloud.header);
  pcl::PolygonMesh mesh;
  pcl::toPCLPointCloud2(cloud, mesh.cloud);
  mesh.polygons = std::move(polygons);
  mesh.header = cloud.header;
  pcl_msgs::PolygonMesh out;
  pcl_conversions::fromPCL(mesh, out);
  return out;
}

inline visualization_msgs::Marker markerMsg(const std_msgs::Header& header, const FrictionPointCloud& cloud,
                                            const std::vector<pcl::Vertices>& polygons) {
  visualization_msgs::Marker m;
  m.header = header;
  m.ns = "friction_mesh";
  m.type = visualization_msgs::Marker::TRIANGLE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 1.0;
  m.points.reserve(polygons.size() * 3);
  m.colors.reserve(polygons.size() * 3);
  for (const auto& tri : polygons) {
    if (tri.vertices.size() != 3) continue;
    for (auto i : tri.vertices) {
      const auto& p = cloud.points[i];
      geometry_msgs::Point g;
      g.x = p.x, g.y = p.y, g.z = p.z;
      std_msgs::ColorRGBA c;
      const float q = std::min(1.f, std::max(0.f, std::isfinite(p.intensity) ? p.intensity : 0.f));
      c.r = 1.f - q, c.g = q, c.b = 0.2f, c.a = 1.f;
      m.points.push_back(g);
      m.colors.push_back(c);
    }
  }
  return m;
}

}  // namespace reference
}  // namespace friction_walk
