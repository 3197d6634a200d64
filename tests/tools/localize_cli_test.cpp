// The localization commands end to end as a user runs them, on the tiny simulated scenario:
// simulate -> calibrate-intensity -> build-map (ISHOT-C) -> fit-model -> localize one gator scan
// (--json: success near the ground truth) -> eval-localization (--json schema, the measured
// success of every pipeline, scans.csv and the profile.png header). Bad input exits with code 2 and
// a message naming the problem.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/run_ishot.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::test::CommandResult;
using ishot::test::ishot_binary;
using ishot::test::run_ishot;

// Width and height from a PNG's signature and leading IHDR chunk (8-bit RGB, as report/png writes),
// or {-1, -1} when the file is not such a PNG. tests/tools links no PNG decoder.
std::array<long, 2> png_size(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::array<unsigned char, 26> b{};
  in.read(reinterpret_cast<char*>(b.data()), b.size());
  constexpr std::array<unsigned char, 16> kHead{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n',
                                                0,    0,   0,   13,  'I',  'H',  'D',  'R'};
  if (!in || !std::equal(kHead.begin(), kHead.end(), b.begin()) || b[24] != 8 || b[25] != 2) {
    return {-1, -1};
  }
  const auto be32 = [&](std::size_t at) {
    return static_cast<long>(b[at]) << 24 | static_cast<long>(b[at + 1]) << 16 |
           static_cast<long>(b[at + 2]) << 8 | static_cast<long>(b[at + 3]);
  };
  return {be32(16), be32(20)};
}

class LocalizeCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::exists(ishot_binary())) return;
    dir_ = new fs::path(ishot::test::temp_dir());
    log_ = new std::string;
    const fs::path t = *dir_ / "tiny";
    const auto step = [&](const std::string& args) {
      const CommandResult r = run_ishot(args);
      *log_ += "$ ishot " + args + "\n" + r.out;
      return r.exit_code == 0;
    };
    ok_ = step("simulate --scenario tiny --seed 3 --out " + t.string()) &&
          step("calibrate-intensity " + (t / "calibration/drive.pcap").string() + " --mount " +
               (t / "calibration/mount.yaml").string() + " --trajectory " +
               (t / "calibration/trajectory.tum").string() + " --quiet --out " +
               (*dir_ / "intensity.yaml").string()) &&
          step("build-map --recording " + (t / "map").string() + " --intensity " +
               (*dir_ / "intensity.yaml").string() + " --threads 2 --out " +
               (*dir_ / "map.ishotdb").string()) &&
          step("fit-model --db " + (*dir_ / "map.ishotdb").string() + " --scans " +
               (t / "train").string() + " --intensity " + (*dir_ / "intensity.yaml").string() +
               " --threads 2 --out " + (*dir_ / "model.yaml").string());
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete log_;
  }
  void SetUp() override {
    if (!fs::exists(ishot_binary())) GTEST_SKIP() << "no ishot binary at " << ishot_binary();
    ASSERT_TRUE(ok_) << *log_;
  }
  static std::string common() {
    return "--db " + (*dir_ / "map.ishotdb").string() + " --model " +
           (*dir_ / "model.yaml").string() + " --intensity " + (*dir_ / "intensity.yaml").string() +
           " --threads 2 --time-budget-ms 0";  // unbounded: sanitizer builds are slow
  }
  static fs::path* dir_;
  static std::string* log_;
  static bool ok_;
};
fs::path* LocalizeCli::dir_ = nullptr;
std::string* LocalizeCli::log_ = nullptr;
bool LocalizeCli::ok_ = false;

TEST_F(LocalizeCli, BuildMapFitModelAndLocalizeAGatorScanNearTheGroundTruth) {
  EXPECT_NE(log_->find("build-map: place"), std::string::npos) << *log_;  // progress bar
  EXPECT_GT(fs::file_size(*dir_ / "map.ishotdb"), 10000u);
  std::ifstream model(*dir_ / "model.yaml");
  std::stringstream text;
  text << model.rdbuf();
  EXPECT_NE(text.str().find("ishot-voting-model"), std::string::npos) << text.str();

  // The tiny gator scan has few ISS-BR keypoints; with the localizer's grouping tolerance it
  // localizes (measured 1.5 cm from the truth on seed 3; with a tighter tolerance it was "not
  // verified", exit code 1). So this asserts success and a pose within 0.1 m.
  const fs::path gator = *dir_ / "tiny/test/gator";
  const CommandResult r =
      run_ishot("localize " + common() + " --json " + (gator / "scan_000.pcap").string());
  std::printf("%s", r.out.c_str());
  ASSERT_EQ(r.exit_code, 0) << r.out << *log_;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>()) << r.out;
  EXPECT_EQ(j["status"], "localized") << r.out;
  const std::vector<double> pose = j["pose"].get<std::vector<double>>();
  ASSERT_EQ(pose.size(), 7u) << r.out;
  // Ground truth of the gator scan: scan, x, y, z, then the quaternion.
  std::ifstream gt(gator / "ground_truth.csv");
  std::string header, row;
  std::getline(gt, header);
  std::getline(gt, row);
  double v[8];
  std::replace(row.begin(), row.end(), ',', ' ');
  std::istringstream f(row);
  for (double& x : v) f >> x;
  ASSERT_TRUE(f) << row;
  EXPECT_LT(std::hypot(pose[0] - v[1], pose[1] - v[2], pose[2] - v[3]), 0.1) << r.out;
  EXPECT_GE(j["probability"].get<double>(), 0.0);
  EXPECT_LE(j["probability"].get<double>(), 1.0);
  EXPECT_GT(j["keypoints"].get<int>(), 0);
  for (const char* stage : {"prepare", "describe", "match", "vote", "verify", "icp", "total"}) {
    EXPECT_GE(j["time_ms"][stage].get<double>(), 0.0) << stage;
  }
  // Determinism through the CLI: the same seed prints the same pose.
  const CommandResult again =
      run_ishot("localize " + common() + " --json " + (gator / "scan_000.pcap").string());
  EXPECT_EQ(nlohmann::json::parse(again.out)["pose"].get<std::vector<double>>(), pose);
}

TEST_F(LocalizeCli, EvalLocalizationJsonSchema) {
  const fs::path t = *dir_ / "tiny/test";
  const CommandResult r =
      run_ishot("eval-localization " + common() + " --scans " + (t / "gator").string() + " " +
                (t / "pole").string() + " " + (t / "occlusion").string() + " --json --out " +
                (*dir_ / "results").string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // stdout; the progress lines on stderr are merged into r.out before it.
  const std::size_t at = r.out.find("{\"pipelines\":");
  ASSERT_NE(at, std::string::npos) << r.out;
  const nlohmann::json json = nlohmann::json::parse(r.out.substr(at));
  std::printf("%s\n", json.dump(1).c_str());
  const nlohmann::json& voting = json["pipelines"]["ishot-voting"];
  for (const char* set : {"gator", "pole", "occlusion", "overall"}) {
    ASSERT_TRUE(voting.contains(set)) << set;
    for (const char* key : {"success_rate", "mean_s", "median_s", "p90_s", "p99_s", "max_s",
                            "budget_exhausted", "median_translation_error_m",
                            "median_rotation_error_deg", "wrong_poses", "scans", "coverage"}) {
      EXPECT_TRUE(voting[set].contains(key)) << set << " " << key;
    }
  }
  EXPECT_EQ(json["time_budget_ms"], 0.0);
  EXPECT_EQ(voting["overall"]["scans"], 3);
  // Measured on tiny seed 3: all three localized (median 1.3 cm), none at a wrong pose.
  EXPECT_EQ(voting["overall"]["success_rate"].get<double>(), 1.0) << json;
  EXPECT_EQ(voting["overall"]["wrong_poses"], 0) << json;
  EXPECT_LT(voting["overall"]["median_translation_error_m"].get<double>(), 0.1) << json;
  EXPECT_TRUE(fs::exists(*dir_ / "results/scans.csv"));
  // The Fig. 8 profile: 900 px wide (BarChartConfig's default), 150 + 48 px per bar, four bars
  // (gator, pole, occlusion, overall).
  EXPECT_EQ(png_size(*dir_ / "results/profile.png"), (std::array<long, 2>{900, 150 + 48 * 4}));

  // The diagnostic: the places nearest the ground truth verified instead of the voter's. The
  // pole scan verifies against its own place, so it succeeds at least as often as with voting.
  const CommandResult nearest =
      run_ishot("eval-localization " + common() + " --verify-nearest --scans " +
                (t / "pole").string() + " --json --out " + (*dir_ / "nearest").string());
  ASSERT_EQ(nearest.exit_code, 0) << nearest.out;
  const std::size_t n_at = nearest.out.find("{\"pipelines\":");
  ASSERT_NE(n_at, std::string::npos) << nearest.out;
  const nlohmann::json n = nlohmann::json::parse(nearest.out.substr(n_at));
  EXPECT_GE(n["pipelines"]["verify-nearest"]["pole"]["success_rate"].get<double>(),
            voting["pole"]["success_rate"].get<double>())
      << nearest.out;
}

// The paper's Table III in one run: every pipeline on the same scans, one JSON key each in the
// order given, each baseline's per-scan table and profile beside the main one's.
TEST_F(LocalizeCli, EvalLocalizationRunsEveryPipelineOnTheSameScans) {
  const fs::path t = *dir_ / "tiny/test";
  const fs::path out = *dir_ / "four";
  const CommandResult r = run_ishot(
      "eval-localization " + common() + " --scans " + (t / "gator").string() + " " +
      (t / "occlusion").string() +
      " --pipelines ishot-voting,shot-global,gestalt-voting,delight --json --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::size_t at = r.out.find("{\"pipelines\":");
  ASSERT_NE(at, std::string::npos) << r.out;
  // Ordered: the pipelines and the sets in the order given.
  const nlohmann::ordered_json json = nlohmann::ordered_json::parse(r.out.substr(at));
  std::vector<std::string> names;
  for (const auto& [name, block] : json["pipelines"].items()) {
    names.push_back(name);
    // Each pipeline's block has both sets, in order, and the overall row.
    std::vector<std::string> sets;
    for (const auto& [set, summary] : block.items()) sets.push_back(set);
    EXPECT_EQ(sets, (std::vector<std::string>{"gator", "occlusion", "overall"})) << name;
    EXPECT_EQ(block["overall"]["scans"], 2) << name;
    EXPECT_EQ(block["overall"]["wrong_poses"], 0) << name;  // no pipeline may accept a wrong pose
  }
  EXPECT_EQ(names,
            (std::vector<std::string>{"ishot-voting", "shot-global", "gestalt-voting", "delight"}));
  // Measured on tiny seed 3: ISHOT voting, global SHOT and DELIGHT localize both scans within
  // 3 cm. Gestalt voting localizes neither (its matches leave no place with a vote: "no
  // candidate"); it may improve, but it must not pass ISHOT voting, as in the paper's Table III.
  for (const char* name : {"ishot-voting", "shot-global", "delight"}) {
    EXPECT_EQ(json["pipelines"][name]["overall"]["success_rate"].get<double>(), 1.0) << name;
    EXPECT_LT(json["pipelines"][name]["overall"]["median_translation_error_m"].get<double>(), 0.1)
        << name;
  }
  EXPECT_LE(json["pipelines"]["gestalt-voting"]["overall"]["success_rate"].get<double>(),
            json["pipelines"]["ishot-voting"]["overall"]["success_rate"].get<double>());
  EXPECT_TRUE(fs::exists(out / "scans.csv"));
  for (const char* name : {"shot-global", "gestalt-voting", "delight"}) {
    EXPECT_TRUE(fs::exists(out / ("scans-" + std::string(name) + ".csv"))) << name;
    EXPECT_TRUE(fs::exists(out / ("profile-" + std::string(name) + ".png"))) << name;
  }
}

TEST(LocalizeCliInput, BadInputExitsWithCodeTwoAndSaysWhy) {
  if (!fs::exists(ishot_binary())) GTEST_SKIP() << "no ishot binary at " << ishot_binary();
  const fs::path dir = ishot::test::temp_dir();
  CommandResult r = run_ishot("localize --db " + (dir / "none.ishotdb").string() + " x.pcap");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("none.ishotdb"), std::string::npos) << r.out;
  std::ofstream(dir / "bad.ishotdb") << "not a database";
  r = run_ishot("localize --db " + (dir / "bad.ishotdb").string() + " x.pcap");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("bad.ishotdb"), std::string::npos) << r.out;
  r = run_ishot("localize --max-candidates 0 --db " + (dir / "bad.ishotdb").string() + " x.pcap");
  EXPECT_EQ(r.exit_code, 2) << r.out;  // a value out of range is bad input, not CLI11's 105
  EXPECT_NE(r.out.find("--max-candidates"), std::string::npos) << r.out;
  r = run_ishot("localize --no-such-flag");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  r = run_ishot("build-map --out " + (dir / "m.ishotdb").string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("--recording"), std::string::npos) << r.out;
  r = run_ishot("build-map --clouds " + dir.string() + " --poses " + (dir / "p.txt").string() +
                " --out " + (dir / "m.ishotdb").string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("p.txt"), std::string::npos) << r.out;
}

}  // namespace
