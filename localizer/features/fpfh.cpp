#include "localizer/features/fpfh.hpp"
#include "localizer/features/fast_atan2.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace ishot::localizer {
namespace {

constexpr int kBins = 11;
constexpr std::size_t kChunkPoints = 32;
constexpr std::size_t kChunkKeypoints = 4;
constexpr uint32_t kNoRow = 0xffffffffu;

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("compute_fpfh: " + message);
}

int bin_of(float value, float lo, float hi) noexcept {
  const int b = static_cast<int>(std::floor(static_cast<float>(kBins) * (value - lo) / (hi - lo)));
  return std::clamp(b, 0, kBins - 1);
}

using detail::fast_atan2;  // only away from a theta bin's edges, see theta_bin

// The theta bin, identical to binning std::atan2(y, x): the fast angle decides unless it lies
// within kGuardRad of a bin edge (incl. +-pi), where std::atan2 decides. atan2 was a third of the
// SPFH time.
int theta_bin(float y, float x) noexcept {
  constexpr float kPi = std::numbers::pi_v<float>;
  constexpr float kGuardRad = 1e-3f;  // ~5x the approximation error
  constexpr float kWidth = 2.0f * kPi / kBins;
  const float t = (fast_atan2(y, x) + kPi) / kWidth;
  const float to_edge = std::min(t - std::floor(t), std::ceil(t) - t) * kWidth;
  if (to_edge < kGuardRad) return bin_of(std::atan2(y, x), -kPi, kPi);
  return std::clamp(static_cast<int>(std::floor(t)), 0, kBins - 1);
}

// Adds the pair (p, q) to `hist` (Rusu 2009 Sec. IV); false when the pair has no frame.
bool add_pair(const Eigen::Vector3f& p, const Eigen::Vector3f& np, const Eigen::Vector3f& q,
              const Eigen::Vector3f& nq, float* hist) noexcept {
  Eigen::Vector3f d = q - p;
  const float dist = d.norm();
  if (dist == 0.0f) return false;
  d /= dist;
  const float cos_p = np.dot(d), cos_q = nq.dot(d);
  // Source = the point whose normal is closer to the connecting line; seen from q, the line is -d.
  const bool p_is_source = std::fabs(cos_p) >= std::fabs(cos_q);
  const Eigen::Vector3f& u = p_is_source ? np : nq;
  const Eigen::Vector3f& nt = p_is_source ? nq : np;
  if (!p_is_source) d = -d;
  const float phi = p_is_source ? cos_p : -cos_q;
  Eigen::Vector3f v = d.cross(u);
  const float v_norm = v.norm();
  if (v_norm == 0.0f) return false;
  v /= v_norm;
  const Eigen::Vector3f w = u.cross(v);
  const float alpha = v.dot(nt);
  hist[theta_bin(w.dot(nt), u.dot(nt))] += 1.0f;  // theta = atan2(w . n_t, u . n_t)
  hist[kBins + bin_of(alpha, -1.0f, 1.0f)] += 1.0f;
  hist[2 * kBins + bin_of(phi, -1.0f, 1.0f)] += 1.0f;
  return true;
}

}  // namespace

void compute_fpfh(const Cloud& cloud, const Normals& normals, const NeighborSearch& search,
                  const Keypoints& keypoints, const FpfhConfig& config, platform::WorkerPool& pool,
                  DescriptorBlock& out) {
  require(config.radius_m > 0.0f && std::isfinite(config.radius_m),
          "radius_m must be finite and > 0");
  require(config.min_neighbors >= 1, "min_neighbors must be >= 1");
  require(&search.cloud() == &cloud, "the NeighborSearch indexes another cloud");
  require(normals.size() == cloud.size(), "normals must be parallel to the cloud");
  const std::size_t n = cloud.size();
  for (const uint32_t k : keypoints) {
    require(k < n, "keypoint index " + std::to_string(k) + " beyond the cloud (" +
                       std::to_string(n) + " points)");
  }
  out.resize(keypoints.size(), kFpfhDims);
  if (keypoints.empty()) return;

  std::vector<std::vector<Neighbor>> neighbors(static_cast<std::size_t>(pool.size()));
  for (auto& v : neighbors) v.reserve(4096);

  // 1. Statuses, and which points need an SPFH: valid keypoints and their valid neighbours.
  std::vector<uint32_t> row_of(n, kNoRow);  // first a 0/1 mark, then the cache row
  pool.parallel_for(keypoints.size(), kChunkKeypoints, [&](std::size_t b, std::size_t e, int w) {
    auto& nbs = neighbors[static_cast<std::size_t>(w)];
    for (std::size_t k = b; k < e; ++k) {
      const uint32_t p = keypoints[k];
      if (!normals.valid[p]) {
        out.status(k) = FeatureStatus::kNoNormal;
        continue;
      }
      search.radius(cloud.point(p), config.radius_m, nbs);
      std::size_t support = 0;
      for (const Neighbor& nb : nbs) support += normals.valid[nb.index];
      if (support < static_cast<std::size_t>(config.min_neighbors)) {
        out.status(k) = FeatureStatus::kTooFewNeighbors;
        continue;
      }
      for (const Neighbor& nb : nbs) {
        if (normals.valid[nb.index]) {
          std::atomic_ref<uint32_t>(row_of[nb.index]).store(0, std::memory_order_relaxed);
        }
      }
    }
  });
  std::size_t rows = 0;
  for (uint32_t& r : row_of) {
    if (r == 0) r = static_cast<uint32_t>(rows++);
  }
  std::vector<uint32_t> needed(rows);
  for (std::size_t i = 0; i < n; ++i) {
    if (row_of[i] != kNoRow) needed[row_of[i]] = static_cast<uint32_t>(i);
  }

  // 2. The SPFH cache, one row per needed point, each computed once.
  std::vector<float> spfh(rows * kFpfhDims, 0.0f);
  pool.parallel_for(rows, kChunkPoints, [&](std::size_t b, std::size_t e, int w) {
    auto& nbs = neighbors[static_cast<std::size_t>(w)];
    for (std::size_t r = b; r < e; ++r) {
      const uint32_t p = needed[r];
      const Eigen::Vector3f pp = cloud.point(p), np = normals.normal(p);
      float* hist = spfh.data() + r * kFpfhDims;
      search.radius(pp, config.radius_m, nbs);
      std::size_t pairs = 0;
      for (const Neighbor& nb : nbs) {
        if (nb.index == p || !normals.valid[nb.index]) continue;
        pairs += add_pair(pp, np, cloud.point(nb.index), normals.normal(nb.index), hist) ? 1 : 0;
      }
      // Percent of the pairs; PCL divides by (neighbours - 1), the same when all normals exist.
      const float scale =
          pairs == 0 ? 0.0f
                     : 100.0f / static_cast<float>(config.pcl_compatible ? nbs.size() - 1 : pairs);
      for (int i = 0; i < kFpfhDims; ++i) hist[i] *= scale;
    }
  });

  // 3. FPFH per keypoint from the cache.
  pool.parallel_for(keypoints.size(), kChunkKeypoints, [&](std::size_t b, std::size_t e, int w) {
    auto& nbs = neighbors[static_cast<std::size_t>(w)];
    for (std::size_t k = b; k < e; ++k) {
      if (out.status(k) != FeatureStatus::kOk) continue;
      const uint32_t p = keypoints[k];
      search.radius(cloud.point(p), config.radius_m, nbs);
      double acc[kFpfhDims] = {};  // double: thousands of weighted terms per bin
      std::size_t count = 0;
      for (const Neighbor& nb : nbs) {
        if (nb.dist2_m2 == 0.0f || row_of[nb.index] == kNoRow) continue;  // self, no normal
        const double weight = config.pcl_compatible
                                  ? 1.0 / nb.dist2_m2
                                  : 1.0 / std::sqrt(static_cast<double>(nb.dist2_m2));
        const float* h = spfh.data() + static_cast<std::size_t>(row_of[nb.index]) * kFpfhDims;
        for (int i = 0; i < kFpfhDims; ++i) acc[i] += weight * h[i];
        ++count;
      }
      if (!config.pcl_compatible) {
        // Rusu 2009 eq. 3: SPFH(p) + (1/k) sum_k w_k SPFH(p_k).
        const float* self = spfh.data() + static_cast<std::size_t>(row_of[p]) * kFpfhDims;
        const double inv_k = count == 0 ? 0.0 : 1.0 / static_cast<double>(count);
        for (int i = 0; i < kFpfhDims; ++i) acc[i] = self[i] + inv_k * acc[i];
      }
      std::span<float> row = out.row(k);
      bool any = false;
      for (int s = 0; s < 3; ++s) {
        double sum = 0.0;
        for (int i = 0; i < kBins; ++i) sum += acc[s * kBins + i];
        if (sum <= 0.0) continue;
        any = true;
        for (int i = 0; i < kBins; ++i) {
          row[static_cast<std::size_t>(s * kBins + i)] =
              static_cast<float>(100.0 * acc[s * kBins + i] / sum);
        }
      }
      if (!any) {
        std::fill(row.begin(), row.end(), 0.0f);
        out.status(k) = FeatureStatus::kTooFewNeighbors;
      }
    }
  });
}

}  // namespace ishot::localizer
