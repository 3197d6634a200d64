#pragma once
// Global localization of one static scan against the place database (paper Sec. IV, Fig. 2):
//  1. prepare the scan like a place (range cut, 0.4 m voxels, normals, ISS-BR);
//  2. keypoints in a random order (seeded: same scan + seed = same order), in batches of
//     batch_size (16, Sec. V-C): ISHOT(-C) for that batch only, 2-NN against the database's
//     voting rows (eq. 4), the votes {place, tau} into the PlaceVoter, until it is decided or all
//     keypoints are used (Sec. IV-E);
//  3. once decided, the best place is verified: SHOT correspondences scan vs that place,
//     geometric consistency grouping (Sec. IV-F), point-to-plane ICP of the scan voxels against
//     the place voxels from the grouping's transform; accepted ICP = the answer. A failed place
//     is rejected in the voter (posterior 0, the rest renormalised) and voting goes on: another
//     place above xi is verified next, else the remaining keypoints are voted. With every
//     keypoint used and no decision, the places are verified by vote score. At most
//     max_candidates verifications per scan. A keypoint-poor scan that fails gets the dense
//     fallback (DenseFallbackConfig); any scan that still fails, the correlative search over
//     the places it verified (search_every_scan). Every accepted pose passes the free-space
//     test (max_free_space_violation).
// Frames: the scan is in its base frame; T_map_base maps it into the map (world) frame.
// The database view and the voter must outlive the Localizer. Thread-safety: one localize() at
// a time. Allocation: the scratch (prepared scan, batch blocks, matches, correspondences, the
// target cloud and its index, ICP) is kept across calls, so a repeated call allocates only in
// prepare_cloud's neighbour index and where a scan is larger than any before (measured in
// docs/localization.md). Deterministic: results do not depend on pool.size().
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/extract.hpp"
#include "localizer/localize/localize_result.hpp"
#include "localizer/localize/localizer_config.hpp"
#include "localizer/localize/place_voter.hpp"
#include "localizer/place_db/place_db.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

// keypoint_count of every place (the voters' density normalisation).
[[nodiscard]] std::vector<uint64_t> keypoints_per_place(const PlaceDbView& db);

// Place `place`'s stored voxels and normals (world frame; a zero normal = invalid) as the ICP
// target that verification aligns against. Allocates only while the outputs grow.
void load_icp_target(const PlaceDbView& db, std::size_t place, Cloud& target, Normals& normals);

class Localizer {
 public:
  // Matches against db's voting section in place (a view: no copy of the rows; 4 bytes of norm
  // and 8 of entry per row; the database it views must outlive the localizer, the view itself
  // need not) and makes the per-worker scratch for up to `workers`. `features`: the map's
  // (feature_config_from_db).
  // Throws std::invalid_argument / PlaceDbError on a database without the needed sections.
  Localizer(const PlaceDbView& db, const FeatureConfig& features, IntensityChannel intensity,
            const LocalizerConfig& config, PlaceVoter& voter, int workers);
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  // `scan.intensity` raw; `intensity_calibrated` parallel (needed when the map is ISHOT-C);
  // viewpoint = sensor origin in the base frame. Throws std::invalid_argument on bad input.
  [[nodiscard]] LocalizeResult localize(const Cloud& scan,
                                        std::span<const float> intensity_calibrated,
                                        const Eigen::Vector3f& viewpoint,
                                        platform::WorkerPool& pool);

  // Training (ishot fit-model): every keypoint of the scan described and matched, no voter,
  // no verification. out = one vote per ok descriptor, in keypoint order.
  void vote_all(const Cloud& scan, std::span<const float> intensity_calibrated,
                const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool,
                std::vector<PlaceVote>& out);

  // For pipelines that choose candidates otherwise (localizer/baselines): the scan prepared as
  // localize() prepares it (valid until the next call on this object) ...
  const PreparedCloud& prepare_scan(const Cloud& scan, std::span<const float> intensity_calibrated,
                                    const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool);
  // ... then `candidates` verified in order exactly as localize() verifies a voter's candidate,
  // until one is accepted (true; r holds its pose). Adds to r's candidates_tried, verify and icp
  // times; sets the ICP fields of the last tried. Needs a prepare_scan() first.
  [[nodiscard]] bool verify_candidates(std::span<const PlaceScore> candidates,
                                       platform::WorkerPool& pool, LocalizeResult& r);

  [[nodiscard]] const LocalizerConfig& config() const noexcept { return config_; }

 private:
  struct State;
  LocalizerConfig config_;
  std::unique_ptr<State> state_;
};

}  // namespace ishot::localizer
