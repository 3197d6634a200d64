#pragma once
// Keypoint correspondences between a scan and ONE place candidate (paper Sec. IV-F: "the
// matching is simpler as the database only consists of keypoints from one place"): for each ok
// scan descriptor row, its k nearest ok place rows by brute force (Euclidean, as in
// localizer/match), optionally only when the NNDR tau = d1/d2 (eq. 4) passes a threshold.
// Exact: the distance is the float norm of the difference; with AVX2 the rows are first ranked
// by dot products (localizer/match/dot_products.hpp) and only those within the error bound of
// the k-th get it, which gives the same rows and distances bit for bit.
// Thread-safety: inputs are read-only; one call per output vector, one call at a time per
// calling thread (its scratch). Allocation: `out` and the calling thread's scratch grow only.
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

// Indices are descriptor rows = positions in the keypoint lists (not cloud indices).
struct Correspondence {
  uint32_t query = 0;            // scan (source) row
  uint32_t target = 0;           // place (target) row
  float descriptor_dist = 0.0f;  // Euclidean distance of the two descriptor rows
};

inline constexpr int kMaxCorrespondenceNeighbors = 8;

struct CorrespondenceConfig {
  int neighbors = 1;      // k nearest place rows per scan row, 1..kMaxCorrespondenceNeighbors
  float max_nndr = 1.0f;  // keep a scan row only when d1/d2 <= max_nndr; 1 = no filter
};

// out = the correspondences, ordered by query row, then by distance (ties: lower target row).
// Rows whose status is not kOk take no part. A query with a single ok target row passes the
// NNDR filter only when max_nndr >= 1. Parallel over query rows; the result does not depend on
// pool.size(). Throws std::invalid_argument on a bad config or differing dims.
void find_correspondences(const DescriptorBlock& source, const DescriptorBlock& target,
                          const CorrespondenceConfig& config, platform::WorkerPool& pool,
                          std::vector<Correspondence>& out);

// out[i] = cloud point keypoints[i] (the positions the grouping reads). Allocates only to grow.
void keypoint_positions(const Cloud& cloud, const Keypoints& keypoints,
                        std::vector<Eigen::Vector3f>& out);

}  // namespace ishot::localizer
