#pragma once
// Geometric consistency grouping (Chen & Bhanu 2007; PCL's GeometricConsistencyGrouping is the
// paper's module, Sec. IV-F / V-C) and the rigid transform of the best cluster. Greedy consensus
// from seeds taken in descriptor-distance order (or by consistency degree, GroupingOrder): a
// correspondence joins when, with EVERY member, | ||s_i - s_j|| - ||m_i - m_j|| | <
// consensus_resolution_m and no scan or place keypoint is used twice. Each cluster of >=
// min_cluster_size gives hypotheses (a Kabsch fit of the cluster, TRIAD rotations of triples of
// its best members, scored on the cluster); the best is refitted on its inliers among ALL
// correspondences (residual < inlier_distance_m, one-to-one in descriptor order); the winner has
// the most inliers; collinear inliers are rejected. See docs/verification.md.
// Work: O(N^2 / 2) pair tests + O(N log N) + per seed O(N + C N / 64 + H C + R N) for N
// correspondences (at most max_correspondences, the best by distance), cluster size C, H
// hypotheses (1 + sample_members choose 3), R refits.
// Thread-safety: one run() at a time per object. Allocation: scratch sized in the constructor;
// run() allocates only when out.inliers grows. Deterministic: sort ties go to the lower index.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "localizer/verify/correspondences.hpp"

namespace ishot::localizer {

// The order in which seeds are taken and members join a cluster. kDescriptorDistance is the
// paper's (PCL's). kConsistency takes the correspondences consistent with the most others first:
// a greedy maximum-clique search of the consistency graph (as TEASER++ and KISS-Matcher prune
// correspondences), which finds the right cluster when most correspondences are wrong, e.g. with
// k > 1 candidates per scan keypoint or a scan that sees half what the place saw.
enum class GroupingOrder : uint8_t { kDescriptorDistance, kConsistency };

struct GroupingConfig {
  // Pairwise-distance tolerance. The paper's 7 m (V-C) works too but only lets more wrong
  // correspondences into the clusters; 2 x inlier_distance_m is the largest discrepancy two
  // inliers can have, so it loses none. See docs/verification.md.
  float consensus_resolution_m = 1.2f;
  int min_cluster_size = 8;        // paper V-C; also the minimum inlier count
  int max_seeds = 32;              // clusters grown, best descriptor distances first
  int max_correspondences = 2048;  // the best this many are used; sizes the scratch
  float inlier_distance_m = 0.6f;  // residual ||T s - m|| of an inlier: half the ISS NMS radius
  int sample_members = 7;          // triples among a cluster's best this many members
  int refit_iterations = 5;        // inlier refits of the best hypothesis of a cluster
  float min_spread_m = 0.5f;       // inliers' 2nd principal std dev; below: degenerate
  GroupingOrder order = GroupingOrder::kDescriptorDistance;
};

enum class GroupingStatus : uint8_t {
  kFound = 0,
  kTooFewCorrespondences,  // fewer than min_cluster_size correspondences
  kNoConsistentCluster,    // no cluster with min_cluster_size inliers
  kDegenerate,             // clusters were big enough, but their inliers are (near) collinear
};
[[nodiscard]] const char* to_string(GroupingStatus status) noexcept;

struct GroupingResult {
  GroupingStatus status = GroupingStatus::kNoConsistentCluster;
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();  // identity unless found
  std::vector<uint32_t> inliers;  // indices into the correspondence span, ascending
  int cluster_size = 0;           // consensus set of the winning seed
  double rms_m = 0.0;             // inlier residual RMS after the refit
  int clusters_evaluated = 0;     // seeds whose cluster reached min_cluster_size
  int max_inliers = 0;            // most inliers of any cluster, also when not found
  [[nodiscard]] bool found() const noexcept { return status == GroupingStatus::kFound; }
};

class ConsistencyGrouping {
 public:
  // Throws std::invalid_argument naming the field of a bad config.
  explicit ConsistencyGrouping(const GroupingConfig& config);
  ~ConsistencyGrouping();
  ConsistencyGrouping(ConsistencyGrouping&&) noexcept;
  ConsistencyGrouping& operator=(ConsistencyGrouping&&) noexcept;

  // source[c.query] and target[c.target] are the keypoint positions of correspondence c (scan
  // and place frames, m); T_target_source maps scan points into the place's frame. Throws
  // std::out_of_range when a correspondence indexes past its span.
  void run(std::span<const Eigen::Vector3f> source, std::span<const Eigen::Vector3f> target,
           std::span<const Correspondence> correspondences, GroupingResult& out);

  [[nodiscard]] const GroupingConfig& config() const noexcept { return config_; }

 private:
  struct Scratch;
  GroupingConfig config_;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace ishot::localizer
