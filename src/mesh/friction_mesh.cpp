#include "friction_mesh.h"

#include <pcl/surface/organized_fast_mesh.h>
// PCL ships no precompiled OrganizedFastMesh<PointXYZI>: instantiate it from the template here.
#include <pcl/surface/impl/organized_fast_mesh.hpp>

#include <cmath>

namespace friction_walk {

bool buildFrictionMesh(const FrictionPointCloud::ConstPtr& cloud, const MeshParams& params,
                       std::vector<pcl::Vertices>* polygons, MeshStats* stats, std::string* error) {
  polygons->clear();
  *stats = MeshStats();
  if (!cloud || cloud->empty()) {
    *error = "empty cloud (0 points)";
    return false;
  }
  if (cloud->height <= 1) {
    *error = "cloud is not organized (height " + std::to_string(cloud->height) +
             "): the fast mesh needs the image layout";
    return false;
  }
  for (const auto& p : cloud->points) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) ++stats->valid_points;
  }
  if (stats->valid_points < 3) {
    *error = "cloud has " + std::to_string(stats->valid_points) + " points with data (all NaN?)";
    return false;
  }
  pcl::OrganizedFastMesh<FrictionPoint> mesher;
  mesher.setTriangulationType(pcl::OrganizedFastMesh<FrictionPoint>::TRIANGLE_ADAPTIVE_CUT);
  mesher.setTrianglePixelSize(std::max(1, params.triangle_pixel_size));
  mesher.setAngleTolerance(params.angle_tolerance);
  mesher.setDistanceTolerance(params.distance_tolerance, params.depth_dependent);
  if (params.max_edge_length > 0.f) mesher.setMaxEdgeLength(params.max_edge_length);
  mesher.setInputCloud(cloud);
  mesher.reconstruct(*polygons);
  stats->triangles = polygons->size();
  return true;
}

}  // namespace friction_walk
