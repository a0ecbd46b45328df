// The mesh node's messages (mesh_messages.h) are, on the wire, the pcl_msgs/PolygonMesh and
// visualization_msgs/Marker the node made before with pcl::OrganizedFastMesh and pcl_conversions
// (mesh_reference.h): serialized, then read back as those message types, they hold the same frame,
// cloud layout, vertex values and triangles (the stamp now to the nanosecond: pcl_conversions
// kept microseconds), and the marker the same bytes. No ROS master needed.
#include <gtest/gtest.h>

#include <ros/serialization.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "../../src/mesh/mesh_messages.h"
#include "mesh_reference.h"

namespace fw = friction_walk;

namespace {

// A floor with a box and a NaN hole, in the perception node's cloud layout.
sensor_msgs::PointCloud2 sceneCloud(int w = 64, int h = 48) {
  return fw::reference::perceptionCloud(w, h, [w, h](int u, int v, float* p) {
    float z = 1.0f + 1.5f * v / h;
    if (u > w / 2 && u < 3 * w / 4 && v > h / 2) z -= 0.3f;
    if (u > 5 && u < 12 && v > 5 && v < 10) z = std::numeric_limits<float>::quiet_NaN();
    p[0] = (u - 0.5f * w) / 50.f * z, p[1] = (v - 0.5f * h) / 50.f * z, p[2] = z;
    p[3] = u < w / 2 ? 0.15f : (v % 7 == 0 ? std::numeric_limits<float>::quiet_NaN() : 0.85f);
  });
}

template <typename M>
std::vector<uint8_t> bytesOf(const M& m) {
  const auto s = ros::serialization::serializeMessage(m);
  return std::vector<uint8_t>(s.buf.get(), s.buf.get() + s.num_bytes);
}

template <typename M>
M readAs(const std::vector<uint8_t>& bytes) {
  M m;
  ros::serialization::IStream in(const_cast<uint8_t*>(bytes.data()) + 4, bytes.size() - 4);
  ros::serialization::deserialize(in, m);
  EXPECT_EQ(in.getLength(), 0u) << "bytes left over";
  return m;
}

struct Both {
  fw::TriangleMesh mesh;
  pcl_msgs::PolygonMesh ref_mesh;
  visualization_msgs::Marker ref_marker;
};

Both meshBoth(const sensor_msgs::PointCloud2& msg, const fw::MeshParams& params) {
  Both b;
  std::size_t valid = 0;
  std::string error;
  EXPECT_TRUE(fw::meshCloudFromMsg(msg, &b.mesh, &valid, &error)) << error;
  fw::triangulateOrganized(b.mesh.view(), params, &b.mesh.triangles);
  fw::FrictionPointCloud::Ptr cloud(new fw::FrictionPointCloud);
  fw::reference::toPclCloud(msg, cloud.get());
  std::vector<pcl::Vertices> polygons;
  fw::MeshStats stats;
  EXPECT_TRUE(fw::buildFrictionMeshPcl(cloud, params, &polygons, &stats, &error)) << error;
  EXPECT_EQ(valid, stats.valid_points);
  b.ref_marker = fw::reference::markerMsg(msg.header, *cloud, polygons);
  b.ref_mesh = fw::reference::meshMsg(msg.header, *cloud, std::move(polygons));
  return b;
}

}  // namespace

TEST(MeshMessages, TypesAreThoseOnTheWire) {
  namespace mt = ros::message_traits;
  EXPECT_STREQ(mt::md5sum<fw::TriangleMesh>(), mt::md5sum<pcl_msgs::PolygonMesh>());
  EXPECT_STREQ(mt::datatype<fw::TriangleMesh>(), "pcl_msgs/PolygonMesh");
  EXPECT_STREQ(mt::definition<fw::TriangleMesh>(), mt::definition<pcl_msgs::PolygonMesh>());
  EXPECT_STREQ(mt::md5sum<fw::TriangleMeshMarker>(), mt::md5sum<visualization_msgs::Marker>());
  EXPECT_STREQ(mt::datatype<fw::TriangleMeshMarker>(), "visualization_msgs/Marker");
}

TEST(MeshMessages, MeshReadsBackAsThePclConversionsMesh) {
  for (int px : {1, 3}) {
    fw::MeshParams params;
    params.triangle_pixel_size = px;
    const auto b = meshBoth(sceneCloud(), params);
    const auto bytes = bytesOf(b.mesh);
    ASSERT_EQ(bytes.size(), bytesOf(b.ref_mesh).size());
    const auto got = readAs<pcl_msgs::PolygonMesh>(bytes);
    const auto& ref = b.ref_mesh;
    // the cloud's stamp to the nanosecond (pcl_conversions kept microseconds)
    EXPECT_EQ(got.header.stamp, ros::Time(12, 345));
    EXPECT_EQ(got.cloud.header.stamp, ros::Time(12, 345));
    EXPECT_EQ(ref.header.stamp, ros::Time(12, 0));
    EXPECT_EQ(got.header.frame_id, "camera");
    EXPECT_EQ(got.header.frame_id, ref.header.frame_id);
    EXPECT_EQ(got.cloud.header.frame_id, ref.cloud.header.frame_id);
    EXPECT_EQ(got.cloud.width, ref.cloud.width);
    EXPECT_EQ(got.cloud.height, ref.cloud.height);
    EXPECT_EQ(got.cloud.point_step, ref.cloud.point_step);
    EXPECT_EQ(got.cloud.row_step, ref.cloud.row_step);
    EXPECT_EQ(got.cloud.is_dense, ref.cloud.is_dense);
    EXPECT_EQ(got.cloud.is_bigendian, ref.cloud.is_bigendian);
    ASSERT_EQ(got.cloud.fields.size(), ref.cloud.fields.size());
    for (size_t k = 0; k < ref.cloud.fields.size(); ++k) {
      EXPECT_EQ(got.cloud.fields[k].name, ref.cloud.fields[k].name);
      EXPECT_EQ(got.cloud.fields[k].offset, ref.cloud.fields[k].offset);
      EXPECT_EQ(got.cloud.fields[k].datatype, ref.cloud.fields[k].datatype);
      EXPECT_EQ(got.cloud.fields[k].count, ref.cloud.fields[k].count);
    }
    // every field's bytes (NaNs included); the padding between them is not data
    ASSERT_EQ(got.cloud.data.size(), ref.cloud.data.size());
    size_t differing = 0;
    for (size_t p = 0; p < ref.cloud.data.size(); p += ref.cloud.point_step)
      for (const auto& f : ref.cloud.fields)
        differing += std::memcmp(&got.cloud.data[p + f.offset], &ref.cloud.data[p + f.offset], 4) != 0;
    EXPECT_EQ(differing, 0u);
    ASSERT_EQ(got.polygons.size(), ref.polygons.size());
    ASSERT_GT(got.polygons.size(), px == 1 ? 4000u : 400u);
    for (size_t k = 0; k < ref.polygons.size(); ++k) ASSERT_EQ(got.polygons[k].vertices, ref.polygons[k].vertices) << k;
  }
}

TEST(MeshMessages, MarkerHasTheReferenceBytes) {
  const auto b = meshBoth(sceneCloud(), fw::MeshParams());
  const auto marker = fw::makeMarker(b.mesh);
  const auto bytes = bytesOf(marker);
  EXPECT_EQ(bytes, bytesOf(b.ref_marker));
  const auto got = readAs<visualization_msgs::Marker>(bytes);
  EXPECT_EQ(got.points.size(), 3 * b.mesh.triangles.size() / 3);
  EXPECT_EQ(got.type, visualization_msgs::Marker::TRIANGLE_LIST);
}

TEST(MeshMessages, AnyLayoutIsRead) {
  // x y z friction_quantile in another order, a row padding: the same mesh cloud
  const auto msg = sceneCloud(20, 10);
  sensor_msgs::PointCloud2 odd = msg;
  odd.point_step = 20;
  odd.row_step = 20 * odd.width + 8;
  odd.fields.clear();
  const char* names[4] = {"friction_quantile", "z", "x", "y"};
  const int from[4] = {20, 8, 0, 4};
  for (int k = 0; k < 4; ++k) {
    sensor_msgs::PointField f;
    f.name = names[k], f.offset = 4 * k + 4, f.datatype = sensor_msgs::PointField::FLOAT32, f.count = 1;
    odd.fields.push_back(f);
  }
  odd.data.assign(static_cast<size_t>(odd.row_step) * odd.height, 0);
  for (size_t v = 0; v < odd.height; ++v)
    for (size_t u = 0; u < odd.width; ++u)
      for (int k = 0; k < 4; ++k)
        std::memcpy(&odd.data[v * odd.row_step + u * 20 + 4 * k + 4], &msg.data[v * msg.row_step + u * 28 + from[k]],
                    4);
  fw::TriangleMesh a, b;
  std::size_t va = 0, vb = 0;
  std::string error;
  ASSERT_TRUE(fw::meshCloudFromMsg(msg, &a, &va, &error)) << error;
  ASSERT_TRUE(fw::meshCloudFromMsg(odd, &b, &vb, &error)) << error;
  EXPECT_EQ(va, vb);
  EXPECT_EQ(a.cloud.data, b.cloud.data);
}

TEST(MeshMessages, BadCloudsGiveAReason) {
  fw::TriangleMesh mesh;
  std::size_t valid = 0;
  std::string error;
  EXPECT_FALSE(fw::meshCloudFromMsg(sensor_msgs::PointCloud2(), &mesh, &valid, &error));
  EXPECT_NE(error.find("FLOAT32 fields"), std::string::npos);
  auto truncated = sceneCloud();
  truncated.data.resize(truncated.data.size() - 1);
  EXPECT_FALSE(fw::meshCloudFromMsg(truncated, &mesh, &valid, &error));
  EXPECT_NE(error.find("truncated"), std::string::npos);
  auto short_rows = sceneCloud();
  short_rows.row_step = 10;
  EXPECT_FALSE(fw::meshCloudFromMsg(short_rows, &mesh, &valid, &error));
  auto no_q = sceneCloud();
  no_q.fields[5].datatype = sensor_msgs::PointField::FLOAT64;
  EXPECT_FALSE(fw::meshCloudFromMsg(no_q, &mesh, &valid, &error));
}
