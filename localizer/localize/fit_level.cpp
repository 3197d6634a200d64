#include "localizer/localize/fit_level.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "localizer/features/neighbors.hpp"
#include "localizer/localize/localizer.hpp"

namespace ishot::localizer {

std::optional<double> map_fit_residual_m2(const PlaceDbView& db, const FitLevelConfig& config,
                                          platform::WorkerPool& pool) {
  const std::size_t places = db.place_count();
  if (places < 2 || config.max_pairs <= 0) return std::nullopt;
  // Each place, in map order and evenly spread, pairs with the first later place in range.
  const std::size_t stride =
      std::max<std::size_t>(1, places / static_cast<std::size_t>(config.max_pairs));
  PointToPlaneIcp icp(config.icp);
  Cloud source, target;
  Normals source_normals, target_normals;
  std::vector<double> residuals;
  for (std::size_t i = 0; i + 1 < places; i += stride) {
    const Eigen::Vector3d at = db.T_world_base(i).translation();
    for (std::size_t j = i + 1; j < places; ++j) {
      const double apart_m = (db.T_world_base(j).translation() - at).norm();
      const double apart_s =
          std::abs(static_cast<double>(db.place_center_t_ns[j] - db.place_center_t_ns[i])) * 1e-9;
      if (apart_m < config.min_apart_m || apart_m > config.max_apart_m ||
          apart_s < config.min_apart_s) {
        continue;
      }
      load_icp_target(db, i, target, target_normals);
      load_icp_target(db, j, source, source_normals);
      const NeighborSearch search(target);
      const IcpResult r =
          icp.align(source, target, target_normals, search, Eigen::Isometry3d::Identity(), pool);
      if (r.converged && r.inlier_ratio >= config.icp.accept_inlier_ratio) {
        residuals.push_back(r.residual_m2);
      }
      break;
    }
  }
  if (residuals.empty()) return std::nullopt;
  const auto mid = residuals.begin() + static_cast<std::ptrdiff_t>(residuals.size() / 2);
  std::nth_element(residuals.begin(), mid, residuals.end());
  return *mid;
}

std::optional<double> stored_fit_residual_m2(const PlaceDbView& db) {
  for (const auto& [key, value] : db.metadata) {
    if (key != kFitResidualKey) continue;
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (end == value.c_str() || *end != '\0' || !(v > 0.0) || !std::isfinite(v)) {
      throw PlaceDbError(std::string("place database metadata: ") + kFitResidualKey + "=" + value +
                             " is not a positive number",
                         "metadata");
    }
    return v;
  }
  return std::nullopt;
}

}  // namespace ishot::localizer
