#include "localizer/features/reference_frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "tests/support/feature_scenes.hpp"

namespace ishot::localizer {
namespace {

using namespace ishot::test;

// Quadruplets (x, +-y, +-z) and (+-x, +-y, z) have a diagonal covariance about the origin (their
// off-diagonal terms cancel in pairs and the weights R - d are equal inside a quadruplet), so the
// eigenvectors are the coordinate axes. Set A (x > 0, long) makes x the largest axis and votes +x;
// set B (z > 0) makes the sign of z and stays shorter in z than in y.
Cloud axis_aligned_set(float x_sign, float z_sign) {
  Cloud c;
  c.push_back(0, 0, 0, 0);  // the keypoint
  for (const float x : {2.0f, 3.0f, 4.0f, 5.0f}) {
    for (const float sy : {-1.0f, 1.0f}) {
      for (const float sz : {-1.0f, 1.0f}) c.push_back(x_sign * x, sy * 0.5f, sz * 0.3f, 0);
    }
  }
  for (const float z : {0.6f, 0.9f}) {
    for (const float sx : {-1.0f, 1.0f}) {
      for (const float sy : {-1.0f, 1.0f}) c.push_back(sx * 0.7f, sy * 0.9f, z_sign * z, 0);
    }
  }
  return c;
}

void expect_axes(const ReferenceFrame& frame, const Eigen::Matrix3f& expected_rows, float tol) {
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR((frame.axes.row(r) - expected_rows.row(r)).norm(), 0.0f, tol) << "axis " << r;
  }
}

TEST(ReferenceFrame, AnalyticAxesAndSigns) {
  const ReferenceFrameConfig config;
  for (const float x_sign : {1.0f, -1.0f}) {
    for (const float z_sign : {1.0f, -1.0f}) {
      const Cloud cloud = axis_aligned_set(x_sign, z_sign);
      const NeighborSearch search(cloud);
      ReferenceFrame frame;
      ASSERT_EQ(compute_reference_frame(search, {0, 0, 0}, config, frame), FeatureStatus::kOk);
      const Eigen::Vector3f x = Eigen::Vector3f::UnitX() * x_sign;
      const Eigen::Vector3f z = Eigen::Vector3f::UnitZ() * z_sign;
      Eigen::Matrix3f expected;
      expected.row(0) = x.transpose();
      expected.row(1) = z.cross(x).transpose();
      expected.row(2) = z.transpose();
      expect_axes(frame, expected, 1e-5f);
      // Eigenvalues: sum (R - d) x^2 / sum (R - d) per axis, computed here directly.
      double wsum = 0, lx = 0, ly = 0, lz = 0;
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3d p = cloud.point(i).cast<double>();
        const double w = 7.0 - p.norm();
        wsum += w;
        lx += w * p.x() * p.x();
        ly += w * p.y() * p.y();
        lz += w * p.z() * p.z();
      }
      EXPECT_NEAR(frame.eigenvalues[0], lx / wsum, 1e-5);
      EXPECT_NEAR(frame.eigenvalues[1], ly / wsum, 1e-5);
      EXPECT_NEAR(frame.eigenvalues[2], lz / wsum, 1e-5);
      EXPECT_NEAR(frame.axes.determinant(), 1.0f, 1e-5f);
    }
  }
}

TEST(ReferenceFrame, RotatesWithTheCloud) {
  const ReferenceFrameConfig config;
  const Cloud base = axis_aligned_set(1.0f, -1.0f);
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const Eigen::Isometry3f T = random_pose(seed, 20.0f);
    const Cloud cloud = transformed(base, T);
    const NeighborSearch search(cloud);
    ReferenceFrame frame;
    ASSERT_EQ(compute_reference_frame(search, T.translation(), config, frame), FeatureStatus::kOk);
    // Expected rows: the analytic axes (x = +X, z = -Z, y = z cross x) rotated by T.
    const Eigen::Matrix3f R = T.linear();
    Eigen::Matrix3f expected;
    expected.row(0) = (R * Eigen::Vector3f::UnitX()).transpose();
    expected.row(2) = (R * -Eigen::Vector3f::UnitZ()).transpose();
    expected.row(1) = expected.row(2).cross(expected.row(0));
    expect_axes(frame, expected, 1e-4f);
  }
}

TEST(ReferenceFrame, CountTieIsBrokenByTheWeightedSum) {
  // Four points on each side of x (the long axis), the negative ones farther out: the counts tie,
  // and the weighted sum of projections, sum (R - d) x, is negative (35.5 - 41.5 for y = z = 0).
  Cloud c;
  c.push_back(0, 0, 0, 0);
  const float xs[8] = {1.0f, 1.5f, 2.0f, 2.5f, -4.0f, -4.5f, -5.0f, -5.5f};
  const float ys[8] = {0.3f, -0.4f, 0.5f, -0.3f, 0.4f, -0.5f, 0.3f, -0.4f};
  const float zs[8] = {0.1f, -0.12f, -0.08f, 0.11f, 0.09f, -0.1f, 0.12f, -0.09f};
  for (int i = 0; i < 8; ++i) c.push_back(xs[i], ys[i], zs[i], 0);
  for (const float sign : {1.0f, -1.0f}) {
    Cloud mirrored = c;
    for (float& x : mirrored.x) x *= sign;
    const NeighborSearch search(mirrored);
    ReferenceFrame frame;
    ASSERT_EQ(compute_reference_frame(search, {0, 0, 0}, {}, frame), FeatureStatus::kOk);
    int plus = 0, minus = 0;
    for (std::size_t i = 1; i < mirrored.size(); ++i) {
      const float p = frame.axes.row(0).dot(mirrored.point(i));
      plus += p > 0 ? 1 : 0;
      minus += p < 0 ? 1 : 0;
    }
    EXPECT_EQ(plus, minus);  // the tie really happens
    EXPECT_LT(frame.axes(0, 0) * sign, -0.98f);
  }
}

TEST(ReferenceFrame, DegenerateNeighbourhoods) {
  const ReferenceFrameConfig config;
  ReferenceFrame frame;
  {  // too few points
    Cloud c;
    for (int i = 0; i < 4; ++i)
      c.push_back(static_cast<float>(i), 0.1f * static_cast<float>(i * i), 0, 0);
    const NeighborSearch s(c);
    EXPECT_EQ(compute_reference_frame(s, {0, 0, 0}, config, frame),
              FeatureStatus::kTooFewNeighbors);
  }
  {  // empty cloud
    const Cloud c;
    const NeighborSearch s(c);
    EXPECT_EQ(compute_reference_frame(s, {0, 0, 0}, config, frame),
              FeatureStatus::kTooFewNeighbors);
  }
  {  // a perfect line: l2 = l3 = 0, z could turn about x
    Cloud c;
    for (int i = -10; i <= 10; ++i)
      c.push_back(0.3f * static_cast<float>(i) + (i > 0 ? 0.1f : 0.0f), 0, 0, 0);
    const NeighborSearch s(c);
    EXPECT_EQ(compute_reference_frame(s, {0, 0, 0}, config, frame),
              FeatureStatus::kDegenerateFrame);
  }
  {  // isotropic: cube corners and axis points, l1 = l2 = l3
    Cloud c;
    c.push_back(0, 0, 0, 0);
    for (const float sx : {-1.0f, 1.0f}) {
      for (const float sy : {-1.0f, 1.0f}) {
        for (const float sz : {-1.0f, 1.0f}) c.push_back(sx, sy, sz, 0);
      }
    }
    const NeighborSearch s(c);
    EXPECT_EQ(compute_reference_frame(s, {0, 0, 0}, config, frame),
              FeatureStatus::kDegenerateFrame);
  }
  {  // planar square grid: l1 = l2, x could turn about z
    Cloud c;
    for (int i = -5; i <= 5; ++i) {
      for (int j = -5; j <= 5; ++j)
        c.push_back(0.4f * static_cast<float>(i), 0.4f * static_cast<float>(j), 0, 0);
    }
    const NeighborSearch s(c);
    EXPECT_EQ(compute_reference_frame(s, {0, 0, 0}, config, frame),
              FeatureStatus::kDegenerateFrame);
  }
  {  // all points on the keypoint
    Cloud c;
    for (int i = 0; i < 8; ++i) c.push_back(1, 2, 3, 0);
    const NeighborSearch s(c);
    EXPECT_EQ(compute_reference_frame(s, {1, 2, 3}, config, frame),
              FeatureStatus::kDegenerateFrame);
  }
}

TEST(ReferenceFrame, StatusOnlyWritesFrameWhenOk) {
  Cloud c;
  for (int i = 0; i < 3; ++i) c.push_back(static_cast<float>(i), 0, 0, 0);
  const NeighborSearch s(c);
  ReferenceFrame frame;
  frame.eigenvalues = {7, 8, 9};
  EXPECT_NE(compute_reference_frame(s, {0, 0, 0}, {}, frame), FeatureStatus::kOk);
  EXPECT_EQ(frame.eigenvalues, Eigen::Vector3f(7, 8, 9));
}

}  // namespace
}  // namespace ishot::localizer
