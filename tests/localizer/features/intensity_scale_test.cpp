// ISHOT's intensity scale from a map's own intensities: the percentile rule on known values, its
// refusals, and the scales it gives on real scans of two sensors (docs/localization.md).
#include "localizer/features/intensity_scale.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <vector>

#include "tests/support/kitti_scans.hpp"
#include "tests/support/pcd_reader.hpp"
#include "tests/support/shared_data.hpp"

namespace {

using ishot::localizer::intensity_scale_from;
using ishot::localizer::IntensityScaleConfig;

TEST(IntensityScale, PercentileOfTheFiniteValues) {
  std::vector<float> v;
  for (int i = 1000; i >= 1; --i) v.push_back(static_cast<float>(i));  // any order
  EXPECT_EQ(intensity_scale_from(v), 999.0f);  // rank ceil(0.999 * 1000) - 1 = 998
  EXPECT_EQ(intensity_scale_from(v, {.percentile = 1.0}), 1000.0f);
  EXPECT_EQ(intensity_scale_from(v, {.percentile = 0.5}), 500.0f);
  v.push_back(std::numeric_limits<float>::quiet_NaN());
  v.push_back(std::numeric_limits<float>::infinity());
  EXPECT_EQ(intensity_scale_from(v, {.percentile = 1.0}), 1000.0f);  // NaN and inf left out
}

TEST(IntensityScale, SamplesEveryKthValueBeyondMaxSamples) {
  std::vector<float> v;
  for (int i = 0; i < 1000; ++i) v.push_back(static_cast<float>(i));
  // Every 10th value (0, 10, ..., 990): the 100 kept, their maximum 990.
  EXPECT_EQ(intensity_scale_from(v, {.percentile = 1.0, .max_samples = 100}), 990.0f);
}

TEST(IntensityScale, RefusesWhatGivesNoScale) {
  const std::vector<float> zeros(100, 0.0f);
  EXPECT_THROW((void)intensity_scale_from(zeros), std::invalid_argument);
  EXPECT_THROW((void)intensity_scale_from(std::vector<float>{}), std::invalid_argument);
  const std::vector<float> nan(3, std::numeric_limits<float>::quiet_NaN());
  EXPECT_THROW((void)intensity_scale_from(nan), std::invalid_argument);
  const std::vector<float> ok{1.0f, 2.0f};
  EXPECT_THROW((void)intensity_scale_from(ok, {.percentile = 0.0}), std::invalid_argument);
  EXPECT_THROW((void)intensity_scale_from(ok, {.percentile = 1.5}), std::invalid_argument);
  EXPECT_THROW((void)intensity_scale_from(ok, {.percentile = 0.5, .max_samples = 0}),
               std::invalid_argument);
}

// KITTI 00's reflectance (0..0.99): near the 1 that was set by hand for it before.
TEST(IntensityScale, KittiReflectance) {
  ISHOT_SHARED_FILE(first, "real-scans/kitti00-start/velodyne/000000.bin");
  std::vector<float> all;
  for (const auto& entry : std::filesystem::directory_iterator(first.parent_path())) {
    const ishot::localizer::Cloud c = ishot::test::read_kitti_bin(entry.path());
    all.insert(all.end(), c.intensity.begin(), c.intensity.end());
  }
  EXPECT_NEAR(intensity_scale_from(all), 0.89, 0.02);
}

// The BALM yard's Ouster counts (1..3,000): 531, where 100 had been used before.
TEST(IntensityScale, OusterCounts) {
  ISHOT_SHARED_FILE(first, "real-scans/balm-os0/scans/000026.pcd");
  std::vector<float> all;
  for (const auto& entry : std::filesystem::directory_iterator(first.parent_path())) {
    const std::string stem = entry.path().stem().string();
    if (std::stoi(stem) > 110) continue;  // the map's clouds
    const ishot::test::PcdData pcd = ishot::test::read_binary_pcd(entry.path().string());
    for (double i : pcd.fields.at("intensity")) all.push_back(static_cast<float>(i));
  }
  EXPECT_NEAR(intensity_scale_from(all), 531.0, 10.0);
}

}  // namespace
