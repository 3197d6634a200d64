// The map's fit level (median ICP residual of its own place pairs) on real KITTI scans: which
// pairs count, that noise raises it, that identical places fit at ~0, and the stored value's
// parsing.
#include "localizer/localize/fit_level.hpp"

#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "localizer/localize/map_builder.hpp"
#include "platform/thread.hpp"
#include "tests/support/kitti_map.hpp"
#include "tests/support/kitti_scans.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::localizer {
namespace {

struct Frame {
  int frame;
  double t_s;
  double noise_m;  // Gaussian noise added to every coordinate of the cloud
};

// A map of KITTI 00 frames (world frame by their ground truth), one place each.
PlaceDb kitti_places(const std::vector<Frame>& frames, platform::WorkerPool& pool) {
  const auto poses = test::kitti00_poses();
  MapBuildConfig config;
  config.features = test::kitti_feature_config();
  config.intensity = IntensityChannel::kRaw;
  MapBuilder builder(config);
  std::mt19937 rng(7);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    std::normal_distribution<float> noise(0.0f, static_cast<float>(frames[k].noise_m));
    const Cloud velo = test::kitti00_frame(frames[k].frame);
    const Eigen::Isometry3f T = poses.at(frames[k].frame).cast<float>();
    Place place;
    place.id = static_cast<uint32_t>(k);
    place.center_t_ns = static_cast<int64_t>(frames[k].t_s * 1e9);
    place.T_world_base = poses.at(frames[k].frame);
    for (std::size_t i = 0; i < velo.size(); ++i) {
      Eigen::Vector3f p = T * velo.point(i);
      if (frames[k].noise_m > 0.0) p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
      place.cloud.push_back(p.x(), p.y(), p.z(), velo.intensity[i]);
    }
    builder.add_place(place, T.translation(), pool);
  }
  return builder.take();
}

class FitLevel : public ::testing::Test {
 protected:
  void SetUp() override { ISHOT_SHARED_FILE(f, "real-scans/kitti00-start/velodyne/000005.bin"); }
  platform::ThreadFactory factory_;
  platform::WorkerPool pool_{factory_, {.workers = 2}};
};

TEST_F(FitLevel, RealScansFitAtTheirNoiseAndNoiseRaisesIt) {
  FitLevelConfig config;
  config.min_apart_m = 1.0;  // frames 0 and 5 are ~4 m apart
  const PlaceDb clean = kitti_places({{0, 0.0, 0.0}, {5, 20.0, 0.0}}, pool_);
  const std::optional<double> level = map_fit_residual_m2(clean.view(), config, pool_);
  ASSERT_TRUE(level.has_value());
  EXPECT_GT(*level, 1e-4);
  EXPECT_LT(*level, 0.03);
  // 10 cm of noise on the second scan's points: its voxels' centroids scatter off the planes.
  const PlaceDb noisy = kitti_places({{0, 0.0, 0.0}, {5, 20.0, 0.1}}, pool_);
  const std::optional<double> noisy_level = map_fit_residual_m2(noisy.view(), config, pool_);
  ASSERT_TRUE(noisy_level.has_value());
  EXPECT_GT(*noisy_level, 1.5 * *level);
}

TEST_F(FitLevel, PairsMustBeApartInSpaceAndTime) {
  FitLevelConfig config;
  config.min_apart_m = 1.0;
  // 5 s apart: places of overlapping windows of one drive would share their raw points.
  const PlaceDb close_in_time = kitti_places({{0, 0.0, 0.0}, {5, 5.0, 0.0}}, pool_);
  EXPECT_FALSE(map_fit_residual_m2(close_in_time.view(), config, pool_).has_value());
  // The same scan twice: no pair under min_apart_m; with 0, identical voxels fit at ~0.
  const PlaceDb twins = kitti_places({{0, 0.0, 0.0}, {0, 20.0, 0.0}}, pool_);
  EXPECT_FALSE(map_fit_residual_m2(twins.view(), config, pool_).has_value());
  config.min_apart_m = 0.0;
  const std::optional<double> same = map_fit_residual_m2(twins.view(), config, pool_);
  ASSERT_TRUE(same.has_value());
  EXPECT_LT(*same, 1e-8);
  // One place: nothing to pair.
  const PlaceDb one = kitti_places({{0, 0.0, 0.0}}, pool_);
  EXPECT_FALSE(map_fit_residual_m2(one.view(), config, pool_).has_value());
}

TEST_F(FitLevel, StoredValueIsReadAndCheckedFromTheMetadata) {
  PlaceDb db = kitti_places({{0, 0.0, 0.0}}, pool_);
  EXPECT_FALSE(stored_fit_residual_m2(db.view()).has_value());  // older databases
  db.metadata.emplace_back(kFitResidualKey, "0.0125");
  EXPECT_DOUBLE_EQ(*stored_fit_residual_m2(db.view()), 0.0125);
  for (const char* bad : {"abc", "-0.01", "0", "0.01x", ""}) {
    db.metadata.back().second = bad;
    EXPECT_THROW((void)stored_fit_residual_m2(db.view()), PlaceDbError) << bad;
  }
}

}  // namespace
}  // namespace ishot::localizer
