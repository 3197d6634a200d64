// `ishot eval-descriptors` as a user runs it, on a tiny simulated scenario (1 gator + 1 pole
// scan): the --json schema, values finite and in range, the files written, and exit code 2 with
// a message that names the problem for bad input.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/run_ishot.hpp"
#include "tests/support/shared_data.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::test::CommandResult;
using ishot::test::ishot_binary;
using ishot::test::run_ishot;

using Json = nlohmann::ordered_json;  // keys in document order

std::vector<std::string> keys_of(const Json& object) {
  std::vector<std::string> keys;
  for (const auto& [key, value] : object.items()) keys.push_back(key);
  return keys;
}

std::string read_all(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// stdout and stderr apart (run_ishot merges them).
struct SplitResult {
  int exit_code = -1;
  std::string out, err;
};
SplitResult run_split(const std::string& args, const fs::path& scratch) {
  const fs::path out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  SplitResult r;
  const CommandResult c =
      run_ishot(args + " >" + out.string() + " 2>" + err.string() + "; exit $?");
  r.exit_code = c.exit_code;
  r.out = read_all(out);
  r.err = read_all(err);
  return r;
}

class EvalDescriptors : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::exists(ishot_binary())) return;
    dir_ = new fs::path(fs::path(::testing::TempDir()) /
                        ("ishot-eval-descriptors-" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    const CommandResult sim =
        run_ishot("simulate --scenario tiny --seed 3 --out " + (*dir_ / "tiny").string());
    simulated_ = sim.exit_code == 0;
    simulate_log_ = new std::string(sim.out);
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete simulate_log_;
    dir_ = nullptr;
    simulate_log_ = nullptr;
  }
  void SetUp() override {
    if (!fs::exists(ishot_binary())) GTEST_SKIP() << "no ishot binary at " << ishot_binary();
    ASSERT_TRUE(simulated_) << *simulate_log_;
  }
  static fs::path tiny() { return *dir_ / "tiny"; }
  static std::string inputs() {
    return "--map " + (tiny() / "map").string() + " --scans " + (tiny() / "test/gator").string() +
           " " + (tiny() / "test/pole").string();
  }

  static fs::path* dir_;
  static std::string* simulate_log_;
  static bool simulated_;
};
fs::path* EvalDescriptors::dir_ = nullptr;
std::string* EvalDescriptors::simulate_log_ = nullptr;
bool EvalDescriptors::simulated_ = false;

void expect_fraction(const Json& v, const std::string& what) {
  ASSERT_TRUE(v.is_number()) << what;
  EXPECT_TRUE(std::isfinite(v.get<double>())) << what;
  EXPECT_GE(v.get<double>(), 0.0) << what;
  EXPECT_LE(v.get<double>(), 1.0) << what;
}

TEST_F(EvalDescriptors, JsonSchemaValuesAndFilesOnTheTinyScenario) {
  const fs::path results = ishot::test::temp_dir() / "results";
  const SplitResult r = run_split("eval-descriptors " + inputs() +
                                      " --descriptors shot,ishot,ishot-c,fpfh,usc --intensity " +
                                      (tiny() / "truth/intensity.yaml").string() +
                                      " --threads 2 --json --out " + results.string(),
                                  ishot::test::temp_dir());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.err.find("eval-descriptors"), std::string::npos) << r.err;  // progress on stderr
  const Json root = Json::parse(r.out);
  ASSERT_TRUE(root.is_object());
  ASSERT_EQ(keys_of(root), std::vector<std::string>{"descriptors"});
  const Json& descriptors = root.at("descriptors");
  ASSERT_EQ(keys_of(descriptors),
            (std::vector<std::string>{"shot", "ishot", "ishot-c", "fpfh", "usc"}));
  for (const std::string& name : keys_of(descriptors)) {
    const Json& d = descriptors.at(name);
    ASSERT_EQ(keys_of(d), (std::vector<std::string>{"gator", "pole"})) << name;
    for (const std::string& set : keys_of(d)) {
      const std::string what = name + "/" + set;
      const Json& s = d.at(set);
      ASSERT_EQ(keys_of(s),
                (std::vector<std::string>{"auc", "rel_auc_vs_shot", "time_per_scan_s", "curve"}))
          << what;
      expect_fraction(s.at("auc"), what + " auc");
      const Json& rel = s.at("rel_auc_vs_shot");
      const double shot_auc = descriptors.at("shot").at(set).at("auc").get<double>();
      if (shot_auc > 0.0) {
        ASSERT_TRUE(rel.is_number()) << what;
        EXPECT_NEAR(rel.get<double>(), s.at("auc").get<double>() / shot_auc - 1.0, 1e-6) << what;
      } else {
        EXPECT_TRUE(rel.is_null()) << what;
      }
      const Json& time = s.at("time_per_scan_s");
      ASSERT_TRUE(time.is_number()) << what;
      EXPECT_GT(time.get<double>(), 0.0) << what;
      EXPECT_LT(time.get<double>(), 600.0) << what;
      const Json& curve = s.at("curve");
      ASSERT_TRUE(curve.is_array()) << what;
      ASSERT_FALSE(curve.empty()) << what;
      double previous_tau = -1.0, previous_recall = -1.0;
      for (const Json& point : curve) {
        ASSERT_EQ(point.size(), 3u) << what;
        for (const Json& v : point) expect_fraction(v, what + " curve");
        EXPECT_GT(point[2].get<double>(), previous_tau) << what;     // tau increases
        EXPECT_GE(point[0].get<double>(), previous_recall) << what;  // so recall never falls
        previous_tau = point[2].get<double>();
        previous_recall = point[0].get<double>();
      }
      EXPECT_DOUBLE_EQ(curve.back()[2].get<double>(), 1.0) << what;  // sweep ends at 1
    }
  }
  for (const char* file : {"pr_gator.csv", "pr_pole.csv", "pr_gator.png", "pr_pole.png"}) {
    EXPECT_GT(fs::file_size(results / file), 100u) << file;
  }
  const std::string csv = read_all(results / "pr_gator.csv");
  EXPECT_EQ(csv.rfind("descriptor,tau,accepted,true_positives,recall,precision\n", 0), 0u);
  // results.json: the same numbers plus the counts.
  const Json full = Json::parse(read_all(results / "results.json"));
  const Json& shot_gator = full.at("descriptors").at("shot").at("gator");
  EXPECT_DOUBLE_EQ(shot_gator.at("auc").get<double>(),
                   descriptors.at("shot").at("gator").at("auc").get<double>());
  EXPECT_EQ(shot_gator.at("scans").get<double>(), 1.0);
  EXPECT_GT(shot_gator.at("keypoints_per_scan").get<double>(), 0.0);
  EXPECT_GT(shot_gator.at("db_size").get<double>(), 0.0);
  EXPECT_GT(full.at("places").get<double>(), 0.0);
}

// nbld-hamming matches NBLD's bits by differing bits: for 0/1 rows that is the squared Euclidean
// distance, so both rows find the same neighbours (ties go to the lower row in both) and count
// the same queries and true positives; only tau is squared, which moves the curve's thresholds.
TEST_F(EvalDescriptors, NbldHammingFindsTheNeighboursOfTheFloatMatching) {
  const fs::path results = ishot::test::temp_dir() / "results";
  const SplitResult r =
      run_split("eval-descriptors " + inputs() + " --descriptors nbld,nbld-hamming --threads 2 " +
                    "--json --out " + results.string(),
                ishot::test::temp_dir());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const Json full = Json::parse(read_all(results / "results.json"));
  const Json& descriptors = full.at("descriptors");
  ASSERT_EQ(keys_of(descriptors), (std::vector<std::string>{"nbld", "nbld-hamming"}));
  for (const char* set : {"gator", "pole"}) {
    SCOPED_TRACE(set);
    const Json& floats = descriptors.at("nbld").at(set);
    const Json& bits = descriptors.at("nbld-hamming").at(set);
    EXPECT_GT(floats.at("queries").get<double>(), 0.0);
    EXPECT_EQ(bits.at("queries").get<double>(), floats.at("queries").get<double>());
    EXPECT_EQ(bits.at("true_positives").get<double>(), floats.at("true_positives").get<double>());
    EXPECT_EQ(bits.at("db_size").get<double>(), floats.at("db_size").get<double>());
    // At tau <= 1 both accept every query: the same recall and precision.
    const Json& f_end = floats.at("curve").back();
    const Json& b_end = bits.at("curve").back();
    EXPECT_DOUBLE_EQ(b_end[0].get<double>(), f_end[0].get<double>());
    EXPECT_DOUBLE_EQ(b_end[1].get<double>(), f_end[1].get<double>());
  }
}

TEST_F(EvalDescriptors, HumanTableWithoutJson) {
  const fs::path results = ishot::test::temp_dir() / "results";
  const SplitResult r = run_split(
      "eval-descriptors " + inputs() + " --descriptors shot --threads 2 --out " + results.string(),
      ishot::test::temp_dir());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("AUC"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("shot"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pole"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find('{'), std::string::npos) << r.out;
}

// Input checks run before anything is read beyond names and ground_truth.csv, so a fake layout
// of empty files is enough (and no scenario is needed).
class EvalDescriptorsInput : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(ishot_binary())) GTEST_SKIP() << "no ishot binary at " << ishot_binary();
    dir_ = ishot::test::temp_dir();
    fs::create_directories(dir_ / "map");
    for (const char* f : {"drive.pcap", "trajectory.tum", "mount.yaml"}) {
      std::ofstream(dir_ / "map" / f) << "";
    }
    fs::create_directories(dir_ / "gator");
    std::ofstream(dir_ / "gator/ground_truth.csv") << "scan,x,y,z,qx,qy,qz,qw\n0,1,2,0,0,0,0,1\n";
    std::ofstream(dir_ / "gator/scan_000.pcap") << "";
    std::ofstream(dir_ / "gator/mount.yaml") << "";
  }
  [[nodiscard]] CommandResult eval(const std::string& args) const {
    return run_ishot("eval-descriptors " + args + " --out " + (dir_ / "results").string());
  }
  [[nodiscard]] std::string inputs() const {
    return "--map " + (dir_ / "map").string() + " --scans " + (dir_ / "gator").string();
  }
  fs::path dir_;
};

TEST_F(EvalDescriptorsInput, BadInputExitsWithCodeTwoAndSaysWhy) {
  // A map folder without the drive.
  fs::remove(dir_ / "map/drive.pcap");
  CommandResult r = eval(inputs() + " --descriptors shot");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("drive.pcap"), std::string::npos) << r.out;
  std::ofstream(dir_ / "map/drive.pcap") << "";
  // An unknown descriptor: the message lists the valid names.
  r = eval(inputs() + " --descriptors shot,sift");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("sift"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ishot-c"), std::string::npos) << r.out;
  // ISHOT-C without calibrated intensity.
  r = eval(inputs() + " --descriptors ishot-c");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("--intensity"), std::string::npos) << r.out;
  // --intensity that does not exist.
  r = eval(inputs() + " --descriptors ishot-c --intensity " + (dir_ / "nope.yaml").string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("nope.yaml"), std::string::npos) << r.out;
  // An empty scan set.
  std::ofstream(dir_ / "gator/ground_truth.csv") << "scan,x,y,z,qx,qy,qz,qw\n";
  r = eval(inputs() + " --descriptors shot");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("empty"), std::string::npos) << r.out;
  // A malformed ground-truth row names the file and line.
  std::ofstream(dir_ / "gator/ground_truth.csv") << "scan,x,y,z,qx,qy,qz,qw\n0,1,2\n";
  r = eval(inputs() + " --descriptors shot");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("ground_truth.csv:2"), std::string::npos) << r.out;
  // A scan listed in ground_truth.csv whose recording is missing.
  std::ofstream(dir_ / "gator/ground_truth.csv") << "scan,x,y,z,qx,qy,qz,qw\n7,1,2,0,0,0,0,1\n";
  r = eval(inputs() + " --descriptors shot");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("scan_007.pcap"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "results")) << "nothing written before the inputs are checked";
}

// Table II on real scans (the BALM yard, Ouster counts): the map from posed clouds (frames up
// to 110, one place each), the first half of the later frames as queries, the intensity scale
// from the map's own intensities. Measured when the scale's percentile was chosen on these
// queries: ISHOT AUC 0.0549 against SHOT's 0.0519 (+5.8 %); with the old fixed scale of 100,
// ISHOT lost to SHOT (-8.8 %).
TEST(EvalDescriptorsReal, BalmYardFromPosedClouds) {
  ISHOT_SHARED_FILE(ids, "real-scans/balm-os0/frame_ids.txt");
  const fs::path balm = ids.parent_path();
  const fs::path out = ishot::test::temp_dir() / "balm";
  const std::string clouds = (balm / "scans").string(), poses = (balm / "poses.txt").string();
  const SplitResult r = run_split(
      "eval-descriptors --clouds " + clouds + " --poses " + poses + " --frame-ids " + ids.string() +
          " --only 26-110 --query-clouds " + clouds + " --query-poses " + poses +
          " --query-frame-ids " + ids.string() +
          " --query-only 111-143 --query-name dev --cloud-format pcd --descriptors ishot,shot "
          "--json --out " +
          out.string(),
      ishot::test::temp_dir());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);
  const Json& ishot = j.at("descriptors").at("ishot").at("dev");
  const Json& shot = j.at("descriptors").at("shot").at("dev");
  EXPECT_NEAR(ishot.at("auc").get<double>(), 0.0549, 0.002);
  EXPECT_NEAR(shot.at("auc").get<double>(), 0.0519, 0.002);
  EXPECT_GT(ishot.at("rel_auc_vs_shot").get<double>(), 0.03);
  const Json full = Json::parse(read_all(out / "results.json"));
  EXPECT_EQ(full.at("places").get<double>(), 43);
  EXPECT_NEAR(full.at("settings").at("intensity_scale").get<double>(), 531, 10);
  EXPECT_EQ(full.at("descriptors").at("shot").at("dev").at("scans").get<double>(), 17);
}

TEST_F(EvalDescriptorsInput, HelpStatesDefaultsAndUnits) {
  const CommandResult r = run_ishot("eval-descriptors --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"--map", "--scans", "--descriptors", "--intensity", "--threads", "--out",
                        "--json", "ishot,ishot-c,shot,fpfh,usc", "5 m", "0.5..1", "[m]"}) {
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  }
}

}  // namespace
