// The pictures through the CLI on real KITTI 00 scans: plot-map draws every place and keypoint,
// localize --plot draws the scan at its accepted pose and the vote's top places, and
// eval-localization --plots writes one picture per scan that failed (frame 198, out of a map of
// frames 0 and 94) and none for one that localized (frame 5). Colours are counted in the PNGs.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "report/png.hpp"
#include "tests/support/run_ishot.hpp"
#include "tests/support/shared_data.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::report::Rgb;
using ishot::test::CommandResult;
using ishot::test::run_ishot;

// workflow/pictures.cpp's colours.
constexpr Rgb kPlace{200, 30, 30}, kKeypoint{30, 90, 220}, kEstimate{220, 0, 200},
    kTruth{0, 170, 80}, kTop{240, 140, 0}, kNearest{0, 70, 30};

std::size_t pixels_of(const fs::path& png, Rgb colour) {
  const ishot::report::Image image = ishot::report::read_png(png);
  std::size_t n = 0;
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) n += image.get(x, y) == colour ? 1 : 0;
  }
  return n;
}

class PictureCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ishot::test::temp_dir();
    kitti_ = ishot::test::shared_data_root() / "real-scans/kitti00-start";
  }
  // --clouds/--query-clouds ... of the KITTI folder, prefixed by `prefix`.
  std::string clouds(const std::string& prefix) const {
    return " --" + prefix + "clouds " + (kitti_ / "velodyne").string() + " --" + prefix + "poses " +
           (kitti_ / "poses.txt").string() + " --" + prefix + "frame-ids " +
           (kitti_ / "frame_ids.txt").string() + " --kitti-calib " +
           (kitti_ / "calib.txt").string();
  }
  fs::path dir_, kitti_;
};

TEST_F(PictureCli, MapAndLocalizePictures) {
  ISHOT_SHARED_FILE(ids, "real-scans/kitti00-start/frame_ids.txt");
  const fs::path db = dir_ / "map.ishotdb";
  ASSERT_EQ(run_ishot("build-map" + clouds("") + " --only 0,94,198 --out " + db.string()).exit_code,
            0);
  const fs::path map_png = dir_ / "map.png";
  CommandResult r = run_ishot("plot-map " + db.string() + " --out " + map_png.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_GT(pixels_of(map_png, kPlace), 3u * 40u) << "three place rings";
  EXPECT_GT(pixels_of(map_png, kKeypoint), 800u) << "hundreds of keypoints, 3x3 px each";

  const fs::path scan_png = dir_ / "scan.png";
  r = run_ishot("localize --db " + db.string() + " --cloud " +
                (kitti_ / "velodyne/000095.bin").string() + " --time-budget-ms 0 --plot " +
                scan_png.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_GT(pixels_of(scan_png, kEstimate), 5000u) << "the scan at its accepted pose";
  EXPECT_GT(pixels_of(scan_png, kTop), 200u) << "the vote's top places";
  EXPECT_LT(pixels_of(scan_png, kTruth), 400u) << "no truth given: only its legend swatch";

  r = run_ishot("plot-map " + (dir_ / "none.ishotdb").string() + " --out " + map_png.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("does not exist"), std::string::npos) << r.out;
}

TEST_F(PictureCli, EvalPlotsOnlyTheScansThatFailed) {
  ISHOT_SHARED_FILE(ids, "real-scans/kitti00-start/frame_ids.txt");
  const fs::path db = dir_ / "two.ishotdb";
  ASSERT_EQ(run_ishot("build-map" + clouds("") + " --only 0,94 --out " + db.string()).exit_code, 0);
  const fs::path out = dir_ / "eval";
  const CommandResult r =
      run_ishot("eval-localization --db " + db.string() + clouds("query-") +
                " --query-only 5,198 --time-budget-ms 0 --plots --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_FALSE(fs::exists(out / "plots/ishot-voting_velodyne_scan_005.png"));
  const fs::path failed = out / "plots/ishot-voting_velodyne_scan_198.png";
  ASSERT_TRUE(fs::exists(failed)) << r.out;
  EXPECT_GT(pixels_of(failed, kTruth), 5000u) << "the scan at its true pose";
  EXPECT_LT(pixels_of(failed, kEstimate), 400u) << "no accepted pose: only its legend swatch";
  EXPECT_GT(pixels_of(failed, kNearest), 100u) << "the ring on the place nearest the truth";
}

}  // namespace
