#include "localizer/verify/correspondences.hpp"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "localizer/match/dot_products.hpp"

namespace ishot::localizer {
namespace {

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

// The k best (distance, row) so far, ascending; ties keep the lower row (rows arrive ascending,
// so a later equal distance never displaces an earlier one).
struct KBest {
  std::array<float, kMaxCorrespondenceNeighbors> dist2;
  std::array<uint32_t, kMaxCorrespondenceNeighbors> row;
  int k = 0, size = 0;

  void insert(float d2, uint32_t r) noexcept {
    if (size == k && !(d2 < dist2[k - 1])) return;
    int i = size < k ? size++ : k - 1;
    while (i > 0 && d2 < dist2[i - 1]) {
      dist2[i] = dist2[i - 1];
      row[i] = row[i - 1];
      --i;
    }
    dist2[i] = d2;
    row[i] = r;
  }
};

// The distance every result is defined by: the float norm of the difference (Eigen's reduction).
float exact_dist2(const float* a, const float* b, Eigen::Index dims) noexcept {
  const Eigen::Map<const Eigen::VectorXf> va(a, dims), vb(b, dims);
  return (va - vb).squaredNorm();
}

constexpr std::size_t kTile = 16;  // queries a parallel chunk, and a block of the dot kernel

// Per worker: the tile's dot products with every target row. Owned by the calling thread and
// only grown, so repeated calls of the same sizes allocate nothing.
struct TileScratch {
  std::vector<float> products;
};

}  // namespace

void find_correspondences(const DescriptorBlock& source, const DescriptorBlock& target,
                          const CorrespondenceConfig& config, platform::WorkerPool& pool,
                          std::vector<Correspondence>& out) {
  if (config.neighbors < 1 || config.neighbors > kMaxCorrespondenceNeighbors) {
    throw std::invalid_argument("CorrespondenceConfig.neighbors must be in 1.." +
                                std::to_string(kMaxCorrespondenceNeighbors) + ", got " +
                                std::to_string(config.neighbors));
  }
  if (!(config.max_nndr > 0.0f)) {
    throw std::invalid_argument("CorrespondenceConfig.max_nndr must be > 0 (1 = no filter), got " +
                                std::to_string(config.max_nndr));
  }
  out.clear();
  if (source.rows() == 0 || target.rows() == 0) return;
  if (source.dims() != target.dims()) {
    throw std::invalid_argument("find_correspondences: source rows have " +
                                std::to_string(source.dims()) + " dims, target rows " +
                                std::to_string(target.dims()));
  }
  const bool nndr = config.max_nndr < 1.0f;
  // NNDR needs the second neighbour even when one correspondence per query is kept.
  const int k_search = nndr ? std::max(config.neighbors, 2) : config.neighbors;
  const auto k_keep = static_cast<std::size_t>(config.neighbors);
  const auto dims = static_cast<Eigen::Index>(source.dims());
  // One fixed slot range per query, compacted afterwards: the result does not depend on the
  // schedule and the parallel part writes no shared state.
  out.resize(source.rows() * k_keep);
  // With the dot kernel, each query's distances are first ranked approximately, as
  // ||b||^2 - 2 a.b from one kernel call a tile, and only the targets that may be among the k
  // nearest get the exact distance: every target whose approximate value lies within twice the
  // error bound of the k-th smallest. Any target left out is farther, by the exact distance,
  // than k of those kept, so the result is the plain loop's bit for bit.
  const bool fast = dot_kernel_available();
  const std::size_t n_target = target.rows();
  // The calling thread's scratch, by reference: the workers must not name the thread_locals,
  // which would be their own.
  thread_local std::vector<float> caller_norms;
  thread_local std::vector<TileScratch> caller_tiles;
  std::vector<float>& target_norms = caller_norms;
  std::vector<TileScratch>& tiles = caller_tiles;
  float max_target_norm = 0.0f;
  if (fast) {
    if (target_norms.size() < n_target) target_norms.resize(n_target);
    for (std::size_t t = 0; t < n_target; ++t) {
      const float* b = target.row(t).data();
      target_norms[t] = Eigen::Map<const Eigen::VectorXf>(b, dims).squaredNorm();
      if (target.status(t) == FeatureStatus::kOk) {
        max_target_norm = std::max(max_target_norm, target_norms[t]);
      }
    }
    if (tiles.size() < static_cast<std::size_t>(pool.size())) tiles.resize(pool.size());
    for (std::size_t w = 0; w < static_cast<std::size_t>(pool.size()); ++w) {
      if (tiles[w].products.size() < kTile * n_target) tiles[w].products.resize(kTile * n_target);
    }
  }
  // |approximate - exact| of a squared distance, over ||a||^2 + ||b||^2: the dot and the norms
  // in any summation order (gamma_dims each, Higham eq. 3.5), the exact one's own rounding, a
  // few more for the sums; FLT_EPSILON = 2u gives a factor 2 slack.
  const float error_scale = static_cast<float>(4 * dims + 16) * FLT_EPSILON;
  pool.parallel_for(source.rows(), kTile, [&](std::size_t begin, std::size_t end, int worker) {
    float* products = nullptr;
    if (fast) {
      products = tiles[static_cast<std::size_t>(worker)].products.data();
      dot_kernel(source.row(begin).data(), end - begin, target.data(), n_target,
                 static_cast<std::size_t>(dims), products, n_target);
    }
    for (std::size_t q = begin; q < end; ++q) {
      Correspondence* slots = out.data() + q * k_keep;
      for (std::size_t s = 0; s < k_keep; ++s) slots[s].target = kNone;
      if (source.status(q) != FeatureStatus::kOk) continue;
      const float* a = source.row(q).data();
      KBest best;
      best.k = k_search;
      if (fast) {
        const float* p = products + (q - begin) * n_target;
        KBest approx;
        approx.k = k_search;
        for (std::size_t t = 0; t < n_target; ++t) {
          if (target.status(t) != FeatureStatus::kOk) continue;
          approx.insert(target_norms[t] - 2.0f * p[t], static_cast<uint32_t>(t));
        }
        if (approx.size == 0) continue;
        const float a2 = Eigen::Map<const Eigen::VectorXf>(a, dims).squaredNorm();
        const float reach =
            approx.dist2[approx.size - 1] + 2.0f * error_scale * (a2 + max_target_norm);
        for (std::size_t t = 0; t < n_target; ++t) {
          if (target.status(t) != FeatureStatus::kOk || target_norms[t] - 2.0f * p[t] > reach) {
            continue;
          }
          best.insert(exact_dist2(a, target.row(t).data(), dims), static_cast<uint32_t>(t));
        }
      } else {
        for (std::size_t t = 0; t < n_target; ++t) {
          if (target.status(t) != FeatureStatus::kOk) continue;
          best.insert(exact_dist2(a, target.row(t).data(), dims), static_cast<uint32_t>(t));
        }
      }
      if (best.size == 0) continue;
      if (nndr) {
        // Eq. 4; a lone candidate is no evidence of distinctiveness (tau = 1, as Match2).
        const float d1 = std::sqrt(best.dist2[0]);
        const float d2 = best.size > 1 ? std::sqrt(best.dist2[1]) : 0.0f;
        const float tau = d2 > 0.0f ? d1 / d2 : 1.0f;
        if (tau > config.max_nndr) continue;
      }
      const std::size_t kept = std::min(k_keep, static_cast<std::size_t>(best.size));
      for (std::size_t s = 0; s < kept; ++s) {
        slots[s] = {static_cast<uint32_t>(q), best.row[s], std::sqrt(best.dist2[s])};
      }
    }
  });
  std::size_t n = 0;
  for (const Correspondence& c : out) {
    if (c.target != kNone) out[n++] = c;
  }
  out.resize(n);
}

void keypoint_positions(const Cloud& cloud, const Keypoints& keypoints,
                        std::vector<Eigen::Vector3f>& out) {
  out.resize(keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) out[i] = cloud.point(keypoints[i]);
}

}  // namespace ishot::localizer
