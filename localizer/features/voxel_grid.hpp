#pragma once
// Voxel-grid downsampling (paper Sec. IV-B: 0.4 m leaves, "the average is taken for all intensity
// measurements inside the voxel"). Leaf (i, j, k) holds the points with floor(x / leaf) == i etc.
// (half-open leaves; x and the float leaf_size_m widened to double, so points far from the origin
// and points exactly on a leaf face are binned exactly). Each non-empty leaf becomes one point: the
// mean of x, y, z and intensity of its points. Points with any non-finite field (x, y, z or
// intensity) are skipped.
//
// Output order is deterministic: leaves sorted by (k, j, i), i.e. z-major, then y, then x, the
// same order as PCL's VoxelGrid (whose leaf index is i + j*nx + k*nx*ny). Differences from PCL:
// we always average intensity with the position (PCL's downsample_all_data), and our leaf index
// is floor(x / leaf) in the cloud's own frame, PCL's floor(x * (1 / leaf)) in float, so a point
// within float rounding of a leaf face can land in the neighbouring leaf there.
//
// Cost: one pass over the points in blocks of 256: their leaf coordinates (two per SSE2
// instruction), the runs of consecutive points that share a leaf, each summed in double in input
// order, then each run's leaf found in a hash table and the run's sums added to it, in input
// order; then a radix sort of the leaves' 64-bit keys and one pass over the leaves to average.
// (Summing by runs changes only how the double sums associate; no float output of three KITTI
// scans at four leaf sizes and four offsets changed.) Allocates only `out` and the scratch; with a
// reused VoxelGridScratch and an `out` of sufficient capacity a call allocates nothing. Not
// thread-safe per scratch; `in` is read only. Throws std::invalid_argument for a leaf size <= 0 or
// non-finite,
// `&in == &out`, arrays of unequal length, or a cloud so large that the leaf count overflows 64
// bits.
#include <cstdint>
#include <vector>

#include "localizer/features/cloud.hpp"

namespace ishot::localizer {

struct VoxelGridConfig {
  float leaf_size_m = 0.4f;  // paper Sec. IV-B, after Bosse and Zlot 2013
};

// One non-empty leaf while voxelize runs: one cache line.
struct alignas(64) VoxelLeaf {
  double sums[4];  // x, y, z (m) and intensity, in input order
  int64_t ijk[3];  // leaf coordinates
  uint32_t count;  // points
};

// Reusable working memory of voxelize (contents are internal).
struct VoxelGridScratch {
  std::vector<uint64_t> keys, keys_tmp;
  std::vector<uint32_t> order, order_tmp;
  std::vector<VoxelLeaf> leaves;
  std::vector<uint64_t> table;
};

// Averages x, y, z and intensity of the points in each leaf; empty in -> empty out.
void voxelize(const Cloud& in, const VoxelGridConfig& config, Cloud& out);
void voxelize(const Cloud& in, const VoxelGridConfig& config, Cloud& out,
              VoxelGridScratch& scratch);

}  // namespace ishot::localizer
