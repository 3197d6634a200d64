#include "localizer/features/iss.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <random>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "localizer/features/normals.hpp"
#include "localizer/features/voxel_grid.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::localizer {
namespace {

platform::ThreadFactory& factory() {
  static platform::ThreadFactory f;
  return f;
}

// Sample spacing near the 0.4 m voxel size, but with no lattice point within 3 cm of the 2.4 m
// salient sphere (0.37 * sqrt(41) = 2.369, 0.37 * sqrt(45) = 2.482): on a 0.4 m lattice, points
// exactly on the sphere enter or leave by float rounding and break the in-plane symmetry, which
// ISS (correctly) reads as an anisotropic patch.
constexpr float kStep = 0.37f;
constexpr float kHalfPlane = 30 * kStep;  // ground plane [-11.1, 11.1]^2
constexpr float kBoxHalf = 4 * kStep;     // box [-1.48, 1.48]^2 x [0, kBoxHeight]
constexpr float kBoxHeight = 6 * kStep;

// A box standing on a plane, every surface sampled on a 0.4 m grid with 1 cm noise.
Cloud box_on_plane(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  Cloud c;
  auto add = [&](float x, float y, float z) {
    c.push_back(x + noise(rng), y + noise(rng), z + noise(rng), 0.0f);
  };
  const int plane_steps = static_cast<int>(std::lround(kHalfPlane / kStep));
  for (int i = -plane_steps; i <= plane_steps; ++i) {
    for (int j = -plane_steps; j <= plane_steps; ++j) {
      const float x = kStep * static_cast<float>(i), y = kStep * static_cast<float>(j);
      if (std::fabs(x) < kBoxHalf && std::fabs(y) < kBoxHalf) continue;  // under the box
      add(x, y, 0.0f);
    }
  }
  const int box_steps = static_cast<int>(std::lround(kBoxHalf / kStep));
  const int height_steps = static_cast<int>(std::lround(kBoxHeight / kStep));
  for (int i = -box_steps; i <= box_steps; ++i) {
    for (int j = -box_steps; j <= box_steps; ++j) {
      add(kStep * static_cast<float>(i), kStep * static_cast<float>(j), kBoxHeight);  // top
    }
    for (int k = 1; k < height_steps; ++k) {  // four sides
      const float s = kStep * static_cast<float>(i), z = kStep * static_cast<float>(k);
      add(s, -kBoxHalf, z);
      add(s, kBoxHalf, z);
      if (std::abs(i) != box_steps) {
        add(-kBoxHalf, s, z);
        add(kBoxHalf, s, z);
      }
    }
  }
  return c;
}

struct Detected {
  Cloud cloud;
  Keypoints keypoints;
};

Detected detect(const Cloud& cloud, int workers, const IssConfig& config = {}) {
  Detected d{cloud, {}};
  const NeighborSearch search(d.cloud);
  platform::WorkerPool pool(factory(), {.workers = workers});
  Normals normals;
  estimate_normals(d.cloud, search, Eigen::Vector3f(3.0f, 5.0f, 30.0f), {}, pool, normals);
  detect_iss(d.cloud, search, normals, config, pool, d.keypoints);
  return d;
}

float distance_to_box_corner(const Eigen::Vector3f& p) {
  float best = 1e9f;
  for (const float x : {-kBoxHalf, kBoxHalf}) {
    for (const float y : {-kBoxHalf, kBoxHalf}) {
      for (const float z : {0.0f, kBoxHeight})
        best = std::min(best, (p - Eigen::Vector3f(x, y, z)).norm());
    }
  }
  return best;
}

bool near_outer_edge(const Eigen::Vector3f& p, float margin) {
  return std::fabs(p.x()) > kHalfPlane - margin || std::fabs(p.y()) > kHalfPlane - margin;
}

TEST(DetectIss, BoxOnAPlaneGivesKeypointsNearTheBoxCornersOnly) {
  const Detected d = detect(box_on_plane(1), 2);
  ASSERT_TRUE(std::is_sorted(d.keypoints.begin(), d.keypoints.end()));
  ASSERT_GE(d.keypoints.size(), 4u);
  int top = 0;
  for (uint32_t k : d.keypoints) {
    const Eigen::Vector3f p = d.cloud.point(k);
    // Corners, or the box's edges close to them: nothing on the flat plane or the outer edge.
    EXPECT_LT(distance_to_box_corner(p), 1.6f) << "keypoint " << k << " at " << p.transpose();
    top += p.z() > kBoxHeight - 0.1f && distance_to_box_corner(p) < 1.0f ? 1 : 0;
  }
  EXPECT_GE(top, 4) << "one keypoint near each top corner expected";
}

TEST(DetectIss, BoundaryRemovalDropsKeypointsOnTheCloudEdge) {
  // Without the flatness floor, plain ISS fires on the noisy plane, most of all along its outer
  // edge where the neighbourhood is a half disc (l2/l1 about 0.6).
  IssConfig plain;
  plain.min_l3_over_l1 = 0.0f;
  plain.border_radius_m = 0.0f;
  IssConfig with_border = plain;
  with_border.border_radius_m = 1.2f;
  const Detected without = detect(box_on_plane(2), 1, plain);
  const Detected with = detect(box_on_plane(2), 1, with_border);
  int edge_without = 0;
  for (uint32_t k : without.keypoints)
    edge_without += near_outer_edge(without.cloud.point(k), 0.2f);
  EXPECT_GE(edge_without, 3);
  std::printf("rim keypoints without boundary removal: %d of %zu, with: %zu in all\n", edge_without,
              without.keypoints.size(), with.keypoints.size());
  for (uint32_t k : with.keypoints) {
    EXPECT_FALSE(near_outer_edge(with.cloud.point(k), 0.2f))
        << "keypoint " << k << " at " << with.cloud.point(k).transpose();
  }
}

// Plain reference: brute-force neighbours, the same definitions in double precision.
Keypoints reference_iss(const Cloud& c, const Normals& normals, const IssConfig& cfg) {
  const std::size_t n = c.size();
  auto within = [&](std::size_t i, float r) {
    std::vector<std::size_t> out;
    for (std::size_t j = 0; j < n; ++j) {
      if ((c.point(j) - c.point(i)).squaredNorm() < r * r) out.push_back(j);
    }
    return out;
  };
  std::vector<double> weight(n, 1.0);
  for (std::size_t i = 0; i < n && cfg.density_radius_m > 0; ++i)
    weight[i] = 1.0 / static_cast<double>(within(i, cfg.density_radius_m).size());
  std::vector<double> l3(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto nb = within(i, cfg.salient_radius_m);
    if (nb.size() < static_cast<std::size_t>(cfg.min_neighbors)) continue;
    Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
    double ws = 0;
    for (std::size_t j : nb) {
      const Eigen::Vector3d d = (c.point(j) - c.point(i)).cast<double>();
      s += weight[j] * d * d.transpose();
      ws += weight[j];
    }
    const Eigen::Vector3d e = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(
                                  cfg.density_radius_m > 0 ? Eigen::Matrix3d(s / ws) : s)
                                  .eigenvalues();
    if (!(e(1) / e(2) < cfg.gamma_21 && e(0) / e(1) < cfg.gamma_32 &&
          e(0) >= cfg.min_l3_over_l1 * e(2))) {
      continue;
    }
    // Boundary: largest angular gap of the tangent-plane projections.
    const Eigen::Vector3d nrm = normals.normal(i).cast<double>();
    const Eigen::Vector3d u = nrm.unitOrthogonal(), v = nrm.cross(u);
    std::vector<double> angles;
    for (std::size_t j : within(i, cfg.border_radius_m)) {
      if (j == i) continue;
      const Eigen::Vector3d d = (c.point(j) - c.point(i)).cast<double>();
      angles.push_back(std::atan2(d.dot(v), d.dot(u)));
    }
    if (!normals.valid[i] || angles.size() + 1 < static_cast<std::size_t>(cfg.min_neighbors))
      continue;
    std::sort(angles.begin(), angles.end());
    double gap = angles.front() + 2 * M_PI - angles.back();
    for (std::size_t k = 1; k < angles.size(); ++k) gap = std::max(gap, angles[k] - angles[k - 1]);
    if (gap > cfg.border_angle_rad) continue;
    l3[i] = e(0);
  }
  Keypoints out;
  for (std::size_t i = 0; i < n; ++i) {
    if (l3[i] <= 0) continue;
    const auto nb = within(i, cfg.non_max_radius_m);
    if (nb.size() < static_cast<std::size_t>(cfg.min_neighbors)) continue;
    bool is_max = true;
    for (std::size_t j : nb) is_max = is_max && (l3[j] < l3[i] || (l3[j] == l3[i] && j >= i));
    if (is_max) out.push_back(static_cast<uint32_t>(i));
  }
  return out;
}

Cloud random_surfaces(unsigned seed) {
  // Two noisy bumpy sheets and a scatter of clutter: many candidates, no exact ties.
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-6.0f, 6.0f);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  Cloud c;
  for (int k = 0; k < 1200; ++k) {
    const float x = u(rng), y = u(rng);
    c.push_back(x, y, 0.8f * std::sin(0.7f * x) * std::cos(0.5f * y) + noise(rng), 0.0f);
  }
  for (int k = 0; k < 400; ++k) {
    const float x = u(rng), z = 0.3f * u(rng);
    c.push_back(x, 2.0f + 0.3f * std::sin(x) + noise(rng), z + 1.5f, 0.0f);
  }
  return c;
}

TEST(DetectIss, MatchesABruteForceReference) {
  const Cloud cloud = random_surfaces(5);
  const NeighborSearch search(cloud);
  platform::WorkerPool pool(factory(), {.workers = 2});
  Normals normals;
  estimate_normals(cloud, search, Eigen::Vector3f(0, 0, 20), {}, pool, normals);
  for (const float floor : {0.0f, 0.01f}) {
    for (const float density : {0.0f, 1.0f}) {
      IssConfig config;
      config.min_l3_over_l1 = floor;
      config.density_radius_m = density;
      Keypoints ours;
      detect_iss(cloud, search, normals, config, pool, ours);
      const Keypoints ref = reference_iss(cloud, normals, config);
      EXPECT_GE(ref.size(), 5u);
      EXPECT_EQ(ours, ref) << "floor " << floor << " density radius " << density;
    }
  }
}

TEST(DetectIss, SameKeypointsForAnyPoolSize) {
  for (const Cloud& cloud : {box_on_plane(3), random_surfaces(6)}) {
    const Detected one = detect(cloud, 1);
    const Detected three = detect(cloud, 3);
    EXPECT_FALSE(one.keypoints.empty());
    EXPECT_EQ(one.keypoints, three.keypoints);
  }
}

TEST(DetectIss, EmptySinglePointAndSparseClouds) {
  platform::WorkerPool pool(factory(), {.workers = 2});
  Keypoints out{1, 2, 3};
  for (int n : {0, 1, 4}) {
    Cloud cloud;
    for (int k = 0; k < n; ++k)
      cloud.push_back(static_cast<float>(k) * 0.3f, 0.1f * static_cast<float>(k * k), 0, 0);
    const NeighborSearch search(cloud);
    Normals normals;
    estimate_normals(cloud, search, {}, {.min_neighbors = 3}, pool, normals);
    detect_iss(cloud, search, normals, {}, pool, out);
    EXPECT_TRUE(out.empty()) << n << " points";
  }
}

TEST(DetectIss, BadSetupThrows) {
  const Cloud cloud = box_on_plane(4);
  const Cloud other = box_on_plane(4);
  const NeighborSearch search(cloud);
  platform::WorkerPool pool(factory(), {.workers = 1});
  Normals normals;
  Keypoints out;
  EXPECT_THROW(detect_iss(cloud, search, normals, {}, pool, out),
               std::invalid_argument);  // no normals
  estimate_normals(cloud, search, {}, {}, pool, normals);
  EXPECT_THROW(detect_iss(other, search, normals, {}, pool, out), std::invalid_argument);
  IssConfig bad;
  bad.salient_radius_m = 0.0f;
  EXPECT_THROW(detect_iss(cloud, search, normals, bad, pool, out), std::invalid_argument);
  bad = {};
  bad.gamma_21 = 1.5f;
  EXPECT_THROW(detect_iss(cloud, search, normals, bad, pool, out), std::invalid_argument);
  bad = {};
  bad.border_radius_m = -1.0f;
  EXPECT_THROW(detect_iss(cloud, search, normals, bad, pool, out), std::invalid_argument);
}

Cloud load_kitti(const std::filesystem::path& path, float crop_m) {
  // KITTI .bin: little-endian float32 x, y, z, reflectance per point (PROVENANCE.md).
  std::ifstream file(path, std::ios::binary);
  Cloud c;
  float v[4];
  while (file.read(reinterpret_cast<char*>(v), sizeof(v))) {
    if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] < crop_m * crop_m)
      c.push_back(v[0], v[1], v[2], v[3]);
  }
  return c;
}

// Wall and process CPU time of a stage (the machine may be shared, so CPU time is the fairer one).
struct Stopwatch {
  std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
  std::clock_t cpu = std::clock();
  void report(const char* stage) const {
    std::printf(
        "  %-9s wall %7.1f ms, cpu %7.1f ms\n", stage,
        1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count(),
        1e3 * static_cast<double>(std::clock() - cpu) / CLOCKS_PER_SEC);
  }
};

TEST(DetectIss, KittiScanCroppedTo30m) {
  ISHOT_SHARED_FILE(path, "real-scans/kitti00-start/velodyne/000000.bin");
  const Cloud raw = load_kitti(path, 30.0f);
  ASSERT_GT(raw.size(), 100000u);
  Keypoints first;
  for (const int workers : {1, 2}) {
    platform::WorkerPool pool(factory(), {.workers = workers});
    std::printf("KITTI 000000 <30 m, %d worker(s):\n", workers);
    Stopwatch watch;
    Cloud cloud;
    voxelize(raw, {}, cloud);
    watch.report("voxelize");
    watch = {};
    const NeighborSearch search(cloud);
    watch.report("k-d tree");
    watch = {};
    Normals normals;
    estimate_normals(cloud, search, Eigen::Vector3f::Zero(), {}, pool, normals);
    watch.report("normals");
    watch = {};
    Keypoints keypoints;
    detect_iss(cloud, search, normals, {}, pool, keypoints);
    watch.report("ISS-BR");
    const double valid_ratio =
        static_cast<double>(std::count(normals.valid.begin(), normals.valid.end(), 1)) /
        static_cast<double>(cloud.size());
    std::printf("  %zu points -> %zu voxels, normals %.3f valid, %zu keypoints\n", raw.size(),
                cloud.size(), valid_ratio, keypoints.size());
    EXPECT_GT(cloud.size(), 7000u);
    EXPECT_LT(cloud.size(), 12000u);
    EXPECT_GT(valid_ratio, 0.95);
    EXPECT_GT(keypoints.size(), 60u);
    EXPECT_LT(keypoints.size(), 400u);
    if (workers == 1) {
      first = keypoints;
    } else {
      EXPECT_EQ(keypoints, first);
    }
  }
}

}  // namespace
}  // namespace ishot::localizer
