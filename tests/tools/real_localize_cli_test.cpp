// Localization on real scans that nobody here made, end to end through the CLI: the BALM yard
// (Ouster OS0-class, ../shared/data/real-scans/balm-os0). Map = the shared frames up to 110, one
// place per cloud; queries = every shared later frame, with their coverage (how much of each the
// map has seen). What is asserted: the success rate at or above what was measured when the
// settings were chosen (docs/results.md), no wrong pose, the coverage bins, and that the
// off-route queries (coverage < 70 %) are localized at all.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/run_ishot.hpp"
#include "tests/support/shared_data.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::test::CommandResult;
using ishot::test::run_ishot;

struct Row {
  int scan = 0;
  bool success = false, wrong = false;
  double error_m = 0, coverage = 0;
};

// scans.csv by its header's column names.
std::vector<Row> read_scans_csv(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string f; std::getline(header, f, ',');) names.push_back(f);
  const auto col = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string v; std::getline(s, v, ',');) f.push_back(v);
    if (f.size() != names.size()) continue;
    rows.push_back({std::stoi(f[col("scan")]), f[col("success")] == "1", f[col("wrong")] == "1",
                    std::stod(f[col("translation_error_m")]), std::stod(f[col("coverage")])});
  }
  return rows;
}

// " --clouds ... --poses ... --frame-ids ... --cloud-format pcd" of the BALM folder.
std::string map_clouds(const fs::path& balm) {
  return " --clouds " + (balm / "scans").string() + " --poses " + (balm / "poses.txt").string() +
         " --frame-ids " + (balm / "frame_ids.txt").string() + " --cloud-format pcd";
}

TEST(RealLocalizeCli, BalmYardSharedQueries) {
  ISHOT_SHARED_FILE(root, "real-scans/balm-os0/frame_ids.txt");
  const fs::path balm = root.parent_path();
  const fs::path dir = ishot::test::temp_dir();
  const CommandResult map = run_ishot("build-map" + map_clouds(balm) + " --only 26-110 --out " +
                                      (dir / "map.ishotdb").string());
  ASSERT_EQ(map.exit_code, 0) << map.out;
  EXPECT_NE(map.out.find("43 places from 43 clouds"), std::string::npos) << map.out;
  // ISHOT's intensity scale from the map's own Ouster counts (their 99.9th percentile), stored.
  const CommandResult info = run_ishot("db-info " + (dir / "map.ishotdb").string());
  EXPECT_NE(info.out.find("features.ishot.intensity_scale = 531"), std::string::npos) << info.out;

  const CommandResult eval = run_ishot(
      "eval-localization --db " + (dir / "map.ishotdb").string() + " --query-clouds " +
      (balm / "scans").string() + " --query-poses " + (balm / "poses.txt").string() +
      " --query-frame-ids " + (balm / "frame_ids.txt").string() + " --query-only 111-175" +
      " --cloud-format pcd --query-name balm --time-budget-ms 0 --out " +
      (dir / "results").string());  // unbounded: the answers are under test, not the clock
  ASSERT_EQ(eval.exit_code, 0) << eval.out;
  const std::vector<Row> rows = read_scans_csv(dir / "results" / "scans.csv");
  ASSERT_EQ(rows.size(), 33u);
  int ok = 0, wrong = 0, off_route_ok = 0, low_coverage = 0;
  std::vector<double> errors;
  for (const Row& r : rows) {
    EXPECT_GE(r.coverage, 0.3) << r.scan;  // the yard's queries: 34-100 %
    EXPECT_LE(r.coverage, 1.0) << r.scan;
    ok += r.success ? 1 : 0;
    wrong += r.wrong ? 1 : 0;
    if (r.success) errors.push_back(r.error_m);
    if (r.coverage < 0.7) {
      ++low_coverage;
      off_route_ok += r.success ? 1 : 0;
    }
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_GE(ok, 32) << "of 33 (measured 33: the settings were chosen on frames 111-143)";
  EXPECT_GE(low_coverage, 8);
  EXPECT_GE(off_route_ok, low_coverage - 1);  // before the search of every failing scan: 0
  std::sort(errors.begin(), errors.end());
  ASSERT_FALSE(errors.empty());
  EXPECT_LE(errors[errors.size() / 2], 0.15);  // the poses themselves are good to ~0.1-0.2 m
  // The JSON has the wrong poses and the coverage bins of every set.
  std::ifstream json(dir / "results" / "results.json");
  const nlohmann::json j = nlohmann::json::parse(json);
  const nlohmann::json& balm_set = j["pipelines"]["ishot-voting"]["balm"];
  EXPECT_EQ(balm_set["wrong_poses"], 0) << j;
  EXPECT_EQ(balm_set["coverage"]["<50%"]["scans"].get<int>() +
                balm_set["coverage"]["50-70%"]["scans"].get<int>(),
            low_coverage)
      << j;

  // An off-route query (frame 145, 35 % coverage) without the search: not localized, and
  // `localize` says which gate refused each place it tried, one count per verification.
  const std::string query = " --cloud " + (balm / "scans" / "000145.pcd").string() +
                            " --cloud-format pcd --no-search-every-scan --time-budget-ms 0 --db " +
                            (dir / "map.ishotdb").string();
  const CommandResult text = run_ishot("localize" + query);
  EXPECT_EQ(text.exit_code, 1) << text.out;
  EXPECT_NE(text.out.find("refused by: no start "), std::string::npos) << text.out;
  const CommandResult js = run_ishot("localize --json" + query);
  EXPECT_EQ(js.exit_code, 1) << js.out;
  const nlohmann::json parsed = nlohmann::json::parse(js.out);
  const nlohmann::json& f = parsed["refused"];
  const int refusals = f["no_start"].get<int>() + f["probe"].get<int>() + f["icp"].get<int>() +
                       f["residual"].get<int>() + f["degenerate"].get<int>() +
                       f["free_space"].get<int>();
  EXPECT_GT(parsed["candidates_tried"].get<int>(), 0);
  EXPECT_EQ(refusals, parsed["candidates_tried"].get<int>()) << js.out;
}

TEST(RealLocalizeCli, QueryOptionsRefuseBadInput) {
  ISHOT_SHARED_FILE(root, "real-scans/balm-os0/frame_ids.txt");
  const fs::path balm = root.parent_path();
  const fs::path dir = ishot::test::temp_dir();
  const auto build_map = [&](const std::string& only) {
    return run_ishot("build-map" + map_clouds(balm) + " --only " + only + " --out " +
                     (dir / "m.ishotdb").string());
  };
  CommandResult r = build_map("26-28,999");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--only: frame 999 is not in --clouds"), std::string::npos) << r.out;
  r = build_map("30-28");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("runs backwards"), std::string::npos) << r.out;
  r = build_map("26,28");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string eval =
      "eval-localization --db " + (dir / "m.ishotdb").string() + " --out " + (dir / "r").string();
  r = run_ishot(eval);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("give --scans DIR... and/or --query-clouds"), std::string::npos) << r.out;
  // Queries without poses have no truth to be judged by.
  r = run_ishot(eval + " --query-clouds " + (balm / "scans").string() + " --cloud-format pcd");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--query-clouds needs --query-poses FILE"), std::string::npos) << r.out;
}

}  // namespace
