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
#include "localizer/features/shot.hpp"
#include "platform/thread.hpp"
#include "tests/support/feature_scenes.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::localizer {
namespace {

using namespace ishot::test;

constexpr double kPi = std::numbers::pi;

float max_abs_diff(std::span<const float> a, std::span<const float> b) {
  float worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

class IshotTest : public ::testing::Test {
 protected:
  Scene scene = synthetic_scene(11);
  PoolHolder one{1};
  Keypoints keypoints = well_conditioned_keypoints(scene, 12);
};

TEST_F(IshotTest, ShapeHalfIsShotTimesTheShapeFactor) {
  const NeighborSearch search(scene.cloud);
  ASSERT_GE(keypoints.size(), 8u);
  DescriptorBlock shot;
  compute_shot(scene.cloud, scene.normals, search, keypoints, {}, one.pool, shot);
  for (const float w : {0.70710678f, 0.3f, 0.0f, 1.0f}) {
    IshotConfig config;
    config.intensity_weight = w;
    DescriptorBlock ishot;
    compute_ishot(scene.cloud, scene.normals, search, keypoints, config, one.pool, ishot);
    ASSERT_EQ(ishot.dims(), kIshotDims);
    const float shape_factor = std::sqrt(1.0f - w * w);
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      ASSERT_EQ(ishot.status(k), FeatureStatus::kOk);
      const std::span<const float> row = ishot.row(k);
      for (int i = 0; i < kShotDims; ++i) {
        // Same accumulation, same normalisation, then one multiplication: bit-exact.
        ASSERT_EQ(row[i], shape_factor == 1.0f ? shot.row(k)[i] : shot.row(k)[i] * shape_factor)
            << "w " << w << " keypoint " << k << " bin " << i;
      }
      EXPECT_NEAR(row_norm(row.subspan(kShotDims)), w, 1e-6);
      EXPECT_NEAR(row_norm(row), 1.0, 1e-6);
    }
  }
}

TEST_F(IshotTest, OffsetInvariantGainSensitive) {
  const NeighborSearch search(scene.cloud);
  DescriptorBlock base;
  compute_ishot(scene.cloud, scene.normals, search, keypoints, {}, one.pool, base);
  Scene offset = scene, gain = scene;
  for (float& i : offset.cloud.intensity) i += 37.0f;
  for (float& i : gain.cloud.intensity) i *= 2.0f;
  const NeighborSearch offset_search(offset.cloud), gain_search(gain.cloud);
  DescriptorBlock with_offset, with_gain;
  compute_ishot(offset.cloud, offset.normals, offset_search, keypoints, {}, one.pool, with_offset);
  compute_ishot(gain.cloud, gain.normals, gain_search, keypoints, {}, one.pool, with_gain);
  for (std::size_t k = 0; k < keypoints.size(); ++k) {
    // f = I_P - I_Q does not see an offset (up to float rounding of the sums).
    EXPECT_LT(max_abs_diff(with_offset.row(k), base.row(k)), 1e-5f) << "keypoint " << k;
    // A gain stretches f: the intensity half moves, the shape half does not.
    EXPECT_GT(max_abs_diff(with_gain.row(k), base.row(k)), 0.02f) << "keypoint " << k;
    EXPECT_EQ(max_abs_diff(with_gain.row(k).first(kShotDims), base.row(k).first(kShotDims)), 0.0f);
  }
}

TEST_F(IshotTest, IntensityBinsLandWhereExpected) {
  // Keypoint intensity 50; support points at 50 (f = 0 -> bin 15), 30 (f = +0.2 -> bin 18 exactly)
  // and 250 (f = -2, clamped to -1 -> bin 0), in raw units with intensity_scale 100.
  Scene s = scene;
  int count[3] = {0, 0, 0};
  const uint32_t keypoint = keypoints.at(0);
  const NeighborSearch search(s.cloud);
  const float levels[3] = {50.0f, 30.0f, 250.0f};
  for (std::size_t i = 0; i < s.cloud.size(); ++i) s.cloud.intensity[i] = levels[i % 3];
  s.cloud.intensity[keypoint] = 50.0f;
  std::vector<Neighbor> support;
  search.radius(s.cloud.point(keypoint), 7.0f, support);
  for (const Neighbor& n : support) {
    if (n.index != keypoint) ++count[n.index % 3];
  }
  DescriptorBlock out;
  compute_ishot(s.cloud, s.normals, search, {keypoint}, {}, one.pool, out);
  ASSERT_EQ(out.status(0), FeatureStatus::kOk);
  const std::span<const float> intensity = out.row(0).subspan(kShotDims);
  double per_bin[31] = {};
  for (int v = 0; v < 32; ++v) {
    for (int b = 0; b < 31; ++b) per_bin[b] += intensity[v * 31 + b];
  }
  for (int b = 0; b < 31; ++b) {
    if (b != 0 && b != 15 && b != 18) {
      EXPECT_EQ(per_bin[b], 0.0) << "bin " << b;
    }
  }
  // L2 normalisation scales every bin alike, so mass ratios are the count ratios.
  EXPECT_NEAR(per_bin[18] / per_bin[15], static_cast<double>(count[1]) / count[0], 1e-4);
  EXPECT_NEAR(per_bin[0] / per_bin[15], static_cast<double>(count[2]) / count[0], 1e-4);

  // The same scene in calibrated units ([0, 1] after dividing by 100) with intensity_scale 1.
  Scene calibrated = s;
  for (float& i : calibrated.cloud.intensity) i /= 100.0f;
  const NeighborSearch calibrated_search(calibrated.cloud);
  IshotConfig config;
  config.intensity_scale = 1.0f;
  DescriptorBlock out_calibrated;
  compute_ishot(calibrated.cloud, calibrated.normals, calibrated_search, {keypoint}, config,
                one.pool, out_calibrated);
  EXPECT_LT(max_abs_diff(out_calibrated.row(0), out.row(0)), 1e-5f);
}

TEST_F(IshotTest, InvariantUnderRotationAndTranslation) {
  const NeighborSearch search(scene.cloud);
  DescriptorBlock base;
  compute_ishot(scene.cloud, scene.normals, search, keypoints, {}, one.pool, base);
  for (unsigned seed = 4; seed <= 6; ++seed) {
    const Scene moved = transformed(scene, random_pose(seed));
    const NeighborSearch moved_search(moved.cloud);
    DescriptorBlock out;
    compute_ishot(moved.cloud, moved.normals, moved_search, keypoints, {}, one.pool, out);
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      ASSERT_EQ(out.status(k), FeatureStatus::kOk);
      EXPECT_LT(max_abs_diff(out.row(k), base.row(k)), 1e-4f) << "seed " << seed << " kp " << k;
    }
  }
}

TEST_F(IshotTest, DeterministicAcrossWorkerCounts) {
  const NeighborSearch search(scene.cloud);
  Keypoints many;
  for (uint32_t i = 0; i < scene.cloud.size(); i += 61) many.push_back(i);
  DescriptorBlock a, b;
  compute_ishot(scene.cloud, scene.normals, search, many, {}, one.pool, a);
  PoolHolder three(3);
  compute_ishot(scene.cloud, scene.normals, search, many, {}, three.pool, b);
  for (std::size_t k = 0; k < a.rows(); ++k) ASSERT_EQ(a.status(k), b.status(k));
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.rows() * kIshotDims * sizeof(float)), 0);
}

TEST_F(IshotTest, OtherBinCountsAndSetupErrors) {
  const NeighborSearch search(scene.cloud);
  IshotConfig config;
  config.intensity_bins = 16;
  DescriptorBlock out;
  compute_ishot(scene.cloud, scene.normals, search, keypoints, config, one.pool, out);
  EXPECT_EQ(out.dims(), kShotDims + 32 * 16);
  EXPECT_NEAR(row_norm(out.row(0)), 1.0, 1e-6);

  const auto expect_throw = [&](IshotConfig bad, const Cloud& cloud) {
    EXPECT_THROW(compute_ishot(cloud, scene.normals, search, keypoints, bad, one.pool, out),
                 std::invalid_argument);
  };
  IshotConfig bad;
  bad.intensity_scale = 0.0f;
  expect_throw(bad, scene.cloud);
  bad = {};
  bad.intensity_weight = 1.5f;
  expect_throw(bad, scene.cloud);
  bad = {};
  bad.intensity_bins = 1;
  expect_throw(bad, scene.cloud);
  Cloud no_intensity = scene.cloud;
  no_intensity.intensity.clear();
  const NeighborSearch other(no_intensity);
  EXPECT_THROW(compute_ishot(no_intensity, scene.normals, other, keypoints, {}, one.pool, out),
               std::invalid_argument);
}

TEST_F(IshotTest, DegenerateGivesZeroRowsAndStatus) {
  Scene line;
  for (int i = -10; i <= 10; ++i) {
    add(line, {0.3f * static_cast<float>(i), 0, 0}, {0, 0, 1}, static_cast<float>(i));
  }
  const NeighborSearch search(line.cloud);
  DescriptorBlock out;
  compute_ishot(line.cloud, line.normals, search, {3}, {}, one.pool, out);
  EXPECT_EQ(out.status(0), FeatureStatus::kDegenerateFrame);
  for (const float v : out.row(0)) ASSERT_EQ(v, 0.0f);
}

TEST(IshotKitti, RealScanGivesUnitRows) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  const Cloud cloud = load_kitti_voxels(file);
  ASSERT_GT(cloud.size(), 5000u);
  const NeighborSearch search(cloud);
  const Normals normals = pca_normals(cloud, search);
  const Keypoints keypoints = spread_keypoints(cloud);
  ASSERT_GE(keypoints.size(), 30u);
  IshotConfig config;
  config.intensity_scale = 1.0f;  // KITTI reflectance is already in [0, 1)
  for (const int workers : {1, 2}) {
    PoolHolder holder(workers);
    DescriptorBlock out;
    const auto start = std::chrono::steady_clock::now();
    compute_ishot(cloud, normals, search, keypoints, config, holder.pool, out);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::cout << "ISHOT KITTI: " << cloud.size() << " voxels, " << keypoints.size()
              << " keypoints, " << workers
              << " worker(s): " << ms / static_cast<double>(keypoints.size())
              << " ms per keypoint, " << out.count_ok() << " ok\n";
    expect_mostly_ok_unit_rows(out, keypoints.size());
  }
}

}  // namespace
}  // namespace ishot::localizer
