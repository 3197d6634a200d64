#include "localizer/places/path_places.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace ishot::localizer {
namespace {

std::vector<Eigen::Vector3d> straight(int clouds, double step_m) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < clouds; ++i) p.emplace_back(i * step_m, 0.0, 0.0);
  return p;
}

TEST(PathPlaces, CentresEverySpacingWithTheirWindow) {
  const std::vector<Eigen::Vector3d> path = straight(21, 1.0);  // 0..20 m
  const std::vector<PathPlace> places =
      plan_path_places(path, {.spacing_m = 5.0f, .window_m = 2.0f});
  ASSERT_EQ(places.size(), 5u);  // 0, 5, 10, 15, 20 m
  for (std::size_t k = 0; k < places.size(); ++k) {
    EXPECT_EQ(places[k].centre, 5 * k);
    std::vector<std::size_t> expected;
    for (std::size_t i = 0; i < path.size(); ++i) {
      if (std::abs(static_cast<double>(i) - static_cast<double>(5 * k)) <= 2.0)
        expected.push_back(i);
    }
    EXPECT_EQ(places[k].members, expected) << k;
  }
}

TEST(PathPlaces, WindowZeroKeepsOnePlacePerCloud) {
  const std::vector<Eigen::Vector3d> path = straight(4, 3.0);
  const std::vector<PathPlace> places =
      plan_path_places(path, {.spacing_m = 5.0f, .window_m = 0.0f});
  ASSERT_EQ(places.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(places[i].centre, i);
    EXPECT_EQ(places[i].members, std::vector<std::size_t>{i});
  }
}

TEST(PathPlaces, AStopMakesNoDuplicateCentreAndAJumpNoEmptyPlace) {
  std::vector<Eigen::Vector3d> path(5, Eigen::Vector3d::Zero());  // standing still
  path.emplace_back(30.0, 0.0, 0.0);                              // then one 30 m jump
  const std::vector<PathPlace> places =
      plan_path_places(path, {.spacing_m = 5.0f, .window_m = 1.0f});
  ASSERT_EQ(places.size(), 2u);
  EXPECT_EQ(places[0].members.size(), 5u);
  EXPECT_EQ(places[1].centre, 5u);
  EXPECT_EQ(places[1].members, std::vector<std::size_t>{5});
}

TEST(PathPlaces, RejectsBadInput) {
  const std::vector<Eigen::Vector3d> path = straight(3, 1.0);
  EXPECT_THROW((void)plan_path_places(path, {.spacing_m = 0.0f}), std::invalid_argument);
  EXPECT_THROW((void)plan_path_places(path, {.window_m = -1.0f}), std::invalid_argument);
  std::vector<Eigen::Vector3d> bad = path;
  bad[1].x() = NAN;
  EXPECT_THROW((void)plan_path_places(bad, {.window_m = 1.0f}), std::invalid_argument);
  EXPECT_TRUE(plan_path_places({}, {.window_m = 1.0f}).empty());
}

}  // namespace
}  // namespace ishot::localizer
