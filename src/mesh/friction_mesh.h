// Surface reconstruction of organized friction clouds (Holz & Behnke 2013, pcl::OrganizedFastMesh).
//
// The library part of the mesh node: no ROS here, so it is unit-tested on synthetic clouds.
// A vertex's intensity carries the friction quantile of its pixel.
#pragma once

#include <pcl/Vertices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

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
  float max_edge_length = 0.1f;    // [m] longest edge of a triangle (<= 0: off)
};

struct MeshStats {
  std::size_t valid_points = 0;
  std::size_t triangles = 0;
};

// Triangulates an organized cloud (height > 1). Returns false with a one-line reason in `error`
// for a cloud it cannot use (unorganized, empty, no finite point).
bool buildFrictionMesh(const FrictionPointCloud::ConstPtr& cloud, const MeshParams& params,
                       std::vector<pcl::Vertices>* polygons, MeshStats* stats, std::string* error);

}  // namespace friction_walk
