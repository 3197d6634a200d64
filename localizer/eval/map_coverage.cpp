#include "localizer/eval/map_coverage.hpp"

#include <cmath>
#include <stdexcept>

#include "localizer/features/neighbors.hpp"

namespace ishot::localizer {

struct MapCoverage::Index {
  Cloud voxels;
  std::unique_ptr<NeighborSearch> search;  // over `voxels`
};

MapCoverage::MapCoverage(const PlaceDbView& db, const MapCoverageConfig& config)
    : config_(config), index_(std::make_unique<Index>()) {
  if (!(config_.radius_m > 0.0f) || !std::isfinite(config_.radius_m)) {
    throw std::invalid_argument("MapCoverageConfig.radius_m must be finite and > 0");
  }
  Cloud& v = index_->voxels;
  v.reserve(db.voxel_count());
  for (std::size_t i = 0; i < db.voxel_count(); ++i) {
    v.push_back(db.voxel_x[i], db.voxel_y[i], db.voxel_z[i], db.voxel_intensity[i]);
  }
  index_->search = std::make_unique<NeighborSearch>(v);
}

MapCoverage::~MapCoverage() = default;

double MapCoverage::of(const Cloud& scan, const Eigen::Vector3f& viewpoint,
                       const Eigen::Isometry3d& T_world_base) const {
  const float range2 = config_.max_range_m * config_.max_range_m;
  std::vector<std::size_t> in_range;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector3f p = scan.point(i);
    if (!p.allFinite()) continue;
    if (config_.max_range_m > 0.0f && (p - viewpoint).squaredNorm() > range2) continue;
    in_range.push_back(i);
  }
  if (in_range.empty() || index_->voxels.empty()) return in_range.empty() ? NAN : 0.0;
  const std::size_t stride =
      config_.max_points == 0 ? 1 : (in_range.size() + config_.max_points - 1) / config_.max_points;
  const Eigen::Isometry3f T = T_world_base.cast<float>();
  std::vector<Neighbor> nn;
  std::size_t tested = 0, covered = 0;
  for (std::size_t k = 0; k < in_range.size(); k += stride) {
    ++tested;
    index_->search->nearest(T * scan.point(in_range[k]), 1, nn);
    if (!nn.empty() && nn.front().dist2_m2 <= config_.radius_m * config_.radius_m) ++covered;
  }
  return static_cast<double>(covered) / static_cast<double>(tested);
}

}  // namespace ishot::localizer
