// `ishot eval-descriptors` as a user runs it, on a tiny simulated scenario (1 gator + 1 pole
// scan): the --json schema, values finite and in range, the files written, and exit code 2 with
// a message that names the problem for bad input.
#include <gtest/gtest.h>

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

// A minimal JSON reader (objects, arrays, numbers, strings without escapes, null, true/false):
// enough to check the command's output structurally.
struct Json {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject } type = Type::kNull;
  double number = 0.0;
  std::string text;
  std::vector<Json> items;
  std::map<std::string, Json> members;
  std::vector<std::string> keys;  // in document order
};

class JsonParser {
 public:
  explicit JsonParser(std::string text) : s_(std::move(text)) {}
  Json parse() {
    Json v = value();
    space();
    if (i_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("JSON: " + what + " at offset " + std::to_string(i_));
  }
  void space() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_])) != 0) ++i_;
  }
  bool eat(char c) {
    space();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  std::string string() {
    if (!eat('"')) fail("expected a string");
    const std::size_t end = s_.find('"', i_);
    if (end == std::string::npos) fail("unterminated string");
    std::string out = s_.substr(i_, end - i_);
    i_ = end + 1;
    return out;
  }
  Json value() {
    space();
    Json v;
    if (i_ >= s_.size()) fail("unexpected end");
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      v.type = Json::Type::kObject;
      if (eat('}')) return v;
      do {
        const std::string key = string();
        if (!eat(':')) fail("expected ':'");
        if (v.members.count(key) != 0) fail("duplicate key " + key);
        v.keys.push_back(key);
        v.members[key] = value();
      } while (eat(','));
      if (!eat('}')) fail("expected '}'");
    } else if (c == '[') {
      ++i_;
      v.type = Json::Type::kArray;
      if (eat(']')) return v;
      do {
        v.items.push_back(value());
      } while (eat(','));
      if (!eat(']')) fail("expected ']'");
    } else if (c == '"') {
      v.type = Json::Type::kString;
      v.text = string();
    } else if (s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
    } else if (s_.compare(i_, 4, "true") == 0 || s_.compare(i_, 5, "false") == 0) {
      v.type = Json::Type::kBool;
      i_ += s_[i_] == 't' ? 4 : 5;
    } else {
      std::size_t used = 0;
      try {
        v.number = std::stod(s_.substr(i_), &used);
      } catch (const std::exception&) {
        fail("expected a value");
      }
      v.type = Json::Type::kNumber;
      i_ += used;
    }
    return v;
  }

  std::string s_;
  std::size_t i_ = 0;
};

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
  ASSERT_EQ(v.type, Json::Type::kNumber) << what;
  EXPECT_TRUE(std::isfinite(v.number)) << what;
  EXPECT_GE(v.number, 0.0) << what;
  EXPECT_LE(v.number, 1.0) << what;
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
  const Json root = JsonParser(r.out).parse();
  ASSERT_EQ(root.type, Json::Type::kObject);
  ASSERT_EQ(root.keys, std::vector<std::string>{"descriptors"});
  const Json& descriptors = root.members.at("descriptors");
  ASSERT_EQ(descriptors.keys,
            (std::vector<std::string>{"shot", "ishot", "ishot-c", "fpfh", "usc"}));
  for (const std::string& name : descriptors.keys) {
    const Json& d = descriptors.members.at(name);
    ASSERT_EQ(d.keys, (std::vector<std::string>{"gator", "pole"})) << name;
    for (const std::string& set : d.keys) {
      const std::string what = name + "/" + set;
      const Json& s = d.members.at(set);
      ASSERT_EQ(s.keys,
                (std::vector<std::string>{"auc", "rel_auc_vs_shot", "time_per_scan_s", "curve"}))
          << what;
      expect_fraction(s.members.at("auc"), what + " auc");
      const Json& rel = s.members.at("rel_auc_vs_shot");
      const double shot_auc =
          descriptors.members.at("shot").members.at(set).members.at("auc").number;
      if (shot_auc > 0.0) {
        ASSERT_EQ(rel.type, Json::Type::kNumber) << what;
        EXPECT_NEAR(rel.number, s.members.at("auc").number / shot_auc - 1.0, 1e-6) << what;
      } else {
        EXPECT_EQ(rel.type, Json::Type::kNull) << what;
      }
      const Json& time = s.members.at("time_per_scan_s");
      ASSERT_EQ(time.type, Json::Type::kNumber) << what;
      EXPECT_GT(time.number, 0.0) << what;
      EXPECT_LT(time.number, 600.0) << what;
      const Json& curve = s.members.at("curve");
      ASSERT_EQ(curve.type, Json::Type::kArray) << what;
      ASSERT_FALSE(curve.items.empty()) << what;
      double previous_tau = -1.0, previous_recall = -1.0;
      for (const Json& point : curve.items) {
        ASSERT_EQ(point.items.size(), 3u) << what;
        for (const Json& v : point.items) expect_fraction(v, what + " curve");
        EXPECT_GT(point.items[2].number, previous_tau) << what;     // tau increases
        EXPECT_GE(point.items[0].number, previous_recall) << what;  // so recall never falls
        previous_tau = point.items[2].number;
        previous_recall = point.items[0].number;
      }
      EXPECT_DOUBLE_EQ(curve.items.back().items[2].number, 1.0) << what;  // sweep ends at 1
    }
  }
  for (const char* file : {"pr_gator.csv", "pr_pole.csv", "pr_gator.png", "pr_pole.png"}) {
    EXPECT_GT(fs::file_size(results / file), 100u) << file;
  }
  const std::string csv = read_all(results / "pr_gator.csv");
  EXPECT_EQ(csv.rfind("descriptor,tau,accepted,true_positives,recall,precision\n", 0), 0u);
  // results.json: the same numbers plus the counts.
  const Json full = JsonParser(read_all(results / "results.json")).parse();
  const Json& shot_gator = full.members.at("descriptors").members.at("shot").members.at("gator");
  EXPECT_DOUBLE_EQ(shot_gator.members.at("auc").number,
                   descriptors.members.at("shot").members.at("gator").members.at("auc").number);
  EXPECT_EQ(shot_gator.members.at("scans").number, 1.0);
  EXPECT_GT(shot_gator.members.at("keypoints_per_scan").number, 0.0);
  EXPECT_GT(shot_gator.members.at("db_size").number, 0.0);
  EXPECT_GT(full.members.at("places").number, 0.0);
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
  const Json full = JsonParser(read_all(results / "results.json")).parse();
  const Json& descriptors = full.members.at("descriptors");
  ASSERT_EQ(descriptors.keys, (std::vector<std::string>{"nbld", "nbld-hamming"}));
  for (const char* set : {"gator", "pole"}) {
    SCOPED_TRACE(set);
    const Json& floats = descriptors.members.at("nbld").members.at(set);
    const Json& bits = descriptors.members.at("nbld-hamming").members.at(set);
    EXPECT_GT(floats.members.at("queries").number, 0.0);
    EXPECT_EQ(bits.members.at("queries").number, floats.members.at("queries").number);
    EXPECT_EQ(bits.members.at("true_positives").number, floats.members.at("true_positives").number);
    EXPECT_EQ(bits.members.at("db_size").number, floats.members.at("db_size").number);
    // At tau <= 1 both accept every query: the same recall and precision.
    const Json& f_end = floats.members.at("curve").items.back();
    const Json& b_end = bits.members.at("curve").items.back();
    EXPECT_DOUBLE_EQ(b_end.items[0].number, f_end.items[0].number);
    EXPECT_DOUBLE_EQ(b_end.items[1].number, f_end.items[1].number);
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
  const Json j = JsonParser(r.out).parse();
  const Json& ishot = j.members.at("descriptors").members.at("ishot").members.at("dev");
  const Json& shot = j.members.at("descriptors").members.at("shot").members.at("dev");
  EXPECT_NEAR(ishot.members.at("auc").number, 0.0549, 0.002);
  EXPECT_NEAR(shot.members.at("auc").number, 0.0519, 0.002);
  EXPECT_GT(ishot.members.at("rel_auc_vs_shot").number, 0.03);
  const Json full = JsonParser(read_all(out / "results.json")).parse();
  EXPECT_EQ(full.members.at("places").number, 43);
  EXPECT_NEAR(full.members.at("settings").members.at("intensity_scale").number, 531, 10);
  EXPECT_EQ(full.members.at("descriptors")
                .members.at("shot")
                .members.at("dev")
                .members.at("scans")
                .number,
            17);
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
