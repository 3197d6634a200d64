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
// Summation order (it fixes the double sums, hence every output bit): a run is a maximal
// sequence of consecutive finite points in one leaf within one block of kVoxelBlock input points
// (blocks start at input index 0, kVoxelBlock, ...; a skipped non-finite point does not end a
// run). Each run is summed in double in input order from 0.0; each leaf's sum is its runs' sums
// added in input order from 0.0; the mean is that sum divided by the point count in double,
// rounded to float. (Sums of floats this near each other are mostly exact in double: no float
// output of three KITTI scans at four leaf sizes and four offsets differs from summing point by
// point.)
//
// Cost: one pass over the points block by block, finding the runs (scan points mostly share a
// leaf with their predecessor: 5 points a run on a KITTI scan), two points per SSE2 instruction
// and without a branch per point for blocks of finite points near each other, point by point
// otherwise; then a radix sort of the runs by leaf and one pass adding each leaf's runs; then the
// means. Allocates only `out` and the scratch; with a reused VoxelGridScratch and an `out` of
// sufficient capacity a call allocates nothing. Not thread-safe per scratch; `in` is read only.
// Throws std::invalid_argument for a leaf size <= 0 or non-finite, `&in == &out`, arrays of
// unequal length, or a cloud so large that the leaf count overflows 64 bits.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "localizer/features/cloud.hpp"

namespace ishot::localizer {

struct VoxelGridConfig {
  float leaf_size_m = 0.4f;  // paper Sec. IV-B, after Bosse and Zlot 2013
};

// Runs never span two blocks of this many input points (see the summation order above).
inline constexpr std::size_t kVoxelBlock = 256;

// One run, or one leaf, while voxelize runs: one cache line.
struct alignas(64) VoxelLeaf {
  double sums[4];  // x, y, z (m) and intensity, in input order
  int64_t ijk[3];  // leaf coordinates (runs only)
  uint32_t count;  // points
};

// Reusable working memory of voxelize (contents are internal). Its arrays only grow: the runs and
// the leaves take 64 bytes per run of the largest cloud seen each (a KITTI scan, 5 points a run:
// 26 bytes per point in all).
struct VoxelGridScratch {
  std::vector<VoxelLeaf> runs, leaves;
  std::vector<uint64_t> keys, keys_tmp;  // runs' leaf keys, sorted
  std::vector<uint32_t> order, order_tmp;

  // Sizes every array for a cloud of up to `points` points and writes it once, so the pages are
  // the process's before the first cloud arrives: growing them during the first voxelize of a
  // 600 k point scan took ~400 ms instead of ~45.
  void reserve(std::size_t points);
};

// Averages x, y, z and intensity of the points in each leaf; empty in -> empty out.
void voxelize(const Cloud& in, const VoxelGridConfig& config, Cloud& out);
void voxelize(const Cloud& in, const VoxelGridConfig& config, Cloud& out,
              VoxelGridScratch& scratch);

}  // namespace ishot::localizer
