// ishot eval-descriptors: the descriptor evaluation of the paper's Sec. IV-B / Table II / Fig. 7
// on a map drive and static test scans (docs/descriptor-evaluation.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "calib/intensity_lut.hpp"
#include "calib/trajectory.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "localizer/eval/descriptor_eval.hpp"
#include "localizer/features/extract.hpp"
#include "localizer/match/hamming_matcher.hpp"
#include "localizer/match/matcher.hpp"
#include "localizer/places/place_cut.hpp"
#include "pipeline/scan_assembler.hpp"
#include "platform/clock.hpp"
#include "platform/worker_pool.hpp"
#include "tools/commands.hpp"
#include "tools/posed_cloud_options.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::tools {

namespace {

namespace fs = std::filesystem;
using localizer::DescriptorKind;
using localizer::IntensityChannel;

constexpr const char* kDefaultDescriptors = "ishot,ishot-c,shot,fpfh,usc";

// Setup errors of this command: printed with the command's name, exit code 2.
using EvalInputError = workflow::InputError;

double seconds_since(int64_t start_ns) {
  return static_cast<double>(platform::monotonic_ns() - start_ns) * 1e-9;
}

// One query with its ground truth: a static scan of a recorded set, or a posed cloud.
struct Query {
  int scan = 0;  // the scan's number in its set, or the cloud's frame number
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::function<workflow::ScanCloud()> load;
};
struct QuerySet {
  std::string name;  // the result key
  std::vector<Query> queries;
};

// Per descriptor and scan set: the records and the costs.
struct SetResult {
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

// NBLD matched by its bits (Hamming, hamming_matcher.hpp) instead of as floats: the same rows
// and neighbours, tau = h1 / h2 (the float tau squared), and 22 popcounts a distance.
constexpr localizer::DescriptorName kNbldHamming{"nbld-hamming", DescriptorKind::kNbld,
                                                 IntensityChannel::kRaw};

struct DescriptorRun {
  localizer::DescriptorName name;
  std::unique_ptr<localizer::DescriptorDatabase> db;  // float rows (every run but nbld-hamming)
  std::unique_ptr<localizer::HammingDatabase> bits;   // nbld-hamming's packed rows
  std::size_t db_keypoints = 0;                       // keypoints of all places (ok or not)
  double db_time_s = 0.0;                             // describing the places
  std::vector<SetResult> sets;                        // parallel to the scan sets

  [[nodiscard]] std::size_t rows() const { return bits ? bits->size() : db->size(); }
};

using Json = nlohmann::ordered_json;  // keys in the order written; NaN is written as null

// The JSON document; `full` adds the counts and sizes (results.json), without them it is the
// --json schema {"descriptors": {NAME: {SET: {auc, rel_auc_vs_shot, time_per_scan_s, curve}}}}.
Json results_json(const std::vector<DescriptorRun>& runs, const std::vector<QuerySet>& sets,
                  const DescriptorRun* shot, std::size_t places, bool full,
                  const Json& settings = {}) {
  Json j;
  Json& descriptors = j["descriptors"] = Json::object();
  for (const DescriptorRun& run : runs) {
    Json& per_set = descriptors[std::string(run.name.name)] = Json::object();
    for (std::size_t s = 0; s < sets.size(); ++s) {
      const SetResult& r = run.sets[s];
      const auto rel = shot != nullptr
                           ? localizer::relative_auc(r.curve.auc, shot->sets[s].curve.auc)
                           : std::nullopt;
      Json& e = per_set[sets[s].name];
      e["auc"] = r.curve.auc;
      e["rel_auc_vs_shot"] = rel ? Json(*rel) : Json(nullptr);
      e["time_per_scan_s"] = r.scans > 0 ? r.time_s / static_cast<double>(r.scans) : 0.0;
      if (full) {
        e["scans"] = r.scans;
        e["keypoints_per_scan"] =
            r.scans > 0 ? static_cast<double>(r.keypoints) / static_cast<double>(r.scans) : 0.0;
        e["queries"] = r.curve.queries;
        e["true_positives"] = r.curve.true_positives;
        e["db_size"] = run.rows();
        e["per_scan"] = Json::array();
        for (const auto& x : r.per_scan) {
          e["per_scan"].push_back({{"scan", x.scan},
                                   {"reachable_places", x.reachable_places},
                                   {"nearest_place_m", x.nearest_place_m},
                                   {"queries", x.queries},
                                   {"true_positives", x.true_positives}});
        }
      }
      e["curve"] = Json::array();
      for (const auto& p : r.curve.points) e["curve"].push_back({p.recall, p.precision, p.tau});
    }
  }
  if (full) {
    j["places"] = places;
    for (const auto& [key, value] : settings.items()) j[key] = value;
  }
  return j;
}

struct Options {
  std::string map;                         // a recorded mapping drive, or ...
  workflow::PosedCloudOptions map_clouds;  // ... posed clouds (--clouds, --poses, ...)
  localizer::PathPlaceConfig path;         // their places (--place-spacing-m, --place-window-m)
  std::vector<std::string> scans;          // recorded query sets, and/or ...
  workflow::PosedCloudOptions query;       // ... posed query clouds (--query-clouds, ...)
  std::string query_name;
  workflow::CloudFormatOptions format;
  float intensity_scale = 0.0f;  // 0: 100 for a recording map, the map's own for clouds
  std::string descriptors = kDefaultDescriptors;
  std::string intensity;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string out;
  bool json = false;
  double tp_radius_m = 5.0;
  // Experiment knobs (docs/descriptor-evaluation.md, "Why the small scenario does not show the
  // paper's ordering"); defaults = the library's.
  localizer::PlaceCutConfig places;
  localizer::FeatureConfig features;
};

// The knobs of this run, so that a results.json says what it measured: tp_radius_m and
// settings {...}.
Json settings_json(const Options& o, const localizer::FeatureConfig& features) {
  const localizer::IssConfig& iss = features.iss;
  const auto setting = [](double v) {  // the configs are float: 1.2, not 1.20000005
    char text[32];
    std::snprintf(text, sizeof text, "%.7g", v);
    return std::strtod(text, nullptr);
  };
  Json s;
  s["place_spacing_m"] = setting(o.places.spacing_m);
  if (o.map.empty()) {
    s["place_window_m"] = setting(o.path.window_m);
  } else {
    s["place_half_window_s"] = setting(static_cast<double>(o.places.half_window_ns) * 1e-9);
  }
  s["iss_non_max_radius_m"] = setting(iss.non_max_radius_m);
  s["iss_border_radius_m"] = setting(iss.border_radius_m);
  s["iss_min_l3_over_l1"] = setting(iss.min_l3_over_l1);
  s["iss_density_radius_m"] = setting(iss.density_radius_m);
  s["intensity_weight"] = setting(features.ishot.intensity_weight);
  s["intensity_scale"] = setting(features.ishot.intensity_scale);
  s["calibrated_intensity_scale"] = setting(features.calibrated_intensity_scale);
  return {{"tp_radius_m", setting(o.tp_radius_m)}, {"settings", s}};
}

// The map's places (world frame) with the sensor position each was seen from.
struct MapPlaces {
  std::vector<localizer::Place> places;
  std::vector<Eigen::Vector3f> viewpoints;
  unsigned long long points = 0;  // assembled or read, before the voxel grid
  float intensity_scale = 0.0f;   // clouds: the map's own ISHOT scale (recordings: unused)
};

// A recorded mapping drive cut into places along its trajectory (paper Sec. III-B).
MapPlaces read_recording_map(const Options& o, const calib::IntensityLut* lut) {
  const fs::path map_dir(o.map);
  const calib::MountModel mount = config::read_mount_yaml(map_dir / "mount.yaml");
  const calib::Trajectory trajectory = calib::read_tum(map_dir / "trajectory.tum");
  std::fprintf(stderr, "eval-descriptors: assembling the map drive %s\n",
               (map_dir / "drive.pcap").c_str());
  workflow::MapDrive drive =
      workflow::cut_map_drive(map_dir / "drive.pcap", mount, trajectory, lut, o.places);
  if (drive.points == 0) throw EvalInputError("--map: the drive assembled no points");
  MapPlaces map;
  map.points = drive.points;
  map.places = std::move(drive.places);
  const Eigen::Vector3d sensor_in_base = mount.T_base_mount.translation();
  for (const localizer::Place& place : map.places) {
    map.viewpoints.push_back((place.T_world_base * sensor_in_base).cast<float>());
  }
  return map;
}

// Posed clouds cut into places along their path (as build-map --clouds), ids = indices.
MapPlaces read_cloud_map(const Options& o) {
  const std::vector<workflow::PosedCloudFile> clouds =
      workflow::list_posed_clouds(o.map_clouds, o.format, "");
  const workflow::CloudSequence sequence = workflow::file_sequence(
      clouds, workflow::parse_cloud_format(o.format.cloud_format), o.map_clouds.clouds);
  std::vector<Eigen::Vector3d> positions;
  for (const Eigen::Isometry3d& T : sequence.T_world_sensor) positions.push_back(T.translation());
  MapPlaces map;
  map.intensity_scale = workflow::cloud_intensity_scale(sequence);
  for (const localizer::PathPlace& plan : localizer::plan_path_places(positions, o.path)) {
    // Each cloud cut at the 40 m of a recording's places around its own sensor.
    localizer::Place place =
        workflow::read_path_place(sequence, plan, workflow::CloudMapConfig{}.range_m);
    place.id = static_cast<uint32_t>(map.places.size());
    map.points += place.cloud.size();
    map.viewpoints.push_back(clouds[plan.centre].T_world_sensor.translation().cast<float>());
    map.places.push_back(std::move(place));
  }
  return map;
}

// --scans and --query-clouds as query sets, every file checked.
std::vector<QuerySet> read_query_sets(const Options& o, const calib::IntensityLut* lut) {
  std::vector<QuerySet> sets;
  const auto add_set = [&](const std::string& name, const std::string& option) {
    for (const QuerySet& other : sets) {
      if (other.name == name) {
        throw EvalInputError(option + ": two sets named " + name +
                             " (the folder name is the result key)");
      }
    }
    sets.push_back({name, {}});
    return &sets.back();
  };
  for (const std::string& s : o.scans) {
    const auto set =
        std::make_shared<const workflow::ScanSet>(workflow::read_scan_set(s, "--scans"));
    QuerySet* q = add_set(set->name, "--scans");
    for (const workflow::GroundTruthScan& g : set->scans) {
      q->queries.push_back({g.scan, g.T_world_base, [set, g, lut] {
                              return workflow::assemble_scan_cloud(
                                  set->pcap(g), config::read_mount_yaml(set->mount(g)), lut);
                            }});
    }
  }
  if (!o.query.clouds.empty()) {
    QuerySet* q = add_set(workflow::query_set_name(o.query, o.query_name), "--query-clouds");
    const workflow::CloudFormat format = workflow::parse_cloud_format(o.format.cloud_format);
    for (const workflow::PosedCloudFile& c :
         workflow::list_posed_clouds(o.query, o.format, "query-")) {
      q->queries.push_back(
          {static_cast<int>(c.frame), c.T_world_sensor, workflow::posed_cloud_loader(c, format)});
    }
  }
  if (sets.empty()) throw EvalInputError("give --scans and/or --query-clouds with --query-poses");
  return sets;
}

void run(const Options& o) {
  // --- Inputs, all checked before any work.
  const bool map_from_clouds = !o.map_clouds.clouds.empty();
  if (map_from_clouds == !o.map.empty()) {
    throw EvalInputError("give either --map DIR or --clouds DIR with --poses FILE");
  }
  if (!map_from_clouds) {
    const fs::path map_dir(o.map);
    workflow::require_file(map_dir / "drive.pcap", "--map");
    workflow::require_file(map_dir / "trajectory.tum", "--map");
    workflow::require_file(map_dir / "mount.yaml", "--map");
  }
  std::vector<DescriptorRun> runs;
  {
    std::stringstream list(o.descriptors);
    for (std::string name; std::getline(list, name, ',');) {
      if (name.empty()) continue;
      try {
        const localizer::DescriptorName& parsed =
            name == kNbldHamming.name ? kNbldHamming : localizer::parse_descriptor(name);
        for (const DescriptorRun& r : runs) {
          if (r.name.name == parsed.name) throw EvalInputError("--descriptors: " + name + " twice");
        }
        runs.push_back({parsed, nullptr, nullptr, 0, 0.0, {}});
      } catch (const std::invalid_argument& e) {
        throw EvalInputError(std::string("--descriptors: ") + e.what());
      }
    }
  }
  if (runs.empty()) throw EvalInputError("--descriptors: no descriptor named");
  std::optional<calib::IntensityLut> lut;
  if (!o.intensity.empty()) {
    workflow::require_file(o.intensity, "--intensity");
    lut = config::read_intensity_lut(o.intensity);
  }
  for (const DescriptorRun& r : runs) {
    if (r.name.intensity == IntensityChannel::kCalibrated && !lut) {
      throw EvalInputError(
          "--descriptors includes " + std::string(r.name.name) +
          ", which needs calibrated intensity: pass --intensity intensity.yaml (made by ishot "
          "calibrate-intensity on the calibration drive, docs/intensity-calibration.md), or "
          "leave " +
          std::string(r.name.name) + " out of --descriptors");
    }
  }
  if (o.threads < 1 || o.threads > 256) throw EvalInputError("--threads must be 1..256");
  if (!(o.tp_radius_m > 0.0)) throw EvalInputError("--tp-radius-m must be > 0");
  if (lut && (map_from_clouds || !o.query.clouds.empty())) {
    throw EvalInputError("--intensity applies to recordings (per-beam LUT), not to clouds");
  }
  const std::vector<QuerySet> sets = read_query_sets(o, lut ? &*lut : nullptr);
  const int64_t map_start_ns = platform::monotonic_ns();
  const MapPlaces map =
      map_from_clouds ? read_cloud_map(o) : read_recording_map(o, lut ? &*lut : nullptr);
  const std::vector<localizer::Place>& places = map.places;
  const double map_assembly_s = seconds_since(map_start_ns);
  const fs::path out_dir(o.out);
  fs::create_directories(out_dir);
  localizer::FeatureConfig features = o.features;
  // Raw VLP-16 bytes keep the paper's 100; clouds of any sensor get their map's own scale.
  if (o.intensity_scale > 0.0f) {
    features.ishot.intensity_scale = o.intensity_scale;
  } else if (map_from_clouds) {
    features.ishot.intensity_scale = map.intensity_scale;
  }
  localizer::FeatureConfig place_features = features;
  place_features.max_range_m = 0.0f;  // the place cut already dropped measurements beyond 40 m
  platform::WorkerPool pool(platform::ThreadFactory{}, {o.threads, "ishot-eval", -1});
  localizer::Matcher matcher(localizer::MatcherConfig{}, pool.size());

  // --- Database: every place prepared once, described with each descriptor.
  for (DescriptorRun& r : runs) {
    if (r.name.name == kNbldHamming.name) {
      r.bits = std::make_unique<localizer::HammingDatabase>();
    } else {
      r.db = std::make_unique<localizer::DescriptorDatabase>(
          localizer::descriptor_dims(r.name.kind, features));
    }
    r.sets.resize(sets.size());
  }
  localizer::PreparedCloud prepared;
  localizer::DescriptorBlock block;
  std::size_t place_keypoints = 0;
  for (std::size_t i = 0; i < places.size(); ++i) {
    const localizer::Place& place = places[i];
    std::fprintf(stderr, "\reval-descriptors: describing place %zu/%zu", i + 1, places.size());
    if (place.cloud.empty()) continue;
    const Eigen::Vector3f& viewpoint = map.viewpoints[i];
    localizer::prepare_cloud(
        place.cloud,
        lut ? std::span<const float>(place.intensity_calibrated) : std::span<const float>(),
        viewpoint, place_features, pool, prepared);
    place_keypoints += prepared.keypoints.size();
    for (DescriptorRun& r : runs) {
      const int64_t t0 = platform::monotonic_ns();
      localizer::describe(prepared, r.name.kind, r.name.intensity, place_features, pool, block);
      if (r.bits) {
        r.bits->add_place(block, place.id);
      } else {
        r.db->add_place(block, place.id);
      }
      r.db_keypoints += block.rows();
      r.db_time_s += seconds_since(t0);
    }
  }
  std::fprintf(stderr, "\n");

  // --- Queries: every static scan in its base frame, prepared once, each descriptor matched.
  std::vector<localizer::Match2> matches;
  std::size_t flagged_scans = 0;
  for (std::size_t s = 0; s < sets.size(); ++s) {
    const QuerySet& set = sets[s];
    for (std::size_t k = 0; k < set.queries.size(); ++k) {
      const Query& g = set.queries[k];
      std::fprintf(stderr, "\reval-descriptors: %s scan %zu/%zu", set.name.c_str(), k + 1,
                   set.queries.size());
      const workflow::ScanCloud scan = g.load();
      if (!scan.report.ok()) ++flagged_scans;
      localizer::prepare_cloud(scan.cloud, scan.intensity_calibrated, scan.viewpoint, features,
                               pool, prepared);
      const Eigen::Vector3d truth = g.T_world_base.translation();
      std::size_t reachable = 0;
      double nearest_m = std::numeric_limits<double>::infinity();
      for (const localizer::Place& place : places) {
        const double d = (place.T_world_base.translation() - truth).norm();
        reachable += d <= o.tp_radius_m ? 1 : 0;
        nearest_m = std::min(nearest_m, d);
      }
      for (DescriptorRun& r : runs) {
        SetResult& result = r.sets[s];
        const int64_t t0 = platform::monotonic_ns();
        localizer::describe(prepared, r.name.kind, r.name.intensity, features, pool, block);
        if (r.bits) {
          localizer::match_hamming(*r.bits, block, pool, matches);
        } else {
          matcher.match(*r.db, block, pool, matches);
        }
        result.time_s += seconds_since(t0);
        result.scans += 1;
        result.keypoints += block.rows();
        SetResult::PerScan mine{g.scan, reachable, nearest_m, 0, 0};
        for (std::size_t q = 0; q < block.rows(); ++q) {
          if (block.status(q) != localizer::FeatureStatus::kOk || !matches[q].valid()) continue;
          const localizer::DatabaseEntry& entry =
              r.bits ? r.bits->entry(matches[q].best) : r.db->entry(matches[q].best);
          const localizer::Place& matched = places[entry.place_id];
          const double d = (matched.T_world_base.translation() - truth).norm();
          result.records.push_back({matches[q].tau(), d <= o.tp_radius_m});
          mine.queries += 1;
          mine.true_positives += d <= o.tp_radius_m ? 1 : 0;
        }
        result.per_scan.push_back(mine);
      }
    }
    std::fprintf(stderr, "\n");
  }

  // --- Curves, files, output.
  const DescriptorRun* shot = nullptr;
  for (DescriptorRun& r : runs) {
    if (r.name.kind == DescriptorKind::kShot) shot = &r;
    for (SetResult& result : r.sets) result.curve = localizer::precision_recall(result.records);
  }
  for (std::size_t s = 0; s < sets.size(); ++s) {
    std::vector<localizer::NamedCurve> curves;
    for (const DescriptorRun& r : runs)
      curves.push_back({std::string(r.name.name), r.sets[s].curve});
    localizer::write_pr_csv(out_dir / ("pr_" + sets[s].name + ".csv"), curves);
    localizer::write_pr_png(out_dir / ("pr_" + sets[s].name + ".png"),
                            "PRECISION-RECALL, " + sets[s].name, curves);
  }
  {
    const fs::path json_path = out_dir / "results.json";
    std::ofstream out(json_path);
    out << results_json(runs, sets, shot, places.size(), true, settings_json(o, features)).dump()
        << "\n";
    if (!out) throw std::runtime_error(json_path.string() + ": cannot write");
  }
  std::fprintf(stderr,
               "eval-descriptors: %zu places from %llu map points (%.1f s); %zu place keypoints; "
               "%zu flagged scans; results in %s\n",
               places.size(), map.points, map_assembly_s, place_keypoints, flagged_scans,
               out_dir.c_str());
  if (o.json) {
    std::puts(results_json(runs, sets, shot, places.size(), false).dump().c_str());
    return;
  }
  std::printf("%-13s %-10s %8s %10s %12s %10s %9s %8s\n", "descriptor", "set", "AUC", "rel.AUC",
              "time/scan s", "kp/scan", "queries", "db rows");
  for (const DescriptorRun& r : runs) {
    for (std::size_t s = 0; s < sets.size(); ++s) {
      const SetResult& x = r.sets[s];
      const auto rel = shot != nullptr
                           ? localizer::relative_auc(x.curve.auc, shot->sets[s].curve.auc)
                           : std::nullopt;
      char rel_text[32] = "-";
      if (rel) std::snprintf(rel_text, sizeof rel_text, "%+.2f%%", 100.0 * *rel);
      std::printf("%-13s %-10s %8.4f %10s %12.3f %10.1f %9zu %8zu\n",
                  std::string(r.name.name).c_str(), sets[s].name.c_str(), x.curve.auc, rel_text,
                  x.time_s / static_cast<double>(x.scans),
                  static_cast<double>(x.keypoints) / static_cast<double>(x.scans), x.curve.queries,
                  r.rows());
    }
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
  cmd->add_option("--map", o->map,
                  "Map folder: drive.pcap, trajectory.tum (T_world_base), mount.yaml; or the "
                  "map from posed clouds (--clouds with --poses)");
  add_posed_cloud_options(*cmd, o->map_clouds, "");
  cmd->add_option(
         "--scans", o->scans,
         "Scan set folders (each: scan_NNN.pcap, ground_truth.csv, and scan_NNN.mount.yaml "
         "or else the set's mount.yaml); the folder name is the set's key")
      ->expected(1, -1);
  add_posed_cloud_options(*cmd, o->query, "query-");
  cmd->add_option("--query-name", o->query_name,
                  "The cloud queries' set key (default: the --query-clouds folder's name)");
  add_cloud_format_options(*cmd, o->format);
  cmd->add_option(
         "--descriptors", o->descriptors,
         "Comma-separated, from shot, ishot, ishot-c, fpfh, usc, gestalt3d, nbld (its bits "
         "matched as floats, as the paper does) and nbld-hamming (the same bits matched "
         "by Hamming distance, tau = h1 / h2)")
      ->capture_default_str();
  cmd->add_option("--intensity", o->intensity,
                  "Intensity LUT YAML (ishot calibrate-intensity --out) for ishot-c's calibrated "
                  "intensity; required when ishot-c is evaluated");
  cmd->add_option("--threads", o->threads,
                  "Worker threads for description and matching (default: the machine's cores)")
      ->capture_default_str();
  cmd->add_option("--tp-radius-m", o->tp_radius_m,
                  "True positive: matched place centre within this distance of the ground truth "
                  "[m] (paper: 5)")
      ->capture_default_str();
  cmd->add_option_function<float>(
         "--place-spacing-m",
         [o](float m) {
           o->places.spacing_m = m;
           o->path.spacing_m = m;
         },
         "Travelled distance between place centres [m] (default 5; --clouds: with "
         "--place-window-m > 0)")
      ->check(CLI::Range(0.1, 1000.0));
  cmd->add_option("--place-window-m", o->path.window_m,
                  "--clouds: each place merges the clouds within this path distance of its centre "
                  "[m]; 0 = one place per cloud")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  cmd->add_option_function<double>(
      "--place-window-s",
      [o](double s) { o->places.half_window_ns = static_cast<int64_t>(s * 1e9); },
      "A place takes the points within +- this of its centre's time [s] (default 5)");
  cmd->add_option("--iss-non-max-m", o->features.iss.non_max_radius_m,
                  "ISS non-maximum suppression radius [m]")
      ->capture_default_str();
  cmd->add_option("--iss-border-m", o->features.iss.border_radius_m,
                  "ISS-BR boundary test radius [m]; 0 = plain ISS")
      ->capture_default_str();
  cmd->add_option("--iss-min-l3-over-l1", o->features.iss.min_l3_over_l1,
                  "ISS flatness floor l3 >= this * l1; 0 = off (PCL)")
      ->capture_default_str();
  cmd->add_option("--iss-density-m", o->features.iss.density_radius_m,
                  "ISS density-weight radius [m]; 0 = unweighted scatter (PCL)")
      ->capture_default_str();
  cmd->add_option("--intensity-weight", o->features.ishot.intensity_weight,
                  "ISHOT: weight w of the intensity half (shape half sqrt(1 - w^2)), 0..1")
      ->capture_default_str();
  cmd->add_option("--intensity-scale", o->intensity_scale,
                  "ISHOT: raw intensity difference mapped to the histogram's edge [intensity "
                  "units] (default: 100 for a recording's VLP-16 bytes; for --clouds the 99.9th "
                  "percentile of the map's intensities)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--calibrated-intensity-scale", o->features.calibrated_intensity_scale,
                  "ISHOT-C: calibrated intensity difference mapped to the histogram's edge")
      ->capture_default_str();
  cmd->add_option("--out", o->out, "Results folder (created)")->required();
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
