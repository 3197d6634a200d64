#pragma once
// Helpers of the descriptor tests (tests/localizer/features/{shot,ishot,usc,reference_frame}):
// a synthetic scene with analytic normals, rigid poses, keypoints with well-conditioned SHOT
// frames, and a KITTI scan voxelised and given PCA normals by plain code written here, so the
// tests do not depend on the library's own voxel grid and normals. Header-only; every function
// allocates its result; nothing is shared between calls.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <span>
#include <tuple>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"
#include "localizer/features/neighbors.hpp"
#include "localizer/features/reference_frame.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::test {

// A cloud with one analytic unit normal per point.
struct Scene {
  localizer::Cloud cloud;
  localizer::Normals normals;
};

inline void add(Scene& s, const Eigen::Vector3f& p, const Eigen::Vector3f& n, float intensity) {
  s.cloud.push_back(p.x(), p.y(), p.z(), intensity);
  const Eigen::Vector3f u = n.normalized();
  s.normals.nx.push_back(u.x());
  s.normals.ny.push_back(u.y());
  s.normals.nz.push_back(u.z());
  s.normals.curvature.push_back(0.0f);
  s.normals.valid.push_back(1);
}

// Wavy ground, a wall and a ball, jittered samples about 0.35 m apart, analytic normals. The
// intensity is a smooth pattern in raw-byte units (0..255) so that ISHOT tests can reuse it.
inline Scene synthetic_scene(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.12f, 0.12f);
  Scene s;
  for (float x = -12.0f; x <= 12.0f; x += 0.35f) {
    for (float y = -12.0f; y <= 12.0f; y += 0.35f) {
      const float px = x + jitter(rng), py = y + jitter(rng);
      const float z = 0.5f * std::sin(0.7f * px) + 0.3f * std::cos(0.5f * py) + 0.02f * px * py;
      const float dzdx = 0.35f * std::cos(0.7f * px) + 0.02f * py;
      const float dzdy = -0.15f * std::sin(0.5f * py) + 0.02f * px;
      add(s, {px, py, z}, {-dzdx, -dzdy, 1.0f}, 40.0f + 30.0f * std::sin(0.3f * px + 0.2f * py));
    }
  }
  for (float y = -12.0f; y <= 12.0f; y += 0.35f) {
    for (float z = 0.5f; z <= 4.0f; z += 0.35f) {
      add(s, {4.0f + 0.02f * y, y + jitter(rng), z + jitter(rng)}, {-1.0f, 0.02f, 0.0f},
          y > 0 ? 90.0f : 20.0f);
    }
  }
  const Eigen::Vector3f centre(-3.0f, 2.0f, 1.8f);
  for (int i = 0; i < 300; ++i) {  // Fibonacci sphere, radius 1.5 m
    const float t = (static_cast<float>(i) + 0.5f) / 300.0f;
    const float inc = std::acos(1.0f - 2.0f * t);
    const float az = static_cast<float>(i) * 2.39996323f;
    const Eigen::Vector3f n(std::sin(inc) * std::cos(az), std::sin(inc) * std::sin(az),
                            std::cos(inc));
    add(s, centre + 1.5f * n, n, 120.0f);
  }
  return s;
}

// The scene seen from another frame: points by T, normals by its rotation.
inline Scene transformed(const Scene& in, const Eigen::Isometry3f& T) {
  Scene out;
  for (std::size_t i = 0; i < in.cloud.size(); ++i) {
    add(out, T * in.cloud.point(i), T.linear() * in.normals.normal(i), in.cloud.intensity[i]);
  }
  return out;
}

// A random rotation (normalised Gaussian quaternion) and a translation of N(0, 1) * translation_m
// per axis.
inline Eigen::Isometry3f random_pose(unsigned seed, float translation_m = 30.0f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  Eigen::Quaternionf q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3f(g(rng), g(rng), g(rng)) * translation_m;
  return T;
}

// localizer::Keypoints in the middle of the scene whose frames are well conditioned (relative
// eigenvalue gaps above 5 %), so that float noise cannot turn the axes.
inline localizer::Keypoints well_conditioned_keypoints(const Scene& s, std::size_t want) {
  const localizer::NeighborSearch search(s.cloud);
  localizer::Keypoints out;
  for (uint32_t i = 0; i < s.cloud.size() && out.size() < want; i += 97) {
    const Eigen::Vector3f p = s.cloud.point(i);
    if (std::abs(p.x()) > 5.0f || std::abs(p.y()) > 5.0f) continue;
    localizer::ReferenceFrame frame;
    if (localizer::compute_reference_frame(search, p, {}, frame) != localizer::FeatureStatus::kOk)
      continue;
    const Eigen::Vector3f l = frame.eigenvalues;
    if ((l[0] - l[1]) > 0.05f * l[0] && (l[1] - l[2]) > 0.05f * l[0]) out.push_back(i);
  }
  return out;
}

inline localizer::Cloud transformed(const localizer::Cloud& in, const Eigen::Isometry3f& T) {
  localizer::Cloud out;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const Eigen::Vector3f p = T * in.point(i);
    out.push_back(p.x(), p.y(), p.z(), in.intensity[i]);
  }
  return out;
}

// A pool of `workers` threads with the factory it needs (declared first, destroyed last).
struct PoolHolder {
  platform::ThreadFactory factory;
  platform::WorkerPool pool;
  explicit PoolHolder(int workers) : pool(factory, {.workers = workers, .name = "shot-test"}) {}
};

// h scaled to unit L2 norm.
inline std::vector<double> unit(std::vector<double> h) {
  double n2 = 0;
  for (const double v : h) n2 += v * v;
  for (double& v : h) v /= std::sqrt(n2);
  return h;
}

inline double row_norm(std::span<const float> row) {
  double n2 = 0;
  for (const float v : row) n2 += static_cast<double>(v) * v;
  return std::sqrt(n2);
}

// ---- A real scan: a KITTI .bin cropped to 30 m, 0.4 m voxels, PCA normals. ----

// A plain voxel grid written for the tests (not localizer::voxelize): points beyond 30 m dropped,
// 0.4 m leaves keyed by floor(coordinate / leaf), position and intensity averaged per leaf, leaves
// in (ix, iy, iz) order.
inline localizer::Cloud load_kitti_voxels(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  std::vector<float> raw(static_cast<std::size_t>(in.tellg()) / sizeof(float));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size() * 4));
  std::map<std::tuple<int, int, int>, std::array<double, 5>> voxels;  // sums x y z i, count
  for (std::size_t i = 0; i + 4 <= raw.size(); i += 4) {
    const float x = raw[i], y = raw[i + 1], z = raw[i + 2];
    if (x * x + y * y + z * z > 30.0f * 30.0f) continue;
    auto& v =
        voxels[{static_cast<int>(std::floor(x / 0.4f)), static_cast<int>(std::floor(y / 0.4f)),
                static_cast<int>(std::floor(z / 0.4f))}];
    v[0] += x, v[1] += y, v[2] += z, v[3] += raw[i + 3], v[4] += 1;
  }
  localizer::Cloud c;
  for (const auto& [key, v] : voxels) {
    c.push_back(static_cast<float>(v[0] / v[4]), static_cast<float>(v[1] / v[4]),
                static_cast<float>(v[2] / v[4]), static_cast<float>(v[3] / v[4]));
  }
  return c;
}

// PCA normals in double: radius 1 m, at least 5 neighbours (else invalid), facing the sensor at
// the origin.
inline localizer::Normals pca_normals(const localizer::Cloud& c,
                                      const localizer::NeighborSearch& search) {
  localizer::Normals n;
  n.resize(c.size());
  std::vector<localizer::Neighbor> found;
  for (std::size_t i = 0; i < c.size(); ++i) {
    search.radius(c.point(i), 1.0f, found);
    if (found.size() < 5) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const localizer::Neighbor& f : found) mean += c.point(f.index).cast<double>();
    mean /= static_cast<double>(found.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const localizer::Neighbor& f : found) {
      const Eigen::Vector3d d = c.point(f.index).cast<double>() - mean;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    Eigen::Vector3f normal = solver.eigenvectors().col(0).cast<float>();
    if (normal.dot(-c.point(i)) < 0) normal = -normal;  // towards the sensor at the origin
    n.nx[i] = normal.x(), n.ny[i] = normal.y(), n.nz[i] = normal.z(), n.valid[i] = 1;
  }
  return n;
}

// Every 97th point within 20 m of the sensor, at most 48: a spread of keypoints on a real scan.
inline localizer::Keypoints spread_keypoints(const localizer::Cloud& cloud) {
  localizer::Keypoints keypoints;
  for (uint32_t i = 0; i < cloud.size() && keypoints.size() < 48; i += 97) {
    if (cloud.point(i).norm() < 20.0f) keypoints.push_back(i);
  }
  return keypoints;
}

// At least 90 % of the keypoints' rows ok, and every ok row of unit L2 norm.
inline void expect_mostly_ok_unit_rows(const localizer::DescriptorBlock& out,
                                       std::size_t keypoints) {
  EXPECT_GE(out.count_ok(), keypoints * 9 / 10);
  for (std::size_t k = 0; k < out.rows(); ++k) {
    if (out.status(k) == localizer::FeatureStatus::kOk) {
      EXPECT_NEAR(row_norm(out.row(k)), 1.0, 1e-5);
    }
  }
}

}  // namespace ishot::test
