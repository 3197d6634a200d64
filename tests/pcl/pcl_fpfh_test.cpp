// Our FPFH vs pcl::FPFHEstimation<PointXYZ, Normal, FPFHSignature33> on a real KITTI scan, given
// the same keypoints (our ISS-BR), the same normals (ours), the same 7 m radius (the paper's; PCL
// takes a few seconds at that radius, well within the budget) and the same search surface.
// FpfhConfig::pcl_compatible reproduces PCL's weighting (1 / squared distance, no SPFH(p) term,
// fpfh.hpp); the only differences left are float rounding in the pair features and the bin of a
// feature within rounding of a bin edge (PCL bins in double after float features, we in float),
// each worth one SPFH count out of ~900. Our default (Rusu 2009 eq. 3) is a different weighting.
#include <gtest/gtest.h>
#include <pcl/console/print.h>
#include <pcl/features/fpfh.h>
#include <pcl/search/kdtree.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "localizer/features/fpfh.hpp"
#include "localizer/features/iss.hpp"
#include "tests/pcl/pcl_compare.hpp"
#include "tests/pcl/pcl_scan.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::pcl_check {
namespace {

using namespace ishot::localizer;

constexpr float kRadiusM = 7.0f;
constexpr float kRangeM = 40.0f;
constexpr double kTolerance = 0.05;  // L2 distance of unit rows

TEST(PclFpfh, AgreesWithPclFpfhEstimationOnKitti) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  PoolHolder holder("pcl-fpfh");
  const PreparedScan scan = prepare_scan(file, kRangeM, holder.pool);
  const NeighborSearch search(scan.voxels);
  Keypoints keypoints;
  detect_iss(scan.voxels, search, scan.normals, IssConfig{}, holder.pool, keypoints);
  ASSERT_GE(keypoints.size(), 80u);

  FpfhConfig pcl_mode;
  pcl_mode.radius_m = kRadiusM;
  pcl_mode.pcl_compatible = true;
  FpfhConfig paper = pcl_mode;
  paper.pcl_compatible = false;
  DescriptorBlock ours_pcl, ours_paper;
  compute_fpfh(scan.voxels, scan.normals, search, keypoints, pcl_mode, holder.pool, ours_pcl);
  compute_fpfh(scan.voxels, scan.normals, search, keypoints, paper, holder.pool, ours_paper);

  const auto surface = to_pcl(scan.voxels);
  pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> estimation;
  estimation.setInputCloud(select(*surface, keypoints));
  estimation.setSearchSurface(surface);
  estimation.setInputNormals(to_pcl(scan.normals));
  estimation.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  estimation.setRadiusSearch(kRadiusM);
  pcl::PointCloud<pcl::FPFHSignature33> theirs;
  const auto start = std::chrono::steady_clock::now();
  estimation.compute(theirs);
  const double pcl_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("PCL FPFH: %zu keypoints at %.0f m in %.2f s\n", keypoints.size(), kRadiusM, pcl_s);
  ASSERT_EQ(theirs.size(), keypoints.size());

  const std::size_t n = keypoints.size();
  std::vector<bool> valid_ours(n), valid_pcl(n);
  for (std::size_t i = 0; i < n; ++i) {
    valid_ours[i] = ours_pcl.status(i) == FeatureStatus::kOk;
    valid_pcl[i] = finite_row(theirs[i].histogram);
  }
  auto pcl_row = [&](std::size_t i) { return std::span<const float>(theirs[i].histogram); };
  const Agreement same = agreement(n, valid_ours, valid_pcl, kTolerance, [&](std::size_t i) {
    return unit_distance(ours_pcl.row(i), pcl_row(i));
  });
  const Agreement tight = agreement(n, valid_ours, valid_pcl, 1e-3, [&](std::size_t i) {
    return unit_distance(ours_pcl.row(i), pcl_row(i));
  });
  const Agreement paper_vs_pcl =
      agreement(n, valid_ours, valid_pcl, kTolerance,
                [&](std::size_t i) { return unit_distance(ours_paper.row(i), pcl_row(i)); });
  // Largest single-bin difference, in percent (each sub-histogram sums to 100).
  double max_bin = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!valid_ours[i] || !valid_pcl[i]) continue;
    for (int d = 0; d < kFpfhDims; ++d) {
      max_bin = std::max(
          max_bin, static_cast<double>(std::abs(ours_pcl.row(i)[d] - theirs[i].histogram[d])));
    }
  }
  report("fpfh_pcl_mode_vs_pcl", same, kTolerance);
  report("fpfh_pcl_mode_vs_pcl_tight", tight, 1e-3);
  report("fpfh_paper_vs_pcl", paper_vs_pcl, kTolerance);
  std::printf("fpfh_pcl_mode_vs_pcl: largest bin difference %.4f (percent of a sub-histogram)\n",
              max_bin);
  RecordProperty("fpfh_max_bin_difference_percent", std::to_string(max_bin));

  EXPECT_EQ(same.only_ours + same.only_pcl, 0u);
  EXPECT_GE(same.compared, n * 95 / 100);
  EXPECT_EQ(same.within, same.compared);
  EXPECT_GE(tight.share(), 0.99);
  EXPECT_LT(max_bin, 0.5);
  // The paper's weighting (1/d and the SPFH(p) term) is measurably another descriptor.
  EXPECT_GT(paper_vs_pcl.mean, 10 * same.mean);
}

}  // namespace
}  // namespace ishot::pcl_check
