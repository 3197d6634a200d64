#pragma once
// The descriptor evaluation of the paper's Sec. IV-B / Table II / Fig. 7 (`ishot
// eval-descriptors`, docs/descriptor-evaluation.md): a map (a recorded drive, or posed clouds)
// cut into places, every place and every query described once per descriptor, each query row
// matched to its two nearest map rows, and precision-recall over the NNDR tau. Setup errors throw
// InputError (or the readers' typed errors) before any work.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "localizer/eval/descriptor_eval.hpp"
#include "localizer/features/extract.hpp"
#include "localizer/places/path_places.hpp"
#include "localizer/places/place_cut.hpp"
#include "workflow/eval/queries.hpp"

namespace ishot::workflow {

struct DescriptorEvalConfig {
  std::string map;                   // a recorded mapping drive folder, or ...
  PosedCloudOptions map_clouds;      // ... posed clouds (--clouds, --poses, ...)
  localizer::PathPlaceConfig path;   // their places (spacing, window)
  localizer::PlaceCutConfig places;  // a recording's places (spacing, time window)
  QueryInputs queries;               // the format options apply to the map clouds too
  std::string descriptors = "ishot,ishot-c,shot,fpfh,usc";  // comma-separated names
  std::string intensity;         // LUT YAML, for ishot-c (recordings only)
  float intensity_scale = 0.0f;  // 0: 100 for a recording map, the map's own for clouds
  double tp_radius_m = 5.0;      // true positive: matched place within this of the truth
  localizer::FeatureConfig features;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::filesystem::path out;  // results folder (created)
};

// Per descriptor and query set: the records and the costs.
struct DescriptorSetResult {
  std::vector<localizer::QueryRecord> records;
  std::size_t scans = 0;
  std::size_t keypoints = 0;  // summed over scans
  double time_s = 0.0;        // description + matching, summed over scans
  localizer::PrCurve curve;
  struct PerScan {
    int scan = 0;
    std::size_t reachable_places = 0;  // place centres within the TP radius: 0 = no TP possible
    double nearest_place_m = 0.0;
    std::size_t queries = 0, true_positives = 0;  // at tau <= 1
  };
  std::vector<PerScan> per_scan;
};

struct DescriptorResult {
  localizer::DescriptorName name;
  std::size_t rows = 0;                   // map rows (descriptors of all places)
  std::vector<DescriptorSetResult> sets;  // parallel to DescriptorEvalResults::sets
};

struct DescriptorEvalResults {
  std::vector<DescriptorResult> descriptors;  // in the order asked for
  std::vector<std::string> sets;
  std::size_t places = 0;
  std::size_t shot = SIZE_MAX;  // the index of SHOT, the reference of rel_auc_vs_shot
  // What was run, for results.json's tp_radius_m and settings: the config, and the feature
  // settings as used (the intensity scale resolved for the map).
  DescriptorEvalConfig config;
  localizer::FeatureConfig features;
};

// Describes the map and the queries; progress and a summary on stderr.
[[nodiscard]] DescriptorEvalResults run_descriptor_eval(const DescriptorEvalConfig& config);

// {"descriptors": {NAME: {SET: {auc, rel_auc_vs_shot, time_per_scan_s, curve: [[recall,
// precision, tau], ...]}}}}; `full` adds per set the counts, sizes and per-scan records, and the
// places and the settings at the top (results.json).
[[nodiscard]] std::string descriptor_results_json(const DescriptorEvalResults& results, bool full);

// OUT/pr_SET.csv and pr_SET.png per query set, and results.json.
void write_descriptor_results(const DescriptorEvalResults& results,
                              const std::filesystem::path& out);

// The paper's Table II: AUC, AUC relative to SHOT, time per scan, keypoints, queries, map rows.
void print_descriptor_table(const DescriptorEvalResults& results, std::FILE* out);

}  // namespace ishot::workflow
