#include "localizer/match/matcher.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {
namespace {

// Rows of non-negative histogram-like values, unit norm (as SHOT/ISHOT rows are).
DescriptorBlock random_block(std::size_t rows, int dims, uint32_t seed) {
  DescriptorBlock block(rows, dims);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (std::size_t i = 0; i < rows; ++i) {
    auto r = block.row(i);
    double n2 = 0.0;
    for (auto& v : r) {
      // Sparse like histograms when long; dense when short so that no row is all zero.
      v = (dims < 64 || u(rng) < 0.3f) ? u(rng) : 0.0f;
      n2 += static_cast<double>(v) * v;
    }
    const auto inv = static_cast<float>(1.0 / std::sqrt(std::max(n2, 1e-12)));
    for (auto& v : r) v *= inv;
  }
  return block;
}

// The plain definition: ok rows only, double sum, lower row wins ties.
std::vector<Match2> reference(const DescriptorDatabase& db, const DescriptorBlock& queries) {
  std::vector<Match2> out(queries.rows());
  for (std::size_t i = 0; i < queries.rows(); ++i) {
    if (queries.status(i) != FeatureStatus::kOk) continue;
    double d1 = INFINITY, d2 = INFINITY;
    uint32_t r1 = kNoRow, r2 = kNoRow;
    for (std::size_t r = 0; r < db.size(); ++r) {
      double s = 0.0;
      for (int k = 0; k < db.dims(); ++k) {
        const double d = static_cast<double>(queries.row(i)[k]) - db.row(r)[k];
        s += d * d;
      }
      if (s < d1) {
        d2 = d1;
        r2 = r1;
        d1 = s;
        r1 = static_cast<uint32_t>(r);
      } else if (s < d2) {
        d2 = s;
        r2 = static_cast<uint32_t>(r);
      }
    }
    if (r1 != kNoRow) out[i].best = r1, out[i].best_dist = static_cast<float>(std::sqrt(d1));
    if (r2 != kNoRow) out[i].second = r2, out[i].second_dist = static_cast<float>(std::sqrt(d2));
  }
  return out;
}

void expect_same(const std::vector<Match2>& got, const std::vector<Match2>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(got[i].best, want[i].best);
    EXPECT_EQ(got[i].second, want[i].second);
    if (want[i].best != kNoRow) {
      EXPECT_NEAR(got[i].best_dist, want[i].best_dist, 1e-4 * want[i].best_dist + 1e-7);
    }
    if (want[i].second != kNoRow) {
      EXPECT_NEAR(got[i].second_dist, want[i].second_dist, 1e-4 * want[i].second_dist + 1e-7);
    }
  }
}

struct Pools {
  platform::ThreadFactory factory;
  platform::WorkerPool one{factory, {.workers = 1}};
  platform::WorkerPool two{factory, {.workers = 2}};
  platform::WorkerPool three{factory, {.workers = 3}};
};

TEST(Matcher, EqualsDoubleLoopAcrossTilesAndPools) {
  Pools pools;
  // Tiles much smaller than the data, with ragged ends, to exercise the blocking.
  const MatcherConfig config{.query_tile = 16, .db_tile = 100, .candidates = 4};
  Matcher matcher(config, 3);
  DescriptorDatabase db(kShotDims);
  const DescriptorBlock a = random_block(700, kShotDims, 1);
  const DescriptorBlock b = random_block(333, kShotDims, 2);
  db.add_place(a, 7);
  db.add_place(b, 9);
  ASSERT_EQ(db.size(), 1033u);
  EXPECT_EQ(db.entry(700).place_id, 9u);
  EXPECT_EQ(db.entry(700).keypoint, 0u);
  DescriptorBlock queries = random_block(101, kShotDims, 3);
  // A query equal to a database row matches it at distance 0.
  std::copy(b.row(5).begin(), b.row(5).end(), queries.row(10).begin());
  const auto want = reference(db, queries);
  std::vector<Match2> got1, got3;
  matcher.match(db, queries, pools.one, got1);
  matcher.match(db, queries, pools.three, got3);
  expect_same(got1, want);
  expect_same(got3, want);
  EXPECT_EQ(got1[10].best, 705u);
  EXPECT_EQ(got1[10].best_dist, 0.0f);
  EXPECT_EQ(got1[10].tau(), 0.0f);
  for (std::size_t i = 0; i < got1.size(); ++i) {
    EXPECT_EQ(got1[i].best, got3[i].best);
    EXPECT_EQ(got1[i].best_dist, got3[i].best_dist);  // bit for bit
    EXPECT_LE(got1[i].tau(), 1.0f);
    EXPECT_GE(got1[i].tau(), 0.0f);
  }
}

TEST(Matcher, TiesGoToTheLowerRowAndFallBackToTheExactLoop) {
  Pools pools;
  Matcher matcher({.query_tile = 8, .db_tile = 7, .candidates = 2}, 3);
  DescriptorDatabase db(4);
  // Rows 2..11 identical: the two winners must be rows 2 and 3 although the approximate list
  // (2 candidates) cannot prove it on its own.
  DescriptorBlock block(12, 4);
  for (std::size_t i = 0; i < 12; ++i) {
    for (int k = 0; k < 4; ++k) block.row(i)[k] = (i >= 2) ? 0.5f : 1.0f + static_cast<float>(i);
  }
  db.add_place(block, 0);
  DescriptorBlock queries(3, 4);
  for (int k = 0; k < 4; ++k) queries.row(0)[k] = 0.5f;
  for (int k = 0; k < 4; ++k) queries.row(1)[k] = 0.4f;
  queries.row(2)[0] = 1.0f;
  for (int k = 1; k < 4; ++k) queries.row(2)[k] = 1.0f;
  std::vector<Match2> got;
  matcher.match(db, queries, pools.three, got);
  expect_same(got, reference(db, queries));
  EXPECT_EQ(got[0].best, 2u);
  EXPECT_EQ(got[0].second, 3u);
  EXPECT_EQ(got[0].tau(), 1.0f);  // both at distance 0
  EXPECT_EQ(got[1].best, 2u);
  EXPECT_EQ(got[1].second, 3u);
  EXPECT_FLOAT_EQ(got[1].tau(), 1.0f);
  EXPECT_GE(matcher.last_exact_fallbacks(), 2u);
}

TEST(Matcher, EmptyAndSingleRowDatabase) {
  Pools pools;
  Matcher matcher({}, 1);
  DescriptorDatabase db(kFpfhDims);
  const DescriptorBlock queries = random_block(5, kFpfhDims, 4);
  std::vector<Match2> got;
  matcher.match(db, queries, pools.one, got);
  ASSERT_EQ(got.size(), 5u);
  for (const auto& m : got) {
    EXPECT_FALSE(m.valid());
    EXPECT_EQ(m.second, kNoRow);
    EXPECT_EQ(m.tau(), 1.0f);
  }
  db.add_place(random_block(1, kFpfhDims, 5), 3);
  matcher.match(db, queries, pools.one, got);
  expect_same(got, reference(db, queries));
  for (const auto& m : got) {
    EXPECT_EQ(m.best, 0u);
    EXPECT_EQ(m.second, kNoRow);
    EXPECT_TRUE(std::isinf(m.second_dist));
    EXPECT_EQ(m.tau(), 1.0f);  // no second neighbour: no evidence of distinctiveness
  }
  DescriptorBlock no_queries(0, kFpfhDims);
  matcher.match(db, no_queries, pools.one, got);
  EXPECT_TRUE(got.empty());
}

TEST(Matcher, OnlyOkRowsTakePart) {
  Pools pools;
  Matcher matcher({.query_tile = 4, .db_tile = 16, .candidates = 3}, 1);
  DescriptorBlock block = random_block(40, 8, 6);
  // Non-ok rows are zero by contract; make them attractive to prove they are skipped anyway.
  block.status(3) = FeatureStatus::kDegenerateFrame;
  block.status(17) = FeatureStatus::kTooFewNeighbors;
  DescriptorBlock queries = random_block(9, 8, 7);
  std::copy(block.row(3).begin(), block.row(3).end(), queries.row(0).begin());
  queries.status(4) = FeatureStatus::kNoNormal;
  DescriptorDatabase db(8);
  std::vector<DatabaseEntry> entries(40);
  for (uint32_t i = 0; i < 40; ++i) entries[i] = {i / 10, 100 + i};
  db.add(block, entries);
  ASSERT_EQ(db.size(), 38u);
  EXPECT_EQ(db.entry(3).keypoint, 104u);   // row 3 skipped
  EXPECT_EQ(db.entry(16).keypoint, 118u);  // rows 3 and 17 skipped
  std::vector<Match2> got;
  matcher.match(db, queries, pools.one, got);
  expect_same(got, reference(db, queries));
  EXPECT_FALSE(got[4].valid());
  EXPECT_GT(got[0].best_dist, 0.0f);  // the skipped row 3 would have been at distance 0
}

// A view over rows it does not own (a mapped place database): the same matches as an owned
// database of the ok rows, row numbers mapped; the excluded (zero) rows never appear, not even
// for a query that is zero itself (every other row is then equally far: ties, the exact loop)
// or one equal to an excluded row's pre-zeroing values; a view refuses add().
TEST(Matcher, ViewOverAllRowsEqualsOwnedDatabaseOfTheOkRows) {
  Pools pools;
  const int dims = 37;
  DescriptorBlock block = random_block(300, dims, 21);
  std::vector<uint8_t> status(300, static_cast<uint8_t>(FeatureStatus::kOk));
  for (const std::size_t bad : {0u, 5u, 6u, 150u, 299u}) {
    status[bad] = static_cast<uint8_t>(FeatureStatus::kTooFewNeighbors);
    block.status(bad) = FeatureStatus::kTooFewNeighbors;
  }
  DescriptorBlock queries = random_block(12, dims, 22);
  std::copy(block.row(150).begin(), block.row(150).end(), queries.row(1).begin());
  for (std::size_t bad = 0; bad < 300; ++bad) {
    if (block.status(bad) == FeatureStatus::kOk) continue;
    std::fill(block.row(bad).begin(), block.row(bad).end(), 0.0f);  // the place db's contract
  }
  std::fill(queries.row(2).begin(), queries.row(2).end(), 0.0f);
  std::vector<DatabaseEntry> entries(300);
  std::vector<uint32_t> ok_rows;  // view row of owned row j
  for (uint32_t i = 0; i < 300; ++i) {
    entries[i] = {i / 50, i % 50};
    if (block.status(i) == FeatureStatus::kOk) ok_rows.push_back(i);
  }
  DescriptorDatabase owned(dims);
  owned.add(block, entries);
  ASSERT_EQ(owned.size(), 295u);
  const std::span<const float> values(block.row(0).data(), 300u * dims);
  DescriptorDatabase view(dims, values, status, entries);
  ASSERT_EQ(view.size(), 300u);
  EXPECT_EQ(view.data(), block.row(0).data());  // no copy
  EXPECT_TRUE(view.excluded(5));
  EXPECT_FALSE(view.excluded(7));
  EXPECT_EQ(view.max_squared_norm(), owned.max_squared_norm());
  for (const bool simd : {true, false}) {
    for (platform::WorkerPool* pool : {&pools.one, &pools.two}) {
      Matcher matcher({.query_tile = 8, .db_tile = 64, .candidates = 4, .allow_simd = simd},
                      pool->size());
      std::vector<Match2> from_view, from_owned;
      matcher.match(view, queries, *pool, from_view);
      matcher.match(owned, queries, *pool, from_owned);
      ASSERT_EQ(from_view.size(), from_owned.size());
      for (std::size_t q = 0; q < from_view.size(); ++q) {
        SCOPED_TRACE(q);
        ASSERT_TRUE(from_view[q].valid());
        EXPECT_EQ(from_view[q].best, ok_rows[from_owned[q].best]);
        EXPECT_EQ(from_view[q].second, ok_rows[from_owned[q].second]);
        EXPECT_EQ(from_view[q].best_dist, from_owned[q].best_dist);
        EXPECT_EQ(from_view[q].second_dist, from_owned[q].second_dist);
        EXPECT_TRUE(view.entry(from_view[q].best).place_id == from_view[q].best / 50);
        EXPECT_FALSE(view.excluded(from_view[q].best));
        EXPECT_FALSE(view.excluded(from_view[q].second));
      }
    }
  }
  EXPECT_THROW(view.add(block, entries), std::logic_error);
  EXPECT_THROW(DescriptorDatabase(dims, values.first(100), status, entries), std::invalid_argument);
}

TEST(Matcher, SetupErrorsThrow) {
  Pools pools;
  EXPECT_THROW(Matcher({.candidates = 1}, 1), std::invalid_argument);
  EXPECT_THROW(DescriptorDatabase(0), std::invalid_argument);
  DescriptorDatabase db(8);
  std::vector<DatabaseEntry> entries(3);
  EXPECT_THROW(db.add(random_block(4, 8, 1), entries), std::invalid_argument);
  EXPECT_THROW(db.add_place(random_block(4, 9, 1), 0), std::invalid_argument);
  db.add_place(random_block(4, 8, 1), 0);
  Matcher matcher({}, 1);
  std::vector<Match2> got;
  EXPECT_THROW(matcher.match(db, random_block(2, 9, 1), pools.one, got), std::invalid_argument);
  EXPECT_THROW(matcher.match(db, random_block(2, 8, 1), pools.three, got), std::invalid_argument);
}

// Bit for bit: rows and distances.
void expect_identical(const std::vector<Match2>& got, const std::vector<Match2>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(got[i].best, want[i].best);
    EXPECT_EQ(got[i].second, want[i].second);
    EXPECT_EQ(got[i].best_dist, want[i].best_dist);
    EXPECT_EQ(got[i].second_dist, want[i].second_dist);
  }
}

bool cpu_has_avx2_fma() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

// A scan's batch (<= query_tile queries, so the workers split the database) through the
// small-batch kernel and through Eigen's product, on 1, 2 and 3 workers: always the plain double
// loop's answer, identical bit for bit. Dims that are not a multiple of 8 (the kernel's masked
// tail), database sizes that are not a multiple of its 4-row block or of db_tile, query counts
// that are not a multiple of its 3-query block.
TEST(Matcher, SmallBatchKernelAndEigenEqualTheDoubleLoopOnAnyWorkerCount) {
  RecordProperty("avx2_fma", cpu_has_avx2_fma() ? "yes" : "no (kernel not exercised)");
  Pools pools;
  platform::WorkerPool* pool_list[] = {&pools.one, &pools.two, &pools.three};
  for (const int dims : {33, 352, 1344, 1980}) {
    for (const std::size_t nq : {std::size_t{1}, std::size_t{17}, std::size_t{32}}) {
      SCOPED_TRACE(testing::Message() << "dims " << dims << ", queries " << nq);
      const auto seed = static_cast<uint32_t>(dims * 100 + nq);
      DescriptorBlock place_a = random_block(601, dims, seed);
      const DescriptorBlock place_b = random_block(402, dims, seed + 1);
      // Row 600 duplicates row 5: a query equal to both has two neighbours at distance 0 and
      // the lower row must come first.
      std::copy(place_a.row(5).begin(), place_a.row(5).end(), place_a.row(600).begin());
      DescriptorDatabase db(dims);
      db.add_place(place_a, 0);
      db.add_place(place_b, 1);
      ASSERT_EQ(db.size(), 1003u);
      DescriptorBlock queries = random_block(nq, dims, seed + 2);
      std::copy(place_a.row(5).begin(), place_a.row(5).end(), queries.row(0).begin());
      if (nq > 2) queries.status(2) = FeatureStatus::kTooFewNeighbors;
      const auto want = reference(db, queries);
      EXPECT_EQ(want[0].best, 5u);
      EXPECT_EQ(want[0].second, 600u);

      std::vector<Match2> first;
      for (const bool simd : {true, false}) {
        Matcher matcher({.query_tile = 32, .db_tile = 101, .candidates = 4, .allow_simd = simd}, 3);
        for (platform::WorkerPool* pool : pool_list) {
          SCOPED_TRACE(testing::Message() << "simd " << simd << ", workers " << pool->size());
          std::vector<Match2> got;
          matcher.match(db, queries, *pool, got);
          expect_same(got, want);
          if (first.empty()) {
            first = got;
          } else {
            expect_identical(got, first);
          }
        }
      }
      EXPECT_EQ(first[0].best_dist, 0.0f);
      EXPECT_EQ(first[0].second_dist, 0.0f);
      if (nq > 2) {
        EXPECT_FALSE(first[2].valid());
      }
    }
  }
}

// Distances that differ far below float resolution (1e-12 in squared distance, against an
// approximation error of ~1e-4): the approximate ranking cannot tell the rows apart, and the
// candidate proof must hand the query to the exact loop instead of returning a wrong row. The
// exact best is the last row, the second the one before it.
TEST(Matcher, NearTiesBelowFloatResolutionStayExactWithBothKernels) {
  Pools pools;
  constexpr int kDims = 1344;
  constexpr std::size_t kRows = 43;
  const DescriptorBlock base = random_block(1, kDims, 21);
  DescriptorBlock rows(kRows, kDims);
  for (std::size_t r = 0; r < kRows; ++r) {
    std::copy(base.row(0).begin(), base.row(0).end(), rows.row(r).begin());
    const std::size_t k = (r * 37) % kDims;
    rows.row(r)[k] += 1e-6f * static_cast<float>(kRows - r);
  }
  DescriptorDatabase db(kDims);
  db.add_place(rows, 0);
  DescriptorBlock queries(2, kDims);
  std::copy(base.row(0).begin(), base.row(0).end(), queries.row(0).begin());
  std::copy(base.row(0).begin(), base.row(0).end(), queries.row(1).begin());
  queries.row(1)[5] += 0.25f;  // farther, but the rows still differ from it by ~1e-6 only
  const auto want = reference(db, queries);
  ASSERT_EQ(want[0].best, kRows - 1);
  ASSERT_EQ(want[0].second, kRows - 2);
  std::vector<Match2> simd_got, eigen_got;
  for (const bool simd : {true, false}) {
    Matcher matcher({.query_tile = 32, .db_tile = 16, .candidates = 2, .allow_simd = simd}, 2);
    auto& got = simd ? simd_got : eigen_got;
    matcher.match(db, queries, pools.two, got);
    expect_same(got, want);
    EXPECT_EQ(matcher.last_exact_fallbacks(), 2u);  // neither list can prove its answer
  }
  expect_identical(simd_got, eigen_got);
}

// The paper's scale (Sec. IV-B: ~350 keypoints per place, ~300 per scan) at ISHOT's 1344 dims:
// 30,000 database rows x 300 queries. The naive loop runs on a sample of queries and must agree.
TEST(Matcher, FullSizeIsExactAndFasterThanANaiveLoop) {
  Pools pools;
  constexpr std::size_t kDbRows = 30000, kQueries = 300, kNaiveSample = 10;
  DescriptorDatabase db(kIshotDims);
  db.add_place(random_block(kDbRows, kIshotDims, 11), 0);
  const DescriptorBlock queries = random_block(kQueries, kIshotDims, 12);
  Matcher matcher({}, 3);
  std::vector<Match2> got;
  const auto t0 = std::chrono::steady_clock::now();
  matcher.match(db, queries, pools.one, got);
  const auto t1 = std::chrono::steady_clock::now();
  const double matcher_s = std::chrono::duration<double>(t1 - t0).count();
  std::vector<Match2> got2;
  matcher.match(db, queries, pools.two, got2);
  const double matcher2_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  for (std::size_t i = 0; i < kQueries; ++i) {
    ASSERT_EQ(got2[i].best, got[i].best);
    ASSERT_EQ(got2[i].second, got[i].second);
  }

  DescriptorBlock sample(kNaiveSample, kIshotDims);
  for (std::size_t i = 0; i < kNaiveSample; ++i) {
    std::copy(queries.row(i * 15).begin(), queries.row(i * 15).end(), sample.row(i).begin());
  }
  const auto t2 = std::chrono::steady_clock::now();
  const auto want = reference(db, sample);
  const auto t3 = std::chrono::steady_clock::now();
  const double naive_s = std::chrono::duration<double>(t3 - t2).count() *
                         (kQueries / static_cast<double>(kNaiveSample));
  // The naive loop one would write first: float accumulation over the raw rows.
  const auto t4 = std::chrono::steady_clock::now();
  std::vector<uint32_t> naive_best(kNaiveSample, kNoRow);
  for (std::size_t i = 0; i < kNaiveSample; ++i) {
    float best = INFINITY;
    const float* q = sample.row(i).data();
    for (std::size_t r = 0; r < db.size(); ++r) {
      const float* d = db.row(r).data();
      float s = 0.0f;
      for (int k = 0; k < kIshotDims; ++k) s += (q[k] - d[k]) * (q[k] - d[k]);
      if (s < best) best = s, naive_best[i] = static_cast<uint32_t>(r);
    }
  }
  const auto t5 = std::chrono::steady_clock::now();
  const double naive_float_s = std::chrono::duration<double>(t5 - t4).count() *
                               (kQueries / static_cast<double>(kNaiveSample));
  for (std::size_t i = 0; i < kNaiveSample; ++i) EXPECT_EQ(naive_best[i], want[i].best);
  std::vector<Match2> got_sample;
  for (std::size_t i = 0; i < kNaiveSample; ++i) got_sample.push_back(got[i * 15]);
  expect_same(got_sample, want);
  std::printf(
      "matcher 30000 x 300 x 1344: 1 worker %.3f s, 2 workers %.3f s; naive loops extrapolated "
      "from %zu queries: double %.3f s (%.1fx), float %.3f s (%.1fx); exact fallbacks %zu\n",
      matcher_s, matcher2_s, kNaiveSample, naive_s, naive_s / matcher_s, naive_float_s,
      naive_float_s / matcher_s, matcher.last_exact_fallbacks());
  RecordProperty("naive_float_s", std::to_string(naive_float_s));
  RecordProperty("matcher_s", std::to_string(matcher_s));
  RecordProperty("naive_s", std::to_string(naive_s));
  EXPECT_EQ(matcher.last_exact_fallbacks(), 0u);
  EXPECT_LT(matcher_s, naive_float_s);
}

}  // namespace
}  // namespace ishot::localizer
