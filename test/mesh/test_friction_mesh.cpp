// The fast mesh of a synthetic organized cloud, as a camera looking down at a floor would see it:
// a floor with a 10 cm step down (a depth discontinuity) and a hole (NaN pixels). No triangle may
// bridge the hole or the step.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../../src/mesh/friction_mesh.h"

using friction_walk::FrictionPointCloud;

namespace {

constexpr int W = 80, H = 60;
constexpr float kF = 60.f, kCx = 39.5f, kCy = 29.5f, kCamHeight = 1.2f;

// Camera looking straight down from kCamHeight: optical z = down. Rows y < H/2 see the floor at
// z = 0, rows y >= H/2 a lower floor (a step down of 0.1 m). Pixels in the hole box are NaN.
bool inHole(int u, int v) { return u >= 10 && u < 20 && v >= 10 && v < 20; }
bool lower(int v) { return v >= H / 2; }

FrictionPointCloud::Ptr makeCloud() {
  FrictionPointCloud::Ptr c(new FrictionPointCloud);
  c->width = W, c->height = H, c->is_dense = false;
  c->points.resize(W * H);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      auto& p = c->points[v * W + u];
      if (inHole(u, v)) {
        p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const float depth = kCamHeight + (lower(v) ? 0.1f : 0.f);
      p.x = (u - kCx) / kF * depth;
      p.y = (v - kCy) / kF * depth;
      p.z = depth;
      p.intensity = lower(v) ? 0.2f : 0.8f;
    }
  }
  return c;
}

}  // namespace

TEST(FrictionMesh, NoTriangleBridgesTheHoleOrTheStep) {
  auto cloud = makeCloud();
  friction_walk::MeshParams params;
  std::vector<pcl::Vertices> tris;
  friction_walk::MeshStats stats;
  std::string error;
  ASSERT_TRUE(friction_walk::buildFrictionMesh(cloud, params, &tris, &stats, &error)) << error;
  ASSERT_GT(tris.size(), static_cast<size_t>((W - 1) * (H - 1)));  // most of both floors is meshed
  for (const auto& t : tris) {
    ASSERT_EQ(t.vertices.size(), 3u);
    int n_lower = 0;
    for (auto i : t.vertices) {
      const int u = i % W, v = i / W;
      EXPECT_FALSE(inHole(u, v));
      const auto& p = cloud->points[i];
      EXPECT_TRUE(std::isfinite(p.z));
      n_lower += lower(v);
    }
    EXPECT_TRUE(n_lower == 0 || n_lower == 3) << "a triangle spans the step";
  }
}

TEST(FrictionMesh, BadCloudsGiveAReason) {
  friction_walk::MeshParams params;
  std::vector<pcl::Vertices> tris;
  friction_walk::MeshStats stats;
  std::string error;
  FrictionPointCloud::Ptr empty(new FrictionPointCloud);
  EXPECT_FALSE(friction_walk::buildFrictionMesh(empty, params, &tris, &stats, &error));
  EXPECT_NE(error.find("empty"), std::string::npos);
  FrictionPointCloud::Ptr flat(new FrictionPointCloud);
  flat->width = 10, flat->height = 1, flat->points.resize(10);
  EXPECT_FALSE(friction_walk::buildFrictionMesh(flat, params, &tris, &stats, &error));
  EXPECT_NE(error.find("not organized"), std::string::npos);
  auto nan = makeCloud();
  for (auto& p : nan->points) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(friction_walk::buildFrictionMesh(nan, params, &tris, &stats, &error));
  EXPECT_NE(error.find("all NaN"), std::string::npos);
}
