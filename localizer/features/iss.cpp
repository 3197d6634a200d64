#include "localizer/features/iss.hpp"
#include "localizer/features/fast_atan2.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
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

using detail::fast_atan2;
constexpr float kAtanErrorRad = detail::kFastAtan2ErrorRad;
constexpr float kGapGuardRad = 5.0f * kAtanErrorRad;  // > the 2 kAtanErrorRad a gap can move

// Largest gap between circularly consecutive angles (in [-pi, pi]), the wrap-around gap
// included. Sorting was most of the boundary test; instead the angles go into kSectors sectors
// keeping each one's min and max. A gap inside a sector is at most about one sector wide, so when
// the threshold is at least two sectors wide, the gaps that can exceed it run between the max of
// one occupied sector and the min of the next: the same float differences a sort would give.
// Returns the exact largest gap when it exceeds `threshold`, else some value <= threshold.
constexpr int kSectors = 64;
float largest_gap(std::vector<float>& angles, float threshold) {
  constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;
  if (angles.empty()) return kTwoPi;  // nothing around the point
  if (!(threshold >= 2.0f * kTwoPi / kSectors)) {
    std::sort(angles.begin(), angles.end());
    float gap = angles.front() + kTwoPi - angles.back();
    for (std::size_t k = 1; k < angles.size(); ++k) gap = std::max(gap, angles[k] - angles[k - 1]);
    return gap;
  }
  float lo[kSectors], hi[kSectors];
  std::fill(std::begin(lo), std::end(lo), std::numeric_limits<float>::infinity());
  std::fill(std::begin(hi), std::end(hi), -std::numeric_limits<float>::infinity());
  constexpr float kPerRad = kSectors / kTwoPi;
  for (const float a : angles) {
    // Monotone in a, so the sectors are in angle order.
    const int s =
        std::clamp(static_cast<int>((a + std::numbers::pi_v<float>)*kPerRad), 0, kSectors - 1);
    lo[s] = std::min(lo[s], a);
    hi[s] = std::max(hi[s], a);
  }
  int first = 0;
  while (first < kSectors && !(lo[first] <= hi[first])) ++first;
  int last = kSectors - 1;
  while (last > first && !(lo[last] <= hi[last])) --last;
  float gap = lo[first] + kTwoPi - hi[last];
  float previous_hi = hi[first];
  for (int s = first + 1; s <= last; ++s) {
    if (!(lo[s] <= hi[s])) continue;
    gap = std::max(gap, lo[s] - previous_hi);
    previous_hi = hi[s];
  }
  return gap;
}

// Per-worker buffers, reserved once per call.
struct Scratch {
  std::vector<Neighbor> neighbors;      // the salient-radius neighbourhood of the current point
  std::vector<Neighbor> other;          // a second query, when a radius exceeds the salient one
  std::vector<float> along_u, along_v;  // border neighbours in the tangent basis
  std::vector<float> angles;
  std::vector<uint32_t> non_max;  // concatenated non-max neighbourhoods of this worker's candidates
};

// The neighbours of `all` (a query of radius >= radius_m, in search order) within radius_m, in the
// same order: the k-d tree walk visits a sub-radius's leaves in the same order with the same
// distances, so this is what the smaller query itself would return (NeighborSearch::radius keeps
// dist2 < r^2, compared here the same way).
template <class Fn>
void for_each_within(std::span<const Neighbor> all, float radius_m, Fn&& fn) {
  const float radius2 = radius_m * radius_m;
  for (const Neighbor& nb : all) {
    if (nb.dist2_m2 < radius2) fn(nb);
  }
}

// The neighbours within radius_m: filtered from the salient query when it covers the radius, else
// a query of their own (into scratch.other).
std::span<const Neighbor> within(const Cloud& cloud, const NeighborSearch& search,
                                 const IssConfig& config, float radius_m, std::size_t i,
                                 Scratch& scratch) {
  if (radius_m <= config.salient_radius_m) return scratch.neighbors;
  search.radius(cloud.point(i), radius_m, scratch.other);
  return scratch.other;
}

// l3 of p_i from scratch.neighbors when it passes the eigenvalue-ratio tests (Zhong Sec. 2.2),
// else 0.
float salient_l3(const Cloud& cloud, const IssConfig& config, const std::vector<float>& weight,
                 std::size_t i, const Scratch& scratch) {
  if (scratch.neighbors.size() < static_cast<std::size_t>(config.min_neighbors)) return 0.0f;
  const Eigen::Vector3f p = cloud.point(i);
  // About p_i itself (not the mean), as Zhong eq. 2; relative coordinates keep float exact. The
  // eigen solver reads the lower triangle only, so only that is summed (same bits as the full
  // outer product).
  float s00 = 0.0f, s10 = 0.0f, s20 = 0.0f, s11 = 0.0f, s21 = 0.0f, s22 = 0.0f;
  float weight_sum = 0.0f;
  const float *xs = cloud.x.data(), *ys = cloud.y.data(), *zs = cloud.z.data();
  for (const Neighbor& nb : scratch.neighbors) {
    const float w = weight.empty() ? 1.0f : weight[nb.index];
    const float dx = xs[nb.index] - p.x(), dy = ys[nb.index] - p.y(), dz = zs[nb.index] - p.z();
    const float wx = w * dx, wy = w * dy, wz = w * dz;
    s00 += wx * dx;
    s10 += wy * dx;
    s20 += wz * dx;
    s11 += wy * dy;
    s21 += wz * dy;
    s22 += wz * dz;
    weight_sum += w;
  }
  Eigen::Matrix3f scatter;
  scatter << s00, 0.0f, 0.0f, s10, s11, 0.0f, s20, s21, s22;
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
  // A tangent basis (u, v): u from the coordinate axis least aligned with n.
  Eigen::Index axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3f u = n.cross(Eigen::Vector3f::Unit(axis)).normalized();
  const Eigen::Vector3f v = n.cross(u);
  scratch.along_u.clear();
  scratch.along_v.clear();
  for_each_within(within(cloud, search, config, config.border_radius_m, i, scratch),
                  config.border_radius_m, [&](const Neighbor& nb) {
                    if (nb.dist2_m2 == 0.0f) return;  // the query itself (and coincident points)
                    const Eigen::Vector3f d = cloud.point(nb.index) - p;
                    scratch.along_u.push_back(d.dot(u));
                    scratch.along_v.push_back(d.dot(v));
                  });
  const std::size_t count = scratch.along_u.size();
  // Too few neighbours to show the point is surrounded: boundary (PCL: interior).
  if (count + 1 < static_cast<std::size_t>(config.min_neighbors)) return true;
  // std::atan2 was half of the test. With fast_atan2 each angle is off by <= kAtanErrorRad, the
  // largest gap by <= 2 kAtanErrorRad; only a gap that close to the threshold needs the exact
  // angles, so the result is that of std::atan2 everywhere.
  const float threshold = config.border_angle_rad;
  scratch.angles.resize(count);
  for (std::size_t k = 0; k < count; ++k) {
    scratch.angles[k] = fast_atan2(scratch.along_v[k], scratch.along_u[k]);
  }
  const float approx_gap = largest_gap(scratch.angles, threshold - kGapGuardRad);
  if (approx_gap > threshold + kGapGuardRad) return true;
  if (approx_gap <= threshold - kGapGuardRad) return false;
  for (std::size_t k = 0; k < count; ++k) {
    scratch.angles[k] = std::atan2(scratch.along_v[k], scratch.along_u[k]);
  }
  return largest_gap(scratch.angles, threshold) > threshold;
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
  // nothing (their 0 never beats a candidate), as in PCL. One salient-radius query per point also
  // serves the boundary test and, kept per candidate, the non-maximum suppression (both radii are
  // usually smaller): a third of the queries of one query per radius.
  std::vector<float> l3(n, 0.0f);
  // Candidate i's non-max neighbours: scratch[owner[i]].non_max[first[i], first[i] + count[i]).
  std::vector<uint32_t> first(n, 0), count(n, 0);
  std::vector<uint32_t> owner(n, 0);
  for (Scratch& s : scratch) s.non_max.clear();
  pool.parallel_for(n, kChunk, [&](std::size_t begin, std::size_t end, int worker) {
    auto& s = scratch[static_cast<std::size_t>(worker)];
    for (std::size_t i = begin; i < end; ++i) {
      search.radius(cloud.point(i), config.salient_radius_m, s.neighbors);
      float value = salient_l3(cloud, config, weight, i, s);
      if (value > 0.0f && config.border_radius_m > 0.0f &&
          is_boundary(cloud, search, normals, config, i, s)) {
        value = 0.0f;
      }
      l3[i] = value;
      if (value <= 0.0f) continue;
      first[i] = static_cast<uint32_t>(s.non_max.size());
      for_each_within(within(cloud, search, config, config.non_max_radius_m, i, s),
                      config.non_max_radius_m,
                      [&](const Neighbor& nb) { s.non_max.push_back(nb.index); });
      count[i] = static_cast<uint32_t>(s.non_max.size()) - first[i];
      owner[i] = static_cast<uint32_t>(worker);
    }
  });
  // Non-maximum suppression, written per point, so independent of the schedule.
  std::vector<uint8_t> keep(n, 0);
  pool.parallel_for(n, kChunk, [&](std::size_t begin, std::size_t end, int /*worker*/) {
    for (std::size_t i = begin; i < end; ++i) {
      if (l3[i] <= 0.0f) continue;
      if (count[i] < static_cast<std::size_t>(config.min_neighbors)) continue;
      const uint32_t* nbs = scratch[owner[i]].non_max.data() + first[i];
      bool is_max = true;
      for (uint32_t k = 0; k < count[i]; ++k) {
        const float other = l3[nbs[k]];
        if (other > l3[i] || (other == l3[i] && nbs[k] < i)) {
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
