#pragma once
// The spinning mount's geometry and encoder model: where the motor sits on the vehicle,
// the axis it turns about, how encoder counts become an angle, where the LiDAR sits on the
// turning head, and the encoder-LiDAR clock offset.
//   p_base = T_base_mount * R(motor_axis, theta) * T_mount_lidar * p_lidar
//   theta  = zero_offset_rad + direction * 2*pi * unwrapped_count / counts_per_rev
//   LiDAR (decoded column) time = encoder sample t_ns + encoder_to_lidar_offset_ns
// Read from its YAML file by config/mount_yaml.hpp.
#include <Eigen/Geometry>

#include <cstdint>

namespace ishot::calib {

struct MountModel {
  Eigen::Isometry3d T_base_mount = Eigen::Isometry3d::Identity();
  Eigen::Vector3d motor_axis = Eigen::Vector3d::UnitZ();  // unit, in the mount frame
  uint32_t counts_per_rev = 4096;
  double zero_offset_rad = 0.0;
  int direction = 1;  // +1 or -1
  Eigen::Isometry3d T_mount_lidar = Eigen::Isometry3d::Identity();
  int64_t encoder_to_lidar_offset_ns = 0;

  // T_base_lidar for mount angle theta [rad].
  [[nodiscard]] Eigen::Isometry3d T_base_lidar(double theta_rad) const noexcept;
};

[[nodiscard]] Eigen::Matrix3d rotation_from_rpy_deg(const Eigen::Vector3d& rpy_deg) noexcept;
[[nodiscard]] Eigen::Vector3d rpy_deg_from_rotation(const Eigen::Matrix3d& R) noexcept;

}  // namespace ishot::calib
