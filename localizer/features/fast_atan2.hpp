#pragma once
// Internal to localizer/features: atan2 to within kFastAtan2ErrorRad of std::atan2 (max 2.03e-4
// measured over 1.6e8 directions, dense in the ratio min/max, and 2e7 random vectors): a minimax
// odd polynomial of degree 7 for atan on [0, 1], unfolded by octant. Callers (FPFH's theta bin,
// ISS's boundary gap test) use it only away from a decision's edge and fall back to std::atan2
// within the error bound of it, so results equal std::atan2's.
#include <algorithm>
#include <cmath>
#include <numbers>

namespace ishot::localizer::detail {

inline constexpr float kFastAtan2ErrorRad = 2.1e-4f;

inline float fast_atan2(float y, float x) noexcept {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float big = std::max(ax, ay), small = std::min(ax, ay);
  if (big == 0.0f) return 0.0f;
  const float a = small / big, s = a * a;
  float r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  if (ay > ax) r = 0.5f * std::numbers::pi_v<float> - r;
  if (x < 0.0f) r = std::numbers::pi_v<float> - r;
  return y < 0.0f ? -r : r;
}

}  // namespace ishot::localizer::detail
