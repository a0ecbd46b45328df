// Surface reconstruction of organized friction clouds (Holz & Behnke 2013, as pcl::OrganizedFastMesh).
//
// The library part of the mesh node: no ROS here, so it is unit-tested on synthetic clouds.
// A vertex's intensity carries the friction quantile of its pixel.
//
// Two implementations of the same triangulation (TRIANGLE_ADAPTIVE_CUT):
// - buildFrictionMesh: this package's loop, writing a flat index list (3 per triangle). It gives
//   the same triangles in the same order as PCL, without PCL's heap allocation per triangle
//   (std::vector<pcl::Vertices>), which took about half of PCL's time at 640x480.
// - buildFrictionMeshPcl: pcl::OrganizedFastMesh itself, the reference the unit test compares to.
#pragma once

#include <pcl/Vertices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace friction_walk {

using FrictionPoint = pcl::PointXYZI;  // intensity = friction quantile Q (dimensionless)
using FrictionPointCloud = pcl::PointCloud<FrictionPoint>;

struct MeshParams {
  int triangle_pixel_size = 1;     // [px] PCL's triangle size: neighbours max(1, n - 1) pixels apart
  float angle_tolerance = 0.2f;    // [rad] edges seen more obliquely than this are shadows (steps)
  float distance_tolerance = -1.f; // [m] max depth jump along an edge (< 0: off)
  bool depth_dependent = false;    // distance_tolerance scales with depth
  float max_edge_length = 0.1f;    // [m] longest edge of a triangle (<= 0: off). As in PCL 1.13,
                                   // when set it replaces the angle and distance tests.
};

struct MeshStats {
  std::size_t valid_points = 0;
  std::size_t triangles = 0;
};

// An organized grid of points: point k has its x, y, z floats at data + k * stride bytes.
struct OrganizedView {
  const std::uint8_t* data = nullptr;
  std::size_t stride = 0;  // [bytes] between consecutive points
  std::uint32_t width = 0, height = 0;
};

// The view of a pcl::PointCloud<PointXYZI>'s points.
OrganizedView viewOf(const FrictionPointCloud& cloud);

// Triangulates an organized grid (TRIANGLE_ADAPTIVE_CUT, viewpoint at the origin) into
// `triangles` (3 indices per triangle, cleared first; its capacity is kept, so a reused vector
// does not reallocate). No check of the grid: see buildFrictionMesh.
void triangulateOrganized(const OrganizedView& grid, const MeshParams& params,
                          std::vector<std::uint32_t>* triangles);

// Counts the points with finite x, y and z.
std::size_t countFinite(const OrganizedView& grid);

// Triangulates an organized cloud (height > 1) into `triangles` (3 indices each). Returns false
// with a one-line reason in `error` for a cloud it cannot use (unorganized, empty, no finite point).
bool buildFrictionMesh(const FrictionPointCloud& cloud, const MeshParams& params,
                       std::vector<std::uint32_t>* triangles, MeshStats* stats, std::string* error);

// The same with pcl::OrganizedFastMesh<PointXYZI> (the reference; slower).
bool buildFrictionMeshPcl(const FrictionPointCloud::ConstPtr& cloud, const MeshParams& params,
                          std::vector<pcl::Vertices>* polygons, MeshStats* stats, std::string* error);

// The checks both share: false with a reason for an empty, unorganized or all-NaN cloud.
bool checkOrganized(std::uint32_t width, std::uint32_t height, std::size_t points, std::size_t valid_points,
                    std::string* error);

}  // namespace friction_walk
