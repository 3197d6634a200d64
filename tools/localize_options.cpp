#include "tools/localize_options.hpp"

#include <map>
#include <string>

#include <CLI/CLI.hpp>

namespace ishot::tools {

namespace {

// The knobs' ranges (workflow::knobs) as CLI11 checks; integer ones stay integer in --help.
CLI::Range range(const workflow::KnobRange& r) { return CLI::Range(r.min, r.max); }
CLI::Range int_range(const workflow::KnobRange& r) {
  return CLI::Range(static_cast<int>(r.min), static_cast<int>(r.max));
}

}  // namespace

void add_localize_options(CLI::App& cmd, LocalizeOptions& o) {
  cmd.add_option("--xi", o.xi,
                 "Voting stops once a place's posterior exceeds this (paper: 0.15; with --model)")
      ->check(range(workflow::knobs::kXi))
      ->capture_default_str();
  cmd.add_option("--max-candidates", o.config.max_candidates,
                 "Verifications per scan, at most (places that fail are ruled out)")
      ->check(int_range(workflow::knobs::kMaxCandidates))
      ->capture_default_str();
  cmd.add_option("--correspondences", o.config.correspondences.neighbors,
                 "Verification: SHOT candidates per scan keypoint in the place (k)")
      ->check(CLI::Range(1, localizer::kMaxCorrespondenceNeighbors))
      ->capture_default_str();
  cmd.add_option("--consensus-m", o.config.grouping.consensus_resolution_m,
                 "Verification: pairwise-distance tolerance of consistent correspondences [m]")
      ->check(CLI::Range(0.05, 20.0))
      ->capture_default_str();
  cmd.add_option("--inlier-m", o.config.grouping.inlier_distance_m,
                 "Verification: keypoint residual of a grouping inlier [m]")
      ->check(CLI::Range(0.05, 20.0))
      ->capture_default_str();
  cmd.add_option("--max-free-space-violation", o.config.max_free_space_violation,
                 "Acceptance: refuse a pose when more than this share of the place's points in "
                 "the scan's view lie where the scan looked through (1 = no test)")
      ->check(range(workflow::knobs::kMaxFreeSpaceViolation))
      ->capture_default_str();
  cmd.add_option("--min-constraint", o.config.min_weakest_constraint,
                 "Acceptance: refuse a pose whose ICP inliers constrain its weakest direction "
                 "less than this (share of full constraint, 0..1/3; 0 = no test)")
      ->check(range(workflow::knobs::kMinWeakestConstraint))
      ->capture_default_str();
  cmd.add_option("--max-slack", o.config.max_slack,
                 "Acceptance: refuse a pose whose ICP residual, in units of the map's fit level, "
                 "over its weakest constraint exceeds this (a loose fit held weakly; maps "
                 "without a fit level: no test; 0 = no test)")
      ->check(range(workflow::knobs::kMaxSlack))
      ->capture_default_str();
  cmd.add_option("--time-budget-ms", o.config.time_budget_ms,
                 "Wall-clock budget of one scan's localization [ms]: on expiry the pose accepted "
                 "so far, else status \"budget exhausted\" (never a pose that failed a gate); "
                 "0 = unbounded (as for reproducible poses)")
      ->check(range(workflow::knobs::kTimeBudgetMs))
      ->capture_default_str();
  cmd.add_option("--competitors", o.config.uniqueness.competitors,
                 "Uniqueness: after a pose is accepted, this many more places over 10 m away "
                 "are verified too (the voter's next best; for a pose of the dense fallback or "
                 "search, the next places it goes through, the same way); one that accepts the "
                 "scan more than 3 m / 15 deg away makes it ambiguous (refused); 0 = no test")
      ->check(int_range(workflow::knobs::kCompetitors))
      ->capture_default_str();
  cmd.add_flag("--search-every-scan,!--no-search-every-scan", o.config.search_every_scan,
               "Give every scan that fails its verifications the correlative search (yaw x +-12 m "
               "around each verified place, both sides levelled by their ground); default on");
  cmd.add_flag(
      "--rest-of-map,!--no-rest-of-map", o.config.dense_fallback.rest_of_map,
      "A scan that fails its verifications, dense fallback and search goes on to every place "
      "it has not verified, in the voter's order: each verified, densely verified (under 60 "
      "keypoints) and searched in turn; default on");
  cmd.add_option("--search-residual-m2", o.config.search_accept_residual_m2,
                 "ICP residual gate of that search's poses [m^2] (tightened by "
                 "--search-fit-ratio)")
      ->check(range(workflow::knobs::kSearchResidualM2))
      ->capture_default_str();
  cmd.add_option("--search-fit-ratio", o.config.search_accept_fit_ratio,
                 "That gate at most this times the map's own fit level (build-map stores how "
                 "well its places fit each other, m^2); 0 = --search-residual-m2 alone")
      ->check(range(workflow::knobs::kSearchFitRatio))
      ->capture_default_str();
  static const std::map<std::string, localizer::GroupingOrder> kOrders{
      {"descriptor", localizer::GroupingOrder::kDescriptorDistance},
      {"consistency", localizer::GroupingOrder::kConsistency}};
  cmd.add_option("--grouping-order", o.config.grouping.order,
                 "Verification: seeds by descriptor distance (the paper's) or by consistency "
                 "degree (a greedy maximum clique)")
      ->transform(CLI::CheckedTransformer(kOrders, CLI::ignore_case));
}

}  // namespace ishot::tools
