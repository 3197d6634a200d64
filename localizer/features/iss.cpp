#include "localizer/features/iss.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

namespace ishot::localizer {
namespace {

constexpr std::size_t kChunk = 128;

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("detect_iss: " + message);
}

bool positive(float v) { return v > 0.0f && std::isfinite(v); }

// Per-worker buffers, reserved once per call.
struct Scratch {
  std::vector<Neighbor> neighbors;
  std::vector<float> angles;
};

// l3 of p_i when it passes the eigenvalue-ratio tests (Zhong Sec. 2.2), else 0.
float salient_l3(const Cloud& cloud, const NeighborSearch& search, const IssConfig& config,
                 const std::vector<float>& weight, std::size_t i, Scratch& scratch) {
  const Eigen::Vector3f p = cloud.point(i);
  const std::size_t count = search.radius(p, config.salient_radius_m, scratch.neighbors);
  if (count < static_cast<std::size_t>(config.min_neighbors)) return 0.0f;
  // About p_i itself (not the mean), as Zhong eq. 2; relative coordinates keep float exact.
  Eigen::Matrix3f scatter = Eigen::Matrix3f::Zero();
  float weight_sum = 0.0f;
  for (const Neighbor& nb : scratch.neighbors) {
    const float w = weight.empty() ? 1.0f : weight[nb.index];
    const Eigen::Vector3f d = cloud.point(nb.index) - p;
    scatter.noalias() += (w * d) * d.transpose();
    weight_sum += w;
  }
  // Zhong eq. 2 divides by the weight sum; unweighted, we keep PCL's plain sum (its NMS compares
  // those l3, which grow with the neighbour count).
  if (!weight.empty()) scatter /= weight_sum;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eig(scatter, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return 0.0f;
  const float l3 = eig.eigenvalues()(0), l2 = eig.eigenvalues()(1), l1 = eig.eigenvalues()(2);
  if (!(l2 > 0.0f) || !(l3 > 0.0f)) return 0.0f;
  if (l2 / l1 < config.gamma_21 && l3 / l2 < config.gamma_32 && l3 >= config.min_l3_over_l1 * l1) {
    return l3;
  }
  return 0.0f;
}

// Largest angular gap of the neighbours around the normal exceeds the threshold (PCL's
// BoundaryEstimation criterion; Zhong's "boundary removal").
bool is_boundary(const Cloud& cloud, const NeighborSearch& search, const Normals& normals,
                 const IssConfig& config, std::size_t i, Scratch& scratch) {
  if (!normals.valid[i]) return true;
  const Eigen::Vector3f p = cloud.point(i);
  const Eigen::Vector3f n = normals.normal(i);
  search.radius(p, config.border_radius_m, scratch.neighbors);
  // A tangent basis (u, v): u from the coordinate axis least aligned with n.
  Eigen::Index axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3f u = n.cross(Eigen::Vector3f::Unit(axis)).normalized();
  const Eigen::Vector3f v = n.cross(u);
  scratch.angles.clear();
  for (const Neighbor& nb : scratch.neighbors) {
    if (nb.dist2_m2 == 0.0f) continue;  // the query itself (and coincident points)
    const Eigen::Vector3f d = cloud.point(nb.index) - p;
    scratch.angles.push_back(std::atan2(d.dot(v), d.dot(u)));
  }
  // Too few neighbours to show the point is surrounded: boundary (PCL: interior).
  if (scratch.angles.size() + 1 < static_cast<std::size_t>(config.min_neighbors)) return true;
  std::sort(scratch.angles.begin(), scratch.angles.end());
  float gap = scratch.angles.front() + 2.0f * std::numbers::pi_v<float> - scratch.angles.back();
  for (std::size_t k = 1; k < scratch.angles.size(); ++k) {
    gap = std::max(gap, scratch.angles[k] - scratch.angles[k - 1]);
  }
  return gap > config.border_angle_rad;
}

}  // namespace

void detect_iss(const Cloud& cloud, const NeighborSearch& search, const Normals& normals,
                const IssConfig& config, platform::WorkerPool& pool, Keypoints& out) {
  require(positive(config.salient_radius_m), "salient_radius_m must be finite and > 0");
  require(positive(config.non_max_radius_m), "non_max_radius_m must be finite and > 0");
  require(positive(config.gamma_21) && config.gamma_21 <= 1.0f, "gamma_21 must be in (0, 1]");
  require(positive(config.gamma_32) && config.gamma_32 <= 1.0f, "gamma_32 must be in (0, 1]");
  require(config.min_neighbors >= 1, "min_neighbors must be >= 1");
  require(config.border_radius_m >= 0.0f && std::isfinite(config.border_radius_m),
          "border_radius_m must be finite and >= 0 (0 disables boundary removal)");
  require(positive(config.border_angle_rad), "border_angle_rad must be finite and > 0");
  require(config.density_radius_m >= 0.0f && std::isfinite(config.density_radius_m),
          "density_radius_m must be finite and >= 0 (0 disables the density weights)");
  require(&search.cloud() == &cloud, "the NeighborSearch indexes another cloud");
  require(config.border_radius_m == 0.0f || normals.size() == cloud.size(),
          "normals must be parallel to the cloud when border_radius_m > 0");
  out.clear();
  const std::size_t n = cloud.size();
  if (n == 0) return;

  std::vector<Scratch> scratch(static_cast<std::size_t>(pool.size()));
  for (Scratch& s : scratch) {
    s.neighbors.reserve(512);
    s.angles.reserve(64);
  }
  // Zhong's weights: 1 / local density, so densely sampled parts do not dominate the scatter.
  std::vector<float> weight;
  if (config.density_radius_m > 0.0f) {
    weight.resize(n);
    pool.parallel_for(n, kChunk, [&](std::size_t begin, std::size_t end, int worker) {
      auto& s = scratch[static_cast<std::size_t>(worker)];
      for (std::size_t i = begin; i < end; ++i) {
        const std::size_t count =
            search.radius(cloud.point(i), config.density_radius_m, s.neighbors);
        weight[i] = 1.0f / static_cast<float>(std::max<std::size_t>(count, 1));
      }
    });
  }
  // l3 of the candidates, 0 elsewhere; boundary points are no candidates but still suppress
  // nothing (their 0 never beats a candidate), as in PCL.
  std::vector<float> l3(n, 0.0f);
  pool.parallel_for(n, kChunk, [&](std::size_t begin, std::size_t end, int worker) {
    auto& s = scratch[static_cast<std::size_t>(worker)];
    for (std::size_t i = begin; i < end; ++i) {
      float value = salient_l3(cloud, search, config, weight, i, s);
      if (value > 0.0f && config.border_radius_m > 0.0f &&
          is_boundary(cloud, search, normals, config, i, s)) {
        value = 0.0f;
      }
      l3[i] = value;
    }
  });
  // Non-maximum suppression, written per point, so independent of the schedule.
  std::vector<uint8_t> keep(n, 0);
  pool.parallel_for(n, kChunk, [&](std::size_t begin, std::size_t end, int worker) {
    auto& s = scratch[static_cast<std::size_t>(worker)];
    for (std::size_t i = begin; i < end; ++i) {
      if (l3[i] <= 0.0f) continue;
      const std::size_t count = search.radius(cloud.point(i), config.non_max_radius_m, s.neighbors);
      if (count < static_cast<std::size_t>(config.min_neighbors)) continue;
      bool is_max = true;
      for (const Neighbor& nb : s.neighbors) {
        const float other = l3[nb.index];
        if (other > l3[i] || (other == l3[i] && nb.index < i)) {
          is_max = false;
          break;
        }
      }
      keep[i] = is_max ? 1 : 0;
    }
  });
  for (std::size_t i = 0; i < n; ++i) {
    if (keep[i]) out.push_back(static_cast<uint32_t>(i));
  }
}

}  // namespace ishot::localizer
