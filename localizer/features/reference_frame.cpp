#include "localizer/features/reference_frame.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

namespace ishot::localizer {
namespace {

// +1 or -1 for the axis direction chosen by the majority of support vectors (Tombari et al. 2010,
// Sec. 4.2), 0 when the support is mirror-symmetric along the axis (no unique sign). Only strictly
// positive and strictly negative projections vote: a zero (the keypoint itself) has no direction,
// and counting it for one side would make the result depend on the eigen solver's arbitrary sign.
int majority_sign(long positive, long negative, double weighted_sum) noexcept {
  if (positive != negative) return positive > negative ? 1 : -1;
  // Exact tie: PCL looks at the 5 neighbours around the median index, which depends on the search
  // order; the weighted sum of projections is order-free and rotation-invariant.
  if (weighted_sum > 0.0) return 1;
  if (weighted_sum < 0.0) return -1;
  return 0;
}

}  // namespace

FeatureStatus compute_reference_frame(const Cloud& cloud, const Eigen::Vector3f& origin,
                                      std::span<const Neighbor> support,
                                      const ReferenceFrameConfig& config,
                                      ReferenceFrame& out) noexcept {
  if (support.size() < static_cast<std::size_t>(std::max(config.min_neighbors, 1))) {
    return FeatureStatus::kTooFewNeighbors;
  }
  const double radius = config.radius_m;
  // Paper eq. 5: M = sum (R - d_i)(p_i - p)(p_i - p)^T / sum (R - d_i), about the keypoint p.
  // Accumulated in double: the gap test below needs eigenvalues well below float noise.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double weight_sum = 0.0;
  for (const Neighbor& n : support) {
    const double weight = std::max(radius - std::sqrt(static_cast<double>(n.dist2_m2)), 0.0);
    const Eigen::Vector3d v = (cloud.point(n.index) - origin).cast<double>();
    covariance.noalias() += weight * v * v.transpose();
    weight_sum += weight;
  }
  if (!(weight_sum > 0.0)) return FeatureStatus::kDegenerateFrame;
  covariance /= weight_sum;

  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  if (solver.info() != Eigen::Success) return FeatureStatus::kDegenerateFrame;
  const Eigen::Vector3d& ascending = solver.eigenvalues();
  const double l1 = ascending[2];
  const double l2 = ascending[1];
  const double l3 = ascending[0];
  const double min_gap = static_cast<double>(config.min_eigen_gap) * l1;
  if (!(l1 > 0.0) || !(l1 - l2 > min_gap) || !(l2 - l3 > min_gap)) {
    return FeatureStatus::kDegenerateFrame;
  }
  Eigen::Vector3d x_axis = solver.eigenvectors().col(2);
  Eigen::Vector3d z_axis = solver.eigenvectors().col(0);

  long x_plus = 0, x_minus = 0;
  long z_plus = 0, z_minus = 0;
  for (const Neighbor& n : support) {
    const Eigen::Vector3d v = (cloud.point(n.index) - origin).cast<double>();
    const double px = v.dot(x_axis);
    const double pz = v.dot(z_axis);
    x_plus += px > 0.0 ? 1 : 0;
    x_minus += px < 0.0 ? 1 : 0;
    z_plus += pz > 0.0 ? 1 : 0;
    z_minus += pz < 0.0 ? 1 : 0;
  }
  // The weighted sums break exact ties only; a second pass then (its sqrt per point is not paid
  // on the common path).
  double x_weighted = 0.0;
  double z_weighted = 0.0;
  if (x_plus == x_minus || z_plus == z_minus) {
    for (const Neighbor& n : support) {
      const Eigen::Vector3d v = (cloud.point(n.index) - origin).cast<double>();
      const double weight = std::max(radius - std::sqrt(static_cast<double>(n.dist2_m2)), 0.0);
      x_weighted += weight * v.dot(x_axis);
      z_weighted += weight * v.dot(z_axis);
    }
  }
  const int x_sign = majority_sign(x_plus, x_minus, x_weighted);
  const int z_sign = majority_sign(z_plus, z_minus, z_weighted);
  if (x_sign == 0 || z_sign == 0) return FeatureStatus::kDegenerateFrame;
  x_axis *= x_sign;
  z_axis *= z_sign;
  const Eigen::Vector3d y_axis = z_axis.cross(x_axis);  // right-handed: x cross y = z

  out.axes.row(0) = x_axis.cast<float>().transpose();
  out.axes.row(1) = y_axis.cast<float>().transpose();
  out.axes.row(2) = z_axis.cast<float>().transpose();
  out.eigenvalues = Eigen::Vector3d(l1, l2, l3).cast<float>();
  return FeatureStatus::kOk;
}

FeatureStatus compute_reference_frame(const NeighborSearch& search, const Eigen::Vector3f& origin,
                                      const ReferenceFrameConfig& config, ReferenceFrame& out) {
  std::vector<Neighbor> support;
  search.radius(origin, config.radius_m, support);
  return compute_reference_frame(search.cloud(), origin, support, config, out);
}

}  // namespace ishot::localizer
