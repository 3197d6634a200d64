#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/extract.hpp"
#include "localizer/verify/consistency_grouping.hpp"
#include "localizer/verify/correspondences.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"
#include "tests/support/kitti_scans.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::localizer {
namespace {

using ishot::test::kitti_velo_pose;
using ishot::test::read_kitti_bin;

constexpr double kPi = 3.14159265358979323846;

double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / kPi;
}

struct Described {
  PreparedCloud prepared;
  DescriptorBlock shot;
  std::vector<Eigen::Vector3f> positions;
};

// The paper's per-cloud pipeline (40 m crop, Sec. IV-B) and SHOT, the verification descriptor.
void describe_scan(const std::filesystem::path& dir, const std::string& frame, float max_range_m,
                   platform::WorkerPool& pool, Described& out) {
  FeatureConfig config;
  config.max_range_m = max_range_m;
  const Cloud cloud = read_kitti_bin(dir / "velodyne" / (frame + ".bin"));
  prepare_cloud(cloud, Eigen::Vector3f::Zero(), config, pool, out.prepared);
  describe(out.prepared, DescriptorKind::kShot, IntensityChannel::kRaw, config, pool, out.shot);
  keypoint_positions(out.prepared.voxels, out.prepared.keypoints, out.positions);
}

struct Timed {
  GroupingResult result;
  std::size_t correspondences = 0;
  double match_ms = 0, group_ms = 0;          // wall clock, mean over the repeats
  double match_cpu_ms = 0, group_cpu_ms = 0;  // process CPU time (all workers), mean
};

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

Timed verify(const Described& scan, const Described& place, int k, const GroupingConfig& config,
             platform::WorkerPool& pool, int repeats = 1) {
  using Clock = std::chrono::steady_clock;
  Timed out;
  std::vector<Correspondence> correspondences;
  ConsistencyGrouping grouping(config);
  for (int rep = 0; rep < repeats; ++rep) {
    const auto t0 = Clock::now();
    const double c0 = cpu_ms();
    find_correspondences(scan.shot, place.shot, {.neighbors = k}, pool, correspondences);
    const auto t1 = Clock::now();
    const double c1 = cpu_ms();
    grouping.run(scan.positions, place.positions, correspondences, out.result);
    const auto t2 = Clock::now();
    const double c2 = cpu_ms();
    out.match_ms += std::chrono::duration<double, std::milli>(t1 - t0).count() / repeats;
    out.group_ms += std::chrono::duration<double, std::milli>(t2 - t1).count() / repeats;
    out.match_cpu_ms += (c1 - c0) / repeats;
    out.group_cpu_ms += (c2 - c1) / repeats;
  }
  out.correspondences = correspondences.size();
  return out;
}

// The paper's verification (Sec. IV-F, V-C) on scan pairs 0.5-0.9 m apart: SHOT
// correspondences, grouping with a minimum cluster of 8 at 7 m and at 1.2 m resolution; the
// coarse transform is within 0.3 m / 2 deg of the ground truth (ICP refines it later).
TEST(KittiVerify, NearbyScansRecoverGroundTruth) {
  ISHOT_SHARED_FILE(dir, "real-scans/kitti00-start");
  ISHOT_SHARED_FILE(bin0, "real-scans/kitti00-start/velodyne/000000.bin");
  ISHOT_SHARED_FILE(bin1, "real-scans/kitti00-start/velodyne/000001.bin");
  platform::ThreadFactory factory;
  platform::WorkerPool pool(factory, {.workers = 2});
  const std::pair<const char*, const char*> pairs[] = {
      {"000000", "000001"}, {"000094", "000095"}, {"000198", "000199"}};
  for (const auto& [place_id, scan_id] : pairs) {
    Described place, scan;
    describe_scan(dir, place_id, 40.0f, pool, place);
    describe_scan(dir, scan_id, 40.0f, pool, scan);
    const Eigen::Isometry3d T_gt =
        kitti_velo_pose(dir, place_id).inverse() * kitti_velo_pose(dir, scan_id);
    for (const int k : {1, 2, 4}) {
      for (const float resolution : {7.0f, 1.2f}) {
        GroupingConfig config;
        config.consensus_resolution_m = resolution;
        const Timed t = verify(scan, place, k, config, pool);
        const GroupingResult& r = t.result;
        const double dt = (r.T_target_source.translation() - T_gt.translation()).norm();
        const double dr = rotation_error_deg(r.T_target_source, T_gt);
        std::printf(
            "%s <- %s (%.2f m), %zu x %zu keypoints, k=%d, %.1f m: %zu correspondences, %s, "
            "cluster %d, %zu inliers, rms %.3f m; error %.3f m %.3f deg\n",
            place_id, scan_id, T_gt.translation().norm(), scan.positions.size(),
            place.positions.size(), k, double(resolution), t.correspondences, to_string(r.status),
            r.cluster_size, r.inliers.size(), r.rms_m, dt, dr);
        ASSERT_TRUE(r.found()) << to_string(r.status);
        EXPECT_LT(dt, 0.3);
        EXPECT_LT(dr, 2.0);
        EXPECT_GE(r.inliers.size(), 30u);
      }
    }
  }
}

// Time per candidate at about 300 x 350 keypoints (80 m range instead of 40 m) and the same
// accuracy bound.
TEST(KittiVerify, TimePerCandidate) {
  ISHOT_SHARED_FILE(dir, "real-scans/kitti00-start");
  ISHOT_SHARED_FILE(bin0, "real-scans/kitti00-start/velodyne/000000.bin");
  ISHOT_SHARED_FILE(bin1, "real-scans/kitti00-start/velodyne/000001.bin");
  platform::ThreadFactory factory;
  platform::WorkerPool one(factory, {.workers = 1});
  platform::WorkerPool two(factory, {.workers = 2});
  Described place, scan;
  describe_scan(dir, "000000", 0.0f, two, place);
  describe_scan(dir, "000001", 0.0f, two, scan);
  const Eigen::Isometry3d T_gt =
      kitti_velo_pose(dir, "000000").inverse() * kitti_velo_pose(dir, "000001");
  for (const int k : {1, 4}) {
    for (platform::WorkerPool* pool : {&one, &two}) {
      const Timed t = verify(scan, place, k, {}, *pool, 20);
      const GroupingResult& r = t.result;
      std::printf(
          "%zu x %zu keypoints, k=%d, %d worker(s): %zu correspondences, %s, %zu inliers, "
          "error %.3f m %.3f deg; per candidate: correspondences %.2f ms (CPU %.2f ms), "
          "grouping %.2f ms (CPU %.2f ms)\n",
          scan.positions.size(), place.positions.size(), k, pool->size(), t.correspondences,
          to_string(r.status), r.inliers.size(),
          (r.T_target_source.translation() - T_gt.translation()).norm(),
          rotation_error_deg(r.T_target_source, T_gt), t.match_ms, t.match_cpu_ms, t.group_ms,
          t.group_cpu_ms);
      ASSERT_TRUE(r.found());
      EXPECT_LT((r.T_target_source.translation() - T_gt.translation()).norm(), 0.3);
      EXPECT_LT(rotation_error_deg(r.T_target_source, T_gt), 2.0);
    }
  }
}

// Places 58-104 m apart share no structure: no transform with min_cluster_size inliers.
TEST(KittiVerify, DistantPlacesAreRejected) {
  ISHOT_SHARED_FILE(dir, "real-scans/kitti00-start");
  ISHOT_SHARED_FILE(bin0, "real-scans/kitti00-start/velodyne/000000.bin");
  platform::ThreadFactory factory;
  platform::WorkerPool pool(factory, {.workers = 2});
  Described s0, s94, s198;
  describe_scan(dir, "000000", 40.0f, pool, s0);
  describe_scan(dir, "000094", 40.0f, pool, s94);
  describe_scan(dir, "000198", 40.0f, pool, s198);
  const std::pair<const Described*, const Described*> pairs[] = {
      {&s0, &s94}, {&s0, &s198}, {&s94, &s198}, {&s94, &s0}};
  for (const auto& [scan, place] : pairs) {
    for (const int k : {1, 4}) {
      for (const float resolution : {7.0f, 1.2f}) {
        GroupingConfig config;
        config.consensus_resolution_m = resolution;
        const Timed t = verify(*scan, *place, k, config, pool);
        std::printf("distant pair, k=%d, %.1f m: %s, %d clusters >= 8, at most %d inliers\n", k,
                    double(resolution), to_string(t.result.status), t.result.clusters_evaluated,
                    t.result.max_inliers);
        EXPECT_FALSE(t.result.found());
        EXPECT_LT(t.result.max_inliers, 8);
      }
    }
  }
}

}  // namespace
}  // namespace ishot::localizer
