#include "mesh_messages.h"

#include <malloc.h>
#include <sensor_msgs/PointField.h>

namespace friction_walk {

namespace {

// The fields pcl::toPCLPointCloud2 gives a pcl::PointCloud<pcl::PointXYZI>.
std::vector<sensor_msgs::PointField> xyziFields() {
  std::vector<sensor_msgs::PointField> fields(4);
  const char* names[4] = {"x", "y", "z", "intensity"};
  const std::uint32_t offsets[4] = {0, 4, 8, 16};
  for (int k = 0; k < 4; ++k) {
    fields[k].name = names[k];
    fields[k].offset = offsets[k];
    fields[k].datatype = sensor_msgs::PointField::FLOAT32;
    fields[k].count = 1;
  }
  return fields;
}

const sensor_msgs::PointField* findFloatField(const sensor_msgs::PointCloud2& msg, const char* name) {
  for (const auto& f : msg.fields)
    if (f.name == name && f.datatype == sensor_msgs::PointField::FLOAT32 && f.offset + 4 <= msg.point_step) return &f;
  return nullptr;
}

}  // namespace

OrganizedView TriangleMesh::view() const {
  OrganizedView v;
  v.data = cloud.data.data();
  v.stride = cloud.point_step;
  v.width = cloud.width;
  v.height = cloud.height;
  return v;
}

bool meshCloudFromMsg(const sensor_msgs::PointCloud2& msg, TriangleMesh* mesh, std::size_t* valid_points,
                      std::string* error) {
  *valid_points = 0;
  const sensor_msgs::PointField* fx = findFloatField(msg, "x");
  const sensor_msgs::PointField* fy = findFloatField(msg, "y");
  const sensor_msgs::PointField* fz = findFloatField(msg, "z");
  const sensor_msgs::PointField* fq = findFloatField(msg, "friction_quantile");
  if (!fx || !fy || !fz || !fq) {
    *error = "cloud needs FLOAT32 fields x, y, z and friction_quantile";
    return false;
  }
  const std::size_t W = msg.width, H = msg.height;
  if (W * H == 0 || msg.row_step < W * msg.point_step || msg.data.size() < static_cast<std::size_t>(msg.row_step) * H) {
    *error = "empty or truncated cloud";
    return false;
  }
  mesh->header = msg.header;
  sensor_msgs::PointCloud2& c = mesh->cloud;
  c.header = msg.header;
  c.height = msg.height;
  c.width = msg.width;
  if (c.fields.size() != 4) c.fields = xyziFields();
  c.is_bigendian = false;
  c.point_step = sizeof(FrictionPoint);
  c.row_step = static_cast<std::uint32_t>(W * sizeof(FrictionPoint));
  c.is_dense = false;
  c.data.resize(W * H * sizeof(FrictionPoint));
  static_assert(sizeof(FrictionPoint) == 32, "PointXYZI: x y z 1 intensity 0 0 0");
  std::uint8_t* out = c.data.data();
  const std::uint32_t ox = fx->offset, oy = fy->offset, oz = fz->offset, oq = fq->offset;
  std::size_t valid = 0;
  for (std::size_t v = 0; v < H; ++v) {
    const std::uint8_t* in = msg.data.data() + v * msg.row_step;
    for (std::size_t u = 0; u < W; ++u, in += msg.point_step, out += sizeof(FrictionPoint)) {
      float p[8] = {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 0.f};  // padding as a PointXYZI's
      std::memcpy(&p[0], in + ox, 4);
      std::memcpy(&p[1], in + oy, 4);
      std::memcpy(&p[2], in + oz, 4);
      std::memcpy(&p[4], in + oq, 4);
      std::memcpy(out, p, sizeof(p));
      valid += std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
    }
  }
  *valid_points = valid;
  return true;
}

void keepLargeBuffersOnHeap() {
  mallopt(M_MMAP_MAX, 0);         // no mmap: large blocks come from the heap, and are reused
  mallopt(M_TRIM_THRESHOLD, -1);  // freed heap memory stays mapped
}

TriangleMeshMarker makeMarker(const TriangleMesh& mesh) {
  TriangleMeshMarker mm;
  visualization_msgs::Marker& m = mm.marker;
  m.header = mesh.header;
  m.ns = "friction_mesh";
  m.type = visualization_msgs::Marker::TRIANGLE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 1.0;
  mm.mesh = &mesh;
  return mm;
}

}  // namespace friction_walk
