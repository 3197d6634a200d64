#include "localizer/features/fast_atan2.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

namespace ishot::localizer::detail {
namespace {

// Largest |approximation - atan2 in double| over random vectors of every octant, with very flat
// and very steep ones (ratio min/max near 0) as often as ordinary ones.
template <class Atan2>
double max_error(Atan2 atan2_f, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-10.0f, 10.0f);
  double worst = 0.0;
  for (int i = 0; i < 2000000; ++i) {
    float y = u(rng);
    const float x = u(rng);
    if (i % 2 == 0) y *= 1e-4f;
    if (i % 3 == 0) y = -y;
    const double exact = std::atan2(static_cast<double>(y), static_cast<double>(x));
    worst = std::max(worst, std::fabs(static_cast<double>(atan2_f(y, x)) - exact));
    const double swapped = std::atan2(static_cast<double>(x), static_cast<double>(y));
    worst = std::max(worst, std::fabs(static_cast<double>(atan2_f(x, y)) - swapped));
  }
  return worst;
}

TEST(PreciseAtan2, IsWithinItsBoundOfTheExactAngleAndNearTheLibrary) {
  const double ours = max_error(precise_atan2, 1);
  const double library = max_error([](float y, float x) { return std::atan2(y, x); }, 1);
  RecordProperty("max_error_rad", std::to_string(ours));
  EXPECT_LT(ours, kPreciseAtan2ErrorRad);
  EXPECT_LT(ours, 2.0 * library) << "glibc's atan2f: " << library;
}

TEST(PreciseAtan2, AxesDiagonalsAndZero) {
  constexpr float kPi = std::numbers::pi_v<float>;
  const float tol = kPreciseAtan2ErrorRad;
  EXPECT_EQ(precise_atan2(0.0f, 1.0f), 0.0f);
  EXPECT_EQ(precise_atan2(0.0f, 0.0f), 0.0f);
  EXPECT_NEAR(precise_atan2(1.0f, 0.0f), kPi / 2, tol);
  EXPECT_NEAR(precise_atan2(-1.0f, 0.0f), -kPi / 2, tol);
  EXPECT_NEAR(precise_atan2(0.0f, -1.0f), kPi, tol);
  EXPECT_NEAR(precise_atan2(1.0f, 1.0f), kPi / 4, tol);
  EXPECT_NEAR(precise_atan2(-2.0f, -2.0f), -3 * kPi / 4, tol);
  EXPECT_NEAR(precise_atan2(3.0f, -3.0f), 3 * kPi / 4, tol);
  EXPECT_NEAR(precise_atan2(1e-30f, 1.0f), 1e-30f, 1e-36f);  // P(0) = 1 - 6.7e-7
}

TEST(FastAtan2, IsWithinItsBound) { EXPECT_LT(max_error(fast_atan2, 2), kFastAtan2ErrorRad); }

}  // namespace
}  // namespace ishot::localizer::detail
