// The localization evaluation harness on the tiny simulated scenario: every query judged against
// its ground truth, the JSON summary's counts, the result keys and the input errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/support/temp_dir.hpp"
#include "tests/support/tiny_map.hpp"
#include "workflow/eval/eval_localization.hpp"
#include "workflow/eval/nearest_places_voter.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::workflow::InputError;
using ishot::workflow::LocalizationEvalConfig;
using ishot::workflow::LocalizationEvalResults;

class EvalLocalization : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(ishot::test::ishot_binary())) GTEST_SKIP() << "no ishot binary";
    map_ = ishot::test::tiny_map();
    ASSERT_TRUE(map_.ok()) << map_.log;
    config_.db = map_.db.string();
    config_.model = map_.model.string();
    config_.intensity = map_.intensity.string();
    for (const char* set : {"gator", "occlusion", "pole"}) {
      config_.queries.scans.push_back((map_.dir / "test" / set).string());
    }
    config_.out = ishot::test::temp_dir() / "out";
    config_.localizer.time_budget_ms = 0.0;  // the answers are under test, not the clock
    config_.threads = 2;
  }
  ishot::test::TinyMap map_;
  LocalizationEvalConfig config_;
};

TEST_F(EvalLocalization, JudgesEveryQueryAgainstItsTruth) {
  const LocalizationEvalResults r = ishot::workflow::run_localization_eval(config_);
  ASSERT_EQ(r.sets, (std::vector<std::string>{"gator", "occlusion", "pole"}));
  ASSERT_EQ(r.pipelines, (std::vector<std::string>{"ishot-voting"}));
  ASSERT_EQ(r.scans.size(), 3u);
  for (const ishot::workflow::ScanResult& s : r.scans) {
    SCOPED_TRACE(s.set);
    EXPECT_TRUE(s.success);
    EXPECT_FALSE(s.wrong);
    EXPECT_LT(s.translation_error_m, 0.2);
    EXPECT_LT(s.rotation_error_deg, 1.0);
    EXPECT_GT(s.coverage, 0.5);
    EXPECT_LE(s.coverage, 1.0);
  }
  const nlohmann::json j = nlohmann::json::parse(ishot::workflow::localization_results_json(r));
  const nlohmann::json& overall = j["pipelines"]["ishot-voting"]["overall"];
  EXPECT_EQ(overall["scans"], 3);
  EXPECT_EQ(overall["success_rate"], 1.0);
  EXPECT_EQ(overall["wrong_poses"], 0);
  EXPECT_EQ(j["pipelines"]["ishot-voting"]["pole"]["scans"], 1);
  int binned = 0;
  for (const auto& [bin, v] : overall["coverage"].items()) binned += v["scans"].get<int>();
  EXPECT_EQ(binned, 3);  // every scan's coverage is known and falls in one bin
  EXPECT_EQ(j["time_budget_ms"], 0.0);
}

TEST_F(EvalLocalization, APoseBeyondTheSuccessRadiusIsWrong) {
  config_.success_radius_m = 1e-4;  // every accepted pose is farther than this from the truth
  const LocalizationEvalResults r = ishot::workflow::run_localization_eval(config_);
  ASSERT_EQ(r.scans.size(), 3u);
  for (const ishot::workflow::ScanResult& s : r.scans) {
    EXPECT_TRUE(s.r.success);
    EXPECT_FALSE(s.success);
    EXPECT_TRUE(s.wrong);
  }
  const nlohmann::json j = nlohmann::json::parse(ishot::workflow::localization_results_json(r));
  EXPECT_EQ(j["pipelines"]["ishot-voting"]["overall"]["wrong_poses"], 3);
  EXPECT_EQ(j["pipelines"]["ishot-voting"]["overall"]["success_rate"], 0.0);
  // No success: no error median (null), not a zero.
  EXPECT_TRUE(j["pipelines"]["ishot-voting"]["overall"]["median_translation_error_m"].is_null());
}

TEST_F(EvalLocalization, VerifyNearestReplacesTheVoterAndItsKey) {
  config_.verify_nearest = true;
  config_.queries.scans.resize(1);
  const LocalizationEvalResults r = ishot::workflow::run_localization_eval(config_);
  ASSERT_EQ(r.pipelines, (std::vector<std::string>{"verify-nearest"}));
  ASSERT_EQ(r.scans.size(), 1u);
  EXPECT_TRUE(r.scans[0].success);
  ishot::workflow::write_localization_results(r, config_.out);
  EXPECT_TRUE(fs::exists(config_.out / "scans.csv"));  // still the main pipeline's file
  EXPECT_TRUE(fs::exists(config_.out / "results.json"));
}

TEST_F(EvalLocalization, BadPipelinesAndKnobsAreInputErrors) {
  const auto fails = [this](const std::vector<std::string>& pipelines, const std::string& what) {
    LocalizationEvalConfig c = config_;
    c.pipelines = pipelines;
    try {
      (void)ishot::workflow::run_localization_eval(c);
      ADD_FAILURE() << "no error for " << what;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  fails({"ishot-voting", "nonsense"}, "unknown pipeline \"nonsense\"");
  fails({"delight", "delight"}, "delight given twice");
  fails({}, "give at least one");
  LocalizationEvalConfig c = config_;
  c.success_radius_m = 0.0;
  EXPECT_THROW((void)ishot::workflow::run_localization_eval(c), InputError);
  c = config_;
  c.queries.scans.push_back(c.queries.scans.front());  // two sets named gator
  EXPECT_THROW((void)ishot::workflow::run_localization_eval(c), InputError);
  c = config_;
  c.queries.scans.clear();
  EXPECT_THROW((void)ishot::workflow::run_localization_eval(c), InputError);
}

TEST_F(EvalLocalization, NearestPlacesVoterOffersTheUnrejectedPlacesNearestFirst) {
  const ishot::localizer::MappedPlaceDb db(map_.db);
  const ishot::localizer::PlaceDbView& view = db.view();
  ASSERT_GE(view.place_count(), 4u);
  ishot::workflow::NearestPlacesVoter voter(view);
  const Eigen::Vector3d truth = view.T_world_base(2).translation() + Eigen::Vector3d(0.5, 0, 0);
  voter.set_truth(truth);
  voter.reset();
  EXPECT_FALSE(voter.decided());
  voter.add_votes({});
  EXPECT_TRUE(voter.decided());
  std::vector<ishot::localizer::PlaceScore> c;
  voter.candidates(view.place_count(), c);
  ASSERT_EQ(c.size(), view.place_count());
  EXPECT_EQ(c[0].place, 2u);
  for (std::size_t i = 1; i < c.size(); ++i) {
    EXPECT_LE((view.T_world_base(c[i - 1].place).translation() - truth).norm(),
              (view.T_world_base(c[i].place).translation() - truth).norm());
  }
  voter.reject(2);
  voter.reject(100000);  // out of range: ignored
  voter.candidates(2, c);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_NE(c[0].place, 2u);
  EXPECT_NE(c[1].place, 2u);
  voter.reset();  // a new scan: nothing rejected, nothing voted
  EXPECT_FALSE(voter.decided());
  voter.candidates(1, c);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].place, 2u);
}

}  // namespace
