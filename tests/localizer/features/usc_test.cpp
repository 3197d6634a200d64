#include "localizer/features/usc.hpp"

#include <gtest/gtest.h>

#include <array>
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

struct Reference {
  std::vector<double> hist = std::vector<double>(kUscDims, 0.0);
  double inverse_density_sum = 0.0;  // sum over counted points of 1 / rho
  std::array<double, kUscDims> cbrt_volume{};
};

// USC from Tombari et al. 2010 / Frome et al. 2004 by brute force in double: bin edges listed
// explicitly and searched linearly, densities by scanning the whole cloud.
Reference reference_usc(const Cloud& c, uint32_t keypoint, const UscConfig& config,
                        const Eigen::Matrix3f& axes) {
  Reference ref;
  const double R = config.radius_m, r_min = config.min_radius_m;
  std::array<double, kUscRadialBins + 1> radial{};
  for (int j = 0; j <= kUscRadialBins; ++j) {
    radial[j] = r_min * std::pow(R / r_min, static_cast<double>(j) / kUscRadialBins);
  }
  for (int a = 0; a < kUscAzimuthBins; ++a) {
    for (int e = 0; e < kUscElevationBins; ++e) {
      for (int r = 0; r < kUscRadialBins; ++r) {
        const double t0 = kPi * e / kUscElevationBins, t1 = kPi * (e + 1) / kUscElevationBins;
        const double volume = (std::pow(radial[r + 1], 3) - std::pow(radial[r], 3)) / 3.0 *
                              (std::cos(t0) - std::cos(t1)) * (2 * kPi / kUscAzimuthBins);
        ref.cbrt_volume[(a * kUscElevationBins + e) * kUscRadialBins + r] = std::cbrt(volume);
      }
    }
  }
  const Eigen::Vector3d o = c.point(keypoint).cast<double>();
  const Eigen::Matrix3d A = axes.cast<double>();
  for (uint32_t j = 0; j < c.size(); ++j) {
    const Eigen::Vector3d v = c.point(j).cast<double>() - o;
    const double d = v.norm();
    if (d >= R || d == 0.0) continue;
    const Eigen::Vector3d l = A * v;
    double phi = std::atan2(l.y(), l.x());
    if (phi < 0) phi += 2 * kPi;
    const double theta = std::acos(std::clamp(l.z() / d, -1.0, 1.0));
    const int a =
        std::min(static_cast<int>(phi / (2 * kPi / kUscAzimuthBins)), kUscAzimuthBins - 1);
    const int e =
        std::min(static_cast<int>(theta / (kPi / kUscElevationBins)), kUscElevationBins - 1);
    int r = 0;
    while (r + 1 < kUscRadialBins && d >= radial[r + 1]) ++r;
    int rho = 0;
    for (uint32_t k = 0; k < c.size(); ++k) {
      if ((c.point(k) - c.point(j)).squaredNorm() <
          config.density_radius_m * config.density_radius_m) {
        ++rho;
      }
    }
    const int bin = (a * kUscElevationBins + e) * kUscRadialBins + r;
    ref.hist[bin] += 1.0 / (rho * ref.cbrt_volume[bin]);
    ref.inverse_density_sum += 1.0 / rho;
  }
  return ref;
}

class UscTest : public ::testing::Test {
 protected:
  Scene scene = synthetic_scene(5);
  PoolHolder one{1};
  Keypoints keypoints = well_conditioned_keypoints(scene, 10);
};

TEST_F(UscTest, EqualsBruteForceReference) {
  ASSERT_GE(keypoints.size(), 6u);
  const NeighborSearch search(scene.cloud);
  const Keypoints some(keypoints.begin(), keypoints.begin() + 4);
  UscConfig raw;
  raw.unit_norm = false;
  DescriptorBlock out, unnormalised;
  compute_usc(scene.cloud, search, some, {}, one.pool, out);
  compute_usc(scene.cloud, search, some, raw, one.pool, unnormalised);
  for (std::size_t k = 0; k < some.size(); ++k) {
    ASSERT_EQ(out.status(k), FeatureStatus::kOk);
    ReferenceFrame frame;
    ASSERT_EQ(compute_reference_frame(search, scene.cloud.point(some[k]), {}, frame),
              FeatureStatus::kOk);
    const Reference ref = reference_usc(scene.cloud, some[k], {}, frame.axes);
    const std::vector<double> expected = unit(ref.hist);
    for (int i = 0; i < kUscDims; ++i) {
      ASSERT_NEAR(out.row(k)[i], expected[i], 1e-5) << "keypoint " << k << " bin " << i;
      ASSERT_NEAR(unnormalised.row(k)[i], ref.hist[i], 1e-5 * (1 + ref.hist[i]));
    }
    // Each counted point's vote times its bin's cbrt(V) is 1 / rho: the votes add up.
    double mass = 0;
    for (int i = 0; i < kUscDims; ++i) mass += unnormalised.row(k)[i] * ref.cbrt_volume[i];
    EXPECT_NEAR(mass, ref.inverse_density_sum, 1e-4 * ref.inverse_density_sum);
    EXPECT_NEAR(row_norm(out.row(k)), 1.0, 1e-5);
  }
}

TEST_F(UscTest, InvariantUnderRotationAndTranslation) {
  // USC has hard bins: float noise in the moved cloud (about 1e-5 rad in the frame at these
  // eigenvalue gaps) moves a point lying that close to one of the 37 bin edges into the next bin.
  // That happens for about one point in 5000, so rows must agree to 1e-4 except for at most two
  // moved votes (4 bins), and most rows must agree everywhere.
  const NeighborSearch search(scene.cloud);
  DescriptorBlock base;
  compute_usc(scene.cloud, search, keypoints, {}, one.pool, base);
  int identical = 0, total = 0;
  for (unsigned seed = 7; seed <= 9; ++seed) {
    const Scene moved = transformed(scene, random_pose(seed));
    const NeighborSearch moved_search(moved.cloud);
    DescriptorBlock out;
    compute_usc(moved.cloud, moved_search, keypoints, {}, one.pool, out);
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      ASSERT_EQ(out.status(k), FeatureStatus::kOk);
      int differing = 0;
      for (int i = 0; i < kUscDims; ++i) {
        differing += std::abs(out.row(k)[i] - base.row(k)[i]) > 1e-4f ? 1 : 0;
      }
      EXPECT_LE(differing, 4) << "seed " << seed << " keypoint " << k;
      identical += differing == 0 ? 1 : 0;
      ++total;
    }
  }
  EXPECT_GE(identical, total * 2 / 3);
}

TEST_F(UscTest, DeterministicAcrossWorkerCounts) {
  const NeighborSearch search(scene.cloud);
  Keypoints many;
  for (uint32_t i = 0; i < scene.cloud.size(); i += 83) many.push_back(i);
  DescriptorBlock a, b;
  compute_usc(scene.cloud, search, many, {}, one.pool, a);
  PoolHolder three(3);
  compute_usc(scene.cloud, search, many, {}, three.pool, b);
  for (std::size_t k = 0; k < a.rows(); ++k) ASSERT_EQ(a.status(k), b.status(k));
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.rows() * kUscDims * sizeof(float)), 0);
}

TEST_F(UscTest, DegenerateInputsGiveStatusesNotNaN) {
  Cloud line, few, grid;
  for (int i = -10; i <= 10; ++i) line.push_back(0.3f * static_cast<float>(i), 0, 0, 0);
  for (int i = 0; i < 3; ++i) few.push_back(static_cast<float>(i), 0, 0, 0);
  for (int i = -5; i <= 5; ++i) {
    for (int j = -5; j <= 5; ++j) {
      grid.push_back(0.4f * static_cast<float>(i), 0.4f * static_cast<float>(j), 0, 0);
    }
  }
  const std::tuple<const Cloud*, uint32_t, FeatureStatus> cases[] = {
      {&line, 10, FeatureStatus::kDegenerateFrame},
      {&grid, 60, FeatureStatus::kDegenerateFrame},
      {&few, 0, FeatureStatus::kTooFewNeighbors},
  };
  for (const auto& [c, keypoint, status] : cases) {
    const NeighborSearch search(*c);
    DescriptorBlock out;
    compute_usc(*c, search, {keypoint}, {}, one.pool, out);
    EXPECT_EQ(out.status(0), status);
    for (const float v : out.row(0)) ASSERT_EQ(v, 0.0f);
  }
  const NeighborSearch search(scene.cloud);
  DescriptorBlock out;
  UscConfig bad;
  bad.min_radius_m = 8.0f;
  EXPECT_THROW(compute_usc(scene.cloud, search, {0}, bad, one.pool, out), std::invalid_argument);
  EXPECT_THROW(compute_usc(scene.cloud, search, {static_cast<uint32_t>(scene.cloud.size())}, {},
                           one.pool, out),
               std::invalid_argument);
  compute_usc(scene.cloud, search, {}, {}, one.pool, out);
  EXPECT_EQ(out.rows(), 0u);
}

TEST_F(UscTest, AllocatesPerCallNotPerKeypoint) {
  const NeighborSearch search(scene.cloud);
  Keypoints few, many;
  for (uint32_t i = 0; i < scene.cloud.size(); i += 997) few.push_back(i);
  for (uint32_t i = 0; i < scene.cloud.size(); i += 97) many.push_back(i);
  DescriptorBlock out(many.size(), kUscDims);
  const auto allocations = [&](const Keypoints& k) {
    const uint64_t before = g_allocations.load();
    compute_usc(scene.cloud, search, k, {}, one.pool, out);
    return g_allocations.load() - before;
  };
  const uint64_t a = allocations(few);
  EXPECT_EQ(allocations(many), a);
  EXPECT_LE(a, 8u);  // worker scratch, its holder and the density cache
}

TEST(UscKitti, RealScanGivesUnitRows) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  const Cloud cloud = load_kitti_voxels(file);
  ASSERT_GT(cloud.size(), 5000u);
  const NeighborSearch search(cloud);
  const Keypoints keypoints = spread_keypoints(cloud);
  ASSERT_GE(keypoints.size(), 30u);
  for (const int workers : {1, 2}) {
    PoolHolder holder(workers);
    DescriptorBlock out;
    const auto start = std::chrono::steady_clock::now();
    compute_usc(cloud, search, keypoints, {}, holder.pool, out);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::cout << "USC KITTI: " << cloud.size() << " voxels, " << keypoints.size() << " keypoints, "
              << workers << " worker(s): " << ms / static_cast<double>(keypoints.size())
              << " ms per keypoint, " << out.count_ok() << " ok\n";
    expect_mostly_ok_unit_rows(out, keypoints.size());
  }
}

}  // namespace
}  // namespace ishot::localizer
