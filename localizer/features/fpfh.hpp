#pragma once
// FPFH (Rusu et al. 2009, "Fast Point Feature Histograms (FPFH) for 3D registration"), 33 dims.
// SPFH(p): for every neighbour q of p within radius_m (both with valid normals), the Darboux-frame
// pair features of Rusu 2009 Sec. IV with the source s chosen as the point whose normal makes the
// smaller angle with the line s-t (|n_s . d| >= |n_t . d|): u = n_s, v = d x u / |d x u|, w = u x
// v, alpha = v . n_t, phi = u . d, theta = atan2(w . n_t, u . n_t), d = (p_t - p_s) / |p_t - p_s|.
// Each feature in 11 equal bins over its range ([-pi, pi], [-1, 1], [-1, 1]).
// FPFH(p) = SPFH(p) + (1/k) sum_k (1/|p - p_k|) SPFH(p_k) (Rusu 2009 eq. 3), then each 11-bin
// sub-histogram is scaled to sum 100 (percent, as PCL's FPFHSignature33).
// Row layout as PCL's FPFHSignature33: [theta x 11 | alpha x 11 | phi x 11].
// pcl_compatible = true reproduces PCL's FPFHEstimation instead: weights 1 / |p - p_k|^2, no
// SPFH(p) term (PCL skips the query's own row). With all normals valid, the SPFH rows are the same
// in both modes (PCL scales by 100 / (neighbours - 1), we by 100 / valid pairs).
//
// Status per keypoint: kNoNormal (keypoint normal invalid), kTooFewNeighbors (fewer than
// min_neighbors points with valid normals within radius_m, the keypoint included). Such rows are
// zero. Every SPFH needed (the keypoints and their neighbours) is computed once, in parallel,
// into a shared cache; rows are written per keypoint, identical for any pool size. Allocates `out`
// and O(cloud size) scratch per call, nothing per keypoint or point. `search` must index `cloud`.
// Throws std::invalid_argument on a bad config, mismatched inputs or a keypoint out of range.
#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"
#include "localizer/features/neighbors.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

struct FpfhConfig {
  float radius_m = 7.0f;        // paper Sec. IV-B (all descriptors describe the same volume)
  int min_neighbors = 5;        // valid-normal points within radius_m, the keypoint included
  bool pcl_compatible = false;  // PCL's weighting (see above), for cross-checks
};

void compute_fpfh(const Cloud& cloud, const Normals& normals, const NeighborSearch& search,
                  const Keypoints& keypoints, const FpfhConfig& config, platform::WorkerPool& pool,
                  DescriptorBlock& out);

}  // namespace ishot::localizer
