// ishot eval-descriptors: the descriptor evaluation of the paper's Sec. IV-B / Table II / Fig. 7
// on a map drive and static test scans (docs/descriptor-evaluation.md;
// workflow/eval/eval_descriptors).
#include <cstdio>
#include <memory>

#include "tools/commands.hpp"
#include "tools/posed_cloud_options.hpp"
#include "workflow/eval/eval_descriptors.hpp"

namespace ishot::tools {

namespace {

struct Options {
  workflow::DescriptorEvalConfig eval;
  bool json = false;
};

void run(const Options& o) {
  const workflow::DescriptorEvalResults results = workflow::run_descriptor_eval(o.eval);
  workflow::write_descriptor_results(results, o.eval.out);
  if (o.json) {
    std::fputs(workflow::descriptor_results_json(results, false).c_str(), stdout);
  } else {
    workflow::print_descriptor_table(results, stdout);
  }
}

}  // namespace

void add_eval_descriptors_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "eval-descriptors",
      "Descriptor evaluation of the ISHOT paper (Sec. IV-B, Table II, Fig. 7): the map drive is "
      "cut into places along its trajectory (5 m apart, +-5 s of points, 0.4 m voxels), every "
      "place and every static scan gets ISS-BR keypoints once and each descriptor (radius 7 m) "
      "on them; every ok query descriptor is matched to its two nearest database rows (exact "
      "Euclidean; nbld-hamming: Hamming), tau = NNDR (eq. 4), true positive when the nearest row's "
      "place centre is "
      "within 5 m of the scan's ground truth. Precision-recall over tau <= t for t = 0.5..1 "
      "(0.01 steps, extended down to the smallest tau), AUC = trapezoid area (fractions). "
      "Writes RESULTS_DIR/pr_<set>.csv, pr_<set>.png, results.json; exit code 2 on bad input");
  cmd->add_option("--map", o->eval.map,
                  "Map folder: drive.pcap, trajectory.tum (T_world_base), mount.yaml; or the "
                  "map from posed clouds (--clouds with --poses)");
  add_posed_cloud_options(*cmd, o->eval.map_clouds, "");
  cmd->add_option(
         "--scans", o->eval.queries.scans,
         "Scan set folders (each: scan_NNN.pcap, ground_truth.csv, and scan_NNN.mount.yaml "
         "or else the set's mount.yaml); the folder name is the set's key")
      ->expected(1, -1);
  add_posed_cloud_options(*cmd, o->eval.queries.clouds, "query-");
  cmd->add_option("--query-name", o->eval.queries.clouds_name,
                  "The cloud queries' set key (default: the --query-clouds folder's name)");
  add_cloud_format_options(*cmd, o->eval.queries.format);
  cmd->add_option(
         "--descriptors", o->eval.descriptors,
         "Comma-separated, from shot, ishot, ishot-c, fpfh, usc, gestalt3d, nbld (its bits "
         "matched as floats, as the paper does) and nbld-hamming (the same bits matched "
         "by Hamming distance, tau = h1 / h2)")
      ->capture_default_str();
  cmd->add_option("--intensity", o->eval.intensity,
                  "Intensity LUT YAML (ishot calibrate-intensity --out) for ishot-c's calibrated "
                  "intensity; required when ishot-c is evaluated");
  cmd->add_option("--threads", o->eval.threads,
                  "Worker threads for description and matching (default: the machine's cores)")
      ->capture_default_str();
  cmd->add_option("--tp-radius-m", o->eval.tp_radius_m,
                  "True positive: matched place centre within this distance of the ground truth "
                  "[m] (paper: 5)")
      ->capture_default_str();
  cmd->add_option_function<float>(
         "--place-spacing-m",
         [o](float m) {
           o->eval.places.spacing_m = m;
           o->eval.path.spacing_m = m;
         },
         "Travelled distance between place centres [m] (default 5; --clouds: with "
         "--place-window-m > 0)")
      ->check(CLI::Range(0.1, 1000.0));
  cmd->add_option("--place-window-m", o->eval.path.window_m,
                  "--clouds: each place merges the clouds within this path distance of its centre "
                  "[m]; 0 = one place per cloud")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  cmd->add_option_function<double>(
      "--place-window-s",
      [o](double s) { o->eval.places.half_window_ns = static_cast<int64_t>(s * 1e9); },
      "A place takes the points within +- this of its centre's time [s] (default 5)");
  cmd->add_option("--iss-non-max-m", o->eval.features.iss.non_max_radius_m,
                  "ISS non-maximum suppression radius [m]")
      ->capture_default_str();
  cmd->add_option("--iss-border-m", o->eval.features.iss.border_radius_m,
                  "ISS-BR boundary test radius [m]; 0 = plain ISS")
      ->capture_default_str();
  cmd->add_option("--iss-min-l3-over-l1", o->eval.features.iss.min_l3_over_l1,
                  "ISS flatness floor l3 >= this * l1; 0 = off (PCL)")
      ->capture_default_str();
  cmd->add_option("--iss-density-m", o->eval.features.iss.density_radius_m,
                  "ISS density-weight radius [m]; 0 = unweighted scatter (PCL)")
      ->capture_default_str();
  cmd->add_option("--intensity-weight", o->eval.features.ishot.intensity_weight,
                  "ISHOT: weight w of the intensity half (shape half sqrt(1 - w^2)), 0..1")
      ->capture_default_str();
  cmd->add_option("--intensity-scale", o->eval.intensity_scale,
                  "ISHOT: raw intensity difference mapped to the histogram's edge [intensity "
                  "units] (default: 100 for a recording's VLP-16 bytes; for --clouds the 99.9th "
                  "percentile of the map's intensities)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--calibrated-intensity-scale", o->eval.features.calibrated_intensity_scale,
                  "ISHOT-C: calibrated intensity difference mapped to the histogram's edge")
      ->capture_default_str();
  cmd->add_option("--out", o->eval.out, "Results folder (created)")->required();
  cmd->add_flag("--json", o->json,
                "Print {\"descriptors\": {NAME: {SET: {auc, rel_auc_vs_shot, time_per_scan_s, "
                "curve: [[recall, precision, tau], ...]}}}} on stdout instead of the table");
  cmd->callback([o] {
    try {
      run(*o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "\nishot eval-descriptors: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
