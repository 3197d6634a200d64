#include "localizer/verify/correlative_search.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Geometry>

namespace ishot::localizer {

namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("CorrelativeSearchConfig: " + what);
}

constexpr float kMaxRangeCells = 1000.0f;  // the grid: ~2,200^2 cells (5 MB) at most

bool finite_positive(float v) { return std::isfinite(v) && v > 0.0f; }

bool is_structure(const Normals& n, std::size_t i, float max_abs_nz) {
  return n.valid[i] != 0 && std::abs(n.nz[i]) < max_abs_nz;
}

// The translations of one grid row are added kLanes at a time: 16 grid bytes widened to 16
// 16-bit sums (a score is at most 2 x max_scan_points <= 65,534). GCC and Clang vector types,
// so any target gets its widest integer vectors (SSE2 on baseline x86-64) with one source.
constexpr std::size_t kLanes = 16;
using Bytes = uint8_t __attribute__((vector_size(kLanes)));
using Sums = uint16_t __attribute__((vector_size(2 * kLanes)));
constexpr int kMaxVectors = 13;  // (2 x 100 + 1) translations a row, at most (the config's bound)

std::size_t padded(std::size_t w) { return (w + kLanes - 1) / kLanes * kLanes; }

// scores[row * stride + x] for x < stride (only x < 2K + 1 are translations; the rest sum what
// lies beyond the window and are not read) = the sum over `cells` of grid[cell + (row - K) * n +
// x - K]. One row's sums stay in registers while every point adds to them.
template <int V>
void score_rows(const uint8_t* grid, int n, int K, std::span<const int32_t> cells,
                uint16_t* scores) {
  constexpr std::size_t stride = V * kLanes;
  for (int ky = -K; ky <= K; ++ky) {
    Sums acc[V] = {};
    const std::ptrdiff_t shift = static_cast<std::ptrdiff_t>(ky) * n - K;
    for (const int32_t base : cells) {
      const uint8_t* row = grid + base + shift;
      for (int v = 0; v < V; ++v) {
        Bytes b;
        std::memcpy(&b, row + v * kLanes, sizeof b);
        acc[v] += __builtin_convertvector(b, Sums);
      }
    }
    std::memcpy(scores + static_cast<std::size_t>(ky + K) * stride, acc, sizeof acc);
  }
}

template <int... V>
constexpr auto make_score_table(std::integer_sequence<int, V...>) {
  return std::array{&score_rows<V + 1>...};
}
constexpr auto kScoreRows = make_score_table(std::make_integer_sequence<int, kMaxVectors>{});

}  // namespace

CorrelativeSearch::CorrelativeSearch(const CorrelativeSearchConfig& config) : config_(config) {
  const CorrelativeSearchConfig& c = config_;
  require(finite_positive(c.cell_m), "cell_m must be finite and > 0");
  require(std::isfinite(c.window_m) && c.window_m >= 0.0f, "window_m must be finite and >= 0");
  require(c.window_m / c.cell_m <= 100.0f, "window_m / cell_m must be <= 100");
  require(finite_positive(c.yaw_step_deg) && c.yaw_step_deg <= 180.0f,
          "yaw_step_deg must be in (0, 180]");
  require(c.max_abs_normal_z > 0.0f && c.max_abs_normal_z <= 1.0f,
          "max_abs_normal_z must be in (0, 1]");
  require(c.max_scan_points >= 1 && c.max_scan_points <= 32767,
          "max_scan_points must be in [1, 32767]");
  require(c.min_scan_points >= 1 && c.min_scan_points <= c.max_scan_points,
          "min_scan_points must be in [1, max_scan_points]");
  require(c.hypotheses >= 1, "hypotheses must be >= 1");
  require(std::isfinite(c.distinct_yaw_deg) && c.distinct_yaw_deg >= 0.0f,
          "distinct_yaw_deg must be >= 0");
  require(std::isfinite(c.distinct_m) && c.distinct_m >= 0.0f, "distinct_m must be >= 0");
}

void CorrelativeSearch::run(const Cloud& scan, const Normals& scan_normals, const Cloud& place,
                            const Normals& place_normals, const Eigen::Vector2d& centre_m,
                            std::vector<SearchPose>& out, platform::WorkerPool* pool) {
  if (scan_normals.size() != scan.size() || scan_normals.valid.size() != scan.size() ||
      place_normals.size() != place.size() || place_normals.valid.size() != place.size()) {
    throw std::invalid_argument("CorrelativeSearch::run: normals do not match their clouds");
  }
  out.clear();
  const CorrelativeSearchConfig& c = config_;
  const float max_nz = c.max_abs_normal_z;

  // The scan's structure points, every k-th of them. Beyond kMaxRangeCells the grid would be
  // too large: such points are not used.
  const float max_range = kMaxRangeCells * c.cell_m;
  std::size_t structure = 0;
  const auto usable = [&](std::size_t i) {
    const float x = scan.x[i], y = scan.y[i];
    return is_structure(scan_normals, i, max_nz) && std::isfinite(x) && std::isfinite(y) &&
           x * x + y * y <= max_range * max_range;
  };
  for (std::size_t i = 0; i < scan.size(); ++i) structure += usable(i) ? 1 : 0;
  if (structure < static_cast<std::size_t>(c.min_scan_points)) return;
  const std::size_t stride = (structure + static_cast<std::size_t>(c.max_scan_points) - 1) /
                             static_cast<std::size_t>(c.max_scan_points);
  points_.clear();
  double range = 0.0;
  for (std::size_t i = 0, k = 0; i < scan.size(); ++i) {
    if (!usable(i) || k++ % stride != 0) continue;
    points_.emplace_back(scan.x[i], scan.y[i]);
    range = std::max(range, static_cast<double>(points_.back().norm()));
  }

  // The place's grid: centre +- (window + range + 2 cells), so every moved scan point falls
  // inside it (no bounds test in the inner loop). 2 = occupied, 1 = next to an occupied cell.
  const int K = static_cast<int>(std::floor(c.window_m / c.cell_m));
  const double half = static_cast<double>(c.window_m) + range + 2.0 * c.cell_m;
  const int n = static_cast<int>(std::ceil(2.0 * half / c.cell_m)) + 1;
  const double ox = centre_m.x() - half, oy = centre_m.y() - half;
  const std::size_t cells = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
  occupied_.assign(cells, 0);
  bool any = false;
  for (std::size_t i = 0; i < place.size(); ++i) {
    if (!is_structure(place_normals, i, max_nz)) continue;
    const double gx = std::floor((place.x[i] - ox) / c.cell_m);
    const double gy = std::floor((place.y[i] - oy) / c.cell_m);
    if (!(gx >= 0 && gy >= 0 && gx < n && gy < n)) continue;  // also NaN
    occupied_[static_cast<std::size_t>(gy) * n + static_cast<std::size_t>(gx)] = 1;
    any = true;
  }
  if (!any) return;
  grid_.assign(cells + kLanes, 0);  // the last row's last vector reads up to kLanes - 1 past it
  for (int y = 1; y + 1 < n; ++y) {
    for (int x = 1; x + 1 < n; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * n + x;
      if (occupied_[i] != 0) {
        grid_[i] = 2;
        continue;
      }
      uint8_t near = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) near |= occupied_[i + dy * n + dx];
      }
      grid_[i] = near;
    }
  }

  // Every yaw (split over the workers): its best translations into its own slots of best_, so
  // the result does not depend on the schedule.
  const int yaws = static_cast<int>(std::ceil(360.0 / c.yaw_step_deg - 1e-9));
  const int workers = pool != nullptr ? pool->size() : 1;
  if (scratch_.size() < static_cast<std::size_t>(workers)) scratch_.resize(workers);
  const std::size_t w = 2 * static_cast<std::size_t>(K) + 1;
  for (Scratch& s : scratch_) {
    s.scores.resize(w * padded(w));
    s.cells.resize(points_.size());
  }
  best_.assign(static_cast<std::size_t>(yaws) * static_cast<std::size_t>(c.hypotheses),
               YawBest{0, 0, 0, 0});
  auto run_yaws = [&](std::size_t begin, std::size_t end, int worker) {
    for (std::size_t k = begin; k < end; ++k) {
      search_yaw(static_cast<int>(k), n, ox, oy, centre_m, scratch_[worker]);
    }
  };
  if (pool != nullptr) {
    pool->parallel_for(static_cast<std::size_t>(yaws), 4, run_yaws);
  } else {
    run_yaws(0, static_cast<std::size_t>(yaws), 0);
  }
  ranked_.clear();
  for (const YawBest& b : best_) {
    if (b.score > 0) ranked_.push_back(b);
  }

  // The best of those, each distinct from the ones taken before it.
  std::stable_sort(ranked_.begin(), ranked_.end(),
                   [](const YawBest& a, const YawBest& b) { return a.score > b.score; });
  const double distinct_yaw = c.distinct_yaw_deg * std::numbers::pi / 180.0;
  const double step_rad = c.yaw_step_deg * std::numbers::pi / 180.0;
  for (const YawBest& b : ranked_) {
    if (out.size() >= static_cast<std::size_t>(c.hypotheses)) break;
    SearchPose p{centre_m.x() + b.kx * static_cast<double>(c.cell_m),
                 centre_m.y() + b.ky * static_cast<double>(c.cell_m), b.yaw * step_rad, b.score};
    const bool distinct = std::all_of(out.begin(), out.end(), [&](const SearchPose& q) {
      const double dyaw = std::abs(std::remainder(p.yaw_rad - q.yaw_rad, 2 * std::numbers::pi));
      return dyaw >= distinct_yaw || std::hypot(p.x_m - q.x_m, p.y_m - q.y_m) >= c.distinct_m;
    });
    if (distinct) out.push_back(p);
  }
}

// Yaw k: each point's cell at the centre, every translation's score (score_rows), then this
// yaw's best translations into best_[k * hypotheses ...], each one's neighbourhood (distinct_m)
// cleared before the next is taken: a wall scores a ridge along itself, and its peaks are
// different ICP starts. Ties go to the first in row-major order.
void CorrelativeSearch::search_yaw(int k, int n, double ox, double oy,
                                   const Eigen::Vector2d& centre_m, Scratch& s) {
  const CorrelativeSearchConfig& c = config_;
  const int K = static_cast<int>(std::floor(c.window_m / c.cell_m));
  const int w = 2 * K + 1;
  const std::size_t stride = padded(static_cast<std::size_t>(w));
  const double step_rad = c.yaw_step_deg * std::numbers::pi / 180.0;
  const double co = std::cos(k * step_rad), si = std::sin(k * step_rad);
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const double u = co * points_[i].x() - si * points_[i].y() + centre_m.x() - ox;
    const double v = si * points_[i].x() + co * points_[i].y() + centre_m.y() - oy;
    s.cells[i] = static_cast<int32_t>(std::floor(v / c.cell_m)) * n +
                 static_cast<int32_t>(std::floor(u / c.cell_m));
  }
  kScoreRows[stride / kLanes - 1](grid_.data(), n, K, s.cells, s.scores.data());
  const int clear = static_cast<int>(std::ceil(c.distinct_m / c.cell_m));
  YawBest* slots = best_.data() + static_cast<std::size_t>(k) * c.hypotheses;
  for (int h = 0; h < c.hypotheses; ++h) {
    uint16_t top = 0;
    int px = 0, py = 0;
    for (int y = 0; y < w; ++y) {
      const uint16_t* row = s.scores.data() + static_cast<std::size_t>(y) * stride;
      for (int x = 0; x < w; ++x) {
        if (row[x] > top) {
          top = row[x];
          px = x;
          py = y;
        }
      }
    }
    if (top == 0) break;
    slots[h] = {top, k, px - K, py - K};
    for (int y = std::max(0, py - clear); y <= std::min(w - 1, py + clear); ++y) {
      uint16_t* row = s.scores.data() + static_cast<std::size_t>(y) * stride;
      std::fill(row + std::max(0, px - clear), row + std::min(w - 1, px + clear) + 1, 0);
    }
  }
}

Eigen::Matrix3d level_rotation(const Normals& normals, float min_tilt_deg) {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  for (const double cone_deg : {40.0, 20.0, 10.0}) {
    const double min_dot = std::cos(cone_deg * std::numbers::pi / 180.0);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < normals.size(); ++i) {
      if (normals.valid[i] == 0) continue;
      const Eigen::Vector3d n(normals.nx[i], normals.ny[i], normals.nz[i]);
      if (n.dot(up) >= min_dot) sum += n;
    }
    if (!(sum.norm() > 0.0)) return Eigen::Matrix3d::Identity();
    up = sum.normalized();
  }
  const double tilt_deg = std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180.0 / std::numbers::pi;
  if (tilt_deg < min_tilt_deg) return Eigen::Matrix3d::Identity();
  return Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

}  // namespace ishot::localizer
