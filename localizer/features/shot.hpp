#pragma once
// SHOT (Tombari, Salti, Di Stefano, ECCV 2010) and ISHOT (the paper, Sec. III-B, eq. 2-3).
// Per keypoint: the SHOT reference frame (reference_frame.hpp) over the support sphere of radius R;
// 32 volumes = 8 azimuth x 2 elevation x 2 radial (split at R/2); in each, an 11-bin histogram of
// cos(angle between the support point's normal and the frame's z), bin k centred at cos = -1 + k/5.
// Row layout (PCL's SHOTEstimation order): value[v * 11 + k], v = 4 * azimuth + 2 * radial +
// elevation, azimuth sector a covering [-pi + a pi/4, -pi + (a+1) pi/4) of atan2(y, x) in the
// frame, radial 1 = outer shell, elevation 1 = z > 0. ISHOT appends value[352 + v * bins + j]: bins
// over f = clamp((I_keypoint - I_support) / intensity_scale, -1, 1), bin j centred at -1 +
// 2j/(bins-1). Every count is spread over neighbouring bins by quadrilinear interpolation
// (docs/features- descriptors.md has the details, the normalisation and each difference from PCL).
// Points without a valid normal are skipped; a row whose status is not kOk is zero. Parallel over
// keypoints on the caller's pool; results do not depend on the worker count. Allocates per call
// (one neighbour buffer of cloud.size() per worker), never per keypoint. Invalid input throws
// std::invalid_argument.
#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"
#include "localizer/features/neighbors.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

enum class ShotInterpolation : uint8_t {
  kQuadrilinear,  // the paper: each count x prod over 4 dims of (1 - d); conserves mass 1 per point
  kPclAdditive,   // PCL's SHOTEstimation: the 4 dims' (1 - d) are added, edge shells lose mass
};

struct ShotConfig {
  float radius_m = 7.0f;        // support radius R
  int min_neighbors = 5;        // support points (keypoint included) below this -> kTooFewNeighbors
  float min_eigen_gap = 1e-3f;  // relative eigenvalue gap, see ReferenceFrameConfig
  ShotInterpolation interpolation = ShotInterpolation::kQuadrilinear;
};

struct IshotConfig {
  ShotConfig shot;
  int intensity_bins = 31;         // per volume; 31 gives kIshotDims (the paper)
  float intensity_scale = 100.0f;  // intensity units mapped to f = 1: 100 raw VLP-16, 1 calibrated
  float intensity_weight = 0.70710678f;  // w: shape half * sqrt(1 - w^2), intensity half * w
};

[[nodiscard]] constexpr int ishot_dims(const IshotConfig& config) noexcept {
  return kShotDims + 32 * config.intensity_bins;
}

// `normals` parallel to `cloud`; `search` built over `cloud`. out: keypoints.size() rows of
// kShotDims, unit L2 norm.
void compute_shot(const Cloud& cloud, const Normals& normals, const NeighborSearch& search,
                  const Keypoints& keypoints, const ShotConfig& config, platform::WorkerPool& pool,
                  DescriptorBlock& out);

// out: rows of ishot_dims(config) (= kIshotDims by default); the shape half and the intensity half
// are each unit L2, then scaled so that the row has unit norm (first 352 = compute_shot's row times
// sqrt(1 - w^2) exactly). cloud.intensity must be filled.
void compute_ishot(const Cloud& cloud, const Normals& normals, const NeighborSearch& search,
                   const Keypoints& keypoints, const IshotConfig& config,
                   platform::WorkerPool& pool, DescriptorBlock& out);

}  // namespace ishot::localizer
