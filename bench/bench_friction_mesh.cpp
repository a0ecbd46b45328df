// Benchmark: the mesh node's work per 640x480 organized friction cloud (target <= 20 ms), stage by
// stage, median of repeats. The node's path (mesh_messages.h + triangulateOrganized) against the
// former one (pcl::OrganizedFastMesh + pcl_conversions, test/mesh/mesh_reference.h). "serialize" is
// what roscpp's publish does when the topic has a subscriber; the marker is made only when
// /friction/mesh_marker has one (rviz).
// Built with the package; run: .catkin_ws/devel/lib/friction_walk/bench_friction_mesh [repeats]
#include <ros/serialization.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "../src/mesh/mesh_messages.h"
#include "../test/mesh/mesh_reference.h"

namespace fw = friction_walk;

namespace {

// Wall and CPU time of this thread: the machine is shared (another job may take a core), so the
// CPU time is what a stage costs, the wall time what it took here.
struct Stamp {
  double wall_ms, cpu_ms;
};
Stamp now() {
  timespec w, c;
  clock_gettime(CLOCK_MONOTONIC, &w);
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c);
  return {w.tv_sec * 1e3 + w.tv_nsec * 1e-6, c.tv_sec * 1e3 + c.tv_nsec * 1e-6};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Named stages timed over repeats: each stage's median, and the median of per-run sums.
struct Stages {
  std::map<std::string, std::vector<Stamp>> ms;
  void time(const std::string& name, const std::function<void()>& fn) {
    const Stamp t0 = now();
    fn();
    const Stamp t1 = now();
    ms[name].push_back({t1.wall_ms - t0.wall_ms, t1.cpu_ms - t0.cpu_ms});
  }
  double get(const std::string& name, bool cpu) {
    std::vector<double> v;
    for (const auto& t : ms.at(name)) v.push_back(cpu ? t.cpu_ms : t.wall_ms);
    return median(v);
  }
  double total(const std::vector<std::string>& names, bool cpu) const {
    std::vector<double> sums(ms.at(names[0]).size(), 0.0);
    for (const auto& n : names)
      for (size_t k = 0; k < sums.size(); ++k) sums[k] += cpu ? ms.at(n)[k].cpu_ms : ms.at(n)[k].wall_ms;
    return median(sums);
  }
  void print(const char* what, const std::vector<std::string>& names, const char* marker) {
    for (bool cpu : {false, true}) {
      std::printf("    %-7s %s:", what, cpu ? "cpu " : "wall");
      for (const auto& n : names) std::printf(" %s %5.1f,", n.c_str(), get(n, cpu));
      std::printf(" = %5.1f ms per cloud (+ %s %5.1f)\n", total(names, cpu), marker, get(marker, cpu));
    }
  }
};

// The cloud of bench_friction_mesh so far: a floor receding from a tilted camera, two frictions.
sensor_msgs::PointCloud2 floorCloud(int W, int H) {
  return fw::reference::perceptionCloud(W, H, [W, H](int u, int v, float* p) {
    const float z = 1.0f + 2.0f * v / H;
    p[0] = (u - 0.5f * (W - 1)) / 500.f * z, p[1] = (v - 0.5f * (H - 1)) / 500.f * z, p[2] = z;
    p[3] = u < W / 2 ? 0.3f : 0.9f;
  });
}

}  // namespace

// The CPU model and its vector extensions, from /proc/cpuinfo (machines of this kind differ 3-4x).
static std::string machineInfo() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model = "unknown CPU", vector;
  bool have_flags = false;
  while (std::getline(in, line)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = line.substr(0, line.find_first_of(" \t:"));
    const std::string value = colon + 2 <= line.size() ? line.substr(colon + 2) : "";
    if (key == "model" && line.rfind("model name", 0) == 0 && model == "unknown CPU") model = value;
    if ((key == "flags" || key == "Features") && !have_flags) {
      have_flags = true;
      std::istringstream words(value);
      std::string w;
      std::vector<std::string> all;
      while (words >> w) all.push_back(w);
      for (const char* f : {"sse4_2", "avx", "avx2", "fma", "avx512f", "avx512_bf16", "amx_bf16", "amx_tile"})
        if (std::find(all.begin(), all.end(), f) != all.end()) vector += (vector.empty() ? "" : " ") + std::string(f);
    }
  }
  return model + " [" + (vector.empty() ? "unknown" : vector) + "]";
}

int main(int argc, char** argv) {
  std::printf("machine: %s\n", machineInfo().c_str());
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 21;
  fw::keepLargeBuffersOnHeap();  // as the node does (the former path gains from it too)
  const int W = 640, H = 480;
  const auto msg = floorCloud(W, H);
  std::printf("mesh node per %dx%d cloud, median of %d runs (%u hardware threads), ms; the marker only when rviz "
              "listens:\n", W, H, repeats, std::thread::hardware_concurrency());
  for (int px : {1, 3}) {  // PCL: an edge spans px pixels, a step of px - 1 (1 and 2 are the same)
    fw::MeshParams params;
    params.triangle_pixel_size = px;
    Stages node, ref;
    fw::TriangleMesh mesh;  // reused, as in the node
    size_t triangles = 0, pcl_triangles = 0;
    std::string error;
    for (int i = 0; i < repeats; ++i) {
      // the node: its cloud callback
      std::size_t valid = 0;
      bool ok = true;
      node.time("read", [&] {
        ok = fw::meshCloudFromMsg(msg, &mesh, &valid, &error) && fw::checkOrganized(W, H, W * H, valid, &error);
      });
      if (!ok) {
        std::fprintf(stderr, "bench: %s\n", error.c_str());
        return 1;
      }
      node.time("triangulate", [&] { fw::triangulateOrganized(mesh.view(), params, &mesh.triangles); });
      node.time("serialize", [&] { const auto s = ros::serialization::serializeMessage(mesh); });
      node.time("marker", [&] { const auto s = ros::serialization::serializeMessage(fw::makeMarker(mesh)); });
      triangles = mesh.triangles.size() / 3;
      // the former path
      fw::FrictionPointCloud::Ptr cloud(new fw::FrictionPointCloud);
      std::vector<pcl::Vertices> polygons;
      pcl_msgs::PolygonMesh out;
      ref.time("read", [&] { fw::reference::toPclCloud(msg, cloud.get()); });
      ref.time("PCL", [&] {
        fw::MeshStats stats;
        fw::buildFrictionMeshPcl(cloud, params, &polygons, &stats, &error);
        pcl_triangles = stats.triangles;
      });
      ref.time("marker", [&] {
        const auto s = ros::serialization::serializeMessage(fw::reference::markerMsg(msg.header, *cloud, polygons));
      });
      ref.time("pcl_conversions", [&] { out = fw::reference::meshMsg(msg.header, *cloud, std::move(polygons)); });
      ref.time("serialize", [&] { const auto s = ros::serialization::serializeMessage(out); });
      ref.time("free", [&] { out = pcl_msgs::PolygonMesh(); });  // its ~600 k vectors
      if (pcl_triangles != triangles) {
        std::fprintf(stderr, "bench: %zu triangles, PCL %zu\n", triangles, pcl_triangles);
        return 1;
      }
    }
    std::printf("  triangle %d px (%zu triangles):\n", px, triangles);
    node.print("node", {"read", "triangulate", "serialize"}, "marker");
    ref.print("before", {"read", "PCL", "pcl_conversions", "serialize", "free"}, "marker");
    std::printf("fast mesh 640x480, triangle %d px: %5.1f ms median per cloud (cpu %.1f ms; before: %.1f ms, "
                "cpu %.1f ms)\n",
                px, node.total({"read", "triangulate", "serialize"}, false),
                node.total({"read", "triangulate", "serialize"}, true),
                ref.total({"read", "PCL", "pcl_conversions", "serialize", "free"}, false),
                ref.total({"read", "PCL", "pcl_conversions", "serialize", "free"}, true));
  }
  return 0;
}
