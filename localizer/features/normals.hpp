#pragma once
// Surface normals by PCA of a radius neighbourhood: the eigenvector of the smallest eigenvalue of
// the neighbourhood's covariance (about its mean), flipped to face `viewpoint`; curvature =
// lambda0 / (lambda0 + lambda1 + lambda2) (Pauly et al. 2002 "surface variation", PCL's
// curvature). The neighbourhood includes the point itself.
//
// radius_m = 1.0 m on the paper's 0.4 m voxels: about 20 voxels of a plane (pi * 1^2 / 0.4^2),
// enough for a stable fit, and small beside ISS's 2.4 m salient radius so edges stay sharp.
// valid = 0 (normal and curvature 0) when the neighbourhood has fewer than min_neighbors points
// or is degenerate: all points coincident, or collinear (lambda1 <= 1e-4 * lambda2), where the
// plane is not defined. Differences from PCL's NormalEstimation: PCL marks NaN below 3 points
// only and keeps collinear fits; its flip test is the same (dot(viewpoint - p, n) < 0 -> flip).
//
// Parallel over points on the caller's pool; each point's result depends on that point only, so
// the output is identical for any pool size. Allocates `out` (resize) and one neighbour vector per
// worker per call. `search` must index `cloud`. Throws std::invalid_argument on a bad config.
#include <Eigen/Core>

#include "localizer/features/cloud.hpp"
#include "localizer/features/neighbors.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

struct NormalConfig {
  float radius_m = 1.0f;  // neighbourhood radius (see above)
  int min_neighbors = 5;  // points within radius_m, the query included (>= 3)
};

// Normals flipped towards `viewpoint` (same frame as the cloud).
void estimate_normals(const Cloud& cloud, const NeighborSearch& search,
                      const Eigen::Vector3f& viewpoint, const NormalConfig& config,
                      platform::WorkerPool& pool, Normals& out);

}  // namespace ishot::localizer
