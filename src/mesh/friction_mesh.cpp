#include "friction_mesh.h"

#include <pcl/surface/organized_fast_mesh.h>
// PCL ships no precompiled OrganizedFastMesh<PointXYZI>: instantiate it from the template here.
#include <pcl/surface/impl/organized_fast_mesh.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace friction_walk {

namespace {

using Vec3 = Eigen::Map<const Eigen::Vector3f>;

// PCL's OrganizedFastMesh::isShadowed with the settings buildFrictionMeshPcl gives it (viewpoint at
// the origin, depth not used as distance), computed the same way so that both make the same
// decisions to the last bit. shadowed() is the angle and distance test, for when no max edge length
// is set: in PCL 1.13 a max edge length overrides them (adaptiveCutMaxEdge).
struct EdgeTest {
  explicit EdgeTest(const MeshParams& p) {
    // as OrganizedFastMesh::setAngleTolerance / setDistanceTolerance / setMaxEdgeLength
    cos_angle_tolerance = p.angle_tolerance > 0 ? std::abs(std::cos(p.angle_tolerance)) : -1.0f;
    distance_tolerance = p.distance_tolerance;
    if (distance_tolerance >= 0) {
      distance_dependent = p.depth_dependent;
      if (!distance_dependent) distance_tolerance *= distance_tolerance;
    }
    max_edge = p.max_edge_length > 0.f ? p.max_edge_length : 0.f;
    max_edge_set = max_edge > std::numeric_limits<float>::min();
  }

  bool shadowed(const float* pa, const float* pb) const {
    const Vec3 a(pa), b(pb);
    const Eigen::Vector3f dir_b = b - a;
    const float distance_between_points = dir_b.norm();
    const Eigen::Vector3f dir_a = Eigen::Vector3f::Zero() - a;
    const float distance_to_points = dir_a.norm();
    if (cos_angle_tolerance <= 0) return false;
    float cos_angle = dir_a.dot(dir_b) / (distance_to_points * distance_between_points);
    if (std::isnan(cos_angle)) cos_angle = 1.0f;
    const bool check_angle = std::fabs(cos_angle) >= cos_angle_tolerance;
    bool check_distance = true;
    if (check_angle && distance_tolerance > 0) {
      float dist_thresh = distance_tolerance;
      if (distance_dependent) {
        const float d = distance_to_points;
        dist_thresh *= d * d;
        dist_thresh *= dist_thresh;
      }
      check_distance = distance_between_points > dist_thresh;
    }
    return check_angle && check_distance;
  }

  float cos_angle_tolerance, distance_tolerance, max_edge;
  bool distance_dependent = false, max_edge_set;
};

inline bool finite3(const std::uint8_t* p) {
  const float* f = reinterpret_cast<const float*>(p);
  return std::isfinite(f[0]) && std::isfinite(f[1]) && std::isfinite(f[2]);
}

// A flag that is not a char type, so that the compiler need not assume that storing one changes
// the points or the output (char stores alias everything).
struct Flag {
  bool on;
};

// Per-thread buffers, reused from cloud to cloud.
struct Scratch {
  std::vector<Flag> finite, top, bottom, vertical;
};
Scratch& scratch() {
  static thread_local Scratch s;
  return s;
}

// The grid's points and which have finite x, y, z (PCL tests each corner up to 12 times).
struct Grid {
  Grid(const OrganizedView& g, int step_) : base(g.data), stride(g.stride), W(g.width), H(g.height), step(step_) {
    const std::size_t n = static_cast<std::size_t>(W) * H;
    auto& f = scratch().finite;
    f.resize(n);
    for (std::size_t k = 0; k < n; ++k) f[k].on = finite3(base + k * stride);
    finite = f.data();
    columns = W > step ? (W - step + step - 1) / step : 0;  // quads per row: x = 0, step, .. < W - step
    rows = H > step ? (H - step + step - 1) / step : 0;
  }
  const float* at(int k) const { return reinterpret_cast<const float*>(base + static_cast<std::size_t>(k) * stride); }
  const std::uint8_t* base;
  std::size_t stride;
  int W, H, step, columns, rows;
  const Flag* finite;
};

// Appends triangles through a pointer into `out`, sized for the most a grid can have (two per
// quad) and cut to what was written when done.
class Writer {
 public:
  Writer(std::vector<std::uint32_t>* out, const Grid& g) : out_(out) {
    out->resize(6 * static_cast<std::size_t>(g.columns) * g.rows);
    p_ = out->data();
  }
  ~Writer() { out_->resize(static_cast<std::size_t>(p_ - out_->data())); }
  void add(int a, int b, int c) {
    p_[0] = static_cast<std::uint32_t>(a), p_[1] = static_cast<std::uint32_t>(b), p_[2] = static_cast<std::uint32_t>(c);
    p_ += 3;
  }

 private:
  std::vector<std::uint32_t>* out_;
  std::uint32_t* p_;
};

// PCL's makeAdaptiveCutMesh: per quad (i, right, down, down-right), both triangles of the cut
// along the smaller depth difference when all four corners are finite, else the one triangle of
// three finite corners; a triangle with a shadowed edge is left out. Same order as PCL.
void adaptiveCut(const Grid& g, const EdgeTest& test, Writer& out) {
  auto shadowedTri = [&g, &test](int a, int b, int c) {
    return test.shadowed(g.at(a), g.at(b)) || test.shadowed(g.at(b), g.at(c)) || test.shadowed(g.at(c), g.at(a));
  };
  const int step = g.step;
  for (int q = 0; q < g.rows; ++q) {
    int i = q * step * g.W, r = i + step, d = i + step * g.W, dr = d + step;
    for (int c = 0; c < g.columns; ++c, i += step, r += step, d += step, dr += step) {
      const bool fi = g.finite[i].on, fr = g.finite[r].on, fd = g.finite[d].on, fdr = g.finite[dr].on;
      if (fi && fr && fd && fdr) {
        const float dist_right_cut = std::abs(g.at(d)[2] - g.at(r)[2]);
        const float dist_left_cut = std::abs(g.at(i)[2] - g.at(dr)[2]);
        if (dist_right_cut >= dist_left_cut) {
          if (!shadowedTri(i, dr, r)) out.add(i, dr, r);
          if (!shadowedTri(i, d, dr)) out.add(i, d, dr);
        } else {
          if (!shadowedTri(i, d, r)) out.add(i, d, r);
          if (!shadowedTri(r, d, dr)) out.add(r, d, dr);
        }
        continue;
      }
      // at most one of these holds (three finite corners)
      if (fi && fdr && fr) {
        if (!shadowedTri(i, dr, r)) out.add(i, dr, r);
      } else if (fi && fd && fdr) {
        if (!shadowedTri(i, d, dr)) out.add(i, d, dr);
      } else if (fi && fd && fr) {
        if (!shadowedTri(i, d, r)) out.add(i, d, r);
      } else if (fr && fd && fdr) {
        if (!shadowedTri(r, d, dr)) out.add(r, d, dr);
      }
    }
  }
}

// The largest float s with sqrtf(s) <= a: as sqrtf is correctly rounded, hence monotonic,
// |e| <= a as PCL tests it (sqrtf of the squared norm) holds exactly when |e|^2 <= this.
float squaredLimit(float a) {
  float s = a * a;
  while (s > 0.f && !(std::sqrt(s) <= a)) s = std::nextafter(s, 0.f);
  while (std::sqrt(std::nextafter(s, std::numeric_limits<float>::infinity())) <= a)
    s = std::nextafter(s, std::numeric_limits<float>::infinity());
  return s;
}

// adaptiveCut with a max edge length (the edge test is then the edge's length alone, the same
// both ways), with each edge tested once instead of once per triangle side: the horizontal edges
// of a row of quads' top and bottom and its vertical edges row by row, a diagonal only when its
// triangle needs it, by squared length. Same triangles, same order.
void adaptiveCutMaxEdge(const Grid& g, float max_edge, Writer& out) {
  const float limit = squaredLimit(max_edge);
  auto ok = [&g, limit](int a, int b) { return (Vec3(g.at(b)) - Vec3(g.at(a))).squaredNorm() <= limit; };
  const int step = g.step, W = g.W, columns = g.columns;
  Scratch& s = scratch();
  s.top.resize(columns), s.bottom.resize(columns), s.vertical.resize(columns + 1);
  Flag *top = s.top.data(), *bottom = s.bottom.data(), *vertical = s.vertical.data();
  auto horizontal = [&](int y, Flag* row) {  // edges (x, y)-(x + step, y)
    for (int c = 0, k = y * W; c < columns; ++c, k += step) row[c].on = ok(k, k + step);
  };
  if (g.rows > 0) horizontal(0, top);
  for (int q = 0; q < g.rows; ++q) {
    const int y = q * step;
    horizontal(y + step, bottom);
    for (int c = 0, k = y * W; c <= columns; ++c, k += step) vertical[c].on = ok(k, k + step * W);
    int i = y * W, r = i + step, d = i + step * W, dr = d + step;
    for (int c = 0; c < columns; ++c, i += step, r += step, d += step, dr += step) {
      const bool fi = g.finite[i].on, fr = g.finite[r].on, fd = g.finite[d].on, fdr = g.finite[dr].on;
      const bool t = top[c].on, b = bottom[c].on, left = vertical[c].on, right = vertical[c + 1].on;
      if (fi && fr && fd && fdr) {
        const float dist_right_cut = std::abs(g.at(d)[2] - g.at(r)[2]);
        const float dist_left_cut = std::abs(g.at(i)[2] - g.at(dr)[2]);
        if (dist_right_cut >= dist_left_cut) {  // triangles (i, dr, r), (i, d, dr)
          const bool upper = right && t, lower = left && b;
          if ((upper || lower) && ok(i, dr)) {
            if (upper) out.add(i, dr, r);
            if (lower) out.add(i, d, dr);
          }
        } else {  // (i, d, r), (r, d, dr)
          const bool upper = left && t, lower = b && right;
          if ((upper || lower) && ok(d, r)) {
            if (upper) out.add(i, d, r);
            if (lower) out.add(r, d, dr);
          }
        }
      } else if (fi && fdr && fr) {
        if (right && t && ok(i, dr)) out.add(i, dr, r);
      } else if (fi && fd && fdr) {
        if (left && b && ok(i, dr)) out.add(i, d, dr);
      } else if (fi && fd && fr) {
        if (left && t && ok(d, r)) out.add(i, d, r);
      } else if (fr && fd && fdr) {
        if (b && right && ok(d, r)) out.add(r, d, dr);
      }
    }
    std::swap(top, bottom);
  }
}

}  // namespace

OrganizedView viewOf(const FrictionPointCloud& cloud) {
  OrganizedView v;
  v.data = reinterpret_cast<const std::uint8_t*>(cloud.points.data());
  v.stride = sizeof(FrictionPoint);
  v.width = cloud.width;
  v.height = cloud.height;
  return v;
}

std::size_t countFinite(const OrganizedView& grid) {
  const std::size_t n = static_cast<std::size_t>(grid.width) * grid.height;
  std::size_t valid = 0;
  for (std::size_t k = 0; k < n; ++k) valid += finite3(grid.data + k * grid.stride);
  return valid;
}

void triangulateOrganized(const OrganizedView& grid, const MeshParams& params, std::vector<std::uint32_t>* triangles) {
  const int step = std::max(1, std::max(1, params.triangle_pixel_size) - 1);  // PCL's setTrianglePixelSize
  const Grid g(grid, step);
  Writer out(triangles, g);
  const EdgeTest test(params);
  if (test.max_edge_set)
    adaptiveCutMaxEdge(g, test.max_edge, out);
  else
    adaptiveCut(g, test, out);
}

bool checkOrganized(std::uint32_t width, std::uint32_t height, std::size_t points, std::size_t valid_points,
                    std::string* error) {
  if (points == 0) {
    *error = "empty cloud (0 points)";
    return false;
  }
  if (height <= 1) {
    *error = "cloud is not organized (height " + std::to_string(height) + "): the fast mesh needs the image layout";
    return false;
  }
  if (static_cast<std::size_t>(width) * height != points) {
    *error = "cloud has " + std::to_string(points) + " points, not width x height = " + std::to_string(width) +
             " x " + std::to_string(height);
    return false;
  }
  if (valid_points < 3) {
    *error = "cloud has " + std::to_string(valid_points) + " points with data (all NaN?)";
    return false;
  }
  return true;
}

bool buildFrictionMesh(const FrictionPointCloud& cloud, const MeshParams& params,
                       std::vector<std::uint32_t>* triangles, MeshStats* stats, std::string* error) {
  triangles->clear();
  *stats = MeshStats();
  const OrganizedView grid = viewOf(cloud);
  if (cloud.height > 1 && !cloud.empty() && static_cast<std::size_t>(cloud.width) * cloud.height == cloud.size())
    stats->valid_points = countFinite(grid);
  if (!checkOrganized(cloud.width, cloud.height, cloud.size(), stats->valid_points, error)) return false;
  triangulateOrganized(grid, params, triangles);
  stats->triangles = triangles->size() / 3;
  return true;
}

bool buildFrictionMeshPcl(const FrictionPointCloud::ConstPtr& cloud, const MeshParams& params,
                          std::vector<pcl::Vertices>* polygons, MeshStats* stats, std::string* error) {
  polygons->clear();
  *stats = MeshStats();
  if (!cloud) {
    *error = "empty cloud (0 points)";
    return false;
  }
  if (cloud->height > 1 && !cloud->empty() && static_cast<std::size_t>(cloud->width) * cloud->height == cloud->size())
    stats->valid_points = countFinite(viewOf(*cloud));
  if (!checkOrganized(cloud->width, cloud->height, cloud->size(), stats->valid_points, error)) return false;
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
