// Meshes the organized /friction/cloud for collision checking and display:
// publishes /friction/mesh (pcl_msgs/PolygonMesh; vertex intensity = friction quantile) and
// /friction/mesh_marker (visualization_msgs/Marker TRIANGLE_LIST coloured by friction quantile).
// Bad clouds get one throttled error each and are dropped; the node keeps running.
// The triangulation is friction_mesh.h's (the same triangles as pcl::OrganizedFastMesh, faster) and
// the messages are mesh_messages.h's (the same bytes on the wire, no per-triangle allocation).
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <vector>

#include "friction_mesh.h"
#include "mesh_messages.h"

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
    mesh_pub_ = nh.advertise<TriangleMesh>("/friction/mesh", 1);
    marker_pub_ = nh.advertise<TriangleMeshMarker>("/friction/mesh_marker", 1);
    sub_ = nh.subscribe("/friction/cloud", 1, &FrictionMeshNode::onCloud, this, ros::TransportHints().tcpNoDelay());
    ROS_INFO("friction_mesh: triangle %d px, angle tolerance %.3f rad, max edge %.3f m",
             params_.triangle_pixel_size, params_.angle_tolerance, params_.max_edge_length);
  }

 private:
  void onCloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
    const auto t0 = std::chrono::steady_clock::now();
    std::string error;
    std::size_t valid = 0;
    if (!meshCloudFromMsg(*msg, &mesh_, &valid, &error) ||
        !checkOrganized(msg->width, msg->height, static_cast<std::size_t>(msg->width) * msg->height, valid, &error)) {
      ROS_ERROR_THROTTLE(5.0, "friction_mesh: dropped a cloud: %s", error.c_str());
      return;
    }
    const bool marker = publish_marker_ && marker_pub_.getNumSubscribers() > 0;
    if (mesh_pub_.getNumSubscribers() == 0 && !marker) return;  // nobody listens: save the CPU
    triangulateOrganized(mesh_.view(), params_, &mesh_.triangles);
    mesh_pub_.publish(mesh_);  // serialized here (as pcl_msgs/PolygonMesh), so mesh_ can be reused
    if (marker) marker_pub_.publish(makeMarker(mesh_));
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ROS_DEBUG("friction_mesh: %zu triangles from %zu points in %.1f ms", mesh_.triangles.size() / 3, valid, ms);
    if (msg->width != last_width_ || msg->height != last_height_) clouds_ = 0;  // a new size: a new median
    last_width_ = msg->width, last_height_ = msg->height;
    recent_ms_[clouds_++ % recent_ms_.size()] = ms;
    std::vector<double> recent(recent_ms_.begin(), recent_ms_.begin() + std::min(clouds_, recent_ms_.size()));
    std::nth_element(recent.begin(), recent.begin() + recent.size() / 2, recent.end());
    ROS_INFO_THROTTLE(5.0, "friction_mesh: %ux%u cloud -> %zu triangles; %.1f ms per cloud (median of the last %zu)",
                      msg->width, msg->height, mesh_.triangles.size() / 3, recent[recent.size() / 2], recent.size());
  }

  MeshParams params_;
  bool publish_marker_ = true;
  ros::Publisher mesh_pub_, marker_pub_;
  ros::Subscriber sub_;
  std::array<double, 50> recent_ms_{};  // [ms] the callback's time, last 50 clouds meshed
  std::size_t clouds_ = 0;  // meshed at this size
  std::uint32_t last_width_ = 0, last_height_ = 0;
  TriangleMesh mesh_;  // reused: its buffers keep their size from cloud to cloud
};

}  // namespace friction_walk

int main(int argc, char** argv) {
  ros::init(argc, argv, "friction_mesh");
  friction_walk::keepLargeBuffersOnHeap();
  ros::NodeHandle nh, pnh("~");
  friction_walk::FrictionMeshNode node(nh, pnh);
  ros::spin();
  return 0;
}
