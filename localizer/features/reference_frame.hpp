#pragma once
// The SHOT local reference frame (Tombari, Salti, Di Stefano, ECCV 2010, Sec. 4), shared by SHOT,
// ISHOT and USC. Axes come from the covariance of the support points about the keypoint itself
// (not their centroid), each weighted by (R - d_i) (paper eq. 5); x and z are the eigenvectors of
// the largest and smallest eigenvalue, each oriented towards the majority of the support vectors
// (paper Sec. 4.2), and y = z x x. All in the cloud's frame, metres. Thread-safe (pure functions);
// the span overload allocates nothing and is safe in hot loops.
#include <span>

#include <Eigen/Core>

#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"
#include "localizer/features/neighbors.hpp"

namespace ishot::localizer {

struct ReferenceFrameConfig {
  float radius_m = 7.0f;  // support radius R; a point's weight is max(R - d, 0)
  // Fewer support points (the keypoint itself counts, as in PCL) -> kTooFewNeighbors.
  int min_neighbors = 5;
  // The frame is not unique when (l1 - l2) or (l2 - l3) is below min_eigen_gap * l1
  // (l1 >= l2 >= l3 the covariance eigenvalues): x or z could turn freely -> kDegenerateFrame.
  float min_eigen_gap = 1e-3f;
};

struct ReferenceFrame {
  Eigen::Matrix3f axes =
      Eigen::Matrix3f::Identity();  // rows: unit x, y, z (local = axes * (p - o))
  Eigen::Vector3f eigenvalues = Eigen::Vector3f::Zero();  // l1 >= l2 >= l3 of the covariance, m^2
};

// Frame at `origin` from `support` (neighbours of origin within config.radius_m, any order).
// Sign rule: x (and z) points to the side with more support vectors of strictly positive
// projection (zeros, e.g. the keypoint, do not vote; PCL counts them as positive). An exact tie is
// broken by the sign of sum (R - d_i) (p_i - o).x; if that is exactly zero too the set is
// mirror-symmetric and the status is kDegenerateFrame. `out` is written only when kOk.
[[nodiscard]] FeatureStatus compute_reference_frame(const Cloud& cloud,
                                                    const Eigen::Vector3f& origin,
                                                    std::span<const Neighbor> support,
                                                    const ReferenceFrameConfig& config,
                                                    ReferenceFrame& out) noexcept;

// Convenience for tools and tests: searches the support itself (allocates).
[[nodiscard]] FeatureStatus compute_reference_frame(const NeighborSearch& search,
                                                    const Eigen::Vector3f& origin,
                                                    const ReferenceFrameConfig& config,
                                                    ReferenceFrame& out);

}  // namespace ishot::localizer
