#pragma once
// Input of the PCL cross-checks (tests/pcl) and of bench/bench_features_pcl: a KITTI velodyne
// .bin scan (float32 x, y, z, reflectance; real-scans/PROVENANCE.md) cropped to a range, run
// through OUR voxel grid and normals, and copies of our clouds, normals and keypoints in PCL's
// types so both libraries see the same numbers. PCL is a reference here, never a product
// dependency: only tests/pcl and that bench include PCL.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <vector>

#include "localizer/features/cloud.hpp"
#include "localizer/features/neighbors.hpp"
#include "localizer/features/normals.hpp"
#include "localizer/features/voxel_grid.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::pcl_check {

using localizer::Cloud;
using localizer::Keypoints;
using localizer::Normals;

// Points within max_range_m (3D) of the sensor at the origin; intensity = KITTI reflectance.
inline Cloud read_kitti_bin(const std::filesystem::path& file, float max_range_m) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  std::vector<float> raw(static_cast<std::size_t>(in.tellg()) / sizeof(float));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(raw.data()),
          static_cast<std::streamsize>(raw.size() * sizeof(float)));
  if (!in) throw std::runtime_error("cannot read " + file.string());
  Cloud cloud;
  cloud.reserve(raw.size() / 4);
  const float max2 = max_range_m * max_range_m;
  for (std::size_t i = 0; i + 4 <= raw.size(); i += 4) {
    const float x = raw[i], y = raw[i + 1], z = raw[i + 2];
    if (x * x + y * y + z * z <= max2) cloud.push_back(x, y, z, raw[i + 3]);
  }
  return cloud;
}

// The scan as the cross-checks use it: our 0.4 m voxels with our normals (radius 1 m, facing the
// sensor), restricted to the voxels whose normal is valid. PCL's FPFHEstimation and ISS boundary
// test read every normal without a validity check (a NaN or zero normal gives undefined bins), so
// both libraries get this all-valid cloud; ours would skip the invalid ones itself.
struct PreparedScan {
  Cloud raw;     // cropped scan
  Cloud voxels;  // voxels with a valid normal, in voxel order
  Normals normals;
  std::size_t all_voxels = 0;  // before dropping invalid normals
};

inline PreparedScan prepare_scan(const std::filesystem::path& file, float max_range_m,
                                 platform::WorkerPool& pool) {
  PreparedScan scan;
  scan.raw = read_kitti_bin(file, max_range_m);
  Cloud voxels;
  localizer::voxelize(scan.raw, localizer::VoxelGridConfig{}, voxels);
  scan.all_voxels = voxels.size();
  const localizer::NeighborSearch search(voxels);
  Normals normals;
  localizer::estimate_normals(voxels, search, Eigen::Vector3f::Zero(), localizer::NormalConfig{},
                              pool, normals);
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    if (normals.valid[i] == 0) continue;
    scan.voxels.push_back(voxels.x[i], voxels.y[i], voxels.z[i], voxels.intensity[i]);
    scan.normals.nx.push_back(normals.nx[i]);
    scan.normals.ny.push_back(normals.ny[i]);
    scan.normals.nz.push_back(normals.nz[i]);
    scan.normals.curvature.push_back(normals.curvature[i]);
    scan.normals.valid.push_back(1);
  }
  return scan;
}

inline pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const Cloud& cloud) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    (*out)[i] = pcl::PointXYZ(cloud.x[i], cloud.y[i], cloud.z[i]);
  }
  return out;
}

inline pcl::PointCloud<pcl::PointXYZI>::Ptr to_pcl_xyzi(const Cloud& cloud) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  out->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    pcl::PointXYZI p;
    p.x = cloud.x[i];
    p.y = cloud.y[i];
    p.z = cloud.z[i];
    p.intensity = cloud.intensity[i];
    (*out)[i] = p;
  }
  return out;
}

// Gray RGB from intensity in [0, 1] (KITTI reflectance), for SHOTColorEstimation.
inline pcl::PointCloud<pcl::PointXYZRGB>::Ptr to_pcl_rgb(const Cloud& cloud) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>();
  out->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const float v = std::clamp(cloud.intensity[i], 0.0f, 1.0f) * 255.0f;
    const auto g = static_cast<uint8_t>(std::lround(v));
    pcl::PointXYZRGB p(g, g, g);
    p.x = cloud.x[i];
    p.y = cloud.y[i];
    p.z = cloud.z[i];
    (*out)[i] = p;
  }
  return out;
}

// A subset of a PCL cloud (the keypoints as PCL's input, the full cloud as its search surface).
template <class Point>
typename pcl::PointCloud<Point>::Ptr select(const pcl::PointCloud<Point>& cloud,
                                            const Keypoints& keypoints) {
  auto out = pcl::make_shared<pcl::PointCloud<Point>>();
  out->reserve(keypoints.size());
  for (const uint32_t k : keypoints) out->push_back(cloud[k]);
  return out;
}

// Our normals; an invalid one becomes NaN, PCL's marker for "no normal".
inline pcl::PointCloud<pcl::Normal>::Ptr to_pcl(const Normals& normals) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::Normal>>();
  out->resize(normals.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < normals.size(); ++i) {
    (*out)[i] = normals.valid[i] != 0 ? pcl::Normal(normals.nx[i], normals.ny[i], normals.nz[i])
                                      : pcl::Normal(nan, nan, nan);
    (*out)[i].curvature = normals.curvature[i];
  }
  return out;
}

// A one-worker pool named `name` with the thread factory it needs (declared first, destroyed
// last): the cross-checks compare values, so one worker keeps them simple.
struct PoolHolder {
  platform::ThreadFactory factory;
  platform::WorkerPool pool;
  explicit PoolHolder(const char* name) : pool(factory, {.workers = 1, .name = name}) {}
};

}  // namespace ishot::pcl_check
