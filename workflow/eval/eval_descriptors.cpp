#include "workflow/eval/eval_descriptors.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "calib/trajectory.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "localizer/match/hamming_matcher.hpp"
#include "localizer/match/matcher.hpp"
#include "platform/clock.hpp"
#include "platform/worker_pool.hpp"
#include "workflow/cloud_map.hpp"

namespace ishot::workflow {

namespace {

namespace fs = std::filesystem;
using localizer::DescriptorKind;
using localizer::IntensityChannel;
using Json = nlohmann::ordered_json;  // keys in the order written; NaN is written as null

double seconds_since(int64_t start_ns) {
  return static_cast<double>(platform::monotonic_ns() - start_ns) * 1e-9;
}

// NBLD matched by its bits (Hamming, hamming_matcher.hpp) instead of as floats: the same rows
// and neighbours, tau = h1 / h2 (the float tau squared), and 22 popcounts a distance.
constexpr localizer::DescriptorName kNbldHamming{"nbld-hamming", DescriptorKind::kNbld,
                                                 IntensityChannel::kRaw};

// One descriptor's map rows and results.
struct DescriptorRun {
  DescriptorResult result;
  std::unique_ptr<localizer::DescriptorDatabase> db;  // float rows (every run but nbld-hamming)
  std::unique_ptr<localizer::HammingDatabase> bits;   // nbld-hamming's packed rows

  [[nodiscard]] std::size_t rows() const { return bits ? bits->size() : db->size(); }
  [[nodiscard]] const localizer::DatabaseEntry& entry(uint32_t row) const {
    return bits ? bits->entry(row) : db->entry(row);
  }
};

// --descriptors as runs, each known and named once.
std::vector<DescriptorRun> parse_descriptors(const std::string& names) {
  std::vector<DescriptorRun> runs;
  std::stringstream list(names);
  for (std::string name; std::getline(list, name, ',');) {
    if (name.empty()) continue;
    try {
      const localizer::DescriptorName& parsed =
          name == kNbldHamming.name ? kNbldHamming : localizer::parse_descriptor(name);
      for (const DescriptorRun& r : runs) {
        if (r.result.name.name == parsed.name)
          throw InputError("--descriptors: " + name + " twice");
      }
      runs.push_back({{parsed, 0, {}}, nullptr, nullptr});
    } catch (const std::invalid_argument& e) {
      throw InputError(std::string("--descriptors: ") + e.what());
    }
  }
  if (runs.empty()) throw InputError("--descriptors: no descriptor named");
  return runs;
}

// --intensity: the LUT that ishot-c needs, for recordings only.
std::optional<calib::IntensityLut> read_lut(const DescriptorEvalConfig& c,
                                            const std::vector<DescriptorRun>& runs) {
  std::optional<calib::IntensityLut> lut;
  if (!c.intensity.empty()) {
    require_file(c.intensity, "--intensity");
    lut = config::read_intensity_lut(c.intensity);
  }
  for (const DescriptorRun& r : runs) {
    if (r.result.name.intensity == IntensityChannel::kCalibrated && !lut) {
      const std::string name(r.result.name.name);
      throw InputError("--descriptors includes " + name +
                       ", which needs calibrated intensity: pass --intensity intensity.yaml (made "
                       "by ishot calibrate-intensity on the calibration drive, "
                       "docs/intensity-calibration.md), or leave " +
                       name + " out of --descriptors");
    }
  }
  if (lut && !c.map_clouds.clouds.empty()) {
    throw InputError("--intensity applies to recordings (per-beam LUT), not to --clouds");
  }
  return lut;
}

// The knobs of this run, so that a results.json says what it measured: tp_radius_m and
// settings {...}.
Json settings_json(const DescriptorEvalConfig& c, const localizer::FeatureConfig& features) {
  const localizer::IssConfig& iss = features.iss;
  const auto setting = [](double v) {  // the configs are float: 1.2, not 1.20000005
    char text[32];
    std::snprintf(text, sizeof text, "%.7g", v);
    return std::strtod(text, nullptr);
  };
  Json s;
  s["place_spacing_m"] = setting(c.places.spacing_m);
  if (c.map.empty()) {
    s["place_window_m"] = setting(c.path.window_m);
  } else {
    s["place_half_window_s"] = setting(static_cast<double>(c.places.half_window_ns) * 1e-9);
  }
  s["iss_non_max_radius_m"] = setting(iss.non_max_radius_m);
  s["iss_border_radius_m"] = setting(iss.border_radius_m);
  s["iss_min_l3_over_l1"] = setting(iss.min_l3_over_l1);
  s["iss_density_radius_m"] = setting(iss.density_radius_m);
  s["intensity_weight"] = setting(features.ishot.intensity_weight);
  s["intensity_scale"] = setting(features.ishot.intensity_scale);
  s["calibrated_intensity_scale"] = setting(features.calibrated_intensity_scale);
  return {{"tp_radius_m", setting(c.tp_radius_m)}, {"settings", s}};
}

// The map's places (world frame) with the sensor position each was seen from.
struct MapPlaces {
  std::vector<localizer::Place> places;
  std::vector<Eigen::Vector3f> viewpoints;
  unsigned long long points = 0;  // assembled or read, before the voxel grid
  float intensity_scale = 0.0f;   // clouds: the map's own ISHOT scale (recordings: unused)
};

// A recorded mapping drive cut into places along its trajectory (paper Sec. III-B).
MapPlaces read_recording_map(const DescriptorEvalConfig& c, const calib::IntensityLut* lut) {
  const fs::path map_dir(c.map);
  const calib::MountModel mount = config::read_mount_yaml(map_dir / "mount.yaml");
  const calib::Trajectory trajectory = calib::read_tum(map_dir / "trajectory.tum");
  std::fprintf(stderr, "eval-descriptors: assembling the map drive %s\n",
               (map_dir / "drive.pcap").c_str());
  MapDrive drive = cut_map_drive(map_dir / "drive.pcap", mount, trajectory, lut, c.places);
  if (drive.points == 0) throw InputError("--map: the drive assembled no points");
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
MapPlaces read_cloud_map(const DescriptorEvalConfig& c) {
  const CloudFormatOptions& format = c.queries.format;
  const std::vector<PosedCloudFile> clouds = list_posed_clouds(c.map_clouds, format, "");
  const CloudSequence sequence =
      file_sequence(clouds, parse_cloud_format(format.cloud_format), c.map_clouds.clouds);
  std::vector<Eigen::Vector3d> positions;
  for (const Eigen::Isometry3d& T : sequence.T_world_sensor) positions.push_back(T.translation());
  MapPlaces map;
  map.intensity_scale = cloud_intensity_scale(sequence);
  for (const localizer::PathPlace& plan : localizer::plan_path_places(positions, c.path)) {
    // Each cloud cut at the 40 m of a recording's places around its own sensor.
    localizer::Place place = read_path_place(sequence, plan, CloudMapConfig{}.range_m);
    place.id = static_cast<uint32_t>(map.places.size());
    map.points += place.cloud.size();
    map.viewpoints.push_back(clouds[plan.centre].T_world_sensor.translation().cast<float>());
    map.places.push_back(std::move(place));
  }
  return map;
}

// Every place prepared once and described with each descriptor into its map rows.
void describe_places(const MapPlaces& map, bool calibrated,
                     const localizer::FeatureConfig& features, platform::WorkerPool& pool,
                     std::vector<DescriptorRun>& runs, std::size_t& place_keypoints) {
  localizer::FeatureConfig place_features = features;
  place_features.max_range_m = 0.0f;  // the place cut already dropped measurements beyond 40 m
  localizer::PreparedCloud prepared;
  localizer::DescriptorBlock block;
  for (std::size_t i = 0; i < map.places.size(); ++i) {
    const localizer::Place& place = map.places[i];
    std::fprintf(stderr, "\reval-descriptors: describing place %zu/%zu", i + 1, map.places.size());
    if (place.cloud.empty()) continue;
    localizer::prepare_cloud(
        place.cloud,
        calibrated ? std::span<const float>(place.intensity_calibrated) : std::span<const float>(),
        map.viewpoints[i], place_features, pool, prepared);
    place_keypoints += prepared.keypoints.size();
    for (DescriptorRun& r : runs) {
      localizer::describe(prepared, r.result.name.kind, r.result.name.intensity, place_features,
                          pool, block);
      if (r.bits) {
        r.bits->add_place(block, place.id);
      } else {
        r.db->add_place(block, place.id);
      }
    }
  }
  std::fprintf(stderr, "\n");
}

// One query against every descriptor's map rows: its records and costs in set `s`.
class QueryMatcher {
 public:
  QueryMatcher(const MapPlaces& map, const localizer::FeatureConfig& features, double tp_radius_m,
               platform::WorkerPool& pool)
      : map_(map),
        features_(features),
        tp_radius_m_(tp_radius_m),
        pool_(pool),
        matcher_(localizer::MatcherConfig{}, pool.size()) {}

  // Returns whether the scan's assembly flagged a problem.
  bool evaluate(const Query& g, std::size_t s, std::vector<DescriptorRun>& runs) {
    const ScanCloud scan = g.load();
    localizer::prepare_cloud(scan.cloud, scan.intensity_calibrated, scan.viewpoint, features_,
                             pool_, prepared_);
    const Eigen::Vector3d truth = g.T_world_base.translation();
    std::size_t reachable = 0;
    double nearest_m = std::numeric_limits<double>::infinity();
    for (const localizer::Place& place : map_.places) {
      const double d = (place.T_world_base.translation() - truth).norm();
      reachable += d <= tp_radius_m_ ? 1 : 0;
      nearest_m = std::min(nearest_m, d);
    }
    for (DescriptorRun& r : runs) {
      DescriptorSetResult& result = r.result.sets[s];
      const int64_t t0 = platform::monotonic_ns();
      localizer::describe(prepared_, r.result.name.kind, r.result.name.intensity, features_, pool_,
                          block_);
      if (r.bits) {
        localizer::match_hamming(*r.bits, block_, pool_, matches_);
      } else {
        matcher_.match(*r.db, block_, pool_, matches_);
      }
      result.time_s += seconds_since(t0);
      result.scans += 1;
      result.keypoints += block_.rows();
      DescriptorSetResult::PerScan mine{g.scan, reachable, nearest_m, 0, 0};
      for (std::size_t q = 0; q < block_.rows(); ++q) {
        if (block_.status(q) != localizer::FeatureStatus::kOk || !matches_[q].valid()) continue;
        const localizer::Place& matched = map_.places[r.entry(matches_[q].best).place_id];
        const bool tp = (matched.T_world_base.translation() - truth).norm() <= tp_radius_m_;
        result.records.push_back({matches_[q].tau(), tp});
        mine.queries += 1;
        mine.true_positives += tp ? 1 : 0;
      }
      result.per_scan.push_back(mine);
    }
    return !scan.report.ok();
  }

 private:
  const MapPlaces& map_;
  const localizer::FeatureConfig& features_;
  double tp_radius_m_;
  platform::WorkerPool& pool_;
  localizer::Matcher matcher_;
  localizer::PreparedCloud prepared_;
  localizer::DescriptorBlock block_;
  std::vector<localizer::Match2> matches_;
};

}  // namespace

DescriptorEvalResults run_descriptor_eval(const DescriptorEvalConfig& c) {
  // --- Inputs, all checked before any work.
  const bool map_from_clouds = !c.map_clouds.clouds.empty();
  if (map_from_clouds == !c.map.empty()) {
    throw InputError("give either --map DIR or --clouds DIR with --poses FILE");
  }
  if (!map_from_clouds) {
    const fs::path map_dir(c.map);
    require_file(map_dir / "drive.pcap", "--map");
    require_file(map_dir / "trajectory.tum", "--map");
    require_file(map_dir / "mount.yaml", "--map");
  }
  std::vector<DescriptorRun> runs = parse_descriptors(c.descriptors);
  const std::optional<calib::IntensityLut> lut = read_lut(c, runs);
  if (c.threads < 1 || c.threads > 256) throw InputError("--threads must be 1..256");
  if (!(c.tp_radius_m > 0.0)) throw InputError("--tp-radius-m must be > 0");
  const std::vector<QuerySet> sets = read_query_sets(c.queries, lut ? &*lut : nullptr);
  const int64_t map_start_ns = platform::monotonic_ns();
  const MapPlaces map =
      map_from_clouds ? read_cloud_map(c) : read_recording_map(c, lut ? &*lut : nullptr);
  const double map_assembly_s = seconds_since(map_start_ns);
  fs::create_directories(c.out);
  localizer::FeatureConfig features = c.features;
  // Raw VLP-16 bytes keep the paper's 100; clouds of any sensor get their map's own scale.
  if (c.intensity_scale > 0.0f) {
    features.ishot.intensity_scale = c.intensity_scale;
  } else if (map_from_clouds) {
    features.ishot.intensity_scale = map.intensity_scale;
  }
  platform::WorkerPool pool(platform::ThreadFactory{}, {c.threads, "ishot-eval", -1});

  // --- Database: every place prepared once, described with each descriptor.
  for (DescriptorRun& r : runs) {
    if (r.result.name.name == kNbldHamming.name) {
      r.bits = std::make_unique<localizer::HammingDatabase>();
    } else {
      r.db = std::make_unique<localizer::DescriptorDatabase>(
          localizer::descriptor_dims(r.result.name.kind, features));
    }
    r.result.sets.resize(sets.size());
  }
  std::size_t place_keypoints = 0;
  describe_places(map, lut.has_value(), features, pool, runs, place_keypoints);

  // --- Queries: every static scan in its base frame, prepared once, each descriptor matched.
  QueryMatcher matcher(map, features, c.tp_radius_m, pool);
  std::size_t flagged_scans = 0;
  for (std::size_t s = 0; s < sets.size(); ++s) {
    for (std::size_t k = 0; k < sets[s].queries.size(); ++k) {
      std::fprintf(stderr, "\reval-descriptors: %s scan %zu/%zu", sets[s].name.c_str(), k + 1,
                   sets[s].queries.size());
      flagged_scans += matcher.evaluate(sets[s].queries[k], s, runs) ? 1 : 0;
    }
    std::fprintf(stderr, "\n");
  }

  DescriptorEvalResults results;
  for (const QuerySet& set : sets) results.sets.push_back(set.name);
  results.places = map.places.size();
  results.config = c;
  results.features = features;
  for (DescriptorRun& r : runs) {
    if (r.result.name.kind == DescriptorKind::kShot) results.shot = results.descriptors.size();
    for (DescriptorSetResult& set : r.result.sets) {
      set.curve = localizer::precision_recall(set.records);
    }
    r.result.rows = r.rows();
    results.descriptors.push_back(std::move(r.result));
  }
  std::fprintf(stderr,
               "eval-descriptors: %zu places from %llu map points (%.1f s); %zu place keypoints; "
               "%zu flagged scans; results in %s\n",
               map.places.size(), map.points, map_assembly_s, place_keypoints, flagged_scans,
               c.out.c_str());
  return results;
}

namespace {

std::optional<double> rel_auc_vs_shot(const DescriptorEvalResults& results,
                                      const DescriptorResult& d, std::size_t set) {
  if (results.shot >= results.descriptors.size()) return std::nullopt;
  return localizer::relative_auc(d.sets[set].curve.auc,
                                 results.descriptors[results.shot].sets[set].curve.auc);
}

}  // namespace

std::string descriptor_results_json(const DescriptorEvalResults& results, bool full) {
  Json j;
  Json& descriptors = j["descriptors"] = Json::object();
  for (const DescriptorResult& d : results.descriptors) {
    Json& per_set = descriptors[std::string(d.name.name)] = Json::object();
    for (std::size_t s = 0; s < results.sets.size(); ++s) {
      const DescriptorSetResult& r = d.sets[s];
      const std::optional<double> rel = rel_auc_vs_shot(results, d, s);
      Json& e = per_set[results.sets[s]];
      e["auc"] = r.curve.auc;
      e["rel_auc_vs_shot"] = rel ? Json(*rel) : Json(nullptr);
      e["time_per_scan_s"] = r.scans > 0 ? r.time_s / static_cast<double>(r.scans) : 0.0;
      if (full) {
        e["scans"] = r.scans;
        e["keypoints_per_scan"] =
            r.scans > 0 ? static_cast<double>(r.keypoints) / static_cast<double>(r.scans) : 0.0;
        e["queries"] = r.curve.queries;
        e["true_positives"] = r.curve.true_positives;
        e["db_size"] = d.rows;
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
    j["places"] = results.places;
    const Json settings = settings_json(results.config, results.features);
    for (const auto& [key, value] : settings.items()) j[key] = value;
  }
  return j.dump() + "\n";
}

void write_descriptor_results(const DescriptorEvalResults& results, const fs::path& out) {
  for (std::size_t s = 0; s < results.sets.size(); ++s) {
    std::vector<localizer::NamedCurve> curves;
    for (const DescriptorResult& d : results.descriptors) {
      curves.push_back({std::string(d.name.name), d.sets[s].curve});
    }
    localizer::write_pr_csv(out / ("pr_" + results.sets[s] + ".csv"), curves);
    localizer::write_pr_png(out / ("pr_" + results.sets[s] + ".png"),
                            "PRECISION-RECALL, " + results.sets[s], curves);
  }
  const fs::path json = out / "results.json";
  std::ofstream file(json);
  file << descriptor_results_json(results, true);
  if (!file) throw std::runtime_error(json.string() + ": cannot write");
}

void print_descriptor_table(const DescriptorEvalResults& results, std::FILE* out) {
  std::fprintf(out, "%-13s %-10s %8s %10s %12s %10s %9s %8s\n", "descriptor", "set", "AUC",
               "rel.AUC", "time/scan s", "kp/scan", "queries", "db rows");
  for (const DescriptorResult& d : results.descriptors) {
    for (std::size_t s = 0; s < results.sets.size(); ++s) {
      const DescriptorSetResult& x = d.sets[s];
      const std::optional<double> rel = rel_auc_vs_shot(results, d, s);
      char rel_text[32] = "-";
      if (rel) std::snprintf(rel_text, sizeof rel_text, "%+.2f%%", 100.0 * *rel);
      std::fprintf(
          out, "%-13s %-10s %8.4f %10s %12.3f %10.1f %9zu %8zu\n", std::string(d.name.name).c_str(),
          results.sets[s].c_str(), x.curve.auc, rel_text, x.time_s / static_cast<double>(x.scans),
          static_cast<double>(x.keypoints) / static_cast<double>(x.scans), x.curve.queries, d.rows);
    }
  }
}

}  // namespace ishot::workflow
