// ishot eval-localization: the place-recognition evaluation of the paper's Sec. V-C / Table III
// on static test scans with ground truth (docs/localization.md; workflow/eval/eval_localization).
#include <cstdio>
#include <memory>
#include <string>

#include "tools/commands.hpp"
#include "tools/localize_options.hpp"
#include "tools/posed_cloud_options.hpp"
#include "workflow/eval/eval_localization.hpp"

namespace ishot::tools {

namespace {

struct Options {
  workflow::LocalizationEvalConfig eval;
  LocalizeOptions localize;  // --xi, --max-candidates, --time-budget-ms, ...
  uint64_t seed = 1;
  std::string gestalt_search = "brute-force";
  bool json = false;
};

void run(Options o) {
  o.eval.localizer = o.localize.config;
  o.eval.localizer.seed = o.seed;
  o.eval.voter.xi = o.localize.xi;
  o.eval.gestalt_search = o.gestalt_search == "kd-tree" ? localizer::GestaltSearch::kKdTree
                                                        : localizer::GestaltSearch::kBruteForce;
  const workflow::LocalizationEvalResults results = workflow::run_localization_eval(o.eval);
  workflow::write_localization_results(results, o.eval.out);
  if (o.json) {
    std::fputs(workflow::localization_results_json(results).c_str(), stdout);
  } else {
    workflow::print_localization_table(results, stdout);
  }
}

}  // namespace

void add_eval_localization_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "eval-localization",
      "Place-recognition evaluation (paper Sec. V-C, Table III): every static test scan "
      "localized against the database; success = localized with the pose within 3 m of the "
      "ground truth, wrong = localized farther than that; queries: recorded scan sets "
      "(--scans) and/or posed clouds (--query-clouds with --query-poses); per set and overall: "
      "success rate, wrong poses, mean, median, p90, p99 and max time per scan [s] "
      "(localize() wall clock, without reading the recording), median translation [m] and "
      "rotation [deg] error of the successes. Writes RESULTS_DIR/results.json and scans.csv "
      "(per scan, with the per-stage times [ms] and the scan's coverage: the share of its points "
      "within 0.3 m of the map's voxels at the true pose; results also binned by coverage) and "
      "profile.png (paper Fig. 8: per set and "
      "overall, the mean time [ms] of each stage - prepare, describe, match, vote, verify, icp - "
      "as one stacked bar); exit code 2 on bad input");
  cmd->add_option("--db", o->eval.db, "Place database (ishot build-map)")->required();
  cmd->add_option("--model", o->eval.model,
                  "Voting model YAML (ishot fit-model); without it plain vote counting");
  cmd->add_option("--intensity", o->eval.intensity,
                  "Intensity LUT YAML; required when the map uses ISHOT-C");
  cmd->add_option("--scans", o->eval.queries.scans,
                  "Scan set folders (scan_NNN.pcap, ground_truth.csv, mount.yaml); the folder "
                  "name is the set's key")
      ->expected(1, -1);
  add_posed_cloud_options(*cmd, o->eval.queries.clouds, "query-");
  add_cloud_format_options(*cmd, o->eval.queries.format);
  cmd->add_option("--query-name", o->eval.queries.clouds_name,
                  "The cloud queries' set key (default: the --query-clouds folder's name)");
  cmd->add_option("--success-radius-m", o->eval.success_radius_m,
                  "Success: pose within this distance of the ground truth [m] (paper: 3)")
      ->capture_default_str();
  add_localize_options(*cmd, o->localize);
  cmd->add_option("--seed", o->seed, "Keypoint order seed")->capture_default_str();
  cmd->add_option("--threads", o->eval.threads, "Worker threads")->capture_default_str();
  cmd->add_option("--out", o->eval.out, "Results folder (created)")->required();
  cmd->add_option(
         "--pipelines", o->eval.pipelines,
         "Comma-separated pipelines of the paper's Table III, run on the same scans: "
         "ishot-voting (ours), shot-global (SHOT keypoints against the whole map, K = 4, "
         "grouping, ICP), gestalt-voting (Bosse & Zlot: Gestalt3D at 10 % of the voxels, "
         "K = 10 votes per keypoint, the places above the log-normal threshold "
         "verified, at most 10), delight (DELIGHT intensity histograms: the 5 most "
         "similar places verified); one JSON key each; scans-NAME.csv and profile-NAME.png for "
         "the baselines (docs/localization-baselines.md)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--gestalt-search", o->gestalt_search,
                  "gestalt-voting's exact K-NN over the map rows: kd-tree or brute-force (same "
                  "neighbours; a speed choice, docs/localization-baselines.md)")
      ->check(CLI::IsMember({"kd-tree", "brute-force"}))
      ->capture_default_str();
  cmd->add_flag("--plots", o->eval.plots,
                "Also a top-down picture of every failed or wrong scan: OUT/plots/"
                "PIPELINE_SET_scan_NNN.png (the map around the truth, the accepted pose and the "
                "vote's top places; the scan at both poses; status, gates, refusals)");
  cmd->add_flag("--verify-nearest", o->eval.verify_nearest,
                "Diagnostic: verify the places nearest each scan's ground truth instead of the "
                "voter's candidates (separates voting from verification failures); JSON key "
                "\"verify-nearest\"");
  cmd->add_flag("--json", o->json,
                "Print {\"pipelines\": {\"ishot-voting\": {SET: {success_rate, mean_s, median_s, "
                "p90_s, p99_s, max_s, budget_exhausted, median_translation_error_m, "
                "median_rotation_error_deg, wrong_poses, scans, coverage: {\">=90%\": {scans, "
                "success_rate, wrong_poses}, ...}}, ..., overall}}, time_budget_ms}");
  cmd->callback([o] {
    try {
      run(*o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "\nishot eval-localization: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
