#pragma once
// Free-space consistency of a pose: a LiDAR return says that the space between the sensor and
// the return is empty. At a wrong pose the map has structure where the scan looked through; at
// the true pose only what changed since mapping (a removed vehicle, an opened door) does. The
// test puts the map's points near the pose into the scan's sensor frame, bins them by direction
// like the scan's own returns, and counts a violation where a map point lies nearer than the
// nearest scan return around that direction by more than margin_m + margin_ratio * range. It
// needs no correspondence and does not punish what the map never saw (those directions hold no
// map point), so it works for scans that see half their surroundings unmapped.
// Frames: scan points in its base frame with the sensor at `viewpoint`; map points in the world
// frame; T_world_base the pose under test. Thread-safety: one call at a time per object.
// Allocation: the range image and scratch are sized once per bin size.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"

namespace ishot::localizer {

struct FreeSpaceConfig {
  float bin_deg = 1.0f;        // azimuth and elevation bin of the scan's range image
  float margin_m = 0.5f;       // a map point must be nearer than the scan's return by this ...
  float margin_ratio = 0.05f;  // ... plus this share of its range (beam divergence, pose error)
  float min_range_m = 1.0f;    // map points nearer than this to the sensor are not tested
  float max_range_m = kDescriptionRangeM;  // nor farther than this
  int max_map_points = 4000;               // every k-th map point, at most this many
};

struct FreeSpaceResult {
  int tested = 0;      // map points in range whose direction (or a neighbour) holds a return
  int violations = 0;  // of those, nearer than the scan's nearest return minus the margin
  [[nodiscard]] double ratio() const noexcept {
    return tested > 0 ? static_cast<double>(violations) / tested : 0.0;
  }
};

class FreeSpaceCheck {
 public:
  explicit FreeSpaceCheck(const FreeSpaceConfig& config = {});  // throws on a bad field

  // The scan's range image (nearest return per bin); call once per scan.
  void set_scan(const Cloud& scan, const Eigen::Vector3f& viewpoint);
  // The map points under T_world_base, against the image of the last set_scan().
  [[nodiscard]] FreeSpaceResult test(const Cloud& map, const Eigen::Isometry3d& T_world_base) const;

  [[nodiscard]] const FreeSpaceConfig& config() const noexcept { return config_; }

 private:
  [[nodiscard]] int bin_of(const Eigen::Vector3f& d, float& range) const noexcept;
  FreeSpaceConfig config_;
  int azimuth_bins_ = 0, elevation_bins_ = 0;
  Eigen::Vector3f viewpoint_ = Eigen::Vector3f::Zero();
  std::vector<float> nearest_;  // per bin, the nearest return (inf: none); 3x3-min filtered
  std::vector<float> raw_;      // before the filter
};

}  // namespace ishot::localizer
