#include "localizer/verify/correspondences.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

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
  pool.parallel_for(source.rows(), 16, [&](std::size_t begin, std::size_t end, int) {
    for (std::size_t q = begin; q < end; ++q) {
      Correspondence* slots = out.data() + q * k_keep;
      for (std::size_t s = 0; s < k_keep; ++s) slots[s].target = kNone;
      if (source.status(q) != FeatureStatus::kOk) continue;
      const Eigen::Map<const Eigen::VectorXf> a(source.row(q).data(), dims);
      KBest best;
      best.k = k_search;
      for (std::size_t t = 0; t < target.rows(); ++t) {
        if (target.status(t) != FeatureStatus::kOk) continue;
        const Eigen::Map<const Eigen::VectorXf> b(target.row(t).data(), dims);
        best.insert((a - b).squaredNorm(), static_cast<uint32_t>(t));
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
