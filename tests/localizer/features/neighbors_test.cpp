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

// The bounded nearest neighbour is nearest(query, 1) when that lies within the bound, nothing
// otherwise, on queries near and far from the cloud, at bounds that cut between them; on a grid
// (many equal distances) the same index as nearest() too.
TEST(NeighborSearch, NearestWithinIsTheNearestUnderTheBound) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-14.0f, 14.0f);
  Cloud grid;
  for (int x = 0; x < 20; ++x) {
    for (int y = 0; y < 20; ++y) {
      grid.push_back(0.5f * static_cast<float>(x) - 5, 0.5f * static_cast<float>(y) - 5, 0, 0);
    }
  }
  const Cloud scattered = random_cloud(4000, 3);
  for (const Cloud* cloud : {&scattered, static_cast<const Cloud*>(&grid)}) {
    const NeighborSearch search(*cloud);
    std::vector<Neighbor> nearest;
    int within = 0, beyond = 0;
    for (int q = 0; q < 2000; ++q) {
      const Eigen::Vector3f p(u(rng), u(rng), u(rng) * 0.3f);
      const Eigen::Vector3f on_grid(0.25f * static_cast<float>(q % 40) - 5, 0.25f, 0.0f);
      const Eigen::Vector3f query = cloud == &grid && q % 2 == 0 ? on_grid : p;
      ASSERT_EQ(search.nearest(query, 1, nearest), 1u);
      for (const float bound : {0.01f, 0.25f, 1.0f, 9.0f, nearest[0].dist2_m2}) {
        Neighbor hit;
        const bool found = search.nearest_within(query, bound, hit);
        ASSERT_EQ(found, nearest[0].dist2_m2 <= bound) << q << " " << bound;
        if (!found) {
          ++beyond;
          continue;
        }
        ++within;
        EXPECT_EQ(hit.index, nearest[0].index) << q << " " << bound;
        EXPECT_EQ(hit.dist2_m2, nearest[0].dist2_m2);
      }
    }
    EXPECT_GT(within, 1000);  // both outcomes exercised
    EXPECT_GT(beyond, 1000);
  }
  const Cloud empty;
  Neighbor hit;
  EXPECT_FALSE(NeighborSearch(empty).nearest_within({0, 0, 0}, 100.0f, hit));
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
