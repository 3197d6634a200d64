#include "workflow/eval/eval_localization.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <utility>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "localizer/baselines/delight.hpp"
#include "localizer/baselines/shot_global.hpp"
#include "localizer/eval/map_coverage.hpp"
#include "platform/clock.hpp"
#include "platform/statistics.hpp"
#include "platform/worker_pool.hpp"
#include "report/bar_chart.hpp"
#include "report/line_plot.hpp"
#include "workflow/eval/nearest_places_voter.hpp"
#include "workflow/pictures.hpp"

namespace ishot::workflow {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;  // keys in the order written; NaN is written as null

// The coverage bins of the results (MapCoverage): [min, max) shares, the top one closed.
struct CoverageBin {
  const char* name;
  double min, max;
};
constexpr std::array<CoverageBin, 4> kCoverageBins{
    {{">=90%", 0.9, 1.01}, {"70-90%", 0.7, 0.9}, {"50-70%", 0.5, 0.7}, {"<50%", -1.0, 0.5}}};
bool in_bin(const ScanResult& s, const CoverageBin& b) {
  return s.coverage >= b.min && s.coverage < b.max;
}

double share(std::size_t part, std::size_t whole) {
  return whole == 0 ? NAN : static_cast<double>(part) / static_cast<double>(whole);
}

// The pipelines asked for, each known and named once.
std::vector<std::string> checked_pipelines(const std::vector<std::string>& asked) {
  std::vector<std::string> pipelines;
  for (const std::string& p : asked) {
    if (std::find_if(std::begin(kEvalPipelines), std::end(kEvalPipelines),
                     [&](const char* k) { return p == k; }) == std::end(kEvalPipelines)) {
      std::string known;
      for (const char* k : kEvalPipelines) known += (known.empty() ? "" : ", ") + std::string(k);
      throw InputError("--pipelines: unknown pipeline \"" + p + "\" (" + known + ")");
    }
    if (std::find(pipelines.begin(), pipelines.end(), p) != pipelines.end()) {
      throw InputError("--pipelines: " + p + " given twice");
    }
    pipelines.push_back(p);
  }
  if (pipelines.empty()) throw InputError("--pipelines: give at least one");
  return pipelines;
}

bool wants(const std::vector<std::string>& pipelines, const char* name) {
  return std::find(pipelines.begin(), pipelines.end(), name) != pipelines.end();
}

// Every pipeline asked for over one map: ishot-voting's localizer (with the nearest-places voter
// under --verify-nearest) and the baselines.
class Pipelines {
 public:
  Pipelines(const LocalizationEvalConfig& c, const std::vector<std::string>& pipelines,
            platform::WorkerPool& pool)
      : setup_(c.db, c.model, c.localizer, pool.size(), c.voter) {
    if (c.verify_nearest) {
      nearest_ = std::make_unique<NearestPlacesVoter>(setup_.db.view());
      setup_.localizer.reset();  // one voting database in memory at a time
      setup_.localizer = std::make_unique<localizer::Localizer>(
          setup_.db.view(), setup_.features.features, setup_.features.intensity, c.localizer,
          *nearest_, pool.size());
    }
    if (wants(pipelines, "shot-global")) {
      localizer::ShotGlobalConfig sg;
      sg.localizer = c.localizer;
      shot_global_ =
          std::make_unique<localizer::ShotGlobal>(setup_.db.view(), setup_.features.features, sg);
    }
    if (wants(pipelines, "gestalt-voting")) {
      // Every place described once (10 % of its voxels, Gestalt3D): the slow part of its setup.
      localizer::GestaltVotingConfig gv;
      gv.search = c.gestalt_search;
      const int64_t t0 = platform::monotonic_ns();
      gestalt_ =
          std::make_unique<localizer::GestaltVoting>(setup_.db.view(), *setup_.localizer, gv, pool);
      std::fprintf(stderr, "eval-localization: gestalt-voting map: %zu Gestalt3D rows in %.1f s\n",
                   gestalt_->map_rows(), static_cast<double>(platform::monotonic_ns() - t0) * 1e-9);
    }
  }

  [[nodiscard]] const LocalizeSetup& setup() const { return setup_; }

  localizer::LocalizeResult localize(const std::string& p, const ScanCloud& scan,
                                     const Query& query, platform::WorkerPool& pool) {
    if (p == "ishot-voting") {
      if (nearest_) nearest_->set_truth(query.T_world_base.translation());
      return setup_.localizer->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint,
                                        pool);
    }
    if (p == "shot-global") return shot_global_->localize(scan.cloud, scan.viewpoint, pool);
    if (p == "gestalt-voting") {
      return gestalt_->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool);
    }
    if (!delight_) {
      // The places' descriptors are centred on their sensor position: the map's place pose
      // times the mount's sensor offset, which the scan's viewpoint (base frame) is.
      delight_ = std::make_unique<localizer::Delight>(setup_.db.view(), *setup_.localizer,
                                                      scan.viewpoint, localizer::DelightConfig{});
    }
    return delight_->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool);
  }

 private:
  LocalizeSetup setup_;
  std::unique_ptr<NearestPlacesVoter> nearest_;
  std::unique_ptr<localizer::ShotGlobal> shot_global_;
  std::unique_ptr<localizer::GestaltVoting> gestalt_;
  std::unique_ptr<localizer::Delight> delight_;  // made at the first scan (its sensor offset)
};

// The errors of a localization against its truth, and whether it succeeded or is wrong.
void judge(const Eigen::Isometry3d& T_world_base, double success_radius_m, ScanResult& s) {
  s.translation_error_m = (s.r.T_map_base.translation() - T_world_base.translation()).norm();
  s.rotation_error_deg =
      Eigen::AngleAxisd(s.r.T_map_base.linear().transpose() * T_world_base.linear()).angle() *
      180.0 / M_PI;
  s.success = s.r.success && s.translation_error_m <= success_radius_m;
  s.wrong = s.r.success && !s.success;
}

// --verify-nearest replaces the voter of ishot-voting (and its result key).
std::string result_key(const std::string& pipeline, bool verify_nearest) {
  return pipeline == "ishot-voting" && verify_nearest ? std::string("verify-nearest") : pipeline;
}

}  // namespace

std::vector<const ScanResult*> LocalizationEvalResults::of(const std::string& pipeline,
                                                           const std::string* set) const {
  std::vector<const ScanResult*> out;
  for (const ScanResult& r : scans) {
    if (r.pipeline == pipeline && (set == nullptr || r.set == *set)) out.push_back(&r);
  }
  return out;
}

LocalizationEvalResults run_localization_eval(const LocalizationEvalConfig& c) {
  const std::vector<std::string> pipelines = checked_pipelines(c.pipelines);
  if (c.threads < 1 || c.threads > 256) throw InputError("--threads must be 1..256");
  if (!(c.success_radius_m > 0.0)) throw InputError("--success-radius-m must be > 0");
  platform::WorkerPool pool(platform::ThreadFactory{}, {c.threads, "ishot-evl", -1});
  Pipelines run(c, pipelines, pool);
  const std::optional<calib::IntensityLut> lut = read_lut_for(run.setup().features, c.intensity);
  const std::vector<QuerySet> sets = read_query_sets(c.queries, lut ? &*lut : nullptr);
  fs::create_directories(c.out);
  if (c.plots) fs::create_directories(c.out / "plots");

  LocalizationEvalResults results;
  for (const std::string& p : pipelines)
    results.pipelines.push_back(result_key(p, c.verify_nearest));
  results.time_budget_ms = c.localizer.time_budget_ms;
  std::size_t done = 0, total = 0;
  for (const QuerySet& set : sets) total += set.queries.size();
  const localizer::MapCoverage coverage(run.setup().db.view());
  for (const QuerySet& set : sets) {
    results.sets.push_back(set.name);
    for (const Query& g : set.queries) {
      const ScanCloud scan = g.load();
      const double covered = coverage.of(scan.cloud, scan.viewpoint, g.T_world_base);
      for (const std::string& p : pipelines) {
        ScanResult s;
        s.pipeline = result_key(p, c.verify_nearest);
        s.set = set.name;
        s.scan = g.scan;
        s.coverage = covered;
        s.r = run.localize(p, scan, g, pool);
        judge(g.T_world_base, c.success_radius_m, s);
        if (c.plots && !s.success) {  // a failed or a wrong scan: what it saw against the map
          const std::string name = s.pipeline + "_" + set.name + "_" + scan_stem(g.scan);
          write_localize_picture(run.setup().db.view(), scan.cloud, s.r, g.T_world_base,
                                 c.out / "plots" / (name + ".png"),
                                 s.pipeline + " " + set.name + " " + scan_stem(g.scan) +
                                     (s.wrong ? ": WRONG POSE" : ": NOT LOCALIZED"));
        }
        results.scans.push_back(std::move(s));
      }
      std::fprintf(stderr, "\reval-localization: %s scan %d (%zu/%zu)", set.name.c_str(), g.scan,
                   ++done, total);
    }
  }
  std::fprintf(stderr, "\n");
  return results;
}

namespace {

// {BIN: {scans, success_rate, wrong_poses}, ...} over the scans whose coverage is known.
Json coverage_json(const std::vector<const ScanResult*>& rs) {
  Json j = Json::object();
  for (const CoverageBin& b : kCoverageBins) {
    std::size_t n = 0, ok = 0, wrong = 0;
    for (const ScanResult* s : rs) {
      if (!in_bin(*s, b)) continue;
      ++n;
      ok += s->success ? 1 : 0;
      wrong += s->wrong ? 1 : 0;
    }
    j[b.name] = {{"scans", n}, {"success_rate", share(ok, n)}, {"wrong_poses", wrong}};
  }
  return j;
}

// The figures of a group of scans: times [s], and the errors of the successes.
struct Summary {
  std::vector<double> time_s, translation_error_m, rotation_error_deg;
  std::size_t scans = 0, ok = 0, wrong = 0, exhausted = 0;
  double total_s = 0.0;

  explicit Summary(const std::vector<const ScanResult*>& rs) : scans(rs.size()) {
    for (const ScanResult* s : rs) {
      time_s.push_back(s->r.time_ms.total * 1e-3);
      total_s += time_s.back();
      wrong += s->wrong ? 1 : 0;
      exhausted += s->r.budget_exhausted ? 1 : 0;
      if (s->success) {
        ++ok;
        translation_error_m.push_back(s->translation_error_m);
        rotation_error_deg.push_back(s->rotation_error_deg);
      }
    }
  }
  [[nodiscard]] double mean_s() const {
    return scans == 0 ? NAN : total_s / static_cast<double>(scans);
  }
};

// {success_rate, mean_s, median_s, p90_s, p99_s, max_s, budget_exhausted,
// median_translation_error_m, median_rotation_error_deg, wrong_poses, scans, coverage}; the
// errors are medians over the successful scans (null when none).
Json summary_json(const std::vector<const ScanResult*>& rs) {
  const Summary s(rs);
  Json j;
  j["success_rate"] = share(s.ok, s.scans);
  j["mean_s"] = s.mean_s();
  j["median_s"] = platform::median(s.time_s);
  j["p90_s"] = platform::percentile(s.time_s, 0.9);
  j["p99_s"] = platform::percentile(s.time_s, 0.99);
  j["max_s"] = platform::percentile(s.time_s, 1.0);
  j["budget_exhausted"] = s.exhausted;
  j["median_translation_error_m"] = platform::median(s.translation_error_m);
  j["median_rotation_error_deg"] = platform::median(s.rotation_error_deg);
  j["wrong_poses"] = s.wrong;
  j["scans"] = s.scans;
  j["coverage"] = coverage_json(rs);
  return j;
}

// The paper's Fig. 8 (profiled performance in ms) per scan set: one bar per set and one for all
// scans, each segment a stage's mean localize() time over those scans.
void write_profile_png(const fs::path& path, const LocalizationEvalResults& results,
                       const std::string& pipeline) {
  using Ms = localizer::StageTimesMs;
  constexpr std::array<std::pair<const char*, double Ms::*>, 6> kStages{
      {{"Prepare", &Ms::prepare},
       {"Describe", &Ms::describe},
       {"Match", &Ms::match},
       {"Vote", &Ms::vote},
       {"Verify", &Ms::verify},
       {"ICP", &Ms::icp}}};
  std::vector<report::BarKind> kinds;
  for (std::size_t k = 0; k < kStages.size(); ++k) {
    kinds.push_back({kStages[k].first, report::palette_colour(static_cast<int>(k))});
  }
  std::vector<report::BarRow> rows;
  const auto add_row = [&](const std::string& label, const std::string* set) {
    const std::vector<const ScanResult*> rs = results.of(pipeline, set);
    if (rs.empty()) return;  // a set without scans has no mean
    report::BarRow row{label, std::vector<double>(kStages.size(), 0.0)};
    for (const ScanResult* r : rs) {
      for (std::size_t k = 0; k < kStages.size(); ++k) {
        row.values[k] += r->r.time_ms.*kStages[k].second;
      }
    }
    for (double& v : row.values) v /= static_cast<double>(rs.size());
    rows.push_back(std::move(row));
  };
  for (const std::string& set : results.sets) add_row(set, &set);
  add_row("overall", nullptr);
  if (rows.empty()) return;
  report::BarChartConfig chart;
  chart.title = "Profiled performance (ms), mean per scan";
  chart.legend_columns = 3;
  chart.height_px = std::min(8000, 150 + 48 * static_cast<int>(rows.size()));
  report::write_bar_chart_png(path, chart, kinds, rows);
}

// The per-scan table with the stage profile (the paper's Fig. 8 data) of one pipeline.
void write_scans_csv(const fs::path& path, const std::vector<const ScanResult*>& results) {
  std::ofstream csv(path);
  csv << "set,scan,success,status,place_id,probability,translation_error_m,rotation_error_deg,"
         "icp_residual_m2,icp_fitness_m2,keypoints,described,decided,candidates,prepare_ms,"
         "describe_ms,match_ms,vote_ms,verify_ms,icp_ms,total_ms,icp_inlier_ratio,grouping_"
         "inliers,dense_fallback,searched,coverage,wrong,free_space_violation,refused_no_start,"
         "refused_probe,refused_icp,refused_residual,refused_degenerate,refused_free_space,"
         "icp_weakest_constraint,budget_exhausted\n";
  for (const ScanResult* r : results) {
    const ScanResult& s = *r;
    const auto& m = s.r.time_ms;
    csv << s.set << ',' << s.scan << ',' << (s.success ? 1 : 0) << ','
        << localizer::to_string(s.r.status) << ',' << s.r.place_id << ',' << s.r.probability << ','
        << s.translation_error_m << ',' << s.rotation_error_deg << ',' << s.r.icp_residual_m2 << ','
        << s.r.icp_fitness_m2 << ',' << s.r.keypoints << ',' << s.r.described << ','
        << (s.r.decided ? 1 : 0) << ',' << s.r.candidates_tried << ',' << m.prepare << ','
        << m.describe << ',' << m.match << ',' << m.vote << ',' << m.verify << ',' << m.icp << ','
        << m.total << ',' << s.r.icp_inlier_ratio << ',' << s.r.grouping_inliers << ','
        << (s.r.dense_fallback ? 1 : 0) << ',' << (s.r.searched ? 1 : 0) << ',' << s.coverage << ','
        << (s.wrong ? 1 : 0) << ',' << s.r.free_space_violation << ',' << s.r.refused.no_start
        << ',' << s.r.refused.probe << ',' << s.r.refused.icp << ',' << s.r.refused.residual << ','
        << s.r.refused.degenerate << ',' << s.r.refused.free_space << ','
        << s.r.icp_weakest_constraint << ',' << (s.r.budget_exhausted ? 1 : 0) << '\n';
  }
  if (!csv) throw std::runtime_error(path.string() + ": cannot write");
}

void print_row(std::FILE* out, const std::string& pipeline, const std::string& name,
               const std::vector<const ScanResult*>& rs) {
  const Summary s(rs);
  std::fprintf(out, "%-14s %-10s %6zu %8.1f%% %6zu %9.3f %9.3f %9.3f %9.3f %11.3f %11.3f\n",
               pipeline.c_str(), name.c_str(), s.scans, 100.0 * share(s.ok, s.scans), s.wrong,
               s.mean_s(), platform::median(s.time_s), platform::percentile(s.time_s, 0.99),
               platform::percentile(s.time_s, 1.0), platform::median(s.translation_error_m),
               platform::median(s.rotation_error_deg));
}

}  // namespace

std::string localization_results_json(const LocalizationEvalResults& results) {
  Json j;
  j["pipelines"] = Json::object();
  for (const std::string& pipeline : results.pipelines) {
    Json& per_set = j["pipelines"][pipeline] = Json::object();
    for (const std::string& set : results.sets)
      per_set[set] = summary_json(results.of(pipeline, &set));
    per_set["overall"] = summary_json(results.of(pipeline, nullptr));
  }
  // With a budget the times and successes depend on the machine.
  j["time_budget_ms"] = results.time_budget_ms;
  return j.dump() + "\n";
}

void write_localization_results(const LocalizationEvalResults& results, const fs::path& out) {
  for (const std::string& key : results.pipelines) {
    const bool main = key == "ishot-voting" || key == "verify-nearest";
    write_scans_csv(out / (main ? std::string("scans.csv") : "scans-" + key + ".csv"),
                    results.of(key, nullptr));
    write_profile_png(out / (main ? std::string("profile.png") : "profile-" + key + ".png"),
                      results, key);
  }
  const fs::path json = out / "results.json";
  std::ofstream file(json);
  file << localization_results_json(results);
  if (!file) throw std::runtime_error(json.string() + ": cannot write");
}

void print_localization_table(const LocalizationEvalResults& results, std::FILE* out) {
  std::fprintf(out, "%-14s %-10s %6s %9s %6s %9s %9s %9s %9s %11s %11s\n", "pipeline", "set",
               "scans", "success", "wrong", "mean s", "median s", "p99 s", "max s", "med. err m",
               "med. err deg");
  for (const std::string& p : results.pipelines) {
    for (const std::string& set : results.sets) print_row(out, p, set, results.of(p, &set));
    print_row(out, p, "overall", results.of(p, nullptr));
  }
  // Success by how much of each scan the map has seen (all sets together).
  std::fprintf(out,
               "\n%-14s %-10s %6s %9s %6s   (coverage: share of scan points within 0.3 m of the "
               "map at the true pose)\n",
               "pipeline", "coverage", "scans", "success", "wrong");
  for (const std::string& p : results.pipelines) {
    for (const CoverageBin& b : kCoverageBins) {
      std::vector<const ScanResult*> in;
      for (const ScanResult* s : results.of(p, nullptr)) {
        if (in_bin(*s, b)) in.push_back(s);
      }
      if (in.empty()) continue;
      const Summary s(in);
      std::fprintf(out, "%-14s %-10s %6zu %8.1f%% %6zu\n", p.c_str(), b.name, s.scans,
                   100.0 * share(s.ok, s.scans), s.wrong);
    }
  }
}

}  // namespace ishot::workflow
