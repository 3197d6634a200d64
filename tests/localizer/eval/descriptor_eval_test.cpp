// localizer/eval: the precision-recall sweep and AUC against values computed by hand, the
// extension below tau = 0.5, a plain reference implementation on random records, edge cases, and
// the CSV / PNG files.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

#include "localizer/eval/descriptor_eval.hpp"
#include "report/png.hpp"
#include "tests/support/temp_dir.hpp"

namespace ishot::localizer {
namespace {

// Taus exactly representable in binary so that thresholds 0.125 apart compare exactly.
const std::vector<QueryRecord> kRecords{{0.25f, true}, {0.5f, true},    {0.5f, false},
                                        {0.75f, true}, {0.875f, false}, {1.0f, false}};

PrSweepConfig eighths() {
  PrSweepConfig c;
  c.steps = 5;  // 0.5, 0.625, 0.75, 0.875, 1.0
  return c;
}

TEST(PrecisionRecall, HandComputedCurveAndAuc) {
  const PrCurve curve = precision_recall(kRecords, eighths());
  EXPECT_EQ(curve.queries, 6u);
  EXPECT_EQ(curve.true_positives, 3u);
  // Extension: 0.25, 0.375; then the grid 0.5 .. 1.
  struct Row {
    double tau;
    int accepted, tp;
  };
  const std::vector<Row> expected{{0.25, 1, 1}, {0.375, 1, 1}, {0.5, 3, 2}, {0.625, 3, 2},
                                  {0.75, 4, 3}, {0.875, 5, 3}, {1.0, 6, 3}};
  ASSERT_EQ(curve.points.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const PrPoint& p = curve.points[k];
    EXPECT_DOUBLE_EQ(p.tau, expected[k].tau) << k;
    EXPECT_EQ(p.accepted, static_cast<std::size_t>(expected[k].accepted)) << k;
    EXPECT_EQ(p.true_positives, static_cast<std::size_t>(expected[k].tp)) << k;
    EXPECT_DOUBLE_EQ(p.precision, static_cast<double>(expected[k].tp) /
                                      static_cast<double>(expected[k].accepted));
    EXPECT_DOUBLE_EQ(p.recall, expected[k].tp / 6.0);
  }
  // Trapezoids: recall 1/6 -> 2/6 under precision 1 -> 2/3, and 2/6 -> 3/6 under 2/3 -> 3/4;
  // the remaining steps keep recall constant.
  EXPECT_NEAR(curve.auc, 0.5 * (1.0 + 2.0 / 3.0) / 6.0 + 0.5 * (2.0 / 3.0 + 0.75) / 6.0, 1e-12);
  EXPECT_NEAR(curve.auc, 37.0 / 144.0, 1e-12);
}

TEST(PrecisionRecall, WithoutTheExtensionTheCurveStartsAtHalf) {
  PrSweepConfig c = eighths();
  c.extend_below = false;
  const PrCurve curve = precision_recall(kRecords, c);
  ASSERT_EQ(curve.points.size(), 5u);
  EXPECT_DOUBLE_EQ(curve.points.front().tau, 0.5);
  EXPECT_NEAR(curve.auc, 17.0 / 144.0, 1e-12);
}

TEST(PrecisionRecall, LowestExtendedThresholdAcceptsTheSmallestTau) {
  // 0.3f lies between grid values 0.3 and 0.31 (0.3f > 0.3): the lowest threshold is the tau.
  const std::vector<QueryRecord> records{{0.3f, true}, {0.9f, false}};
  const PrCurve curve = precision_recall(records);  // default grid: 51 steps of 0.01
  ASSERT_FALSE(curve.points.empty());
  EXPECT_EQ(curve.points.front().accepted, 1u);
  EXPECT_DOUBLE_EQ(curve.points.front().tau, static_cast<double>(0.3f));
  EXPECT_EQ(curve.points.size(), 20u + 51u);  // 0.3f, 0.31 .. 0.49, then 0.5 .. 1.0
  EXPECT_DOUBLE_EQ(curve.points.back().tau, 1.0);
  EXPECT_DOUBLE_EQ(curve.points.back().precision, 0.5);
  EXPECT_DOUBLE_EQ(curve.points.back().recall, 0.5);
  EXPECT_DOUBLE_EQ(curve.auc, 0.0);  // recall never grows past the first point: 1/2 throughout
}

TEST(PrecisionRecall, MatchesAPlainReferenceOnRandomRecords) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> tau(0.2f, 1.0f);
  std::bernoulli_distribution tp(0.3);
  std::vector<QueryRecord> records(500);
  for (auto& r : records) r = {tau(rng), tp(rng)};
  const PrCurve curve = precision_recall(records);
  // Reference: count per threshold with a plain loop; same thresholds as the curve reports.
  double area = 0.0, prev_r = 0.0, prev_p = 0.0;
  for (std::size_t k = 0; k < curve.points.size(); ++k) {
    const double t = curve.points[k].tau;
    std::size_t acc = 0, hit = 0;
    for (const auto& r : records) {
      if (r.tau <= t) {
        ++acc;
        hit += r.true_positive ? 1 : 0;
      }
    }
    ASSERT_EQ(curve.points[k].accepted, acc);
    ASSERT_EQ(curve.points[k].true_positives, hit);
    const double rec = static_cast<double>(hit) / static_cast<double>(records.size());
    const double prec = static_cast<double>(hit) / static_cast<double>(acc);
    if (k > 0) area += 0.5 * (prec + prev_p) * (rec - prev_r);
    prev_r = rec;
    prev_p = prec;
    if (k > 0) {
      EXPECT_GT(t, curve.points[k - 1].tau);
    }
  }
  EXPECT_NEAR(curve.auc, area, 1e-12);
  EXPECT_GT(curve.auc, 0.0);
  EXPECT_LE(curve.auc, 1.0);
}

TEST(PrecisionRecall, PerfectAndHopelessDescriptors) {
  // Every query a true positive with tau spread evenly: precision 1 at every threshold, recall
  // from 1/n up to 1, AUC = 1 - 1/n (the area left of the first point is not counted).
  std::vector<QueryRecord> perfect;
  for (int k = 1; k <= 10; ++k) perfect.push_back({0.1f * static_cast<float>(k), true});
  const PrCurve p = precision_recall(perfect);
  EXPECT_NEAR(p.auc, 0.9, 1e-9);
  std::vector<QueryRecord> hopeless = perfect;
  for (auto& r : hopeless) r.true_positive = false;
  EXPECT_DOUBLE_EQ(precision_recall(hopeless).auc, 0.0);
}

TEST(PrecisionRecall, EdgeCases) {
  const PrCurve empty = precision_recall({});
  EXPECT_TRUE(empty.points.empty());
  EXPECT_EQ(empty.queries, 0u);
  EXPECT_DOUBLE_EQ(empty.auc, 0.0);
  // A non-finite tau counts in the denominator, is never accepted.
  const std::vector<QueryRecord> with_nan{{0.5f, true},
                                          {std::numeric_limits<float>::quiet_NaN(), true}};
  const PrCurve c = precision_recall(with_nan);
  EXPECT_EQ(c.queries, 2u);
  EXPECT_DOUBLE_EQ(c.points.back().recall, 0.5);
  EXPECT_EQ(c.points.back().accepted, 1u);
  // Only taus above tau_max: no point at all.
  PrSweepConfig narrow;
  narrow.tau_max = 0.8;
  EXPECT_TRUE(precision_recall(std::vector<QueryRecord>{{0.9f, true}}, narrow).points.empty());
  PrSweepConfig bad;
  bad.steps = 1;
  EXPECT_THROW((void)precision_recall(kRecords, bad), std::invalid_argument);
  bad = {};
  bad.tau_min = 1.0;
  EXPECT_THROW((void)precision_recall(kRecords, bad), std::invalid_argument);
}

TEST(RelativeAuc, TableTwoDefinition) {
  // Table II: ISHOT 0.1454 vs SHOT 0.0849 on gator = +71.26 % (the paper prints +71.12 %).
  EXPECT_NEAR(*relative_auc(0.1454, 0.0849), 0.1454 / 0.0849 - 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(*relative_auc(0.0849, 0.0849), 0.0);
  EXPECT_FALSE(relative_auc(0.1, 0.0).has_value());
  EXPECT_FALSE(relative_auc(0.1, std::numeric_limits<double>::quiet_NaN()).has_value());
}

TEST(PrFiles, CsvRowsAndPng) {
  const std::vector<NamedCurve> curves{{"shot", precision_recall(kRecords, eighths())},
                                       {"ishot", precision_recall(kRecords)}};
  const auto dir = test::temp_dir();
  write_pr_csv(dir / "pr.csv", curves);
  std::ifstream in(dir / "pr.csv");
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  EXPECT_EQ(header, "descriptor,tau,accepted,true_positives,recall,precision");
  EXPECT_EQ(first, "shot,0.25,1,1,0.166666667,1");
  std::size_t rows = 2;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, curves[0].curve.points.size() + curves[1].curve.points.size() + 1);

  write_pr_png(dir / "pr.png", "gator", curves);
  const report::Image image = report::read_png(dir / "pr.png");
  EXPECT_EQ(image.width(), 800);
  EXPECT_EQ(image.height(), 560);
  EXPECT_THROW(write_pr_csv("/nonexistent-dir/x/pr.csv", curves), std::runtime_error);
  EXPECT_THROW(write_pr_png("/nonexistent-dir/x/pr.png", "gator", curves), report::PngError);
}

}  // namespace
}  // namespace ishot::localizer
