#pragma once
// vehicle.yaml's localizer knobs (localize:, capacities.max_keypoints) as the localizer's and the
// voter's configs: one place, so that `ishot run`, `ishot replay` and the runtime benches set
// the same fields.
#include "config/vehicle_config.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/voting/voter.hpp"

namespace ishot::runtime {

[[nodiscard]] inline localizer::LocalizerConfig localizer_config(const config::VehicleConfig& c) {
  localizer::LocalizerConfig l;
  l.seed = c.localize.seed;
  l.max_candidates = c.localize.max_candidates;
  l.max_range_m = static_cast<float>(c.localize.max_range_m);
  l.max_keypoints = c.capacities.max_keypoints;
  l.dense_fallback.accept_residual_m2 = c.localize.dense_residual_m2;
  l.max_free_space_violation = c.localize.max_free_space_violation;
  l.min_weakest_constraint = c.localize.min_weakest_constraint;
  l.uniqueness.competitors = c.localize.competitors;
  l.search_every_scan = c.localize.search_every_scan;
  l.search_accept_fit_ratio = c.localize.search_fit_ratio;
  l.search_accept_residual_m2 = c.localize.search_residual_m2;
  l.time_budget_ms = c.localize.time_budget_ms;
  return l;
}

[[nodiscard]] inline localizer::VoterConfig voter_config(const config::VehicleConfig& c) {
  localizer::VoterConfig v;
  v.xi = c.localize.xi;
  return v;
}

}  // namespace ishot::runtime
