#pragma once
// ISS-BR keypoints: Intrinsic Shape Signatures (Zhong 2009) with boundary removal, the detector
// of the paper (Sec. IV, salient radius 2.4 m). Per point p_i, the weighted scatter matrix of its
// salient neighbourhood about p_i (Zhong eq. 1-2): sum_j w_j (p_j - p_i)(p_j - p_i)^T / sum_j w_j
// with w_j = 1 / |{points within density_radius_m of p_j}|; eigenvalues l1 >= l2 >= l3. p_i is a
// candidate when l2/l1 < gamma_21, l3/l2 < gamma_32, it has >= min_neighbors points within the
// salient radius, and it is not a boundary point; a candidate is a keypoint when its l3 is the
// largest within non_max_radius_m (ties: the lower index wins).
// Boundary point (as in PCL's BoundaryEstimation): its neighbours within border_radius_m,
// projected on the tangent plane of its normal, leave an angular gap > border_angle_rad.
//
// Ours, not Zhong's: a flatness floor l3 >= min_l3_over_l1 * l1 drops patches that are planar
// to within sensor noise (on KITTI it removes ground keypoints and almost no others).
// Defaults on 0.4 m voxels: non-max 1.2 m, border 1.2 m (why: docs/features-geometry.md).
// Differences from PCL's ISSKeypoint3D: PCL neither weights nor divides (density_radius_m = 0
// here gives PCL's plain sum) and has no floor (min_l3_over_l1 = 0); PCL keeps both points of an
// l3 tie; PCL treats a point with too few border neighbours as interior, we as boundary; a point
// without a valid normal is never a keypoint here.
//
// Output: sorted indices, identical for any pool size. Allocates `out` and O(cloud size) scratch
// per call. `search` must index `cloud`; `normals` must be parallel to it when border_radius_m
// > 0. Throws std::invalid_argument on a bad config or mismatched inputs.
#include "localizer/features/cloud.hpp"
#include "localizer/features/neighbors.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

struct IssConfig {
  float salient_radius_m = 2.4f;  // paper Sec. IV-B
  float non_max_radius_m = 0.8f;  // non-maximum suppression of l3 (docs/descriptor-evaluation.md)
  float gamma_21 = 0.975f;        // Zhong's and PCL's default
  float gamma_32 = 0.975f;
  int min_neighbors = 5;         // within the salient and the non-max radius, query included
  float border_radius_m = 1.2f;  // boundary test radius; 0 disables boundary removal (plain ISS)
  float border_angle_rad = 1.5707964f;  // pi/2, PCL's ISS default
  float min_l3_over_l1 = 0.01f;         // flatness floor (ours, not Zhong's); 0 = off (PCL)
  float density_radius_m = 1.0f;        // Zhong's r_density for the weights; 0 = unweighted (PCL)
};

void detect_iss(const Cloud& cloud, const NeighborSearch& search, const Normals& normals,
                const IssConfig& config, platform::WorkerPool& pool, Keypoints& out);

}  // namespace ishot::localizer
