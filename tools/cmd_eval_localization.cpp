// ishot eval-localization: the place-recognition evaluation of the paper's Sec. V-C / Table III
// on static test scans with ground truth (docs/localization.md).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "config/mount_yaml.hpp"
#include "localizer/baselines/delight.hpp"
#include "localizer/baselines/gestalt_voting.hpp"
#include "localizer/baselines/shot_global.hpp"
#include "localizer/eval/map_coverage.hpp"
#include "platform/clock.hpp"
#include "platform/statistics.hpp"
#include "platform/worker_pool.hpp"
#include "report/bar_chart.hpp"
#include "report/line_plot.hpp"
#include "tools/commands.hpp"
#include "tools/localize_options.hpp"
#include "tools/posed_cloud_options.hpp"
#include "tools/replay_options.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/pictures.hpp"

namespace ishot::tools {

namespace {

namespace fs = std::filesystem;

struct Options {
  std::string db, model, intensity, out;
  std::vector<std::string> scans;
  workflow::PosedCloudOptions
      query;  // --query-clouds, --query-poses, --query-frame-ids, --query-only
  workflow::CloudFormatOptions format;
  std::string query_name;  // the cloud queries' set key (default: the folder's name)
  double success_radius_m = 3.0;
  uint64_t seed = 1;
  LocalizeOptions localize;  // --xi, --max-candidates
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool json = false;
  bool plots = false;
  bool verify_nearest = false;
  std::vector<std::string> pipelines{"ishot-voting"};
  std::string gestalt_search = "brute-force";
};

// The pipelines of the paper's Table III that are implemented (docs/localization-baselines.md).
constexpr std::array<const char*, 4> kPipelines{"ishot-voting", "shot-global", "gestalt-voting",
                                                "delight"};

// --verify-nearest (a diagnostic, not a pipeline): instead of the voter's, the candidates are the
// places nearest the scan's ground truth, nearest first. A scan that fails this way fails in
// verification (place content, SHOT, grouping, ICP); one that succeeds here but not with the
// voter fails in the voting. Decided once a batch is voted, so verification starts at once.
class NearestPlacesVoter final : public localizer::PlaceVoter {
 public:
  explicit NearestPlacesVoter(const localizer::PlaceDbView& db) : rejected_(db.place_count()) {
    for (std::size_t p = 0; p < db.place_count(); ++p) {
      centres_.push_back(db.T_world_base(p).translation());
    }
  }
  void set_truth(const Eigen::Vector3d& position_m) { truth_ = position_m; }
  void reset() override {
    std::fill(rejected_.begin(), rejected_.end(), uint8_t{0});
    voted_ = false;
  }
  void add_votes(std::span<const localizer::PlaceVote> /*votes*/) override { voted_ = true; }
  [[nodiscard]] bool decided() const override { return voted_; }
  void reject(uint32_t place) override {
    if (place < rejected_.size()) rejected_[place] = 1;
  }
  void candidates(std::size_t max_candidates,
                  std::vector<localizer::PlaceScore>& out) const override {
    out.clear();
    for (uint32_t p = 0; p < centres_.size(); ++p) {
      if (rejected_[p] == 0) out.push_back({p, 1.0});
    }
    const auto nearer = [this](const localizer::PlaceScore& a, const localizer::PlaceScore& b) {
      return (centres_[a.place] - truth_).squaredNorm() <
             (centres_[b.place] - truth_).squaredNorm();
    };
    const std::size_t keep = std::min(max_candidates, out.size());
    std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(keep), out.end(),
                      nearer);
    out.resize(keep);
  }

 private:
  std::vector<Eigen::Vector3d> centres_;
  std::vector<uint8_t> rejected_;
  Eigen::Vector3d truth_ = Eigen::Vector3d::Zero();
  bool voted_ = false;
};

// One query with its ground truth: a static scan of a recorded set, or a posed cloud.
struct Query {
  std::string set;
  int scan = 0;  // the scan's number in its set, or the cloud's frame number
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::function<workflow::ScanCloud()> load;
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

using Json = nlohmann::ordered_json;  // keys in the order written; NaN is written as null

double share(std::size_t part, std::size_t whole) {
  return whole == 0 ? NAN : static_cast<double>(part) / static_cast<double>(whole);
}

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

// {success_rate, mean_s, median_s, p90_s, p99_s, max_s, budget_exhausted,
// median_translation_error_m, median_rotation_error_deg, wrong_poses, scans, coverage}; the
// errors are medians over the successful scans (null when none).
Json summary_json(const std::vector<const ScanResult*>& rs) {
  std::vector<double> time_s, t_err, r_err;
  std::size_t ok = 0, wrong = 0, exhausted = 0;
  double total_s = 0.0;
  for (const ScanResult* s : rs) {
    time_s.push_back(s->r.time_ms.total * 1e-3);
    total_s += time_s.back();
    if (s->wrong) ++wrong;
    if (s->r.budget_exhausted) ++exhausted;
    if (s->success) {
      ++ok;
      t_err.push_back(s->translation_error_m);
      r_err.push_back(s->rotation_error_deg);
    }
  }
  Json j;
  j["success_rate"] = share(ok, rs.size());
  j["mean_s"] = rs.empty() ? NAN : total_s / static_cast<double>(rs.size());
  j["median_s"] = platform::median(time_s);
  j["p90_s"] = platform::percentile(time_s, 0.9);
  j["p99_s"] = platform::percentile(time_s, 0.99);
  j["max_s"] = platform::percentile(time_s, 1.0);
  j["budget_exhausted"] = exhausted;
  j["median_translation_error_m"] = platform::median(t_err);
  j["median_rotation_error_deg"] = platform::median(r_err);
  j["wrong_poses"] = wrong;
  j["scans"] = rs.size();
  j["coverage"] = coverage_json(rs);
  return j;
}

// RESULTS_DIR/profile.png, the paper's Fig. 8 (profiled performance in ms) per scan set: one bar
// per set and one for all scans, each segment a stage's mean localize() time over those scans.
void write_profile_png(const fs::path& path, const std::vector<std::string>& sets,
                       const std::vector<ScanResult>& results) {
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
    report::BarRow row{label, std::vector<double>(kStages.size(), 0.0)};
    std::size_t n = 0;
    for (const ScanResult& r : results) {
      if (set != nullptr && r.set != *set) continue;
      ++n;
      for (std::size_t k = 0; k < kStages.size(); ++k) {
        row.values[k] += r.r.time_ms.*kStages[k].second;
      }
    }
    if (n == 0) return;  // a set without scans has no mean
    for (double& v : row.values) v /= static_cast<double>(n);
    rows.push_back(std::move(row));
  };
  for (const std::string& set : sets) add_row(set, &set);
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

void run(const Options& o) {
  std::vector<std::string> pipelines;
  for (const std::string& p : o.pipelines) {
    if (std::find_if(kPipelines.begin(), kPipelines.end(), [&](const char* k) { return p == k; }) ==
        kPipelines.end()) {
      throw workflow::InputError("--pipelines: unknown pipeline \"" + p +
                                 "\" (ishot-voting, shot-global, gestalt-voting, delight)");
    }
    if (std::find(pipelines.begin(), pipelines.end(), p) != pipelines.end()) {
      throw workflow::InputError("--pipelines: " + p + " given twice");
    }
    pipelines.push_back(p);
  }
  if (pipelines.empty()) throw workflow::InputError("--pipelines: give at least one");
  if (o.threads < 1 || o.threads > 256) throw workflow::InputError("--threads must be 1..256");
  if (!(o.success_radius_m > 0.0)) throw workflow::InputError("--success-radius-m must be > 0");
  platform::WorkerPool pool(platform::ThreadFactory{}, {o.threads, "ishot-evl", -1});
  localizer::LocalizerConfig config = o.localize.config;
  config.seed = o.seed;
  localizer::VoterConfig voter_config;
  voter_config.xi = o.localize.xi;
  workflow::LocalizeSetup setup(o.db, o.model, config, pool.size(), voter_config);
  const std::optional<calib::IntensityLut> lut =
      workflow::read_lut_for(setup.features, o.intensity);
  if (o.scans.empty() && o.query.clouds.empty()) {
    throw workflow::InputError(
        "give --scans DIR... and/or --query-clouds DIR with --query-poses FILE");
  }
  std::vector<std::string> sets;  // set keys, in the order given
  const auto add_set = [&sets](const std::string& name, const std::string& option) {
    if (std::find(sets.begin(), sets.end(), name) != sets.end()) {
      throw workflow::InputError(option + ": two sets named " + name +
                                 " (the folder name is the result key)");
    }
    sets.push_back(name);
  };
  std::vector<Query> queries;
  for (const std::string& s : o.scans) {
    const auto set =
        std::make_shared<const workflow::ScanSet>(workflow::read_scan_set(s, "--scans"));
    add_set(set->name, "--scans");
    for (const workflow::GroundTruthScan& g : set->scans) {
      queries.push_back({set->name, g.scan, g.T_world_base, [set, g, &lut] {
                           return workflow::assemble_scan_cloud(
                               set->pcap(g), config::read_mount_yaml(set->mount(g)),
                               lut ? &*lut : nullptr);
                         }});
    }
  }
  if (!o.query.clouds.empty()) {
    if (lut) throw workflow::InputError("--intensity applies to recordings, not --query-clouds");
    add_set(workflow::query_set_name(o.query, o.query_name), "--query-clouds");
    const workflow::CloudFormat format = workflow::parse_cloud_format(o.format.cloud_format);
    for (const workflow::PosedCloudFile& c :
         workflow::list_posed_clouds(o.query, o.format, "query-")) {
      queries.push_back({sets.back(), static_cast<int>(c.frame), c.T_world_sensor,
                         workflow::posed_cloud_loader(c, format)});
    }
  }
  std::unique_ptr<NearestPlacesVoter> nearest;
  if (o.verify_nearest) {
    nearest = std::make_unique<NearestPlacesVoter>(setup.db.view());
    setup.localizer.reset();  // one voting database in memory at a time
    setup.localizer = std::make_unique<localizer::Localizer>(
        setup.db.view(), setup.features.features, setup.features.intensity, config, *nearest,
        pool.size());
  }
  // --verify-nearest replaces the voter of ishot-voting (and its JSON key).
  const auto key = [&](const std::string& p) {
    return p == "ishot-voting" && o.verify_nearest ? std::string("verify-nearest") : p;
  };
  const bool want_shot_global =
      std::find(pipelines.begin(), pipelines.end(), "shot-global") != pipelines.end();
  const bool want_delight =
      std::find(pipelines.begin(), pipelines.end(), "delight") != pipelines.end();
  std::unique_ptr<localizer::ShotGlobal> shot_global;
  if (want_shot_global) {
    localizer::ShotGlobalConfig sg;
    sg.localizer = config;
    shot_global =
        std::make_unique<localizer::ShotGlobal>(setup.db.view(), setup.features.features, sg);
  }
  std::unique_ptr<localizer::GestaltVoting> gestalt;
  if (std::find(pipelines.begin(), pipelines.end(), "gestalt-voting") != pipelines.end()) {
    // Every place described once (10 % of its voxels, Gestalt3D): the slow part of its setup.
    localizer::GestaltVotingConfig gv;
    gv.search = o.gestalt_search == "kd-tree" ? localizer::GestaltSearch::kKdTree
                                              : localizer::GestaltSearch::kBruteForce;
    const int64_t t0 = platform::monotonic_ns();
    gestalt =
        std::make_unique<localizer::GestaltVoting>(setup.db.view(), *setup.localizer, gv, pool);
    std::fprintf(stderr, "eval-localization: gestalt-voting map: %zu Gestalt3D rows in %.1f s\n",
                 gestalt->map_rows(), static_cast<double>(platform::monotonic_ns() - t0) * 1e-9);
  }
  std::unique_ptr<localizer::Delight> delight;  // made at the first scan (its sensor offset)
  const fs::path out_dir(o.out);
  fs::create_directories(out_dir);

  if (o.plots) fs::create_directories(out_dir / "plots");
  const localizer::MapCoverage coverage(setup.db.view());
  std::vector<ScanResult> results;
  for (std::size_t k = 0; k < queries.size(); ++k) {
    const Query& g = queries[k];
    const workflow::ScanCloud scan = g.load();
    const double covered = coverage.of(scan.cloud, scan.viewpoint, g.T_world_base);
    if (want_delight && !delight) {
      // The places' descriptors are centred on their sensor position: the map's place pose
      // times the mount's sensor offset, which the scan's viewpoint (base frame) is.
      delight = std::make_unique<localizer::Delight>(setup.db.view(), *setup.localizer,
                                                     scan.viewpoint, localizer::DelightConfig{});
    }
    for (const std::string& p : pipelines) {
      ScanResult s;
      s.pipeline = key(p);
      s.set = g.set;
      s.scan = g.scan;
      s.coverage = covered;
      if (p == "ishot-voting") {
        if (nearest) nearest->set_truth(g.T_world_base.translation());
        s.r =
            setup.localizer->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool);
      } else if (p == "shot-global") {
        s.r = shot_global->localize(scan.cloud, scan.viewpoint, pool);
      } else if (p == "gestalt-voting") {
        s.r = gestalt->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool);
      } else {
        s.r = delight->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool);
      }
      s.translation_error_m = (s.r.T_map_base.translation() - g.T_world_base.translation()).norm();
      s.rotation_error_deg =
          Eigen::AngleAxisd(s.r.T_map_base.linear().transpose() * g.T_world_base.linear()).angle() *
          180.0 / M_PI;
      s.success = s.r.success && s.translation_error_m <= o.success_radius_m;
      s.wrong = s.r.success && !s.success;
      if (o.plots && !s.success) {  // a failed or a wrong scan: what it saw against the map
        const std::string name = s.pipeline + "_" + g.set + "_" + workflow::scan_stem(g.scan);
        workflow::write_localize_picture(
            setup.db.view(), scan.cloud, s.r, g.T_world_base, out_dir / "plots" / (name + ".png"),
            s.pipeline + " " + g.set + " " + workflow::scan_stem(g.scan) +
                (s.wrong ? ": WRONG POSE" : ": NOT LOCALIZED"));
      }
      results.push_back(s);
    }
    std::fprintf(stderr, "\reval-localization: %s scan %d (%zu/%zu)", g.set.c_str(), g.scan, k + 1,
                 queries.size());
  }
  std::fprintf(stderr, "\n");

  // Per pipeline: scans.csv and profile.png for ishot-voting (as before the baselines),
  // scans-NAME.csv and profile-NAME.png for the others; one JSON key each.
  const auto of = [&](const std::string& pipeline, const std::string* set) {
    std::vector<const ScanResult*> out;
    for (const ScanResult& r : results) {
      if (r.pipeline == pipeline && (set == nullptr || r.set == *set)) out.push_back(&r);
    }
    return out;
  };
  Json j;
  j["pipelines"] = Json::object();
  for (const std::string& pipeline : pipelines) {
    const std::string name = key(pipeline);
    const bool main = pipeline == "ishot-voting";
    write_scans_csv(out_dir / (main ? std::string("scans.csv") : "scans-" + name + ".csv"),
                    of(name, nullptr));
    std::vector<ScanResult> mine_all;
    for (const ScanResult* r : of(name, nullptr)) mine_all.push_back(*r);
    write_profile_png(out_dir / (main ? std::string("profile.png") : "profile-" + name + ".png"),
                      sets, mine_all);
    Json& per_set = j["pipelines"][name] = Json::object();
    for (const std::string& set : sets) per_set[set] = summary_json(of(name, &set));
    per_set["overall"] = summary_json(of(name, nullptr));
  }
  // The budget the times and successes were measured under (0 = unbounded): with a budget they
  // depend on the machine.
  j["time_budget_ms"] = o.localize.config.time_budget_ms;
  const std::string text = j.dump() + "\n";
  {
    std::ofstream out(out_dir / "results.json");
    out << text;
    if (!out) throw std::runtime_error((out_dir / "results.json").string() + ": cannot write");
  }
  if (o.json) {
    std::fputs(text.c_str(), stdout);
    return;
  }
  // The paper's Table III, one block of rows per pipeline.
  std::printf("%-14s %-10s %6s %9s %6s %9s %9s %9s %9s %11s %11s\n", "pipeline", "set", "scans",
              "success", "wrong", "mean s", "median s", "p99 s", "max s", "med. err m",
              "med. err deg");
  const auto row = [](const std::string& pipeline, const std::string& name,
                      const std::vector<const ScanResult*>& rs) {
    std::vector<double> t, te, re;
    std::size_t ok = 0, wrong = 0;
    for (const ScanResult* s : rs) {
      t.push_back(s->r.time_ms.total * 1e-3);
      wrong += s->wrong ? 1 : 0;
      if (s->success) {
        ++ok;
        te.push_back(s->translation_error_m);
        re.push_back(s->rotation_error_deg);
      }
    }
    double mean = 0;
    for (double x : t) mean += x;
    std::printf("%-14s %-10s %6zu %8.1f%% %6zu %9.3f %9.3f %9.3f %9.3f %11.3f %11.3f\n",
                pipeline.c_str(), name.c_str(), rs.size(),
                100.0 * static_cast<double>(ok) / static_cast<double>(rs.size()), wrong,
                mean / static_cast<double>(t.size()), platform::median(t),
                platform::percentile(t, 0.99), platform::percentile(t, 1.0), platform::median(te),
                platform::median(re));
  };
  for (const std::string& p : pipelines) {
    const std::string name = key(p);
    for (const std::string& set : sets) row(name, set, of(name, &set));
    row(name, "overall", of(name, nullptr));
  }
  // Success by how much of each scan the map has seen (all sets together).
  std::printf(
      "\n%-14s %-10s %6s %9s %6s   (coverage: share of scan points within 0.3 m of the "
      "map at the true pose)\n",
      "pipeline", "coverage", "scans", "success", "wrong");
  for (const std::string& p : pipelines) {
    const std::string name = key(p);
    for (const CoverageBin& b : kCoverageBins) {
      std::size_t n = 0, ok = 0, wrong = 0;
      for (const ScanResult* s : of(name, nullptr)) {
        if (!in_bin(*s, b)) continue;
        ++n;
        ok += s->success ? 1 : 0;
        wrong += s->wrong ? 1 : 0;
      }
      if (n == 0) continue;
      std::printf("%-14s %-10s %6zu %8.1f%% %6zu\n", name.c_str(), b.name, n,
                  100.0 * static_cast<double>(ok) / static_cast<double>(n), wrong);
    }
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
  cmd->add_option("--db", o->db, "Place database (ishot build-map)")->required();
  cmd->add_option("--model", o->model,
                  "Voting model YAML (ishot fit-model); without it plain vote counting");
  cmd->add_option("--intensity", o->intensity,
                  "Intensity LUT YAML; required when the map uses ISHOT-C");
  cmd->add_option("--scans", o->scans,
                  "Scan set folders (scan_NNN.pcap, ground_truth.csv, mount.yaml); the folder "
                  "name is the set's key")
      ->expected(1, -1);
  add_posed_cloud_options(*cmd, o->query, "query-");
  add_cloud_format_options(*cmd, o->format);
  cmd->add_option("--query-name", o->query_name,
                  "The cloud queries' set key (default: the --query-clouds folder's name)");
  cmd->add_option("--success-radius-m", o->success_radius_m,
                  "Success: pose within this distance of the ground truth [m] (paper: 3)")
      ->capture_default_str();
  add_localize_options(*cmd, o->localize);
  cmd->add_option("--seed", o->seed, "Keypoint order seed")->capture_default_str();
  cmd->add_option("--threads", o->threads, "Worker threads")->capture_default_str();
  cmd->add_option("--out", o->out, "Results folder (created)")->required();
  cmd->add_option(
         "--pipelines", o->pipelines,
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
  cmd->add_flag("--plots", o->plots,
                "Also a top-down picture of every failed or wrong scan: OUT/plots/"
                "PIPELINE_SET_scan_NNN.png (the map around the truth, the accepted pose and the "
                "vote's top places; the scan at both poses; status, gates, refusals)");
  cmd->add_flag("--verify-nearest", o->verify_nearest,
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
