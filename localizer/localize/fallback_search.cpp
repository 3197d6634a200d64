#include "localizer/localize/fallback_search.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "localizer/features/shot.hpp"
#include "localizer/localize/fit_level.hpp"
#include "localizer/localize/uniqueness.hpp"
#include "platform/clock.hpp"

namespace ishot::localizer {

namespace {

using platform::ms_since;

// The fixed search_accept_residual_m2, tightened to search_accept_fit_ratio times the map's
// stored fit level where that is lower (a database without one, or a ratio of 0: fixed).
double search_gate(const PlaceDbView& db, const LocalizerConfig& c) {
  if (c.search_accept_fit_ratio > 0.0) {
    if (const std::optional<double> level = stored_fit_residual_m2(db)) {
      return std::min(c.search_accept_residual_m2, c.search_accept_fit_ratio * *level);
    }
  }
  return c.search_accept_residual_m2;
}

// `cloud` and `normals` moved by T into out / out_normals (invalid normals stay invalid).
void to_frame(const Eigen::Isometry3d& T, const Cloud& cloud, const Normals& normals, Cloud& out,
              Normals& out_normals) {
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  out.resize(cloud.size());
  out_normals.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = R * cloud.point(i) + t;
    const Eigen::Vector3f n = R * Eigen::Vector3f(normals.nx[i], normals.ny[i], normals.nz[i]);
    out.x[i] = p.x();
    out.y[i] = p.y();
    out.z[i] = p.z();
    out.intensity[i] = cloud.intensity[i];
    out_normals.nx[i] = n.x();
    out_normals.ny[i] = n.y();
    out_normals.nz[i] = n.z();
    out_normals.curvature[i] = normals.curvature[i];
    out_normals.valid[i] = normals.valid[i];
  }
}

}  // namespace

FallbackSearch::FallbackSearch(const PlaceDbView& db, const FeatureConfig& features,
                               const LocalizerConfig& config)
    : db_(db),
      features_(features),
      search_(config.dense_fallback.search),
      search_accept_residual_m2_(search_gate(db, config)) {}

// SHOT of one scan voxel with a normal per cell of spacing_m (the lowest index in the cell),
// into dense_shot_ / dense_positions_.
void FallbackSearch::describe_dense(const PreparedCloud& scan, float spacing_m,
                                    platform::WorkerPool& pool) {
  const Cloud& v = scan.voxels;
  const auto cell = [spacing_m](float c) {  // 21 bits an axis (cells wrap beyond 1e6)
    constexpr int64_t kOffset = int64_t{1} << 20;
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(c / spacing_m)) + kOffset) &
           0x1fffffu;
  };
  dense_cells_.clear();
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (scan.normals.valid[i] == 0) continue;
    dense_cells_.push_back(
        {(cell(v.x[i]) << 42) | (cell(v.y[i]) << 21) | cell(v.z[i]), static_cast<uint32_t>(i)});
  }
  std::sort(dense_cells_.begin(), dense_cells_.end());
  dense_points_.clear();
  for (std::size_t c = 0; c < dense_cells_.size(); ++c) {
    if (c == 0 || dense_cells_[c].first != dense_cells_[c - 1].first) {
      dense_points_.push_back(dense_cells_[c].second);
    }
  }
  std::sort(dense_points_.begin(), dense_points_.end());
  compute_shot(v, scan.normals, *scan.search, dense_points_, features_.shot, pool, dense_shot_);
  keypoint_positions(v, dense_points_, dense_positions_);
}

// The scan levelled for the search (level_scan_ empty: it is level already).
void FallbackSearch::level_for_search(const PreparedCloud& scan) {
  T_level_base_ = Eigen::Isometry3d::Identity();
  level_scan_.clear();
  const Eigen::Matrix3d R = level_rotation(scan.normals);
  if (R.isIdentity()) return;
  T_level_base_.linear() = R;
  to_frame(T_level_base_, scan.voxels, scan.normals, level_scan_, level_normals_);
}

bool FallbackSearch::has_rival(
    std::size_t at, const std::vector<PlaceScore>& tried, const UniquenessConfig& u,
    ScanBudget& budget, LocalizeResult& r,
    const std::function<bool(const PlaceScore&, LocalizeResult&)>& fits) {
  const Eigen::Vector3d accepted_at = r.T_map_base.translation();
  int checked = 0;
  for (std::size_t i = at + 1; i < tried.size() && checked < u.competitors; ++i) {
    if (!may_rival(db_, tried[i].place, accepted_at, u)) continue;
    if (budget.expired(r.budget_exhausted)) return true;  // unchecked: no pose
    ++checked;
    if (rival_fits_elsewhere(r, u, [&](LocalizeResult& trial) { return fits(tried[i], trial); })) {
      return true;
    }
  }
  return false;
}

// The correlative search of the scan's vertical structure around the place's centre, ICP from
// each of its poses. The search runs in the frame of the place's centre pose (the mapping
// vehicle's base there: z up whatever the world frame is, e.g. KITTI's camera frame), so its
// poses are level at the centre's height.
bool FallbackSearch::search_place(const PlaceScore& candidate, const PreparedCloud& scan,
                                  const LocalizerConfig& config, const Acceptance& gate,
                                  PlaceVerifier& verifier, ScanBudget& budget,
                                  platform::WorkerPool& pool, LocalizeResult& r) {
  ++r.candidates_tried;
  const int64_t t = platform::monotonic_ns();
  verifier.load_target(candidate.place);
  const Cloud& target = verifier.target();
  const Normals& target_normals = verifier.target_normals();
  // Both sides levelled by their ground (level_rotation: identity for a level vehicle), so a
  // tilted sensor or place pose still searches yaw and x, y only.
  Eigen::Isometry3d T_world_centre = db_.T_world_base(candidate.place);
  to_frame(T_world_centre.inverse(), target, target_normals, centre_target_, centre_normals_);
  const Eigen::Matrix3d R_level_centre = level_rotation(centre_normals_);
  if (!R_level_centre.isIdentity()) {
    Eigen::Isometry3d L = Eigen::Isometry3d::Identity();
    L.linear() = R_level_centre;
    to_frame(L * T_world_centre.inverse(), target, target_normals, centre_target_, centre_normals_);
    T_world_centre = T_world_centre * L.inverse();
  }
  const bool level = level_scan_.empty();
  search_.run(level ? scan.voxels : level_scan_, level ? scan.normals : level_normals_,
              centre_target_, centre_normals_, {0.0, 0.0}, search_poses_, &pool);
  r.time_ms.verify += ms_since(t);
  if (search_poses_.empty()) {
    ++r.refused.no_start;
    return false;
  }
  const int64_t t_icp = platform::monotonic_ns();
  const NeighborSearch target_search(target);
  r.time_ms.icp += ms_since(t_icp);
  r.grouping_inliers = 0;
  const double probe_gate_m2 = probe_gate(config, gate.max_residual_m2);
  for (const SearchPose& p : search_poses_) {
    if (budget.expired(r.budget_exhausted)) return false;
    Eigen::Isometry3d T_centre_base = Eigen::Isometry3d::Identity();
    T_centre_base.linear() =
        Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_centre_base.translation() = Eigen::Vector3d(p.x_m, p.y_m, 0.0);
    // A short, sparse ICP first: most starts are wrong, and it tells them apart cheaply (in one
    // measured scan 1 of 161 probes was below 0.01 m^2: the true pose's).
    const int64_t t_probe = platform::monotonic_ns();
    Eigen::Isometry3d probed;
    const bool passed = verifier.probe(T_world_centre * T_centre_base * T_level_base_,
                                       target_search, probe_gate_m2, pool, r, &probed);
    r.time_ms.icp += ms_since(t_probe);
    if (passed && verifier.align(candidate, probed, target_search, gate, pool, r)) return true;
  }
  return false;
}

// The dense fallback (a keypoint-poor scan) and the correlative search (that scan, or any with
// LocalizerConfig::search_every_scan) over the places it verified, in order, in two rounds:
// first the dense verification of the first DenseFallbackConfig::first_dense places and the
// search of the first first_searches, then both over the rest. The first round holds most of the
// poses these find, and the dense pass over 120 places alone takes about a second
// (docs/localization.md). Then the unverified places (rest_of_map), each through all three.
void FallbackSearch::run(const PreparedCloud& scan, std::span<const PlaceScore> unverified,
                         const LocalizerConfig& config, PlaceVerifier& verifier, ScanBudget& budget,
                         platform::WorkerPool& pool, LocalizeResult& r) {
  const DenseFallbackConfig& dense = config.dense_fallback;
  // A copy: verifying a place appends it to verifier.tried().
  order_.assign(verifier.tried().begin(), verifier.tried().end());
  const std::size_t verified = order_.size();
  if (dense.rest_of_map) order_.insert(order_.end(), unverified.begin(), unverified.end());
  const bool rest = order_.size() > verified;
  const bool keypoint_poor =
      scan.keypoints.size() < static_cast<std::size_t>(std::max(dense.below_keypoints, 0));
  const bool search = (keypoint_poor || config.search_every_scan) && dense.search_places > 0;
  const std::size_t dense_places = keypoint_poor ? verified : 0;
  const std::size_t searches =
      search ? std::min(verified, static_cast<std::size_t>(dense.search_places)) : 0;
  if (keypoint_poor && (dense_places > 0 || rest) && !budget.expired(r.budget_exhausted)) {
    const int64_t t = platform::monotonic_ns();
    describe_dense(scan, dense.spacing_m, pool);
    r.time_ms.verify += ms_since(t);
  }
  if (searches > 0 || (search && rest)) level_for_search(scan);
  const Acceptance search_acceptance =
      keypoint_poor ? fallback_gate(config) : Acceptance{search_accept_residual_m2_, false};
  // One place verified / verified densely / searched into a result (the fallback's steps, and
  // their rivals').
  const auto verify_fits = [&](const PlaceScore& place, LocalizeResult& into) {
    return verifier.verify(place, config, pool, into, config.probe_first);
  };
  const auto dense_fits = [&](const PlaceScore& place, LocalizeResult& into) {
    return verifier.verify_against(place, dense_shot_, dense_positions_, /*from_place=*/true,
                                   fallback_gate(config), config, pool, into);
  };
  const auto search_fits = [&](const PlaceScore& place, LocalizeResult& into) {
    return search_place(place, scan, config, search_acceptance, verifier, budget, pool, into);
  };
  // The pose accepted at order_[at] by `fits`, unless a later place fits the scan elsewhere.
  const auto keep_unique = [&](std::size_t at, const auto& fits) {
    if (has_rival(at, order_, config.uniqueness, budget, r, fits)) refuse_as_ambiguous(r);
  };
  const auto searched = [&] {
    r.searched = true;
    r.dense_fallback = keypoint_poor;
  };
  std::size_t densed = 0, searched_places = 0;
  for (const bool first : {true, false}) {
    const auto round_end = [first](std::size_t all, int first_round) {
      return first ? std::min(all, static_cast<std::size_t>(std::max(first_round, 0))) : all;
    };
    for (const std::size_t end = round_end(dense_places, dense.first_dense);
         densed < end && !budget.expired(r.budget_exhausted); ++densed) {
      if (dense_fits(order_[densed], r)) {
        r.dense_fallback = true;
        return keep_unique(densed, dense_fits);
      }
    }
    for (const std::size_t end = round_end(searches, dense.first_searches);
         searched_places < end && !budget.expired(r.budget_exhausted); ++searched_places) {
      if (search_fits(order_[searched_places], r)) {
        searched();
        return keep_unique(searched_places, search_fits);
      }
    }
  }
  for (std::size_t at = verified; at < order_.size(); ++at) {
    if (budget.expired(r.budget_exhausted)) return;
    if (verify_fits(order_[at], r)) return keep_unique(at, verify_fits);
    if (keypoint_poor && !budget.expired(r.budget_exhausted) && dense_fits(order_[at], r)) {
      r.dense_fallback = true;
      return keep_unique(at, dense_fits);
    }
    if (search && !budget.expired(r.budget_exhausted) && search_fits(order_[at], r)) {
      searched();
      return keep_unique(at, search_fits);
    }
  }
}

}  // namespace ishot::localizer
