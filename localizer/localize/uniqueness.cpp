#include "localizer/localize/uniqueness.hpp"

#include <numbers>

namespace ishot::localizer {

bool may_rival(const PlaceDbView& db, std::size_t place, const Eigen::Vector3d& at,
               const UniquenessConfig& u) {
  return (db.T_world_base(place).translation() - at).norm() > u.near_m;
}

bool distinct_poses(const Eigen::Isometry3d& accepted, const Eigen::Isometry3d& rival,
                    const UniquenessConfig& u) {
  const Eigen::Isometry3d delta = accepted.inverse() * rival;
  return delta.translation().norm() > u.distinct_m ||
         Eigen::AngleAxisd(delta.linear()).angle() > u.distinct_deg * std::numbers::pi / 180.0;
}

void refuse_as_ambiguous(LocalizeResult& r) noexcept {
  r.success = false;
  r.status = r.budget_exhausted ? LocalizeStatus::kBudgetExhausted : LocalizeStatus::kAmbiguous;
  r.T_map_base = Eigen::Isometry3d::Identity();
}

}  // namespace ishot::localizer
