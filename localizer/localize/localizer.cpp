#include "localizer/localize/localizer.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

#include "localizer/features/neighbors.hpp"
#include "localizer/features/shot.hpp"
#include "localizer/localize/fit_level.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/voting/voter.hpp"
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

// The voting rows as a matcher database without a copy: a view into the (memory-mapped)
// section, entry = {place index, keypoint within the place}. Throws PlaceDbError without it.
DescriptorDatabase voting_view(const PlaceDbView& db, IntensityChannel intensity) {
  const DescriptorSectionView* voting = db.find_descriptors(voting_section(intensity));
  if (voting == nullptr) {
    throw PlaceDbError(
        std::string("place database lacks the \"") + voting_section(intensity) + "\" section",
        "section table");
  }
  std::vector<DatabaseEntry> entries(voting->rows());
  for (std::size_t p = 0; p < db.place_count(); ++p) {
    const uint64_t first = db.keypoint_first(p), count = db.keypoint_count(p);
    if (first + count > entries.size()) {
      throw PlaceDbError("place " + std::to_string(p) + "'s keypoints lie beyond the \"" +
                             voting_section(intensity) + "\" rows",
                         voting_section(intensity));
    }
    for (uint64_t k = 0; k < count; ++k) {
      entries[first + k] = {static_cast<uint32_t>(p), static_cast<uint32_t>(k)};
    }
  }
  return DescriptorDatabase(voting->dims, voting->values, voting->status, std::move(entries));
}

}  // namespace

const char* to_string(LocalizeStatus status) noexcept {
  switch (status) {
    case LocalizeStatus::kLocalized:
      return "localized";
    case LocalizeStatus::kNoKeypoints:
      return "no keypoints";
    case LocalizeStatus::kNoCandidate:
      return "no candidate";
    case LocalizeStatus::kNotVerified:
      return "not verified";
    case LocalizeStatus::kAmbiguous:
      return "ambiguous";
    case LocalizeStatus::kBudgetExhausted:
      return "budget exhausted";
  }
  return "?";
}

std::vector<uint64_t> keypoints_per_place(const PlaceDbView& db) {
  std::vector<uint64_t> out(db.place_count());
  for (std::size_t p = 0; p < out.size(); ++p) out[p] = db.keypoint_count(p);
  return out;
}

void load_icp_target(const PlaceDbView& db, std::size_t place, Cloud& target, Normals& normals) {
  const uint64_t first = db.voxel_first(place), count = db.voxel_count(place);
  target.resize(count);
  normals.resize(count);
  for (uint64_t i = 0; i < count; ++i) {
    const uint64_t v = first + i;
    target.x[i] = db.voxel_x[v];
    target.y[i] = db.voxel_y[v];
    target.z[i] = db.voxel_z[v];
    target.intensity[i] = db.voxel_intensity[v];
    normals.nx[i] = db.voxel_nx[v];
    normals.ny[i] = db.voxel_ny[v];
    normals.nz[i] = db.voxel_nz[v];
    normals.curvature[i] = 0.0f;
    const bool valid = db.voxel_nx[v] != 0.0f || db.voxel_ny[v] != 0.0f || db.voxel_nz[v] != 0.0f;
    normals.valid[i] = valid ? 1 : 0;
  }
}

// When an ICP result is the answer: its residual at most max_residual_m2 and, with `fitness`,
// IcpResult::accepted (the eps_ICP fitness test included); without, converged with enough
// inliers. The dense fallback goes without the fitness test: that counts every scan point beyond
// the place's coverage (pole 5's true pose: 7.8 m^2 > 7 at a residual of 0.0003 m^2 and 95 %
// inliers), and the fallback's residual gate is four times the tighter test.
struct Acceptance {
  double max_residual_m2;
  bool fitness;
  // > 0: a probe ICP (DenseFallbackConfig::probe, on probe_source) from the grouping's
  // transform first, and no full ICP when its residual is above this (a cheap rejection).
  double probe_first_m2 = 0.0;
};

// A probe's 12 sparse iterations end no lower than the full ICP from the same start would: a
// probe gate under an acceptance gate drops poses that gate would take (BALM's off-route true
// poses probe at 0.017-0.033 m^2, their full ICP ends at 0.014-0.018), so probes pass at the
// looser of the two.
double probe_gate(const LocalizerConfig& config, double accept_residual_m2) {
  return std::max(config.dense_fallback.probe_residual_m2, accept_residual_m2);
}

Acceptance fallback_gate(const LocalizerConfig& config) {
  const double accept_m2 = config.dense_fallback.accept_residual_m2;
  return {accept_m2, false, config.probe_first ? probe_gate(config, accept_m2) : 0.0};
}

struct Localizer::State {
  // A copy of the view (its spans and its table of descriptor sections): the caller's view may
  // be a temporary. Everything below that points into a view points into this one.
  const PlaceDbView db;
  FeatureConfig features;
  IntensityChannel intensity;
  PlaceVoter& voter;
  const DescriptorSectionView* shot_section = nullptr;
  DescriptorDatabase vote_db;
  Matcher matcher;
  ConsistencyGrouping grouping;
  PointToPlaneIcp icp;
  // Scratch, kept across calls.
  PreparedCloud prepared;
  std::vector<uint32_t> order;  // keypoint positions in random order
  Keypoints batch;              // cloud indices of one batch
  DescriptorBlock batch_block, scan_shot, place_shot;
  std::vector<Match2> matches;
  std::vector<PlaceVote> votes;
  std::vector<PlaceScore> candidates;
  std::vector<PlaceScore> top;  // LocalizeResult::top_places
  std::vector<Correspondence> correspondences;
  std::vector<Eigen::Vector3f> scan_positions, place_positions;
  GroupingResult group;
  bool scan_shot_ready = false;  // scan_shot / scan_positions hold this scan's SHOT
  // The dense fallback (DenseFallbackConfig): the places verified so far, in order, and the SHOT
  // of the scan's dense points.
  std::vector<PlaceScore> tried;
  Keypoints dense_points;
  std::vector<std::pair<uint64_t, uint32_t>> dense_cells;  // (cell key, voxel index)
  DescriptorBlock dense_shot;
  std::vector<Eigen::Vector3f> dense_positions;
  CorrelativeSearch search;
  PointToPlaneIcp probe_icp;
  Cloud probe_source;        // every k-th scan voxel, at most probe_points (made by prepare)
  std::size_t probe_points;  // DenseFallbackConfig::probe_points
  std::vector<SearchPose> search_poses;
  std::vector<PlaceScore> rivals;  // has_rival's candidates
  Cloud level_scan;                // the scan levelled (level_for_search), empty when level already
  Normals level_normals;
  Eigen::Isometry3d T_level_base = Eigen::Isometry3d::Identity();
  Cloud centre_target;  // the place in the frame of its centre pose (the search's frame)
  Normals centre_normals;
  Cloud target;
  Normals target_normals;
  FreeSpaceCheck free_space;  // the scan's range image, made at the first pose tested
  bool free_space_ready = false;
  double max_free_space_violation;
  double min_weakest_constraint;
  // LocalizerConfig::max_slack times the map's fit level [m^2]; 0 = not tested.
  double max_residual_per_constraint_m2;
  double search_accept_residual_m2;  // LocalizerConfig's, or relative to the map's fit level
  Eigen::Vector3f scan_viewpoint = Eigen::Vector3f::Zero();  // of the prepared scan
  int64_t deadline_ns = 0;                                   // monotonic; 0 = no time budget
  int64_t vote_end_ns = 0;  // LocalizerConfig::vote_budget_share of the budget; 0 = none

  // Voting has had its share of the time budget: the places go to verification by vote score
  // (after one batch at least).
  [[nodiscard]] bool voting_over() const {
    return vote_end_ns > 0 && platform::monotonic_ns() >= vote_end_ns;
  }

  int64_t last_check_ns = 0;    // the previous expired() call (or the end of prepare)
  int64_t longest_step_ns = 0;  // the longest time between two of them in this scan

  // The time budget is spent: noted in r, and every loop stops at its next step. Spent means
  // that a step as long as the longest so far (a batch, a verification, a searched place)
  // would end past the deadline, so a scan overruns its budget only by a step longer than all
  // before it.
  bool expired(LocalizeResult& r) {
    if (deadline_ns > 0 && !r.budget_exhausted) {
      const int64_t now = platform::monotonic_ns();
      longest_step_ns = std::max(longest_step_ns, now - last_check_ns);
      last_check_ns = now;
      if (now + longest_step_ns >= deadline_ns) r.budget_exhausted = true;
    }
    return r.budget_exhausted;
  }

  State(const PlaceDbView& d, const FeatureConfig& f, IntensityChannel i, const LocalizerConfig& c,
        PlaceVoter& v, int workers)
      : db(d),
        features(f),
        intensity(i),
        voter(v),
        vote_db(voting_view(db, i)),
        matcher(c.matcher, workers),
        grouping(c.grouping),
        icp(c.icp),
        search(c.dense_fallback.search),
        probe_icp(c.dense_fallback.probe),
        probe_points(static_cast<std::size_t>(c.dense_fallback.probe_points)),  // >= 1: checked
        free_space(c.free_space),
        max_free_space_violation(c.max_free_space_violation),
        min_weakest_constraint(c.min_weakest_constraint),
        max_residual_per_constraint_m2(slack_gate(db, c)),
        search_accept_residual_m2(search_gate(db, c)) {}

  // The fixed search_accept_residual_m2, tightened to search_accept_fit_ratio times the map's
  // stored fit level where that is lower (a database without one, or a ratio of 0: fixed).
  static double search_gate(const PlaceDbView& d, const LocalizerConfig& c) {
    if (c.search_accept_fit_ratio > 0.0) {
      if (const std::optional<double> level = stored_fit_residual_m2(d)) {
        return std::min(c.search_accept_residual_m2, c.search_accept_fit_ratio * *level);
      }
    }
    return c.search_accept_residual_m2;
  }

  // LocalizerConfig::max_slack in m^2 of residual per unit of weakest constraint: times the
  // map's stored fit level (0 without one, or with a max_slack of 0: no test).
  static double slack_gate(const PlaceDbView& d, const LocalizerConfig& c) {
    if (c.max_slack <= 0.0) return 0.0;
    const std::optional<double> level = stored_fit_residual_m2(d);
    return level && *level > 0.0 ? c.max_slack * *level : 0.0;
  }

  // ISHOT(-C) of prepared.keypoints[order[begin..end)] into batch_block.
  void describe_batch(std::size_t begin, std::size_t end, platform::WorkerPool& pool) {
    batch.clear();
    for (std::size_t k = begin; k < end; ++k) batch.push_back(prepared.keypoints[order[k]]);
    if (intensity == IntensityChannel::kCalibrated) {
      IshotConfig calibrated = features.ishot;
      calibrated.intensity_scale = features.calibrated_intensity_scale;
      compute_ishot(prepared.voxels_calibrated, prepared.normals, *prepared.search_calibrated,
                    batch, calibrated, pool, batch_block);
    } else {
      compute_ishot(prepared.voxels, prepared.normals, *prepared.search, batch, features.ishot,
                    pool, batch_block);
    }
  }

  void collect_votes() {
    votes.clear();
    for (std::size_t q = 0; q < batch_block.rows(); ++q) {
      if (batch_block.status(q) != FeatureStatus::kOk || !matches[q].valid()) continue;
      votes.push_back({vote_db.entry(matches[q].best).place_id, matches[q].tau()});
    }
  }

  // Voting batches from position `next` until the voter is decided or `use` keypoints are
  // described; returns voter.decided().
  bool vote(std::size_t& next, std::size_t use, const LocalizerConfig& config,
            platform::WorkerPool& pool, LocalizeResult& r) {
    while (next < use && !voter.decided() && !expired(r) && !(r.batches > 0 && voting_over())) {
      vote_batch(next, use, config, pool, r);
    }
    return voter.decided();
  }

  // One batch: keypoints order[next, next + batch_size) described, matched and voted.
  void vote_batch(std::size_t& next, std::size_t use, const LocalizerConfig& config,
                  platform::WorkerPool& pool, LocalizeResult& r) {
    const std::size_t end = std::min(use, next + static_cast<std::size_t>(config.batch_size));
    int64_t t = platform::monotonic_ns();
    describe_batch(next, end, pool);
    r.time_ms.describe += ms_since(t);
    t = platform::monotonic_ns();
    matcher.match(vote_db, batch_block, pool, matches);
    r.time_ms.match += ms_since(t);
    t = platform::monotonic_ns();
    collect_votes();
    voter.add_votes(votes);
    r.described += static_cast<int>(batch_block.count_ok());
    ++r.batches;
    r.time_ms.vote += ms_since(t);
    next = end;
  }

  // SHOT correspondences scan vs the candidate place, consistency grouping, ICP from the
  // grouping's transform (Sec. IV-F); fills r's pose and ICP fields. True when ICP accepts.
  bool verify(const PlaceScore& candidate, const LocalizerConfig& config,
              platform::WorkerPool& pool, LocalizeResult& r, bool probe_first) {
    tried.push_back(candidate);
    if (!scan_shot_ready) {  // SHOT of every scan keypoint, once per scan, only when needed
      const int64_t t = platform::monotonic_ns();
      compute_shot(prepared.voxels, prepared.normals, *prepared.search, prepared.keypoints,
                   features.shot, pool, scan_shot);
      keypoint_positions(prepared.voxels, prepared.keypoints, scan_positions);
      scan_shot_ready = true;
      r.time_ms.verify += ms_since(t);
    }
    const double accept_m2 = config.icp.accept_residual_m2;
    return verify_against(candidate, scan_shot, scan_positions, /*from_place=*/false,
                          {accept_m2, true, probe_first ? probe_gate(config, accept_m2) : 0.0},
                          config, pool, r);
  }

  // The dense fallback's verification: each place keypoint's nearest dense scan point, and the
  // fallback's residual gate.
  bool verify_dense(const PlaceScore& candidate, const LocalizerConfig& config,
                    platform::WorkerPool& pool, LocalizeResult& r) {
    return verify_against(candidate, dense_shot, dense_positions, /*from_place=*/true,
                          fallback_gate(config), config, pool, r);
  }

  // Correspondences between the scan's SHOT rows (at scan_points) and the place's, grouping, and
  // ICP accepted by `gate`. from_place: each place row takes its
  // nearest scan row (else each scan row its nearest place row).
  bool verify_against(const PlaceScore& candidate, const DescriptorBlock& scan_rows,
                      std::span<const Eigen::Vector3f> scan_points, bool from_place,
                      const Acceptance& gate, const LocalizerConfig& config,
                      platform::WorkerPool& pool, LocalizeResult& r) {
    ++r.candidates_tried;
    const int64_t t = platform::monotonic_ns();
    load_place_shot(candidate.place);
    if (from_place) {
      find_correspondences(place_shot, scan_rows, config.correspondences, pool, correspondences);
      for (Correspondence& c : correspondences) std::swap(c.query, c.target);  // query = scan row
    } else {
      find_correspondences(scan_rows, place_shot, config.correspondences, pool, correspondences);
    }
    grouping.run(scan_points, place_positions, correspondences, group);
    r.time_ms.verify += ms_since(t);
    return refine(candidate, gate, pool, r);
  }

  // SHOT of one scan voxel with a normal per cell of spacing_m (the lowest index in the cell),
  // into dense_shot / dense_positions.
  void describe_dense(float spacing_m, platform::WorkerPool& pool) {
    const Cloud& v = prepared.voxels;
    const auto cell = [spacing_m](float c) {  // 21 bits an axis (cells wrap beyond 1e6)
      constexpr int64_t kOffset = int64_t{1} << 20;
      return static_cast<uint64_t>(static_cast<int64_t>(std::floor(c / spacing_m)) + kOffset) &
             0x1fffffu;
    };
    dense_cells.clear();
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (prepared.normals.valid[i] == 0) continue;
      dense_cells.push_back(
          {(cell(v.x[i]) << 42) | (cell(v.y[i]) << 21) | cell(v.z[i]), static_cast<uint32_t>(i)});
    }
    std::sort(dense_cells.begin(), dense_cells.end());
    dense_points.clear();
    for (std::size_t c = 0; c < dense_cells.size(); ++c) {
      if (c == 0 || dense_cells[c].first != dense_cells[c - 1].first) {
        dense_points.push_back(dense_cells[c].second);
      }
    }
    std::sort(dense_points.begin(), dense_points.end());
    compute_shot(v, prepared.normals, *prepared.search, dense_points, features.shot, pool,
                 dense_shot);
    keypoint_positions(v, dense_points, dense_positions);
  }

  void load_place_shot(std::size_t p) {
    const uint64_t kp_first = db.keypoint_first(p), kp_count = db.keypoint_count(p);
    copy_rows(*shot_section, kp_first, kp_count, place_shot);
    place_positions.resize(kp_count);
    for (uint64_t i = 0; i < kp_count; ++i) {
      place_positions[i] = {db.keypoint_x[kp_first + i], db.keypoint_y[kp_first + i],
                            db.keypoint_z[kp_first + i]};
    }
  }

  // ICP from the grouping's transform, when it found one, accepted by `gate`.
  bool refine(const PlaceScore& candidate, const Acceptance& gate, platform::WorkerPool& pool,
              LocalizeResult& r) {
    if (!group.found()) {
      ++r.refused.no_start;
      return false;
    }
    const int64_t t = platform::monotonic_ns();
    load_target(candidate.place);
    const NeighborSearch target_search(target);
    r.grouping_inliers = static_cast<int>(group.inliers.size());
    const bool probed = gate.probe_first_m2 <= 0.0 ||
                        probe(group.T_target_source, target_search, gate.probe_first_m2, pool, r);
    r.time_ms.icp += ms_since(t);
    if (!probed) return false;
    return align(candidate, group.T_target_source, target_search, gate, pool, r);
  }

  // The probe ICP (DenseFallbackConfig::probe on probe_source) against the loaded target from
  // `start`: false, counted in r.refused.probe, when it ends above gate_m2; `end` gets its pose.
  bool probe(const Eigen::Isometry3d& start, const NeighborSearch& target_search, double gate_m2,
             platform::WorkerPool& pool, LocalizeResult& r, Eigen::Isometry3d* end = nullptr) {
    const IcpResult p =
        probe_icp.align(probe_source, target, target_normals, target_search, start, pool);
    if (p.correspondences == 0 || p.residual_m2 > gate_m2) {
      ++r.refused.probe;
      return false;
    }
    if (end != nullptr) *end = p.T_target_source;
    return true;
  }

  // ICP of the scan voxels against the loaded target from `initial`; the answer when `gate`
  // accepts it.
  bool align(const PlaceScore& candidate, const Eigen::Isometry3d& initial,
             const NeighborSearch& target_search, const Acceptance& gate,
             platform::WorkerPool& pool, LocalizeResult& r) {
    const int64_t t = platform::monotonic_ns();
    const IcpResult icp_result =
        icp.align(prepared.voxels, target, target_normals, target_search, initial, pool);
    r.time_ms.icp += ms_since(t);
    r.icp_residual_m2 = icp_result.residual_m2;
    r.icp_fitness_m2 = icp_result.fitness_m2;
    r.icp_inlier_ratio = icp_result.inlier_ratio;
    r.icp_weakest_constraint = icp_result.weakest_constraint;
    // IcpResult::accepted, its residual test apart (the gate's own, counted on its own).
    const IcpConfig& icp_config = icp.config();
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
    if (icp_result.weakest_constraint < min_weakest_constraint ||
        (max_residual_per_constraint_m2 > 0.0 &&
         icp_result.residual_m2 > max_residual_per_constraint_m2 * icp_result.weakest_constraint)) {
      ++r.refused.degenerate;
      return false;
    }
    if (max_free_space_violation < 1.0) {
      if (!free_space_ready) {  // most scans test one pose, failing ones none
        free_space.set_scan(prepared.filtered, scan_viewpoint);
        free_space_ready = true;
      }
      r.free_space_violation = free_space.test(target, icp_result.T_target_source).ratio();
      if (r.free_space_violation > max_free_space_violation) {
        ++r.refused.free_space;
        return false;
      }
    }
    r.success = true;
    r.status = LocalizeStatus::kLocalized;
    r.T_map_base = icp_result.T_target_source;
    r.place_id = db.place_id[candidate.place];
    r.probability = candidate.probability;
    return true;
  }

  // The dense fallback's last step: the correlative search of the scan's vertical structure
  // around the place's centre, ICP from each of its poses. The search runs in the frame of the
  // place's centre pose (the mapping vehicle's base there: z up whatever the world frame is,
  // e.g. KITTI's camera frame), so its poses are level at the centre's height.
  bool search_place(const PlaceScore& candidate, const LocalizerConfig& config,
                    const Acceptance& gate, platform::WorkerPool& pool, LocalizeResult& r) {
    ++r.candidates_tried;
    const int64_t t = platform::monotonic_ns();
    load_target(candidate.place);
    // Both sides levelled by their ground (level_rotation: identity for a level vehicle), so a
    // tilted sensor or place pose still searches yaw and x, y only.
    Eigen::Isometry3d T_world_centre = db.T_world_base(candidate.place);
    to_frame(T_world_centre.inverse(), target, target_normals, centre_target, centre_normals);
    const Eigen::Matrix3d R_level_centre = level_rotation(centre_normals);
    if (!R_level_centre.isIdentity()) {
      Eigen::Isometry3d L = Eigen::Isometry3d::Identity();
      L.linear() = R_level_centre;
      to_frame(L * T_world_centre.inverse(), target, target_normals, centre_target, centre_normals);
      T_world_centre = T_world_centre * L.inverse();
    }
    const bool level = level_scan.empty();
    search.run(level ? prepared.voxels : level_scan, level ? prepared.normals : level_normals,
               centre_target, centre_normals, {0.0, 0.0}, search_poses);
    r.time_ms.verify += ms_since(t);
    if (search_poses.empty()) {
      ++r.refused.no_start;
      return false;
    }
    const int64_t t_icp = platform::monotonic_ns();
    const NeighborSearch target_search(target);
    r.time_ms.icp += ms_since(t_icp);
    r.grouping_inliers = 0;
    const double probe_gate_m2 = probe_gate(config, gate.max_residual_m2);
    for (const SearchPose& p : search_poses) {
      if (expired(r)) return false;
      Eigen::Isometry3d T_centre_base = Eigen::Isometry3d::Identity();
      T_centre_base.linear() =
          Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      T_centre_base.translation() = Eigen::Vector3d(p.x_m, p.y_m, 0.0);
      // A short, sparse ICP first: most starts are wrong, and it tells them apart cheaply (on
      // gator 53, 1 of 161 probes was below 0.01 m^2: the true pose's).
      const int64_t t_probe = platform::monotonic_ns();
      Eigen::Isometry3d probed;
      const bool passed = probe(T_world_centre * T_centre_base * T_level_base, target_search,
                                probe_gate_m2, pool, r, &probed);
      r.time_ms.icp += ms_since(t_probe);
      if (passed && align(candidate, probed, target_search, gate, pool, r)) return true;
    }
    return false;
  }

  // UniquenessConfig: whether one of the voter's next best untried places accepts the scan at
  // a pose distinct from r's accepted one. Verifies into a copy of r; r keeps the counts and
  // times of the extra verifications.
  bool has_rival(const PlaceScore& accepted, const LocalizerConfig& config,
                 platform::WorkerPool& pool, LocalizeResult& r) {
    const UniquenessConfig& u = config.uniqueness;
    if (u.competitors <= 0) return false;
    // Rivals mostly fail; a probe ICP tells them apart before the full one, whatever
    // LocalizerConfig::probe_first says.
    // Near places are skipped, so look further down the ranking than `competitors`.
    voter.candidates(4 * static_cast<std::size_t>(u.competitors) + 1, rivals);
    const double max_angle_rad = u.distinct_deg * std::numbers::pi / 180.0;
    const Eigen::Vector3d at = r.T_map_base.translation();
    int checked = 0;
    for (const PlaceScore& rival : rivals) {
      if (checked == u.competitors) break;
      if (expired(r)) return true;  // unchecked: no pose rather than an unproven one
      if (rival.place == accepted.place ||
          (db.T_world_base(rival.place).translation() - at).norm() <= u.near_m) {
        continue;
      }
      ++checked;
      LocalizeResult trial = r;
      trial.success = false;
      const bool fits = verify(rival, config, pool, trial, /*probe_first=*/true);
      r.candidates_tried = trial.candidates_tried;
      r.time_ms = trial.time_ms;
      r.refused = trial.refused;
      if (!fits) continue;
      const Eigen::Isometry3d delta = r.T_map_base.inverse() * trial.T_map_base;
      if (delta.translation().norm() > u.distinct_m ||
          Eigen::AngleAxisd(delta.linear()).angle() > max_angle_rad) {
        return true;
      }
    }
    return false;
  }

  // `cloud` and `normals` moved by T into out / out_normals (invalid normals stay invalid).
  static void to_frame(const Eigen::Isometry3d& T, const Cloud& cloud, const Normals& normals,
                       Cloud& out, Normals& out_normals) {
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

  // A scan that failed its verifications: the dense fallback (a keypoint-poor scan) and the
  // correlative search (that scan, or any with LocalizerConfig::search_every_scan) over the
  // places it verified, in order, in two rounds: first the dense verification of the first
  // DenseFallbackConfig::first_dense places and the search of the first first_searches, then
  // both over the rest. The first round holds most of the poses these find, and the dense pass
  // over 120 places alone takes about a second (docs/localization.md).
  void fall_back(const LocalizerConfig& config, platform::WorkerPool& pool, LocalizeResult& r) {
    const DenseFallbackConfig& dense = config.dense_fallback;
    const bool keypoint_poor =
        prepared.keypoints.size() < static_cast<std::size_t>(std::max(dense.below_keypoints, 0));
    const std::size_t dense_places = keypoint_poor ? tried.size() : 0;
    const std::size_t searches =
        keypoint_poor || config.search_every_scan
            ? std::min(tried.size(), static_cast<std::size_t>(dense.search_places))  // >= 0
            : 0;
    if (dense_places > 0 && !expired(r)) {
      const int64_t t = platform::monotonic_ns();
      describe_dense(dense.spacing_m, pool);
      r.time_ms.verify += ms_since(t);
    }
    if (searches > 0) level_for_search();
    const Acceptance search_gate =
        keypoint_poor ? fallback_gate(config) : Acceptance{search_accept_residual_m2, false};
    std::size_t densed = 0, searched = 0;
    for (const bool first : {true, false}) {
      const auto round_end = [first](std::size_t all, int first_round) {
        return first ? std::min(all, static_cast<std::size_t>(std::max(first_round, 0))) : all;
      };
      for (const std::size_t end = round_end(dense_places, dense.first_dense);
           densed < end && !expired(r); ++densed) {
        if (verify_dense(tried[densed], config, pool, r)) {
          r.dense_fallback = true;
          return;
        }
      }
      for (const std::size_t end = round_end(searches, dense.first_searches);
           searched < end && !expired(r); ++searched) {
        if (search_place(tried[searched], config, search_gate, pool, r)) {
          r.searched = true;
          r.dense_fallback = keypoint_poor;
          return;
        }
      }
    }
  }

  // The scan levelled for the search (level_scan empty: it is level already).
  void level_for_search() {
    T_level_base = Eigen::Isometry3d::Identity();
    level_scan.clear();
    const Eigen::Matrix3d R = level_rotation(prepared.normals);
    if (R.isIdentity()) return;
    T_level_base.linear() = R;
    to_frame(T_level_base, prepared.voxels, prepared.normals, level_scan, level_normals);
  }

  void subsample_probe_source(std::size_t max_points) {
    const Cloud& v = prepared.voxels;
    const std::size_t stride = std::max<std::size_t>(1, (v.size() + max_points - 1) / max_points);
    probe_source.clear();
    for (std::size_t i = 0; i < v.size(); i += stride) {
      probe_source.push_back(v.x[i], v.y[i], v.z[i], v.intensity[i]);
    }
  }

  // The place's stored voxels and normals into target / target_normals (the ICP target).
  void load_target(std::size_t p) { load_icp_target(db, p, target, target_normals); }

  void prepare(const Cloud& scan, std::span<const float> calibrated,
               const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool) {
    if (intensity == IntensityChannel::kCalibrated && calibrated.size() != scan.size()) {
      throw std::invalid_argument(
          "Localizer: the map uses ISHOT-C; give calibrated intensity for every scan point "
          "(an intensity LUT)");
    }
    prepare_cloud(
        scan, intensity == IntensityChannel::kCalibrated ? calibrated : std::span<const float>(),
        viewpoint, features, pool, prepared);
    scan_viewpoint = viewpoint;
    free_space_ready = false;
    subsample_probe_source(probe_points);
  }
};

Localizer::Localizer(const PlaceDbView& db, const FeatureConfig& features,
                     IntensityChannel intensity, const LocalizerConfig& config, PlaceVoter& voter,
                     int workers)
    : config_(config) {
  if (config_.batch_size < 1)
    throw std::invalid_argument("LocalizerConfig.batch_size must be >= 1");
  if (config_.max_candidates < 1) {
    throw std::invalid_argument("LocalizerConfig.max_candidates must be >= 1");
  }
  if (!(config_.time_budget_ms >= 0.0) || !std::isfinite(config_.time_budget_ms)) {
    throw std::invalid_argument("LocalizerConfig.time_budget_ms must be finite and >= 0 [ms]");
  }
  if (!(config_.vote_budget_share > 0.0 && config_.vote_budget_share <= 1.0)) {
    throw std::invalid_argument("LocalizerConfig.vote_budget_share must be in (0, 1]");
  }
  const DenseFallbackConfig& dense = config_.dense_fallback;
  if (!(dense.spacing_m > 0.0f) || !std::isfinite(dense.spacing_m)) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.spacing_m must be finite and > 0");
  }
  if (!(dense.accept_residual_m2 > 0.0)) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.accept_residual_m2 must be > 0");
  }
  if (dense.search_places < 0) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.search_places must be >= 0");
  }
  if (dense.probe_points < 1) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.probe_points must be >= 1");
  }
  if (!(dense.probe_residual_m2 > 0.0)) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.probe_residual_m2 must be > 0");
  }
  FeatureConfig f = features;
  f.max_range_m = config_.max_range_m;
  state_ = std::make_unique<State>(db, f, intensity, config_, voter, workers);
  state_->shot_section = state_->db.find_descriptors(kVerifySection);  // into the copy
  if (state_->shot_section == nullptr) {
    throw PlaceDbError("place database lacks the \"shot\" section", "section table");
  }
  if (state_->vote_db.dims() != descriptor_dims(DescriptorKind::kIshot, f) ||
      state_->shot_section->dims != kShotDims) {
    throw PlaceDbError("place database descriptor dims differ from the feature config",
                       "section table");
  }
  state_->batch.reserve(static_cast<std::size_t>(config_.batch_size));
  state_->prepared.reserve(config_.reserve_scan_points);
}

Localizer::~Localizer() = default;

LocalizeResult Localizer::localize(const Cloud& scan, std::span<const float> intensity_calibrated,
                                   const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool) {
  State& s = *state_;
  LocalizeResult r;
  const int64_t t_start = platform::monotonic_ns();
  s.deadline_ns = 0;
  s.vote_end_ns = 0;
  if (config_.time_budget_ms > 0.0) {
    const double budget_ns = config_.time_budget_ms * 1e6;
    s.deadline_ns = t_start + static_cast<int64_t>(budget_ns);
    s.vote_end_ns = t_start + static_cast<int64_t>(config_.vote_budget_share * budget_ns);
  }
  s.prepare(scan, intensity_calibrated, viewpoint, pool);
  s.scan_shot_ready = false;
  s.tried.clear();
  r.time_ms.prepare = ms_since(t_start);
  s.last_check_ns = platform::monotonic_ns();
  s.longest_step_ns = 0;

  // --- Voting on random batches (Sec. IV-E), verification in posterior order (Sec. IV-F).
  // Decided: the best place is verified; a failure rejects it in the voter (posterior 0, the
  // rest renormalised), so either another place now passes xi and is verified next, or voting
  // resumes on the remaining keypoints. Every keypoint used and undecided: the places by vote
  // score. At most max_candidates verifications per scan.
  const std::size_t n = s.prepared.keypoints.size();
  random_batch_order(n, config_.seed, s.order);  // localizer/voting: seeded, platform-independent
  const std::size_t use =
      config_.max_keypoints > 0 ? std::min(n, static_cast<std::size_t>(config_.max_keypoints)) : n;
  r.keypoints = static_cast<int>(n);
  s.voter.reset();
  r.status = LocalizeStatus::kNoCandidate;
  std::size_t next = 0;  // position in s.order of the next keypoint to describe
  while (r.candidates_tried < config_.max_candidates && !s.expired(r)) {
    // After a rejection at least one more batch: the renormalised posterior of the first batch
    // alone would send the whole verification budget to its runners-up.
    if (r.candidates_tried > 0 && next < use && !s.voting_over()) {
      s.vote_batch(next, use, config_, pool, r);
    }
    const bool decided = s.vote(next, use, config_, pool, r);
    if (r.candidates_tried == 0) r.decided = decided;  // the first decision
    if (r.described == 0) {
      r.status = LocalizeStatus::kNoKeypoints;
      break;
    }
    const int budget = config_.max_candidates - r.candidates_tried;
    s.voter.candidates(decided ? 1 : static_cast<std::size_t>(budget), s.candidates);
    if (s.candidates.empty()) break;
    if (r.candidates_tried == 0) {
      r.place_id = s.db.place_id[s.candidates.front().place];
      r.probability = s.candidates.front().probability;
      s.voter.candidates(LocalizeResult::kTopPlaces, s.top);
      r.top_place_count = static_cast<int>(s.top.size());
      for (std::size_t i = 0; i < s.top.size(); ++i) {
        r.top_places[i] = {s.db.place_id[s.top[i].place], s.top[i].probability};
      }
    }
    bool below_min = false;
    for (const PlaceScore& candidate : s.candidates) {
      if (candidate.probability < config_.min_probability) {
        below_min = true;
        break;
      }
      if (s.expired(r)) break;
      if (s.verify(candidate, config_, pool, r, config_.probe_first)) {
        if (s.has_rival(candidate, config_, pool, r)) {
          r.success = false;  // no pose rather than one of two (or than an unchecked one)
          r.status =
              r.budget_exhausted ? LocalizeStatus::kBudgetExhausted : LocalizeStatus::kAmbiguous;
          r.T_map_base = Eigen::Isometry3d::Identity();
        }
        r.time_ms.total = ms_since(t_start);
        return r;
      }
      s.voter.reject(candidate.place);
    }
    // Undecided = every keypoint used (or voting's share of the budget), score order tried.
    if (!decided || below_min) break;
  }
  if (r.candidates_tried > 0) r.status = LocalizeStatus::kNotVerified;
  if (!r.success) s.fall_back(config_, pool, r);
  if (!r.success && r.budget_exhausted) r.status = LocalizeStatus::kBudgetExhausted;
  r.time_ms.total = ms_since(t_start);
  return r;
}

const PreparedCloud& Localizer::prepare_scan(const Cloud& scan,
                                             std::span<const float> intensity_calibrated,
                                             const Eigen::Vector3f& viewpoint,
                                             platform::WorkerPool& pool) {
  state_->prepare(scan, intensity_calibrated, viewpoint, pool);
  state_->scan_shot_ready = false;
  state_->tried.clear();
  return state_->prepared;
}

bool Localizer::verify_candidates(std::span<const PlaceScore> candidates,
                                  platform::WorkerPool& pool, LocalizeResult& r) {
  if (state_->prepared.search == nullptr) {
    throw std::logic_error("Localizer::verify_candidates: call prepare_scan() first");
  }
  for (const PlaceScore& candidate : candidates) {
    if (candidate.place >= state_->db.place_count()) {
      throw std::out_of_range("Localizer::verify_candidates: place index " +
                              std::to_string(candidate.place) + " beyond the database");
    }
  }
  for (const PlaceScore& candidate : candidates) {
    if (state_->verify(candidate, config_, pool, r, config_.probe_first)) return true;
  }
  return false;
}

void Localizer::vote_all(const Cloud& scan, std::span<const float> intensity_calibrated,
                         const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool,
                         std::vector<PlaceVote>& out) {
  State& s = *state_;
  s.prepare(scan, intensity_calibrated, viewpoint, pool);
  const std::size_t n = s.prepared.keypoints.size();
  s.order.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.order[i] = static_cast<uint32_t>(i);
  out.clear();
  const auto batch = static_cast<std::size_t>(std::max(config_.batch_size, 256));
  for (std::size_t begin = 0; begin < n; begin += batch) {
    s.describe_batch(begin, std::min(n, begin + batch), pool);
    s.matcher.match(s.vote_db, s.batch_block, pool, s.matches);
    s.collect_votes();
    out.insert(out.end(), s.votes.begin(), s.votes.end());
  }
}

}  // namespace ishot::localizer
