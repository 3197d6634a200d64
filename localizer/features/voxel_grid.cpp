#include "localizer/features/voxel_grid.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace ishot::localizer {
namespace {

constexpr int kRadixBits = 11;  // 2048 counters fit in L1; 3 passes cover 33-bit keys
constexpr std::size_t kRadixSize = std::size_t{1} << kRadixBits;

bool finite_point(const Cloud& c, std::size_t i) noexcept {
  return std::isfinite(c.x[i]) && std::isfinite(c.y[i]) && std::isfinite(c.z[i]) &&
         std::isfinite(c.intensity[i]);
}

// Leaf coordinate along one axis. Division (not multiplication by 1/leaf) in double keeps
// x == k * leaf exactly on leaf k, and is exact enough for any float coordinate.
int64_t leaf_of(float v, double leaf) noexcept {
  return static_cast<int64_t>(std::floor(static_cast<double>(v) / leaf));
}

// Stable LSD radix sort of (keys, order) by key, `bits` significant key bits. The result ends in
// keys/order (the tmp vectors are ping-pong buffers).
void radix_sort(std::vector<uint64_t>& keys, std::vector<uint32_t>& order,
                std::vector<uint64_t>& keys_tmp, std::vector<uint32_t>& order_tmp, int bits) {
  const std::size_t n = keys.size();
  keys_tmp.resize(n);
  order_tmp.resize(n);
  std::array<std::size_t, kRadixSize> count{};
  for (int shift = 0; shift < bits; shift += kRadixBits) {
    count.fill(0);
    for (std::size_t i = 0; i < n; ++i) ++count[(keys[i] >> shift) & (kRadixSize - 1)];
    std::size_t sum = 0;
    for (std::size_t& c : count) {
      const std::size_t here = c;
      c = sum;
      sum += here;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t slot = count[(keys[i] >> shift) & (kRadixSize - 1)]++;
      keys_tmp[slot] = keys[i];
      order_tmp[slot] = order[i];
    }
    keys.swap(keys_tmp);
    order.swap(order_tmp);
  }
}

}  // namespace

void voxelize(const Cloud& in, const VoxelGridConfig& config, Cloud& out) {
  VoxelGridScratch scratch;
  voxelize(in, config, out, scratch);
}

void voxelize(const Cloud& in, const VoxelGridConfig& config, Cloud& out,
              VoxelGridScratch& scratch) {
  if (!(config.leaf_size_m > 0.0f) || !std::isfinite(config.leaf_size_m)) {
    throw std::invalid_argument("voxelize: leaf_size_m must be a finite value > 0, got " +
                                std::to_string(config.leaf_size_m));
  }
  if (&in == &out) throw std::invalid_argument("voxelize: input and output must differ");
  const std::size_t n = in.size();
  if (in.y.size() != n || in.z.size() != n || in.intensity.size() != n) {
    throw std::invalid_argument("voxelize: x, y, z and intensity must have the same length");
  }
  if (n > std::numeric_limits<uint32_t>::max()) {
    throw std::invalid_argument("voxelize: more than 2^32 points");
  }
  out.clear();
  const double leaf = config.leaf_size_m;

  // Bounding box in leaf coordinates, so keys are small offsets even far from the origin.
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  float hi[3] = {std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest(),
                 std::numeric_limits<float>::lowest()};
  std::size_t finite = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite_point(in, i)) continue;
    ++finite;
    lo[0] = std::min(lo[0], in.x[i]);
    hi[0] = std::max(hi[0], in.x[i]);
    lo[1] = std::min(lo[1], in.y[i]);
    hi[1] = std::max(hi[1], in.y[i]);
    lo[2] = std::min(lo[2], in.z[i]);
    hi[2] = std::max(hi[2], in.z[i]);
  }
  if (finite == 0) return;
  constexpr double kMaxLeafCoordinate = 4.0e18;  // leaf coordinates must fit int64 with margin
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(lo[a] / leaf) > kMaxLeafCoordinate ||
        std::fabs(hi[a] / leaf) > kMaxLeafCoordinate) {
      throw std::invalid_argument(
          "voxelize: coordinates too large for leaf_size_m (leaf index beyond 4e18)");
    }
  }
  const int64_t min_i = leaf_of(lo[0], leaf), min_j = leaf_of(lo[1], leaf),
                min_k = leaf_of(lo[2], leaf);
  const auto nx = static_cast<uint64_t>(leaf_of(hi[0], leaf) - min_i + 1);
  const auto ny = static_cast<uint64_t>(leaf_of(hi[1], leaf) - min_j + 1);
  const auto nz = static_cast<uint64_t>(leaf_of(hi[2], leaf) - min_k + 1);
  uint64_t nxy = 0, leaves = 0;
  if (__builtin_mul_overflow(nx, ny, &nxy) || __builtin_mul_overflow(nxy, nz, &leaves)) {
    throw std::invalid_argument(
        "voxelize: the cloud spans more than 2^64 leaves; increase leaf_size_m or crop the cloud");
  }
  const int bits = static_cast<int>(std::bit_width(leaves - 1));

  // Leaf key i + nx * (j + ny * k): sorting by it orders leaves z-major, as PCL does.
  scratch.keys.resize(finite);
  scratch.order.resize(finite);
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite_point(in, i)) continue;
    const auto li = static_cast<uint64_t>(leaf_of(in.x[i], leaf) - min_i);
    const auto lj = static_cast<uint64_t>(leaf_of(in.y[i], leaf) - min_j);
    const auto lk = static_cast<uint64_t>(leaf_of(in.z[i], leaf) - min_k);
    scratch.keys[m] = li + nx * (lj + ny * lk);
    scratch.order[m] = static_cast<uint32_t>(i);
    ++m;
  }
  radix_sort(scratch.keys, scratch.order, scratch.keys_tmp, scratch.order_tmp, bits);

  std::size_t leaf_count = 0;
  for (std::size_t a = 0; a < m; ++a) {
    if (a == 0 || scratch.keys[a] != scratch.keys[a - 1]) ++leaf_count;
  }
  out.resize(leaf_count);
  // Sums in double: a float sum of thousands of points 1e5 m from the origin would lose cm.
  std::size_t o = 0;
  for (std::size_t a = 0; a < m;) {
    double sx = 0.0, sy = 0.0, sz = 0.0, si = 0.0;
    std::size_t b = a;
    for (; b < m && scratch.keys[b] == scratch.keys[a]; ++b) {
      const uint32_t p = scratch.order[b];
      sx += in.x[p];
      sy += in.y[p];
      sz += in.z[p];
      si += in.intensity[p];
    }
    const double count = static_cast<double>(b - a);
    out.x[o] = static_cast<float>(sx / count);
    out.y[o] = static_cast<float>(sy / count);
    out.z[o] = static_cast<float>(sz / count);
    out.intensity[o] = static_cast<float>(si / count);
    ++o;
    a = b;
  }
}

}  // namespace ishot::localizer
