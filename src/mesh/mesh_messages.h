// The mesh node's messages, made without per-triangle allocations.
//
// TriangleMesh is published as a pcl_msgs/PolygonMesh and TriangleMeshMarker as a
// visualization_msgs/Marker (TRIANGLE_LIST): same type name, MD5 sum and bytes on the wire as
// those messages, so subscribers see nothing else (the unit test deserializes them as such). Only
// the in-memory form differs: a flat index list instead of one std::vector per triangle, and the
// marker's points and colours written straight from the mesh while it is serialized. A
// 640x480 mesh has ~600 k triangles: building pcl_msgs::PolygonMesh with pcl_conversions
// (and a Marker point by point) took longer than the triangulation itself.
#pragma once

#include <pcl_msgs/PolygonMesh.h>
#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/Marker.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "friction_mesh.h"

namespace friction_walk {

// pcl_msgs/PolygonMesh of triangles: `cloud` holds the vertices as pcl::toPCLPointCloud2 writes a
// pcl::PointCloud<PointXYZI> (fields x, y, z, intensity = friction quantile; 32-byte points).
struct TriangleMesh {
  std_msgs::Header header;
  sensor_msgs::PointCloud2 cloud;
  std::vector<std::uint32_t> triangles;  // 3 vertex indices per triangle
  OrganizedView view() const;             // the vertices, for triangulateOrganized
};

// Fills mesh->cloud from a friction cloud message (FLOAT32 fields x, y, z and friction_quantile, any
// layout), with the message's header, and counts its finite points. The vertex buffer is reused
// (no reallocation for clouds of the same size). False with a reason for a cloud it cannot read.
bool meshCloudFromMsg(const sensor_msgs::PointCloud2& msg, TriangleMesh* mesh, std::size_t* valid_points,
                      std::string* error);

// visualization_msgs/Marker TRIANGLE_LIST of a TriangleMesh, coloured by friction quantile
// (red: none, green: high). Every field but points and colors is in `marker`; those two are made
// from `mesh` (which must outlive the marker) while serializing.
struct TriangleMeshMarker {
  visualization_msgs::Marker marker;
  const TriangleMesh* mesh = nullptr;
};
TriangleMeshMarker makeMarker(const TriangleMesh& mesh);

// Makes glibc serve every allocation from the heap and never give freed memory back: roscpp
// allocates a new serialization buffer per message (20 MB for a 640x480 mesh, 73 MB for its
// marker), which glibc would otherwise map afresh each time, and the kernel fault in and zero
// page by page (a third of the node's time per cloud). Call once at start-up.
void keepLargeBuffersOnHeap();

// The colour of a vertex of friction quantile q (NaN: none).
inline void frictionColor(float q, float rgba[4]) {
  q = std::min(1.f, std::max(0.f, std::isfinite(q) ? q : 0.f));
  rgba[0] = 1.f - q, rgba[1] = q, rgba[2] = 0.2f, rgba[3] = 1.f;
}

}  // namespace friction_walk

namespace ros {
namespace message_traits {

// The traits of message type Wire for a type M serialized as it.
#define FRICTION_WALK_WIRE_TRAITS(M, Wire)                                     \
  template <>                                                                  \
  struct MD5Sum<M> {                                                           \
    static const char* value() { return MD5Sum<Wire>::value(); }               \
    static const char* value(const M&) { return value(); }                     \
  };                                                                           \
  template <>                                                                  \
  struct DataType<M> {                                                         \
    static const char* value() { return DataType<Wire>::value(); }             \
    static const char* value(const M&) { return value(); }                     \
  };                                                                           \
  template <>                                                                  \
  struct Definition<M> {                                                       \
    static const char* value() { return Definition<Wire>::value(); }           \
    static const char* value(const M&) { return value(); }                     \
  };                                                                           \
  template <>                                                                  \
  struct HasHeader<M> : TrueType {};

FRICTION_WALK_WIRE_TRAITS(friction_walk::TriangleMesh, pcl_msgs::PolygonMesh)
FRICTION_WALK_WIRE_TRAITS(friction_walk::TriangleMeshMarker, visualization_msgs::Marker)
#undef FRICTION_WALK_WIRE_TRAITS

}  // namespace message_traits

namespace serialization {

// Written as pcl_msgs/PolygonMesh: header, cloud, polygons (uint32 count; each: uint32 3, 3 indices).
template <>
struct Serializer<friction_walk::TriangleMesh> {
  template <typename Stream>
  static void write(Stream& stream, const friction_walk::TriangleMesh& m) {
    stream.next(m.header);
    stream.next(m.cloud);
    const std::uint32_t n = static_cast<std::uint32_t>(m.triangles.size() / 3);
    stream.next(n);
    std::uint8_t* out = stream.advance(16 * n);
    const std::uint32_t* t = m.triangles.data();
    for (std::uint32_t k = 0; k < n; ++k, t += 3, out += 16) {
      const std::uint32_t polygon[4] = {3u, t[0], t[1], t[2]};
      std::memcpy(out, polygon, sizeof(polygon));
    }
  }
  static std::uint32_t serializedLength(const friction_walk::TriangleMesh& m) {
    return serializationLength(m.header) + serializationLength(m.cloud) + 4 +
           16 * static_cast<std::uint32_t>(m.triangles.size() / 3);
  }
};

// Written as visualization_msgs/Marker, in its field order, points and colors from the mesh.
template <>
struct Serializer<friction_walk::TriangleMeshMarker> {
  template <typename Stream>
  static void write(Stream& stream, const friction_walk::TriangleMeshMarker& mm) {
    const visualization_msgs::Marker& m = mm.marker;
    stream.next(m.header);
    stream.next(m.ns);
    stream.next(m.id);
    stream.next(m.type);
    stream.next(m.action);
    stream.next(m.pose);
    stream.next(m.scale);
    stream.next(m.color);
    stream.next(m.lifetime);
    stream.next(m.frame_locked);
    const auto& cloud = mm.mesh->cloud;
    const auto& tris = mm.mesh->triangles;
    const std::uint32_t n = static_cast<std::uint32_t>(tris.size() / 3 * 3);
    stream.next(n);
    std::uint8_t* out = stream.advance(24 * n);
    for (std::uint32_t k = 0; k < n; ++k, out += 24) {
      float p[3];
      std::memcpy(p, &cloud.data[static_cast<std::size_t>(tris[k]) * cloud.point_step], sizeof(p));
      const double g[3] = {p[0], p[1], p[2]};
      std::memcpy(out, g, sizeof(g));
    }
    stream.next(n);
    out = stream.advance(16 * n);
    for (std::uint32_t k = 0; k < n; ++k, out += 16) {
      float q, rgba[4];
      std::memcpy(&q, &cloud.data[static_cast<std::size_t>(tris[k]) * cloud.point_step + 16], sizeof(q));
      friction_walk::frictionColor(q, rgba);
      std::memcpy(out, rgba, sizeof(rgba));
    }
    stream.next(m.text);
    stream.next(m.mesh_resource);
    stream.next(m.mesh_use_embedded_materials);
  }
  static std::uint32_t serializedLength(const friction_walk::TriangleMeshMarker& mm) {
    const visualization_msgs::Marker& m = mm.marker;  // its points and colors are empty
    const std::uint32_t n = static_cast<std::uint32_t>(mm.mesh->triangles.size() / 3 * 3);
    return serializationLength(m) + (24 + 16) * n;
  }
};

}  // namespace serialization
}  // namespace ros
