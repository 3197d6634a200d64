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

constexpr int kRadixBits = 11;  // 2048 counters fit in L1; 2 passes cover a 20-bit key
constexpr std::size_t kRadixSize = std::size_t{1} << kRadixBits;

// Leaf coordinate along one axis: floor(v / leaf) of the double quotient. Division (not
// multiplication by 1/leaf) keeps v == k * leaf exactly on leaf k, and is exact enough for any
// float coordinate. Throws when the leaf index leaves int64 with margin.
[[noreturn]] [[gnu::noinline, gnu::cold]] void throw_too_large() {
  throw std::invalid_argument(
      "voxelize: coordinates too large for leaf_size_m (leaf index beyond 4e18)");
}
// floor(q) for a finite |q| < 4e18: a truncation corrected for negative quotients (std::floor is
// a library call without SSE4.1); branch-free, as signs are random.
inline int64_t floor_of(double q) {
  const auto t = static_cast<int64_t>(q);
  return t - static_cast<int64_t>(static_cast<double>(t) > q);
}
// floor(v / leaf) within int64.
inline int64_t leaf_of(float v, double leaf) {
  constexpr double kMaxLeafCoordinate = 4.0e18;
  const double q = static_cast<double>(v) / leaf;
  if (std::fabs(q) > kMaxLeafCoordinate) throw_too_large();
  return floor_of(q);
}

template <typename T>
void grow_and_touch(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);  // value-initialised: every page written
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

constexpr std::size_t kNotFast = ~std::size_t{0};  // fast_runs: the block needs general_runs

// The runs of any block, one point at a time: points with a non-finite field are skipped, every
// leaf coordinate comes from leaf_of. Each run is summed in double in input order.
std::size_t general_runs(const float* xs, const float* ys, const float* zs, const float* is,
                         std::size_t count, double leaf, VoxelLeaf* runs) {
  std::size_t run_count = 0;
  VoxelLeaf open{{0.0, 0.0, 0.0, 0.0}, {0, 0, 0}, 0};  // the open run, stored when it ends
  for (std::size_t b = 0; b < count; ++b) {
    if (!(std::isfinite(xs[b]) && std::isfinite(ys[b]) && std::isfinite(zs[b]) &&
          std::isfinite(is[b]))) {
      continue;
    }
    const int64_t i = leaf_of(xs[b], leaf), j = leaf_of(ys[b], leaf), k = leaf_of(zs[b], leaf);
    if (open.count == 0 || i != open.ijk[0] || j != open.ijk[1] || k != open.ijk[2]) {
      if (open.count > 0) runs[run_count++] = open;
      open = VoxelLeaf{{0.0, 0.0, 0.0, 0.0}, {i, j, k}, 0};
    }
    open.sums[0] += xs[b];
    open.sums[1] += ys[b];
    open.sums[2] += zs[b];
    open.sums[3] += is[b];
    ++open.count;
  }
  if (open.count > 0) runs[run_count++] = open;
  return run_count;
}

#if defined(__SSE2__)
// The same runs, sums and leaf coordinates as general_runs, for the usual block: every field
// finite, the first point's leaf within 2^30 leaves of the origin and every other leaf within
// 2^20 leaves of it on each axis; kNotFast for any other block. Two passes without a branch per
// point (a scan's runs are 5 points long on average, and a branch on their ends mispredicts):
// (1) two points per SSE2 instruction: floor(v / leaf) from the same IEEE division as leaf_of
// (truncated, then one less below negative non-integers), the three coordinates packed into one
// 64-bit key relative to the first point's leaf, the fields widened to double; (2) a point starts
// a run where its key differs from its predecessor's, and every point stores its run's running
// sums, so each run's record ends with its total: the same additions in the same order.
struct FastBlock {
  uint64_t key[kVoxelBlock];
  __m128d xy[kVoxelBlock], zi[kVoxelBlock];  // (x, y) and (z, intensity) widened to double
};

// Not inlined: inlined into voxelize, its pointers were reloaded from the stack (1-2 % slower).
[[gnu::noinline]] std::size_t fast_runs(const float* xs, const float* ys, const float* zs,
                                        const float* is, std::size_t count, double leaf,
                                        FastBlock& block, VoxelLeaf* runs) {
  constexpr double kSmall = 1073741824.0;  // 2^30: the int32 truncation is valid below it
  constexpr uint32_t kHalf = 1u << 20;     // key fields: 21 bits, the first point's leaf at 2^20
  const double q0[3] = {xs[0] / leaf, ys[0] / leaf, zs[0] / leaf};
  if (!(std::fabs(q0[0]) < kSmall && std::fabs(q0[1]) < kSmall && std::fabs(q0[2]) < kSmall)) {
    return kNotFast;
  }
  uint32_t base[3];  // the first point's leaf minus 2^20, in two's complement
  for (int a = 0; a < 3; ++a) base[a] = static_cast<uint32_t>(floor_of(q0[a])) - kHalf;

  const __m128d vleaf = _mm_set1_pd(leaf);
  const __m128i vbase[3] = {_mm_set1_epi32(static_cast<int32_t>(base[0])),
                            _mm_set1_epi32(static_cast<int32_t>(base[1])),
                            _mm_set1_epi32(static_cast<int32_t>(base[2]))};
  const float* const axes[3] = {xs, ys, zs};
  // OR of all key fields: any bit above the 21st means a leaf too far from the first point's, or
  // a truncation out of int32 range (NaN, inf or far: 0x80000000, about 2^31 from every base).
  __m128i fields = _mm_setzero_si128();
  __m128d nonfinite = _mm_setzero_pd();  // sum of I - I: NaN once an intensity is inf or NaN
  // Points p and p + 1 (both p when p is the odd last one: stored twice, the second unused).
  const auto pair = [&](std::size_t p, auto load) {
    __m128d v[3];
    __m128i rel[3];
    // Unrolled: rolled (GCC -O2), v and rel went through memory (5 % slower).
#pragma GCC unroll 3
    for (int a = 0; a < 3; ++a) {
      v[a] = load(axes[a] + p);
      const __m128d q = _mm_div_pd(v[a], vleaf);
      const __m128i t = _mm_cvttpd_epi32(q);  // lanes 0, 1
      const __m128d above = _mm_cmpgt_pd(_mm_cvtepi32_pd(t), q);
      const __m128i below = _mm_shuffle_epi32(_mm_castpd_si128(above), _MM_SHUFFLE(3, 3, 2, 0));
      rel[a] = _mm_sub_epi32(_mm_add_epi32(t, below), vbase[a]);
    }
    fields = _mm_or_si128(fields, _mm_or_si128(rel[0], _mm_or_si128(rel[1], rel[2])));
    const __m128d vi = load(is + p);
    nonfinite = _mm_add_pd(nonfinite, _mm_sub_pd(vi, vi));
    const __m128i zero = _mm_setzero_si128();
    const __m128i key =
        _mm_or_si128(_mm_unpacklo_epi32(rel[0], zero),
                     _mm_or_si128(_mm_slli_epi64(_mm_unpacklo_epi32(rel[1], zero), 21),
                                  _mm_slli_epi64(_mm_unpacklo_epi32(rel[2], zero), 42)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(block.key + p), key);
    block.xy[p] = _mm_unpacklo_pd(v[0], v[1]);
    block.zi[p] = _mm_unpacklo_pd(v[2], vi);
    block.xy[p + 1] = _mm_unpackhi_pd(v[0], v[1]);
    block.zi[p + 1] = _mm_unpackhi_pd(v[2], vi);
  };
  std::size_t p = 0;
  for (; p + 2 <= count; p += 2) {
    pair(p, [](const float* v) {
      return _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(v))));
    });
  }
  if (p < count) pair(p, [](const float* v) { return _mm_cvtps_pd(_mm_load1_ps(v)); });
  uint64_t field_bits = 0;  // lanes 0 and 1 of `fields`
  _mm_storel_epi64(reinterpret_cast<__m128i*>(&field_bits), fields);
  if ((field_bits & ~0x001fffff001fffffull) != 0 ||
      _mm_movemask_pd(_mm_cmpeq_pd(nonfinite, _mm_setzero_pd())) != 3) {
    return kNotFast;
  }

  uint64_t previous = ~uint64_t{0};  // no key: keys have 63 bits
  std::size_t r = ~std::size_t{0};
  uint32_t points = 0;
  __m128d xy = _mm_setzero_pd(), zi = _mm_setzero_pd();
  for (std::size_t b = 0; b < count; ++b) {
    const uint64_t starts = block.key[b] != previous;
    previous = block.key[b];
    r += starts;
    const uint64_t same = starts - 1;  // all ones within a run, zero at its first point
    const __m128d keep = _mm_castsi128_pd(_mm_set1_epi64x(static_cast<int64_t>(same)));
    xy = _mm_add_pd(_mm_and_pd(keep, xy), block.xy[b]);  // 0.0 + v at a run's first point
    zi = _mm_add_pd(_mm_and_pd(keep, zi), block.zi[b]);
    points = (points & static_cast<uint32_t>(same)) + 1;
    VoxelLeaf& run = runs[r];
    _mm_store_pd(run.sums, xy);
    _mm_store_pd(run.sums + 2, zi);
    run.ijk[0] = static_cast<int64_t>(previous);
    run.count = points;
  }
  const std::size_t run_count = r + 1;
  constexpr uint64_t kField = (uint64_t{1} << 21) - 1;
  for (std::size_t q = 0; q < run_count; ++q) {  // keys back to leaf coordinates
    const auto key = static_cast<uint64_t>(runs[q].ijk[0]);
    for (int a = 0; a < 3; ++a) {
      runs[q].ijk[a] =
          static_cast<int32_t>(static_cast<uint32_t>((key >> (21 * a)) & kField) + base[a]);
    }
  }
  return run_count;
}
#endif

// The leaves' sums and counts from the runs in leaf order (`keys` sorted, `order` the runs'
// indices), written to leaves[0, returned count): each leaf's runs added in the given order.
// Without a branch per run: every run stores its leaf's running sums, so a leaf's record ends
// with its total.
std::size_t sum_leaves(const VoxelLeaf* runs, const uint64_t* keys, const uint32_t* order,
                       std::size_t run_count, VoxelLeaf* leaves) {
  std::size_t l = ~std::size_t{0};
  uint64_t previous = ~uint64_t{0};  // no key: keys are below the box's cell count
  uint32_t points = 0;
#if defined(__SSE2__)
  __m128d xy = _mm_setzero_pd(), zi = _mm_setzero_pd();
#else
  double sums[4] = {0.0, 0.0, 0.0, 0.0};
#endif
  for (std::size_t o = 0; o < run_count; ++o) {
    if (o + 8 < run_count) __builtin_prefetch(runs + order[o + 8]);
    const VoxelLeaf& run = runs[order[o]];
    const uint64_t starts = keys[o] != previous;
    previous = keys[o];
    l += starts;
    const uint64_t same = starts - 1;  // all ones within a leaf, zero at its first run
#if defined(__SSE2__)
    const __m128d keep = _mm_castsi128_pd(_mm_set1_epi64x(static_cast<int64_t>(same)));
    xy = _mm_add_pd(_mm_and_pd(keep, xy), _mm_load_pd(run.sums));  // 0.0 + v at a first run
    zi = _mm_add_pd(_mm_and_pd(keep, zi), _mm_load_pd(run.sums + 2));
    _mm_store_pd(leaves[l].sums, xy);
    _mm_store_pd(leaves[l].sums + 2, zi);
#else
    // s * 0.0 + v == v exactly (a run's sums are never -0.0), s * 1.0 + v == s + v.
    const double keep = starts ? 0.0 : 1.0;
    for (int a = 0; a < 4; ++a) {
      sums[a] = sums[a] * keep + run.sums[a];
      leaves[l].sums[a] = sums[a];
    }
#endif
    points = (points & static_cast<uint32_t>(same)) + run.count;
    leaves[l].count = points;
  }
  return l + 1;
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

  // 1. The runs of consecutive points in one leaf (scan points mostly share a leaf with their
  // predecessor), block by block, and the bounding box of their leaves.
  std::size_t run_total = 0;
  int64_t lo[3] = {INT64_MAX, INT64_MAX, INT64_MAX};
  int64_t hi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
  const float *xs = in.x.data(), *ys = in.y.data(), *zs = in.z.data(), *is = in.intensity.data();
#if defined(__SSE2__)
  FastBlock fast;  // 10 KiB
#endif
  for (std::size_t begin = 0; begin < n; begin += kVoxelBlock) {
    const std::size_t count = std::min(kVoxelBlock, n - begin);
    // Room for a block's runs (at most one a point); grows during warm-up only.
    if (scratch.runs.size() < run_total + count) scratch.runs.resize(run_total + count);
    VoxelLeaf* const block_runs = scratch.runs.data() + run_total;
    std::size_t run_count = kNotFast;
#if defined(__SSE2__)
    run_count =
        fast_runs(xs + begin, ys + begin, zs + begin, is + begin, count, leaf, fast, block_runs);
#endif
    if (run_count == kNotFast) {
      run_count =
          general_runs(xs + begin, ys + begin, zs + begin, is + begin, count, leaf, block_runs);
    }
    for (std::size_t r = 0; r < run_count; ++r) {
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], block_runs[r].ijk[a]);
        hi[a] = std::max(hi[a], block_runs[r].ijk[a]);
      }
    }
    run_total += run_count;
  }
  if (run_total == 0) return;
  const VoxelLeaf* const runs = scratch.runs.data();

  // 2. The runs sorted by leaf: key i + nx * (j + ny * k) over the bounding box (z-major, as
  // PCL). The sort is stable, so each leaf's runs stay in input order.
  const auto nx = static_cast<uint64_t>(hi[0] - lo[0] + 1);
  const auto ny = static_cast<uint64_t>(hi[1] - lo[1] + 1);
  const auto nz = static_cast<uint64_t>(hi[2] - lo[2] + 1);
  uint64_t nxy = 0, cells = 0;
  if (__builtin_mul_overflow(nx, ny, &nxy) || __builtin_mul_overflow(nxy, nz, &cells)) {
    throw std::invalid_argument(
        "voxelize: the cloud spans more than 2^64 leaves; increase leaf_size_m or crop the cloud");
  }
  scratch.keys.resize(run_total);
  scratch.order.resize(run_total);
  for (std::size_t r = 0; r < run_total; ++r) {
    const int64_t* c = runs[r].ijk;
    const auto li = static_cast<uint64_t>(c[0] - lo[0]);
    const auto lj = static_cast<uint64_t>(c[1] - lo[1]);
    const auto lk = static_cast<uint64_t>(c[2] - lo[2]);
    scratch.keys[r] = li + nx * (lj + ny * lk);
    scratch.order[r] = static_cast<uint32_t>(r);
  }
  radix_sort(scratch.keys, scratch.order, scratch.keys_tmp, scratch.order_tmp,
             static_cast<int>(std::bit_width(cells - 1)));

  // 3. Each leaf's sums: its runs' sums added in input order.
  if (scratch.leaves.size() < run_total) scratch.leaves.resize(run_total);
  const std::size_t leaf_count =
      sum_leaves(runs, scratch.keys.data(), scratch.order.data(), run_total, scratch.leaves.data());
  const VoxelLeaf* const leaves = scratch.leaves.data();

  // 4. The means.
  out.resize(leaf_count);
  for (std::size_t o = 0; o < leaf_count; ++o) {
    const double* sum = leaves[o].sums;
    const auto count = static_cast<double>(leaves[o].count);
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

void VoxelGridScratch::reserve(std::size_t points) {
  grow_and_touch(runs, points);  // at most one run a point
  grow_and_touch(leaves, points);
  grow_and_touch(keys, points);
  grow_and_touch(keys_tmp, points);
  grow_and_touch(order, points);
  grow_and_touch(order_tmp, points);
}

}  // namespace ishot::localizer
