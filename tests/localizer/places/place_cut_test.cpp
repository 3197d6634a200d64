#include "localizer/places/place_cut.hpp"

#include "localizer/features/voxel_grid.hpp"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <vector>

namespace ishot::localizer {
namespace {

constexpr int64_t kSecond = 1'000'000'000;

// A straight drive along +x at `speed` m/s, poses every 0.1 s, heading along the path.
std::vector<StampedPose> straight_drive(double seconds, double speed) {
  std::vector<StampedPose> poses;
  for (int64_t t = 0; t <= static_cast<int64_t>(seconds * 10); ++t) {
    StampedPose p;
    p.t_ns = t * kSecond / 10;
    p.T_world_base.translation() = Eigen::Vector3d(speed * static_cast<double>(t) / 10.0, 0, 1.5);
    poses.push_back(p);
  }
  return poses;
}

struct Points {
  std::vector<float> x, y, z, raw, cal;
  std::vector<int64_t> t;
  [[nodiscard]] PointChunk chunk(std::size_t begin, std::size_t end) const {
    const auto n = end - begin;
    return {{x.data() + begin, n},   {y.data() + begin, n},   {z.data() + begin, n},
            {raw.data() + begin, n}, {cal.data() + begin, n}, {t.data() + begin, n}};
  }
  void push(float px, float py, float pz, float r, float c, int64_t pt) {
    x.push_back(px), y.push_back(py), z.push_back(pz), raw.push_back(r), cal.push_back(c);
    t.push_back(pt);
  }
};

// Points around the moving vehicle in time order, some beyond the range limit.
Points drive_points(double seconds, double speed, std::size_t count, uint32_t seed) {
  Points pts;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < count; ++i) {
    const double t_s = seconds * static_cast<double>(i) / static_cast<double>(count);
    const double angle = 6.283185307 * u(rng);
    const double range = 50.0 * u(rng);  // beyond 40 m for a fifth of them
    pts.push(static_cast<float>(speed * t_s + range * std::cos(angle)),
             static_cast<float>(range * std::sin(angle)), static_cast<float>(3.0 * u(rng)),
             std::floor(static_cast<float>(255.0 * u(rng))), static_cast<float>(u(rng)),
             static_cast<int64_t>(t_s * 1e9));
  }
  return pts;
}

struct RefVoxel {
  double x = 0, y = 0, z = 0, raw = 0, cal = 0;
  int count = 0;
};

// The plain definition, written independently: every (point, place) pair with the point's time
// in the place's window and within range of the interpolated sensor position.
std::vector<std::map<std::array<int64_t, 3>, RefVoxel>> reference_cut(
    const std::vector<StampedPose>& poses, const std::vector<Place>& places, const Points& pts,
    const PlaceCutConfig& config) {
  std::vector<std::map<std::array<int64_t, 3>, RefVoxel>> out(places.size());
  for (std::size_t i = 0; i < pts.x.size(); ++i) {
    const int64_t t = pts.t[i];
    if (t < poses.front().t_ns || t > poses.back().t_ns) continue;
    std::size_t j = 0;
    while (j + 1 < poses.size() && poses[j + 1].t_ns <= t) ++j;
    Eigen::Vector3d sensor = poses[j].T_world_base.translation();
    if (j + 1 < poses.size()) {
      const double f = static_cast<double>(t - poses[j].t_ns) /
                       static_cast<double>(poses[j + 1].t_ns - poses[j].t_ns);
      sensor = (1 - f) * sensor + f * poses[j + 1].T_world_base.translation();
    }
    const Eigen::Vector3d p(pts.x[i], pts.y[i], pts.z[i]);
    if ((p - sensor).norm() > config.max_range_m) continue;
    const std::array<int64_t, 3> key{
        static_cast<int64_t>(std::floor(p.x() / static_cast<double>(config.leaf_size_m))),
        static_cast<int64_t>(std::floor(p.y() / static_cast<double>(config.leaf_size_m))),
        static_cast<int64_t>(std::floor(p.z() / static_cast<double>(config.leaf_size_m)))};
    for (std::size_t k = 0; k < places.size(); ++k) {
      if (std::abs(t - places[k].center_t_ns) > config.half_window_ns) continue;
      RefVoxel& v = out[k][key];
      v.x += p.x(), v.y += p.y(), v.z += p.z(), v.raw += pts.raw[i], v.cal += pts.cal[i];
      ++v.count;
    }
  }
  return out;
}

std::vector<Place> cut(const std::vector<StampedPose>& poses, const PlaceCutConfig& config,
                       const Points& pts, std::size_t chunk, PlaceCutStats* stats = nullptr) {
  PlaceCutter cutter(poses, config);
  for (std::size_t b = 0; b < pts.x.size(); b += chunk) {
    cutter.add(pts.chunk(b, std::min(pts.x.size(), b + chunk)));
  }
  if (stats != nullptr) *stats = cutter.stats();
  return cutter.finish();
}

TEST(PlaceCut, CentresEverySpacingAlongThePath) {
  // 102 m at 3 m/s: centres at 0, 5, ..., 100 m, i.e. every 5/3 s.
  PlaceCutter cutter(straight_drive(34.0, 3.0), PlaceCutConfig{});
  auto places = cutter.finish();
  ASSERT_EQ(places.size(), 21u);
  for (std::size_t k = 0; k < places.size(); ++k) {
    EXPECT_EQ(places[k].id, k);
    EXPECT_NEAR(places[k].T_world_base.translation().x(), 5.0 * static_cast<double>(k), 1e-9);
    EXPECT_NEAR(static_cast<double>(places[k].center_t_ns) / 1e9,
                5.0 * static_cast<double>(k) / 3.0, 1e-9);
    EXPECT_TRUE(places[k].cloud.empty());
  }
}

TEST(PlaceCut, CentrePoseIsInterpolatedBetweenSparsePoses) {
  // Two poses 10 m apart, turning by 90 degrees: the 5 m centre is halfway, at 45 degrees.
  std::vector<StampedPose> poses(2);
  poses[1].t_ns = 4 * kSecond;
  poses[1].T_world_base.translation() = Eigen::Vector3d(10, 0, 0);
  poses[1].T_world_base.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).matrix();
  PlaceCutter cutter(poses, PlaceCutConfig{});
  const auto places = cutter.finish();
  ASSERT_EQ(places.size(), 3u);
  EXPECT_EQ(places[1].center_t_ns, 2 * kSecond);
  EXPECT_NEAR(places[1].T_world_base.translation().x(), 5.0, 1e-12);
  const Eigen::AngleAxisd aa(places[1].T_world_base.rotation());
  EXPECT_NEAR(aa.angle(), M_PI / 4, 1e-12);
  EXPECT_NEAR(aa.axis().z(), 1.0, 1e-12);
}

TEST(PlaceCut, EqualsThePlainDefinitionForAnyChunking) {
  const double seconds = 20.0, speed = 3.0;
  const auto poses = straight_drive(seconds, speed);
  PlaceCutConfig config;
  config.half_window_ns = 2 * kSecond;  // smaller windows keep the reference quick
  const Points pts = drive_points(seconds, speed, 20000, 1);
  PlaceCutStats stats;
  const auto whole = cut(poses, config, pts, pts.x.size(), &stats);
  const auto ref = reference_cut(poses, whole, pts, config);
  ASSERT_EQ(whole.size(), 13u);  // 60 m / 5 m + 1
  std::size_t members = 0;
  for (std::size_t k = 0; k < whole.size(); ++k) {
    SCOPED_TRACE(k);
    const Place& place = whole[k];
    ASSERT_EQ(place.cloud.size(), ref[k].size());
    ASSERT_EQ(place.intensity_calibrated.size(), ref[k].size());
    std::size_t i = 0;
    for (const auto& [key, v] : ref[k]) {  // std::map order = (ix, iy, iz)
      members += static_cast<std::size_t>(v.count);
      EXPECT_NEAR(place.cloud.x[i], v.x / v.count, 1e-4);
      EXPECT_NEAR(place.cloud.y[i], v.y / v.count, 1e-4);
      EXPECT_NEAR(place.cloud.z[i], v.z / v.count, 1e-4);
      EXPECT_NEAR(place.cloud.intensity[i], v.raw / v.count, 1e-3);
      EXPECT_NEAR(place.intensity_calibrated[i], v.cal / v.count, 1e-6);
      // The centroid lies in its own voxel.
      EXPECT_EQ(std::floor(place.cloud.x[i] / 0.4f), static_cast<float>(key[0]));
      ++i;
    }
  }
  EXPECT_EQ(stats.memberships, members);
  EXPECT_EQ(stats.points, 20000u);
  EXPECT_GT(stats.out_of_range, 3000u);  // ~ (1 - (40/50)^2) of them
  EXPECT_EQ(stats.outside_trajectory + stats.outside_windows + stats.late, 0u);
  // Each point is in ~2 * 2 s / (5 m / 3 m/s) = 2.4 places, never twice in one.
  const double per_point = static_cast<double>(stats.memberships) /
                           static_cast<double>(stats.points - stats.out_of_range);
  EXPECT_GT(per_point, 2.0);
  EXPECT_LT(per_point, 3.0);

  for (const std::size_t chunk : {1ul, 7ul, 999ul}) {
    const auto parts = cut(poses, config, pts, chunk);
    ASSERT_EQ(parts.size(), whole.size());
    for (std::size_t k = 0; k < whole.size(); ++k) {
      EXPECT_EQ(parts[k].cloud.x, whole[k].cloud.x);  // bit for bit
      EXPECT_EQ(parts[k].cloud.intensity, whole[k].cloud.intensity);
      EXPECT_EQ(parts[k].intensity_calibrated, whole[k].intensity_calibrated);
    }
  }
}

TEST(PlaceCut, PlacesKeepTheirVoxelsWhenVoxelisedAgain) {
  // Same world-aligned grid as voxelize(): the feature pipeline's voxelisation of a place is the
  // identity (each centroid lies inside its own leaf).
  const auto poses = straight_drive(10.0, 3.0);
  const Points pts = drive_points(10.0, 3.0, 20000, 4);
  const auto places = cut(poses, PlaceCutConfig{}, pts, 4096);
  for (const Place& place : places) {
    Cloud again;
    voxelize(place.cloud, VoxelGridConfig{}, again);
    EXPECT_EQ(again.size(), place.cloud.size());
  }
}

TEST(PlaceCut, OnePointPerPlaceOnceEvenWhenRepeatedInOneVoxel) {
  const auto poses = straight_drive(10.0, 3.0);  // centres at t = 0, 5/3, ..., 25/3 s
  PlaceCutConfig config;
  config.half_window_ns = 1 * kSecond;
  Points pts;
  // t = 0.9 s lies only in place 0's window ([-1, 1] s) and place 1's ([0.67, 2.67] s).
  pts.push(2.1f, 0.1f, 0.1f, 10.0f, 0.2f, 900'000'000);
  pts.push(2.3f, 0.3f, 0.3f, 20.0f, 0.4f, 900'000'000);  // same 0.4 m voxel
  PlaceCutStats stats;
  const auto places = cut(poses, config, pts, 1, &stats);
  EXPECT_EQ(stats.memberships, 4u);
  for (std::size_t k = 0; k < places.size(); ++k) {
    if (k > 1) {
      EXPECT_TRUE(places[k].cloud.empty());
      continue;
    }
    ASSERT_EQ(places[k].cloud.size(), 1u);
    EXPECT_FLOAT_EQ(places[k].cloud.x[0], 2.2f);
    EXPECT_FLOAT_EQ(places[k].cloud.intensity[0], 15.0f);
    EXPECT_FLOAT_EQ(places[k].intensity_calibrated[0], 0.3f);
  }
}

TEST(PlaceCut, CountsPointsOutsideWindowsTrajectoryAndRange) {
  // Drive 10 m, stop for 60 s, drive on: the stop's middle is in no window.
  std::vector<StampedPose> poses;
  auto at = [&poses](double t_s, double x) {
    StampedPose p;
    p.t_ns = static_cast<int64_t>(t_s * 1e9);
    p.T_world_base.translation() = Eigen::Vector3d(x, 0, 0);
    poses.push_back(p);
  };
  at(0, 0), at(10.0 / 3, 10), at(10.0 / 3 + 60, 10), at(20.0 / 3 + 60, 20);
  PlaceCutter cutter(poses, PlaceCutConfig{});
  ASSERT_EQ(cutter.place_count(), 5u);  // 0, 5, 10 m (start of the stop), 15, 20 m
  Points pts;
  pts.push(10, 1, 0, 1, 0.1f, 30 * kSecond);   // mid-stop: outside every window
  pts.push(10, 1, 0, 1, 0.1f, -kSecond);       // before the trajectory
  pts.push(10, 1, 0, 1, 0.1f, 100 * kSecond);  // after it
  pts.push(60, 0, 0, 1, 0.1f, 3 * kSecond);    // 50 m from the sensor
  pts.push(NAN, 0, 0, 1, 0.1f, 3 * kSecond);   // not finite
  pts.push(1e6f, 0, 0, 1, 0.1f, 3 * kSecond);  // beyond the voxel keys
  pts.push(11, 0, 0, 1, 0.1f, 3 * kSecond);    // kept
  cutter.add(pts.chunk(0, pts.x.size()));
  const PlaceCutStats s = cutter.stats();
  EXPECT_EQ(s.points, 7u);
  EXPECT_EQ(s.outside_windows, 1u);
  EXPECT_EQ(s.outside_trajectory, 2u);
  EXPECT_EQ(s.out_of_range, 1u);
  EXPECT_EQ(s.non_finite, 2u);
  EXPECT_EQ(s.memberships, 3u);  // t = 3 s: the places at 0, 5/3 and 10/3 s (window +-5 s)
}

TEST(PlaceCut, FlushCompactsClosedPlacesAndCountsLatePoints) {
  const double seconds = 20.0, speed = 3.0;
  const auto poses = straight_drive(seconds, speed);
  const PlaceCutConfig config;
  const Points pts = drive_points(seconds, speed, 5000, 2);
  const auto plain = cut(poses, config, pts, 5000);
  PlaceCutter cutter(poses, config);
  for (std::size_t b = 0; b < pts.x.size(); b += 500) {
    cutter.add(pts.chunk(b, b + 500));
    cutter.flush_until(pts.t[b + 499]);  // points come in time order
  }
  const std::size_t before = cutter.stats().memberships;
  cutter.add(pts.chunk(0, 10));  // far in the past now
  EXPECT_EQ(cutter.stats().late, 10u);
  EXPECT_EQ(cutter.stats().memberships, before);
  const auto flushed = cutter.finish();
  ASSERT_EQ(flushed.size(), plain.size());
  for (std::size_t k = 0; k < plain.size(); ++k) {
    EXPECT_EQ(flushed[k].cloud.x, plain[k].cloud.x);
    EXPECT_EQ(flushed[k].cloud.intensity, plain[k].cloud.intensity);
  }
}

TEST(PlaceCut, DefaultsPutAPointInSixPlaces) {
  // 3 m/s, centres every 5/3 s, windows +-5 s: 6 places per point away from the drive's ends.
  const double seconds = 120.0, speed = 3.0;
  const auto poses = straight_drive(seconds, speed);
  const Points pts = drive_points(seconds, speed, 300'000, 5);
  PlaceCutter cutter(poses, PlaceCutConfig{});
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t b = 0; b < pts.x.size(); b += 65536) {
    cutter.add(pts.chunk(b, std::min(pts.x.size(), b + 65536)));
    cutter.flush_until(pts.t[std::min(pts.x.size(), b + 65536) - 1]);
  }
  const auto places = cutter.finish();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const PlaceCutStats& stats = cutter.stats();
  const double per_point = static_cast<double>(stats.memberships) /
                           static_cast<double>(stats.points - stats.out_of_range);
  std::size_t voxels = 0;
  for (const Place& p : places) voxels += p.cloud.size();
  std::printf(
      "3e5 points, %zu places, %.2f places per kept point, %.1f k voxels per place, "
      "%.2f s (%.1f M points/s)\n",
      places.size(), per_point,
      static_cast<double>(voxels) / static_cast<double>(places.size()) / 1e3, s,
      1e-6 * static_cast<double>(stats.points) / s);
  EXPECT_EQ(places.size(), 73u);  // 360 m / 5 m + 1
  EXPECT_GT(per_point, 5.5);      // 6 inside, fewer in the first and last 5 s
  EXPECT_LE(per_point, 6.0);
}

TEST(PlaceCut, SetupErrorsThrowTyped) {
  EXPECT_THROW(PlaceCutter({}, PlaceCutConfig{}), PlaceCutError);
  auto poses = straight_drive(2.0, 3.0);
  poses[5].t_ns = poses[4].t_ns;
  EXPECT_THROW(PlaceCutter(poses, PlaceCutConfig{}), PlaceCutError);
  PlaceCutConfig bad;
  bad.spacing_m = 0.0f;
  EXPECT_THROW(PlaceCutter(straight_drive(2.0, 3.0), bad), PlaceCutError);
  PlaceCutter cutter(straight_drive(2.0, 3.0), PlaceCutConfig{});
  Points pts = drive_points(2.0, 3.0, 10, 3);
  PointChunk chunk = pts.chunk(0, 10);
  chunk.t_ns = chunk.t_ns.first(9);
  EXPECT_THROW(cutter.add(chunk), PlaceCutError);
  // A single pose is one place.
  PlaceCutter single(std::vector<StampedPose>(1), PlaceCutConfig{});
  EXPECT_EQ(single.place_count(), 1u);
}

}  // namespace
}  // namespace ishot::localizer
