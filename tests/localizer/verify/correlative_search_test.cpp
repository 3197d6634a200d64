#include "localizer/verify/correlative_search.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

namespace ishot::localizer {
namespace {

// A yard in the world frame, sampled every 0.25 m: ground, a long wall along x with a short
// return at its east end, a wall across the west side, three poles. Normals: up for the
// ground, horizontal for the rest.
struct World {
  Cloud points;
  Normals normals;
  void add(float x, float y, float z, float nx, float ny, float nz) {
    points.push_back(x, y, z, 0.0f);
    normals.nx.push_back(nx);
    normals.ny.push_back(ny);
    normals.nz.push_back(nz);
    normals.curvature.push_back(0.0f);
    normals.valid.push_back(1);
  }
};

World make_yard() {
  World w;
  constexpr float kStep = 0.25f;
  for (float x = -30; x <= 30; x += kStep) {
    for (float y = -20; y <= 20; y += 1.0f) w.add(x, y, 0.0f, 0, 0, 1);  // ground, coarser
  }
  for (float z = 0.5f; z <= 3.0f; z += 0.5f) {
    for (float x = -25; x <= 25; x += kStep) w.add(x, 8.0f, z, 0, -1, 0);    // long wall
    for (float y = 8; y >= 2; y -= kStep) w.add(25.0f, y, z, -1, 0, 0);      // its return
    for (float y = -15; y <= 3; y += kStep) w.add(-22.0f, y, z, 1, 0, 0);    // west wall
    for (const Eigen::Vector2f& pole : {Eigen::Vector2f(5, -6), Eigen::Vector2f(-9, -3),
                                       Eigen::Vector2f(14, 1)}) {
      for (int a = 0; a < 8; ++a) {
        const float t = static_cast<float>(a) * std::numbers::pi_v<float> / 4.0f;
        w.add(pole.x() + 0.15f * std::cos(t), pole.y() + 0.15f * std::sin(t), z, std::cos(t),
              std::sin(t), 0);
      }
    }
  }
  return w;
}

// The yard seen from T_world_base: the points within `range_m` of it, in the base frame.
World scan_of(const World& world, const Eigen::Isometry3d& T_world_base, float range_m) {
  World s;
  const Eigen::Isometry3d T_base_world = T_world_base.inverse();
  for (std::size_t i = 0; i < world.points.size(); ++i) {
    const Eigen::Vector3d p = T_base_world * world.points.point(i).cast<double>();
    if (p.head<2>().norm() > range_m) continue;
    const Eigen::Vector3d n =
        T_base_world.linear() *
        Eigen::Vector3d(world.normals.nx[i], world.normals.ny[i], world.normals.nz[i]);
    s.add(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
          static_cast<float>(n.x()), static_cast<float>(n.y()), static_cast<float>(n.z()));
  }
  return s;
}

Eigen::Isometry3d pose(double x, double y, double yaw_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_deg * std::numbers::pi / 180.0, Eigen::Vector3d::UnitZ())
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, 0.0);
  return T;
}

double yaw_error_deg(double a_rad, double b_deg) {
  return std::abs(std::remainder(a_rad * 180.0 / std::numbers::pi - b_deg, 360.0));
}

TEST(CorrelativeSearch, FindsTheYawAndTranslationOfAScanInsideTheWindow) {
  const World yard = make_yard();
  const World scan = scan_of(yard, pose(4.3, -3.1, 137.0), 30.0f);
  CorrelativeSearch search;
  std::vector<SearchPose> out;
  search.run(scan.points, scan.normals, yard.points, yard.normals, {0.0, 0.0}, out);
  ASSERT_FALSE(out.empty());
  ASSERT_LE(out.size(), static_cast<std::size_t>(search.config().hypotheses));
  // The best pose is the true one within half a translation step and half a yaw step (the
  // pose grid's resolution), plus a cell of rasterisation.
  EXPECT_NEAR(out[0].x_m, 4.3, 0.75);
  EXPECT_NEAR(out[0].y_m, -3.1, 0.75);
  EXPECT_LE(yaw_error_deg(out[0].yaw_rad, 137.0), 3.0);
  for (std::size_t i = 1; i < out.size(); ++i) EXPECT_LE(out[i].score, out[i - 1].score);

  std::vector<SearchPose> again;  // same input, same poses: the scratch carries nothing over
  search.run(scan.points, scan.normals, yard.points, yard.normals, {0.0, 0.0}, again);
  ASSERT_EQ(again.size(), out.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(again[i].x_m, out[i].x_m);
    EXPECT_EQ(again[i].y_m, out[i].y_m);
    EXPECT_EQ(again[i].yaw_rad, out[i].yaw_rad);
    EXPECT_EQ(again[i].score, out[i].score);
  }
}

TEST(CorrelativeSearch, HypothesesAreDistinctInYawOrTranslation) {
  const World yard = make_yard();
  const World scan = scan_of(yard, pose(-6.0, 2.0, -40.0), 30.0f);
  CorrelativeSearchConfig config;
  config.hypotheses = 6;
  CorrelativeSearch search(config);
  std::vector<SearchPose> out;
  search.run(scan.points, scan.normals, yard.points, yard.normals, {-3.0, 0.0}, out);
  ASSERT_EQ(out.size(), 6u);
  EXPECT_NEAR(out[0].x_m, -6.0, 0.75);
  EXPECT_NEAR(out[0].y_m, 2.0, 0.75);
  EXPECT_LE(yaw_error_deg(out[0].yaw_rad, -40.0), 3.0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      const double dyaw = yaw_error_deg(out[i].yaw_rad, out[j].yaw_rad * 180.0 / std::numbers::pi);
      const double dxy = std::hypot(out[i].x_m - out[j].x_m, out[i].y_m - out[j].y_m);
      EXPECT_TRUE(dyaw >= config.distinct_yaw_deg - 1e-9 || dxy >= config.distinct_m - 1e-9)
          << i << " vs " << j << ": " << dyaw << " deg, " << dxy << " m";
    }
  }
}

TEST(CorrelativeSearch, TranslationsStayInTheWindow) {
  const World yard = make_yard();
  const World scan = scan_of(yard, pose(4.3, -3.1, 137.0), 30.0f);
  CorrelativeSearchConfig config;
  config.window_m = 2.0f;  // the true pose is 5.3 m from the centre
  config.hypotheses = 8;
  CorrelativeSearch search(config);
  std::vector<SearchPose> out;
  search.run(scan.points, scan.normals, yard.points, yard.normals, {0.0, 0.0}, out);
  ASSERT_FALSE(out.empty());
  for (const SearchPose& p : out) {
    EXPECT_LE(std::abs(p.x_m), 2.0 + 1e-9);
    EXPECT_LE(std::abs(p.y_m), 2.0 + 1e-9);
  }
}

TEST(CorrelativeSearch, NoPoseWithoutVerticalStructure) {
  World ground;
  for (float x = -20; x <= 20; x += 0.5f) {
    for (float y = -20; y <= 20; y += 0.5f) ground.add(x, y, 0.0f, 0, 0.3f, 0.95f);  // a slope
  }
  const World yard = make_yard();
  CorrelativeSearch search;
  std::vector<SearchPose> out{SearchPose{}};
  search.run(ground.points, ground.normals, yard.points, yard.normals, {0.0, 0.0}, out);
  EXPECT_TRUE(out.empty());  // the scan has no structure
  const World scan = scan_of(yard, pose(1.0, 1.0, 10.0), 30.0f);
  search.run(scan.points, scan.normals, ground.points, ground.normals, {0.0, 0.0}, out);
  EXPECT_TRUE(out.empty());  // the place has none
}

TEST(CorrelativeSearch, RejectsBadConfigAndMismatchedNormals) {
  const auto make = [](auto edit) {
    CorrelativeSearchConfig c;
    edit(c);
    return CorrelativeSearch(c);
  };
  EXPECT_THROW(make([](auto& c) { c.cell_m = 0.0f; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.cell_m = NAN; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.window_m = -1.0f; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.window_m = 1000.0f; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.yaw_step_deg = 0.0f; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.max_abs_normal_z = 0.0f; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.max_scan_points = 0; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.min_scan_points = 300; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.hypotheses = 0; }), std::invalid_argument);
  EXPECT_THROW(make([](auto& c) { c.distinct_m = -1.0f; }), std::invalid_argument);

  World yard = make_yard();
  World scan = scan_of(yard, pose(1.0, 1.0, 10.0), 30.0f);
  scan.normals.valid.pop_back();
  CorrelativeSearch search;
  std::vector<SearchPose> out;
  EXPECT_THROW(search.run(scan.points, scan.normals, yard.points, yard.normals, {0.0, 0.0}, out),
               std::invalid_argument);
}

}  // namespace
}  // namespace ishot::localizer

namespace ishot::localizer {
namespace {

// Ground normals tilted by 25 deg (a hand-held or pitched sensor) plus some walls: the rotation
// makes the ground level; a level scan keeps the identity.
TEST(LevelRotation, LevelsATiltedGroundAndLeavesALevelOne) {
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(25.0 * M_PI / 180.0, Eigen::Vector3d(1, 1, 0).normalized())
          .toRotationMatrix();
  const auto add = [](Normals& normals, const Eigen::Vector3d& n) {
    const std::size_t i = normals.size();
    normals.resize(i + 1);
    normals.nx[i] = static_cast<float>(n.x());
    normals.ny[i] = static_cast<float>(n.y());
    normals.nz[i] = static_cast<float>(n.z());
    normals.valid[i] = 1;
  };
  Normals normals;
  for (int i = 0; i < 300; ++i) add(normals, tilt * Eigen::Vector3d::UnitZ());
  for (int i = 0; i < 100; ++i) add(normals, tilt * Eigen::Vector3d::UnitX());  // a wall
  const Eigen::Matrix3d R = level_rotation(normals);
  EXPECT_NEAR((R * tilt * Eigen::Vector3d::UnitZ()).z(), 1.0, 1e-6);
  Normals level;
  for (int i = 0; i < 300; ++i) add(level, Eigen::Vector3d(0.02, 0.0, 1.0).normalized());
  EXPECT_TRUE(level_rotation(level).isIdentity());
  EXPECT_TRUE(level_rotation(Normals{}).isIdentity());
}

}  // namespace
}  // namespace ishot::localizer
