// The pipeline's counts are declared once and copied by PipelineCountsOf::map: every count must
// arrive in its own field, none dropped or swapped.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <numeric>
#include <type_traits>
#include <vector>

#include "runtime/pipeline.hpp"

namespace {

using ishot::runtime::PipelineCounts;
using ishot::runtime::PipelineCountsOf;

// The counts are all one type, so the struct is that many numbers back to back.
constexpr std::size_t kCounts = sizeof(PipelineCounts) / sizeof(uint64_t);
static_assert(sizeof(PipelineCountsOf<uint8_t>) == kCounts, "a count of another type");
static_assert(std::is_trivially_copyable_v<PipelineCounts>);

TEST(PipelineCounts, MapCarriesEveryCountToItsOwnField) {
  std::vector<uint64_t> values(kCounts);
  std::iota(values.begin(), values.end(), uint64_t{101});  // each count different
  PipelineCounts in;
  std::memcpy(static_cast<void*>(&in), values.data(), sizeof in);  // trivially copyable
  const PipelineCounts out = in.map([](uint64_t v) { return v; });
  EXPECT_EQ(std::memcmp(&in, &out, sizeof in), 0);
  // Through another type and back: f is applied to each count once.
  const PipelineCountsOf<double> half =
      in.map([](uint64_t v) { return 0.5 * static_cast<double>(v); });
  EXPECT_EQ(half.datagrams, 50.5);
  EXPECT_EQ(half.localized_after_warmup, 0.5 * static_cast<double>(100 + kCounts));
  EXPECT_EQ(in.results_dropped, 100 + kCounts - 1);
}

}  // namespace
