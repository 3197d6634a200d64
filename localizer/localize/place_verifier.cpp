#include "localizer/localize/place_verifier.hpp"

#include <algorithm>
#include <optional>
#include <utility>

#include "localizer/features/shot.hpp"
#include "localizer/localize/fit_level.hpp"
#include "localizer/localize/localizer.hpp"
#include "platform/clock.hpp"

namespace ishot::localizer {

namespace {

using platform::ms_since;

// Copies rows [first, first + count) of a database section into a block (values and status).
void copy_rows(const DescriptorSectionView& section, uint64_t first, uint64_t count,
               DescriptorBlock& out) {
  out.resize(count, section.dims);
  for (uint64_t i = 0; i < count; ++i) {
    const std::span<const float> row = section.row(first + i);
    std::copy(row.begin(), row.end(), out.row(i).begin());
    out.status(i) = section.row_status(first + i);
  }
}

// A gate given in units of the map's stored fit level, in m^2: `setting` times the level (0
// without one, or with a setting of 0: no test). LocalizerConfig::max_slack gives m^2 of
// residual per unit of weakest constraint, max_loose_free_space m^2 of residual times the
// free-space share.
double times_fit_level(const PlaceDbView& db, double setting) {
  if (setting <= 0.0) return 0.0;
  const std::optional<double> level = stored_fit_residual_m2(db);
  return level && *level > 0.0 ? setting * *level : 0.0;
}

}  // namespace

double probe_gate(const LocalizerConfig& config, double accept_residual_m2) {
  return std::max(config.dense_fallback.probe_residual_m2, accept_residual_m2);
}

Acceptance fallback_gate(const LocalizerConfig& config) {
  const double accept_m2 = config.dense_fallback.accept_residual_m2;
  return {accept_m2, false, config.probe_first ? probe_gate(config, accept_m2) : 0.0};
}

PlaceVerifier::PlaceVerifier(const PlaceDbView& db, const DescriptorSectionView& shot,
                             const FeatureConfig& features, const LocalizerConfig& config)
    : db_(db),
      shot_section_(shot),
      features_(features),
      grouping_(config.grouping),
      icp_(config.icp),
      probe_icp_(config.dense_fallback.probe),
      probe_points_(static_cast<std::size_t>(std::max(config.dense_fallback.probe_points, 1))),
      free_space_(config.free_space),
      max_free_space_violation_(config.max_free_space_violation),
      max_free_space_per_level_(times_fit_level(db, config.max_loose_free_space)),
      min_weakest_constraint_(config.min_weakest_constraint),
      max_residual_per_constraint_m2_(times_fit_level(db, config.max_slack)) {}

void PlaceVerifier::set_scan(const PreparedCloud& scan, const Eigen::Vector3f& viewpoint) {
  scan_ = &scan;
  scan_viewpoint_ = viewpoint;
  scan_shot_ready_ = false;
  free_space_ready_ = false;
  tried_.clear();
  subsample_probe_source(probe_points_);
}

void PlaceVerifier::subsample_probe_source(std::size_t max_points) {
  const Cloud& v = scan_->voxels;
  const std::size_t stride = std::max<std::size_t>(1, (v.size() + max_points - 1) / max_points);
  probe_source_.clear();
  for (std::size_t i = 0; i < v.size(); i += stride) {
    probe_source_.push_back(v.x[i], v.y[i], v.z[i], v.intensity[i]);
  }
}

bool PlaceVerifier::verify(const PlaceScore& candidate, const LocalizerConfig& config,
                           platform::WorkerPool& pool, LocalizeResult& r, bool probe_first) {
  tried_.push_back(candidate);
  const PreparedCloud& s = *scan_;
  if (!scan_shot_ready_) {  // SHOT of every scan keypoint, once per scan, only when needed
    const int64_t t = platform::monotonic_ns();
    compute_shot(s.voxels, s.normals, *s.search, s.keypoints, features_.shot, pool, scan_shot_);
    keypoint_positions(s.voxels, s.keypoints, scan_positions_);
    scan_shot_ready_ = true;
    r.time_ms.verify += ms_since(t);
  }
  const double accept_m2 = config.icp.accept_residual_m2;
  return verify_against(candidate, scan_shot_, scan_positions_, /*from_place=*/false,
                        {accept_m2, true, probe_first ? probe_gate(config, accept_m2) : 0.0},
                        config, pool, r);
}

bool PlaceVerifier::verify_against(const PlaceScore& candidate, const DescriptorBlock& scan_rows,
                                   std::span<const Eigen::Vector3f> scan_points, bool from_place,
                                   const Acceptance& gate, const LocalizerConfig& config,
                                   platform::WorkerPool& pool, LocalizeResult& r) {
  ++r.candidates_tried;
  const int64_t t = platform::monotonic_ns();
  load_place_shot(candidate.place);
  if (from_place) {
    find_correspondences(place_shot_, scan_rows, config.correspondences, pool, correspondences_);
    for (Correspondence& c : correspondences_) std::swap(c.query, c.target);  // query = scan row
  } else {
    find_correspondences(scan_rows, place_shot_, config.correspondences, pool, correspondences_);
  }
  grouping_.run(scan_points, place_positions_, correspondences_, group_);
  r.time_ms.verify += ms_since(t);
  return refine(candidate, gate, pool, r);
}

void PlaceVerifier::load_place_shot(std::size_t p) {
  const uint64_t kp_first = db_.keypoint_first(p), kp_count = db_.keypoint_count(p);
  copy_rows(shot_section_, kp_first, kp_count, place_shot_);
  place_positions_.resize(kp_count);
  for (uint64_t i = 0; i < kp_count; ++i) {
    place_positions_[i] = {db_.keypoint_x[kp_first + i], db_.keypoint_y[kp_first + i],
                           db_.keypoint_z[kp_first + i]};
  }
}

void PlaceVerifier::load_target(std::size_t place) {
  load_icp_target(db_, place, target_, target_normals_);
}

// ICP from the grouping's transform, when it found one, accepted by `gate`.
bool PlaceVerifier::refine(const PlaceScore& candidate, const Acceptance& gate,
                           platform::WorkerPool& pool, LocalizeResult& r) {
  if (!group_.found()) {
    ++r.refused.no_start;
    return false;
  }
  const int64_t t = platform::monotonic_ns();
  load_target(candidate.place);
  const NeighborSearch target_search(target_);
  r.grouping_inliers = static_cast<int>(group_.inliers.size());
  const bool probed = gate.probe_first_m2 <= 0.0 ||
                      probe(group_.T_target_source, target_search, gate.probe_first_m2, pool, r);
  r.time_ms.icp += ms_since(t);
  if (!probed) return false;
  return align(candidate, group_.T_target_source, target_search, gate, pool, r);
}

bool PlaceVerifier::probe(const Eigen::Isometry3d& start, const NeighborSearch& target_search,
                          double gate_m2, platform::WorkerPool& pool, LocalizeResult& r,
                          Eigen::Isometry3d* end) {
  const IcpResult p =
      probe_icp_.align(probe_source_, target_, target_normals_, target_search, start, pool);
  if (p.correspondences == 0 || p.residual_m2 > gate_m2) {
    ++r.refused.probe;
    return false;
  }
  if (end != nullptr) *end = p.T_target_source;
  return true;
}

bool PlaceVerifier::align(const PlaceScore& candidate, const Eigen::Isometry3d& initial,
                          const NeighborSearch& target_search, const Acceptance& gate,
                          platform::WorkerPool& pool, LocalizeResult& r) {
  const int64_t t = platform::monotonic_ns();
  const IcpResult icp_result =
      icp_.align(scan_->voxels, target_, target_normals_, target_search, initial, pool);
  r.time_ms.icp += ms_since(t);
  r.icp_residual_m2 = icp_result.residual_m2;
  r.icp_fitness_m2 = icp_result.fitness_m2;
  r.icp_inlier_ratio = icp_result.inlier_ratio;
  r.icp_weakest_constraint = icp_result.weakest_constraint;
  // IcpResult::accepted, its residual test apart (the gate's own, counted on its own).
  const IcpConfig& icp_config = icp_.config();
  const bool accepted = icp_result.converged &&
                        icp_result.inlier_ratio >= icp_config.accept_inlier_ratio &&
                        (!gate.fitness || icp_result.fitness_m2 <= icp_config.accept_fitness_m2);
  if (!accepted) {
    ++r.refused.icp;
    return false;
  }
  if (icp_result.residual_m2 > gate.max_residual_m2) {
    ++r.refused.residual;
    return false;
  }
  if (icp_result.weakest_constraint < min_weakest_constraint_ ||
      (max_residual_per_constraint_m2_ > 0.0 &&
       icp_result.residual_m2 > max_residual_per_constraint_m2_ * icp_result.weakest_constraint)) {
    ++r.refused.degenerate;
    return false;
  }
  if (max_free_space_violation_ < 1.0) {
    if (!free_space_ready_) {  // most scans test one pose, failing ones none
      free_space_.set_scan(scan_->filtered, scan_viewpoint_);
      free_space_ready_ = true;
    }
    r.free_space_violation = free_space_.test(target_, icp_result.T_target_source).ratio();
    if (r.free_space_violation > max_free_space_violation_ ||
        (max_free_space_per_level_ > 0.0 &&
         r.free_space_violation * icp_result.residual_m2 > max_free_space_per_level_)) {
      ++r.refused.free_space;
      return false;
    }
  }
  r.success = true;
  r.status = LocalizeStatus::kLocalized;
  r.T_map_base = icp_result.T_target_source;
  r.place_id = db_.place_id[candidate.place];
  r.probability = candidate.probability;
  return true;
}

}  // namespace ishot::localizer
