// Benchmark: fast mesh of a 640x480 organized friction cloud (target <= 20 ms), median of repeats.
// Built with the package; run: .catkin_ws/devel/lib/friction_walk/bench_friction_mesh [repeats]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "../src/mesh/friction_mesh.h"

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 21;
  for (int px : {1, 3}) {  // PCL: an edge spans px pixels, a step of px - 1 (1 and 2 are the same)
    const int W = 640, H = 480;
    friction_walk::FrictionPointCloud::Ptr c(new friction_walk::FrictionPointCloud);
    c->width = W, c->height = H, c->is_dense = false;
    c->points.resize(W * H);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        auto& p = c->points[v * W + u];
        const float z = 1.0f + 2.0f * v / H;  // a floor receding from a tilted camera
        p.x = (u - 319.5f) / 500.f * z, p.y = (v - 239.5f) / 500.f * z, p.z = z;
        p.intensity = u < W / 2 ? 0.3f : 0.9f;
      }
    friction_walk::MeshParams params;
    params.triangle_pixel_size = px;
    std::vector<double> ms;
    std::vector<pcl::Vertices> tris;
    friction_walk::MeshStats stats;
    std::string error;
    for (int i = 0; i < repeats; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      friction_walk::buildFrictionMesh(c, params, &tris, &stats, &error);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("fast mesh 640x480, triangle %d px: %7.1f ms median (%zu triangles, %u hardware threads)\n", px,
                ms[ms.size() / 2], stats.triangles, std::thread::hardware_concurrency());
  }
  return 0;
}
