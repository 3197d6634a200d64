#include "localizer/match/matcher.hpp"

#include "localizer/match/dot_products.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Core>

namespace ishot::localizer {
namespace {

using RowMatrixf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstRowMap = Eigen::Map<const RowMatrixf>;

double squared_norm(const float* v, int dims) noexcept {
  double sum = 0.0;
  for (int k = 0; k < dims; ++k) sum += static_cast<double>(v[k]) * static_cast<double>(v[k]);
  return sum;
}

// The reference distance every result is defined by: sequential double sum.
double exact_dist2(const float* q, const float* d, int dims) noexcept {
  double sum = 0.0;
  for (int k = 0; k < dims; ++k) {
    const double diff = static_cast<double>(q[k]) - static_cast<double>(d[k]);
    sum += diff * diff;
  }
  return sum;
}

struct Ranked {
  double dist2;
  uint32_t row;
};

// Lower distance first, then lower row: the deterministic tie-break.
bool before(const Ranked& a, const Ranked& b) noexcept {
  return a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.row < b.row);
}

void offer(const Ranked& r, Ranked& first, Ranked& second) noexcept {
  if (before(r, first)) {
    second = first;
    first = r;
  } else if (before(r, second)) {
    second = r;
  }
}

Match2 to_match(const Ranked& first, const Ranked& second) noexcept {
  Match2 m;
  if (first.row != kNoRow) {
    m.best = first.row;
    m.best_dist = static_cast<float>(std::sqrt(first.dist2));
  }
  if (second.row != kNoRow) {
    m.second = second.row;
    m.second_dist = static_cast<float>(std::sqrt(second.dist2));
  }
  return m;
}

constexpr Ranked kNone{std::numeric_limits<double>::infinity(), kNoRow};

// Query tiles of at most this many rows use the small-batch kernel (when the CPU has AVX2+FMA).
constexpr std::size_t kKernelMaxQueries = 32;

}  // namespace

DescriptorDatabase::DescriptorDatabase(int dims) : dims_(dims) {
  if (dims <= 0) throw std::invalid_argument("DescriptorDatabase: dims must be > 0");
}

DescriptorDatabase::DescriptorDatabase(int dims, std::span<const float> rows,
                                       std::span<const uint8_t> status,
                                       std::vector<DatabaseEntry> entries)
    : DescriptorDatabase(dims) {
  const auto d = static_cast<std::size_t>(dims);
  if (rows.size() != status.size() * d || entries.size() != status.size()) {
    throw std::invalid_argument("DescriptorDatabase view: " + std::to_string(rows.size()) +
                                " values, " + std::to_string(status.size()) + " statuses and " +
                                std::to_string(entries.size()) + " entries for " +
                                std::to_string(dims) + " dims");
  }
  view_ = rows.data();
  entries_ = std::move(entries);
  norms2_.resize(status.size());
  for (std::size_t i = 0; i < status.size(); ++i) {
    if (static_cast<FeatureStatus>(status[i]) != FeatureStatus::kOk) {
      norms2_[i] = kInf;
      continue;
    }
    norms2_[i] = static_cast<float>(squared_norm(rows.data() + i * d, dims));
    max_norm2_ = std::max(max_norm2_, norms2_[i]);
  }
}

void DescriptorDatabase::add(const DescriptorBlock& block, std::span<const DatabaseEntry> entries) {
  if (view_ != nullptr) throw std::logic_error("DescriptorDatabase::add: the database is a view");
  if (block.rows() == 0) return;
  if (block.dims() != dims_) {
    throw std::invalid_argument("DescriptorDatabase::add: block has " +
                                std::to_string(block.dims()) + " dims, database " +
                                std::to_string(dims_));
  }
  if (entries.size() != block.rows()) {
    throw std::invalid_argument("DescriptorDatabase::add: " + std::to_string(entries.size()) +
                                " entries for " + std::to_string(block.rows()) + " rows");
  }
  // No reserve here: insert() grows geometrically, an exact reserve per call copies the whole
  // database on every add (228 places x 260 rows x 1344 dims: 21.8 s against 0.44 s, measured).
  for (std::size_t i = 0; i < block.rows(); ++i) {
    if (block.status(i) != FeatureStatus::kOk) continue;
    const auto r = block.row(i);
    values_.insert(values_.end(), r.begin(), r.end());
    const auto n2 = static_cast<float>(squared_norm(r.data(), dims_));
    norms2_.push_back(n2);
    max_norm2_ = std::max(max_norm2_, n2);
    entries_.push_back(entries[i]);
  }
}

void DescriptorDatabase::add_place(const DescriptorBlock& block, uint32_t place_id) {
  std::vector<DatabaseEntry> entries(block.rows());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    entries[i] = {place_id, static_cast<uint32_t>(i)};
  }
  add(block, entries);
}

std::span<const float> DescriptorDatabase::row(std::size_t row) const noexcept {
  return {data() + row * static_cast<std::size_t>(dims_), static_cast<std::size_t>(dims_)};
}

struct Matcher::Scratch {
  RowMatrixf products;            // query_tile x db_tile: q . d
  std::vector<float> cand_value;  // query_tile x candidates: ||d||^2 - 2 q.d, ascending
  std::vector<uint32_t> cand_row;
  std::vector<int> cand_count;
  std::size_t fallbacks = 0;
};

Matcher::Matcher(const MatcherConfig& config, int workers)
    : config_(config), use_kernel_(config.allow_simd && dot_kernel_available()) {
  if (config.query_tile < 1 || config.db_tile < 1 || config.candidates < 2 || workers < 1) {
    throw std::invalid_argument(
        "Matcher: query_tile, db_tile and workers must be >= 1 and candidates >= 2");
  }
  scratch_.resize(static_cast<std::size_t>(workers));
  const auto q = static_cast<std::size_t>(config.query_tile);
  const auto k = static_cast<std::size_t>(config.candidates);
  for (auto& s : scratch_) {
    s.products.resize(config.query_tile, config.db_tile);
    s.cand_value.resize(q * k);
    s.cand_row.resize(q * k);
    s.cand_count.resize(q);
  }
}

Matcher::~Matcher() = default;
Matcher::Matcher(Matcher&&) noexcept = default;
Matcher& Matcher::operator=(Matcher&&) noexcept = default;

void Matcher::match(const DescriptorDatabase& db, const DescriptorBlock& queries,
                    platform::WorkerPool& pool, std::vector<Match2>& out) {
  const std::size_t nq = queries.rows();
  out.assign(nq, Match2{});
  fallbacks_ = 0;
  if (nq == 0) return;
  if (queries.dims() != db.dims()) {
    throw std::invalid_argument("Matcher::match: queries have " + std::to_string(queries.dims()) +
                                " dims, database " + std::to_string(db.dims()));
  }
  if (pool.size() > static_cast<int>(scratch_.size())) {
    throw std::invalid_argument("Matcher::match: pool has " + std::to_string(pool.size()) +
                                " workers, the matcher was built for " +
                                std::to_string(scratch_.size()));
  }
  const std::size_t nd = db.size();
  if (nd == 0) return;

  const int dims = db.dims();
  const auto k_max = static_cast<std::size_t>(config_.candidates);
  const auto db_tile = static_cast<std::size_t>(config_.db_tile);
  const ConstRowMap all_db(db.data(), static_cast<Eigen::Index>(nd), dims);
  const std::span<const float> d_norms2 = db.squared_norms();
  // Bound on |approximate - exact| of ||q-d||^2 for any summation order of the float products:
  // gamma_n * (||q||^2 + ||d||^2) for q.d plus a few roundings of the sums (Higham, Accuracy and
  // Stability of Numerical Algorithms, 2nd ed., eq. 3.5); FLT_EPSILON = 2u gives a factor 2 slack.
  // It covers Eigen's blocked sums and the small-batch kernel alike: there each product enters
  // one of 8 FMA chains of dims / 8 steps (exact products, one rounding per step), then 3 adds,
  // so no term sees more than dims / 8 + 3 <= dims + 8 roundings.
  const double error_scale = static_cast<double>(dims + 8) * FLT_EPSILON;

  for (auto& s : scratch_) s.fallbacks = 0;

  // Approximate values ||d||^2 - 2 q.d of database rows [d0, d0 + m) for queries [begin, end),
  // merged into s's ascending candidate lists (list i for query begin + i).
  auto collect = [&](Scratch& s, std::size_t begin, std::size_t end, std::size_t d0,
                     std::size_t d_count) {
    const auto n = static_cast<Eigen::Index>(end - begin);
    const auto m = static_cast<Eigen::Index>(d_count);
    const ConstRowMap q_block(queries.row(begin).data(), n, dims);
    auto products = s.products.topLeftCorner(n, m);
    if (use_kernel_ && end - begin <= kKernelMaxQueries) {
      dot_kernel(q_block.data(), end - begin, db.row(d0).data(), d_count,
                 static_cast<std::size_t>(dims), s.products.data(),
                 static_cast<std::size_t>(s.products.outerStride()));
    } else {
      products.noalias() =
          q_block * all_db.middleRows(static_cast<Eigen::Index>(d0), m).transpose();
    }
    for (std::size_t i = 0; i < end - begin; ++i) {
      if (queries.status(begin + i) != FeatureStatus::kOk) continue;
      float* value = s.cand_value.data() + i * k_max;
      uint32_t* row = s.cand_row.data() + i * k_max;
      int& count = s.cand_count[i];
      float worst = count == static_cast<int>(k_max) ? value[k_max - 1]
                                                     : std::numeric_limits<float>::infinity();
      const float* p = products.data() + static_cast<Eigen::Index>(i) * products.outerStride();
      for (Eigen::Index j = 0; j < m; ++j) {
        const float v = d_norms2[d0 + static_cast<std::size_t>(j)] - 2.0f * p[j];
        if (!(v < worst)) continue;  // strict: an equal later row never displaces an earlier
        // Insertion into the ascending list; rows arrive in increasing order, so equal values
        // stay ordered by row.
        int pos = std::min(count, static_cast<int>(k_max) - 1);
        while (pos > 0 && value[pos - 1] > v) {
          value[pos] = value[pos - 1];
          row[pos] = row[pos - 1];
          --pos;
        }
        value[pos] = v;
        row[pos] = static_cast<uint32_t>(d0 + static_cast<std::size_t>(j));
        if (count < static_cast<int>(k_max)) ++count;
        if (count == static_cast<int>(k_max)) worst = value[k_max - 1];
      }
    }
  };

  // The exact answer of query qi from the candidate lists `lists` (entry `i` of each): exact
  // distances of every candidate, then the proof that no row outside the lists can beat the
  // exact second. A full list excludes only rows whose approximate values are >= its last one;
  // that last value must lie beyond the exact second by more than the error bound, else the
  // exact loop decides.
  auto finish = [&](std::span<const Scratch> lists, std::size_t i, std::size_t qi,
                    std::size_t& fallbacks) {
    const float* q = queries.row(qi).data();
    Ranked first = kNone;
    Ranked second = kNone;
    double last = std::numeric_limits<double>::infinity();  // min over the full lists
    for (const Scratch& s : lists) {
      const int count = s.cand_count[i];
      for (int c = 0; c < count; ++c) {
        const uint32_t r = s.cand_row[i * k_max + static_cast<std::size_t>(c)];
        offer({exact_dist2(q, db.row(r).data(), dims), r}, first, second);
      }
      if (count == static_cast<int>(k_max)) {
        last = std::min(last, static_cast<double>(s.cand_value[i * k_max + k_max - 1]));
      }
    }
    if (last != std::numeric_limits<double>::infinity()) {
      const double q2 = squared_norm(q, dims);
      const double bound = error_scale * (q2 + static_cast<double>(db.max_squared_norm()));
      if (!(q2 + last - bound > second.dist2)) {
        ++fallbacks;
        first = kNone;
        second = kNone;
        for (std::size_t r = 0; r < nd; ++r) {
          if (db.excluded(r)) continue;
          offer({exact_dist2(q, db.row(r).data(), dims), static_cast<uint32_t>(r)}, first, second);
        }
      }
    }
    out[qi] = to_match(first, second);
  };

  const auto workers = static_cast<std::size_t>(pool.size());
  if (nq <= static_cast<std::size_t>(config_.query_tile) && workers > 1) {
    // Few queries (a scan's batch): all of them form one tile and the workers split the
    // database, so that it streams from memory once per call instead of once per worker (832 MB
    // at the paper's scale, Sec. IV-B; measured in docs/matcher-bench.md). Each worker keeps its
    // own lists; they are merged per query afterwards, so the result does not depend on which
    // worker took which tile.
    for (std::size_t w = 0; w < workers; ++w) {
      std::fill_n(scratch_[w].cand_count.begin(), nq, 0);
    }
    const std::size_t tiles = (nd + db_tile - 1) / db_tile;
    pool.parallel_for(tiles, 1, [&](std::size_t begin, std::size_t end, int worker) {
      Scratch& s = scratch_[static_cast<std::size_t>(worker)];
      for (std::size_t t = begin; t < end; ++t) {
        collect(s, 0, nq, t * db_tile, std::min(db_tile, nd - t * db_tile));
      }
    });
    const std::span<const Scratch> lists(scratch_.data(), workers);
    pool.parallel_for(nq, 1, [&](std::size_t begin, std::size_t end, int worker) {
      Scratch& s = scratch_[static_cast<std::size_t>(worker)];
      for (std::size_t qi = begin; qi < end; ++qi) {
        if (queries.status(qi) == FeatureStatus::kOk) finish(lists, qi, qi, s.fallbacks);
      }
    });
  } else {
    // Many queries: compute-bound; each worker takes query tiles against the whole database.
    const std::size_t per_worker = (nq + workers - 1) / workers;
    const std::size_t q_tile =
        std::clamp<std::size_t>(per_worker, 1, static_cast<std::size_t>(config_.query_tile));
    pool.parallel_for(nq, q_tile, [&](std::size_t begin, std::size_t end, int worker) {
      Scratch& s = scratch_[static_cast<std::size_t>(worker)];
      std::fill_n(s.cand_count.begin(), end - begin, 0);
      for (std::size_t d0 = 0; d0 < nd; d0 += db_tile) {
        collect(s, begin, end, d0, std::min(db_tile, nd - d0));
      }
      const std::span<const Scratch> own(&s, 1);
      for (std::size_t i = 0; i < end - begin; ++i) {
        if (queries.status(begin + i) == FeatureStatus::kOk) finish(own, i, begin + i, s.fallbacks);
      }
    });
  }
  for (const auto& s : scratch_) fallbacks_ += s.fallbacks;
}

}  // namespace ishot::localizer
