#pragma once
// The map cut into places along its trajectory (paper Sec. III-B, "Global Places Database"):
// centres every `spacing_m` of travelled distance, each place = all measurements whose time lies
// within +-half_window_ns of its centre's time, voxelised with position and intensity averaged.
// Places overlap (spacing << sensor range), so one point joins several places, once each.
//
// Memory: never the raw points. Each open place holds a sparse voxel map of sums: 48 bytes per
// occupied voxel (five double sums and a count) plus 24-48 bytes of flat hash (key and slot, load
// <= 1/2); flush_until()/finish() compact a place to its Place (24 bytes per voxel). Peak memory =
// open places x their voxels + compacted places; with the defaults a point's time lies in
// 2 * half_window / (spacing / speed) = 6 places at 3 m/s.
// Not thread-safe; add() allocates only while voxel maps grow.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"

namespace ishot::localizer {

struct StampedPose {
  int64_t t_ns = 0;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
};

// Defaults for a vehicle at ~3 m/s with a 40 m sensor range (docs/places-and-matching.md): the
// paper's 438 places over ~160,000 m^2 give 365 m^2 per place = spacing x an 80 m (2 x 40 m)
// swath, so ~4.6 m; 5 m keeps every point of the path within 2.5 m of a centre (inside the 5 m
// true-positive radius of Sec. IV-B). +-5 s is +-15 m of path: enough sensor rotations and
// viewpoints to see round the centre, while the place stays close to what a 40 m scan taken there
// sees (~350 vs ~300 keypoints per scan in the paper).
struct PlaceCutConfig {
  float spacing_m = 5.0f;                  // travelled distance between consecutive centres
  int64_t half_window_ns = 5'000'000'000;  // a place takes points with |t - t_centre| <= this
  float leaf_size_m = 0.4f;                // world-aligned voxel grid (paper Sec. IV-B)
  // Measured from the sensor (base origin) at the point's own time, interpolated on the
  // trajectory: the paper's per-measurement cut (Sec. IV-B, "discard all measurements over
  // 40 m"), so place density and noise match a query scan's. <= 0 disables.
  float max_range_m = kDescriptionRangeM;
};

struct Place {
  uint32_t id = 0;  // index in the cut, in trajectory order
  int64_t center_t_ns = 0;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();  // pose at the centre
  Cloud cloud;  // voxel centroids, world frame, intensity = mean raw; sorted by voxel index
  std::vector<float> intensity_calibrated;  // mean calibrated intensity, parallel to cloud
};

// One chunk of world-frame measurements; all spans of equal length, any order of time.
struct PointChunk {
  std::span<const float> x, y, z;  // m, world frame
  std::span<const float> intensity_raw, intensity_calibrated;
  std::span<const int64_t> t_ns;
};

struct PlaceCutStats {
  std::size_t points = 0;              // offered to add()
  std::size_t non_finite = 0;          // NaN/inf coordinate, or beyond the +-400 km voxel keys
  std::size_t outside_trajectory = 0;  // time before the first or after the last pose
  std::size_t out_of_range = 0;        // farther than max_range_m from the sensor
  std::size_t outside_windows = 0;     // in range, but in no place's window (e.g. long stops)
  std::size_t late = 0;                // time before a flush_until() horizon: dropped
  std::size_t memberships = 0;         // (point, place) pairs accumulated
};

struct PlaceCutError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

class PlaceCutter {
 public:
  // Chooses the centres: the first pose, then every spacing_m of travelled distance (pose
  // interpolated). Throws PlaceCutError on an empty trajectory, non-increasing times or a bad
  // config.
  PlaceCutter(std::vector<StampedPose> trajectory, const PlaceCutConfig& config);
  ~PlaceCutter();
  PlaceCutter(PlaceCutter&&) noexcept;
  PlaceCutter& operator=(PlaceCutter&&) noexcept;

  // Adds every point to every place whose window contains its time. Throws PlaceCutError when the
  // spans differ in length.
  void add(const PointChunk& chunk);
  // Promise: no later point has t < t_ns. Compacts the places whose window ends before t_ns;
  // later points with t < t_ns are counted as late and dropped.
  void flush_until(int64_t t_ns);
  // Compacts every place and returns all of them in centre order (also the empty ones, so that
  // ids are indices). The cutter is empty afterwards.
  [[nodiscard]] std::vector<Place> finish();

  [[nodiscard]] std::size_t place_count() const noexcept;
  [[nodiscard]] const PlaceCutStats& stats() const noexcept;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace ishot::localizer
