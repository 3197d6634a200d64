#include "localizer/features/fpfh.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <random>
#include <stdexcept>

#include <Eigen/Geometry>

#include "localizer/features/iss.hpp"
#include "localizer/features/normals.hpp"
#include "localizer/features/voxel_grid.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::localizer {
namespace {

platform::ThreadFactory& factory() {
  static platform::ThreadFactory f;
  return f;
}

// A bumpy sheet with a wall: varied normals, 0.25 m spacing, about 1300 points.
Cloud scene(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  Cloud c;
  for (int i = -14; i <= 14; ++i) {
    for (int j = -14; j <= 14; ++j) {
      const float x = 0.25f * static_cast<float>(i), y = 0.25f * static_cast<float>(j);
      c.push_back(x + noise(rng), y + noise(rng),
                  0.4f * std::sin(1.3f * x) * std::cos(0.9f * y) + noise(rng), 0.0f);
    }
  }
  for (int i = -14; i <= 14; ++i) {
    for (int k = 1; k <= 12; ++k) {
      c.push_back(0.25f * static_cast<float>(i) + noise(rng), 3.6f + noise(rng),
                  0.25f * static_cast<float>(k), 0.0f);
    }
  }
  return c;
}

// Plain reference: brute-force neighbours, the pair features written out in double with the
// source chosen by comparing the angles themselves (as Rusu 2009 states it).
std::vector<double> reference_spfh(const Cloud& c, const Normals& nr, std::size_t p, float r,
                                   bool pcl) {
  std::vector<double> h(33, 0.0);
  int pairs = 0, found = 0;
  const Eigen::Vector3d pp = c.point(p).cast<double>();
  for (std::size_t q = 0; q < c.size(); ++q) {
    if ((c.point(q) - c.point(p)).squaredNorm() >= r * r) continue;
    ++found;
    if (q == p || !nr.valid[q]) continue;
    const Eigen::Vector3d qq = c.point(q).cast<double>();
    Eigen::Vector3d ps = pp, pt = qq, ns = nr.normal(p).cast<double>(),
                    nt = nr.normal(q).cast<double>();
    const Eigen::Vector3d line = (qq - pp).normalized();
    if (std::acos(std::fabs(ns.dot(line))) > std::acos(std::fabs(nt.dot(line)))) {
      std::swap(ps, pt);
      std::swap(ns, nt);
    }
    const Eigen::Vector3d d = (pt - ps).normalized();
    const Eigen::Vector3d u = ns, v = d.cross(u).normalized(), w = u.cross(v);
    const double alpha = v.dot(nt), phi = u.dot(d), theta = std::atan2(w.dot(nt), u.dot(nt));
    auto bin = [](double x, double lo, double hi) {
      return std::clamp(static_cast<int>(std::floor(11.0 * (x - lo) / (hi - lo))), 0, 10);
    };
    h[bin(theta, -M_PI, M_PI)] += 1;
    h[11 + bin(alpha, -1, 1)] += 1;
    h[22 + bin(phi, -1, 1)] += 1;
    ++pairs;
  }
  const double scale = pairs == 0 ? 0.0 : 100.0 / (pcl ? found - 1 : pairs);
  for (double& x : h) x *= scale;
  return h;
}

std::vector<double> reference_fpfh(const Cloud& c, const Normals& nr, std::size_t p, float r,
                                   bool pcl) {
  std::vector<double> acc(33, 0.0);
  int k = 0;
  for (std::size_t q = 0; q < c.size(); ++q) {
    const double d2 = (c.point(q) - c.point(p)).squaredNorm();
    if (d2 >= static_cast<double>(r) * r || d2 == 0.0 || !nr.valid[q]) continue;
    const double weight = pcl ? 1.0 / d2 : 1.0 / std::sqrt(d2);
    const std::vector<double> h = reference_spfh(c, nr, q, r, pcl);
    for (int i = 0; i < 33; ++i) acc[i] += weight * h[i];
    ++k;
  }
  if (!pcl) {
    const std::vector<double> self = reference_spfh(c, nr, p, r, pcl);
    for (int i = 0; i < 33; ++i) acc[i] = self[i] + acc[i] / k;
  }
  for (int s = 0; s < 3; ++s) {
    double sum = 0;
    for (int i = 0; i < 11; ++i) sum += acc[s * 11 + i];
    for (int i = 0; i < 11; ++i) acc[s * 11 + i] *= 100.0 / sum;
  }
  return acc;
}

struct Prepared {
  Cloud cloud;
  Normals normals;
};

Prepared prepare(const Cloud& cloud, platform::WorkerPool& pool) {
  Prepared p{cloud, {}};
  const NeighborSearch search(p.cloud);
  estimate_normals(p.cloud, search, Eigen::Vector3f(0.5f, -1.0f, 15.0f), {.radius_m = 0.6f}, pool,
                   p.normals);
  return p;
}

Keypoints every(std::size_t n, std::size_t step) {
  Keypoints k;
  for (std::size_t i = 0; i < n; i += step) k.push_back(static_cast<uint32_t>(i));
  return k;
}

TEST(ComputeFpfh, MatchesABruteForceReferenceInBothWeightings) {
  platform::WorkerPool pool(factory(), {.workers = 2});
  const Prepared s = prepare(scene(1), pool);
  const NeighborSearch search(s.cloud);
  const Keypoints keypoints = every(s.cloud.size(), 37);
  for (const bool pcl : {false, true}) {
    FpfhConfig config{.radius_m = 1.2f, .min_neighbors = 5, .pcl_compatible = pcl};
    DescriptorBlock block;
    compute_fpfh(s.cloud, s.normals, search, keypoints, config, pool, block);
    ASSERT_EQ(block.rows(), keypoints.size());
    ASSERT_EQ(block.dims(), kFpfhDims);
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      ASSERT_EQ(block.status(k), FeatureStatus::kOk) << k;
      const std::vector<double> ref =
          reference_fpfh(s.cloud, s.normals, keypoints[k], config.radius_m, pcl);
      for (int i = 0; i < kFpfhDims; ++i) {
        EXPECT_NEAR(block.row(k)[static_cast<std::size_t>(i)], ref[static_cast<std::size_t>(i)],
                    0.05)
            << "keypoint " << k << " bin " << i << " pcl " << pcl;
      }
    }
  }
}

TEST(ComputeFpfh, SubHistogramsSumTo100) {
  platform::WorkerPool pool(factory(), {.workers = 2});
  const Prepared s = prepare(scene(2), pool);
  const NeighborSearch search(s.cloud);
  DescriptorBlock block;
  compute_fpfh(s.cloud, s.normals, search, every(s.cloud.size(), 11), {.radius_m = 1.5f}, pool,
               block);
  EXPECT_GT(block.count_ok(), 100u);
  for (std::size_t k = 0; k < block.rows(); ++k) {
    if (block.status(k) != FeatureStatus::kOk) continue;
    for (int sub = 0; sub < 3; ++sub) {
      float sum = 0.0f;
      for (int i = 0; i < 11; ++i) {
        const float v = block.row(k)[static_cast<std::size_t>(sub * 11 + i)];
        EXPECT_GE(v, 0.0f);
        sum += v;
      }
      EXPECT_NEAR(sum, 100.0f, 1e-3f);
    }
  }
}

TEST(ComputeFpfh, InvariantUnderRotationAndTranslation) {
  platform::WorkerPool pool(factory(), {.workers = 2});
  const Prepared a = prepare(scene(3), pool);
  const Eigen::Matrix3f rot =
      Eigen::AngleAxisf(0.7f, Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized()).toRotationMatrix();
  const Eigen::Vector3f shift(12.0f, -7.0f, 3.5f);
  Prepared b = a;
  for (std::size_t i = 0; i < a.cloud.size(); ++i) {
    const Eigen::Vector3f p = rot * a.cloud.point(i) + shift;
    const Eigen::Vector3f n = rot * a.normals.normal(i);
    b.cloud.x[i] = p.x();
    b.cloud.y[i] = p.y();
    b.cloud.z[i] = p.z();
    b.normals.nx[i] = n.x();
    b.normals.ny[i] = n.y();
    b.normals.nz[i] = n.z();
  }
  const NeighborSearch search_a(a.cloud), search_b(b.cloud);
  const Keypoints keypoints = every(a.cloud.size(), 13);
  DescriptorBlock da, db;
  compute_fpfh(a.cloud, a.normals, search_a, keypoints, {.radius_m = 1.5f}, pool, da);
  compute_fpfh(b.cloud, b.normals, search_b, keypoints, {.radius_m = 1.5f}, pool, db);
  double worst_l1 = 0.0;
  for (std::size_t k = 0; k < keypoints.size(); ++k) {
    ASSERT_EQ(da.status(k), db.status(k));
    double l1 = 0.0;
    for (int i = 0; i < kFpfhDims; ++i) {
      l1 += std::fabs(da.row(k)[static_cast<std::size_t>(i)] -
                      db.row(k)[static_cast<std::size_t>(i)]);
    }
    worst_l1 = std::max(worst_l1, l1);
  }
  // Out of 300: only pairs whose feature sits within float rounding of a bin edge may move.
  EXPECT_LT(worst_l1, 0.5);
}

TEST(ComputeFpfh, StatusesAndZeroRows) {
  platform::WorkerPool pool(factory(), {.workers = 2});
  Prepared s = prepare(scene(4), pool);
  // An isolated point with a normal set by hand, and a point whose normal we invalidate.
  s.cloud.push_back(50.0f, 50.0f, 0.0f, 0.0f);
  s.normals.resize(s.cloud.size());
  s.normals.nz.back() = 1.0f;
  s.normals.valid.back() = 1;
  s.normals.valid[10] = 0;
  s.normals.nx[10] = s.normals.ny[10] = s.normals.nz[10] = 0.0f;
  const NeighborSearch search(s.cloud);
  const Keypoints keypoints{10, 200, static_cast<uint32_t>(s.cloud.size() - 1)};
  DescriptorBlock block;
  compute_fpfh(s.cloud, s.normals, search, keypoints, {.radius_m = 1.0f}, pool, block);
  EXPECT_EQ(block.status(0), FeatureStatus::kNoNormal);
  EXPECT_EQ(block.status(1), FeatureStatus::kOk);
  EXPECT_EQ(block.status(2), FeatureStatus::kTooFewNeighbors);
  for (const std::size_t k : {0u, 2u}) {
    for (float v : block.row(k)) EXPECT_EQ(v, 0.0f);
  }
  // No keypoints: an empty block; a keypoint out of range: a setup error.
  compute_fpfh(s.cloud, s.normals, search, {}, {}, pool, block);
  EXPECT_EQ(block.rows(), 0u);
  EXPECT_THROW(compute_fpfh(s.cloud, s.normals, search, {99999}, {}, pool, block),
               std::invalid_argument);
  EXPECT_THROW(compute_fpfh(s.cloud, s.normals, search, {1}, {.radius_m = -1.0f}, pool, block),
               std::invalid_argument);
  Normals short_normals;
  EXPECT_THROW(compute_fpfh(s.cloud, short_normals, search, {1}, {}, pool, block),
               std::invalid_argument);
}

TEST(ComputeFpfh, SameRowsForAnyPoolSize) {
  platform::WorkerPool one(factory(), {.workers = 1});
  platform::WorkerPool three(factory(), {.workers = 3});
  const Prepared s = prepare(scene(5), one);
  const NeighborSearch search(s.cloud);
  const Keypoints keypoints = every(s.cloud.size(), 5);
  DescriptorBlock a, b;
  compute_fpfh(s.cloud, s.normals, search, keypoints, {.radius_m = 1.5f}, one, a);
  compute_fpfh(s.cloud, s.normals, search, keypoints, {.radius_m = 1.5f}, three, b);
  ASSERT_EQ(a.rows(), b.rows());
  for (std::size_t k = 0; k < a.rows(); ++k) {
    EXPECT_EQ(a.status(k), b.status(k));
    for (int i = 0; i < kFpfhDims; ++i) {
      ASSERT_EQ(a.row(k)[static_cast<std::size_t>(i)], b.row(k)[static_cast<std::size_t>(i)]);
    }
  }
}

Cloud load_kitti(const std::filesystem::path& path, float crop_m) {
  // KITTI .bin: little-endian float32 x, y, z, reflectance per point (PROVENANCE.md).
  std::ifstream file(path, std::ios::binary);
  Cloud c;
  float v[4];
  while (file.read(reinterpret_cast<char*>(v), sizeof(v))) {
    if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] < crop_m * crop_m) {
      c.push_back(v[0], v[1], v[2], v[3]);
    }
  }
  return c;
}

TEST(ComputeFpfh, KittiScanAtThePapersRadius) {
  ISHOT_SHARED_FILE(path, "real-scans/kitti00-start/velodyne/000000.bin");
  Cloud cloud;
  voxelize(load_kitti(path, 30.0f), {}, cloud);
  const NeighborSearch search(cloud);
  DescriptorBlock first;
  for (const int workers : {1, 2}) {
    platform::WorkerPool pool(factory(), {.workers = workers});
    Normals normals;
    estimate_normals(cloud, search, Eigen::Vector3f::Zero(), {}, pool, normals);
    Keypoints keypoints;
    detect_iss(cloud, search, normals, {}, pool, keypoints);
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();  // process CPU time: the machine may be shared
    DescriptorBlock block;
    compute_fpfh(cloud, normals, search, keypoints, {}, pool, block);
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    std::printf(
        "KITTI 000000 <30 m, %d worker(s): FPFH r = 7 m on %zu keypoints (%zu ok): "
        "wall %.1f ms, cpu %.1f ms\n",
        workers, keypoints.size(), block.count_ok(), 1e3 * wall_s, 1e3 * cpu_s);
    EXPECT_GT(block.count_ok(), keypoints.size() * 9 / 10);
    if (workers == 1) {
      first = block;
    } else {
      for (std::size_t k = 0; k < block.rows(); ++k) {
        for (int i = 0; i < kFpfhDims; ++i) {
          ASSERT_EQ(block.row(k)[static_cast<std::size_t>(i)],
                    first.row(k)[static_cast<std::size_t>(i)]);
        }
      }
    }
  }
}

}  // namespace
}  // namespace ishot::localizer
