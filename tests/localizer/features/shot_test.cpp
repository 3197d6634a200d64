#include "localizer/features/shot.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <random>
#include <tuple>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "localizer/features/reference_frame.hpp"
#include "platform/thread.hpp"
#include "tests/support/counting_allocator.hpp"
#include "tests/support/feature_scenes.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::localizer {
namespace {

using namespace ishot::test;

constexpr double kPi = std::numbers::pi;

// SHOT straight from Tombari et al. 2010, Sec. 5, unnormalised and in double: every count spread
// over the 16 neighbouring (cosine, azimuth, elevation, radial) bins with the tent weight
// prod (1 - |u - centre|), u being the count's coordinate in units of bin spacing.
std::vector<double> reference_shot(const Scene& s, uint32_t keypoint, double radius,
                                   const Eigen::Matrix3f& axes, int* contributing) {
  std::vector<double> hist(kShotDims, 0.0);
  *contributing = 0;
  const Eigen::Vector3d o = s.cloud.point(keypoint).cast<double>();
  const Eigen::Matrix3d A = axes.cast<double>();
  for (uint32_t j = 0; j < s.cloud.size(); ++j) {
    const Eigen::Vector3d v = s.cloud.point(j).cast<double>() - o;
    const double d = v.norm();
    if (d >= radius || d == 0.0 || !s.normals.valid[j]) continue;
    ++*contributing;
    const Eigen::Vector3d l = A * v;
    const double cosine = std::clamp(s.normals.normal(j).cast<double>().dot(A.row(2)), -1.0, 1.0);
    const double u_cos = (cosine + 1.0) / 0.2;                                 // centres 0..10
    const double u_az = (std::atan2(l.y(), l.x()) + kPi) / (kPi / 4.0) - 0.5;  // wraps mod 8
    const double u_el = std::clamp(std::asin(l.z() / d) / (kPi / 2.0) + 0.5, 0.0, 1.0);
    const double u_r = std::clamp(d / (radius / 2.0) - 0.5, 0.0, 1.0);
    const double c0 = std::floor(u_cos), a0 = std::floor(u_az);
    for (double c = c0; c <= c0 + 1; ++c) {
      for (double a = a0; a <= a0 + 1; ++a) {
        for (int e = 0; e < 2; ++e) {
          for (int r = 0; r < 2; ++r) {
            const double w =
                std::max(0.0, 1 - std::abs(u_cos - c)) * std::max(0.0, 1 - std::abs(u_az - a)) *
                std::max(0.0, 1 - std::abs(u_el - e)) * std::max(0.0, 1 - std::abs(u_r - r));
            if (w == 0.0) continue;
            const int sector = (static_cast<int>(a) + 8) % 8;
            hist[(sector * 4 + r * 2 + e) * 11 + static_cast<int>(c)] += w;
          }
        }
      }
    }
  }
  return hist;
}

// PCL's SHOTEstimation binning as described in its documentation and source (re-derived here, not
// copied): the own volume from the quadrant of (x, y), the half-quadrant and the signs of z and
// d - R/2; each of the four dimensions adds 1 - |d| to the own bin and |d| to its neighbour along
// that dimension; beyond the outermost centres only 1 - |d| is kept.
std::vector<double> reference_pcl_shot(const Scene& s, uint32_t keypoint, double radius,
                                       const Eigen::Matrix3f& axes) {
  std::vector<double> hist(kShotDims, 0.0);
  const Eigen::Vector3d o = s.cloud.point(keypoint).cast<double>();
  const Eigen::Matrix3d A = axes.cast<double>();
  for (uint32_t j = 0; j < s.cloud.size(); ++j) {
    const Eigen::Vector3d v = s.cloud.point(j).cast<double>() - o;
    const double d = v.norm();
    if (d >= radius || d == 0.0 || !s.normals.valid[j]) continue;
    const Eigen::Vector3d l = A * v;
    const double x = l.x(), y = l.y(), z = l.z();
    // Quadrants counter-clockwise from azimuth -pi; the first half of each quadrant is the one
    // nearer its starting edge.
    int quadrant;
    bool first_half;
    if (y <= 0 && x < 0) {
      quadrant = 0, first_half = std::abs(x) >= std::abs(y);
    } else if (y < 0) {
      quadrant = 1, first_half = std::abs(y) >= std::abs(x);
    } else if (x > 0) {
      quadrant = 2, first_half = std::abs(x) >= std::abs(y);
    } else {
      quadrant = 3, first_half = std::abs(y) >= std::abs(x);
    }
    const int sector = 2 * quadrant + (first_half ? 0 : 1);
    const int shell = d > radius / 2 ? 1 : 0;
    const int cone = z > 0 ? 1 : 0;
    const auto volume = [](int a, int r, int e) { return (4 * ((a + 8) % 8) + 2 * r + e) * 11; };
    const double cosine = std::clamp(s.normals.normal(j).cast<double>().dot(A.row(2)), -1.0, 1.0);
    const double u = (1.0 + cosine) * 5.0;
    const int step = static_cast<int>(std::floor(u + 0.5));
    const double dc = u - step;
    double own = 1.0 - std::abs(dc);
    if (dc != 0.0) hist[volume(sector, shell, cone) + step + (dc > 0 ? 1 : -1)] += std::abs(dc);
    const double dr = (d - (shell == 1 ? 0.75 : 0.25) * radius) / (radius / 2);
    own += 1.0 - std::abs(dr);
    if ((shell == 1 && dr < 0) || (shell == 0 && dr > 0)) {
      hist[volume(sector, 1 - shell, cone) + step] += std::abs(dr);
    }
    const double elevation = std::asin(std::clamp(z / d, -1.0, 1.0));
    const double de = (elevation - (cone == 1 ? kPi / 4 : -kPi / 4)) / (kPi / 2);
    own += 1.0 - std::abs(de);
    if ((cone == 1 && de < 0) || (cone == 0 && de > 0)) {
      hist[volume(sector, shell, 1 - cone) + step] += std::abs(de);
    }
    const double da = (std::atan2(y, x) - (-7 * kPi / 8 + sector * kPi / 4)) / (kPi / 4);
    own += 1.0 - std::abs(da);
    hist[volume(sector + (da > 0 ? 1 : -1), shell, cone) + step] += std::abs(da);
    hist[volume(sector, shell, cone) + step] += own;
  }
  return hist;
}

class ShotTest : public ::testing::Test {
 protected:
  Scene scene = synthetic_scene(7);
  PoolHolder one{1};
};

TEST_F(ShotTest, EqualsThePaperReferenceAndConservesMass) {
  const NeighborSearch search(scene.cloud);
  const Keypoints keypoints = well_conditioned_keypoints(scene, 12);
  ASSERT_GE(keypoints.size(), 8u);
  DescriptorBlock out;
  compute_shot(scene.cloud, scene.normals, search, keypoints, {}, one.pool, out);
  ASSERT_EQ(out.rows(), keypoints.size());
  ASSERT_EQ(out.dims(), kShotDims);
  for (std::size_t k = 0; k < keypoints.size(); ++k) {
    ASSERT_EQ(out.status(k), FeatureStatus::kOk);
    ReferenceFrame frame;
    ASSERT_EQ(compute_reference_frame(search, scene.cloud.point(keypoints[k]), {}, frame),
              FeatureStatus::kOk);
    int contributing = 0;
    const std::vector<double> hist =
        reference_shot(scene, keypoints[k], 7.0, frame.axes, &contributing);
    // Quadrilinear interpolation conserves each point's unit count.
    double mass = 0;
    for (const double v : hist) mass += v;
    EXPECT_NEAR(mass, contributing, 1e-9 * contributing);
    EXPECT_GT(contributing, 500);
    const std::vector<double> expected = unit(hist);
    for (int i = 0; i < kShotDims; ++i) {
      ASSERT_NEAR(out.row(k)[i], expected[i], 2e-6) << "keypoint " << k << " bin " << i;
    }
    EXPECT_NEAR(row_norm(out.row(k)), 1.0, 1e-5);
  }
}

TEST_F(ShotTest, PclModeEqualsPclBinning) {
  const NeighborSearch search(scene.cloud);
  const Keypoints keypoints = well_conditioned_keypoints(scene, 8);
  ShotConfig config;
  config.interpolation = ShotInterpolation::kPclAdditive;
  DescriptorBlock out;
  compute_shot(scene.cloud, scene.normals, search, keypoints, config, one.pool, out);
  for (std::size_t k = 0; k < keypoints.size(); ++k) {
    ASSERT_EQ(out.status(k), FeatureStatus::kOk);
    ReferenceFrame frame;
    ASSERT_EQ(compute_reference_frame(search, scene.cloud.point(keypoints[k]), {}, frame),
              FeatureStatus::kOk);
    const std::vector<double> expected =
        unit(reference_pcl_shot(scene, keypoints[k], 7.0, frame.axes));
    for (int i = 0; i < kShotDims; ++i) {
      ASSERT_NEAR(out.row(k)[i], expected[i], 2e-6) << "keypoint " << k << " bin " << i;
    }
  }
}

TEST_F(ShotTest, InvariantUnderRotationAndTranslation) {
  const Keypoints keypoints = well_conditioned_keypoints(scene, 16);
  ASSERT_GE(keypoints.size(), 10u);
  const NeighborSearch search(scene.cloud);
  DescriptorBlock base;
  compute_shot(scene.cloud, scene.normals, search, keypoints, {}, one.pool, base);
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const Scene moved = transformed(scene, random_pose(seed));
    const NeighborSearch moved_search(moved.cloud);
    DescriptorBlock out;
    compute_shot(moved.cloud, moved.normals, moved_search, keypoints, {}, one.pool, out);
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      ASSERT_EQ(out.status(k), FeatureStatus::kOk);
      float worst = 0;
      for (int i = 0; i < kShotDims; ++i) {
        worst = std::max(worst, std::abs(out.row(k)[i] - base.row(k)[i]));
      }
      EXPECT_LT(worst, 1e-4f) << "seed " << seed << " keypoint " << k;
    }
  }
}

TEST_F(ShotTest, DeterministicAcrossWorkerCounts) {
  const NeighborSearch search(scene.cloud);
  Keypoints keypoints;
  for (uint32_t i = 0; i < scene.cloud.size(); i += 61) keypoints.push_back(i);
  DescriptorBlock a, b;
  compute_shot(scene.cloud, scene.normals, search, keypoints, {}, one.pool, a);
  PoolHolder three(3);
  compute_shot(scene.cloud, scene.normals, search, keypoints, {}, three.pool, b);
  ASSERT_EQ(a.rows(), b.rows());
  for (std::size_t k = 0; k < a.rows(); ++k) ASSERT_EQ(a.status(k), b.status(k));
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.rows() * kShotDims * sizeof(float)), 0);
}

TEST_F(ShotTest, DegenerateInputsGiveStatusesNotNaN) {
  // A line, a symmetric plane grid, too few points, a cloud without valid normals.
  Scene line, grid, few, blind;
  for (int i = -10; i <= 10; ++i) add(line, {0.3f * static_cast<float>(i), 0, 0}, {0, 0, 1}, 0);
  for (int i = -5; i <= 5; ++i) {
    for (int j = -5; j <= 5; ++j) {
      add(grid, {0.4f * static_cast<float>(i), 0.4f * static_cast<float>(j), 0}, {0, 0, 1}, 0);
    }
  }
  for (int i = 0; i < 3; ++i) add(few, {static_cast<float>(i), 0, 0}, {0, 0, 1}, 0);
  blind = synthetic_scene(3);
  std::fill(blind.normals.valid.begin(), blind.normals.valid.end(), 0);
  const std::tuple<Scene*, uint32_t, FeatureStatus> cases[] = {
      {&line, 10, FeatureStatus::kDegenerateFrame},
      {&grid, 60, FeatureStatus::kDegenerateFrame},
      {&few, 0, FeatureStatus::kTooFewNeighbors},
      {&blind, 1000, FeatureStatus::kNoNormal},
  };
  for (const auto& [s, keypoint, status] : cases) {
    const NeighborSearch search(s->cloud);
    DescriptorBlock out;
    compute_shot(s->cloud, s->normals, search, {keypoint}, {}, one.pool, out);
    ASSERT_EQ(out.rows(), 1u);
    EXPECT_EQ(out.status(0), status);
    for (const float v : out.row(0)) ASSERT_EQ(v, 0.0f);
  }
  // No keypoints: no rows.
  const NeighborSearch search(scene.cloud);
  DescriptorBlock out(4, kShotDims);
  compute_shot(scene.cloud, scene.normals, search, {}, {}, one.pool, out);
  EXPECT_EQ(out.rows(), 0u);
}

TEST_F(ShotTest, SetupErrorsThrow) {
  const NeighborSearch search(scene.cloud);
  DescriptorBlock out;
  const auto n = static_cast<uint32_t>(scene.cloud.size());
  EXPECT_THROW(compute_shot(scene.cloud, scene.normals, search, {n}, {}, one.pool, out),
               std::invalid_argument);
  ShotConfig bad;
  bad.radius_m = 0.0f;
  EXPECT_THROW(compute_shot(scene.cloud, scene.normals, search, {0}, bad, one.pool, out),
               std::invalid_argument);
  Normals short_normals = scene.normals;
  short_normals.resize(10);
  EXPECT_THROW(compute_shot(scene.cloud, short_normals, search, {0}, {}, one.pool, out),
               std::invalid_argument);
}

TEST_F(ShotTest, AllocatesPerCallNotPerKeypoint) {
  const NeighborSearch search(scene.cloud);
  Keypoints few, many;
  for (uint32_t i = 0; i < scene.cloud.size(); i += 997) few.push_back(i);
  for (uint32_t i = 0; i < scene.cloud.size(); i += 97) many.push_back(i);
  ASSERT_GT(many.size(), 5 * few.size());
  DescriptorBlock out(many.size(), kIshotDims);  // capacity for every call below
  const auto allocations = [&](const Keypoints& k, bool ishot) {
    const uint64_t before = g_allocations.load();
    if (ishot) {
      compute_ishot(scene.cloud, scene.normals, search, k, {}, one.pool, out);
    } else {
      compute_shot(scene.cloud, scene.normals, search, k, {}, one.pool, out);
    }
    return g_allocations.load() - before;
  };
  for (const bool ishot : {false, true}) {
    const uint64_t a = allocations(few, ishot);
    EXPECT_EQ(allocations(many, ishot), a) << (ishot ? "ISHOT" : "SHOT");
    EXPECT_LE(a, 8u);  // the per-worker scratch and its holder
  }
}

TEST(ShotKitti, RealScanGivesUnitRows) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  const Cloud cloud = load_kitti_voxels(file);
  ASSERT_GT(cloud.size(), 5000u);
  const NeighborSearch search(cloud);
  const Normals normals = pca_normals(cloud, search);
  const Keypoints keypoints = spread_keypoints(cloud);
  ASSERT_GE(keypoints.size(), 30u);
  std::vector<Neighbor> support;
  std::size_t support_total = 0;
  for (const uint32_t k : keypoints) support_total += search.radius(cloud.point(k), 7.0f, support);
  std::cout << "SHOT KITTI: mean support at 7 m: " << support_total / keypoints.size()
            << " points\n";
  for (const int workers : {1, 2}) {
    PoolHolder holder(workers);
    DescriptorBlock out;
    const auto start = std::chrono::steady_clock::now();
    compute_shot(cloud, normals, search, keypoints, {}, holder.pool, out);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::cout << "SHOT KITTI: " << cloud.size() << " voxels, " << keypoints.size() << " keypoints, "
              << workers << " worker(s): " << ms / static_cast<double>(keypoints.size())
              << " ms per keypoint, " << out.count_ok() << " ok\n";
    expect_mostly_ok_unit_rows(out, keypoints.size());
  }
}

}  // namespace
}  // namespace ishot::localizer
