#pragma once
// What one localize() found (localizer.hpp): the pose and its place, the measures of the ICP
// that accepted it, the counts of each stage, the vote's top places, why places were refused,
// and the stage times.
#include <array>
#include <cstdint>

#include <Eigen/Geometry>

namespace ishot::localizer {

enum class LocalizeStatus : uint8_t {
  kLocalized = 0,
  kNoKeypoints,      // the scan gave no usable keypoint / descriptor
  kNoCandidate,      // no place received a vote
  kNotVerified,      // every candidate failed grouping or ICP acceptance
  kAmbiguous,        // two places accepted the scan at poses far apart (UniquenessConfig)
  kBudgetExhausted,  // LocalizerConfig::time_budget_ms ran out before any pose was accepted
};
[[nodiscard]] const char* to_string(LocalizeStatus status) noexcept;

struct StageTimesMs {  // wall clock [ms]
  double prepare = 0, describe = 0, match = 0, vote = 0, verify = 0, icp = 0, total = 0;
};

// Why the places tried were refused: every start of ICP (a grouping's transform, a search pose)
// or failure to find one is counted once, at the first gate it failed. A scan that is not
// localized says here which gate held it back; a localized one, what it passed before.
struct Refusals {
  int no_start = 0;  // no consistent correspondence cluster, or no search pose
  int probe = 0;     // a search pose whose probe ICP ended above the probe gate
  int icp = 0;       // ICP not converged, too few inliers, or (normal verification) fitness
  int residual = 0;  // ICP residual above the acceptance's gate
  // A direction the inliers hardly constrain (min_weakest_constraint), or hardly for how
  // loosely they fit (max_slack).
  int degenerate = 0;
  int free_space = 0;  // more of the place's points where the scan looked through than allowed
};

// A place of the vote and its posterior (LocalizeResult::top_places).
struct TopPlace {
  uint32_t place_id = 0;  // the database's place id
  double probability = 0.0;
};

struct LocalizeResult {
  static constexpr int kTopPlaces = 5;
  bool success = false;
  LocalizeStatus status = LocalizeStatus::kNoKeypoints;
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();  // valid when success
  uint32_t place_id = 0;       // the database's place id (success), else the best candidate's
  double probability = 0.0;    // that place's posterior when voting stopped
  double icp_residual_m2 = 0;  // mean squared point-to-plane distance of the ICP inliers
  double icp_fitness_m2 = 0;   // PCL-style fitness (the eps_ICP test)
  double icp_inlier_ratio = 0;
  double icp_weakest_constraint = 0;  // IcpResult::weakest_constraint of that ICP
  double free_space_violation = 0;    // share of tested map points the scan looked through
  int grouping_inliers = 0;
  int keypoints = 0, described = 0, batches = 0;
  int candidates_tried = 0;       // verifications, the dense fallback's included
  bool decided = false;           // the voter stopped before the last keypoint (the first time)
  bool dense_fallback = false;    // the pose came from the dense fallback (DenseFallbackConfig)
  bool searched = false;          // ... from its correlative search (dense_fallback is true too)
  bool budget_exhausted = false;  // time_budget_ms ran out (the steps after it were skipped)
  // The most probable places when voting first stopped, best first (probability > 0 only): what
  // the vote said before any verification (reports and pictures).
  std::array<TopPlace, kTopPlaces> top_places{};
  int top_place_count = 0;
  Refusals refused;
  StageTimesMs time_ms;
};

}  // namespace ishot::localizer
