#pragma once
// Unique Shape Context (Tombari, Salti, Di Stefano, 3DOR 2010): 3D shape context (Frome et al.,
// ECCV 2004) in the SHOT local reference frame (reference_frame.hpp), so no azimuth copies are
// needed. Support sphere of radius R split into 12 azimuth x 11 elevation x 15 radial bins = 1980
// (the paper's Table I size): azimuth atan2(y, x) in [0, 2 pi) of the frame, elevation the angle
// from the frame's z in [0, pi], both uniform; radial boundaries log-spaced from min_radius_m to R
// (closer points fall in the first shell, as in PCL). Each support point votes
// 1 / (rho * cbrt(V)) into its bin: rho = points within density_radius_m of it, V = bin volume
// (m^3). Row layout (PCL's UniqueShapeContext order): value[(a * 11 + e) * 15 + r].
// No normals needed. Parallel over keypoints on the caller's pool; results do not depend on the
// worker count. Allocates per call (two neighbour buffers of cloud.size() per worker and a
// density cache of cloud.size()), never per keypoint. Invalid input throws std::invalid_argument.
#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"
#include "localizer/features/neighbors.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

inline constexpr int kUscAzimuthBins = 12;
inline constexpr int kUscElevationBins = 11;
inline constexpr int kUscRadialBins = 15;
static_assert(kUscAzimuthBins * kUscElevationBins * kUscRadialBins == kUscDims);

struct UscConfig {
  float radius_m = 7.0f;          // support radius R (also the reference frame's radius)
  float min_radius_m = 0.7f;      // first log-spaced radial boundary, 0.1 R
  float density_radius_m = 0.8f;  // local density radius, two 0.4 m voxels
  int min_neighbors = 5;        // support points (keypoint included) below this -> kTooFewNeighbors
  float min_eigen_gap = 1e-3f;  // relative eigenvalue gap, see ReferenceFrameConfig
  bool unit_norm = true;        // L2-normalise rows (PCL leaves USC unnormalised)
};

// `search` built over `cloud`. out: keypoints.size() rows of kUscDims.
void compute_usc(const Cloud& cloud, const NeighborSearch& search, const Keypoints& keypoints,
                 const UscConfig& config, platform::WorkerPool& pool, DescriptorBlock& out);

}  // namespace ishot::localizer
