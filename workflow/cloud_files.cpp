#include "workflow/cloud_files.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include "workflow/map_inputs.hpp"

namespace ishot::workflow {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  throw InputError(path.string() + ": " + what);
}

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

float load_f32(const char* p) {
  float v;
  std::memcpy(&v, p, sizeof v);  // little-endian host (the project is LE only)
  return v;
}

localizer::Cloud read_kitti(const fs::path& path) {
  const std::string bytes = read_bytes(path);
  if (bytes.size() % 16 != 0) fail(path, "size is not a multiple of 16 (x y z reflectance f32)");
  localizer::Cloud cloud;
  const std::size_t n = bytes.size() / 16;
  cloud.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const char* p = bytes.data() + 16 * i;
    cloud.push_back(load_f32(p), load_f32(p + 4), load_f32(p + 8), load_f32(p + 12));
  }
  return cloud;
}

// Field offsets of x, y, z, intensity in a fixed-size float record.
struct Layout {
  std::vector<std::string> names;
  std::vector<int> sizes;  // bytes per field (binary)
  std::vector<char> types;
  int find(std::initializer_list<const char*> candidates) const {
    for (const char* c : candidates) {
      const auto it = std::find(names.begin(), names.end(), c);
      if (it != names.end()) return static_cast<int>(it - names.begin());
    }
    return -1;
  }
};

localizer::Cloud from_records(const fs::path& path, const Layout& layout, bool binary,
                              std::size_t count, const char* data, std::size_t size,
                              std::istream* text) {
  const int ix = layout.find({"x"}), iy = layout.find({"y"}), iz = layout.find({"z"});
  const int ii = layout.find({"intensity", "reflectance", "scalar_intensity", "i"});
  if (ix < 0 || iy < 0 || iz < 0) fail(path, "no x, y and z fields");
  localizer::Cloud cloud;
  cloud.reserve(count);
  if (binary) {
    std::vector<std::size_t> offset(layout.names.size() + 1, 0);
    for (std::size_t f = 0; f < layout.names.size(); ++f) {
      offset[f + 1] = offset[f] + static_cast<std::size_t>(layout.sizes[f]);
    }
    for (int f : {ix, iy, iz, ii}) {
      if (f >= 0 && (layout.types[f] != 'F' || layout.sizes[f] != 4)) {
        fail(path, "field " + layout.names[f] + " is not float32");
      }
    }
    const std::size_t record = offset.back();
    if (size < record * count) fail(path, "truncated: fewer bytes than the header's points");
    for (std::size_t i = 0; i < count; ++i) {
      const char* r = data + i * record;
      cloud.push_back(load_f32(r + offset[ix]), load_f32(r + offset[iy]), load_f32(r + offset[iz]),
                      ii >= 0 ? load_f32(r + offset[ii]) : 0.0f);
    }
  } else {
    std::vector<double> v(layout.names.size());
    for (std::size_t i = 0; i < count; ++i) {
      for (double& x : v) {
        if (!(*text >> x)) fail(path, "truncated: point " + std::to_string(i) + " incomplete");
      }
      cloud.push_back(static_cast<float>(v[ix]), static_cast<float>(v[iy]),
                      static_cast<float>(v[iz]), ii >= 0 ? static_cast<float>(v[ii]) : 0.0f);
    }
  }
  return cloud;
}

localizer::Cloud read_pcd(const fs::path& path) {
  const std::string bytes = read_bytes(path);
  std::istringstream in(bytes);
  Layout layout;
  std::size_t points = 0;
  std::string line, data;
  std::vector<int> counts;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    std::string key;
    f >> key;
    if (key == "FIELDS") {
      for (std::string s; f >> s;) layout.names.push_back(s);
    } else if (key == "SIZE") {
      for (int s; f >> s;) layout.sizes.push_back(s);
    } else if (key == "TYPE") {
      for (char s; f >> s;) layout.types.push_back(s);
    } else if (key == "COUNT") {
      for (int s; f >> s;) counts.push_back(s);
    } else if (key == "POINTS") {
      f >> points;
    } else if (key == "DATA") {
      f >> data;
      break;
    }
  }
  for (const int c : counts) {
    if (c != 1) fail(path, "COUNT other than 1 is not supported");
  }
  if (layout.sizes.size() != layout.names.size() || layout.types.size() != layout.names.size()) {
    fail(path, "FIELDS, SIZE and TYPE differ in length");
  }
  if (data == "ascii") return from_records(path, layout, false, points, nullptr, 0, &in);
  if (data != "binary") fail(path, "DATA " + data + " is not supported (ascii or binary)");
  const auto start = static_cast<std::size_t>(in.tellg());
  return from_records(path, layout, true, points, bytes.data() + start, bytes.size() - start,
                      nullptr);
}

localizer::Cloud read_ply(const fs::path& path) {
  const std::string bytes = read_bytes(path);
  std::istringstream in(bytes);
  std::string line, format;
  Layout layout;
  std::size_t vertices = 0;
  bool in_vertex = false;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) fail(path, "not a PLY file");
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string key;
    f >> key;
    if (key == "format") {
      f >> format;
    } else if (key == "element") {
      std::string name;
      f >> name;
      in_vertex = name == "vertex";
      if (in_vertex)
        f >> vertices;
      else if (vertices == 0)
        fail(path, "elements before vertex are not supported");
    } else if (key == "property" && in_vertex) {
      std::string type, name;
      f >> type >> name;
      const bool is_float = type == "float" || type == "float32";
      const bool is_double = type == "double" || type == "float64";
      const int size = is_double                                                ? 8
                       : (type == "uchar" || type == "uint8" || type == "char") ? 1
                       : (type == "short" || type == "ushort")                  ? 2
                                                                                : 4;
      layout.names.push_back(name);
      layout.sizes.push_back(size);
      layout.types.push_back(is_float ? 'F' : is_double ? 'D' : 'I');
    } else if (key == "end_header") {
      break;
    }
  }
  if (format == "ascii") return from_records(path, layout, false, vertices, nullptr, 0, &in);
  if (format != "binary_little_endian") fail(path, "PLY format " + format + " is not supported");
  const auto start = static_cast<std::size_t>(in.tellg());
  return from_records(path, layout, true, vertices, bytes.data() + start, bytes.size() - start,
                      nullptr);
}

}  // namespace

CloudFormat parse_cloud_format(const std::string& name) {
  if (name == "kitti") return CloudFormat::kKitti;
  if (name == "pcd") return CloudFormat::kPcd;
  if (name == "ply") return CloudFormat::kPly;
  throw InputError("--cloud-format " + name + ": expected kitti, pcd or ply");
}

PoseFormat parse_pose_format(const std::string& name) {
  if (name == "kitti") return PoseFormat::kKitti;
  if (name == "tum") return PoseFormat::kTum;
  throw InputError("--pose-format " + name + ": expected kitti or tum");
}

const char* cloud_extension(CloudFormat format) {
  switch (format) {
    case CloudFormat::kKitti:
      return ".bin";
    case CloudFormat::kPcd:
      return ".pcd";
    case CloudFormat::kPly:
      return ".ply";
  }
  return "";
}

localizer::Cloud read_cloud(const fs::path& path, CloudFormat format) {
  switch (format) {
    case CloudFormat::kKitti:
      return read_kitti(path);
    case CloudFormat::kPcd:
      return read_pcd(path);
    case CloudFormat::kPly:
      return read_ply(path);
  }
  fail(path, "unknown format");
}

std::optional<Eigen::Isometry3d> exact_isometry(const Eigen::Matrix3d& R,
                                                const Eigen::Vector3d& t) {
  if (!R.allFinite() || !t.allFinite() || !(R.determinant() > 0.0) ||
      !((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-3)) {
    return std::nullopt;
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

std::vector<FilePose> read_poses(const fs::path& path, PoseFormat format) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open");
  std::vector<FilePose> out;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    FilePose p;
    std::string rest;
    if (format == PoseFormat::kKitti) {
      double m[12];
      for (double& v : m) {
        if (!(f >> v)) fail(path, "line " + std::to_string(number) + ": expected 12 numbers");
      }
      if (f >> rest) fail(path, "line " + std::to_string(number) + ": more than 12 numbers");
      Eigen::Matrix3d R;
      R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
      const std::optional<Eigen::Isometry3d> T = exact_isometry(R, {m[3], m[7], m[11]});
      if (!T) fail(path, "line " + std::to_string(number) + ": the rotation is not orthonormal");
      p.T = *T;
      p.t_s = static_cast<double>(out.size());
    } else {
      double t, x, y, z, qx, qy, qz, qw;
      if (!(f >> t >> x >> y >> z >> qx >> qy >> qz >> qw) || (f >> rest)) {
        fail(path, "line " + std::to_string(number) + ": expected t x y z qx qy qz qw");
      }
      const Eigen::Quaterniond q(qw, qx, qy, qz);
      if (!(std::abs(q.norm() - 1.0) < 1e-3)) {
        fail(path, "line " + std::to_string(number) + ": the quaternion is not unit");
      }
      p.t_s = t;
      p.T.linear() = q.normalized().toRotationMatrix();
      p.T.translation() = Eigen::Vector3d(x, y, z);
    }
    out.push_back(p);
  }
  return out;
}

Eigen::Isometry3d read_kitti_calib(const fs::path& path) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("Tr:", 0) != 0) continue;
    std::istringstream f(line.substr(3));
    double m[12];
    for (double& v : m) {
      if (!(f >> v)) fail(path, "the Tr: line needs 12 numbers");
    }
    Eigen::Matrix3d R;
    R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
    const std::optional<Eigen::Isometry3d> T = exact_isometry(R, {m[3], m[7], m[11]});
    if (!T) fail(path, "the Tr: rotation is not orthonormal");
    return *T;
  }
  fail(path, "no line starting with Tr: (KITTI odometry calib.txt)");
}

std::vector<fs::path> list_clouds(const fs::path& dir, CloudFormat format) {
  if (!fs::is_directory(dir)) throw InputError("--clouds " + dir.string() + ": not a folder");
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().extension() == cloud_extension(format)) {
      out.push_back(e.path());
    }
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) {
    throw InputError("--clouds " + dir.string() + ": no " + std::string(cloud_extension(format)) +
                     " files");
  }
  return out;
}

}  // namespace ishot::workflow
