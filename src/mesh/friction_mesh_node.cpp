// Meshes the organized /friction/cloud for collision checking and display:
// publishes /friction/mesh (pcl_msgs/PolygonMesh; vertex intensity = friction quantile) and
// /friction/mesh_marker (visualization_msgs/Marker TRIANGLE_LIST coloured by friction quantile).
// Bad clouds get one throttled error each and are dropped; the node keeps running.
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_msgs/PolygonMesh.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <visualization_msgs/Marker.h>

#include <algorithm>
#include <chrono>

#include "friction_mesh.h"

namespace friction_walk {

class FrictionMeshNode {
 public:
  explicit FrictionMeshNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
    pnh.param("triangle_pixel_size", params_.triangle_pixel_size, 1);
    double angle = params_.angle_tolerance, dist = params_.distance_tolerance, edge = params_.max_edge_length;
    pnh.param("angle_tolerance", angle, angle);
    pnh.param("distance_tolerance", dist, dist);
    pnh.param("depth_dependent", params_.depth_dependent, false);
    pnh.param("max_edge_length", edge, edge);
    pnh.param("publish_marker", publish_marker_, true);
    if (params_.triangle_pixel_size < 1) {
      ROS_FATAL("friction_mesh: parameter ~triangle_pixel_size = %d must be >= 1", params_.triangle_pixel_size);
      ros::shutdown();
      return;
    }
    params_.angle_tolerance = static_cast<float>(angle);
    params_.distance_tolerance = static_cast<float>(dist);
    params_.max_edge_length = static_cast<float>(edge);
    mesh_pub_ = nh.advertise<pcl_msgs::PolygonMesh>("/friction/mesh", 1);
    marker_pub_ = nh.advertise<visualization_msgs::Marker>("/friction/mesh_marker", 1);
    sub_ = nh.subscribe("/friction/cloud", 1, &FrictionMeshNode::onCloud, this, ros::TransportHints().tcpNoDelay());
    ROS_INFO("friction_mesh: triangle %d px, angle tolerance %.3f rad, max edge %.3f m",
             params_.triangle_pixel_size, params_.angle_tolerance, params_.max_edge_length);
  }

 private:
  bool toFrictionCloud(const sensor_msgs::PointCloud2& msg, FrictionPointCloud* out, std::string* error) {
    bool has_q = false, has_xyz = 0;
    int xyz = 0;
    for (const auto& f : msg.fields) {
      if (f.name == "friction_quantile" && f.datatype == sensor_msgs::PointField::FLOAT32) has_q = true;
      if ((f.name == "x" || f.name == "y" || f.name == "z") && f.datatype == sensor_msgs::PointField::FLOAT32) ++xyz;
    }
    has_xyz = xyz == 3;
    if (!has_xyz || !has_q) {
      *error = "cloud needs FLOAT32 fields x, y, z and friction_quantile";
      return false;
    }
    if (msg.width * msg.height == 0 || msg.data.size() < static_cast<size_t>(msg.row_step) * msg.height) {
      *error = "empty or truncated cloud";
      return false;
    }
    out->width = msg.width;
    out->height = msg.height;
    out->is_dense = false;
    out->points.resize(static_cast<size_t>(msg.width) * msg.height);
    sensor_msgs::PointCloud2ConstIterator<float> x(msg, "x"), y(msg, "y"), z(msg, "z"), q(msg, "friction_quantile");
    for (auto& p : out->points) {
      p.x = *x;
      p.y = *y;
      p.z = *z;
      p.intensity = *q;
      ++x, ++y, ++z, ++q;
    }
    return true;
  }

  void onCloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
    const auto t0 = std::chrono::steady_clock::now();
    FrictionPointCloud::Ptr cloud(new FrictionPointCloud);
    std::string error;
    std::vector<pcl::Vertices> polygons;
    MeshStats stats;
    if (!toFrictionCloud(*msg, cloud.get(), &error) || !buildFrictionMesh(cloud, params_, &polygons, &stats, &error)) {
      ROS_ERROR_THROTTLE(5.0, "friction_mesh: dropped a cloud: %s", error.c_str());
      return;
    }
    pcl_conversions::toPCL(msg->header, cloud->header);
    pcl::PolygonMesh mesh;
    pcl::toPCLPointCloud2(*cloud, mesh.cloud);
    mesh.polygons = std::move(polygons);
    mesh.header = cloud->header;
    pcl_msgs::PolygonMesh out;
    pcl_conversions::fromPCL(mesh, out);
    mesh_pub_.publish(out);
    if (publish_marker_ && marker_pub_.getNumSubscribers() > 0) publishMarker(*msg, *cloud, mesh.polygons);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ROS_DEBUG("friction_mesh: %zu triangles from %zu points in %.1f ms", stats.triangles, stats.valid_points, ms);
  }

  void publishMarker(const sensor_msgs::PointCloud2& msg, const FrictionPointCloud& cloud,
                     const std::vector<pcl::Vertices>& polygons) {
    visualization_msgs::Marker m;
    m.header = msg.header;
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
        c.r = 1.f - q, c.g = q, c.b = 0.2f, c.a = 1.f;  // red: no friction, green: high friction
        m.points.push_back(g);
        m.colors.push_back(c);
      }
    }
    marker_pub_.publish(m);
  }

  MeshParams params_;
  bool publish_marker_ = true;
  ros::Publisher mesh_pub_, marker_pub_;
  ros::Subscriber sub_;
};

}  // namespace friction_walk

int main(int argc, char** argv) {
  ros::init(argc, argv, "friction_mesh");
  ros::NodeHandle nh, pnh("~");
  friction_walk::FrictionMeshNode node(nh, pnh);
  ros::spin();
  return 0;
}
