#include "localizer/features/extract.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace ishot::localizer {
namespace {

double seconds_since(std::chrono::steady_clock::time_point& start) {
  const auto now = std::chrono::steady_clock::now();
  const double s = std::chrono::duration<double>(now - start).count();
  start = now;
  return s;
}

}  // namespace

const DescriptorName& parse_descriptor(std::string_view name) {
  for (const auto& entry : kDescriptorNames) {
    if (entry.name == name) return entry;
  }
  std::string valid;
  for (const auto& entry : kDescriptorNames) {
    valid += valid.empty() ? "" : ", ";
    valid += entry.name;
  }
  throw std::invalid_argument("unknown descriptor '" + std::string(name) + "'; valid: " + valid);
}

std::string_view format_descriptor(DescriptorKind kind, IntensityChannel intensity) noexcept {
  if (kind != DescriptorKind::kIshot) intensity = IntensityChannel::kRaw;
  for (const auto& entry : kDescriptorNames) {
    if (entry.kind == kind && entry.intensity == intensity) return entry.name;
  }
  return "unknown";
}

int descriptor_dims(DescriptorKind kind, const FeatureConfig& config) noexcept {
  switch (kind) {
    case DescriptorKind::kShot:
      return kShotDims;
    case DescriptorKind::kIshot:
      return ishot_dims(config.ishot);
    case DescriptorKind::kFpfh:
      return kFpfhDims;
    case DescriptorKind::kUsc:
      return kUscDims;
    case DescriptorKind::kGestalt3d:
      return kGestalt3dDims;
    case DescriptorKind::kNbld:
      return kNbldDims;
  }
  return 0;
}

void PreparedCloud::reserve(std::size_t points) {
  filtered.resize(points);  // written once, then emptied: the capacity and its pages stay
  filtered.clear();
  voxels_calibrated.intensity.resize(points);  // the calibrated range cut rides here
  voxels_calibrated.intensity.clear();
  voxel_scratch.reserve(points);
}

void prepare_cloud(const Cloud& in, const Eigen::Vector3f& viewpoint, const FeatureConfig& config,
                   platform::WorkerPool& pool, PreparedCloud& out) {
  prepare_cloud(in, {}, viewpoint, config, pool, out);
}

void prepare_cloud(const Cloud& in, std::span<const float> intensity_calibrated,
                   const Eigen::Vector3f& viewpoint, const FeatureConfig& config,
                   platform::WorkerPool& pool, PreparedCloud& out) {
  const std::size_t n = in.size();
  if (in.y.size() != n || in.z.size() != n || in.intensity.size() != n) {
    throw std::invalid_argument("prepare_cloud: x, y, z and intensity differ in length");
  }
  const bool calibrated = !intensity_calibrated.empty();
  if (calibrated && intensity_calibrated.size() != n) {
    throw std::invalid_argument("prepare_cloud: " + std::to_string(intensity_calibrated.size()) +
                                " calibrated intensities for " + std::to_string(n) + " points");
  }
  // The indices refer to the clouds about to be refilled.
  out.search.reset();
  out.search_calibrated.reset();
  out.timings = {};
  auto clock = std::chrono::steady_clock::now();

  // Range cut; calibrated intensity rides along in voxels_calibrated.intensity for now. A point
  // with any non-finite field goes, so both voxelisations below see the same points.
  const double max_range2 = config.max_range_m > 0.0f
                                ? static_cast<double>(config.max_range_m) * config.max_range_m
                                : -1.0;
  Cloud& filtered = out.filtered;
  std::vector<float>& filtered_calibrated = out.voxels_calibrated.intensity;
  filtered.clear();
  filtered_calibrated.clear();
  filtered.reserve(n);
  if (calibrated) filtered_calibrated.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p = in.point(i);
    const float cal = calibrated ? intensity_calibrated[i] : 0.0f;
    if (!p.allFinite() || !std::isfinite(in.intensity[i]) || !std::isfinite(cal)) continue;
    if (max_range2 > 0.0 && static_cast<double>((p - viewpoint).squaredNorm()) > max_range2) {
      continue;
    }
    filtered.push_back(p.x(), p.y(), p.z(), in.intensity[i]);
    if (calibrated) filtered_calibrated.push_back(cal);
  }
  out.timings.range_filter_s = seconds_since(clock);

  voxelize(filtered, config.voxel, out.voxels, out.voxel_scratch);
  if (calibrated) {
    // Same points, same leaves, same order: only the averaged intensity differs.
    filtered.intensity.swap(filtered_calibrated);
    voxelize(filtered, config.voxel, out.voxels_calibrated, out.voxel_scratch);
    if (out.voxels_calibrated.size() != out.voxels.size()) {
      throw std::logic_error("prepare_cloud: the two voxelisations disagree");
    }
  } else {
    out.voxels_calibrated.clear();
  }
  out.timings.voxelize_s = seconds_since(clock);

  out.search = std::make_unique<NeighborSearch>(out.voxels);
  if (calibrated) out.search_calibrated = std::make_unique<NeighborSearch>(out.voxels_calibrated);
  out.timings.index_s = seconds_since(clock);

  estimate_normals(out.voxels, *out.search, viewpoint, config.normals, pool, out.normals);
  out.timings.normals_s = seconds_since(clock);

  detect_iss(out.voxels, *out.search, out.normals, config.iss, pool, out.keypoints);
  out.timings.keypoints_s = seconds_since(clock);
}

void describe(const PreparedCloud& prepared, DescriptorKind kind, IntensityChannel intensity,
              const FeatureConfig& config, platform::WorkerPool& pool, DescriptorBlock& out) {
  if (prepared.search == nullptr) {
    throw std::invalid_argument("describe: the cloud was not prepared (prepare_cloud first)");
  }
  const Cloud& cloud = prepared.voxels;
  const NeighborSearch& search = *prepared.search;
  switch (kind) {
    case DescriptorKind::kShot:
      compute_shot(cloud, prepared.normals, search, prepared.keypoints, config.shot, pool, out);
      return;
    case DescriptorKind::kIshot:
      if (intensity == IntensityChannel::kCalibrated) {
        if (prepared.search_calibrated == nullptr) {
          throw std::invalid_argument(
              "describe: ishot-c needs calibrated intensity, but prepare_cloud was given none");
        }
        IshotConfig calibrated = config.ishot;
        calibrated.intensity_scale = config.calibrated_intensity_scale;
        compute_ishot(prepared.voxels_calibrated, prepared.normals, *prepared.search_calibrated,
                      prepared.keypoints, calibrated, pool, out);
      } else {
        compute_ishot(cloud, prepared.normals, search, prepared.keypoints, config.ishot, pool, out);
      }
      return;
    case DescriptorKind::kFpfh:
      compute_fpfh(cloud, prepared.normals, search, prepared.keypoints, config.fpfh, pool, out);
      return;
    case DescriptorKind::kUsc:
      compute_usc(cloud, search, prepared.keypoints, config.usc, pool, out);
      return;
    case DescriptorKind::kGestalt3d:
      compute_gestalt3d(cloud, search, prepared.keypoints, config.gestalt3d, pool, out);
      return;
    case DescriptorKind::kNbld:
      compute_nbld(cloud, search, prepared.keypoints, config.nbld, pool, out);
      return;
  }
}

}  // namespace ishot::localizer
