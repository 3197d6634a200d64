#pragma once
// Dot products of a few query rows with many rows read in place: the small-batch kernel of the
// matcher (AVX2 + FMA, chosen at run time), shared with the verification's correspondence
// search. Every lane sums its dims in order with FMA, then the 8 lanes are added pairwise, so
// the dot of a (query, row) pair is the same whichever block computed it; no term sees more
// than dims / 8 + 3 roundings (the matcher's error bound, docs/matcher-bench.md).
#include <cstddef>

namespace ishot::localizer {

// The CPU has AVX2 and FMA (checked once); without them dot_kernel must not be called.
[[nodiscard]] bool dot_kernel_available() noexcept;

// out[i * stride + j] = q_i . d_j for the n query rows `q` and m rows `d` (row-major, `dims`
// floats each). Allocates nothing.
void dot_kernel(const float* q, std::size_t n, const float* d, std::size_t m, std::size_t dims,
                float* out, std::size_t stride) noexcept;

}  // namespace ishot::localizer
