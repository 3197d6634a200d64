#pragma once
// KITTI odometry inputs of the real-scan tests (real-scans/PROVENANCE.md): velodyne .bin scans
// (float32 x, y, z, reflectance per point, sensor frame, m) and the ground truth
// T_w_velo(k) = P_k * Tr, P_k being line k of poses.txt (cam0 of the first frame = world) and Tr
// the "Tr:" line of calib.txt. poses.txt line k belongs to frame_ids.txt line k. Header-only;
// every call opens its files again and allocates its result.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <istream>
#include <string>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/features/extract.hpp"

namespace ishot::test {

// Every point of the scan; intensity = KITTI reflectance (0..0.99).
inline localizer::Cloud read_kitti_bin(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  float v[4];
  localizer::Cloud cloud;
  while (file.read(reinterpret_cast<char*>(v), sizeof v)) cloud.push_back(v[0], v[1], v[2], v[3]);
  return cloud;
}

// The points within max_range_m (3D, inclusive) of the sensor.
inline localizer::Cloud read_kitti_bin(const std::filesystem::path& path, float max_range_m) {
  std::ifstream file(path, std::ios::binary);
  float v[4];
  localizer::Cloud cloud;
  while (file.read(reinterpret_cast<char*>(v), sizeof v)) {
    if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= max_range_m * max_range_m) {
      cloud.push_back(v[0], v[1], v[2], v[3]);
    }
  }
  return cloud;
}

// The next 12 numbers of `in` as the top 3 x 4 rows of a rigid transform (row-major).
inline Eigen::Isometry3d read_kitti_3x4(std::istream& in) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) in >> T.matrix()(r, c);
  }
  return T;
}

// Tr (velodyne -> cam0) from the "Tr:" line of calib.txt.
inline Eigen::Isometry3d read_kitti_tr(const std::filesystem::path& calib_path) {
  std::ifstream calib(calib_path);
  std::string label;
  calib >> label;  // "Tr:"
  return read_kitti_3x4(calib);
}

// T_w_velo of poses.txt line `line` (0-based).
inline Eigen::Isometry3d kitti_velo_pose(const std::filesystem::path& poses_path,
                                         const std::filesystem::path& calib_path, int line) {
  std::ifstream poses(poses_path);
  Eigen::Isometry3d P = Eigen::Isometry3d::Identity();
  for (int k = 0; k <= line; ++k) P = read_kitti_3x4(poses);
  return P * read_kitti_tr(calib_path);
}

// T_w_velo of the frame named `frame` ("000094") in dir/frame_ids.txt; a test failure and the
// identity when the frame is not listed.
inline Eigen::Isometry3d kitti_velo_pose(const std::filesystem::path& dir,
                                         const std::string& frame) {
  std::ifstream ids(dir / "frame_ids.txt");
  std::ifstream poses(dir / "poses.txt");
  std::string id;
  while (ids >> id) {
    const Eigen::Isometry3d P = read_kitti_3x4(poses);
    if (id == frame) return P * read_kitti_tr(dir / "calib.txt");
  }
  ADD_FAILURE() << "frame " << frame << " not in frame_ids.txt";
  return Eigen::Isometry3d::Identity();
}

// The feature pipeline as the KITTI tests run it: the paper's 40 m crop (Sec. IV-B), which keeps
// them fast, and intensity_scale 1 because KITTI reflectance is already 0..0.99.
inline localizer::FeatureConfig kitti_feature_config() {
  localizer::FeatureConfig config;
  config.max_range_m = 40.0f;
  config.ishot.intensity_scale = 1.0f;
  return config;
}

}  // namespace ishot::test
