#pragma once
// Correlative 2D search (Olson, "Real-time correlative scan matching", ICRA 2009) of a scan's
// vertical structure over one place's: every yaw step times every translation step in a window
// around a given centre, each pose scored by the sum of a smoothed occupancy grid of the place
// at the moved scan points. It is for scans whose SHOT correspondences give the right place no
// consistent cluster (a few dozen keypoints beside a long wall): its best poses are only ICP
// starting points, ICP and its residual gate decide (docs/localization.md).
//
// Vertical structure = voxels whose normal is within max_abs_normal_z of horizontal (walls,
// trunks, poles, vehicles); the ground is left out, it scores every pose alike. The scan is taken
// as level (roll = pitch = 0): a few degrees of tilt move its points by a fraction of a cell.
// Per yaw, the best `hypotheses` translations are kept, each one's distinct_m neighbourhood
// cleared before the next (a wall scores a ridge along itself); of all of those, the best that
// differ from the ones taken before by distinct_yaw_deg or distinct_m are returned.
// Frames: scan points and normals in the base frame (z up); place points and normals in a frame
// with z up too (the caller's: the localizer uses the place's centre pose); the poses are x, y
// [m] and yaw [rad] of the base in that frame.
// Work: yaws x (2 window / cell + 1)^2 x max_scan_points byte additions (120 x 2,401 x 160 = 46 M
// by default), 16 translations per vector addition, the yaws split over the caller's workers;
// the grid covers the window plus the farthest scan point used. Allocation: the grid and scratch
// grow to the largest search seen, then are reused. Deterministic and independent of the
// workers: integer scores, ties to the lower yaw and translation.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "localizer/features/cloud.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

struct CorrelativeSearchConfig {
  float cell_m = 0.5f;             // grid cell and translation step
  float window_m = 12.0f;          // translations within +-window_m of the centre, per axis
  float yaw_step_deg = 3.0f;       // yaws 0, step, ... < 360
  float max_abs_normal_z = 0.5f;   // |n_z| below this = vertical structure (60 deg from up)
  int max_scan_points = 160;       // structure points used, evenly by index (<= 32767)
  int min_scan_points = 20;        // fewer structure points: no pose (nothing to correlate)
  int hypotheses = 4;              // best distinct poses returned
  float distinct_yaw_deg = 10.0f;  // a hypothesis differs from a better one by this yaw ...
  float distinct_m = 2.0f;         // ... or this translation
};

// The rotation that makes a cloud level for the search: the dominant direction of its normals
// near "up" (the ground's, facing the sensor above it) turned onto +z. Starts from the frame's
// own +z and narrows the cone round the estimate (40, 20, 10 deg), so tilts up to ~35 deg are
// found (a hand-held or pitched sensor). Identity when the estimate is within min_tilt_deg of +z
// (a level vehicle: the search's own tolerance) or no normal lies in the cone.
[[nodiscard]] Eigen::Matrix3d level_rotation(const Normals& normals, float min_tilt_deg = 5.0f);

struct SearchPose {
  double x_m = 0, y_m = 0, yaw_rad = 0;
  uint32_t score = 0;  // sum of grid values (2 = occupied cell, 1 = next to one) at the points
};

class CorrelativeSearch {
 public:
  explicit CorrelativeSearch(const CorrelativeSearchConfig& config = {});  // throws on bad field

  // Up to config.hypotheses poses into `out`, best first; none when the scan has fewer than
  // min_scan_points structure points or the place none. The yaws are split over `pool`'s
  // workers when one is given (the same poses either way). Throws std::invalid_argument when
  // the normals do not match their clouds.
  void run(const Cloud& scan, const Normals& scan_normals, const Cloud& place,
           const Normals& place_normals, const Eigen::Vector2d& centre_m,
           std::vector<SearchPose>& out, platform::WorkerPool* pool = nullptr);

  [[nodiscard]] const CorrelativeSearchConfig& config() const noexcept { return config_; }

 private:
  struct YawBest {
    uint32_t score;
    int yaw, kx, ky;
  };
  struct Scratch {                 // one worker's
    std::vector<uint16_t> scores;  // one yaw's scores, 2K + 1 rows of a padded stride
    std::vector<int32_t> cells;    // one yaw's base cell index per point
  };
  void search_yaw(int k, int n, double ox, double oy, const Eigen::Vector2d& centre_m, Scratch& s);

  CorrelativeSearchConfig config_;
  std::vector<Eigen::Vector2f> points_;  // the scan's structure points used (base frame)
  std::vector<uint8_t> grid_;  // the place's smoothed occupancy, row-major, + a vector of slack
  std::vector<uint8_t> occupied_;
  std::vector<Scratch> scratch_;
  std::vector<YawBest> best_;    // `hypotheses` slots per yaw (score 0: empty), in yaw order
  std::vector<YawBest> ranked_;  // the non-empty ones, best first
};

}  // namespace ishot::localizer
