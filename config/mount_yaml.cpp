#include "config/mount_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <vector>

#include "config/yaml_util.hpp"

namespace ishot::config {

namespace {

constexpr const char* kFormat = "ishot-mount";
constexpr double kDeg = std::numbers::pi / 180.0;
using E = MountYamlError;
namespace yu = yaml_util;

std::string vec3(const Eigen::Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "[%.15g, %.15g, %.15g]", v.x(), v.y(), v.z());
  return buf;
}

void write_pose(std::ostream& out, const char* name, const Eigen::Isometry3d& T) {
  out << name << ":\n  translation_m: " << vec3(T.translation())
      << "\n  rotation_rpy_deg: " << vec3(calib::rpy_deg_from_rotation(T.rotation())) << "\n";
}

Eigen::Vector3d read_vec3(const YAML::Node& map, const std::string& key, const std::string& where) {
  const YAML::Node n = yu::require<E>(map, key, where);
  if (!n.IsSequence() || n.size() != 3) throw E(where + "." + key + ": expected [x, y, z]");
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) {
    try {
      v[static_cast<Eigen::Index>(i)] = n[i].as<double>();
    } catch (const YAML::Exception&) {
      throw E(where + "." + key + ": element " + std::to_string(i) + " is not a number");
    }
    if (!std::isfinite(v[static_cast<Eigen::Index>(i)]))
      throw E(where + "." + key + ": not finite");
  }
  return v;
}

Eigen::Isometry3d read_pose(const YAML::Node& root, const std::string& key,
                            const std::string& source) {
  const YAML::Node n = yu::require<E>(root, key, source);
  const std::string where = source + ": " + key;
  yu::reject_unknown_keys<E>(n, {"translation_m", "rotation_rpy_deg"}, where);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = read_vec3(n, "translation_m", where);
  T.linear() = calib::rotation_from_rpy_deg(read_vec3(n, "rotation_rpy_deg", where));
  return T;
}

}  // namespace

void write_mount_yaml(const std::filesystem::path& path, const MountModel& m) {
  std::ofstream out(path);
  if (!out) throw E(path.string() + ": cannot create the file");
  out << "# Mount model (docs/sim-sensor.md): p_base = T_base_mount * R(motor_axis, theta) *\n"
         "# T_mount_lidar * p_lidar; theta = zero_offset + direction * 2pi * count / "
         "counts_per_rev;\n"
         "# LiDAR time = encoder t_ns + to_lidar_offset_ns. rpy: R = Rz(yaw) Ry(pitch) Rx(roll).\n";
  out << "format: " << kFormat << "\nversion: " << kMountYamlVersion << "\n";
  write_pose(out, "T_base_mount", m.T_base_mount);
  out << "motor_axis: " << vec3(m.motor_axis) << "\n";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.15g", m.zero_offset_rad / kDeg);
  out << "encoder:\n  counts_per_rev: " << m.counts_per_rev << "\n  zero_offset_deg: " << buf
      << "\n  direction: " << m.direction
      << "\n  to_lidar_offset_ns: " << m.encoder_to_lidar_offset_ns << "\n";
  write_pose(out, "T_mount_lidar", m.T_mount_lidar);
  out.flush();
  if (!out) throw E(path.string() + ": write failed");
}

MountModel parse_mount_yaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw E(source + ": not valid YAML: " + e.what());
  }
  yu::reject_unknown_keys<E>(
      root, {"format", "version", "T_base_mount", "motor_axis", "encoder", "T_mount_lidar"},
      source);
  if (yu::scalar<std::string, E>(root, "format", source) != kFormat) {
    throw E(source + ": format: expected '" + std::string(kFormat) + "'");
  }
  if (yu::scalar<int, E>(root, "version", source) != kMountYamlVersion) {
    throw E(source + ": version: only version 1 is supported");
  }
  MountModel m;
  m.T_base_mount = read_pose(root, "T_base_mount", source);
  m.T_mount_lidar = read_pose(root, "T_mount_lidar", source);
  const Eigen::Vector3d axis = read_vec3(root, "motor_axis", source);
  if (axis.norm() < 1e-9) throw E(source + ": motor_axis: must not be zero");
  m.motor_axis = axis.normalized();
  const YAML::Node enc = yu::require<E>(root, "encoder", source);
  const std::string where = source + ": encoder";
  yu::reject_unknown_keys<E>(
      enc, {"counts_per_rev", "zero_offset_deg", "direction", "to_lidar_offset_ns"}, where);
  const auto cpr = yu::scalar<int64_t, E>(enc, "counts_per_rev", where);
  if (cpr <= 0 || cpr > 0xFFFFFFFFLL) throw E(where + ".counts_per_rev: must be 1..4294967295");
  m.counts_per_rev = static_cast<uint32_t>(cpr);
  m.zero_offset_rad = yu::scalar<double, E>(enc, "zero_offset_deg", where) * kDeg;
  if (!std::isfinite(m.zero_offset_rad)) throw E(where + ".zero_offset_deg: not finite");
  m.direction = yu::scalar<int, E>(enc, "direction", where);
  if (m.direction != 1 && m.direction != -1) throw E(where + ".direction: must be 1 or -1");
  m.encoder_to_lidar_offset_ns = yu::scalar<int64_t, E>(enc, "to_lidar_offset_ns", where);
  return m;
}

MountModel read_mount_yaml(const std::filesystem::path& path) {
  return parse_mount_yaml(yaml_util::read_text<E>(path), path.string());
}

}  // namespace ishot::config
