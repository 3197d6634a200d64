#pragma once
// Point clouds and poses from files, for maps and queries that are not recordings (e.g. the real
// KITTI scans in ../shared/data/real-scans): KITTI velodyne .bin (float32 x y z reflectance),
// PCD (ASCII or binary, float fields x y z and intensity), PLY (ascii or binary_little_endian,
// float x y z and intensity/reflectance/scalar_intensity); poses as KITTI lines (12 values, the
// 3x4 [R|t] row-major) or TUM lines (t x y z qx qy qz qw). A KITTI pose is cam0's: the LiDAR's
// pose is P * Tr with Tr from calib.txt (`Tr: ` + 12 values). Every problem throws
// InputError naming the file (and line).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"

namespace ishot::workflow {

enum class CloudFormat { kKitti, kPcd, kPly };
enum class PoseFormat { kKitti, kTum };
[[nodiscard]] CloudFormat parse_cloud_format(const std::string& name);  // kitti|pcd|ply
[[nodiscard]] PoseFormat parse_pose_format(const std::string& name);    // kitti|tum
[[nodiscard]] const char* cloud_extension(CloudFormat format);          // ".bin", ".pcd", ".ply"

// Intensity as stored (KITTI: reflectance 0..0.99). Non-finite points are kept (the feature
// pipeline drops them).
[[nodiscard]] localizer::Cloud read_cloud(const std::filesystem::path& path, CloudFormat format);

struct FilePose {
  double t_s = 0.0;  // TUM time; KITTI: the line index
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};
[[nodiscard]] std::vector<FilePose> read_poses(const std::filesystem::path& path,
                                               PoseFormat format);
// [R | t] as an exact isometry, R re-orthonormalised (text poses carry ~7 digits); nullopt when R
// is no rotation to 1e-3 (Frobenius norm of R^T R - I, or a reflection) or a value is not finite.
[[nodiscard]] std::optional<Eigen::Isometry3d> exact_isometry(const Eigen::Matrix3d& R,
                                                              const Eigen::Vector3d& t);
// The `Tr:` line of a KITTI odometry calib.txt as T_cam0_velo.
[[nodiscard]] Eigen::Isometry3d read_kitti_calib(const std::filesystem::path& path);

// The files of `dir` with the format's extension, sorted by name.
[[nodiscard]] std::vector<std::filesystem::path> list_clouds(const std::filesystem::path& dir,
                                                             CloudFormat format);

}  // namespace ishot::workflow
