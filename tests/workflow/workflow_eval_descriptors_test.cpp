// The descriptor evaluation harness on the tiny simulated scenario: per descriptor and set, the
// records, curves and counts agree with each other, SHOT is its own reference, and bad input is
// an InputError before any work.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/support/temp_dir.hpp"
#include "tests/support/tiny_map.hpp"
#include "workflow/eval/eval_descriptors.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::workflow::DescriptorEvalConfig;
using ishot::workflow::InputError;

class EvalDescriptors : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(ishot::test::ishot_binary())) GTEST_SKIP() << "no ishot binary";
    map_ = ishot::test::tiny_map();
    ASSERT_TRUE(map_.ok()) << map_.log;
    config_.map = (map_.dir / "map").string();
    config_.queries.scans = {(map_.dir / "test" / "gator").string(),
                             (map_.dir / "test" / "pole").string()};
    config_.descriptors = "ishot,shot";
    config_.out = ishot::test::temp_dir() / "out";
    config_.threads = 2;
  }
  ishot::test::TinyMap map_;
  DescriptorEvalConfig config_;
};

TEST_F(EvalDescriptors, CountsAndCurvesAgreeAndShotIsItsOwnReference) {
  const ishot::workflow::DescriptorEvalResults r = ishot::workflow::run_descriptor_eval(config_);
  ASSERT_EQ(r.sets, (std::vector<std::string>{"gator", "pole"}));
  ASSERT_EQ(r.descriptors.size(), 2u);
  EXPECT_EQ(r.descriptors[0].name.name, "ishot");
  ASSERT_EQ(r.shot, 1u);
  EXPECT_GT(r.places, 3u);
  for (const ishot::workflow::DescriptorResult& d : r.descriptors) {
    SCOPED_TRACE(std::string(d.name.name));
    EXPECT_GT(d.rows, 100u);
    ASSERT_EQ(d.sets.size(), 2u);
    for (const ishot::workflow::DescriptorSetResult& s : d.sets) {
      EXPECT_EQ(s.scans, 1u);
      ASSERT_EQ(s.per_scan.size(), 1u);
      EXPECT_EQ(s.per_scan[0].queries, s.records.size());
      EXPECT_EQ(s.curve.queries, s.records.size());
      EXPECT_EQ(s.curve.true_positives, s.per_scan[0].true_positives);
      if (s.per_scan[0].reachable_places == 0) {
        // No place centre within the TP radius of the truth: no true positive is possible.
        EXPECT_EQ(s.per_scan[0].true_positives, 0u);
        EXPECT_EQ(s.curve.auc, 0.0);
      } else {
        EXPECT_GT(s.per_scan[0].true_positives, 0u);
        EXPECT_GT(s.curve.auc, 0.0);
        EXPECT_LE(s.curve.auc, 1.0);
      }
    }
  }
  // ISHOT and SHOT are described at the same keypoints: the same number of map rows.
  EXPECT_EQ(r.descriptors[0].rows, r.descriptors[1].rows);
  const nlohmann::json j = nlohmann::json::parse(ishot::workflow::descriptor_results_json(r, true));
  EXPECT_EQ(j["descriptors"]["shot"]["gator"]["rel_auc_vs_shot"], 0.0);
  EXPECT_EQ(j["places"], r.places);
  EXPECT_EQ(j["tp_radius_m"], 5.0);
  EXPECT_EQ(j["settings"]["place_spacing_m"], 5.0);
  const nlohmann::json brief =
      nlohmann::json::parse(ishot::workflow::descriptor_results_json(r, false));
  EXPECT_FALSE(brief.contains("places"));
  EXPECT_FALSE(brief["descriptors"]["ishot"]["pole"].contains("per_scan"));
}

TEST_F(EvalDescriptors, BadInputIsAnInputError) {
  const auto fails = [](const DescriptorEvalConfig& c, const std::string& what) {
    try {
      (void)ishot::workflow::run_descriptor_eval(c);
      ADD_FAILURE() << "no error for " << what;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  DescriptorEvalConfig c = config_;
  c.descriptors = "shot,shot";
  fails(c, "shot twice");
  c.descriptors = "sift";
  fails(c, "--descriptors");
  c.descriptors = "ishot-c";  // needs the LUT
  fails(c, "needs calibrated intensity");
  c = config_;
  c.map.clear();
  fails(c, "give either --map DIR or --clouds DIR");
  c = config_;
  c.tp_radius_m = -1.0;
  fails(c, "--tp-radius-m");
  c = config_;
  c.queries.scans.clear();
  fails(c, "give --scans");
}

}  // namespace
