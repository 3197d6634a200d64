#include "localizer/verify/correspondences.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"
#include "tests/support/counting_allocator.hpp"

namespace ishot::localizer {
namespace {

struct Pools {
  platform::ThreadFactory factory;
  platform::WorkerPool one{factory, {.workers = 1}};
  platform::WorkerPool two{factory, {.workers = 2}};
};

DescriptorBlock random_block(std::size_t rows, int dims, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  DescriptorBlock block(rows, dims);
  for (std::size_t r = 0; r < rows; ++r) {
    for (float& v : block.row(r)) v = u(rng);
  }
  return block;
}

// Plain reference: all ok pairs by sequential double sums, stable-sorted by distance.
std::vector<Correspondence> reference(const DescriptorBlock& source, const DescriptorBlock& target,
                                      int k, float max_nndr) {
  std::vector<Correspondence> out;
  for (std::size_t q = 0; q < source.rows(); ++q) {
    if (source.status(q) != FeatureStatus::kOk) continue;
    std::vector<std::pair<double, uint32_t>> all;
    for (std::size_t t = 0; t < target.rows(); ++t) {
      if (target.status(t) != FeatureStatus::kOk) continue;
      double sum = 0;
      for (int d = 0; d < source.dims(); ++d) {
        const double diff = double(source.row(q)[d]) - double(target.row(t)[d]);
        sum += diff * diff;
      }
      all.emplace_back(std::sqrt(sum), static_cast<uint32_t>(t));
    }
    std::stable_sort(all.begin(), all.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    if (all.empty()) continue;
    if (max_nndr < 1.0f) {
      const double tau = all.size() > 1 && all[1].first > 0 ? all[0].first / all[1].first : 1.0;
      if (tau > max_nndr) continue;
    }
    for (std::size_t i = 0; i < std::min<std::size_t>(k, all.size()); ++i) {
      out.push_back({static_cast<uint32_t>(q), all[i].second, static_cast<float>(all[i].first)});
    }
  }
  return out;
}

void expect_same(const std::vector<Correspondence>& got, const std::vector<Correspondence>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].query, want[i].query) << i;
    EXPECT_EQ(got[i].target, want[i].target) << i;
    EXPECT_NEAR(got[i].descriptor_dist, want[i].descriptor_dist, 1e-5 * want[i].descriptor_dist)
        << i;
  }
}

TEST(Correspondences, KNearestEqualPlainReference) {
  Pools pools;
  DescriptorBlock source = random_block(40, kShotDims, 1);
  DescriptorBlock target = random_block(55, kShotDims, 2);
  source.status(3) = FeatureStatus::kDegenerateFrame;  // excluded on both sides
  target.status(0) = FeatureStatus::kTooFewNeighbors;
  target.status(17) = FeatureStatus::kNoNormal;
  std::vector<Correspondence> got;
  for (int k = 1; k <= 4; ++k) {
    find_correspondences(source, target, {.neighbors = k}, pools.two, got);
    EXPECT_EQ(got.size(), 39u * static_cast<std::size_t>(k));
    expect_same(got, reference(source, target, k, 1.0f));
    for (const Correspondence& c : got) {
      EXPECT_NE(c.query, 3u);
      EXPECT_NE(c.target, 0u);
      EXPECT_NE(c.target, 17u);
    }
  }
}

// The plain loop the fast path must equal bit for bit: every ok pair's float distance as the
// library defines it, stable-sorted (equal distances keep the lower target row).
std::vector<Correspondence> plain_float(const DescriptorBlock& source,
                                        const DescriptorBlock& target, int k, float max_nndr) {
  std::vector<Correspondence> out;
  const auto dims = static_cast<Eigen::Index>(source.dims());
  for (std::size_t q = 0; q < source.rows(); ++q) {
    if (source.status(q) != FeatureStatus::kOk) continue;
    const Eigen::Map<const Eigen::VectorXf> a(source.row(q).data(), dims);
    std::vector<std::pair<float, uint32_t>> all;
    for (std::size_t t = 0; t < target.rows(); ++t) {
      if (target.status(t) != FeatureStatus::kOk) continue;
      const Eigen::Map<const Eigen::VectorXf> b(target.row(t).data(), dims);
      all.emplace_back((a - b).squaredNorm(), static_cast<uint32_t>(t));
    }
    std::stable_sort(all.begin(), all.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    if (all.empty()) continue;
    if (max_nndr < 1.0f) {
      const float d1 = std::sqrt(all[0].first);
      const float d2 = all.size() > 1 ? std::sqrt(all[1].first) : 0.0f;
      if ((d2 > 0.0f ? d1 / d2 : 1.0f) > max_nndr) continue;
    }
    for (std::size_t i = 0; i < std::min<std::size_t>(k, all.size()); ++i) {
      out.push_back({static_cast<uint32_t>(q), all[i].second, std::sqrt(all[i].first)});
    }
  }
  return out;
}

// Near ties decide which targets are kept: copies of rows, rows one float step apart and rows
// at the same distance. The ranking by dot products must still give the plain loop's answer.
TEST(Correspondences, NearTiesEqualThePlainFloatLoopBitForBit) {
  Pools pools;
  DescriptorBlock source = random_block(37, kShotDims, 11);
  DescriptorBlock target = random_block(90, kShotDims, 12);
  for (std::size_t t = 0; t < 30; ++t) {  // 30 copies and 30 one-ulp neighbours of rows 60..89
    const auto from = target.row(60 + t);
    std::copy(from.begin(), from.end(), target.row(t).begin());
    std::copy(from.begin(), from.end(), target.row(30 + t).begin());
    float& v = target.row(30 + t)[t % kShotDims];
    v = std::nextafter(v, 2.0f);
  }
  for (std::size_t q = 0; q < 10; ++q) {  // queries that equal a target row
    const auto from = target.row(q * 7);
    std::copy(from.begin(), from.end(), source.row(q).begin());
  }
  target.status(61) = FeatureStatus::kNoNormal;
  for (const float nndr : {1.0f, 0.9f}) {
    for (int k = 1; k <= 8; ++k) {
      std::vector<Correspondence> got;
      find_correspondences(source, target, {.neighbors = k, .max_nndr = nndr}, pools.two, got);
      const std::vector<Correspondence> want = plain_float(source, target, k, nndr);
      ASSERT_EQ(got.size(), want.size()) << k << " " << nndr;
      for (std::size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].query, want[i].query) << i;
        EXPECT_EQ(got[i].target, want[i].target) << i << " k " << k;
        EXPECT_EQ(got[i].descriptor_dist, want[i].descriptor_dist) << i;
      }
    }
  }
}

TEST(Correspondences, NndrKeepsOnlyDistinctiveQueries) {
  Pools pools;
  // Query 0 has one clear match (target 0); query 1 sits halfway between targets 1 and 2.
  DescriptorBlock source(2, 2), target(3, 2);
  source.row(0)[0] = 0.0f;
  source.row(1)[0] = 5.0f;
  target.row(0)[0] = 0.1f;
  target.row(1)[0] = 4.0f;
  target.row(2)[0] = 6.0f;
  std::vector<Correspondence> got;
  find_correspondences(source, target, {.neighbors = 1, .max_nndr = 0.8f}, pools.one, got);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].query, 0u);
  EXPECT_EQ(got[0].target, 0u);
  EXPECT_NEAR(got[0].descriptor_dist, 0.1f, 1e-6f);
  // Without the filter both queries match; at equal distance the lower target row comes first.
  find_correspondences(source, target, {.neighbors = 2}, pools.one, got);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[2].target, 1u);
  EXPECT_EQ(got[3].target, 2u);
  // Random data against the reference with the filter on.
  const DescriptorBlock a = random_block(60, 16, 3), b = random_block(50, 16, 4);
  find_correspondences(a, b, {.neighbors = 2, .max_nndr = 0.9f}, pools.two, got);
  const auto want = reference(a, b, 2, 0.9f);
  EXPECT_GT(want.size(), 0u);
  EXPECT_LT(want.size(), 120u);
  expect_same(got, want);
}

TEST(Correspondences, LoneTargetPassesOnlyWithoutFilter) {
  Pools pools;
  DescriptorBlock source(1, 4), target(1, 4);
  std::vector<Correspondence> got;
  find_correspondences(source, target, {.neighbors = 3}, pools.one, got);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].descriptor_dist, 0.0f);
  find_correspondences(source, target, {.neighbors = 1, .max_nndr = 0.99f}, pools.one, got);
  EXPECT_TRUE(got.empty());
}

TEST(Correspondences, IndependentOfThreadCount) {
  Pools pools;
  const DescriptorBlock a = random_block(333, kShotDims, 5), b = random_block(301, kShotDims, 6);
  std::vector<Correspondence> one, two;
  find_correspondences(a, b, {.neighbors = 3}, pools.one, one);
  find_correspondences(a, b, {.neighbors = 3}, pools.two, two);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].query, two[i].query);
    EXPECT_EQ(one[i].target, two[i].target);
    EXPECT_EQ(one[i].descriptor_dist, two[i].descriptor_dist);  // bit for bit
  }
}

TEST(Correspondences, RepeatedCallDoesNotAllocate) {
  Pools pools;
  const DescriptorBlock a = random_block(50, kShotDims, 9), b = random_block(60, kShotDims, 10);
  std::vector<Correspondence> out;
  find_correspondences(a, b, {.neighbors = 4, .max_nndr = 0.95f}, pools.two, out);
  for (platform::WorkerPool* pool : {&pools.one, &pools.two}) {
    const uint64_t before = g_allocations.load();
    find_correspondences(a, b, {.neighbors = 4, .max_nndr = 0.95f}, *pool, out);
    EXPECT_EQ(g_allocations.load(), before);
  }
}

TEST(Correspondences, EmptyInputsAndBadConfig) {
  Pools pools;
  std::vector<Correspondence> got(5);
  find_correspondences(DescriptorBlock(), random_block(3, 8, 7), {}, pools.one, got);
  EXPECT_TRUE(got.empty());
  got.resize(5);
  find_correspondences(random_block(3, 8, 7), DescriptorBlock(), {}, pools.one, got);
  EXPECT_TRUE(got.empty());
  EXPECT_THROW(
      find_correspondences(random_block(3, 8, 7), random_block(3, 9, 8), {}, pools.one, got),
      std::invalid_argument);
  EXPECT_THROW(find_correspondences(random_block(3, 8, 7), random_block(3, 8, 8), {.neighbors = 0},
                                    pools.one, got),
               std::invalid_argument);
  EXPECT_THROW(find_correspondences(random_block(3, 8, 7), random_block(3, 8, 8),
                                    {.neighbors = kMaxCorrespondenceNeighbors + 1}, pools.one, got),
               std::invalid_argument);
  EXPECT_THROW(find_correspondences(random_block(3, 8, 7), random_block(3, 8, 8),
                                    {.neighbors = 1, .max_nndr = 0.0f}, pools.one, got),
               std::invalid_argument);
}

TEST(Correspondences, KeypointPositionsReadTheCloud) {
  Cloud cloud;
  for (int i = 0; i < 5; ++i) cloud.push_back(float(i), float(2 * i), float(-i), 0.0f);
  std::vector<Eigen::Vector3f> out;
  keypoint_positions(cloud, {4, 1}, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0], Eigen::Vector3f(4, 8, -4));
  EXPECT_EQ(out[1], Eigen::Vector3f(1, 2, -1));
}

}  // namespace
}  // namespace ishot::localizer
