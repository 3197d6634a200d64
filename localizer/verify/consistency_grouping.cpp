#include "localizer/verify/consistency_grouping.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace ishot::localizer {

const char* to_string(GroupingStatus status) noexcept {
  switch (status) {
    case GroupingStatus::kFound:
      return "found";
    case GroupingStatus::kTooFewCorrespondences:
      return "too few correspondences";
    case GroupingStatus::kNoConsistentCluster:
      return "no consistent cluster";
    case GroupingStatus::kDegenerate:
      return "degenerate (collinear) cluster";
  }
  return "unknown";
}

namespace {

// Sort key: best descriptor distance first; ties by query row, target row, then input index,
// so the order depends on the correspondences only, not on how they were produced.
struct Key {
  float dist;
  uint32_t query, target, index;
  bool operator<(const Key& o) const noexcept {
    if (dist != o.dist) return dist < o.dist;
    if (query != o.query) return query < o.query;
    if (target != o.target) return target < o.target;
    return index < o.index;
  }
};

struct Hypothesis {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int inliers = 0;
  double sse = 0.0;  // sum of squared inlier residuals, m^2
  // More inliers wins; at equal count a residual sum smaller by more than rounding noise
  // (1e-9 m^2), so that equal fits of equal sets keep the earlier (better descriptor) one.
  [[nodiscard]] bool better_than(const Hypothesis& o) const noexcept {
    return inliers != o.inliers ? inliers > o.inliers : sse < o.sse - 1e-9;
  }
};

// The working memory of ConsistencyGrouping, sized once in its constructor.
struct ScratchData {
  std::vector<Key> heap;                // the best max_correspondences, then sorted
  std::vector<Eigen::Vector3d> s, m;    // positions in sorted order
  std::vector<uint32_t> query, target;  // keypoint rows in sorted order
  std::vector<uint64_t> consistent;     // N rows x W words: bit q of row p = p, q compatible
  std::vector<uint64_t> reordered;      // the same, permuted (GroupingOrder::kConsistency)
  std::vector<uint32_t> order;          // that permutation: new position -> old
  std::vector<Key> heap_copy;           // copies for permuting in place
  std::vector<Eigen::Vector3d> vector_copy;
  std::vector<uint32_t> row_copy;
  std::vector<uint64_t> candidate;       // W words: compatible with every member so far
  std::vector<uint32_t> members;         // the current cluster, sorted positions
  std::vector<uint32_t> inliers, trial;  // inliers of the current cluster's hypothesis
  std::vector<uint32_t> best_inliers;    // of the best cluster so far
  std::vector<uint8_t> covered;          // inlier of an evaluated cluster: no longer a seed
  // One-to-one inliers over all correspondences: query_group[p] / target_group[p] = the first
  // sorted position with the same scan / place keypoint; *_used marks a group already counted.
  std::vector<uint32_t> query_group, target_group, by_key;
  std::vector<uint8_t> query_used, target_used;
};

// Kabsch / Umeyama without scale (Umeyama 1991, eq. 39-41): R = V diag(1, 1, det(V U^T)) U^T
// from the SVD of the cross-covariance, which keeps R a rotation when the points are mirrored
// or planar. Centroids first (two passes) so that 100 m offsets lose no precision.
void fit_rigid(const std::vector<Eigen::Vector3d>& s, const std::vector<Eigen::Vector3d>& m,
               const uint32_t* idx, std::size_t n, Hypothesis& h) noexcept {
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cm = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    cs += s[idx[i]];
    cm += m[idx[i]];
  }
  cs /= static_cast<double>(n);
  cm /= static_cast<double>(n);
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) H += (s[idx[i]] - cs) * (m[idx[i]] - cm).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  h.R = svd.matrixV() * D * svd.matrixU().transpose();
  h.t = cm - h.R * cs;
}

// The rotation of a triple without an SVD (the TRIAD construction, Shuster & Oh 1981): an
// orthonormal frame from each triangle, R = F_m F_s^T, t through the centroids. Exact without
// noise; with noise it is a hypothesis only, the refit is least squares. The caller has checked
// that the source triangle is not degenerate; a degenerate target one gives no rotation (false).
bool fit_triple(const std::vector<Eigen::Vector3d>& s, const std::vector<Eigen::Vector3d>& m,
                const uint32_t (&idx)[3], Hypothesis& h) noexcept {
  auto frame = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  Eigen::Matrix3d& F) {
    const Eigen::Vector3d e1 = b - a, n = e1.cross(c - a);
    const double l1 = e1.norm(), ln = n.norm();
    if (!(l1 > 1e-9) || !(ln > 1e-9 * l1)) return false;
    F.col(0) = e1 / l1;
    F.col(2) = n / ln;
    F.col(1) = F.col(2).cross(F.col(0));
    return true;
  };
  Eigen::Matrix3d Fs, Fm;
  if (!frame(s[idx[0]], s[idx[1]], s[idx[2]], Fs) || !frame(m[idx[0]], m[idx[1]], m[idx[2]], Fm)) {
    return false;
  }
  h.R = Fm * Fs.transpose();
  h.t = (m[idx[0]] + m[idx[1]] + m[idx[2]] - h.R * (s[idx[0]] + s[idx[1]] + s[idx[2]])) / 3.0;
  return true;
}

// Counts the members within `inlier2` (squared metres) under h; writes them to `out` if given.
void score(const std::vector<Eigen::Vector3d>& s, const std::vector<Eigen::Vector3d>& m,
           const std::vector<uint32_t>& members, double inlier2, Hypothesis& h,
           std::vector<uint32_t>* out) noexcept {
  h.inliers = 0;
  h.sse = 0.0;
  std::size_t n = 0;
  for (const uint32_t p : members) {
    const double r2 = (h.R * s[p] + h.t - m[p]).squaredNorm();
    if (r2 < inlier2) {
      ++h.inliers;
      h.sse += r2;
      if (out != nullptr) (*out)[n++] = p;
    }
  }
}

// Like score(), over all n sorted positions, one-to-one: in descriptor order, a correspondence
// within the distance counts unless its scan or place keypoint was counted already. This gives
// back the correct correspondences that a loose greedy cluster lost to an earlier wrong one.
void score_all(ScratchData& sc, std::size_t n, double inlier2, Hypothesis& h,
               std::vector<uint32_t>& out) noexcept {
  std::fill_n(sc.query_used.begin(), n, uint8_t{0});
  std::fill_n(sc.target_used.begin(), n, uint8_t{0});
  h.inliers = 0;
  h.sse = 0.0;
  for (std::size_t p = 0; p < n; ++p) {
    if (sc.query_used[sc.query_group[p]] != 0 || sc.target_used[sc.target_group[p]] != 0) continue;
    const double r2 = (h.R * sc.s[p] + h.t - sc.m[p]).squaredNorm();
    if (r2 < inlier2) {
      sc.query_used[sc.query_group[p]] = 1;
      sc.target_used[sc.target_group[p]] = 1;
      out[static_cast<std::size_t>(h.inliers++)] = static_cast<uint32_t>(p);
      h.sse += r2;
    }
  }
}

// group[p] = the first sorted position whose key(p) is the same (by_key is scratch).
template <class KeyOf>
void group_by(std::size_t n, KeyOf key, std::vector<uint32_t>& by_key,
              std::vector<uint32_t>& group) noexcept {
  for (std::size_t p = 0; p < n; ++p) by_key[p] = static_cast<uint32_t>(p);
  std::sort(by_key.begin(), by_key.begin() + static_cast<std::ptrdiff_t>(n),
            [&](uint32_t a, uint32_t b) { return key(a) != key(b) ? key(a) < key(b) : a < b; });
  for (std::size_t i = 0; i < n; ++i) {
    const bool first = i == 0 || key(by_key[i]) != key(by_key[i - 1]);
    group[by_key[i]] = first ? by_key[i] : group[by_key[i - 1]];
  }
}

// Second principal standard deviation of the points (m): ~0 when they lie on a line, where the
// rotation about that line is not determined.
double lateral_spread(const std::vector<Eigen::Vector3d>& s, const uint32_t* idx,
                      std::size_t n) noexcept {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) c += s[idx[i]];
  c /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) cov += (s[idx[i]] - c) * (s[idx[i]] - c).transpose();
  cov /= static_cast<double>(n);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eig.eigenvalues()(1)));  // ascending
}

// Height of triangle (a, b, c) over its longest side: small for nearly collinear triples.
double triangle_height(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                       const Eigen::Vector3d& c) noexcept {
  const double longest = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
  return longest > 0.0 ? (b - a).cross(c - a).norm() / longest : 0.0;
}

// Renumbers the n sorted positions by consistency degree (most compatible partners first, ties
// in descriptor order), so that seeds and joins below follow the degree: the greedy
// maximum-clique heuristic. Permutes every per-position array and the compatibility matrix.
void order_by_consistency(ScratchData& sc, std::size_t n, std::size_t words) noexcept {
  std::vector<uint32_t>& order = sc.order;
  for (std::size_t p = 0; p < n; ++p) order[p] = static_cast<uint32_t>(p);
  const auto degree = [&](uint32_t p) {
    int d = 0;
    const uint64_t* row = sc.consistent.data() + static_cast<std::size_t>(p) * words;
    for (std::size_t w = 0; w < words; ++w) d += std::popcount(row[w]);
    return d;
  };
  // Degrees once (by_key as scratch: it is refilled by group_by afterwards).
  for (std::size_t p = 0; p < n; ++p)
    sc.by_key[p] = static_cast<uint32_t>(degree(static_cast<uint32_t>(p)));
  std::sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(n),
            [&](uint32_t a, uint32_t b) {
              return sc.by_key[a] != sc.by_key[b] ? sc.by_key[a] > sc.by_key[b] : a < b;
            });
  std::fill_n(sc.reordered.begin(), n * words, uint64_t{0});
  for (std::size_t i = 0; i < n; ++i) {
    const uint64_t* old_row = sc.consistent.data() + static_cast<std::size_t>(order[i]) * words;
    uint64_t* row = sc.reordered.data() + i * words;
    for (std::size_t j = 0; j < n; ++j) {
      if ((old_row[order[j] / 64] >> (order[j] % 64)) & 1u) row[j / 64] |= uint64_t{1} << (j % 64);
    }
  }
  std::swap(sc.consistent, sc.reordered);
  const auto permute = [&](auto& v, auto& copy) {
    std::copy_n(v.begin(), n, copy.begin());
    for (std::size_t i = 0; i < n; ++i) v[i] = copy[order[i]];
  };
  permute(sc.heap, sc.heap_copy);
  permute(sc.s, sc.vector_copy);
  permute(sc.m, sc.vector_copy);
  permute(sc.query, sc.row_copy);
  permute(sc.target, sc.row_copy);
  group_by(
      n, [&](uint32_t p) { return sc.query[p]; }, sc.by_key, sc.query_group);
  group_by(
      n, [&](uint32_t p) { return sc.target[p]; }, sc.by_key, sc.target_group);
}

}  // namespace

struct ConsistencyGrouping::Scratch : ScratchData {};

ConsistencyGrouping::ConsistencyGrouping(const GroupingConfig& config)
    : config_(config), scratch_(std::make_unique<Scratch>()) {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("GroupingConfig." + what);
  };
  if (!(config.consensus_resolution_m > 0.0f)) fail("consensus_resolution_m must be > 0");
  if (config.min_cluster_size < 3) fail("min_cluster_size must be >= 3 (a rigid fit needs 3)");
  if (config.max_seeds < 1) fail("max_seeds must be >= 1");
  if (config.max_correspondences < config.min_cluster_size) {
    fail("max_correspondences must be >= min_cluster_size");
  }
  if (!(config.inlier_distance_m > 0.0f)) fail("inlier_distance_m must be > 0");
  if (config.sample_members < 0) fail("sample_members must be >= 0 (0 = whole-cluster fit only)");
  if (config.refit_iterations < 0) fail("refit_iterations must be >= 0");
  if (!(config.min_spread_m >= 0.0f)) fail("min_spread_m must be >= 0");
  const auto n = static_cast<std::size_t>(config.max_correspondences);
  const std::size_t words = (n + 63) / 64;
  Scratch& sc = *scratch_;
  sc.heap.reserve(n);
  sc.s.resize(n);
  sc.m.resize(n);
  sc.query.resize(n);
  sc.target.resize(n);
  sc.consistent.resize(n * words);
  if (config.order == GroupingOrder::kConsistency) {
    sc.reordered.resize(n * words);
    sc.order.resize(n);
    sc.heap_copy.resize(n);
    sc.vector_copy.resize(n);
    sc.row_copy.resize(n);
  }
  sc.candidate.resize(words);
  sc.members.reserve(n);
  sc.inliers.resize(n);
  sc.trial.resize(n);
  sc.best_inliers.resize(n);
  sc.covered.resize(n);
  sc.query_group.resize(n);
  sc.target_group.resize(n);
  sc.by_key.resize(n);
  sc.query_used.resize(n);
  sc.target_used.resize(n);
}

ConsistencyGrouping::~ConsistencyGrouping() = default;
ConsistencyGrouping::ConsistencyGrouping(ConsistencyGrouping&&) noexcept = default;
ConsistencyGrouping& ConsistencyGrouping::operator=(ConsistencyGrouping&&) noexcept = default;

void ConsistencyGrouping::run(std::span<const Eigen::Vector3f> source,
                              std::span<const Eigen::Vector3f> target,
                              std::span<const Correspondence> correspondences,
                              GroupingResult& out) {
  for (const Correspondence& c : correspondences) {
    if (c.query >= source.size() || c.target >= target.size()) {
      throw std::out_of_range("ConsistencyGrouping::run: correspondence (" +
                              std::to_string(c.query) + ", " + std::to_string(c.target) +
                              ") outside " + std::to_string(source.size()) + " source / " +
                              std::to_string(target.size()) + " target points");
    }
  }
  out.status = GroupingStatus::kNoConsistentCluster;
  out.T_target_source = Eigen::Isometry3d::Identity();
  out.inliers.clear();
  out.cluster_size = 0;
  out.rms_m = 0.0;
  out.clusters_evaluated = 0;
  out.max_inliers = 0;
  const auto min_size = static_cast<std::size_t>(config_.min_cluster_size);
  if (correspondences.size() < min_size) {
    out.status = GroupingStatus::kTooFewCorrespondences;
    return;
  }
  Scratch& sc = *scratch_;

  // The best max_correspondences by descriptor distance: a bounded max-heap (no allocation).
  const auto cap = static_cast<std::size_t>(config_.max_correspondences);
  sc.heap.clear();
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    const Key key{std::isfinite(c.descriptor_dist) ? c.descriptor_dist
                                                   : std::numeric_limits<float>::infinity(),
                  c.query, c.target, static_cast<uint32_t>(i)};
    if (sc.heap.size() < cap) {
      sc.heap.push_back(key);
      std::push_heap(sc.heap.begin(), sc.heap.end());
    } else if (key < sc.heap.front()) {
      std::pop_heap(sc.heap.begin(), sc.heap.end());
      sc.heap.back() = key;
      std::push_heap(sc.heap.begin(), sc.heap.end());
    }
  }
  std::sort_heap(sc.heap.begin(), sc.heap.end());
  const std::size_t n = sc.heap.size();
  for (std::size_t p = 0; p < n; ++p) {
    const Key& k = sc.heap[p];
    sc.s[p] = source[k.query].cast<double>();
    sc.m[p] = target[k.target].cast<double>();
    sc.query[p] = k.query;
    sc.target[p] = k.target;
    sc.covered[p] = 0;
  }
  group_by(
      n, [&](uint32_t p) { return sc.query[p]; }, sc.by_key, sc.query_group);
  group_by(
      n, [&](uint32_t p) { return sc.target[p]; }, sc.by_key, sc.target_group);

  // Pairwise compatibility (Chen & Bhanu 2007): a rigid motion keeps distances, so two correct
  // correspondences satisfy | ||s_p - s_q|| - ||m_p - m_q|| | < resolution. Sharing a scan or a
  // place keypoint is incompatible: a cluster is one-to-one.
  const std::size_t words = (n + 63) / 64;
  std::fill_n(sc.consistent.begin(), n * words, uint64_t{0});
  const double resolution = config_.consensus_resolution_m;
  for (std::size_t p = 0; p < n; ++p) {
    uint64_t* row_p = sc.consistent.data() + p * words;
    for (std::size_t q = p + 1; q < n; ++q) {
      if (sc.query[p] == sc.query[q] || sc.target[p] == sc.target[q]) continue;
      const double ds = (sc.s[p] - sc.s[q]).norm();
      const double dm = (sc.m[p] - sc.m[q]).norm();
      if (std::abs(ds - dm) < resolution) {
        row_p[q / 64] |= uint64_t{1} << (q % 64);
        sc.consistent[q * words + p / 64] |= uint64_t{1} << (p % 64);
      }
    }
  }

  if (config_.order == GroupingOrder::kConsistency) order_by_consistency(sc, n, words);

  const double inlier2 = static_cast<double>(config_.inlier_distance_m) * config_.inlier_distance_m;
  const double min_spread = config_.min_spread_m;
  Hypothesis best;
  std::size_t best_count = 0;
  int best_cluster = 0;
  bool any_degenerate = false;
  int seeds = 0;
  for (std::size_t seed = 0; seed < n && seeds < config_.max_seeds; ++seed) {
    if (sc.covered[seed] != 0) continue;
    ++seeds;
    sc.covered[seed] = 1;
    // Greedy consensus in sorted order: the lowest compatible position joins, and the candidate
    // set shrinks to what is compatible with it too, so every member is compatible with all.
    sc.members.clear();
    sc.members.push_back(static_cast<uint32_t>(seed));
    std::copy_n(sc.consistent.begin() + static_cast<std::ptrdiff_t>(seed * words), words,
                sc.candidate.begin());
    for (std::size_t w = 0; w < words;) {
      if (sc.candidate[w] == 0) {
        ++w;
        continue;
      }
      const auto p = static_cast<uint32_t>(w * 64 + std::countr_zero(sc.candidate[w]));
      sc.members.push_back(p);
      const uint64_t* row = sc.consistent.data() + static_cast<std::size_t>(p) * words;
      for (std::size_t v = w; v < words; ++v) sc.candidate[v] &= row[v];
    }
    if (sc.members.size() < min_size) continue;
    ++out.clusters_evaluated;

    // Hypotheses: the whole cluster, then triples of its best members (the cluster may hold
    // wrong correspondences up to the resolution, which the triples' inlier counts expose).
    Hypothesis cluster_best;
    fit_rigid(sc.s, sc.m, sc.members.data(), sc.members.size(), cluster_best);
    score(sc.s, sc.m, sc.members, inlier2, cluster_best, nullptr);
    const std::size_t sample =
        std::min(sc.members.size(), static_cast<std::size_t>(config_.sample_members));
    for (std::size_t a = 0; a < sample; ++a) {
      for (std::size_t b = a + 1; b < sample; ++b) {
        for (std::size_t c = b + 1; c < sample; ++c) {
          const uint32_t triple[3] = {sc.members[a], sc.members[b], sc.members[c]};
          if (triangle_height(sc.s[triple[0]], sc.s[triple[1]], sc.s[triple[2]]) < min_spread) {
            continue;
          }
          Hypothesis h;
          if (!fit_triple(sc.s, sc.m, triple, h)) continue;
          score(sc.s, sc.m, sc.members, inlier2, h, nullptr);
          if (h.better_than(cluster_best)) cluster_best = h;
        }
      }
    }
    // Inliers among all correspondences, then refits on them while that gains inliers (or, at
    // equal count, lowers the residual).
    score_all(sc, n, inlier2, cluster_best, sc.inliers);
    for (int it = 0; it < config_.refit_iterations && cluster_best.inliers >= 3; ++it) {
      Hypothesis refit;
      fit_rigid(sc.s, sc.m, sc.inliers.data(), static_cast<std::size_t>(cluster_best.inliers),
                refit);
      score_all(sc, n, inlier2, refit, sc.trial);
      if (!refit.better_than(cluster_best)) break;
      cluster_best = refit;
      std::swap(sc.inliers, sc.trial);
    }
    const auto count = static_cast<std::size_t>(cluster_best.inliers);
    out.max_inliers = std::max(out.max_inliers, cluster_best.inliers);
    for (std::size_t i = 0; i < count; ++i) sc.covered[sc.inliers[i]] = 1;
    if (count < min_size) continue;
    if (lateral_spread(sc.s, sc.inliers.data(), count) < min_spread) {
      any_degenerate = true;
      continue;
    }
    if (best_count == 0 || cluster_best.better_than(best)) {
      best = cluster_best;
      best_count = count;
      best_cluster = static_cast<int>(sc.members.size());
      std::copy_n(sc.inliers.begin(), count, sc.best_inliers.begin());
    }
  }

  if (best_count == 0) {
    out.status =
        any_degenerate ? GroupingStatus::kDegenerate : GroupingStatus::kNoConsistentCluster;
    return;
  }
  out.status = GroupingStatus::kFound;
  out.T_target_source.linear() = best.R;
  out.T_target_source.translation() = best.t;
  out.cluster_size = best_cluster;
  out.rms_m = std::sqrt(best.sse / static_cast<double>(best_count));
  out.inliers.resize(best_count);
  for (std::size_t i = 0; i < best_count; ++i) out.inliers[i] = sc.heap[sc.best_inliers[i]].index;
  std::sort(out.inliers.begin(), out.inliers.end());
}

}  // namespace ishot::localizer
