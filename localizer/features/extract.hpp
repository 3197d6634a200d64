#pragma once
// The per-cloud feature pipeline shared by map places and query scans (paper Sec. III-B: "the
// local point cloud is processed similarly to the places"): range cut around the viewpoint,
// 0.4 m voxels, neighbour index, normals, ISS-BR keypoints (prepare_cloud), then any descriptor
// on that one preparation (describe). ISHOT and ISHOT-C differ only in the intensity channel, so
// a preparation keeps both: `voxels` carries the mean raw intensity and, when calibrated
// intensity was given, `voxels_calibrated` the same points with the mean calibrated intensity
// (the descriptors read the intensity of the Cloud their NeighborSearch indexes, hence a second
// cloud and index rather than a span). Not thread-safe; the pool does the parallel work.
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include <Eigen/Core>

#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"
#include "localizer/features/fpfh.hpp"
#include "localizer/features/gestalt3d.hpp"
#include "localizer/features/iss.hpp"
#include "localizer/features/nbld.hpp"
#include "localizer/features/neighbors.hpp"
#include "localizer/features/normals.hpp"
#include "localizer/features/shot.hpp"
#include "localizer/features/usc.hpp"
#include "localizer/features/voxel_grid.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

// Append only: the numbers are kept where a kind is stored.
enum class DescriptorKind : uint8_t { kShot, kIshot, kFpfh, kUsc, kGestalt3d, kNbld };
enum class IntensityChannel : uint8_t { kRaw, kCalibrated };

// A descriptor as the command line names it.
struct DescriptorName {
  std::string_view name;
  DescriptorKind kind;
  IntensityChannel intensity;  // matters for kIshot only
};
inline constexpr std::array<DescriptorName, 7> kDescriptorNames{{
    {"shot", DescriptorKind::kShot, IntensityChannel::kRaw},
    {"ishot", DescriptorKind::kIshot, IntensityChannel::kRaw},
    {"ishot-c", DescriptorKind::kIshot, IntensityChannel::kCalibrated},
    {"fpfh", DescriptorKind::kFpfh, IntensityChannel::kRaw},
    {"usc", DescriptorKind::kUsc, IntensityChannel::kRaw},
    {"gestalt3d", DescriptorKind::kGestalt3d, IntensityChannel::kRaw},
    {"nbld", DescriptorKind::kNbld, IntensityChannel::kRaw},
}};
// Throws std::invalid_argument naming the valid names for an unknown one.
[[nodiscard]] const DescriptorName& parse_descriptor(std::string_view name);
[[nodiscard]] std::string_view format_descriptor(DescriptorKind kind,
                                                 IntensityChannel intensity) noexcept;

struct FeatureConfig {
  VoxelGridConfig voxel;
  NormalConfig normals;
  IssConfig iss;
  ShotConfig shot;
  IshotConfig ishot;  // raw intensity; intensity_scale in the sensor's raw units
  FpfhConfig fpfh;
  UscConfig usc;
  Gestalt3dConfig gestalt3d;
  NbldConfig nbld;  // rows of 0/1 floats; nbld_pack + hamming for binary matching
  float max_range_m = kDescriptionRangeM;   // from the viewpoint; <= 0 keeps everything
  float calibrated_intensity_scale = 1.0f;  // ISHOT-C: ishot with this intensity_scale
};
[[nodiscard]] int descriptor_dims(DescriptorKind kind, const FeatureConfig& config) noexcept;

struct PrepareTimings {  // wall-clock seconds of each step of the last prepare_cloud
  double range_filter_s = 0, voxelize_s = 0, index_s = 0, normals_s = 0, keypoints_s = 0;
};

// Not movable: the searches point into the clouds. Reuse one per worker stream.
struct PreparedCloud {
  Cloud voxels;             // voxel centroids, the input's frame; intensity = mean raw
  Cloud voxels_calibrated;  // same points, intensity = mean calibrated; empty when not given
  Normals normals;          // parallel to voxels, facing the viewpoint
  Keypoints keypoints;      // ISS-BR, sorted indices into voxels
  std::unique_ptr<NeighborSearch> search, search_calibrated;
  PrepareTimings timings;
  Cloud filtered;  // working memory: the range-cut input
  VoxelGridScratch voxel_scratch;

  PreparedCloud() = default;
  PreparedCloud(const PreparedCloud&) = delete;
  PreparedCloud& operator=(const PreparedCloud&) = delete;

  // Working memory for input clouds of up to `points` points, allocated and paged in now
  // (VoxelGridScratch::reserve): the first prepare_cloud then costs what later ones cost.
  void reserve(std::size_t points);
};

// `in.intensity` is the raw intensity; `intensity_calibrated` (parallel to `in`, or empty) the
// calibrated one. Points with a non-finite field are dropped. Allocates (clouds, index, scratch).
// Throws std::invalid_argument on mismatched arrays or a bad stage config.
void prepare_cloud(const Cloud& in, std::span<const float> intensity_calibrated,
                   const Eigen::Vector3f& viewpoint, const FeatureConfig& config,
                   platform::WorkerPool& pool, PreparedCloud& out);
void prepare_cloud(const Cloud& in, const Eigen::Vector3f& viewpoint, const FeatureConfig& config,
                   platform::WorkerPool& pool, PreparedCloud& out);

// One row per keypoint (out.rows() == prepared.keypoints.size()), dims descriptor_dims(kind).
// kCalibrated for kIshot reads voxels_calibrated (throws std::invalid_argument when there is
// none); other kinds ignore the channel. Output does not depend on pool.size().
void describe(const PreparedCloud& prepared, DescriptorKind kind, IntensityChannel intensity,
              const FeatureConfig& config, platform::WorkerPool& pool, DescriptorBlock& out);

}  // namespace ishot::localizer
