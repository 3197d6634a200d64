#pragma once
// Point-to-plane ICP (Chen and Medioni 1992; paper Sec. IV-F: fine registration of the scan's
// voxel cloud against the candidate place, accepted below an error threshold). Gauss-Newton on
// SE(3) with the 6x6 normal equations, the increment taken about the source centroid
// (conditioning), Geman-McClure weights, a correspondence gate that shrinks from coarse to fine,
// and directions the geometry does not constrain (a single plane, a corridor) left untouched and
// counted.
//
// Frames: source points are in the source frame, target points/normals in the target frame; the
// result T_target_source maps source points into the target frame. residual_m2 is the MEAN
// squared point-to-plane distance of the inliers at the returned pose; the paper's eps_ICP =
// 7 m^2 "sum of squared distance" matches PCL's fitness score (fitness_m2), see docs/icp.md.
//
// Deterministic: the source is split into fixed chunks whose partial sums are reduced in chunk
// order, so any pool size gives the same pose bit for bit. An aligner is not thread-safe (one
// call at a time); its scratch grows to the largest source / pool seen and is then reused, so
// repeated calls allocate nothing. Setup errors throw std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/features/neighbors.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

struct IcpConfig {
  int max_iterations = 30;
  // Gauss-Newton steps match every k-th source point, at most this many (0 = all); the reported
  // residual, inliers, fitness and the acceptance always use every source point.
  int max_iteration_points = 6000;
  float initial_correspondence_m = 2.0f;    // gate at iteration 0 ...
  float max_correspondence_m = 1.0f;        // ... shrinking by gate_decay per iteration to this
  float gate_decay = 0.7f;                  // in (0, 1]
  double convergence_translation_m = 1e-4;  // stop when the step is below both (at the fine gate)
  double convergence_rotation_rad = 1e-5;
  int min_correspondences = 50;    // fewer inliers -> kTooFewCorrespondences
  float robust_kernel_m = 0.3f;    // Geman-McClure scale c: w = c^4 / (c^2 + r^2)^2
  double degeneracy_ratio = 1e-3;  // eigenvalue / (sum of weights) below this = not moved
  // accepted = converged && residual_m2 <= accept_residual_m2 && inlier_ratio >=
  // accept_inlier_ratio && fitness_m2 <= accept_fitness_m2 (docs/icp.md: measured margins).
  double accept_residual_m2 = 0.02;
  double accept_inlier_ratio = 0.3;
  double accept_fitness_m2 = 7.0;  // the paper's eps_ICP (Sec. V-C), read as PCL's fitness score
};

enum class IcpStatus : uint8_t {
  kConverged,              // step below the convergence thresholds at the fine gate
  kMaxIterations,          // ran out of iterations; pose is the last iterate
  kTooFewCorrespondences,  // fewer than min_correspondences inliers; pose where that happened
};

struct IcpResult {
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  IcpStatus status = IcpStatus::kTooFewCorrespondences;
  bool converged = false;           // status == kConverged
  bool accepted = false;            // see the accept_* fields of IcpConfig
  double residual_m2 = 0.0;         // mean squared point-to-plane distance of inliers (0 if none)
  double residual_sum_m2 = 0.0;     // the same, summed (the paper's "sum of squared distance")
  double fitness_m2 = 0.0;          // mean squared point-to-point NN distance of ALL finite source
                                    // points, no gate (PCL getFitnessScore)
  double inlier_ratio = 0.0;        // inliers / source points
  std::size_t correspondences = 0;  // inliers: NN within max_correspondence_m with a valid normal
  int iterations = 0;               // Gauss-Newton steps taken
  int degenerate_dofs = 0;          // directions left unconstrained in the last step (0..6)
  // How well the inliers pin the returned pose down in its weakest direction: the smallest
  // eigenvalue of the weighted normal equations (rotation scaled by the source's rms radius, so
  // both blocks are in metres) over the sum of weights. 1/3 for normals spread evenly in 3D,
  // 0 for a direction no plane constrains (a corridor's length, a single plane's in-plane
  // motion); 0 without inliers.
  double weakest_constraint = 0.0;
};

class PointToPlaneIcp {
 public:
  explicit PointToPlaneIcp(const IcpConfig& config = {});  // throws on an out-of-range field
  ~PointToPlaneIcp();
  PointToPlaneIcp(PointToPlaneIcp&&) noexcept;
  PointToPlaneIcp& operator=(PointToPlaneIcp&&) noexcept;
  PointToPlaneIcp(const PointToPlaneIcp&) = delete;
  PointToPlaneIcp& operator=(const PointToPlaneIcp&) = delete;

  // `target_search` must index `target`; `target_normals` parallel to it (invalid ones skipped).
  [[nodiscard]] IcpResult align(const Cloud& source, const Cloud& target,
                                const Normals& target_normals, const NeighborSearch& target_search,
                                const Eigen::Isometry3d& initial_T_target_source,
                                platform::WorkerPool& pool);

  [[nodiscard]] const IcpConfig& config() const noexcept { return config_; }

  struct Partial;  // per-chunk sums (internal)

 private:
  IcpConfig config_;
  std::vector<Partial> partials_;  // one per chunk of the source
};

}  // namespace ishot::localizer
