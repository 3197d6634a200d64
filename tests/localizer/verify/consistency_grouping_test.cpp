#include "localizer/verify/consistency_grouping.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numeric>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"
#include "tests/support/counting_allocator.hpp"

namespace ishot::localizer {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Isometry3d make_transform(double yaw_deg, double pitch_deg, double roll_deg,
                                 const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * kPi / 180, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch_deg * kPi / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll_deg * kPi / 180, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / kPi;
}

// A scan and a place as keypoint sets: `inliers` source keypoints are seen in the place at
// T * s (+ noise); the rest of the correspondences pair a keypoint with a random place keypoint.
struct Scene {
  std::vector<Eigen::Vector3f> source, target;
  std::vector<Correspondence> correspondences;
  std::vector<uint32_t> true_inliers;  // indices into correspondences, ascending
};

Scene make_scene(const Eigen::Isometry3d& T, int inliers, int outliers, double noise_m,
                 uint32_t seed, bool collinear = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(-40.0f, 40.0f), uz(-2.0f, 4.0f), ud(0.0f, 1.0f);
  std::normal_distribution<double> noise(0.0, noise_m);
  Scene scene;
  // Keypoints at least 2 m apart in each set, as ISS non-maximum suppression (1.2 m) keeps them
  // apart: no wrong keypoint lies within the 1 m inlier distance of a right one.
  auto far_from_all = [](const std::vector<Eigen::Vector3f>& set, const Eigen::Vector3f& p) {
    return std::all_of(set.begin(), set.end(),
                       [&](const Eigen::Vector3f& q) { return (p - q).norm() > 2.0f; });
  };
  const int n_source = inliers + outliers;
  int attempts = 0;  // a bound so that a too dense request fails instead of looping
  while (static_cast<int>(scene.source.size()) < n_source && ++attempts < 100000) {
    const Eigen::Vector3f p(ux(rng), collinear ? 0.0f : ux(rng), collinear ? 0.0f : uz(rng));
    if (far_from_all(scene.source, p)) scene.source.push_back(p);
  }
  // The place: the images of the inlier keypoints, then as many unrelated keypoints.
  for (int i = 0; i < inliers; ++i) {
    const Eigen::Vector3d s = scene.source[i].cast<double>();
    const Eigen::Vector3d m =
        T * s + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)) * (noise_m > 0 ? 1.0 : 0.0);
    scene.target.push_back(m.cast<float>());
  }
  while (static_cast<int>(scene.target.size()) < inliers + n_source && ++attempts < 200000) {
    const Eigen::Vector3f p(ux(rng) + 10.0f, ux(rng) - 5.0f, uz(rng));
    if (far_from_all(scene.target, p)) scene.target.push_back(p);
  }
  EXPECT_EQ(scene.source.size() + scene.target.size(), std::size_t(inliers + 2 * n_source));
  std::vector<int> order(n_source);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);  // inliers and outliers interleaved
  for (const int q : order) {
    Correspondence c;
    c.query = static_cast<uint32_t>(q);
    c.descriptor_dist = ud(rng);  // no relation to correctness
    if (q < inliers) {
      c.target = static_cast<uint32_t>(q);
      scene.true_inliers.push_back(static_cast<uint32_t>(scene.correspondences.size()));
    } else {
      std::uniform_int_distribution<uint32_t> pick(0,
                                                   static_cast<uint32_t>(scene.target.size() - 1));
      do {
        c.target = pick(rng);
      } while (c.target == c.query);
    }
    scene.correspondences.push_back(c);
  }
  return scene;
}

GroupingResult run(const GroupingConfig& config, const Scene& scene) {
  ConsistencyGrouping grouping(config);
  GroupingResult result;
  grouping.run(scene.source, scene.target, scene.correspondences, result);
  return result;
}

void expect_finite_identity(const GroupingResult& r) {
  EXPECT_TRUE(r.T_target_source.matrix().allFinite());
  EXPECT_TRUE(r.T_target_source.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(r.inliers.empty());
}

TEST(ConsistencyGrouping, RecoversTransformWithSeventyPercentOutliers) {
  const Eigen::Isometry3d T = make_transform(37.0, 3.0, -2.0, {12.5, -4.0, 0.7});
  for (const float resolution : {7.0f, 2.0f, 0.5f}) {
    for (uint32_t seed = 1; seed <= 5; ++seed) {
      const Scene scene = make_scene(T, 30, 70, 0.0, seed);
      GroupingConfig config;
      config.consensus_resolution_m = resolution;
      const GroupingResult r = run(config, scene);
      ASSERT_TRUE(r.found()) << to_string(r.status) << " seed " << seed;
      EXPECT_LT((r.T_target_source.translation() - T.translation()).norm(), 0.01);
      EXPECT_LT(rotation_error_deg(r.T_target_source, T), 0.1);
      EXPECT_EQ(r.inliers, scene.true_inliers) << "resolution " << resolution << " seed " << seed;
      // The greedy cluster may lose right correspondences to earlier wrong ones sharing their
      // keypoint (more so at 7 m); the inliers are counted over all correspondences.
      EXPECT_GE(r.cluster_size, 8);
      EXPECT_LT(r.rms_m, 1e-4);
    }
  }
}

TEST(ConsistencyGrouping, NoisyInliersWithinNoiseLevel) {
  const Eigen::Isometry3d T = make_transform(-120.0, 1.0, 1.5, {-3.0, 8.0, -0.2});
  const Scene scene = make_scene(T, 40, 90, 0.1, 11);  // 10 cm per axis, like 0.4 m voxels
  const GroupingResult r = run({}, scene);
  ASSERT_TRUE(r.found()) << to_string(r.status);
  EXPECT_LT((r.T_target_source.translation() - T.translation()).norm(), 0.15);
  EXPECT_LT(rotation_error_deg(r.T_target_source, T), 0.5);
  EXPECT_GE(r.inliers.size(), 38u);
  // Every reported inlier is a true one (outliers land metres away).
  for (const uint32_t i : r.inliers) {
    EXPECT_TRUE(std::binary_search(scene.true_inliers.begin(), scene.true_inliers.end(), i)) << i;
  }
  EXPECT_GT(r.rms_m, 0.05);
  EXPECT_LT(r.rms_m, 0.4);
}

TEST(ConsistencyGrouping, FewerThanMinimumConsistentIsNotFound) {
  const Eigen::Isometry3d T = make_transform(10.0, 0.0, 0.0, {1.0, 2.0, 0.0});
  GroupingConfig config;
  config.consensus_resolution_m = 1.0f;
  {
    const Scene scene = make_scene(T, 7, 12, 0.0, 21);
    const GroupingResult r = run(config, scene);
    EXPECT_FALSE(r.found());
    EXPECT_EQ(r.status, GroupingStatus::kNoConsistentCluster);
    expect_finite_identity(r);
  }
  {  // The same with exactly the minimum is found: the threshold is 8, not more.
    const Scene scene = make_scene(T, 8, 12, 0.0, 21);
    const GroupingResult r = run(config, scene);
    ASSERT_TRUE(r.found()) << to_string(r.status);
    EXPECT_EQ(r.inliers.size(), 8u);
  }
  {
    const Scene scene = make_scene(T, 7, 0, 0.0, 22);
    const GroupingResult r = run(config, scene);
    EXPECT_EQ(r.status, GroupingStatus::kTooFewCorrespondences);
    expect_finite_identity(r);
  }
  ConsistencyGrouping grouping(config);
  GroupingResult r;
  grouping.run({}, {}, {}, r);
  EXPECT_EQ(r.status, GroupingStatus::kTooFewCorrespondences);
  expect_finite_identity(r);
}

TEST(ConsistencyGrouping, CollinearKeypointsAreDegenerate) {
  // All keypoints on the x axis: the rotation about it is free, whatever the correspondences.
  const Eigen::Isometry3d T = make_transform(25.0, 0.0, 0.0, {2.0, 1.0, 0.0});
  const Scene scene = make_scene(T, 15, 5, 0.0, 31, /*collinear=*/true);
  const GroupingResult r = run({}, scene);
  EXPECT_EQ(r.status, GroupingStatus::kDegenerate);
  expect_finite_identity(r);
}

TEST(ConsistencyGrouping, DeterministicAndIndependentOfInputOrder) {
  const Eigen::Isometry3d T = make_transform(80.0, -2.0, 4.0, {5.0, 5.0, 1.0});
  Scene scene = make_scene(T, 25, 100, 0.08, 41);
  ConsistencyGrouping grouping({});
  GroupingResult a, b, c;
  grouping.run(scene.source, scene.target, scene.correspondences, a);
  grouping.run(scene.source, scene.target, scene.correspondences, b);
  ASSERT_TRUE(a.found());
  EXPECT_EQ(a.T_target_source.matrix(), b.T_target_source.matrix());  // bit for bit
  EXPECT_EQ(a.inliers, b.inliers);
  // Reversed input order: same sort order (keys are distance, query, target), same result.
  std::vector<Correspondence> reversed(scene.correspondences.rbegin(),
                                       scene.correspondences.rend());
  grouping.run(scene.source, scene.target, reversed, c);
  EXPECT_EQ(a.T_target_source.matrix(), c.T_target_source.matrix());
  std::vector<uint32_t> mapped;
  for (const uint32_t i : c.inliers) {
    mapped.push_back(static_cast<uint32_t>(reversed.size() - 1 - i));
  }
  std::sort(mapped.begin(), mapped.end());
  EXPECT_EQ(mapped, a.inliers);
}

// Plain reference of the greedy consensus of the best seed (Chen & Bhanu 2007, as PCL loops):
// in descriptor order, a correspondence joins when compatible with every member.
int reference_first_cluster(const Scene& scene, float resolution) {
  std::vector<uint32_t> order(scene.correspondences.size());
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    return scene.correspondences[a].descriptor_dist < scene.correspondences[b].descriptor_dist;
  });
  std::vector<uint32_t> members{order[0]};
  for (std::size_t j = 1; j < order.size(); ++j) {
    const Correspondence& cj = scene.correspondences[order[j]];
    bool ok = true;
    for (const uint32_t k : members) {
      const Correspondence& ck = scene.correspondences[k];
      const double ds = (scene.source[cj.query] - scene.source[ck.query]).cast<double>().norm();
      const double dm = (scene.target[cj.target] - scene.target[ck.target]).cast<double>().norm();
      ok = ok && cj.query != ck.query && cj.target != ck.target && std::abs(ds - dm) < resolution;
    }
    if (ok) members.push_back(order[j]);
  }
  return static_cast<int>(members.size());
}

TEST(ConsistencyGrouping, ClusterEqualsPlainGreedyReference) {
  const Eigen::Isometry3d T = make_transform(15.0, 0.0, 0.0, {0.0, 3.0, 0.0});
  for (const float resolution : {7.0f, 3.0f, 1.0f}) {
    Scene scene = make_scene(T, 30, 120, 0.1, 51);
    // The best descriptor distance goes to a true inlier, so the first cluster is evaluated.
    scene.correspondences[scene.true_inliers[0]].descriptor_dist = -1.0f;
    GroupingConfig config;
    config.consensus_resolution_m = resolution;
    config.max_seeds = 1;
    const GroupingResult r = run(config, scene);
    ASSERT_TRUE(r.found());
    EXPECT_EQ(r.clusters_evaluated, 1);
    EXPECT_EQ(r.cluster_size, reference_first_cluster(scene, resolution)) << resolution;
  }
}

TEST(ConsistencyGrouping, OneToOneAndTruncation) {
  const Eigen::Isometry3d T = make_transform(0.0, 0.0, 0.0, {1.0, 0.0, 0.0});
  Scene scene = make_scene(T, 20, 10, 0.0, 61);
  // Duplicate every inlier correspondence with a worse distance: a cluster uses each once.
  const std::size_t n = scene.correspondences.size();
  for (std::size_t i = 0; i < n; ++i) {
    Correspondence c = scene.correspondences[i];
    c.descriptor_dist += 2.0f;
    scene.correspondences.push_back(c);
  }
  GroupingResult r = run({}, scene);
  ASSERT_TRUE(r.found());
  EXPECT_EQ(r.inliers, scene.true_inliers);  // the better copies
  // Only the best 8 correspondences (all outliers here) are kept: nothing consistent.
  for (std::size_t i = 0; i < n; ++i) {
    Correspondence& c = scene.correspondences[i];
    c.descriptor_dist = (c.query < 20 ? 1.0f : 0.0f) + 0.01f * float(i);
  }
  GroupingConfig config;
  config.max_correspondences = 8;
  config.consensus_resolution_m = 0.5f;
  r = run(config, scene);
  EXPECT_FALSE(r.found());
}

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

// The cost of one candidate at a full scan's size: 300 scan x 350 place SHOT rows, 30% right.
TEST(ConsistencyGrouping, CandidateCostAt300x350) {
  platform::ThreadFactory factory;
  platform::WorkerPool pool(factory, {.workers = 1});
  std::mt19937 rng(71);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  DescriptorBlock scan(300, kShotDims), place(350, kShotDims);
  for (std::size_t r = 0; r < 300; ++r) {
    for (float& v : scan.row(r)) v = u(rng);
  }
  for (std::size_t r = 0; r < 350; ++r) {
    for (float& v : place.row(r)) v = u(rng);
  }
  const Eigen::Isometry3d T = make_transform(-60.0, 1.0, 0.5, {4.0, -2.0, 0.3});
  const Scene scene = make_scene(T, 90, 210, 0.1, 72);
  for (const int k : {1, 4}) {
    std::vector<Correspondence> matched;
    constexpr int kRepeats = 10;
    const double c0 = cpu_ms();
    for (int i = 0; i < kRepeats; ++i) {
      find_correspondences(scan, place, {.neighbors = k}, pool, matched);
    }
    const double match_ms = (cpu_ms() - c0) / kRepeats;
    ASSERT_EQ(matched.size(), 300u * static_cast<std::size_t>(k));
    // The scene's correspondences, with k - 1 extra wrong ones per scan keypoint.
    std::vector<Correspondence> correspondences = scene.correspondences;
    std::uniform_int_distribution<uint32_t> pick(0, static_cast<uint32_t>(scene.target.size() - 1));
    for (int extra = 1; extra < k; ++extra) {
      for (uint32_t q = 0; q < 300; ++q) correspondences.push_back({q, pick(rng), 1.0f + u(rng)});
    }
    ConsistencyGrouping grouping({});
    GroupingResult r;
    const double c1 = cpu_ms();
    for (int i = 0; i < kRepeats; ++i) {
      grouping.run(scene.source, scene.target, correspondences, r);
    }
    const double group_ms = (cpu_ms() - c1) / kRepeats;
    std::printf(
        "300 x 350 keypoints, k=%d: correspondences %.2f ms CPU, grouping of %zu: %.2f ms "
        "CPU, %zu inliers\n",
        k, match_ms, correspondences.size(), group_ms, r.inliers.size());
    ASSERT_TRUE(r.found());
    EXPECT_LT((r.T_target_source.translation() - T.translation()).norm(), 0.1);
    EXPECT_GE(r.inliers.size(), 85u);
  }
}

TEST(ConsistencyGrouping, RunDoesNotAllocateOnceInliersHaveGrown) {
  const Eigen::Isometry3d T = make_transform(33.0, 0.0, 1.0, {2.0, 2.0, 0.0});
  const Scene scene = make_scene(T, 40, 200, 0.1, 81);
  ConsistencyGrouping grouping({});
  GroupingResult r;
  grouping.run(scene.source, scene.target, scene.correspondences, r);
  ASSERT_TRUE(r.found());
  const uint64_t before = g_allocations.load();
  for (int i = 0; i < 3; ++i) grouping.run(scene.source, scene.target, scene.correspondences, r);
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_TRUE(r.found());
}

TEST(ConsistencyGrouping, RejectsBadConfigAndIndices) {
  auto bad = [](auto mutate) {
    GroupingConfig config;
    mutate(config);
    EXPECT_THROW(ConsistencyGrouping{config}, std::invalid_argument);
  };
  bad([](GroupingConfig& c) { c.consensus_resolution_m = 0.0f; });
  bad([](GroupingConfig& c) { c.min_cluster_size = 2; });
  bad([](GroupingConfig& c) { c.max_seeds = 0; });
  bad([](GroupingConfig& c) { c.max_correspondences = 7; });
  bad([](GroupingConfig& c) { c.inlier_distance_m = -1.0f; });
  bad([](GroupingConfig& c) { c.refit_iterations = -1; });
  ConsistencyGrouping grouping({});
  const std::vector<Eigen::Vector3f> points(3, Eigen::Vector3f::Zero());
  const std::vector<Correspondence> out_of_range{{0, 3, 0.0f}};
  GroupingResult r;
  EXPECT_THROW(grouping.run(points, points, out_of_range, r), std::out_of_range);
}

}  // namespace
}  // namespace ishot::localizer

namespace ishot::localizer {
namespace {

// The right correspondences among many wrong ones that have the BETTER descriptor distances (as
// k > 1 candidates per keypoint, or a scan seen from another side, give): the paper's seeds by
// descriptor distance all start from wrong ones; seeds by consistency degree find the cluster.
TEST(ConsistencyGrouping, ConsistencyOrderFindsClusterBehindBetterDescriptors) {
  const Eigen::Isometry3d T = make_transform(140.0, 2.0, -1.0, {6.0, -3.0, 0.5});
  Scene scene = make_scene(T, 12, 240, 0.05, 17);
  for (const uint32_t i : scene.true_inliers) scene.correspondences[i].descriptor_dist += 2.0f;
  GroupingConfig config;
  config.max_seeds = 16;
  const GroupingResult by_descriptor = run(config, scene);
  EXPECT_FALSE(by_descriptor.found() &&
               by_descriptor.T_target_source.translation().isApprox(T.translation(), 0.05));
  config.order = GroupingOrder::kConsistency;
  const GroupingResult by_consistency = run(config, scene);
  ASSERT_TRUE(by_consistency.found());
  EXPECT_LT((by_consistency.T_target_source.translation() - T.translation()).norm(), 0.2);
  EXPECT_LT(rotation_error_deg(by_consistency.T_target_source, T), 1.0);
  EXPECT_GE(by_consistency.inliers.size(), 10u);
}

TEST(ConsistencyGrouping, ConsistencyOrderRunDoesNotAllocateOnceSized) {
  const Scene scene = make_scene(make_transform(30, 0, 0, {1, 2, 0}), 20, 100, 0.02, 5);
  GroupingConfig config;
  config.order = GroupingOrder::kConsistency;
  ConsistencyGrouping grouping(config);
  GroupingResult result;
  grouping.run(scene.source, scene.target, scene.correspondences, result);  // grows inliers
  const uint64_t before = g_allocations.load();
  grouping.run(scene.source, scene.target, scene.correspondences, result);
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_TRUE(result.found());
}

}  // namespace
}  // namespace ishot::localizer
