#include "localizer/features/extract.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/match/matcher.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"
#include "tests/support/kitti_scans.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::localizer {
namespace {

using ishot::test::kitti_feature_config;
using ishot::test::kitti_velo_pose;
using ishot::test::read_kitti_bin;

struct MutualResult {
  std::size_t mutual = 0, close = 0;  // mutual nearest neighbours; of them within 1.5 m by GT
  double chance = 0;                  // share of all keypoint pairs within 1.5 m
};

// Scan 1's rows matched against scan 0's and back; a mutual match is correct when the two
// keypoints lie within 1.5 m after the ground-truth transform.
MutualResult mutual_matches(const PreparedCloud& scan0, const PreparedCloud& scan1,
                            const DescriptorBlock& d0, const DescriptorBlock& d1,
                            const Eigen::Isometry3d& T_0_1, platform::WorkerPool& pool) {
  DescriptorDatabase db0(d0.dims()), db1(d1.dims());
  db0.add_place(d0, 0);
  db1.add_place(d1, 1);
  Matcher matcher({}, pool.size());
  std::vector<Match2> m10, m01;
  matcher.match(db0, d1, pool, m10);
  matcher.match(db1, d0, pool, m01);
  auto keypoint0 = [&](uint32_t db_row) -> Eigen::Vector3d {
    return scan0.voxels.point(scan0.keypoints[db0.entry(db_row).keypoint]).cast<double>();
  };
  auto keypoint1 = [&](std::size_t q) -> Eigen::Vector3d {
    return T_0_1 * scan1.voxels.point(scan1.keypoints[q]).cast<double>();
  };
  MutualResult result;
  for (std::size_t q = 0; q < m10.size(); ++q) {
    if (!m10[q].valid()) continue;
    const Match2& back = m01[db0.entry(m10[q].best).keypoint];
    if (!back.valid() || db1.entry(back.best).keypoint != q) continue;
    ++result.mutual;
    if ((keypoint0(m10[q].best) - keypoint1(q)).norm() < 1.5) ++result.close;
  }
  std::size_t pairs = 0, close_pairs = 0;
  for (std::size_t q = 0; q < m10.size(); ++q) {
    if (d1.status(q) != FeatureStatus::kOk) continue;
    for (uint32_t r = 0; r < db0.size(); ++r) {
      ++pairs;
      if ((keypoint0(r) - keypoint1(q)).norm() < 1.5) ++close_pairs;
    }
  }
  result.chance = pairs == 0 ? 0.0 : static_cast<double>(close_pairs) / static_cast<double>(pairs);
  return result;
}

TEST(KittiMatch, SamePlaceScansMatchFarAboveChance) {
  ISHOT_SHARED_FILE(path0, "real-scans/kitti00-start/velodyne/000000.bin");
  ISHOT_SHARED_FILE(path1, "real-scans/kitti00-start/velodyne/000001.bin");
  ISHOT_SHARED_FILE(poses_path, "real-scans/kitti00-start/poses.txt");
  ISHOT_SHARED_FILE(calib_path, "real-scans/kitti00-start/calib.txt");
  platform::ThreadFactory factory;
  platform::WorkerPool pool(factory, {.workers = 2});
  // KITTI: T_w_velo(i) = P_i * Tr (real-scans/PROVENANCE.md); poses.txt line k is frame k here.
  const Eigen::Isometry3d T_0_1 = kitti_velo_pose(poses_path, calib_path, 0).inverse() *
                                  kitti_velo_pose(poses_path, calib_path, 1);
  ASSERT_NEAR(T_0_1.translation().norm(), 0.86, 0.05);  // PROVENANCE.md: 0.86 m per frame
  const FeatureConfig config = kitti_feature_config();
  PreparedCloud scan0, scan1;
  const Cloud cloud0 = read_kitti_bin(path0), cloud1 = read_kitti_bin(path1);
  // No calibration for KITTI: the raw reflectance stands in for both channels.
  prepare_cloud(cloud0, cloud0.intensity, Eigen::Vector3f::Zero(), config, pool, scan0);
  prepare_cloud(cloud1, cloud1.intensity, Eigen::Vector3f::Zero(), config, pool, scan1);
  for (const auto& entry : kDescriptorNames) {
    DescriptorBlock d0, d1;
    describe(scan0, entry.kind, entry.intensity, config, pool, d0);
    describe(scan1, entry.kind, entry.intensity, config, pool, d1);
    const MutualResult r = mutual_matches(scan0, scan1, d0, d1, T_0_1, pool);
    const double share =
        r.mutual == 0 ? 0.0 : static_cast<double>(r.close) / static_cast<double>(r.mutual);
    std::printf(
        "kitti 000001 -> 000000, %-7s: %zu / %zu keypoints; %zu mutual matches, %zu "
        "within 1.5 m (%.1f %%); chance %.2f %%\n",
        std::string(entry.name).c_str(), scan1.keypoints.size(), scan0.keypoints.size(), r.mutual,
        r.close, 100 * share, 100 * r.chance);
    if (entry.kind == DescriptorKind::kShot) {
      EXPECT_GE(r.close, 20u);
      EXPECT_GT(share, 20 * r.chance);
    }
  }
}

}  // namespace
}  // namespace ishot::localizer
