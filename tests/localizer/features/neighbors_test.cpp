#include "localizer/features/neighbors.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "localizer/features/descriptor.hpp"

namespace ishot::localizer {
namespace {

Cloud random_cloud(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-10.0f, 10.0f);
  Cloud c;
  for (std::size_t i = 0; i < n; ++i) c.push_back(u(rng), u(rng), u(rng) * 0.2f, 0.0f);
  return c;
}

TEST(NeighborSearch, RadiusEqualsBruteForce) {
  const Cloud cloud = random_cloud(5000, 1);
  const NeighborSearch search(cloud);
  std::vector<Neighbor> found;
  for (uint32_t q = 0; q < 200; ++q) {
    const Eigen::Vector3f p = cloud.point(q * 7);
    search.radius(p, 1.5f, found);
    std::vector<uint32_t> ours;
    for (const Neighbor& n : found) {
      ours.push_back(n.index);
      EXPECT_NEAR(n.dist2_m2, (cloud.point(n.index) - p).squaredNorm(), 1e-4f);
    }
    std::vector<uint32_t> brute;
    for (uint32_t i = 0; i < cloud.size(); ++i)
      if ((cloud.point(i) - p).squaredNorm() < 1.5f * 1.5f) brute.push_back(i);
    std::sort(ours.begin(), ours.end());
    ASSERT_EQ(ours, brute) << "query " << q;
  }
}

TEST(NeighborSearch, NearestIsSortedAndExact) {
  const Cloud cloud = random_cloud(3000, 2);
  const NeighborSearch search(cloud);
  std::vector<Neighbor> found;
  const Eigen::Vector3f p(0.3f, -0.2f, 0.1f);
  ASSERT_EQ(search.nearest(p, 10, found), 10u);
  std::vector<float> all;
  for (uint32_t i = 0; i < cloud.size(); ++i) all.push_back((cloud.point(i) - p).squaredNorm());
  std::sort(all.begin(), all.end());
  for (std::size_t k = 0; k < 10; ++k) EXPECT_NEAR(found[k].dist2_m2, all[k], 1e-5f);
}

TEST(NeighborSearch, EmptyAndSmallClouds) {
  const Cloud empty;
  const NeighborSearch search(empty);
  std::vector<Neighbor> found{{1, 1.0f}};
  EXPECT_EQ(search.radius({0, 0, 0}, 5.0f, found), 0u);
  EXPECT_EQ(search.nearest({0, 0, 0}, 3, found), 0u);
  Cloud two;
  two.push_back(0, 0, 0, 0);
  two.push_back(1, 0, 0, 0);
  const NeighborSearch small(two);
  EXPECT_EQ(small.nearest({0.9f, 0, 0}, 5, found), 2u);
  EXPECT_EQ(found[0].index, 1u);
}

TEST(DescriptorBlock, RowsAreContiguousAndZeroed) {
  DescriptorBlock block(3, kShotDims);
  EXPECT_EQ(block.rows(), 3u);
  EXPECT_EQ(block.row(1).data(), block.data() + kShotDims);
  block.row(2)[5] = 1.0f;
  block.status(1) = FeatureStatus::kDegenerateFrame;
  EXPECT_EQ(block.count_ok(), 2u);
  block.resize(3, kShotDims);
  EXPECT_EQ(block.row(2)[5], 0.0f);
  EXPECT_EQ(block.count_ok(), 3u);
}

}  // namespace
}  // namespace ishot::localizer
