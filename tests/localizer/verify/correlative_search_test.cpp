#include "localizer/verify/correlative_search.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

#include "platform/worker_pool.hpp"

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
    for (float x = -25; x <= 25; x += kStep) w.add(x, 8.0f, z, 0, -1, 0);  // long wall
    for (float y = 8; y >= 2; y -= kStep) w.add(25.0f, y, z, -1, 0, 0);    // its return
    for (float y = -15; y <= 3; y += kStep) w.add(-22.0f, y, z, 1, 0, 0);  // west wall
    for (const Eigen::Vector2f& pole :
         {Eigen::Vector2f(5, -6), Eigen::Vector2f(-9, -3), Eigen::Vector2f(14, 1)}) {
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

// The search written plainly (every yaw, every translation, every point, 32-bit sums, one
// thread): what the vectorised, multi-worker search must give bit for bit.
std::vector<SearchPose> plain_search(const CorrelativeSearchConfig& c, const World& scan,
                                     const World& place, const Eigen::Vector2d& centre) {
  const auto structure = [&](const Normals& n, std::size_t i) {
    return n.valid[i] != 0 && std::abs(n.nz[i]) < c.max_abs_normal_z;
  };
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    if (structure(scan.normals, i)) used.push_back(i);
  }
  std::vector<SearchPose> out;
  if (used.size() < static_cast<std::size_t>(c.min_scan_points)) return out;
  const std::size_t every = (used.size() + c.max_scan_points - 1) / c.max_scan_points;
  std::vector<Eigen::Vector2f> pts;
  double range = 0.0;
  for (std::size_t k = 0; k < used.size(); k += every) {
    pts.emplace_back(scan.points.x[used[k]], scan.points.y[used[k]]);
    range = std::max(range, static_cast<double>(pts.back().norm()));
  }
  const int K = static_cast<int>(std::floor(c.window_m / c.cell_m));
  const double half = c.window_m + range + 2.0 * c.cell_m;
  const int n = static_cast<int>(std::ceil(2.0 * half / c.cell_m)) + 1;
  const double ox = centre.x() - half, oy = centre.y() - half;
  std::vector<int> occupied(static_cast<std::size_t>(n) * n, 0), grid(occupied.size(), 0);
  for (std::size_t i = 0; i < place.points.size(); ++i) {
    if (!structure(place.normals, i)) continue;
    const double gx = std::floor((place.points.x[i] - ox) / c.cell_m);
    const double gy = std::floor((place.points.y[i] - oy) / c.cell_m);
    if (gx >= 0 && gy >= 0 && gx < n && gy < n)
      occupied[static_cast<int>(gy) * n + static_cast<int>(gx)] = 1;
  }
  for (int y = 1; y + 1 < n; ++y) {
    for (int x = 1; x + 1 < n; ++x) {
      int near = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) near |= occupied[(y + dy) * n + x + dx];
      }
      grid[y * n + x] = occupied[y * n + x] != 0 ? 2 : near;
    }
  }
  struct Best {
    uint32_t score;
    int yaw, kx, ky;
  };
  std::vector<Best> best;
  const int w = 2 * K + 1;
  const int yaws = static_cast<int>(std::ceil(360.0 / c.yaw_step_deg - 1e-9));
  const double step = c.yaw_step_deg * std::numbers::pi / 180.0;
  const int clear = static_cast<int>(std::ceil(c.distinct_m / c.cell_m));
  for (int k = 0; k < yaws; ++k) {
    std::vector<uint32_t> score(static_cast<std::size_t>(w) * w, 0);
    for (const Eigen::Vector2f& p : pts) {
      const double u = std::cos(k * step) * p.x() - std::sin(k * step) * p.y() + centre.x() - ox;
      const double v = std::sin(k * step) * p.x() + std::cos(k * step) * p.y() + centre.y() - oy;
      const int cx = static_cast<int>(std::floor(u / c.cell_m));
      const int cy = static_cast<int>(std::floor(v / c.cell_m));
      for (int ky = -K; ky <= K; ++ky) {
        for (int kx = -K; kx <= K; ++kx)
          score[(ky + K) * w + kx + K] += grid[(cy + ky) * n + cx + kx];
      }
    }
    for (int h = 0; h < c.hypotheses; ++h) {
      const auto top = std::max_element(score.begin(), score.end());
      if (*top == 0) break;
      const int at = static_cast<int>(top - score.begin());
      best.push_back({*top, k, at % w - K, at / w - K});
      for (int y = std::max(0, at / w - clear); y <= std::min(w - 1, at / w + clear); ++y) {
        for (int x = std::max(0, at % w - clear); x <= std::min(w - 1, at % w + clear); ++x) {
          score[y * w + x] = 0;
        }
      }
    }
  }
  std::stable_sort(best.begin(), best.end(),
                   [](const Best& a, const Best& b) { return a.score > b.score; });
  for (const Best& b : best) {
    if (out.size() >= static_cast<std::size_t>(c.hypotheses)) break;
    const SearchPose p{centre.x() + b.kx * static_cast<double>(c.cell_m),
                       centre.y() + b.ky * static_cast<double>(c.cell_m), b.yaw * step, b.score};
    bool distinct = true;
    for (const SearchPose& q : out) {
      const double dyaw = std::abs(std::remainder(p.yaw_rad - q.yaw_rad, 2 * std::numbers::pi));
      distinct = distinct && (dyaw >= c.distinct_yaw_deg * std::numbers::pi / 180.0 ||
                              std::hypot(p.x_m - q.x_m, p.y_m - q.y_m) >= c.distinct_m);
    }
    if (distinct) out.push_back(p);
  }
  return out;
}

// Scans from several poses, window sizes (1 to 13 vectors of translations a row) and worker
// counts: the poses equal the plain search's exactly.
TEST(CorrelativeSearch, EqualsThePlainSearchForAnyWindowAndWorkers) {
  const World yard = make_yard();
  platform::ThreadFactory factory;
  platform::WorkerPool two(factory, {.workers = 2});
  platform::WorkerPool three(factory, {.workers = 3});
  struct Case {
    double x, y, yaw_deg;
    float window_m, cell_m;
    int hypotheses;
  };
  const Case cases[] = {{4.3, -3.1, 137.0, 12.0f, 0.5f, 4}, {-6.0, 2.0, -40.0, 3.0f, 0.5f, 6},
                        {0.5, 0.2, 5.0, 0.0f, 0.5f, 2},     {10.0, -8.0, 250.0, 25.0f, 0.25f, 4},
                        {-12.0, 5.0, 80.0, 50.0f, 0.5f, 3}, {2.0, 1.0, 300.0, 7.5f, 0.5f, 8}};
  for (const Case& t : cases) {
    CorrelativeSearchConfig config;
    config.window_m = t.window_m;
    config.cell_m = t.cell_m;
    config.hypotheses = t.hypotheses;
    const World scan = scan_of(yard, pose(t.x, t.y, t.yaw_deg), 30.0f);
    const std::vector<SearchPose> expected = plain_search(config, scan, yard, {1.0, -0.5});
    ASSERT_FALSE(expected.empty());
    CorrelativeSearch search(config);
    for (platform::WorkerPool* pool : {static_cast<platform::WorkerPool*>(nullptr), &two, &three}) {
      std::vector<SearchPose> out;
      search.run(scan.points, scan.normals, yard.points, yard.normals, {1.0, -0.5}, out, pool);
      ASSERT_EQ(out.size(), expected.size()) << "window " << t.window_m;
      for (std::size_t i = 0; i < out.size(); ++i) {
        EXPECT_EQ(out[i].x_m, expected[i].x_m) << "window " << t.window_m << " pose " << i;
        EXPECT_EQ(out[i].y_m, expected[i].y_m) << "window " << t.window_m << " pose " << i;
        EXPECT_EQ(out[i].yaw_rad, expected[i].yaw_rad) << "window " << t.window_m << " pose " << i;
        EXPECT_EQ(out[i].score, expected[i].score) << "window " << t.window_m << " pose " << i;
      }
    }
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
  EXPECT_THROW(make([](auto& c) { c.max_scan_points = 40000; }), std::invalid_argument);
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
