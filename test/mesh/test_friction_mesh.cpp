// The fast mesh of a synthetic organized cloud, as a camera looking down at a floor would see it:
// a floor with a 10 cm step down (a depth discontinuity) and a hole (NaN pixels). No triangle may
// bridge the hole or the step, with this package's triangulation as with pcl::OrganizedFastMesh.
// And the package's triangulation gives PCL's triangles, in PCL's order, on varied clouds and settings.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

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

// Both implementations, as one list of triangles.
std::vector<std::vector<uint32_t>> meshOf(bool pcl_mesher, const FrictionPointCloud::Ptr& cloud,
                                          const friction_walk::MeshParams& params, bool* ok, std::string* error) {
  friction_walk::MeshStats stats;
  std::vector<std::vector<uint32_t>> out;
  if (pcl_mesher) {
    std::vector<pcl::Vertices> polygons;
    *ok = friction_walk::buildFrictionMeshPcl(cloud, params, &polygons, &stats, error);
    for (const auto& p : polygons) out.emplace_back(p.vertices.begin(), p.vertices.end());
  } else {
    std::vector<uint32_t> flat;
    *ok = friction_walk::buildFrictionMesh(*cloud, params, &flat, &stats, error);
    for (size_t k = 0; k + 2 < flat.size(); k += 3) out.push_back({flat[k], flat[k + 1], flat[k + 2]});
  }
  EXPECT_EQ(stats.triangles, out.size());
  return out;
}

class BothMeshers : public ::testing::TestWithParam<bool> {};  // true: pcl::OrganizedFastMesh

TEST_P(BothMeshers, NoTriangleBridgesTheHoleOrTheStep) {
  auto cloud = makeCloud();
  friction_walk::MeshParams params;
  bool ok = false;
  std::string error;
  const auto tris = meshOf(GetParam(), cloud, params, &ok, &error);
  ASSERT_TRUE(ok) << error;
  ASSERT_GT(tris.size(), static_cast<size_t>((W - 1) * (H - 1)));  // most of both floors is meshed
  for (const auto& t : tris) {
    ASSERT_EQ(t.size(), 3u);
    int n_lower = 0;
    for (auto i : t) {
      const int u = i % W, v = i / W;
      EXPECT_FALSE(inHole(u, v));
      const auto& p = cloud->points[i];
      EXPECT_TRUE(std::isfinite(p.z));
      n_lower += lower(v);
    }
    EXPECT_TRUE(n_lower == 0 || n_lower == 3) << "a triangle spans the step";
  }
}

TEST_P(BothMeshers, BadCloudsGiveAReason) {
  friction_walk::MeshParams params;
  bool ok = true;
  std::string error;
  FrictionPointCloud::Ptr empty(new FrictionPointCloud);
  meshOf(GetParam(), empty, params, &ok, &error);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("empty"), std::string::npos);
  FrictionPointCloud::Ptr flat(new FrictionPointCloud);
  flat->width = 10, flat->height = 1, flat->points.resize(10);
  ok = true;
  meshOf(GetParam(), flat, params, &ok, &error);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("not organized"), std::string::npos);
  auto nan = makeCloud();
  for (auto& p : nan->points) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  ok = true;
  meshOf(GetParam(), nan, params, &ok, &error);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("all NaN"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(FrictionMesh, BothMeshers, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) { return i.param ? "Pcl" : "Package"; });

// A rough scene: a tilted floor with noise, a box (steps on four sides), NaN blobs and scattered
// NaN pixels, an inf; depth differences of every size, so every branch of the cut and the edge
// tests is taken.
FrictionPointCloud::Ptr roughCloud(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, 0.004f);
  std::uniform_real_distribution<float> uni(0.f, 1.f);
  FrictionPointCloud::Ptr c(new FrictionPointCloud);
  c->width = w, c->height = h, c->is_dense = false;
  c->points.resize(static_cast<size_t>(w) * h);
  const float f = 0.8f * w;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      auto& p = c->points[v * w + u];
      float z = 1.0f + 2.0f * v / h + noise(rng);
      if (u > w / 3 && u < w / 2 && v > h / 3 && v < 2 * h / 3) z -= 0.25f;  // a box
      if (uni(rng) < 0.01f || (u - w / 4) * (u - w / 4) + (v - h / 4) * (v - h / 4) < h * h / 64) {
        z = std::numeric_limits<float>::quiet_NaN();
      }
      if (u == 5 && v == 7) z = std::numeric_limits<float>::infinity();
      p.x = (u - 0.5f * w) / f * z, p.y = (v - 0.5f * h) / f * z, p.z = z;
      p.intensity = uni(rng);
    }
  return c;
}

TEST(FrictionMesh, SameTrianglesAsPcl) {
  std::vector<friction_walk::MeshParams> settings(9);
  settings[1].triangle_pixel_size = 3;
  settings[2].triangle_pixel_size = 2;
  settings[3].max_edge_length = 0.f;  // the angle test alone
  settings[4].max_edge_length = 0.f, settings[4].distance_tolerance = 0.05f;
  settings[5].max_edge_length = 0.f, settings[5].distance_tolerance = 0.3f, settings[5].depth_dependent = true;
  settings[6].max_edge_length = 0.f, settings[6].angle_tolerance = 0.f;  // no test: every finite triangle
  settings[7].max_edge_length = 0.15f, settings[7].triangle_pixel_size = 4;
  settings[8].max_edge_length = 0.f, settings[8].angle_tolerance = 0.35f, settings[8].triangle_pixel_size = 3;
  for (unsigned seed : {1u, 2u}) {
    for (auto dims : {std::make_pair(160, 120), std::make_pair(97, 41)}) {
      const auto cloud = roughCloud(dims.first, dims.second, seed);
      for (size_t s = 0; s < settings.size(); ++s) {
        bool ok_pcl = false, ok = false;
        std::string error;
        const auto ref = meshOf(true, cloud, settings[s], &ok_pcl, &error);
        const auto got = meshOf(false, cloud, settings[s], &ok, &error);
        ASSERT_TRUE(ok_pcl && ok) << error;
        const size_t quads = (dims.first - 1) * (dims.second - 1) / ((s == 1 || s == 8) ? 4 : s == 7 ? 9 : 1);
        EXPECT_GT(ref.size(), 20u) << "setting " << s;  // not a trivial case
        EXPECT_LT(ref.size(), 2 * quads) << "setting " << s;
        ASSERT_EQ(got.size(), ref.size()) << "setting " << s << ", seed " << seed << ", " << dims.first << " px wide";
        EXPECT_TRUE(got == ref) << "setting " << s << ", seed " << seed << ", " << dims.first << " px wide";
      }
    }
  }
  // the step cloud too
  bool ok_pcl = false, ok = false;
  std::string error;
  EXPECT_TRUE(meshOf(true, makeCloud(), {}, &ok_pcl, &error) == meshOf(false, makeCloud(), {}, &ok, &error));
}

TEST(FrictionMesh, ReusedOutputIsCleared) {
  std::vector<uint32_t> tris(7, 99u);
  friction_walk::MeshStats stats;
  std::string error;
  ASSERT_TRUE(friction_walk::buildFrictionMesh(*makeCloud(), {}, &tris, &stats, &error));
  const auto first = tris;
  ASSERT_TRUE(friction_walk::buildFrictionMesh(*makeCloud(), {}, &tris, &stats, &error));
  EXPECT_EQ(tris, first);
  EXPECT_EQ(tris.size(), 3 * stats.triangles);
}
