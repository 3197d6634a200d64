// Our detect_iss vs pcl::ISSKeypoint3D<PointXYZ, PointXYZ, Normal> on a real KITTI scan (our
// 0.4 m voxels, our normals), with the parameters of our IssConfig defaults: salient radius
// 2.4 m, non-max radius 1.2 m, gamma 0.975 / 0.975, 5 neighbours, border radius 1.2 m at pi/2.
// Overlap = share of one side's keypoints with a keypoint of the other side within 0.2 m (half a
// voxel: in practice the same voxel).
// PCL's detector is ours with density_radius_m = 0 (plain sum scatter) and min_l3_over_l1 = 0
// (iss.hpp). What still differs (docs/features-pcl.md):
// - Border: PCL excludes every point with a boundary point within border_radius (iss_3d.hpp
//   detectKeypoints, the `borders` pass), i.e. a 1.2 m band along each boundary; we exclude the
//   boundary points themselves. PCL also calls a point with < min_neighbors border neighbours
//   interior, we call it boundary.
// - PCL's scatter and ratios are in double, ours in float: a ratio within rounding of 0.975
//   can flip, and an l3 that flips changes the non-maximum suppression around it.
// - Ties: PCL keeps both points of an exact l3 tie, we keep the lower index.
#include <gtest/gtest.h>
#include <pcl/console/print.h>
#include <pcl/features/boundary.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "localizer/features/iss.hpp"
#include "tests/pcl/pcl_scan.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::pcl_check {
namespace {

using namespace ishot::localizer;

constexpr float kRangeM = 40.0f;
constexpr float kMatchM = 0.2f;

Keypoints pcl_iss(const PreparedScan& scan, const IssConfig& config) {
  pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ, pcl::Normal> detector;
  detector.setInputCloud(to_pcl(scan.voxels));
  detector.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  detector.setSalientRadius(config.salient_radius_m);
  detector.setNonMaxRadius(config.non_max_radius_m);
  detector.setThreshold21(config.gamma_21);
  detector.setThreshold32(config.gamma_32);
  detector.setMinNeighbors(config.min_neighbors);
  detector.setBorderRadius(config.border_radius_m);
  detector.setAngleThreshold(config.border_angle_rad);
  detector.setNormals(to_pcl(scan.normals));
  detector.setNumberOfThreads(1);
  pcl::PointCloud<pcl::PointXYZ> found;
  detector.compute(found);
  const pcl::PointIndicesConstPtr indices = detector.getKeypointsIndices();
  Keypoints out(indices->indices.begin(), indices->indices.end());
  std::sort(out.begin(), out.end());
  return out;
}

// Share of `a` with a point of `b` within kMatchM.
double covered(const Cloud& cloud, const Keypoints& a, const Keypoints& b) {
  if (a.empty()) return 0.0;
  Cloud other;
  for (const uint32_t k : b) other.push_back(cloud.x[k], cloud.y[k], cloud.z[k], 0.0f);
  if (other.empty()) return 0.0;
  const NeighborSearch search(other);
  std::vector<Neighbor> found;
  std::size_t hits = 0;
  for (const uint32_t k : a) hits += search.radius(cloud.point(k), kMatchM, found) > 0 ? 1 : 0;
  return static_cast<double>(hits) / static_cast<double>(a.size());
}

struct Overlap {
  std::size_t ours = 0, pcl = 0;
  double ours_in_pcl = 0, pcl_in_ours = 0;
};

Overlap compare(const char* key, const PreparedScan& scan, const Keypoints& ours,
                const Keypoints& theirs) {
  Overlap o{ours.size(), theirs.size(), covered(scan.voxels, ours, theirs),
            covered(scan.voxels, theirs, ours)};
  char text[240];
  std::snprintf(text, sizeof text,
                "ours %zu, PCL %zu keypoints; ours with a PCL keypoint within %.1f m %.1f %%, "
                "PCL with ours %.1f %%",
                o.ours, o.pcl, kMatchM, 100 * o.ours_in_pcl, 100 * o.pcl_in_ours);
  std::printf("%s: %s\n", key, text);
  ::testing::Test::RecordProperty(key, text);
  return o;
}

TEST(PclIss, PlainIssEqualsPclWithoutBorder) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  PoolHolder holder("pcl-iss");
  const PreparedScan scan = prepare_scan(file, kRangeM, holder.pool);
  const NeighborSearch search(scan.voxels);
  IssConfig config;
  config.density_radius_m = 0.0f;  // PCL's plain scatter sum
  config.min_l3_over_l1 = 0.0f;    // PCL has no flatness floor
  config.border_radius_m = 0.0f;   // no boundary removal on either side
  Keypoints ours;
  detect_iss(scan.voxels, search, scan.normals, config, holder.pool, ours);
  const Keypoints theirs = pcl_iss(scan, config);
  const Overlap o = compare("iss_plain", scan, ours, theirs);
  std::size_t identical = 0;
  for (const uint32_t k : ours) identical += std::binary_search(theirs.begin(), theirs.end(), k);
  std::printf("iss_plain: %zu keypoints are the same voxel index on both sides\n", identical);
  ASSERT_GE(o.ours, 100u);
  // Same algorithm: only float-vs-double flips of a ratio or of an NMS comparison may differ.
  EXPECT_GE(o.ours_in_pcl, 0.97);
  EXPECT_GE(o.pcl_in_ours, 0.97);
}

TEST(PclIss, BorderRemovalDiffersByPclsBand) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  PoolHolder holder("pcl-iss");
  const PreparedScan scan = prepare_scan(file, kRangeM, holder.pool);
  const NeighborSearch search(scan.voxels);
  IssConfig config;  // our defaults: border 1.2 m at pi/2
  config.density_radius_m = 0.0f;
  config.min_l3_over_l1 = 0.0f;
  Keypoints ours;
  detect_iss(scan.voxels, search, scan.normals, config, holder.pool, ours);
  const Keypoints theirs = pcl_iss(scan, config);
  const Overlap o = compare("iss_border", scan, ours, theirs);

  // Our full defaults (Zhong's density weights, the flatness floor) against the same PCL run.
  Keypoints ours_default;
  detect_iss(scan.voxels, search, scan.normals, IssConfig{}, holder.pool, ours_default);
  compare("iss_ours_default_vs_pcl", scan, ours_default, theirs);

  // The explanation, checked: PCL's boundary points (its BoundaryEstimation test, counted only
  // with >= min_neighbors neighbours, as getBoundaryPoints does) and the band within
  // border_radius of them.
  pcl::BoundaryEstimation<pcl::PointXYZ, pcl::Normal, pcl::Boundary> boundary;
  boundary.setInputCloud(to_pcl(scan.voxels));
  boundary.setInputNormals(to_pcl(scan.normals));
  boundary.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  boundary.setRadiusSearch(config.border_radius_m);
  boundary.setAngleThreshold(config.border_angle_rad);
  pcl::PointCloud<pcl::Boundary> flags;
  boundary.compute(flags);
  std::vector<Neighbor> found;
  std::vector<uint8_t> edge(scan.voxels.size(), 0), band(scan.voxels.size(), 0);
  for (std::size_t i = 0; i < scan.voxels.size(); ++i) {
    const std::size_t count = search.radius(scan.voxels.point(i), config.border_radius_m, found);
    edge[i] =
        flags[i].boundary_point != 0 && count >= static_cast<std::size_t>(config.min_neighbors);
  }
  std::size_t edges = 0;
  for (std::size_t i = 0; i < scan.voxels.size(); ++i) {
    edges += edge[i];
    search.radius(scan.voxels.point(i), config.border_radius_m, found);
    for (const Neighbor& nb : found) band[i] = band[i] || edge[nb.index];
  }
  std::size_t pcl_in_band = 0, ours_in_band = 0, ours_outside = 0, ours_outside_in_pcl = 0;
  for (const uint32_t k : theirs) pcl_in_band += band[k];
  for (const uint32_t k : ours) {
    if (band[k]) {
      ++ours_in_band;
    } else {
      ++ours_outside;
      ours_outside_in_pcl += std::binary_search(theirs.begin(), theirs.end(), k);
    }
  }
  // A PCL keypoint that is not ours: was a band point suppressing it in our run?
  std::size_t pcl_only = 0, pcl_only_next_to_band = 0;
  for (const uint32_t k : theirs) {
    if (std::binary_search(ours.begin(), ours.end(), k)) continue;
    ++pcl_only;
    search.radius(scan.voxels.point(k), config.non_max_radius_m, found);
    bool next = false;
    for (const Neighbor& nb : found) next = next || band[nb.index];
    pcl_only_next_to_band += next;
  }
  char text[320];
  std::snprintf(text, sizeof text,
                "%zu boundary points, %zu PCL keypoints in the band; ours: %zu in PCL's band, "
                "%zu outside of which %zu are PCL keypoints; %zu PCL-only keypoints, %zu of "
                "them within the non-max radius of the band",
                edges, pcl_in_band, ours_in_band, ours_outside, ours_outside_in_pcl, pcl_only,
                pcl_only_next_to_band);
  std::printf("iss_border explained: %s\n", text);
  RecordProperty("iss_border_explained", text);

  ASSERT_GE(o.pcl, 20u);
  // PCL's band removes candidates near boundaries that we keep, so PCL's set is the smaller one.
  EXPECT_LT(o.pcl, o.ours);
  EXPECT_EQ(pcl_in_band, 0u);  // our reading of PCL's band is right
  // Outside the band our keypoints are PCL's, except where a PCL-only maximum next to the band
  // displaced one; every PCL-only keypoint has a band point within the non-max radius (a
  // candidate that suppressed it in our run and that PCL's band removed).
  EXPECT_GE(static_cast<double>(ours_outside_in_pcl), 0.8 * static_cast<double>(ours_outside));
  EXPECT_EQ(pcl_only_next_to_band, pcl_only);
}

}  // namespace
}  // namespace ishot::pcl_check
