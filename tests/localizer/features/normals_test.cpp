#include "localizer/features/normals.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace ishot::localizer {
namespace {

platform::ThreadFactory& factory() {
  static platform::ThreadFactory f;
  return f;
}

// Tilted plane z = 0.3 x - 0.2 y + 1 sampled on a 0.4 m grid (the voxel size).
Cloud plane_cloud() {
  Cloud c;
  for (int i = -15; i <= 15; ++i) {
    for (int j = -15; j <= 15; ++j) {
      const float x = 0.4f * static_cast<float>(i), y = 0.4f * static_cast<float>(j);
      c.push_back(x, y, 0.3f * x - 0.2f * y + 1.0f, 0.0f);
    }
  }
  return c;
}

TEST(EstimateNormals, PlaneGivesTheAnalyticNormalFacingTheViewpoint) {
  const Cloud cloud = plane_cloud();
  const NeighborSearch search(cloud);
  platform::WorkerPool pool(factory(), {.workers = 2});
  const Eigen::Vector3f analytic = Eigen::Vector3f(-0.3f, 0.2f, 1.0f).normalized();
  for (const float side : {1.0f, -1.0f}) {
    Normals normals;
    const Eigen::Vector3f viewpoint(0.0f, 0.0f, side * 50.0f);
    estimate_normals(cloud, search, viewpoint, {}, pool, normals);
    ASSERT_EQ(normals.size(), cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      ASSERT_TRUE(normals.valid[i]) << i;
      EXPECT_GT(normals.normal(i).dot(side * analytic), 0.99999f) << i;
      EXPECT_NEAR(normals.normal(i).norm(), 1.0f, 1e-5f);
      EXPECT_LT(normals.curvature[i], 1e-6f);
    }
  }
}

TEST(EstimateNormals, SphereNormalsAreRadialAndFlipInwardsForACentralViewpoint) {
  // Fibonacci sphere, radius 6 m, about 0.3 m spacing.
  const Eigen::Vector3f centre(3.0f, -2.0f, 1.0f);
  const float r = 6.0f;
  Cloud cloud;
  const int n = 5000;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < n; ++k) {
    const double z = 1.0 - 2.0 * (k + 0.5) / n;
    const double rho = std::sqrt(1.0 - z * z);
    const Eigen::Vector3f d(static_cast<float>(rho * std::cos(golden * k)),
                            static_cast<float>(rho * std::sin(golden * k)), static_cast<float>(z));
    const Eigen::Vector3f p = centre + r * d;
    cloud.push_back(p.x(), p.y(), p.z(), 0.0f);
  }
  const NeighborSearch search(cloud);
  platform::WorkerPool pool(factory(), {.workers = 1});
  Normals normals;
  estimate_normals(cloud, search, centre, {}, pool, normals);
  // Curvature of a sphere patch of radius a on radius R: lambda0 ~ a^4 / (R^2 ...), small but > 0.
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_TRUE(normals.valid[i]);
    const Eigen::Vector3f radial = (cloud.point(i) - centre).normalized();
    EXPECT_LT(normals.normal(i).dot(radial), -0.999f) << i;  // inwards, towards the centre
    EXPECT_GT(normals.curvature[i], 1e-5f);
    EXPECT_LT(normals.curvature[i], 0.01f);
  }
  // Viewpoint far above: a normal faces outwards exactly where the surface faces the viewpoint.
  const Eigen::Vector3f above = centre + Eigen::Vector3f(0, 0, 1000.0f);
  estimate_normals(cloud, search, above, {}, pool, normals);
  int outwards = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f radial = (cloud.point(i) - centre).normalized();
    const float facing = (above - cloud.point(i)).normalized().dot(radial);
    if (std::fabs(facing) < 0.05f) continue;  // grazing: PCA noise decides
    EXPECT_EQ(normals.normal(i).dot(radial) > 0.0f, facing > 0.0f) << i;
    outwards += facing > 0.0f ? 1 : 0;
  }
  EXPECT_GT(outwards, n / 3);
}

// Plain reference: brute-force neighbours, covariance and eigen-decomposition in double.
TEST(EstimateNormals, MatchesABruteForceDoubleReferenceOnANoisySurface) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  std::normal_distribution<float> noise(0.0f, 0.03f);
  Cloud cloud;
  for (int k = 0; k < 3000; ++k) {
    const float x = u(rng), y = u(rng);
    cloud.push_back(x, y, 0.5f * std::sin(0.5f * x) + 0.1f * y * y + noise(rng), 0.0f);
  }
  const NeighborSearch search(cloud);
  platform::WorkerPool pool(factory(), {.workers = 3});
  Normals normals;
  const Eigen::Vector3f viewpoint(0, 0, 20);
  estimate_normals(cloud, search, viewpoint, {}, pool, normals);
  for (std::size_t i = 0; i < cloud.size(); i += 3) {
    const Eigen::Vector3d p = cloud.point(i).cast<double>();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int count = 0;
    for (std::size_t j = 0; j < cloud.size(); ++j) {
      if ((cloud.point(j).cast<double>() - p).squaredNorm() < 1.0) {
        mean += cloud.point(j).cast<double>();
        ++count;
      }
    }
    if (count < 5) {
      EXPECT_FALSE(normals.valid[i]);
      continue;
    }
    mean /= count;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < cloud.size(); ++j) {
      const Eigen::Vector3d q = cloud.point(j).cast<double>();
      if ((q - p).squaredNorm() < 1.0) cov += (q - mean) * (q - mean).transpose();
    }
    cov /= count;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0);
    if ((viewpoint.cast<double>() - p).dot(n) < 0) n = -n;
    ASSERT_TRUE(normals.valid[i]);
    EXPECT_GT(normals.normal(i).cast<double>().dot(n), 0.9999) << i;
    EXPECT_NEAR(normals.curvature[i], eig.eigenvalues()(0) / eig.eigenvalues().sum(), 1e-4) << i;
  }
}

TEST(EstimateNormals, CollinearSparseAndEmptyAreInvalidWithZeros) {
  Cloud cloud;
  for (int k = 0; k < 50; ++k) cloud.push_back(0.2f * static_cast<float>(k), 1.0f, 2.0f, 0.0f);
  // Three isolated points, 10 m apart: fewer than min_neighbors.
  for (int k = 0; k < 3; ++k) cloud.push_back(100.0f + 10.0f * static_cast<float>(k), 0, 0, 0);
  // Five coincident points: enough neighbours, zero scatter.
  for (int k = 0; k < 5; ++k) cloud.push_back(-50.0f, -50.0f, -50.0f, 0.0f);
  const NeighborSearch search(cloud);
  platform::WorkerPool pool(factory(), {.workers = 2});
  Normals normals;
  estimate_normals(cloud, search, Eigen::Vector3f::Zero(), {}, pool, normals);
  ASSERT_EQ(normals.size(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_EQ(normals.valid[i], 0) << i;
    EXPECT_EQ(normals.nx[i], 0.0f);
    EXPECT_EQ(normals.ny[i], 0.0f);
    EXPECT_EQ(normals.nz[i], 0.0f);
    EXPECT_EQ(normals.curvature[i], 0.0f);
  }
  const Cloud empty;
  const NeighborSearch empty_search(empty);
  estimate_normals(empty, empty_search, Eigen::Vector3f::Zero(), {}, pool, normals);
  EXPECT_EQ(normals.size(), 0u);
}

TEST(EstimateNormals, SameResultForAnyPoolSize) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-8.0f, 8.0f);
  Cloud cloud;
  for (int k = 0; k < 8000; ++k) cloud.push_back(u(rng), u(rng), 0.3f * u(rng), 0.0f);
  const NeighborSearch search(cloud);
  platform::WorkerPool one(factory(), {.workers = 1});
  platform::WorkerPool three(factory(), {.workers = 3});
  Normals a, b;
  estimate_normals(cloud, search, Eigen::Vector3f::Zero(), {}, one, a);
  estimate_normals(cloud, search, Eigen::Vector3f::Zero(), {}, three, b);
  EXPECT_EQ(a.nx, b.nx);
  EXPECT_EQ(a.ny, b.ny);
  EXPECT_EQ(a.nz, b.nz);
  EXPECT_EQ(a.curvature, b.curvature);
  EXPECT_EQ(a.valid, b.valid);
}

TEST(EstimateNormals, BadSetupThrows) {
  const Cloud cloud = plane_cloud();
  const Cloud other = plane_cloud();
  const NeighborSearch search(cloud);
  platform::WorkerPool pool(factory(), {.workers = 1});
  Normals normals;
  EXPECT_THROW(estimate_normals(cloud, search, {}, {.radius_m = 0.0f}, pool, normals),
               std::invalid_argument);
  EXPECT_THROW(estimate_normals(cloud, search, {}, {.min_neighbors = 2}, pool, normals),
               std::invalid_argument);
  EXPECT_THROW(estimate_normals(other, search, {}, {}, pool, normals), std::invalid_argument);
}

}  // namespace
}  // namespace ishot::localizer
