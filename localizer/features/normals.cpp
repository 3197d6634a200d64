#include "localizer/features/normals.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

namespace ishot::localizer {
namespace {

constexpr float kCollinearRatio = 1e-4f;  // lambda1 / lambda2 below this: no plane
constexpr std::size_t kChunk = 256;

void set_invalid(Normals& out, std::size_t i) noexcept {
  out.nx[i] = out.ny[i] = out.nz[i] = 0.0f;
  out.curvature[i] = 0.0f;
  out.valid[i] = 0;
}

void estimate_one(const Cloud& cloud, const NeighborSearch& search,
                  const Eigen::Vector3f& viewpoint, const NormalConfig& config, std::size_t i,
                  std::vector<Neighbor>& neighbors, Normals& out) {
  const Eigen::Vector3f p = cloud.point(i);
  const std::size_t count = search.radius(p, config.radius_m, neighbors);
  if (count < static_cast<std::size_t>(config.min_neighbors)) return set_invalid(out, i);
  // Two passes (mean, then centred scatter) in coordinates relative to the query: no
  // cancellation, so float stays accurate for thin patches and clouds far from the origin.
  Eigen::Vector3f sum = Eigen::Vector3f::Zero();
  for (const Neighbor& nb : neighbors) sum += cloud.point(nb.index) - p;
  const float inv = 1.0f / static_cast<float>(count);
  const Eigen::Vector3f mean = p + sum * inv;
  Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
  for (const Neighbor& nb : neighbors) {
    const Eigen::Vector3f d = cloud.point(nb.index) - mean;
    cov.noalias() += d * d.transpose();
  }
  cov *= inv;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eig(cov);  // ascending eigenvalues
  const Eigen::Vector3f lambda = eig.eigenvalues().cwiseMax(0.0f);
  if (eig.info() != Eigen::Success || !(lambda(2) > 0.0f) ||
      lambda(1) <= kCollinearRatio * lambda(2)) {
    return set_invalid(out, i);
  }
  Eigen::Vector3f n = eig.eigenvectors().col(0).normalized();
  if ((viewpoint - p).dot(n) < 0.0f) n = -n;
  out.nx[i] = n.x();
  out.ny[i] = n.y();
  out.nz[i] = n.z();
  out.curvature[i] = lambda(0) / lambda.sum();
  out.valid[i] = 1;
}

}  // namespace

void estimate_normals(const Cloud& cloud, const NeighborSearch& search,
                      const Eigen::Vector3f& viewpoint, const NormalConfig& config,
                      platform::WorkerPool& pool, Normals& out) {
  if (!(config.radius_m > 0.0f) || !std::isfinite(config.radius_m)) {
    throw std::invalid_argument("estimate_normals: radius_m must be finite and > 0, got " +
                                std::to_string(config.radius_m));
  }
  if (config.min_neighbors < 3) {
    throw std::invalid_argument(
        "estimate_normals: min_neighbors must be >= 3 (a plane needs 3 "
        "points), got " +
        std::to_string(config.min_neighbors));
  }
  if (&search.cloud() != &cloud) {
    throw std::invalid_argument("estimate_normals: the NeighborSearch indexes another cloud");
  }
  out.resize(cloud.size());
  std::vector<std::vector<Neighbor>> neighbors(static_cast<std::size_t>(pool.size()));
  for (auto& v : neighbors) v.reserve(64);
  pool.parallel_for(cloud.size(), kChunk, [&](std::size_t begin, std::size_t end, int worker) {
    auto& scratch = neighbors[static_cast<std::size_t>(worker)];
    for (std::size_t i = begin; i < end; ++i) {
      estimate_one(cloud, search, viewpoint, config, i, scratch, out);
    }
  });
}

}  // namespace ishot::localizer
