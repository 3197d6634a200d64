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

// atan2 from an approximation `atan_unit` of atan on [0, 1], unfolded by octant.
template <class AtanUnit>
inline float atan2_by_octant(float y, float x, AtanUnit atan_unit) noexcept {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float big = std::max(ax, ay), small = std::min(ax, ay);
  if (big == 0.0f) return 0.0f;
  float r = atan_unit(small / big);
  if (ay > ax) r = 0.5f * std::numbers::pi_v<float> - r;
  if (x < 0.0f) r = std::numbers::pi_v<float> - r;
  return y < 0.0f ? -r : r;
}

inline float fast_atan2(float y, float x) noexcept {
  return atan2_by_octant(y, x, [](float a) {
    const float s = a * a;
    return ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  });
}

// atan2 to float precision (within kPreciseAtan2ErrorRad of the exact angle; glibc's atan2f
// is within about 1 ulp, 2.4e-7 rad near pi), for SHOT's spatial interpolation, whose weights
// use the angle itself: atan(a) = a P(a^2) on [0, 1] with P of degree 7, fitted here to the
// exact atan (weighted least squares towards minimax: 3.8e-8 rad in exact arithmetic, the rest
// is float rounding). A third of the cost of the library call, which was a third of SHOT's time.
inline constexpr float kPreciseAtan2ErrorRad = 4.0e-7f;

inline float precise_atan2(float y, float x) noexcept {
  return atan2_by_octant(y, x, [](float a) {
    const float s = a * a;
    float p = -0.00405419f;
    p = p * s + 0.0218615586f;
    p = p * s - 0.0559102578f;
    p = p * s + 0.0964204239f;
    p = p * s - 0.13908568f;
    p = p * s + 0.199465533f;
    p = p * s - 0.333298597f;
    p = p * s + 0.999999335f;
    return a * p;
  });
}

}  // namespace ishot::localizer::detail
