#include "localizer/match/dot_products.hpp"

#include <cstdint>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define ISHOT_MATCH_X86 1
#endif

namespace ishot::localizer {
namespace {

#ifdef ISHOT_MATCH_X86
// Eigen's product wants many rows on both sides and packs (copies) every database tile; with 16
// queries it is load-bound (docs/matcher-bench.md). Here the database rows are read in place:
// a register block of kRows database rows x Q queries keeps kRows x Q accumulators of 8 lanes,
// and each step loads kRows database vectors (L1, reused by every query group) and Q query
// vectors (the whole batch, 86 KB at 16 x 1344, stays in L2). 4 x 3 uses 12 accumulators and 4
// database registers: the 16 ymm registers, the query vector folded into the FMA's operand.
// Every lane sums its dims in order with FMA, then the 8 lanes are added pairwise: the dot of a
// (query, row) pair is the same whichever block computed it. The error bound of match() holds
// for it (any summation order; FMA rounds once per step, fewer roundings than mul + add).
constexpr int kRows = 4;
constexpr int kQueries = 3;

__attribute__((target("avx2,fma"))) inline float horizontal_sum(__m256 v) noexcept {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_movehdup_ps(s));
  return _mm_cvtss_f32(s);
}

// out[c * stride + r] = q_c . d_r for R rows of `d` and Q rows of `q` (both with stride dims).
// The last dims % 8 values are read with a masked load (lanes off the mask are neither read nor
// faulted, so the last row of the database may end anywhere).
template <int R, int Q>
__attribute__((target("avx2,fma"))) void dot_block(const float* d, const float* q, std::size_t dims,
                                                   __m256i tail_mask, float* out,
                                                   std::size_t stride) noexcept {
  const std::size_t main = dims & ~std::size_t{7};
  __m256 acc[R][Q];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 4
    for (int c = 0; c < Q; ++c) acc[r][c] = _mm256_setzero_ps();
  }
  for (std::size_t k = 0; k < main; k += 8) {
    __m256 dv[R];
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) dv[r] = _mm256_loadu_ps(d + static_cast<std::size_t>(r) * dims + k);
#pragma GCC unroll 4
    for (int c = 0; c < Q; ++c) {
      const __m256 qv = _mm256_loadu_ps(q + static_cast<std::size_t>(c) * dims + k);
#pragma GCC unroll 4
      for (int r = 0; r < R; ++r) acc[r][c] = _mm256_fmadd_ps(dv[r], qv, acc[r][c]);
    }
  }
  if (main < dims) {
    __m256 dv[R];
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      dv[r] = _mm256_maskload_ps(d + static_cast<std::size_t>(r) * dims + main, tail_mask);
    }
#pragma GCC unroll 4
    for (int c = 0; c < Q; ++c) {
      const __m256 qv =
          _mm256_maskload_ps(q + static_cast<std::size_t>(c) * dims + main, tail_mask);
#pragma GCC unroll 4
      for (int r = 0; r < R; ++r) acc[r][c] = _mm256_fmadd_ps(dv[r], qv, acc[r][c]);
    }
  }
#pragma GCC unroll 4
  for (int c = 0; c < Q; ++c) {
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      out[static_cast<std::size_t>(c) * stride + static_cast<std::size_t>(r)] =
          horizontal_sum(acc[r][c]);
    }
  }
}

template <int R>
__attribute__((target("avx2,fma"))) void dot_rows(const float* d, const float* q, std::size_t n,
                                                  std::size_t dims, __m256i tail_mask, float* out,
                                                  std::size_t stride) noexcept {
  std::size_t c = 0;
  for (; c + kQueries <= n; c += kQueries) {
    dot_block<R, kQueries>(d, q + c * dims, dims, tail_mask, out + c * stride, stride);
  }
  if (n - c == 2) dot_block<R, 2>(d, q + c * dims, dims, tail_mask, out + c * stride, stride);
  if (n - c == 1) dot_block<R, 1>(d, q + c * dims, dims, tail_mask, out + c * stride, stride);
}

// out[i * stride + j] = q_i . d_j for the n query rows `q` and m database rows `d` (row-major,
// `dims` floats each): database blocks of kRows rows, each against every query group in turn.
__attribute__((target("avx2,fma"))) void dot_products_avx2(const float* q, std::size_t n,
                                                           const float* d, std::size_t m,
                                                           std::size_t dims, float* out,
                                                           std::size_t stride) noexcept {
  alignas(32) int32_t lanes[8];
  for (int l = 0; l < 8; ++l) lanes[l] = static_cast<std::size_t>(l) < dims % 8 ? -1 : 0;
  const __m256i tail_mask = _mm256_load_si256(reinterpret_cast<const __m256i*>(lanes));
  const auto rows = static_cast<std::size_t>(kRows);
  std::size_t j = 0;
  for (; j + rows <= m; j += rows)
    dot_rows<kRows>(d + j * dims, q, n, dims, tail_mask, out + j, stride);
  for (; j < m; ++j) dot_rows<1>(d + j * dims, q, n, dims, tail_mask, out + j, stride);
}
#endif

}  // namespace

#ifdef ISHOT_MATCH_X86
bool dot_kernel_available() noexcept {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

void dot_kernel(const float* q, std::size_t n, const float* d, std::size_t m, std::size_t dims,
                float* out, std::size_t stride) noexcept {
  dot_products_avx2(q, n, d, m, dims, out, stride);
}
#else
bool dot_kernel_available() noexcept { return false; }

void dot_kernel(const float*, std::size_t, const float*, std::size_t, std::size_t, float*,
                std::size_t) noexcept {}
#endif

}  // namespace ishot::localizer
