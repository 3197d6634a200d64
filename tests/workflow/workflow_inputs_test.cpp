// The workflow layer's inputs: one scan to localize from a recording or a cloud file, with its
// errors, and the keypoint spread of a place database.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <string>

#include "calib/trajectory.hpp"
#include "config/mount_yaml.hpp"
#include "localizer/place_db/place_db.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/tiny_map.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/reports.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::workflow::InputError;
using ishot::workflow::ScanSource;

// A KITTI .bin cloud: float32 x y z reflectance per point.
fs::path write_kitti_bin(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path file = dir / "000000.bin";
  const std::array<float, 8> points{1.0f, 2.0f, 3.0f, 0.5f, -4.0f, 5.0f, -6.0f, 0.25f};
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(points.data()), sizeof points);
  return file;
}

void expect_input_error(const ScanSource& s, const ishot::calib::IntensityLut* lut,
                        const std::string& what) {
  try {
    (void)ishot::workflow::read_scan(s, lut);
    ADD_FAILURE() << "no error for " << what;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(ReadScan, ACloudFileIsAScanInItsSensorFrame) {
  ScanSource s;
  s.cloud = write_kitti_bin(ishot::test::temp_dir());
  const ishot::workflow::ScanCloud scan = ishot::workflow::read_scan(s, nullptr);
  ASSERT_EQ(scan.cloud.size(), 2u);
  EXPECT_EQ(scan.cloud.x[1], -4.0f);
  EXPECT_EQ(scan.cloud.z[1], -6.0f);
  EXPECT_EQ(scan.viewpoint, Eigen::Vector3f::Zero());
  EXPECT_TRUE(scan.intensity_calibrated.empty());
  EXPECT_TRUE(scan.report.ok());
}

TEST(ReadScan, BadSourcesAreInputErrorsNamingTheOption) {
  const fs::path cloud = write_kitti_bin(ishot::test::temp_dir());
  expect_input_error({}, nullptr, "give either SCAN or --cloud FILE");
  expect_input_error({"a.pcap", "", cloud, "kitti", "SCAN"}, nullptr, "give either");
  expect_input_error({"missing.pcap", "", "", "kitti", "RECORDING"}, nullptr, "RECORDING");
  expect_input_error({"", "", "missing.bin", "kitti", "SCAN"}, nullptr, "--cloud");
  const ishot::calib::IntensityLut lut;
  expect_input_error({"", "", cloud, "kitti", "SCAN"}, &lut, "not --cloud");
}

TEST(ReadScan, ARecordedScanIsAssembledWithItsMount) {
  if (!fs::exists(ishot::test::ishot_binary())) GTEST_SKIP() << "no ishot binary";
  const ishot::test::TinyMap map = ishot::test::tiny_map();
  ASSERT_TRUE(map.ok()) << map.log;
  ScanSource s;
  s.recording = map.dir / "test" / "gator" / "scan_000.pcap";
  const ishot::workflow::ScanCloud scan = ishot::workflow::read_scan(s, nullptr);
  EXPECT_GT(scan.cloud.size(), 10000u);
  EXPECT_TRUE(scan.report.ok()) << scan.report.summary();
  // The viewpoint is the mount origin in the base frame, above the ground.
  EXPECT_GT(scan.viewpoint.z(), 0.5f);
  s.mount = map.dir / "no-such-mount.yaml";
  expect_input_error(s, nullptr, "no-such-mount.yaml");
}

// The mapping drive's points reach the place cutter once each: as many offered to it as the
// drive assembled (the last chunk of a drive is partly filled; the rest of its arrays are stale).
TEST(CutMapDrive, OffersEveryAssembledPointOnce) {
  if (!fs::exists(ishot::test::ishot_binary())) GTEST_SKIP() << "no ishot binary";
  const ishot::test::TinyMap m = ishot::test::tiny_map();
  ASSERT_TRUE(m.ok()) << m.log;
  const fs::path map = m.dir / "map";
  const ishot::workflow::MapDrive drive = ishot::workflow::cut_map_drive(
      map / "drive.pcap", ishot::config::read_mount_yaml(map / "mount.yaml"),
      ishot::calib::read_tum(map / "trajectory.tum"), nullptr, {});
  EXPECT_GT(drive.points, 100000u);
  EXPECT_EQ(drive.cut_stats.points, drive.points);
  EXPECT_FALSE(drive.places.empty());
}

TEST(KeypointSpread, BoundsTheMeanAndAddsUpToTheDatabase) {
  if (!fs::exists(ishot::test::ishot_binary())) GTEST_SKIP() << "no ishot binary";
  const ishot::test::TinyMap map = ishot::test::tiny_map();
  ASSERT_TRUE(map.ok()) << map.log;
  const ishot::localizer::MappedPlaceDb db(map.db);
  const ishot::workflow::KeypointSpread k = ishot::workflow::keypoint_spread(db.view());
  EXPECT_GT(k.min, 0u);
  EXPECT_LE(static_cast<double>(k.min), k.mean);
  EXPECT_LE(k.mean, static_cast<double>(k.max));
  EXPECT_DOUBLE_EQ(k.mean * static_cast<double>(db.view().place_count()),
                   static_cast<double>(db.view().keypoint_count()));
}

}  // namespace
