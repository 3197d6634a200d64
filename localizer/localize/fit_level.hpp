#pragma once
// How well a map's own places fit each other: the median ICP residual of place pairs that see
// the same ground from a few metres apart, each ICP started at their known relative pose (both
// are in the world frame). It is the residual a true alignment reaches with this sensor, its
// noise, the map's voxels and its pose errors, so the residual gates of the verification can be
// set relative to it instead of to one data set's numbers: the simulator's clean scans fit at
// a few 1e-3 m^2, a real Ouster yard's at ~0.015 m^2. Pairs lie min_apart_m..max_apart_m apart
// and min_apart_s apart in time, so that places cut from overlapping windows of one drive do not
// share raw points (their common voxels would fit at ~0). build-map stores it in the database's
// metadata (kFitResidualKey); docs/localization.md says how the localizer uses it.
#include <optional>

#include "localizer/icp/point_to_plane.hpp"
#include "localizer/place_db/place_db.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

inline constexpr const char* kFitResidualKey = "verify.fit_residual_m2";

struct FitLevelConfig {
  double min_apart_m = 4.0;   // place centres at least this far apart ...
  double max_apart_m = 15.0;  // ... and at most this far
  double min_apart_s = 12.0;  // and this far apart in time (a recording's places: +-5 s)
  int max_pairs = 24;         // evenly over the map (the cost: one ICP each)
  IcpConfig icp;              // accepted = converged with enough inliers (residual not gated)
};

// The median residual [m^2] of the pairs whose ICP converged with at least icp's inlier
// ratio; nullopt when the map has no such pair (one place, places far apart).
[[nodiscard]] std::optional<double> map_fit_residual_m2(const PlaceDbView& db,
                                                        const FitLevelConfig& config,
                                                        platform::WorkerPool& pool);

// The stored value of a database (kFitResidualKey), nullopt when absent (older databases).
// Throws PlaceDbError when it is not a positive number.
[[nodiscard]] std::optional<double> stored_fit_residual_m2(const PlaceDbView& db);

}  // namespace ishot::localizer
