// The intensity calibration end to end: the simulated tiny calibration drive through the
// real assembly (pipeline/intensity_drive.hpp) and the EM; learned tables against the simulator's
// true per-beam curves; a drive with an encoder gap and a trajectory that does not cover it.
#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "calib/intensity_evaluation.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "pipeline/intensity_drive.hpp"
#include "sim/scenario/scenario.hpp"
#include "tests/pipeline/sim_recording.hpp"

namespace ishot {
namespace {

namespace fs = std::filesystem;

const fs::path& scenario_dir() {
  static const fs::path dir = [] {
    const fs::path d =
        fs::temp_directory_path() / ("ishot_intensity_drive_" + std::to_string(::getpid()));
    sim::ScenarioConfig c = sim::scenario_preset(sim::ScenarioSize::kTiny, 1);
    c.train.scans = c.gator.scans = c.pole.scans = c.occlusion.scans = 0;  // only the drives
    // 20 s rather than tiny's 5 s: on 5 s each beam sees the mid-range raw values (rho 0.35-0.5)
    // only a few dozen times and the tables there disagree across beams (spread not reduced).
    c.calibration_drive_s = 20.0;
    (void)sim::generate_scenario(c, d);
    return d;
  }();
  return dir;
}

double sd(const std::vector<double>& v) {
  double m = 0.0, s = 0.0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size()));
}

// Across-beam spread of one material (reflectivity rho at normal incidence): each beam reads the
// raw value its true curve gives; raw spread in raw/100, calibrated spread through the table.
std::pair<double, double> material_spread(const calib::IntensityLut& learned,
                                          const calib::IntensityLut& truth, double rho) {
  std::vector<double> raw, cal;
  for (std::size_t b = 0; b < truth.beams.size(); ++b) {
    int r = 0;
    while (r < 100 && truth.beams[b][r] < rho) ++r;
    raw.push_back(r / 100.0);
    cal.push_back(learned.beams[b][r]);
  }
  return {sd(raw), sd(cal)};
}

// The drive calibrated once with the default config.
struct DriveRun {
  pipeline::DriveCalibration cal;
  bool progress_monotone = true;
  double last_progress = -1.0;
};
const DriveRun& drive_run() {
  static const DriveRun run = [] {
    const fs::path d = scenario_dir() / "calibration";
    DriveRun r;
    r.cal = pipeline::calibrate_drive(d / "drive.pcap", config::read_mount_yaml(d / "mount.yaml"),
                                      calib::read_tum(d / "trajectory.tum"), {}, [&](double f) {
                                        r.progress_monotone =
                                            r.progress_monotone && f >= r.last_progress;
                                        r.last_progress = f;
                                      });
    return r;
  }();
  return run;
}

TEST(IntensityCalibrationDrive, RecoversTheCurvesAndReducesMaterialSpread) {
  const pipeline::DriveCalibration& cal = drive_run().cal;
  EXPECT_TRUE(drive_run().progress_monotone);
  EXPECT_GT(drive_run().last_progress, 0.5);
  EXPECT_TRUE(cal.assembly.ok()) << cal.assembly.summary();
  EXPECT_TRUE(cal.result.converged);
  EXPECT_TRUE(cal.warnings.empty()) << cal.warnings.front();
  const auto truth = config::read_intensity_lut(scenario_dir() / "truth" / "intensity.yaml");
  const calib::CalibrationError e =
      calib::evaluate_intensity_lut(cal.result.lut, truth, &cal.result.observed);
  std::printf(
      "tiny calibration drive: %llu observations, %zu cells used, %d iterations, "
      "MAE %.4f (observed-weighted)\n",
      static_cast<unsigned long long>(cal.counters.accepted), cal.result.cells_used,
      cal.result.iterations, e.mean_abs_error);
  RecordProperty("mae", std::to_string(e.mean_abs_error));
  EXPECT_LT(e.mean_abs_error, 0.03);
  // The across-beam spread of one material drops at least 3x, at the reflectivities
  // of the site's common ground and wall materials (0.2, 0.35) and a bright one (0.5). (One test
  // with the curves: ctest runs every case in its own process, and the drive is the cost.)
  for (const double rho : {0.2, 0.35, 0.5}) {
    const auto [raw_sd, cal_sd] = material_spread(cal.result.lut, truth, rho);
    std::printf("material rho %.2f: across-beam spread raw %.4f, calibrated %.4f (%.1fx)\n", rho,
                raw_sd, cal_sd, raw_sd / cal_sd);
    EXPECT_GE(raw_sd / cal_sd, 3.0) << "rho " << rho;
  }
}

TEST(IntensityCalibrationDrive, EncoderGapAndShortTrajectoryAreReportedNotGarbage) {
  const fs::path d = scenario_dir() / "calibration";
  const fs::path scratch = scenario_dir() / "broken";
  fs::create_directories(scratch);
  const auto trajectory = calib::read_tum(d / "trajectory.tum");
  const int64_t t0 = trajectory.start_ns();
  // Encoder silent for 0.5 s in the middle.
  const std::size_t dropped =
      test::rewrite_pcap(d / "drive.pcap", scratch / "gap.pcap", [&](const driver::Datagram& g) {
        return g.dst_port == 2370 && g.receive_ns > t0 + 2'000'000'000 &&
               g.receive_ns < t0 + 2'500'000'000;
      });
  ASSERT_GT(dropped, 400u);
  // Poses for the first 3.5 s only.
  std::vector<calib::TimedPose> poses;
  for (const auto& p : trajectory.poses()) {
    if (p.t_ns <= t0 + 3'500'000'000) poses.push_back(p);
  }
  const calib::Trajectory short_trajectory(poses);
  const auto mount = config::read_mount_yaml(d / "mount.yaml");
  const pipeline::DriveCalibration cal =
      pipeline::calibrate_drive(scratch / "gap.pcap", mount, short_trajectory, {});
  bool gap = false, not_covering = false;
  for (const auto& w : cal.warnings) {
    std::printf("warning: %s\n", w.c_str());
    gap = gap || w.find(pipeline::to_string(pipeline::IssueKind::kEncoderGap)) != std::string::npos;
    not_covering =
        not_covering || w.find(pipeline::to_string(pipeline::IssueKind::kTrajectoryNotCovering)) !=
                            std::string::npos;
  }
  EXPECT_TRUE(gap);
  EXPECT_TRUE(not_covering);
  // What remains still calibrates: sane, monotone tables close to the truth.
  const auto truth = config::read_intensity_lut(scenario_dir() / "truth" / "intensity.yaml");
  const auto e = calib::evaluate_intensity_lut(cal.result.lut, truth, &cal.result.observed);
  std::printf("with the gap and the short trajectory: MAE %.4f\n", e.mean_abs_error);
  EXPECT_LT(e.mean_abs_error, 0.05);
  for (const auto& row : cal.result.lut.beams) {
    for (int a = 1; a < 256; ++a) EXPECT_GE(row[a], row[a - 1]);
  }
  // A trajectory that covers none of the recording is a setup error.
  std::vector<calib::TimedPose> late{{trajectory.end_ns() + 3'600'000'000'000, {}},
                                     {trajectory.end_ns() + 3'601'000'000'000, {}}};
  EXPECT_THROW(
      (void)pipeline::calibrate_drive(d / "drive.pcap", mount, calib::Trajectory(late), {}),
      pipeline::AssemblyError);
}

// The CLIs end to end, when the ishot binary is built.
TEST(IntensityCalibrationDrive, CommandsWriteLutHistogramJsonAndPng) {
  const char* bin_dir = std::getenv("ISHOT_BINARY_DIR");
  const fs::path ishot = bin_dir != nullptr ? fs::path(bin_dir) / "tools" / "ishot" : fs::path();
  if (ishot.empty() || !fs::exists(ishot)) GTEST_SKIP() << "ishot binary not built";
  const fs::path d = scenario_dir() / "calibration";
  const fs::path out = scenario_dir() / "cli";
  fs::create_directories(out);
  const std::string cal = ishot.string() + " calibrate-intensity " + (d / "drive.pcap").string() +
                          " --mount " + (d / "mount.yaml").string() + " --trajectory " +
                          (d / "trajectory.tum").string() + " --out " +
                          (out / "intensity.yaml").string() + " --quiet > /dev/null";
  ASSERT_EQ(std::system(cal.c_str()), 0);
  EXPECT_TRUE(fs::exists(out / "intensity.observed.csv"));
  const std::string eval = ishot.string() + " eval-calibration " +
                           (out / "intensity.yaml").string() + " " +
                           (scenario_dir() / "truth" / "intensity.yaml").string() + " --json > " +
                           (out / "eval.json").string();
  ASSERT_EQ(std::system(eval.c_str()), 0);
  std::ifstream in(out / "eval.json");
  const nlohmann::json json = nlohmann::json::parse(in);
  EXPECT_LT(json["mean_abs_error"].get<double>(), 0.1) << json;
  EXPECT_EQ(json["per_beam"].size(), 16u) << json;
  EXPECT_EQ(json["weighted_by"], "observed") << json;
  const std::string plot = ishot.string() + " plot-calibration " +
                           (out / "intensity.yaml").string() + " --truth " +
                           (scenario_dir() / "truth" / "intensity.yaml").string() + " --out " +
                           (out / "beams.png").string() + " > /dev/null";
  ASSERT_EQ(std::system(plot.c_str()), 0);
  std::ifstream png(out / "beams.png", std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
}

}  // namespace
}  // namespace ishot
