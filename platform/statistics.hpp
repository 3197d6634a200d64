#pragma once
// Order statistics of a sample, for reports and benchmarks (not the hot path: each call sorts a
// copy). NaN for an empty sample, so that "no data" cannot pass for a measured zero.
#include <span>

namespace ishot::platform {

// The middle value; for an even count the mean of the two middle values.
[[nodiscard]] double median(std::span<const double> values);

// Nearest rank: the smallest value with at least a share p of the values at or below it, p in
// (0, 1]; p = 1 is the maximum.
[[nodiscard]] double percentile(std::span<const double> values, double p);

}  // namespace ishot::platform
