#pragma once
// The place-recognition evaluation of the paper's Sec. V-C / Table III (`ishot eval-localization`,
// docs/localization.md): every query localized against a place database by each pipeline asked
// for, judged against its ground truth, and reported as a table, results.json, a per-scan CSV
// and a stage profile per pipeline. Setup errors throw InputError (or the readers' typed errors)
// before any scan is localized.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "localizer/baselines/gestalt_voting.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/voting/voter.hpp"
#include "workflow/eval/queries.hpp"
#include "workflow/localize_setup.hpp"

namespace ishot::workflow {

// The pipelines of Table III that are implemented (docs/localization-baselines.md).
inline constexpr const char* kEvalPipelines[] = {"ishot-voting", "shot-global", "gestalt-voting",
                                                 "delight"};

struct LocalizationEvalConfig {
  std::string db, model, intensity;  // the map's files (model empty: plain vote counting)
  QueryInputs queries;
  std::filesystem::path out;  // results folder (created)
  std::vector<std::string> pipelines{"ishot-voting"};
  double success_radius_m = 3.0;  // success: localized within this of the truth (paper: 3 m)
  localizer::LocalizerConfig localizer = default_localizer_config();
  localizer::VoterConfig voter;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  localizer::GestaltSearch gestalt_search = localizer::GestaltSearch::kBruteForce;
  bool plots = false;           // OUT/plots/PIPELINE_SET_scan_NNN.png of failed and wrong scans
  bool verify_nearest = false;  // ishot-voting verifies the places nearest the truth instead
};

struct ScanResult {
  std::string pipeline, set;
  int scan = 0;
  localizer::LocalizeResult r;
  double translation_error_m = 0, rotation_error_deg = 0;
  double coverage = NAN;  // share of the scan's points the map has seen (MapCoverage)
  bool success = false;   // localized and within success_radius_m
  bool wrong = false;     // localized, but farther than success_radius_m from the truth
};

struct LocalizationEvalResults {
  std::vector<std::string> pipelines;  // result keys; --verify-nearest renames ishot-voting
  std::vector<std::string> sets;       // in the order given
  std::vector<ScanResult> scans;       // per query, per pipeline
  double time_budget_ms = 0.0;         // what the times were measured under (0 = unbounded)

  // The results of one pipeline, of one set or (set null) of all.
  [[nodiscard]] std::vector<const ScanResult*> of(const std::string& pipeline,
                                                  const std::string* set) const;
};

// Localizes every query with every pipeline; progress on stderr; writes the plots when asked.
[[nodiscard]] LocalizationEvalResults run_localization_eval(const LocalizationEvalConfig& config);

// {"pipelines": {KEY: {SET: {success_rate, mean_s, median_s, p90_s, p99_s, max_s,
// budget_exhausted, median_translation_error_m, median_rotation_error_deg, wrong_poses, scans,
// coverage: {BIN: {scans, success_rate, wrong_poses}}}, ..., overall}}, time_budget_ms}
[[nodiscard]] std::string localization_results_json(const LocalizationEvalResults& results);

// OUT/results.json, and per pipeline scans.csv and profile.png (ishot-voting) or
// scans-KEY.csv and profile-KEY.png (the others).
void write_localization_results(const LocalizationEvalResults& results,
                                const std::filesystem::path& out);

// The paper's Table III, one block of rows per pipeline, then success by coverage bin.
void print_localization_table(const LocalizationEvalResults& results, std::FILE* out);

}  // namespace ishot::workflow
