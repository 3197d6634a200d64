// Our SHOT vs pcl::SHOTEstimation<PointXYZ, Normal, SHOT352> on a real KITTI scan, given the
// same keypoints (our ISS-BR), the same normals (ours), the same 7 m radius and the same search
// surface (our 0.4 m voxels); and our ISHOT's shape half vs our SHOT on that scan.
// The differences we expect (docs/features-descriptors.md, docs/features-pcl.md):
// - PCL adds the four dimensions' (1 - d) instead of multiplying them; ShotInterpolation::
//   kPclAdditive reproduces that, the paper's product (our default) does not.
// - PCL's cosine interpolation takes its neighbour bin modulo 10 (nr_shape_bins_ = 10 for 11
//   bins, shot.hpp interpolateSingleChannel: `(step_index + 1) % nr_bins`), so a count in
//   cosine bin 9 above its centre (cos in (0.8, 0.9)) sends its neighbour share to bin 0
//   (cos = -1) instead of bin 10. Our PCL mode sends it to bin 10. Adding bins 0 and 10 of every
//   volume on both sides and renormalising removes exactly that difference (the move stays in one
//   volume), so the "folded" comparison must agree to float rounding.
// - LRF signs on near-ties (PCL: projections >= 0 vote +, ties by the 5 median neighbours).
#include <gtest/gtest.h>
#include <pcl/console/print.h>
#include <pcl/features/shot.h>
#include <pcl/search/kdtree.h>

#include <cstdio>
#include <string>
#include <vector>

#include "localizer/features/iss.hpp"
#include "localizer/features/reference_frame.hpp"
#include "localizer/features/shot.hpp"
#include "tests/pcl/pcl_compare.hpp"
#include "tests/pcl/pcl_scan.hpp"
#include "tests/support/shared_data.hpp"

namespace ishot::pcl_check {
namespace {

using namespace ishot::localizer;

constexpr float kRadiusM = 7.0f;
constexpr float kRangeM = 40.0f;
constexpr double kTolerance = 0.05;  // L2 distance of unit rows
constexpr int kBins = 11;
constexpr int kVolumes = 32;

// Bins 0 and 10 of each volume added (see the header comment), as a 32 x 10 vector.
std::vector<float> fold(std::span<const float> row) {
  std::vector<float> out;
  out.reserve(kVolumes * (kBins - 1));
  for (int v = 0; v < kVolumes; ++v) {
    const float* h = row.data() + v * kBins;
    out.push_back(h[0] + h[kBins - 1]);
    for (int k = 1; k < kBins - 1; ++k) out.push_back(h[k]);
  }
  return out;
}

TEST(PclShot, AgreesWithPclShotEstimationOnKitti) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  PoolHolder holder("pcl-shot");
  const PreparedScan scan = prepare_scan(file, kRangeM, holder.pool);
  const NeighborSearch search(scan.voxels);
  Keypoints keypoints;
  detect_iss(scan.voxels, search, scan.normals, IssConfig{}, holder.pool, keypoints);
  std::printf(
      "scan: %zu points within %.0f m, %zu voxels, %zu with a normal, %zu ISS-BR "
      "keypoints\n",
      scan.raw.size(), kRangeM, scan.all_voxels, scan.voxels.size(), keypoints.size());
  ASSERT_GE(keypoints.size(), 80u);

  ShotConfig pcl_mode;
  pcl_mode.radius_m = kRadiusM;
  pcl_mode.interpolation = ShotInterpolation::kPclAdditive;
  ShotConfig paper = pcl_mode;
  paper.interpolation = ShotInterpolation::kQuadrilinear;
  DescriptorBlock ours_pcl, ours_paper;
  compute_shot(scan.voxels, scan.normals, search, keypoints, pcl_mode, holder.pool, ours_pcl);
  compute_shot(scan.voxels, scan.normals, search, keypoints, paper, holder.pool, ours_paper);

  const auto surface = to_pcl(scan.voxels);
  pcl::SHOTEstimation<pcl::PointXYZ, pcl::Normal, pcl::SHOT352> estimation;
  estimation.setInputCloud(select(*surface, keypoints));
  estimation.setSearchSurface(surface);
  estimation.setInputNormals(to_pcl(scan.normals));
  estimation.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  estimation.setRadiusSearch(kRadiusM);
  pcl::PointCloud<pcl::SHOT352> theirs;
  estimation.compute(theirs);
  ASSERT_EQ(theirs.size(), keypoints.size());

  const std::size_t n = keypoints.size();
  std::vector<bool> valid_ours(n), valid_pcl(n);
  for (std::size_t i = 0; i < n; ++i) {
    valid_ours[i] = ours_pcl.status(i) == FeatureStatus::kOk;
    valid_pcl[i] = finite_row(theirs[i].descriptor);
  }
  auto pcl_row = [&](std::size_t i) { return std::span<const float>(theirs[i].descriptor); };

  // The frames: ours (same radius, keypoint's own support) vs the rf PCL stores per row.
  std::size_t same_frame = 0, x_flip = 0, z_flip = 0, other_frame = 0;
  std::vector<bool> frame_agrees(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (!valid_ours[i] || !valid_pcl[i]) continue;
    ReferenceFrame frame;
    ReferenceFrameConfig frame_config;
    frame_config.radius_m = kRadiusM;
    if (compute_reference_frame(search, scan.voxels.point(keypoints[i]), frame_config, frame) !=
        FeatureStatus::kOk) {
      continue;
    }
    const Eigen::Vector3f x(theirs[i].rf[0], theirs[i].rf[1], theirs[i].rf[2]);
    const Eigen::Vector3f z(theirs[i].rf[6], theirs[i].rf[7], theirs[i].rf[8]);
    const float dx = frame.axes.row(0).dot(x), dz = frame.axes.row(2).dot(z);
    if (dx > 0.9999f && dz > 0.9999f) {
      ++same_frame;
      frame_agrees[i] = true;
    } else if (dx < -0.9999f && std::abs(dz) > 0.9999f) {
      ++x_flip;
      z_flip += dz < 0 ? 1 : 0;
    } else if (dz < -0.9999f && dx > 0.9999f) {
      ++z_flip;
    } else {
      ++other_frame;  // the axes themselves differ (near-equal eigenvalues)
    }
  }
  char frames[200];
  std::snprintf(frames, sizeof frames, "%zu same, %zu x flipped, %zu z flipped, %zu different axes",
                same_frame, x_flip, z_flip, other_frame);
  std::printf("LRF ours vs PCL: %s\n", frames);
  RecordProperty("lrf", frames);

  const Agreement raw = agreement(n, valid_ours, valid_pcl, kTolerance, [&](std::size_t i) {
    return unit_distance(ours_pcl.row(i), pcl_row(i));
  });
  const Agreement folded = agreement(n, valid_ours, valid_pcl, 1e-4, [&](std::size_t i) {
    const std::vector<float> a = fold(ours_pcl.row(i)), b = fold(pcl_row(i));
    return unit_distance(a, b);
  });
  const Agreement paper_vs_pcl =
      agreement(n, valid_ours, valid_pcl, kTolerance,
                [&](std::size_t i) { return unit_distance(ours_paper.row(i), pcl_row(i)); });
  std::vector<bool> same_frame_ours(n);
  for (std::size_t i = 0; i < n; ++i) same_frame_ours[i] = valid_ours[i] && frame_agrees[i];
  const Agreement folded_same_frame =
      agreement(n, same_frame_ours, valid_pcl, 1e-4, [&](std::size_t i) {
        const std::vector<float> a = fold(ours_pcl.row(i)), b = fold(pcl_row(i));
        return unit_distance(a, b);
      });
  report("shot_pcl_mode_vs_pcl", raw, kTolerance);
  report("shot_pcl_mode_vs_pcl_folded", folded, 1e-4);
  report("shot_pcl_mode_vs_pcl_folded_same_frame", folded_same_frame, 1e-4);
  report("shot_paper_vs_pcl", paper_vs_pcl, kTolerance);

  // Both sides reject the same keypoints (none on this scan: every keypoint has a full support).
  EXPECT_EQ(raw.only_ours + raw.only_pcl, 0u);
  EXPECT_GE(raw.compared, n * 95 / 100);
  // Where the frames agree, the folded rows are equal to float rounding: the remaining
  // differences are PCL's cosine wrap (folded away) and LRF signs (counted above), nothing else.
  EXPECT_EQ(folded_same_frame.within, folded_same_frame.compared);
  EXPECT_GE(same_frame, n * 90 / 100);
  EXPECT_GE(folded.share(), 0.90);
  // Unfolded, the wrap alone separates the rows: measured 98 % within 0.05, max 0.065 (the
  // wrapped share depends on how many support normals lie 26-37 deg off the frame's z).
  EXPECT_GE(raw.share(), 0.90);
  EXPECT_LT(raw.max, 0.15);
  // The paper's product interpolation is a different histogram (mean distance 0.41 measured):
  // a PCL comparison must use kPclAdditive.
  EXPECT_GT(paper_vs_pcl.mean, 4 * raw.mean);
}

// ISHOT's first 352 values are our SHOT row times sqrt(1 - w^2) (shot.hpp), on the real scan.
TEST(PclShot, IshotShapeHalfIsShotTimesFactorOnKitti) {
  ISHOT_SHARED_FILE(file, "real-scans/kitti00-start/velodyne/000000.bin");
  PoolHolder holder("pcl-shot");
  const PreparedScan scan = prepare_scan(file, kRangeM, holder.pool);
  const NeighborSearch search(scan.voxels);
  Keypoints keypoints;
  detect_iss(scan.voxels, search, scan.normals, IssConfig{}, holder.pool, keypoints);
  ASSERT_GE(keypoints.size(), 80u);
  IshotConfig ishot;
  ishot.intensity_scale = 1.0f;  // KITTI reflectance is in [0, 1]
  DescriptorBlock shot, combined;
  compute_shot(scan.voxels, scan.normals, search, keypoints, ishot.shot, holder.pool, shot);
  compute_ishot(scan.voxels, scan.normals, search, keypoints, ishot, holder.pool, combined);
  ASSERT_EQ(combined.dims(), kIshotDims);
  const float factor = std::sqrt(1.0f - ishot.intensity_weight * ishot.intensity_weight);
  double max_diff = 0;
  std::size_t ok = 0;
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    ASSERT_EQ(shot.status(i), combined.status(i));
    if (shot.status(i) != FeatureStatus::kOk) continue;
    ++ok;
    double intensity2 = 0;
    for (int d = 0; d < kShotDims; ++d) {
      max_diff = std::max(
          max_diff, static_cast<double>(std::abs(combined.row(i)[d] - shot.row(i)[d] * factor)));
    }
    for (int d = kShotDims; d < kIshotDims; ++d) {
      intensity2 += static_cast<double>(combined.row(i)[d]) * combined.row(i)[d];
    }
    EXPECT_NEAR(std::sqrt(intensity2), ishot.intensity_weight, 1e-5);
  }
  std::printf("ISHOT shape half vs SHOT x %.6f: %zu rows, max |difference| %.3g\n", factor, ok,
              max_diff);
  RecordProperty("ishot_shape_max_diff", std::to_string(max_diff));
  EXPECT_GE(ok, keypoints.size() * 95 / 100);
  EXPECT_LE(max_diff, 1e-7);
}

}  // namespace
}  // namespace ishot::pcl_check
