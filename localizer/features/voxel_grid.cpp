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

// Leaf coordinate along one axis: floor(v / leaf) of the double quotient. Division (not
// multiplication by 1/leaf) keeps v == k * leaf exactly on leaf k, and is exact enough for any
// float coordinate. Throws when the leaf index leaves int64 with margin.
[[noreturn]] [[gnu::noinline, gnu::cold]] void throw_too_large() {
  throw std::invalid_argument(
      "voxelize: coordinates too large for leaf_size_m (leaf index beyond 4e18)");
}
// floor(v / leaf) within int64: a truncation corrected for negative quotients (std::floor is a
// library call without SSE4.1).
inline int64_t leaf_of(float v, double leaf) {
  constexpr double kMaxLeafCoordinate = 4.0e18;
  const double q = static_cast<double>(v) / leaf;
  if (std::fabs(q) > kMaxLeafCoordinate) throw_too_large();
  const auto t = static_cast<int64_t>(q);
  return t - static_cast<int64_t>(static_cast<double>(t) > q);  // branch-free: signs are random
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

// The leaves met so far: coordinates, sums and point counts in arrays of the scratch, found by an
// open-addressing hash table of leaf numbers (linear probing, at most half full).
class LeafTable {
 public:
  static constexpr uint32_t kNone = 0xffffffffu;

  LeafTable(VoxelGridScratch& scratch, std::size_t expected_leaves)
      : ijk_(scratch.leaf_ijk),
        sums_(scratch.leaf_sums),
        points_(scratch.leaf_points),
        table_(scratch.table) {
    ijk_.clear();
    sums_.clear();
    points_.clear();
    table_.assign(std::bit_ceil(2 * expected_leaves), kNone);
  }

  [[nodiscard]] std::size_t size() const noexcept { return points_.size(); }
  [[nodiscard]] int64_t coordinate(std::size_t leaf, int axis) const noexcept {
    return ijk_[3 * leaf + static_cast<std::size_t>(axis)];
  }
  [[nodiscard]] const double* sums(std::size_t leaf) const noexcept { return &sums_[4 * leaf]; }
  [[nodiscard]] uint32_t count(std::size_t leaf) const noexcept { return points_[leaf]; }
  [[nodiscard]] bool is(uint32_t leaf, int64_t i, int64_t j, int64_t k) const noexcept {
    const int64_t* c = &ijk_[3 * static_cast<std::size_t>(leaf)];
    return c[0] == i && c[1] == j && c[2] == k;
  }

  void add(uint32_t leaf, float x, float y, float z, float intensity) noexcept {
    double* sum = &sums_[4 * static_cast<std::size_t>(leaf)];
    sum[0] += x;
    sum[1] += y;
    sum[2] += z;
    sum[3] += intensity;
    ++points_[leaf];
  }

  uint32_t find_or_add(int64_t i, int64_t j, int64_t k) {
    const std::size_t mask = table_.size() - 1;
    for (std::size_t slot = hash(i, j, k) & mask;; slot = (slot + 1) & mask) {
      const uint32_t leaf = table_[slot];
      if (leaf == kNone) break;
      if (is(leaf, i, j, k)) return leaf;
    }
    const auto leaf = static_cast<uint32_t>(points_.size());
    ijk_.insert(ijk_.end(), {i, j, k});
    sums_.insert(sums_.end(), {0.0, 0.0, 0.0, 0.0});
    points_.push_back(0);
    if (2 * points_.size() > table_.size()) {
      rehash(2 * table_.size());
    } else {
      insert(leaf);
    }
    return leaf;
  }

 private:
  static std::size_t hash(int64_t i, int64_t j, int64_t k) noexcept {
    // The coordinates packed 21 bits apart (they are small near the sensor), finished with
    // MurmurHash3's 64-bit mixer so that every bit reaches the low bits the table uses.
    uint64_t h = static_cast<uint64_t>(i) ^ std::rotl(static_cast<uint64_t>(j), 21) ^
                 std::rotl(static_cast<uint64_t>(k), 42);
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
    h *= 0xc4ceb9fe1a85ec53ull;
    h ^= h >> 33;
    return static_cast<std::size_t>(h);
  }
  void insert(uint32_t leaf) noexcept {
    const std::size_t mask = table_.size() - 1;
    const int64_t* c = &ijk_[3 * static_cast<std::size_t>(leaf)];
    std::size_t slot = hash(c[0], c[1], c[2]) & mask;
    while (table_[slot] != kNone) slot = (slot + 1) & mask;
    table_[slot] = leaf;
  }
  void rehash(std::size_t slots) {
    table_.assign(slots, kNone);
    for (std::size_t leaf = 0; leaf < points_.size(); ++leaf) insert(static_cast<uint32_t>(leaf));
  }

  std::vector<int64_t>& ijk_;
  std::vector<double>& sums_;
  std::vector<uint32_t>& points_;
  std::vector<uint32_t>& table_;
};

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

  // One pass: each finite point's leaf (i, j, k) is found in a hash table of the leaves seen so
  // far (or is the previous point's: consecutive scan points mostly share a leaf) and added to
  // that leaf's sums. Points of a leaf are thus summed in input order, as the stable sort did.
  LeafTable leaves(scratch, std::max<std::size_t>(n / 4, 1024));
  const float *xs = in.x.data(), *ys = in.y.data(), *zs = in.z.data(), *is = in.intensity.data();
  uint32_t current = LeafTable::kNone;
  for (std::size_t p = 0; p < n; ++p) {
    if (!(std::isfinite(xs[p]) && std::isfinite(ys[p]) && std::isfinite(zs[p]) &&
          std::isfinite(is[p]))) {
      continue;
    }
    const int64_t li = leaf_of(xs[p], leaf), lj = leaf_of(ys[p], leaf), lk = leaf_of(zs[p], leaf);
    if (current == LeafTable::kNone || !leaves.is(current, li, lj, lk)) {
      current = leaves.find_or_add(li, lj, lk);
    }
    leaves.add(current, xs[p], ys[p], zs[p], is[p]);
  }
  const std::size_t leaf_count = leaves.size();
  if (leaf_count == 0) return;

  // Output order: key i + nx * (j + ny * k) over the leaves' bounding box (z-major, as PCL).
  int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = hi[a] = leaves.coordinate(0, a);
  }
  for (std::size_t l = 1; l < leaf_count; ++l) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], leaves.coordinate(l, a));
      hi[a] = std::max(hi[a], leaves.coordinate(l, a));
    }
  }
  const auto nx = static_cast<uint64_t>(hi[0] - lo[0] + 1);
  const auto ny = static_cast<uint64_t>(hi[1] - lo[1] + 1);
  const auto nz = static_cast<uint64_t>(hi[2] - lo[2] + 1);
  uint64_t nxy = 0, cells = 0;
  if (__builtin_mul_overflow(nx, ny, &nxy) || __builtin_mul_overflow(nxy, nz, &cells)) {
    throw std::invalid_argument(
        "voxelize: the cloud spans more than 2^64 leaves; increase leaf_size_m or crop the cloud");
  }
  scratch.keys.resize(leaf_count);
  scratch.order.resize(leaf_count);
  for (std::size_t l = 0; l < leaf_count; ++l) {
    const auto li = static_cast<uint64_t>(leaves.coordinate(l, 0) - lo[0]);
    const auto lj = static_cast<uint64_t>(leaves.coordinate(l, 1) - lo[1]);
    const auto lk = static_cast<uint64_t>(leaves.coordinate(l, 2) - lo[2]);
    scratch.keys[l] = li + nx * (lj + ny * lk);
    scratch.order[l] = static_cast<uint32_t>(l);
  }
  radix_sort(scratch.keys, scratch.order, scratch.keys_tmp, scratch.order_tmp,
             static_cast<int>(std::bit_width(cells - 1)));

  out.resize(leaf_count);
  for (std::size_t o = 0; o < leaf_count; ++o) {
    const uint32_t l = scratch.order[o];
    const double* sum = leaves.sums(l);
    const double count = static_cast<double>(leaves.count(l));
    out.x[o] = static_cast<float>(sum[0] / count);
    out.y[o] = static_cast<float>(sum[1] / count);
    out.z[o] = static_cast<float>(sum[2] / count);
    out.intensity[o] = static_cast<float>(sum[3] / count);
  }
}

}  // namespace ishot::localizer
