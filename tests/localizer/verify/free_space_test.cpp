#include "localizer/verify/free_space.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

namespace ishot::localizer {
namespace {

// A 20 m x 12 m walled yard with a 3 m high wall all round and a 2 m box inside, sampled every
// 0.1 m: what a sensor in it sees (without occlusion by the box: enough for these checks).
Cloud yard(const Eigen::Vector3f& box_centre) {
  Cloud c;
  for (float z = 0.0f; z <= 3.0f; z += 0.1f) {
    for (float x = -10.0f; x <= 10.0f; x += 0.1f) {
      c.push_back(x, -6.0f, z, 1.0f);
      c.push_back(x, 6.0f, z, 1.0f);
    }
    for (float y = -6.0f; y <= 6.0f; y += 0.1f) {
      c.push_back(-10.0f, y, z, 1.0f);
      c.push_back(10.0f, y, z, 1.0f);
    }
  }
  for (float z = 0.0f; z <= 2.0f; z += 0.1f) {
    for (float t = -1.0f; t <= 1.0f; t += 0.1f) {
      c.push_back(box_centre.x() + t, box_centre.y() - 1.0f, z, 1.0f);
      c.push_back(box_centre.x() - 1.0f, box_centre.y() + t, z, 1.0f);
    }
  }
  return c;
}

TEST(FreeSpaceCheck, TruePoseHasNoViolationAWrongOneMany) {
  const Cloud map = yard({4.0f, 2.0f, 0.0f});
  // The scan: the same yard seen from (-3, -1, 1.5), in its own frame.
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  T_world_base.translation() = Eigen::Vector3d(-3.0, -1.0, 1.5);
  Cloud scan;
  const Eigen::Isometry3f T_base_world = T_world_base.inverse().cast<float>();
  for (std::size_t i = 0; i < map.size(); ++i) {
    const Eigen::Vector3f p = T_base_world * map.point(i);
    scan.push_back(p.x(), p.y(), p.z(), 1.0f);
  }
  FreeSpaceCheck check;
  check.set_scan(scan, Eigen::Vector3f::Zero());
  const FreeSpaceResult truth = check.test(map, T_world_base);
  EXPECT_GT(truth.tested, 1000);
  EXPECT_LT(truth.ratio(), 0.01);
  // 4 m off and turned by 30 deg: the walls stand where the scan saw through.
  Eigen::Isometry3d wrong = T_world_base;
  wrong.translation() += Eigen::Vector3d(4.0, 0.0, 0.0);
  wrong.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_GT(check.test(map, wrong).ratio(), 0.08);  // the localizer's default gate
}

TEST(FreeSpaceCheck, UnseenDirectionsAndFartherPointsAreNoViolation) {
  // The scan sees one wall 5 m ahead only (x = 5, |y| <= 2, 0..2 m up).
  Cloud scan;
  for (float y = -2.0f; y <= 2.0f; y += 0.05f) {
    for (float z = -1.0f; z <= 1.0f; z += 0.05f) scan.push_back(5.0f, y, z, 1.0f);
  }
  FreeSpaceCheck check;
  check.set_scan(scan, Eigen::Vector3f::Zero());
  Cloud map;
  map.push_back(8.0f, 0.0f, 0.0f, 1.0f);  // behind the wall: hidden, not a violation
  map.push_back(0.0f, 6.0f, 0.0f, 1.0f);  // to the left: no return there, not tested
  map.push_back(5.1f, 0.5f, 0.0f, 1.0f);  // on the wall (within the margin)
  FreeSpaceResult r = check.test(map, Eigen::Isometry3d::Identity());
  EXPECT_EQ(r.tested, 2);
  EXPECT_EQ(r.violations, 0);
  map.push_back(2.5f, 0.0f, 0.0f, 1.0f);  // in front of the wall: the scan saw through it
  r = check.test(map, Eigen::Isometry3d::Identity());
  EXPECT_EQ(r.tested, 3);
  EXPECT_EQ(r.violations, 1);
  EXPECT_NEAR(r.ratio(), 1.0 / 3.0, 1e-12);
}

TEST(FreeSpaceCheck, RejectsBadConfig) {
  EXPECT_THROW(FreeSpaceCheck({.bin_deg = 0.0f}), std::invalid_argument);
  EXPECT_THROW(FreeSpaceCheck({.margin_m = -1.0f}), std::invalid_argument);
  EXPECT_THROW(FreeSpaceCheck({.min_range_m = 50.0f}), std::invalid_argument);
  EXPECT_THROW(FreeSpaceCheck({.max_map_points = 0}), std::invalid_argument);
}

}  // namespace
}  // namespace ishot::localizer
