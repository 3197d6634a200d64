#pragma once
// The verification of one candidate place (paper Sec. IV-F): SHOT correspondences between the
// scan and the place, geometric consistency grouping, then point-to-plane ICP of the scan voxels
// against the place's voxels from the grouping's transform, accepted by a gate (Acceptance) and
// the localizer's pose tests: too weakly constrained or too slack (degenerate), or contradicting
// what the scan saw through (free space). The dense fallback and the correlative search
// (fallback_search.hpp) verify through the same probe and ICP. Scratch kept across scans; one
// scan at a time.
#include <cstddef>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/extract.hpp"
#include "localizer/features/neighbors.hpp"
#include "localizer/localize/localize_result.hpp"
#include "localizer/localize/localizer_config.hpp"
#include "localizer/localize/place_voter.hpp"
#include "localizer/place_db/place_db.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

// When an ICP result is the answer: its residual at most max_residual_m2 and, with `fitness`,
// IcpResult::accepted (the eps_ICP fitness test included); without, converged with enough
// inliers. The dense fallback goes without the fitness test: that counts every scan point beyond
// the place's coverage (pole 5's true pose: 7.8 m^2 > 7 at a residual of 0.0003 m^2 and 95 %
// inliers), and the fallback's residual gate is four times the tighter test.
struct Acceptance {
  double max_residual_m2;
  bool fitness;
  // > 0: a probe ICP (DenseFallbackConfig::probe, on the probe source) from the grouping's
  // transform first, and no full ICP when its residual is above this (a cheap rejection).
  double probe_first_m2 = 0.0;
};

// A probe's 12 sparse iterations end no lower than the full ICP from the same start would: a
// probe gate under an acceptance gate drops poses that gate would take (BALM's off-route true
// poses probe at 0.017-0.033 m^2, their full ICP ends at 0.014-0.018), so probes pass at the
// looser of the two.
[[nodiscard]] double probe_gate(const LocalizerConfig& config, double accept_residual_m2);
// The dense fallback's acceptance: its residual gate, no fitness test, probe first as configured.
[[nodiscard]] Acceptance fallback_gate(const LocalizerConfig& config);

class PlaceVerifier {
 public:
  // `shot` is db's verification section; both (the view object itself, not only the database
  // it views) must outlive this.
  PlaceVerifier(const PlaceDbView& db, const DescriptorSectionView& shot,
                const FeatureConfig& features, const LocalizerConfig& config);

  // A new scan (kept by reference until the next) seen from `viewpoint`: nothing tried yet.
  void set_scan(const PreparedCloud& scan, const Eigen::Vector3f& viewpoint);

  // SHOT of the scan's keypoints (made at the first call of a scan) against the place's, the
  // grouping and ICP (probe first when asked) with config.icp's gate. True, with r's pose, when
  // accepted; r's ICP fields and refusals tell why not.
  bool verify(const PlaceScore& candidate, const LocalizerConfig& config,
              platform::WorkerPool& pool, LocalizeResult& r, bool probe_first);
  // The same with other scan rows: `scan_rows` at `scan_points`; from_place: each place row
  // takes its nearest scan row (else each scan row its nearest place row).
  bool verify_against(const PlaceScore& candidate, const DescriptorBlock& scan_rows,
                      std::span<const Eigen::Vector3f> scan_points, bool from_place,
                      const Acceptance& gate, const LocalizerConfig& config,
                      platform::WorkerPool& pool, LocalizeResult& r);

  // The place's voxels and normals as the ICP target (target(), target_normals()).
  void load_target(std::size_t place);
  // The probe ICP against the loaded target from `start`: false, counted in r.refused.probe,
  // when it ends above gate_m2; `end` gets its pose.
  bool probe(const Eigen::Isometry3d& start, const NeighborSearch& target_search, double gate_m2,
             platform::WorkerPool& pool, LocalizeResult& r, Eigen::Isometry3d* end = nullptr);
  // ICP of the scan voxels against the loaded target from `initial`; the answer (r's pose,
  // place and probability) when `gate` and the pose tests accept it.
  bool align(const PlaceScore& candidate, const Eigen::Isometry3d& initial,
             const NeighborSearch& target_search, const Acceptance& gate,
             platform::WorkerPool& pool, LocalizeResult& r);

  [[nodiscard]] const Cloud& target() const noexcept { return target_; }
  [[nodiscard]] const Normals& target_normals() const noexcept { return target_normals_; }
  // The places verified for this scan, in order (the fallback verifies them again).
  [[nodiscard]] const std::vector<PlaceScore>& tried() const noexcept { return tried_; }

 private:
  void load_place_shot(std::size_t place);
  bool refine(const PlaceScore& candidate, const Acceptance& gate, platform::WorkerPool& pool,
              LocalizeResult& r);
  void subsample_probe_source(std::size_t max_points);

  const PlaceDbView& db_;
  const DescriptorSectionView& shot_section_;
  FeatureConfig features_;
  ConsistencyGrouping grouping_;
  PointToPlaneIcp icp_;
  PointToPlaneIcp probe_icp_;
  std::size_t probe_points_;  // DenseFallbackConfig::probe_points
  FreeSpaceCheck free_space_;
  double max_free_space_violation_;
  double max_free_space_per_level_;  // max_loose_free_space times the map's fit level; 0 = none
  double min_weakest_constraint_;
  double max_residual_per_constraint_m2_;  // max_slack times the map's fit level; 0 = no test

  const PreparedCloud* scan_ = nullptr;
  Eigen::Vector3f scan_viewpoint_ = Eigen::Vector3f::Zero();
  DescriptorBlock scan_shot_, place_shot_;
  std::vector<Eigen::Vector3f> scan_positions_, place_positions_;
  bool scan_shot_ready_ = false;  // scan_shot_ / scan_positions_ hold this scan's SHOT
  std::vector<Correspondence> correspondences_;
  GroupingResult group_;
  Cloud probe_source_;  // every k-th scan voxel, at most probe_points_
  Cloud target_;
  Normals target_normals_;
  bool free_space_ready_ = false;  // free_space_ holds this scan's range image
  std::vector<PlaceScore> tried_;
};

}  // namespace ishot::localizer
