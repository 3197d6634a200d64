#pragma once
// DELIGHT (Cop, Borges, Dube, ICRA 2018: "DELIGHT: An efficient descriptor for global
// localisation using LiDAR intensities"), the paper's pipeline (c) of Table III, the "2-stage
// wake-up": a global descriptor of a whole cloud, histograms of intensity in 16 regions around
// the sensor (two concentric spheres, each split into octants by the sensor frame's planes),
// compared with the chi-squared test; the shortlist of the most similar places is then verified
// in order with the localizer's own verification (SHOT correspondences, consistency grouping,
// ICP) until one is accepted. Layout and choices: docs/localization-baselines.md.
// Region index = shell * 8 + (z < 0) * 4 + quadrant, quadrant counter-clockwise from +x/+y
// (0: x >= 0, y >= 0; 1: x < 0, y >= 0; 2: x < 0, y < 0; 3: x >= 0, y < 0); shell 0 = inside
// inner_radius_m. Each region's histogram is normalised to sum 1 (all zero when it is empty).
// Thread-safety: the free functions are pure; a Delight pipeline serves one caller at a time.
#include <cstddef>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/localize/localizer.hpp"

namespace ishot::localizer {

inline constexpr int kDelightRegions = 16;  // 2 shells x 8 octants

struct DelightConfig {
  float inner_radius_m = 20.0f;  // shell boundary (half the range cut)
  float outer_radius_m =
      kDescriptionRangeM;        // points beyond take no part (the localizer's range cut)
  int bins = 32;                 // per region, uniform over [0, intensity_max)
  float intensity_max = 256.0f;  // raw units (VLP-16: 0..255); larger values go to the last bin
  bool quadrant_search = true;   // distance = min over the 4 yaw rotations by 90 deg
  int shortlist = 5;             // places verified, most similar first
};

[[nodiscard]] int delight_dims(const DelightConfig& config) noexcept;  // regions x bins

// out (delight_dims floats) = the descriptor of the points (x, y, z, intensity parallel) mapped by
// T_frame_points into the descriptor frame (origin = the sensor, axes = its base axes). Points at
// the origin exactly or with a non-finite field are skipped. Throws std::invalid_argument on a bad
// config or sizes. Allocation-free.
void compute_delight(std::span<const float> x, std::span<const float> y, std::span<const float> z,
                     std::span<const float> intensity, const Eigen::Isometry3f& T_frame_points,
                     const DelightConfig& config, std::span<float> out);

// Symmetric chi-squared distance of two histograms: 1/2 sum (a - b)^2 / (a + b) over the bins
// where a + b > 0; in [0, 1] for histograms that sum to 1 each (1: disjoint supports).
[[nodiscard]] double chi_squared(std::span<const float> a, std::span<const float> b) noexcept;

// Sum of the 16 regions' chi_squared; with quadrant_search the minimum over rotating b's quadrants
// by k = 0..3 (b's quadrant (q + k) mod 4 against a's q). In [0, kDelightRegions].
[[nodiscard]] double delight_distance(std::span<const float> a, std::span<const float> b,
                                      const DelightConfig& config) noexcept;

class Delight {
 public:
  // Describes every place of `db` from its voxels (raw intensity, as the database stores them)
  // around T_world_base * sensor_in_base (the place's sensor position, as build-map cuts it).
  // `localizer` (over the same database) does the preparation and verification; both must
  // outlive this object. Throws std::invalid_argument on a bad config.
  Delight(const PlaceDbView& db, Localizer& localizer, const Eigen::Vector3f& sensor_in_base,
          const DelightConfig& config);

  // The shortlist of the scan, then verification. Times: prepare, describe (the scan's DELIGHT),
  // match (distances to every place), verify, icp. probability = 1 - distance / 16 of the
  // accepted (or else the most similar) place.
  [[nodiscard]] LocalizeResult localize(const Cloud& scan,
                                        std::span<const float> intensity_calibrated,
                                        const Eigen::Vector3f& viewpoint,
                                        platform::WorkerPool& pool);

  // The config.shortlist places most similar to `descriptor`, best first (ties: lower index).
  void shortlist(std::span<const float> descriptor, std::vector<PlaceScore>& out) const;
  [[nodiscard]] std::span<const float> place_descriptor(std::size_t place) const noexcept;

 private:
  const PlaceDbView& db_;
  Localizer& localizer_;
  DelightConfig config_;
  std::vector<float> places_;  // place_count x dims, row-major
  std::vector<float> scan_;    // dims
  std::vector<PlaceScore> candidates_;
};

}  // namespace ishot::localizer
