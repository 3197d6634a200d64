#include "localizer/features/voxel_grid.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

// The leaves met so far, one cache line each (sums, coordinates and count together), found by an
// open-addressing hash table (linear probing, at most half full) whose slots hold a leaf's number
// and the high 32 bits of its hash: a probe reads a leaf's line only when those bits match, so a
// new leaf (half of all finds on a scan) is inserted without touching any other leaf.
class LeafTable {
 public:
  LeafTable(VoxelGridScratch& scratch, std::size_t expected_leaves)
      : leaves_(scratch.leaves), table_(scratch.table) {
    leaves_.clear();
    table_.assign(std::bit_ceil(2 * expected_leaves), kEmpty);
  }

  [[nodiscard]] std::size_t size() const noexcept { return leaves_.size(); }
  [[nodiscard]] const VoxelLeaf& leaf(std::size_t l) const noexcept { return leaves_[l]; }
  // The bounding box of the leaves' coordinates (when size() > 0).
  [[nodiscard]] int64_t low(int axis) const noexcept { return lo_[axis]; }
  [[nodiscard]] int64_t high(int axis) const noexcept { return hi_[axis]; }

  // Adds a run's sums and count to its leaf (run.ijk), which is created if new; `h` =
  // hash(run.ijk).
  void add(const VoxelLeaf& run, uint64_t h) {
    const int64_t i = run.ijk[0], j = run.ijk[1], k = run.ijk[2];
    const uint64_t tag = h & kTagMask;
    const std::size_t mask = table_.size() - 1;
    std::size_t slot = h & mask;
    for (;; slot = (slot + 1) & mask) {
      const uint64_t entry = table_[slot];
      if (entry == kEmpty) break;
      VoxelLeaf& l = leaves_[static_cast<uint32_t>(entry)];
      if ((entry & kTagMask) == tag && l.ijk[0] == i && l.ijk[1] == j && l.ijk[2] == k) {
        for (int s = 0; s < 4; ++s) l.sums[s] += run.sums[s];
        l.count += run.count;
        return;
      }
    }
    const auto leaf = static_cast<uint32_t>(leaves_.size());
    leaves_.push_back(run);
    for (int a = 0; a < 3; ++a) {
      lo_[a] = std::min(lo_[a], run.ijk[a]);
      hi_[a] = std::max(hi_[a], run.ijk[a]);
    }
    if (2 * leaves_.size() > table_.size()) {
      rehash(2 * table_.size());
    } else {
      table_[slot] = tag | leaf;  // the free slot that ended the search
    }
  }
  void prefetch(uint64_t h) const noexcept { __builtin_prefetch(&table_[h & (table_.size() - 1)]); }

  static uint64_t hash(int64_t i, int64_t j, int64_t k) noexcept {
    // The coordinates packed 21 bits apart (they are small near the sensor), finished with
    // MurmurHash3's 64-bit mixer so that every bit reaches the low bits the table uses.
    uint64_t h = static_cast<uint64_t>(i) ^ std::rotl(static_cast<uint64_t>(j), 21) ^
                 std::rotl(static_cast<uint64_t>(k), 42);
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
    h *= 0xc4ceb9fe1a85ec53ull;
    h ^= h >> 33;
    return h;
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};  // leaf number 2^32 - 1: no leaf has it
  static constexpr uint64_t kTagMask = 0xffffffff00000000ull;

  void insert(uint32_t leaf) noexcept {
    const std::size_t mask = table_.size() - 1;
    const int64_t* c = leaves_[leaf].ijk;
    const uint64_t h = hash(c[0], c[1], c[2]);
    std::size_t slot = h & mask;
    while (table_[slot] != kEmpty) slot = (slot + 1) & mask;
    table_[slot] = (h & kTagMask) | leaf;
  }
  void rehash(std::size_t slots) {
    table_.assign(slots, kEmpty);
    for (std::size_t leaf = 0; leaf < leaves_.size(); ++leaf) insert(static_cast<uint32_t>(leaf));
  }

  std::vector<VoxelLeaf>& leaves_;
  std::vector<uint64_t>& table_;
  int64_t lo_[3] = {INT64_MAX, INT64_MAX, INT64_MAX};
  int64_t hi_[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
};

// Leaf coordinates of a block of points: floor(v / leaf) of the double quotient, the same
// integers as leaf_of, two points per instruction where SSE2 is there (the same IEEE division).
// `small` marks the points whose three quotients are below 2^30 in magnitude: only their int32
// coordinates are valid; the others (far coordinates or non-finite fields) go through leaf_of or
// are skipped by the caller. (A product with 1 / leaf and an exactness check instead of the
// division gave the same integers and was 5 % slower.)
constexpr std::size_t kBlock = 256;
struct BlockLeaves {
  int32_t ijk[3][kBlock];
  uint8_t small[kBlock];
};

void block_leaves(const float* const (&axes)[3], std::size_t begin, std::size_t count, double leaf,
                  BlockLeaves& out) {
  constexpr double kSmall = 1073741824.0;  // 2^30
  std::fill_n(out.small, count, uint8_t{1});
  for (int a = 0; a < 3; ++a) {
    const float* v = axes[a] + begin;
    int32_t* ijk = out.ijk[a];
    std::size_t p = 0;
#if defined(__SSE2__)
    const __m128d vleaf = _mm_set1_pd(leaf), vsmall = _mm_set1_pd(kSmall);
    const __m128d sign = _mm_set1_pd(-0.0);
    for (; p + 2 <= count; p += 2) {
      const __m128d q = _mm_div_pd(
          _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(v + p)))),
          vleaf);
      const __m128i t = _mm_cvttpd_epi32(q);  // truncation; garbage where not small
      // floor: one less where the truncation lies above the quotient (negative non-integers).
      const __m128d above = _mm_cmpgt_pd(_mm_cvtepi32_pd(t), q);
      const __m128i below = _mm_shuffle_epi32(_mm_castpd_si128(above), _MM_SHUFFLE(3, 3, 2, 0));
      _mm_storel_epi64(reinterpret_cast<__m128i*>(ijk + p), _mm_add_epi32(t, below));
      const int ok = _mm_movemask_pd(_mm_cmplt_pd(_mm_andnot_pd(sign, q), vsmall));
      out.small[p] &= static_cast<uint8_t>(ok & 1);
      out.small[p + 1] &= static_cast<uint8_t>(ok >> 1);
    }
#endif
    for (; p < count; ++p) {
      const double q = static_cast<double>(v[p]) / leaf;
      if (!(std::fabs(q) < kSmall)) {
        out.small[p] = 0;
        continue;
      }
      const auto t = static_cast<int32_t>(q);
      ijk[p] = t - static_cast<int32_t>(static_cast<double>(t) > q);
    }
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

  // Blocks of points: their leaf coordinates; then runs of consecutive points in one leaf (scan
  // points mostly share a leaf with their predecessor), each summed on its own; then each run's
  // leaf found in the hash table and the run's sums added to the leaf's. The runs of a block are
  // found together, their table slots fetched first, so that their cache misses overlap. A leaf's
  // sums are thus the sums of its runs in input order, each run summed in input order.
  LeafTable leaves(scratch, std::max<std::size_t>(n / 8, 1024));
  const float *xs = in.x.data(), *ys = in.y.data(), *zs = in.z.data(), *is = in.intensity.data();
  const float* const axes[3] = {xs, ys, zs};
  BlockLeaves block;
  std::array<VoxelLeaf, kBlock> runs;  // coordinates, sums and count of each run's points
  std::array<uint64_t, kBlock> hashes;
  for (std::size_t begin = 0; begin < n; begin += kBlock) {
    const std::size_t count = std::min(kBlock, n - begin);
    block_leaves(axes, begin, count, leaf, block);
    // The open run in registers, written to `runs` when the next one starts.
    std::size_t run_count = 0;
    VoxelLeaf open{{0.0, 0.0, 0.0, 0.0}, {0, 0, 0}, 0};
    for (std::size_t b = 0; b < count; ++b) {
      const std::size_t p = begin + b;
      if (!std::isfinite(is[p])) continue;
      int64_t li = block.ijk[0][b], lj = block.ijk[1][b], lk = block.ijk[2][b];
      if (block.small[b] == 0) {  // far away or not finite (a small quotient is finite)
        if (!(std::isfinite(xs[p]) && std::isfinite(ys[p]) && std::isfinite(zs[p]))) continue;
        li = leaf_of(xs[p], leaf);
        lj = leaf_of(ys[p], leaf);
        lk = leaf_of(zs[p], leaf);
      }
      if (open.count == 0 || li != open.ijk[0] || lj != open.ijk[1] || lk != open.ijk[2]) {
        if (open.count > 0) runs[run_count++] = open;
        open = VoxelLeaf{{0.0, 0.0, 0.0, 0.0}, {li, lj, lk}, 0};
      }
      open.sums[0] += xs[p];
      open.sums[1] += ys[p];
      open.sums[2] += zs[p];
      open.sums[3] += is[p];
      ++open.count;
    }
    if (open.count > 0) runs[run_count++] = open;
    for (std::size_t r = 0; r < run_count; ++r) {
      const int64_t* c = runs[r].ijk;
      hashes[r] = LeafTable::hash(c[0], c[1], c[2]);
      leaves.prefetch(hashes[r]);
    }
    for (std::size_t r = 0; r < run_count; ++r) leaves.add(runs[r], hashes[r]);
  }
  const std::size_t leaf_count = leaves.size();
  if (leaf_count == 0) return;

  // Output order: key i + nx * (j + ny * k) over the leaves' bounding box (z-major, as PCL).
  int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = leaves.low(a);
    hi[a] = leaves.high(a);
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
    const int64_t* c = leaves.leaf(l).ijk;
    const auto li = static_cast<uint64_t>(c[0] - lo[0]);
    const auto lj = static_cast<uint64_t>(c[1] - lo[1]);
    const auto lk = static_cast<uint64_t>(c[2] - lo[2]);
    scratch.keys[l] = li + nx * (lj + ny * lk);
    scratch.order[l] = static_cast<uint32_t>(l);
  }
  radix_sort(scratch.keys, scratch.order, scratch.keys_tmp, scratch.order_tmp,
             static_cast<int>(std::bit_width(cells - 1)));

  out.resize(leaf_count);
  for (std::size_t o = 0; o < leaf_count; ++o) {
    const VoxelLeaf& l = leaves.leaf(scratch.order[o]);
    const double* sum = l.sums;
    const auto count = static_cast<double>(l.count);
#if defined(__SSE2__)
    // The four means two per division (the same IEEE quotients).
    alignas(16) float mean[4];
    const __m128d points = _mm_set1_pd(count);
    const __m128 xy = _mm_cvtpd_ps(_mm_div_pd(_mm_load_pd(sum), points));
    const __m128 zi = _mm_cvtpd_ps(_mm_div_pd(_mm_load_pd(sum + 2), points));
    _mm_store_ps(mean, _mm_movelh_ps(xy, zi));
    out.x[o] = mean[0];
    out.y[o] = mean[1];
    out.z[o] = mean[2];
    out.intensity[o] = mean[3];
#else
    out.x[o] = static_cast<float>(sum[0] / count);
    out.y[o] = static_cast<float>(sum[1] / count);
    out.z[o] = static_cast<float>(sum[2] / count);
    out.intensity[o] = static_cast<float>(sum[3] / count);
#endif
  }
}

}  // namespace ishot::localizer
