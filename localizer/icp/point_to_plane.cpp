#include "localizer/icp/point_to_plane.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>

namespace ishot::localizer {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// Sums over one fixed chunk of source points. Chunks are cut by index, never by worker, and are
// reduced in chunk order: the floating-point sums (and so the pose) do not depend on the pool.
struct PointToPlaneIcp::Partial {
  Matrix6d H;              // sum w J^T J, J in scaled coordinates (see solve_step)
  Vector6d g;              // sum w J^T r
  double weight_sum;       // sum w
  double residual_sum_m2;  // sum r^2 over inliers, unweighted
  double fitness_sum_m2;   // sum of squared NN distances, finite source points, no gate
  std::size_t inliers;
  std::size_t finite;  // source points with finite coordinates (the fitness denominator)

  void clear() noexcept {
    H.setZero();
    g.setZero();
    weight_sum = residual_sum_m2 = fitness_sum_m2 = 0.0;
    inliers = finite = 0;
  }
  void add(const Partial& o) noexcept {
    H += o.H;
    g += o.g;
    weight_sum += o.weight_sum;
    residual_sum_m2 += o.residual_sum_m2;
    fitness_sum_m2 += o.fitness_sum_m2;
    inliers += o.inliers;
    finite += o.finite;
  }
};

namespace {

// Points per chunk: large enough that the 6x6 partials are cheap to reduce, small enough that two
// workers balance on a few thousand points.
constexpr std::size_t kChunkPoints = 256;
// The final evaluation's nearest neighbour, however far (fitness_m2 counts every point).
constexpr float kNoBound = std::numeric_limits<float>::infinity();

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("IcpConfig: " + what);
}

void validate(const IcpConfig& c) {
  require(c.max_iterations >= 1, "max_iterations must be >= 1");
  require(c.max_iteration_points >= 0, "max_iteration_points must be >= 0 (0 = every point)");
  require(std::isfinite(c.max_correspondence_m) && c.max_correspondence_m > 0.0f,
          "max_correspondence_m must be > 0");
  require(std::isfinite(c.initial_correspondence_m) &&
              c.initial_correspondence_m >= c.max_correspondence_m,
          "initial_correspondence_m must be >= max_correspondence_m");
  require(c.gate_decay > 0.0f && c.gate_decay <= 1.0f, "gate_decay must be in (0, 1]");
  require(c.convergence_translation_m >= 0.0 && c.convergence_rotation_rad >= 0.0,
          "convergence thresholds must be >= 0");
  require(c.min_correspondences >= 6, "min_correspondences must be >= 6 (six unknowns)");
  require(std::isfinite(c.robust_kernel_m) && c.robust_kernel_m > 0.0f,
          "robust_kernel_m must be > 0");
  require(c.degeneracy_ratio >= 0.0 && c.degeneracy_ratio < 1.0,
          "degeneracy_ratio must be in [0, 1)");
  require(c.accept_residual_m2 >= 0.0, "accept_residual_m2 must be >= 0");
  require(c.accept_fitness_m2 >= 0.0, "accept_fitness_m2 must be >= 0");
  require(c.accept_inlier_ratio >= 0.0 && c.accept_inlier_ratio <= 1.0,
          "accept_inlier_ratio must be in [0, 1]");
}

// One Gauss-Newton step from the summed normal equations, in the scaled coordinates
// x = (L * omega, v): a rotation omega about the source centroid and a translation v, L the rms
// radius of the source, so that both blocks are in metres and one eigenvalue threshold fits both.
// Directions whose eigenvalue is below ratio * (sum of weights) -- the share of "full" constraint
// a direction gets when all normals are parallel to it is 1 -- are not moved (the solution is
// projected onto the well-constrained subspace; Zhang, Kaess and Singh, ICRA 2016, "On
// degeneracy of optimization-based state estimation problems").
Vector6d solve_step(const Matrix6d& H, const Vector6d& g, double weight_sum, double ratio,
                    int& degenerate_dofs) noexcept {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(H);
  const double floor = ratio * weight_sum;
  Vector6d x = Vector6d::Zero();
  degenerate_dofs = 0;
  for (int i = 0; i < 6; ++i) {
    const double lambda = eig.eigenvalues()(i);
    if (!(lambda > floor) || lambda <= 0.0) {
      ++degenerate_dofs;
      continue;
    }
    const auto v = eig.eigenvectors().col(i);
    x -= v * (v.dot(g) / lambda);
  }
  return x;
}

}  // namespace

PointToPlaneIcp::PointToPlaneIcp(const IcpConfig& config) : config_(config) { validate(config_); }
PointToPlaneIcp::~PointToPlaneIcp() = default;
PointToPlaneIcp::PointToPlaneIcp(PointToPlaneIcp&&) noexcept = default;
PointToPlaneIcp& PointToPlaneIcp::operator=(PointToPlaneIcp&&) noexcept = default;

IcpResult PointToPlaneIcp::align(const Cloud& source, const Cloud& target,
                                 const Normals& target_normals, const NeighborSearch& target_search,
                                 const Eigen::Isometry3d& initial_T_target_source,
                                 platform::WorkerPool& pool) {
  if (&target_search.cloud() != &target) {
    throw std::invalid_argument("PointToPlaneIcp::align: target_search does not index target");
  }
  if (target_normals.size() != target.size() || target_normals.valid.size() != target.size()) {
    throw std::invalid_argument("PointToPlaneIcp::align: target_normals has " +
                                std::to_string(target_normals.size()) + " entries, target " +
                                std::to_string(target.size()) + " points");
  }
  const std::size_t n = source.size();
  if (source.y.size() != n || source.z.size() != n) {
    throw std::invalid_argument("PointToPlaneIcp::align: source x/y/z arrays of unequal length");
  }

  IcpResult result;
  result.T_target_source = initial_T_target_source;
  if (n == 0 || target.empty()) return result;  // kTooFewCorrespondences, all zero

  // Scratch: grows to the largest source / pool seen, then is reused (no allocation per call).
  const std::size_t chunks = (n + kChunkPoints - 1) / kChunkPoints;
  if (partials_.size() < chunks) partials_.resize(chunks);

  // Source centroid and rms radius (sequential: deterministic). The increment is a rotation about
  // the transformed centroid, which decouples rotation from translation in H even when the
  // clouds sit far from the frame origin (map coordinates).
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::size_t finite_count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(source.x[i], source.y[i], source.z[i]);
    if (!p.allFinite()) continue;
    centroid += p;
    ++finite_count;
  }
  if (finite_count == 0) return result;
  centroid /= static_cast<double>(finite_count);
  double radius2_sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(source.x[i], source.y[i], source.z[i]);
    if (p.allFinite()) radius2_sum += (p - centroid).squaredNorm();
  }
  // Floor at 1 m so a tiny or single-point source does not blow up the rotation scale.
  const double scale_m = std::max(1.0, std::sqrt(radius2_sum / static_cast<double>(finite_count)));

  const std::size_t min_inliers = static_cast<std::size_t>(config_.min_correspondences);

  // Correspondences and sums at pose T with gate `gate_m`; kernel scale `kernel_m`.
  Partial total;
  // Iterations match every stride-th source point (at most max_iteration_points of them): the
  // step needs a few thousand well-spread planes, not all of them. The final evaluation and the
  // acceptance use every point.
  const std::size_t stride =
      config_.max_iteration_points > 0
          ? std::max<std::size_t>(1,
                                  (n + static_cast<std::size_t>(config_.max_iteration_points) - 1) /
                                      static_cast<std::size_t>(config_.max_iteration_points))
          : 1;
  // `fitness`: the nearest neighbour of every point, however far, for fitness_m2 (the final
  // evaluation); otherwise only within the gate, which spares the tree walk of the outliers
  // and finds the same inliers.
  const auto evaluate = [&](const Eigen::Isometry3d& T, float gate_m, double kernel_m,
                            std::size_t step, bool fitness) {
    const Eigen::Matrix3d R = T.linear();
    const Eigen::Vector3d t = T.translation();
    const Eigen::Vector3d c = T * centroid;
    const float gate2 = gate_m * gate_m;
    const double kernel2 = kernel_m * kernel_m;
    const double inv_scale = 1.0 / scale_m;
    pool.parallel_for(chunks, 1, [&](std::size_t begin, std::size_t end, int /*worker*/) {
      for (std::size_t chunk = begin; chunk < end; ++chunk) {
        Partial& part = partials_[chunk];
        part.clear();
        const std::size_t last = std::min(n, (chunk + 1) * kChunkPoints);
        const std::size_t first = (chunk * kChunkPoints + step - 1) / step * step;
        for (std::size_t i = first; i < last; i += step) {
          const Eigen::Vector3d p = R * Eigen::Vector3d(source.x[i], source.y[i], source.z[i]) + t;
          if (!p.allFinite()) continue;
          ++part.finite;
          Neighbor hit;
          if (!target_search.nearest_within(p.cast<float>(), fitness ? kNoBound : gate2, hit)) {
            continue;  // outlier: nothing within the gate
          }
          if (fitness) {
            part.fitness_sum_m2 += static_cast<double>(hit.dist2_m2);
            if (hit.dist2_m2 > gate2) continue;
          }
          const uint32_t j = hit.index;
          if (target_normals.valid[j] == 0) continue;  // no plane to project on
          const Eigen::Vector3d q(target.x[j], target.y[j], target.z[j]);
          const Eigen::Vector3d nrm(target_normals.nx[j], target_normals.ny[j],
                                    target_normals.nz[j]);
          const double r = nrm.dot(p - q);
          // d r / d(L omega) = ((p - c) x n) / L,  d r / d v = n  (left increment about c).
          Vector6d J;
          J.head<3>() = (p - c).cross(nrm) * inv_scale;
          J.tail<3>() = nrm;
          // Geman-McClure weight (normalised to 1 at r = 0): IRLS for rho = r^2 / (c^2 + r^2).
          const double d = kernel2 + r * r;
          const double w = kernel2 * kernel2 / (d * d);
          part.H.selfadjointView<Eigen::Upper>().rankUpdate(J, w);
          part.g += (w * r) * J;
          part.weight_sum += w;
          part.residual_sum_m2 += r * r;
          ++part.inliers;
        }
      }
    });
    total.clear();
    for (std::size_t chunk = 0; chunk < chunks; ++chunk) total.add(partials_[chunk]);
    total.H.triangularView<Eigen::StrictlyLower>() = total.H.transpose();
  };

  Eigen::Isometry3d T = initial_T_target_source;
  float gate_m = config_.initial_correspondence_m;
  IcpStatus status = IcpStatus::kMaxIterations;
  for (int it = 0; it < config_.max_iterations; ++it) {
    // The kernel shrinks with the gate: wide while the pose is far off, tight at the end.
    const double kernel_m = static_cast<double>(config_.robust_kernel_m) *
                            static_cast<double>(gate_m / config_.max_correspondence_m);
    evaluate(T, gate_m, kernel_m, stride, false);
    if (total.inliers < min_inliers) {
      status = IcpStatus::kTooFewCorrespondences;
      break;
    }
    const Vector6d x = solve_step(total.H, total.g, total.weight_sum, config_.degeneracy_ratio,
                                  result.degenerate_dofs);
    const Eigen::Vector3d omega = x.head<3>() / scale_m;
    const Eigen::Vector3d v = x.tail<3>();
    const double angle = omega.norm();
    const Eigen::Vector3d c = T * centroid;
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    if (angle > 0.0) step.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
    step.translation() = c + v - step.linear() * c;  // p -> R (p - c) + c + v
    T = step * T;
    // Keep R orthonormal over many steps.
    T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
    result.iterations = it + 1;
    const bool fine = gate_m <= config_.max_correspondence_m;
    if (fine && v.norm() < config_.convergence_translation_m &&
        angle < config_.convergence_rotation_rad) {
      status = IcpStatus::kConverged;
      break;
    }
    gate_m = std::max(config_.max_correspondence_m, gate_m * config_.gate_decay);
  }

  // Report at the returned pose with the fine gate, so residual and inliers describe it exactly.
  evaluate(T, config_.max_correspondence_m, static_cast<double>(config_.robust_kernel_m), 1, true);
  if (total.inliers < min_inliers) status = IcpStatus::kTooFewCorrespondences;
  result.T_target_source = T;
  result.status = status;
  result.converged = status == IcpStatus::kConverged;
  result.correspondences = total.inliers;
  result.residual_sum_m2 = total.residual_sum_m2;
  result.residual_m2 =
      total.inliers > 0 ? total.residual_sum_m2 / static_cast<double>(total.inliers) : 0.0;
  result.fitness_m2 =
      total.finite > 0 ? total.fitness_sum_m2 / static_cast<double>(total.finite) : 0.0;
  result.inlier_ratio = static_cast<double>(total.inliers) / static_cast<double>(n);
  if (total.weight_sum > 0.0) {
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(total.H, Eigen::EigenvaluesOnly);
    result.weakest_constraint = std::max(0.0, eig.eigenvalues()(0) / total.weight_sum);
  }
  result.accepted = result.converged && result.residual_m2 <= config_.accept_residual_m2 &&
                    result.inlier_ratio >= config_.accept_inlier_ratio &&
                    result.fitness_m2 <= config_.accept_fitness_m2;
  return result;
}

}  // namespace ishot::localizer
