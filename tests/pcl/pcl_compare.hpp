#pragma once
// Row-by-row agreement of two descriptor sets (ours vs PCL) for the cross-checks: each pair of
// rows is scaled to unit L2 norm and their L2 distance taken; rows either side marks invalid
// (our status != kOk, PCL's NaN row) are counted apart, not compared.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

namespace ishot::pcl_check {

struct Agreement {
  std::size_t compared = 0;   // rows valid on both sides
  std::size_t within = 0;     // of those, distance < tolerance
  std::size_t only_ours = 0;  // valid for us only (PCL NaN)
  std::size_t only_pcl = 0;   // valid for PCL only
  std::size_t neither = 0;
  double mean = 0, max = 0;  // distance over the compared rows
  double median = 0;
  [[nodiscard]] double share() const {
    return compared == 0 ? 0.0 : static_cast<double>(within) / static_cast<double>(compared);
  }
};

inline bool finite_row(std::span<const float> row) {
  return std::all_of(row.begin(), row.end(), [](float v) { return std::isfinite(v); });
}

// L2 distance between a and b after scaling each to unit norm (a zero row stays zero).
inline double unit_distance(std::span<const float> a, std::span<const float> b) {
  double na = 0, nb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    na += static_cast<double>(a[i]) * a[i];
    nb += static_cast<double>(b[i]) * b[i];
  }
  na = na > 0 ? 1.0 / std::sqrt(na) : 0.0;
  nb = nb > 0 ? 1.0 / std::sqrt(nb) : 0.0;
  double d2 = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = a[i] * na - b[i] * nb;
    d2 += d * d;
  }
  return std::sqrt(d2);
}

// `distance(i)` < 0 marks a row pair that is not compared; `valid_ours`, `valid_pcl` per row.
template <class Distance>
Agreement agreement(std::size_t rows, const std::vector<bool>& valid_ours,
                    const std::vector<bool>& valid_pcl, double tolerance, Distance&& distance) {
  Agreement a;
  std::vector<double> d;
  for (std::size_t i = 0; i < rows; ++i) {
    if (valid_ours[i] && valid_pcl[i]) {
      const double v = distance(i);
      d.push_back(v);
      a.within += v < tolerance ? 1 : 0;
      a.mean += v;
      a.max = std::max(a.max, v);
    } else if (valid_ours[i]) {
      ++a.only_ours;
    } else if (valid_pcl[i]) {
      ++a.only_pcl;
    } else {
      ++a.neither;
    }
  }
  a.compared = d.size();
  if (!d.empty()) {
    a.mean /= static_cast<double>(d.size());
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    a.median = d[d.size() / 2];
  }
  return a;
}

inline std::string describe(const Agreement& a, double tolerance) {
  char text[320];
  std::snprintf(text, sizeof text,
                "%zu/%zu rows within %.3g (%.1f %%), distance mean %.3g median %.3g max %.3g; "
                "invalid: ours only %zu, PCL only %zu, both %zu",
                a.within, a.compared, tolerance, 100.0 * a.share(), a.mean, a.median, a.max,
                a.only_pcl, a.only_ours, a.neither);
  return text;
}

// Prints "key: <describe(a, tolerance)>" and records it as the test's property `key` (the XML
// report keeps it).
inline void report(const char* key, const Agreement& a, double tolerance) {
  const std::string text = describe(a, tolerance);
  std::printf("%s: %s\n", key, text.c_str());
  ::testing::Test::RecordProperty(key, text);
}

}  // namespace ishot::pcl_check
