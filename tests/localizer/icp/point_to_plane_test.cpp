#include "localizer/icp/point_to_plane.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "localizer/features/normals.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"
#include "tests/support/counting_allocator.hpp"

namespace ishot::localizer {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

struct Pools {
  platform::ThreadFactory factory;
  platform::WorkerPool one{factory, {.workers = 1}};
  platform::WorkerPool two{factory, {.workers = 2}};
  platform::WorkerPool three{factory, {.workers = 3}};
};

// A cloud with its exact normals (from the known surfaces).
struct Scene {
  Cloud cloud;
  Normals normals;
  void add(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                    0.0f);
    normals.nx.push_back(static_cast<float>(n.x()));
    normals.ny.push_back(static_cast<float>(n.y()));
    normals.nz.push_back(static_cast<float>(n.z()));
    normals.curvature.push_back(0.0f);
    normals.valid.push_back(1);
  }
  // The rectangle origin + a*u + b*v, a in [0, len_u), b in [0, len_v), on a grid of `step`
  // shifted by `phase` (a fraction of step) so that two samplings do not share points.
  void add_rect(const Eigen::Vector3d& origin, const Eigen::Vector3d& u, double len_u,
                const Eigen::Vector3d& v, double len_v, double step, double phase) {
    const Eigen::Vector3d n = u.cross(v).normalized();
    for (double a = phase * step; a < len_u; a += step) {
      for (double b = phase * step; b < len_v; b += step) add(origin + a * u + b * v, n);
    }
  }
};

// Ground 24 m x 24 m, four 3 m walls around it and three boxes of different sizes (they break the
// room's symmetry), sampled every `step` metres.
Scene make_room(double step, double phase) {
  Scene s;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  s.add_rect({-12, -12, 0}, X, 24, Y, 24, step, phase);  // ground, normal +z
  s.add_rect({-12, -12, 0}, Z, 3, Y, 24, step, phase);   // wall x = -12, normal +x
  s.add_rect({12, -12, 0}, Y, 24, Z, 3, step, phase);    // wall x = +12, normal -x
  s.add_rect({-12, -12, 0}, X, 24, Z, 3, step, phase);   // wall y = -12
  s.add_rect({-12, 12, 0}, Z, 3, X, 24, step, phase);    // wall y = +12
  const auto box = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& size) {
    const Eigen::Vector3d hi = lo + size;
    s.add_rect({lo.x(), lo.y(), hi.z()}, X, size.x(), Y, size.y(), step, phase);  // top
    s.add_rect(lo, Z, size.z(), Y, size.y(), step, phase);                        // x = lo
    s.add_rect({hi.x(), lo.y(), lo.z()}, Y, size.y(), Z, size.z(), step, phase);  // x = hi
    s.add_rect(lo, X, size.x(), Z, size.z(), step, phase);                        // y = lo
    s.add_rect({lo.x(), hi.y(), lo.z()}, Z, size.z(), X, size.x(), step, phase);  // y = hi
  };
  box({-6, -4, 0}, {2, 3, 1.5});
  box({3, 2, 0}, {4, 1.5, 2.5});
  box({-2, 6, 0}, {1.2, 1.2, 1.0});
  return s;
}

Cloud transformed(const Cloud& in, const Eigen::Isometry3d& T) {
  Cloud out;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const Eigen::Vector3d p = T * in.point(i).cast<double>();
    out.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                  in.intensity[i]);
  }
  return out;
}

Eigen::Isometry3d make_pose(const Eigen::Vector3d& t, const Eigen::Vector3d& axis, double angle) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

double translation_error_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}
double rotation_error_rad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

void print(const char* what, const IcpResult& r, const Eigen::Isometry3d& truth) {
  std::printf("%s: error %.2e m %.2e deg, %d iterations, residual %.3e m^2, inliers %.3f\n", what,
              translation_error_m(r.T_target_source, truth),
              rotation_error_rad(r.T_target_source, truth) / kDeg, r.iterations, r.residual_m2,
              r.inlier_ratio);
}

// The room as target; the source is the room resampled (other grid phase) in a frame whose pose
// in the target frame is T_true.
struct RoomCase {
  Scene target = make_room(0.3, 0.25);
  NeighborSearch search{target.cloud};
  Eigen::Isometry3d T_true = make_pose({1.0, -2.0, 0.3}, {0.2, -0.1, 1.0}, 25.0 * kDeg);
  Cloud source = transformed(make_room(0.3, 0.75).cloud, T_true.inverse());

  // A start pose `t_m` / `angle_rad` off the truth, in a fixed oblique direction.
  [[nodiscard]] Eigen::Isometry3d perturbed(double t_m, double angle_rad) const {
    const Eigen::Isometry3d delta =
        make_pose(t_m * Eigen::Vector3d(0.6, -0.7, 0.38).normalized(), {0.3, 0.2, 1.0}, angle_rad);
    return delta * T_true;
  }
};

TEST(PointToPlaneIcp, ConvergesFromHalfMetreFiveDegrees) {
  Pools pools;
  RoomCase room;
  PointToPlaneIcp icp;
  const IcpResult r = icp.align(room.source, room.target.cloud, room.target.normals, room.search,
                                room.perturbed(0.5, 5.0 * kDeg), pools.one);
  print("0.5 m / 5 deg", r, room.T_true);
  EXPECT_EQ(r.status, IcpStatus::kConverged);
  EXPECT_TRUE(r.converged);
  EXPECT_TRUE(r.accepted);
  EXPECT_LT(translation_error_m(r.T_target_source, room.T_true), 0.02);
  EXPECT_LT(rotation_error_rad(r.T_target_source, room.T_true), 0.1 * kDeg);
  EXPECT_EQ(r.degenerate_dofs, 0);
  EXPECT_GT(r.inlier_ratio, 0.95);
  EXPECT_LT(r.residual_m2, 1e-3);  // exact planes; only points near edges see the wrong plane
  EXPECT_LE(r.iterations, 30);
}

TEST(PointToPlaneIcp, ConvergesFromOneAndAHalfMetresTenDegrees) {
  Pools pools;
  RoomCase room;
  PointToPlaneIcp icp;
  const IcpResult r = icp.align(room.source, room.target.cloud, room.target.normals, room.search,
                                room.perturbed(1.5, 10.0 * kDeg), pools.two);
  print("1.5 m / 10 deg", r, room.T_true);
  EXPECT_EQ(r.status, IcpStatus::kConverged);
  EXPECT_LT(translation_error_m(r.T_target_source, room.T_true), 0.02);
  EXPECT_LT(rotation_error_rad(r.T_target_source, room.T_true), 0.1 * kDeg);
  EXPECT_TRUE(r.accepted);
}

// Iterating on every 12th source point (1,000 of ~11,800) lands where iterating on all does,
// and the reported inliers / residual still cover every source point.
TEST(PointToPlaneIcp, SubsampledIterationsReachTheSamePoseAndReportOnAllPoints) {
  Pools pools;
  RoomCase room;
  ASSERT_GT(room.source.size(), 10000u);
  IcpConfig all_points, sparse;
  all_points.max_iteration_points = 0;
  sparse.max_iteration_points = 1000;
  PointToPlaneIcp full(all_points), fast(sparse);
  const Eigen::Isometry3d start = room.perturbed(1.0, 8.0 * kDeg);
  const IcpResult a = full.align(room.source, room.target.cloud, room.target.normals, room.search,
                                 start, pools.two);
  const IcpResult b = fast.align(room.source, room.target.cloud, room.target.normals, room.search,
                                 start, pools.two);
  print("all points", a, room.T_true);
  print("1000 points", b, room.T_true);
  ASSERT_TRUE(a.accepted);
  ASSERT_TRUE(b.accepted);
  EXPECT_LT(translation_error_m(a.T_target_source, b.T_target_source), 0.005);
  EXPECT_LT(rotation_error_rad(a.T_target_source, b.T_target_source), 0.02 * kDeg);
  EXPECT_GT(b.correspondences, room.source.size() * 9 / 10);  // the final evaluation: all points
  EXPECT_NEAR(b.residual_m2, a.residual_m2, 1e-4);
  IcpConfig bad;
  bad.max_iteration_points = -1;
  EXPECT_THROW(PointToPlaneIcp{bad}, std::invalid_argument);
}

TEST(PointToPlaneIcp, ReportedResidualMatchesBruteForceAtTheReturnedPose) {
  Pools pools;
  RoomCase room;
  IcpConfig config;
  PointToPlaneIcp icp(config);
  const IcpResult r = icp.align(room.source, room.target.cloud, room.target.normals, room.search,
                                room.perturbed(0.5, 5.0 * kDeg), pools.two);
  // Plain reference: brute-force nearest neighbour for every source point at the returned pose.
  const Cloud& tgt = room.target.cloud;
  double sum_r2 = 0.0, sum_d2 = 0.0;
  std::size_t inliers = 0;
  const float gate2 = config.max_correspondence_m * config.max_correspondence_m;
  for (std::size_t i = 0; i < room.source.size(); ++i) {
    const Eigen::Vector3d pd = r.T_target_source * room.source.point(i).cast<double>();
    const Eigen::Vector3f p = pd.cast<float>();
    float best = std::numeric_limits<float>::max();
    std::size_t best_j = 0;
    for (std::size_t j = 0; j < tgt.size(); ++j) {
      const float d2 = (tgt.point(j) - p).squaredNorm();
      if (d2 < best) best = d2, best_j = j;
    }
    sum_d2 += best;
    if (best > gate2) continue;
    const double res = room.target.normals.normal(best_j).cast<double>().dot(
        pd - tgt.point(best_j).cast<double>());
    sum_r2 += res * res;
    ++inliers;
  }
  ASSERT_GT(inliers, 0u);
  EXPECT_EQ(r.correspondences, inliers);
  const double n_in = static_cast<double>(inliers);
  const double n_all = static_cast<double>(room.source.size());
  EXPECT_NEAR(r.inlier_ratio, n_in / n_all, 1e-12);
  // The two scene samplings share no point and no exact distance tie, so the same neighbours are
  // found; what differs is only the summation order and float-vs-double details.
  EXPECT_NEAR(r.residual_m2, sum_r2 / n_in, 1e-6 * (sum_r2 / n_in));
  EXPECT_NEAR(r.residual_sum_m2, sum_r2, 1e-6 * sum_r2);
  EXPECT_NEAR(r.fitness_m2, sum_d2 / n_all, 1e-6 * (sum_d2 / n_all));
}

TEST(PointToPlaneIcp, OneToThreeWorkersGiveTheSamePoseBitForBit) {
  Pools pools;
  RoomCase room;
  PointToPlaneIcp icp;
  const Eigen::Isometry3d start = room.perturbed(1.5, 10.0 * kDeg);
  const IcpResult a =
      icp.align(room.source, room.target.cloud, room.target.normals, room.search, start, pools.one);
  const IcpResult b =
      icp.align(room.source, room.target.cloud, room.target.normals, room.search, start, pools.two);
  const IcpResult c = icp.align(room.source, room.target.cloud, room.target.normals, room.search,
                                start, pools.three);
  PointToPlaneIcp fresh;
  const IcpResult d = fresh.align(room.source, room.target.cloud, room.target.normals, room.search,
                                  start, pools.two);
  for (const IcpResult* other : {&b, &c, &d}) {
    EXPECT_EQ(std::memcmp(a.T_target_source.matrix().data(), other->T_target_source.matrix().data(),
                          sizeof(double) * 16),
              0);
    EXPECT_EQ(a.iterations, other->iterations);
    EXPECT_EQ(a.correspondences, other->correspondences);
    EXPECT_EQ(std::memcmp(&a.residual_m2, &other->residual_m2, sizeof(double)), 0);
  }
}

TEST(PointToPlaneIcp, RepeatedAlignAllocatesNothing) {
  Pools pools;
  RoomCase room;
  PointToPlaneIcp icp;
  const Eigen::Isometry3d start = room.perturbed(0.5, 5.0 * kDeg);
  (void)icp.align(room.source, room.target.cloud, room.target.normals, room.search, start,
                  pools.two);  // warm-up: scratch and the per-thread search buffers
  const uint64_t before = g_allocations.load();
  const IcpResult r =
      icp.align(room.source, room.target.cloud, room.target.normals, room.search, start, pools.two);
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_TRUE(r.converged);
}

// A single plane constrains z, roll and pitch only. The aligner must put the source on the plane
// and leave x, y and yaw where the initial pose had them (no drift along the null space).
TEST(PointToPlaneIcp, SinglePlaneMovesOnlyTheConstrainedDirections) {
  Pools pools;
  Scene target;
  target.add_rect({-10, -10, 0}, Eigen::Vector3d::UnitX(), 20, Eigen::Vector3d::UnitY(), 20, 0.3,
                  0.0);
  const NeighborSearch search(target.cloud);
  Scene plane;
  plane.add_rect({-6, -6, 0}, Eigen::Vector3d::UnitX(), 12, Eigen::Vector3d::UnitY(), 12, 0.3, 0.5);
  const Cloud& source = plane.cloud;
  // Start: lifted 0.2 m, tilted 3 deg (constrained), shifted and yawed (unconstrained).
  const Eigen::Isometry3d start = make_pose({0.3, -0.2, 0.2}, {0, 0, 1}, 4.0 * kDeg) *
                                  make_pose({0, 0, 0}, {1, 1, 0}, 3 * kDeg);
  PointToPlaneIcp icp;
  const IcpResult r = icp.align(source, target.cloud, target.normals, search, start, pools.two);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.degenerate_dofs, 3);
  // On the plane: every source point at z ~ 0.
  double max_z = 0.0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    max_z = std::max(max_z, std::abs((r.T_target_source * source.point(i).cast<double>()).z()));
  }
  EXPECT_LT(max_z, 1e-3);
  // In-plane drift of the source centroid (the source origin here) <= 1 cm and heading change
  // <= 0.05 deg: the tilt is corrected by a rotation about the centroid, so it stays in place.
  const Eigen::Vector3d c0 = start.translation(), c1 = r.T_target_source.translation();
  EXPECT_LT((c1 - c0).head<2>().norm(), 0.01);
  const Eigen::Vector3d x0 = start.linear().col(0), x1 = r.T_target_source.linear().col(0);
  const double yaw0 = std::atan2(x0.y(), x0.x()), yaw1 = std::atan2(x1.y(), x1.x());
  EXPECT_LT(std::abs(yaw1 - yaw0), 0.05 * kDeg);
}

// The weakest constraint of the returned pose: high in the room, near 0 in a corridor (ground
// and two parallel walls: nothing fixes the motion along it), and equal to a plain computation
// of the smallest eigenvalue of sum J^T J / N over the inliers (unit weights at r = 0).
TEST(PointToPlaneIcp, WeakestConstraintSeesACorridor) {
  Pools pools;
  RoomCase room;
  PointToPlaneIcp icp;
  const IcpResult in_room = icp.align(room.source, room.target.cloud, room.target.normals,
                                      room.search, room.T_true, pools.one);
  EXPECT_GT(in_room.weakest_constraint, 0.03);
  EXPECT_LE(in_room.weakest_constraint, 1.0 / 3.0 + 1e-9);

  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  const auto corridor = [&](double phase) {
    Scene c;
    c.add_rect({-15, -2, 0}, X, 30, Y, 4, 0.25, phase);  // ground
    c.add_rect({-15, -2, 0}, X, 30, Z, 3, 0.25, phase);  // wall y = -2
    c.add_rect({-15, 2, 0}, Z, 3, X, 30, 0.25, phase);   // wall y = +2
    return c;
  };
  const Scene target = corridor(0.0);
  const NeighborSearch search(target.cloud);
  const Cloud source = corridor(0.5).cloud;
  const IcpResult r = icp.align(source, target.cloud, target.normals, search,
                                Eigen::Isometry3d::Identity(), pools.one);
  EXPECT_LT(r.weakest_constraint, 1e-3);
  EXPECT_LT(r.weakest_constraint, in_room.weakest_constraint / 30.0);

  // Plain reference at the room's returned pose: every inlier (NN within the fine gate, valid
  // normal), J = [((p - c) x n) / L, n], weights 1 for residuals far below the kernel scale.
  const Eigen::Isometry3d T = in_room.T_target_source;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < room.source.size(); ++i)
    centroid += room.source.point(i).cast<double>();
  centroid /= static_cast<double>(room.source.size());
  double r2 = 0.0;
  for (std::size_t i = 0; i < room.source.size(); ++i)
    r2 += (room.source.point(i).cast<double>() - centroid).squaredNorm();
  const double L = std::max(1.0, std::sqrt(r2 / static_cast<double>(room.source.size())));
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  double weights = 0.0;
  const double kernel2 = 0.3 * 0.3;
  const Eigen::Vector3d c = T * centroid;
  for (std::size_t i = 0; i < room.source.size(); ++i) {
    const Eigen::Vector3d p = T * room.source.point(i).cast<double>();
    std::size_t best = 0;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < room.target.cloud.size(); ++j) {
      const double d2 = (room.target.cloud.point(j).cast<double>() - p).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best = j;
      }
    }
    if (best_d2 > 1.0) continue;  // the fine gate, 1 m
    const Eigen::Vector3d n(room.target.normals.nx[best], room.target.normals.ny[best],
                            room.target.normals.nz[best]);
    const double res = n.dot(p - room.target.cloud.point(best).cast<double>());
    const double w = kernel2 * kernel2 / ((kernel2 + res * res) * (kernel2 + res * res));
    Eigen::Matrix<double, 6, 1> J;
    J.head<3>() = (p - c).cross(n) / L;
    J.tail<3>() = n;
    H += w * J * J.transpose();
    weights += w;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(H);
  EXPECT_NEAR(in_room.weakest_constraint, eig.eigenvalues()(0) / weights, 1e-6);
}

// The same with a rough plane: +-2 cm of height noise on both clouds and normals estimated from
// the target (localizer/features/normals.hpp). Noisy normals give the in-plane directions small
// but non-zero curvature in the cost; a plain solve of the 6x6 system would follow that noise
// along x, y and yaw (with degeneracy_ratio = 0 this test fails: the centroid slides by
// decimetres), the projected step does not.
TEST(PointToPlaneIcp, RoughPlaneWithEstimatedNormalsDoesNotDriftInThePlane) {
  Pools pools;
  uint32_t state = 12345u;
  const auto noise_m = [&state] {  // deterministic uniform in [-0.02, 0.02] m
    state = state * 1664525u + 1013904223u;
    return 0.04 * (static_cast<double>(state >> 8) / 16777216.0 - 0.5);
  };
  Scene target;
  target.add_rect({-10, -10, 0}, Eigen::Vector3d::UnitX(), 20, Eigen::Vector3d::UnitY(), 20, 0.3,
                  0.0);
  for (float& z : target.cloud.z) z = static_cast<float>(noise_m());
  const NeighborSearch search(target.cloud);
  Normals normals;
  estimate_normals(target.cloud, search, {0.0f, 0.0f, 10.0f}, {}, pools.two, normals);
  Scene plane;
  plane.add_rect({-6, -6, 0}, Eigen::Vector3d::UnitX(), 12, Eigen::Vector3d::UnitY(), 12, 0.3, 0.5);
  for (float& z : plane.cloud.z) z = static_cast<float>(noise_m());
  const Eigen::Isometry3d start = make_pose({0.3, -0.2, 0.2}, {0, 0, 1}, 4.0 * kDeg) *
                                  make_pose({0, 0, 0}, {1, 1, 0}, 3 * kDeg);
  PointToPlaneIcp icp;
  const IcpResult r = icp.align(plane.cloud, target.cloud, normals, search, start, pools.two);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.degenerate_dofs, 3);
  // On the plane: mean height within 2 mm, tilt (the source z axis) within 0.1 deg.
  double mean_z = 0.0;
  for (std::size_t i = 0; i < plane.cloud.size(); ++i) {
    mean_z += (r.T_target_source * plane.cloud.point(i).cast<double>()).z();
  }
  mean_z /= static_cast<double>(plane.cloud.size());
  EXPECT_LT(std::abs(mean_z), 2e-3);
  EXPECT_LT(std::acos(std::min(1.0, r.T_target_source.linear().col(2).z())), 0.1 * kDeg);
  const Eigen::Vector3d c0 = start.translation(), c1 = r.T_target_source.translation();
  EXPECT_LT((c1 - c0).head<2>().norm(), 0.01);
  const Eigen::Vector3d x0 = start.linear().col(0), x1 = r.T_target_source.linear().col(0);
  EXPECT_LT(std::abs(std::atan2(x1.y(), x1.x()) - std::atan2(x0.y(), x0.x())), 0.05 * kDeg);
}

TEST(PointToPlaneIcp, SourceOutOfRangeIsNotConvergedAndHasNoNaN) {
  Pools pools;
  RoomCase room;
  const Eigen::Isometry3d start = make_pose({200.0, 0.0, 0.0}, {0, 0, 1}, 0.0);
  PointToPlaneIcp icp;
  const IcpResult r =
      icp.align(room.source, room.target.cloud, room.target.normals, room.search, start, pools.two);
  EXPECT_EQ(r.status, IcpStatus::kTooFewCorrespondences);
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(r.correspondences, 0u);
  EXPECT_EQ(r.inlier_ratio, 0.0);
  EXPECT_EQ(r.residual_m2, 0.0);
  EXPECT_TRUE(r.T_target_source.matrix().isApprox(start.matrix()));
  EXPECT_TRUE(std::isfinite(r.fitness_m2));
  EXPECT_GT(r.fitness_m2, 150.0 * 150.0);  // every point ~190 m from the room
}

TEST(PointToPlaneIcp, InvalidTargetNormalsAreSkipped) {
  Pools pools;
  RoomCase room;
  Normals invalid = room.target.normals;
  std::fill(invalid.valid.begin(), invalid.valid.end(), uint8_t{0});
  PointToPlaneIcp icp;
  const IcpResult r = icp.align(room.source, room.target.cloud, invalid, room.search,
                                room.perturbed(0.5, 5.0 * kDeg), pools.one);
  EXPECT_EQ(r.status, IcpStatus::kTooFewCorrespondences);
  EXPECT_EQ(r.correspondences, 0u);
}

TEST(PointToPlaneIcp, EmptyCloudsGiveTooFewCorrespondences) {
  Pools pools;
  RoomCase room;
  PointToPlaneIcp icp;
  const Cloud empty;
  const Normals no_normals;
  const NeighborSearch empty_search(empty);
  const Eigen::Isometry3d start = room.perturbed(0.5, 5.0 * kDeg);
  IcpResult r =
      icp.align(empty, room.target.cloud, room.target.normals, room.search, start, pools.one);
  EXPECT_EQ(r.status, IcpStatus::kTooFewCorrespondences);
  EXPECT_EQ(r.inlier_ratio, 0.0);
  r = icp.align(room.source, empty, no_normals, empty_search, start, pools.one);
  EXPECT_EQ(r.status, IcpStatus::kTooFewCorrespondences);
  EXPECT_TRUE(r.T_target_source.matrix().isApprox(start.matrix()));
}

TEST(PointToPlaneIcp, SetupErrorsThrow) {
  Pools pools;
  RoomCase room;
  PointToPlaneIcp icp;
  const Normals short_normals;
  EXPECT_THROW((void)icp.align(room.source, room.target.cloud, short_normals, room.search,
                               Eigen::Isometry3d::Identity(), pools.one),
               std::invalid_argument);
  const NeighborSearch other(room.source);
  EXPECT_THROW((void)icp.align(room.source, room.target.cloud, room.target.normals, other,
                               Eigen::Isometry3d::Identity(), pools.one),
               std::invalid_argument);
  EXPECT_THROW((void)PointToPlaneIcp({.max_iterations = 0}), std::invalid_argument);
  EXPECT_THROW(
      ((void)PointToPlaneIcp({.initial_correspondence_m = 0.5f, .max_correspondence_m = 1.0f})),
      std::invalid_argument);
  EXPECT_THROW((void)PointToPlaneIcp({.min_correspondences = 3}), std::invalid_argument);
  try {
    PointToPlaneIcp bad({.robust_kernel_m = -1.0f});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("robust_kernel_m"), std::string::npos);
  }
}

}  // namespace
}  // namespace ishot::localizer
