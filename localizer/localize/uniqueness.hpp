#pragma once
// The parts of the uniqueness test (UniquenessConfig, localizer_config.hpp) that the voting's
// poses and the fallback's share: which places may rival an accepted pose, when two poses are
// distinct, and the refusal.
#include <cstddef>

#include <Eigen/Geometry>

#include "localizer/localize/localize_result.hpp"
#include "localizer/localize/localizer_config.hpp"
#include "localizer/place_db/place_db.hpp"

namespace ishot::localizer {

// A place whose centre lies farther than near_m from the accepted pose `at` (the world frame's
// translation): a nearer one sees the same spot and would only confirm it.
[[nodiscard]] bool may_rival(const PlaceDbView& db, std::size_t place, const Eigen::Vector3d& at,
                             const UniquenessConfig& u);

// A rival's pose farther than distinct_m from the accepted one, or turned more than
// distinct_deg: the scan fits two places.
[[nodiscard]] bool distinct_poses(const Eigen::Isometry3d& accepted, const Eigen::Isometry3d& rival,
                                  const UniquenessConfig& u);

// One rival verified into a copy of r by `fits` (bool(LocalizeResult&)); r keeps the counts and
// times of that step. True when the rival accepts the scan at a pose distinct from r's.
template <class Fits>
bool rival_fits_elsewhere(LocalizeResult& r, const UniquenessConfig& u, Fits&& fits) {
  LocalizeResult trial = r;
  trial.success = false;
  const bool fit = fits(trial);
  r.candidates_tried = trial.candidates_tried;
  r.time_ms = trial.time_ms;
  r.refused = trial.refused;
  return fit && distinct_poses(r.T_map_base, trial.T_map_base, u);
}

// r refused because a rival fits too (or its check was cut short by the budget): no pose, the
// status says which.
void refuse_as_ambiguous(LocalizeResult& r) noexcept;

}  // namespace ishot::localizer
