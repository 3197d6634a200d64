#pragma once
// What a scan gets when every verification failed (LocalizerConfig::dense_fallback,
// search_every_scan): the places it verified, in order, verified again with SHOT at one voxel per
// cell of the scan instead of its keypoints (a keypoint-poor scan), and searched by the
// correlative search of the scan's vertical structure around each place's centre, ICP from
// each of its poses (localizer/verify/correlative_search.hpp). In two rounds: the first places
// of each first, then the rest. Then the places that were not verified (DenseFallbackConfig::
// rest_of_map), one at a time: verified, densely verified and searched. A pose that any of these
// accepts is refused when a later place fits the scan elsewhere too (the voting's uniqueness
// test, over the places the fallback goes through).
// Scratch kept across scans; one scan at a time.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/extract.hpp"
#include "localizer/localize/localize_result.hpp"
#include "localizer/localize/localizer_config.hpp"
#include "localizer/localize/place_verifier.hpp"
#include "localizer/localize/scan_budget.hpp"
#include "localizer/place_db/place_db.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

class FallbackSearch {
 public:
  // db (the view object itself, not only the database it views) must outlive this.
  FallbackSearch(const PlaceDbView& db, const FeatureConfig& features,
                 const LocalizerConfig& config);

  // The fallback for `scan` after its verifications through `verifier` failed: sets r's pose
  // (with r.dense_fallback / r.searched) when one is accepted; stops when the budget is spent.
  // `unverified`: the places not verified, in the order to try them (rest_of_map).
  void run(const PreparedCloud& scan, std::span<const PlaceScore> unverified,
           const LocalizerConfig& config, PlaceVerifier& verifier, ScanBudget& budget,
           platform::WorkerPool& pool, LocalizeResult& r);

  // The search's residual gate: LocalizerConfig::search_accept_residual_m2, tightened to
  // search_accept_fit_ratio times the map's stored fit level where that is lower.
  [[nodiscard]] double search_accept_residual_m2() const noexcept {
    return search_accept_residual_m2_;
  }

 private:
  // UniquenessConfig for the pose accepted at verifier.tried()[at] (r's): the places tried after
  // it that may rival it, up to `competitors` of them, given the same fallback step (`fits`,
  // into a copy of r). True when one accepts the scan at a distinct pose, or when the budget
  // runs out before they are checked; r keeps the counts and times of these steps.
  bool has_rival(std::size_t at, const std::vector<PlaceScore>& tried, const UniquenessConfig& u,
                 ScanBudget& budget, LocalizeResult& r,
                 const std::function<bool(const PlaceScore&, LocalizeResult&)>& fits);
  void describe_dense(const PreparedCloud& scan, float spacing_m, platform::WorkerPool& pool);
  void level_for_search(const PreparedCloud& scan);
  bool search_place(const PlaceScore& candidate, const PreparedCloud& scan,
                    const LocalizerConfig& config, const Acceptance& gate, PlaceVerifier& verifier,
                    ScanBudget& budget, platform::WorkerPool& pool, LocalizeResult& r);

  const PlaceDbView& db_;
  FeatureConfig features_;
  std::vector<PlaceScore> order_;  // the places verified, then the unverified ones
  CorrelativeSearch search_;
  double search_accept_residual_m2_;
  // The dense verification: one scan voxel per cell, their SHOT and positions.
  Keypoints dense_points_;
  std::vector<std::pair<uint64_t, uint32_t>> dense_cells_;  // (cell key, voxel index)
  DescriptorBlock dense_shot_;
  std::vector<Eigen::Vector3f> dense_positions_;
  // The search.
  std::vector<SearchPose> search_poses_;
  Cloud level_scan_;  // the scan levelled (level_for_search), empty when level already
  Normals level_normals_;
  Eigen::Isometry3d T_level_base_ = Eigen::Isometry3d::Identity();
  Cloud centre_target_;  // the place in the frame of its centre pose (the search's frame)
  Normals centre_normals_;
};

}  // namespace ishot::localizer
