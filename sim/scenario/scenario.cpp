#include "sim/scenario/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <fstream>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "platform/thread.hpp"
#include "sim/scenario/occluders.hpp"
#include "sim/sensor/hash_random.hpp"
#include "sim/sensor/lidar.hpp"
#include "sim/world/render.hpp"

namespace ishot::sim {
namespace {

using calib::write_tum;
using config::write_intensity_lut;
using config::write_mount_yaml;

using Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;
constexpr int64_t kNsPerS = 1'000'000'000;

// Counts of a 400 m x 400 m site scaled to another area (density kept), never below `floor`.
int scaled(int count_400, double area_factor, int floor) {
  return std::max(floor, static_cast<int>(std::lround(count_400 * area_factor)));
}

WorldConfig world_for(double size_m) {
  WorldConfig w;
  w.size_x_m = w.size_y_m = size_m;
  const double f = size_m * size_m / (400.0 * 400.0);
  w.road_branch_count = scaled(w.road_branch_count, std::sqrt(f), 2);
  w.roadside_shed_count = scaled(w.roadside_shed_count, f, 3);
  w.container_row_count = scaled(w.container_row_count, f, 2);
  w.parked_vehicle_count = scaled(w.parked_vehicle_count, f, 4);
  w.sign_count = scaled(w.sign_count, f, 3);
  w.tree_stand_count = scaled(w.tree_stand_count, f, 2);
  w.bush_cluster_count = scaled(w.bush_cluster_count, f, 2);
  return w;
}

struct Scan {
  std::string set;  // "train", "gator", ...
  int index = 0;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  double yaw_rad = 0.0;
  double sensor_height_m = 0.0;  // pole set: height of the mount above the ground
  std::vector<Occluder> occluders;
  std::vector<RemovedBox> removed;  // the changed set: world objects gone since the mapping
  double packet_loss = 0.0, packet_reorder = 0.0;  // NetworkConfig's, for this scan
  bool dual_return = false;
};

struct Job {
  std::string name;  // relative path of the pcap
  std::filesystem::path pcap;
  const Scene* scene = nullptr;
  std::unique_ptr<Scene> own_base;  // under own_scene: the world without its removed objects
  std::unique_ptr<Scene> own_scene;
  Trajectory trajectory = Trajectory::constant(Eigen::Isometry3d::Identity());
  int64_t t_start_ns = 0;
  int64_t duration_ns = 0;
  RecordingConfig recording;
  RecordingSummary summary;
  double wall_s = 0.0;
  std::exception_ptr error;
};

// A point along the route `s` metres from its start.
Vector2d point_along(const std::vector<Vector2d>& route, double s, Vector2d* tangent) {
  for (std::size_t i = 1; i < route.size(); ++i) {
    const double step = (route[i] - route[i - 1]).norm();
    if (s <= step || i + 1 == route.size()) {
      const Vector2d t = (route[i] - route[i - 1]).normalized();
      if (tangent) *tangent = t;
      return route[i - 1] + t * std::min(s, step);
    }
    s -= step;
  }
  if (tangent) *tangent = Vector2d::UnitX();
  return route.front();
}

// Route rotated to start `s0` metres in and cut after `length` metres (wrapping around).
std::vector<Vector2d> sub_route(const std::vector<Vector2d>& route, double s0, double length) {
  const double total = polyline_length_m(route);
  std::vector<Vector2d> out;
  const double step = 2.0;
  for (double s = 0.0; s <= length; s += step)
    out.push_back(point_along(route, std::fmod(s0 + s, total), nullptr));
  return out;
}

// How far the mapping drive's LiDAR sees for the offroute set's visibility test [m]: the range
// cut of the places (paper Sec. IV-B).
constexpr double kRouteViewM = 40.0;
constexpr double kViewHeightM = 1.8;  // the mapping vehicle's sensor above the ground

class ScanSampler {
 public:
  ScanSampler(const World& world, const std::vector<Vector2d>& route, uint64_t seed)
      : world_(world), route_(route), length_(polyline_length_m(route)), seed_(seed) {
    for (double s = 0.0; s < length_; s += 2.0) samples_.push_back(point_along(route, s, nullptr));
  }

  // A free spot within `max_offset` of the route; `near_structure`: something within 3 m beyond
  // the clearance (the occlusion set stands next to buildings and stacks).
  Vector2d spot(const ScanSetConfig& set, uint64_t key, bool near_structure, bool hidden = false) {
    // A hidden spot: the least visible of the first kHiddenCandidates free ones, or the first
    // at most hidden_max_route_visibility (an open site has few places the route cannot see).
    constexpr int kHiddenCandidates = 200;
    double least_visible = 2.0;
    Vector2d least_visible_at = Vector2d::Zero();
    int candidates = 0;
    for (uint64_t attempt = 0; attempt < 20000; ++attempt) {
      const uint64_t k = hash_key(seed_, key, attempt);
      Vector2d tangent;
      const Vector2d on_route =
          point_along(route_, uniform(hash_key(k, 1), 0.0, length_), &tangent);
      // Either side of the route; with a minimum offset, |offset| in [min, max].
      const double offset =
          set.min_offset_from_route_m > 0.0
              ? (uniform01(hash_key(k, 3)) < 0.5 ? -1.0 : 1.0) *
                    uniform(hash_key(k, 2), set.min_offset_from_route_m,
                            set.max_offset_from_route_m)
              : uniform(hash_key(k, 2), -set.max_offset_from_route_m, set.max_offset_from_route_m);
      const Vector2d p = on_route + offset * Vector2d(-tangent.y(), tangent.x());
      if (!world_.is_free(p.x(), p.y(), set.clearance_m)) continue;
      // Off the route means off all of it, not only the stretch the offset was taken from.
      if (distance_to_route_m(p) < set.min_offset_from_route_m) continue;
      if (near_structure && world_.is_free(p.x(), p.y(), set.clearance_m + 3.0)) continue;
      if (!hidden) return p;
      const double visibility = route_visibility(p);
      if (visibility <= set.hidden_max_route_visibility) return p;
      if (visibility < least_visible) {
        least_visible = visibility;
        least_visible_at = p;
      }
      if (++candidates == kHiddenCandidates) return least_visible_at;
    }
    if (candidates > 0) return least_visible_at;
    throw std::runtime_error("no free scan position found near the route (world too crowded?)");
  }

  // The share of the route samples within kRouteViewM of p from which a line of sight at sensor
  // height reaches p's sensor unblocked by anything opaque (1 when none is that close).
  [[nodiscard]] double route_visibility(const Vector2d& p) const {
    const Eigen::Vector3d target(p.x(), p.y(), world_.ground_height_m(p.x(), p.y()) + kViewHeightM);
    std::array<SurfaceHit, 8> hits;
    int near = 0, seen = 0;
    for (const Vector2d& s : samples_) {
      if ((s - p).norm() > kRouteViewM) continue;
      ++near;
      Ray ray;
      ray.origin = {s.x(), s.y(), world_.ground_height_m(s.x(), s.y()) + kViewHeightM};
      const Eigen::Vector3d to = target - ray.origin;
      ray.direction = to.normalized();
      ray.max_range_m = std::max(0.0, to.norm() - 0.5);
      const std::size_t n = world_.cast(ray, 0, hits);
      bool blocked = false;
      for (std::size_t i = 0; i < n; ++i) blocked = blocked || !hits[i].partial;
      seen += blocked ? 0 : 1;
    }
    return near == 0 ? 1.0 : static_cast<double>(seen) / near;
  }

  // The distance from p to the nearest point of the route [m].
  [[nodiscard]] double distance_to_route_m(const Vector2d& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 1; i < route_.size(); ++i) {
      const Vector2d a = route_[i - 1], d = route_[i] - a;
      const double len2 = d.squaredNorm();
      const double t = len2 > 0.0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
      best = std::min(best, (a + t * d - p).norm());
    }
    return best;
  }

 private:
  const World& world_;
  const std::vector<Vector2d>& route_;
  double length_;
  uint64_t seed_;
  std::vector<Vector2d> samples_;  // the route every 2 m
};

std::vector<Occluder> place_occluders(const World& world, const Vector2d& at,
                                      const ScenarioConfig& c, uint64_t key) {
  std::vector<Occluder> out;
  const int n = c.occluders_min + static_cast<int>(uniform01(hash_key(key, 0)) *
                                                   (c.occluders_max - c.occluders_min + 1));
  for (int i = 0; i < std::min(n, c.occluders_max); ++i) {
    const uint64_t k = hash_key(key, 1, static_cast<uint64_t>(i));
    const double bearing = uniform(hash_key(k, 1), -kPi, kPi);
    const double distance = uniform(hash_key(k, 2), 1.2, 3.5);
    const Vector2d p = at + distance * Vector2d(std::cos(bearing), std::sin(bearing));
    const Eigen::Vector3d base(p.x(), p.y(), world.ground_height_m(p.x(), p.y()));
    if (uniform01(hash_key(k, 3)) < 0.6) {
      out.push_back(standing_person(base, hash_key(k, 4), hash_key(k, 5)));
      continue;
    }
    Occluder o;  // an industrial item: crate or pallet stack, 0.8-1.6 m, wood/plastic 0.25-0.5
    o.shape = Occluder::Shape::kBox;
    o.size_m = {uniform(hash_key(k, 4), 0.8, 1.6), uniform(hash_key(k, 6), 0.8, 1.2),
                uniform(hash_key(k, 7), 0.8, 1.6)};
    o.yaw_rad = uniform(hash_key(k, 8), -kPi, kPi);
    o.reflectivity = static_cast<float>(uniform(hash_key(k, 5), 0.25, 0.5));
    o.material = static_cast<uint8_t>(Material::kCount);  // not a world material
    o.base_m = base;
    out.push_back(o);
  }
  return out;
}

// The scan sets a scenario writes, in order: the paper's four always (their folders even when
// empty), offroute, changed and dual only when they have scans.
std::vector<std::pair<std::string, const ScanSetConfig*>> written_sets(const ScenarioConfig& c) {
  std::vector<std::pair<std::string, const ScanSetConfig*>> sets{
      {"train", &c.train}, {"gator", &c.gator}, {"pole", &c.pole}, {"occlusion", &c.occlusion}};
  if (c.offroute.scans > 0) sets.emplace_back("offroute", &c.offroute);
  if (c.changed.scans > 0) sets.emplace_back("changed", &c.changed);
  if (c.dual.scans > 0) sets.emplace_back("dual", &c.dual);
  return sets;
}

// A set's folder: train/ beside the test sets' test/<name>/.
std::filesystem::path set_dir(const std::filesystem::path& out, const std::string& set) {
  return set == "train" ? out / "train" : out / "test" / set;
}

void write_ground_truth(const std::filesystem::path& path, const std::vector<Scan>& scans) {
  std::ofstream out(path);
  out << "scan,x,y,z,qx,qy,qz,qw\n";
  char line[256];
  for (const Scan& s : scans) {
    const Eigen::Quaterniond q(s.T_world_base.linear());
    const Eigen::Vector3d t = s.T_world_base.translation();
    std::snprintf(line, sizeof(line), "%d,%.6f,%.6f,%.6f,%.9f,%.9f,%.9f,%.9f\n", s.index, t.x(),
                  t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    out << line;
  }
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

void emit_vector(YAML::Emitter& e, const char* key, const Eigen::Vector3d& v) {
  e << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << v.x() << v.y() << v.z()
    << YAML::EndSeq;
}

void write_scenario_yaml(const std::filesystem::path& path, const ScenarioConfig& c,
                         const ScenarioReport& r) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << "ishot-scenario" << YAML::Key << "version"
    << YAML::Value << 1;
  e << YAML::Key << "size" << YAML::Value << to_string(c.size) << YAML::Key << "seed" << YAML::Value
    << c.seed;
  e << YAML::Key << "epoch_ns" << YAML::Value << c.epoch_ns;
  const WorldConfig& w = c.world;
  e << YAML::Key << "world" << YAML::Value << YAML::BeginMap << YAML::Key << "size_x_m"
    << YAML::Value << w.size_x_m << YAML::Key << "size_y_m" << YAML::Value << w.size_y_m
    << YAML::Key << "terrain_relief_m" << YAML::Value << w.terrain_relief_m << YAML::Key
    << "road_width_m" << YAML::Value << w.road_width_m << YAML::Key << "road_branch_count"
    << YAML::Value << w.road_branch_count << YAML::Key << "roadside_shed_count" << YAML::Value
    << w.roadside_shed_count << YAML::Key << "container_row_count" << YAML::Value
    << w.container_row_count << YAML::Key << "parked_vehicle_count" << YAML::Value
    << w.parked_vehicle_count << YAML::Key << "sign_count" << YAML::Value << w.sign_count
    << YAML::Key << "lamp_post_spacing_m" << YAML::Value << w.lamp_post_spacing_m << YAML::Key
    << "fence_probability" << YAML::Value << w.fence_probability << YAML::Key << "tree_stand_count"
    << YAML::Value << w.tree_stand_count << YAML::Key << "scattered_trees_per_ha" << YAML::Value
    << w.scattered_trees_per_ha << YAML::Key << "bush_cluster_count" << YAML::Value
    << w.bush_cluster_count << YAML::Key << "grid_cell_m" << YAML::Value << w.grid_cell_m
    << YAML::EndMap;
  const RouteConfig& rt = c.route;
  e << YAML::Key << "route" << YAML::Value << YAML::BeginMap << YAML::Key << "lane_offset_m"
    << YAML::Value << rt.lane_offset_m << YAML::Key << "max_length_m" << YAML::Value
    << rt.max_length_m << YAML::Key << "speed_m_per_s" << YAML::Value << rt.speed_m_per_s
    << YAML::Key << "pose_interval_s" << YAML::Value << rt.pose_interval_s << YAML::Key
    << "length_m" << YAML::Value << r.route_length_m << YAML::EndMap;
  const SimLidarConfig& l = c.recording.lidar;
  e << YAML::Key << "lidar" << YAML::Value << YAML::BeginMap << YAML::Key << "model" << YAML::Value
    << "vlp16" << YAML::Key << "rpm" << YAML::Value << l.rpm << YAML::Key << "return_mode"
    << YAML::Value
    << (l.return_mode == SimReturnMode::kDual   ? "dual"
        : l.return_mode == SimReturnMode::kLast ? "last"
                                                : "strongest")
    << YAML::Key << "range_noise_sd_m" << YAML::Value << l.range_noise_sd_m << YAML::Key
    << "max_range_m" << YAML::Value << l.max_range_m << YAML::Key << "min_range_m" << YAML::Value
    << l.min_range_m << YAML::Key << "sensor_seed" << YAML::Value << l.sensor_seed << YAML::EndMap;
  const MountConfig& m = c.recording.mount;
  e << YAML::Key << "mount" << YAML::Value << YAML::BeginMap;
  emit_vector(e, "base_mount_translation_m", m.base_mount_translation_m);
  emit_vector(e, "base_mount_rotation_rpy_deg", m.base_mount_rotation_rpy_deg);
  emit_vector(e, "mount_lidar_translation_m", m.mount_lidar_translation_m);
  emit_vector(e, "mount_lidar_rotation_rpy_deg", m.mount_lidar_rotation_rpy_deg);
  e << YAML::Key << "rate_rev_per_s" << YAML::Value << m.rate_rev_per_s << YAML::Key
    << "counts_per_rev" << YAML::Value << m.counts_per_rev << YAML::Key << "encoder_rate_hz"
    << YAML::Value << m.encoder_rate_hz << YAML::Key << "encoder_jitter_sd_ns" << YAML::Value
    << m.encoder_jitter_sd_ns << YAML::Key << "encoder_clock_offset_ns" << YAML::Value
    << m.encoder_clock_offset_ns << YAML::EndMap;
  auto set = [&](const char* name, const ScanSetConfig& s) {
    e << YAML::Key << name << YAML::Value << YAML::BeginMap << YAML::Key << "scans" << YAML::Value
      << s.scans << YAML::Key << "max_offset_from_route_m" << YAML::Value
      << s.max_offset_from_route_m;
    if (s.min_offset_from_route_m > 0.0) {
      e << YAML::Key << "min_offset_from_route_m" << YAML::Value << s.min_offset_from_route_m;
    }
    if (s.odd_scans_packet_loss > 0.0 || s.odd_scans_packet_reorder > 0.0) {
      e << YAML::Key << "odd_scans_packet_loss" << YAML::Value << s.odd_scans_packet_loss
        << YAML::Key << "odd_scans_packet_reorder" << YAML::Value << s.odd_scans_packet_reorder;
    }
    if (s.hidden_max_route_visibility < 1.0) {
      e << YAML::Key << "hidden_max_route_visibility" << YAML::Value
        << s.hidden_max_route_visibility;
    }
    e << YAML::Key << "clearance_m" << YAML::Value << s.clearance_m << YAML::EndMap;
  };
  e << YAML::Key << "sets" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, config] : written_sets(c)) set(name.c_str(), *config);
  e << YAML::EndMap;
  e << YAML::Key << "calibration_drive_s" << YAML::Value << c.calibration_drive_s << YAML::Key
    << "scan_duration_s" << YAML::Value << c.scan_duration_s << YAML::Key << "pole_height_m"
    << YAML::Value << YAML::Flow << YAML::BeginSeq << c.pole_height_min_m << c.pole_height_max_m
    << YAML::EndSeq << YAML::Key << "occluders" << YAML::Value << YAML::Flow << YAML::BeginSeq
    << c.occluders_min << c.occluders_max << YAML::EndSeq;
  e << YAML::EndMap;
  std::ofstream out(path);
  out << "# ishot simulated scenario: every parameter and the seed (docs/simulator.md)\n"
      << e.c_str() << "\n";
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace

std::optional<ScenarioSize> parse_scenario_size(const std::string& name) noexcept {
  if (name == "tiny") return ScenarioSize::kTiny;
  if (name == "small") return ScenarioSize::kSmall;
  if (name == "paper") return ScenarioSize::kPaper;
  return std::nullopt;
}

const char* to_string(ScenarioSize size) noexcept {
  switch (size) {
    case ScenarioSize::kTiny:
      return "tiny";
    case ScenarioSize::kSmall:
      return "small";
    case ScenarioSize::kPaper:
      return "paper";
  }
  return "?";
}

ScenarioConfig scenario_preset(ScenarioSize size, uint64_t seed) {
  ScenarioConfig c;
  c.size = size;
  c.seed = seed;
  // One sensor unit for every recording of a scenario: its beam responses are the truth.
  c.recording.lidar.sensor_seed = hash_key(seed, 0x5E4502);
  // The Gator: the spinning head 1.8 m above the ground, 0.4 m ahead of the base origin.
  c.recording.mount.base_mount_translation_m = {0.4, 0.0, 1.8};
  switch (size) {
    case ScenarioSize::kTiny:
      c.world = world_for(120.0);
      c.route.max_length_m = 45.0;
      c.calibration_drive_s = 5.0;
      c.train.scans = 2;
      c.gator.scans = c.pole.scans = c.occlusion.scans = 1;
      break;
    case ScenarioSize::kSmall:
      c.world = world_for(200.0);
      c.route.max_length_m = 450.0;
      c.calibration_drive_s = 30.0;
      c.train.scans = 10;
      c.gator.scans = 6;
      c.pole.scans = 4;
      c.occlusion.scans = 4;
      c.offroute.scans = 6;
      c.changed.scans = 6;
      c.dual.scans = 4;
      break;
    case ScenarioSize::kPaper:
      c.world = world_for(400.0);
      c.calibration_drive_s = 120.0;
      c.train.scans = 40;
      c.gator.scans = 58;  // the paper's set sizes
      c.pole.scans = 41;
      c.occlusion.scans = 31;
      c.offroute.scans = 30;
      c.changed.scans = 30;
      c.dual.scans = 20;
      break;
  }
  c.pole.clearance_m = 1.0;  // a person holding a pole, no vehicle
  c.occlusion.clearance_m = 2.5;
  return c;
}

ScenarioReport generate_scenario(const ScenarioConfig& c, const std::filesystem::path& out,
                                 const ScenarioProgress& progress) {
  const auto wall_start = std::chrono::steady_clock::now();
  auto say = [&](const std::string& line) {
    if (progress) progress(line);
  };
  for (const char* dir : {"map", "calibration", "truth"}) {
    std::filesystem::create_directories(out / dir);
  }
  for (const auto& [name, config] : written_sets(c)) {
    std::filesystem::create_directories(set_dir(out, name));
  }
  say("generating the world (" + std::to_string(static_cast<int>(c.world.size_x_m)) + " m x " +
      std::to_string(static_cast<int>(c.world.size_y_m)) + " m, seed " + std::to_string(c.seed) +
      ")");
  const World world(c.world, c.seed);
  ScenarioReport report;
  const std::vector<Vector2d> route = mapping_route(world, c.route);
  report.route_length_m = polyline_length_m(route);
  const Trajectory map_trajectory = drive(world, route, c.epoch_ns, c.route);
  const double calibration_length = c.calibration_drive_s * c.route.speed_m_per_s + 5.0;
  const std::vector<Vector2d> calibration_route =
      sub_route(route, 0.4 * report.route_length_m, calibration_length);
  const int64_t calibration_start_ns = c.epoch_ns + 20'000 * kNsPerS;
  const Trajectory calibration_trajectory =
      drive(world, calibration_route, calibration_start_ns, c.route);

  // Static scans.
  ScanSampler sampler(world, route, hash_key(c.seed, 0x5CA4));
  std::vector<Scan> scans;
  auto add_set = [&](const char* name, const ScanSetConfig& set, uint64_t tag) {
    for (int i = 0; i < set.scans; ++i) {
      Scan s;
      s.set = name;
      s.index = i;
      // The seed in every draw of the scan (heading, pole height, occluders), not only in its
      // position: without it every seed repeated the same headings and layouts.
      const uint64_t key = hash_key(c.seed, tag, static_cast<uint64_t>(i));
      const bool occluded = std::string(name) == "occlusion";
      const bool hidden = set.hidden_max_route_visibility < 1.0 && i % 2 == 1;
      const Vector2d p = sampler.spot(set, key, occluded, hidden);
      s.yaw_rad = uniform(hash_key(key, 0xA0), -kPi, kPi);
      if (std::string(name) == "pole") {
        s.T_world_base = level_pose(world, p.x(), p.y(), s.yaw_rad);
        s.sensor_height_m = uniform(hash_key(key, 0xB0), c.pole_height_min_m, c.pole_height_max_m);
      } else {
        s.T_world_base = pose_on_terrain(world, p.x(), p.y(), s.yaw_rad, c.route);
      }
      if (occluded) s.occluders = place_occluders(world, p, c, hash_key(key, 0xC0));
      s.dual_return = set.dual_return;
      if (i % 2 == 1) {
        s.packet_loss = set.odd_scans_packet_loss;
        s.packet_reorder = set.odd_scans_packet_reorder;
      }
      if (std::string(name) == "changed") {
        SiteChanges changes = draw_site_changes(world, p, c.site_changes, hash_key(key, 0xD0));
        s.occluders = std::move(changes.added);
        s.removed = std::move(changes.removed);
      }
      scans.push_back(std::move(s));
    }
  };
  add_set("train", c.train, 1);
  add_set("gator", c.gator, 2);
  add_set("pole", c.pole, 3);
  add_set("occlusion", c.occlusion, 4);
  // Last: the other sets' recordings keep their seeds.
  add_set("offroute", c.offroute, 5);
  add_set("changed", c.changed, 6);
  add_set("dual", c.dual, 7);

  // Jobs: the mapping drive first (the longest), then the rest.
  std::vector<std::unique_ptr<Job>> jobs;
  auto make_job = [&](std::string name, const Trajectory& trajectory, int64_t t0, int64_t duration,
                      uint64_t tag) {
    auto job = std::make_unique<Job>();
    job->name = std::move(name);
    job->pcap = out / job->name;
    job->scene = &world;
    job->trajectory = trajectory;
    job->t_start_ns = t0;
    job->duration_ns = duration;
    job->recording = c.recording;
    job->recording.seed = hash_key(c.seed, tag);
    return job;
  };
  jobs.push_back(make_job("map/drive.pcap", map_trajectory, map_trajectory.start_ns(),
                          map_trajectory.end_ns() - map_trajectory.start_ns(), 0x3A9));
  jobs.push_back(make_job("calibration/drive.pcap", calibration_trajectory, calibration_start_ns,
                          static_cast<int64_t>(c.calibration_drive_s * 1e9), 0xCA1));
  const auto scan_ns = static_cast<int64_t>(c.scan_duration_s * 1e9);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const Scan& s = scans[i];
    char file[32];
    std::snprintf(file, sizeof(file), "scan_%03d.pcap", s.index);
    const int64_t t0 = c.epoch_ns + (40'000 + 60 * static_cast<int64_t>(i)) * kNsPerS;
    auto job = make_job((set_dir({}, s.set) / file).string(), Trajectory::constant(s.T_world_base),
                        t0, scan_ns, hash_key(0x5C, i));
    if (s.set == "pole") {
      job->recording.mount.base_mount_translation_m = {0.0, 0.0, s.sensor_height_m};
    }
    if (s.dual_return) job->recording.lidar.return_mode = SimReturnMode::kDual;
    job->recording.network.data_loss_probability = s.packet_loss;
    job->recording.network.data_reorder_probability = s.packet_reorder;
    if (!s.removed.empty()) {
      job->own_base = std::make_unique<RemovedScene>(world, s.removed);
      job->scene = job->own_base.get();
    }
    if (!s.occluders.empty()) {
      job->own_scene = std::make_unique<OccludedScene>(*job->scene, s.occluders);
      job->scene = job->own_scene.get();
    }
    jobs.push_back(std::move(job));
  }

  // Write the recordings on `threads` factory threads.
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex say_mutex;
  {
    platform::ThreadFactory factory;
    std::vector<std::jthread> workers;
    for (int w = 0; w < std::max(1, c.threads); ++w) {
      workers.push_back(factory.start({"sim-worker-" + std::to_string(w)}, [&](std::stop_token) {
        for (std::size_t j = next++; j < jobs.size(); j = next++) {
          Job& job = *jobs[j];
          const auto t = std::chrono::steady_clock::now();
          try {
            job.summary = write_recording(*job.scene, job.recording, job.trajectory, job.t_start_ns,
                                          job.duration_ns, job.pcap);
          } catch (...) {
            job.error = std::current_exception();
          }
          job.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
          const int n = ++done;
          char line[256];
          std::snprintf(line, sizeof(line), "[%d/%zu] %s: %.1f s of LiDAR in %.1f s", n,
                        jobs.size(), job.name.c_str(), static_cast<double>(job.duration_ns) * 1e-9,
                        job.wall_s);
          const std::lock_guard lock(say_mutex);
          say(line);
        }
      }));
    }
  }
  for (const auto& job : jobs) {
    if (job->error) std::rethrow_exception(job->error);
    report.lidar_seconds += static_cast<double>(job->duration_ns) * 1e-9;
    report.lidar_packets += job->summary.lidar_packets;
  }
  report.recordings = static_cast<int>(jobs.size());

  // Ground truth and configuration beside the recordings.
  write_tum(out / "map" / "trajectory.tum", map_trajectory);
  write_mount_yaml(out / "map" / "mount.yaml", jobs[0]->summary.mount);
  write_tum(out / "calibration" / "trajectory.tum", calibration_trajectory);
  write_mount_yaml(out / "calibration" / "mount.yaml", jobs[1]->summary.mount);
  for (const auto& [set, config] : written_sets(c)) {
    std::vector<Scan> members;
    const std::filesystem::path dir = set_dir(out, set);
    for (std::size_t i = 0; i < scans.size(); ++i) {
      if (scans[i].set != set) continue;
      members.push_back(scans[i]);
      const RecordingSummary& summary = jobs[2 + i]->summary;
      if (set == "pole") {  // the height varies per scan: one mount file each
        char name[64];
        std::snprintf(name, sizeof(name), "scan_%03d.mount.yaml", scans[i].index);
        write_mount_yaml(dir / name, summary.mount);
      } else if (members.size() == 1) {
        write_mount_yaml(dir / "mount.yaml", summary.mount);
      }
    }
    write_ground_truth(dir / "ground_truth.csv", members);
  }
  write_intensity_lut(out / "truth" / "intensity.yaml",
                      SimLidar(c.recording.lidar, c.epoch_ns, 0).intensity().true_lut());
  {
    std::ofstream csv(out / "truth" / "scans.csv");
    csv << "set,scan,x,y,z,yaw_deg,sensor_height_m,route_distance_m,route_visibility,occluders,"
           "removed,lost_packets,reordered_packets,returns\n";
    for (std::size_t i = 0; i < scans.size(); ++i) {
      const Scan& s = scans[i];
      const RecordingSummary& summary = jobs[2 + i]->summary;
      const Eigen::Vector3d t = s.T_world_base.translation();
      char line[200];
      std::snprintf(
          line, sizeof(line), "%s,%d,%.3f,%.3f,%.3f,%.2f,%.3f,%.3f,%.3f,%zu,%zu,%llu,%llu,%s\n",
          s.set.c_str(), s.index, t.x(), t.y(), t.z(), s.yaw_rad * 180.0 / kPi,
          s.set == "pole" ? s.sensor_height_m : c.recording.mount.base_mount_translation_m.z(),
          sampler.distance_to_route_m(t.head<2>()), sampler.route_visibility(t.head<2>()),
          s.occluders.size(), s.removed.size(),
          static_cast<unsigned long long>(summary.lost_data_packets),
          static_cast<unsigned long long>(summary.reordered_data_packets),
          s.dual_return ? "dual" : "strongest");
      csv << line;
    }
  }
  TopDownOverlays overlays;
  overlays.polylines.push_back({route, {230, 30, 30}, 2});
  overlays.polylines.push_back({calibration_route, {255, 140, 0}, 2});
  for (const Scan& s : scans) {
    const std::array<uint8_t, 3> rgb = s.set == "train"      ? std::array<uint8_t, 3>{60, 160, 60}
                                       : s.set == "gator"    ? std::array<uint8_t, 3>{128, 0, 200}
                                       : s.set == "pole"     ? std::array<uint8_t, 3>{255, 105, 180}
                                       : s.set == "offroute" ? std::array<uint8_t, 3>{0, 120, 255}
                                       : s.set == "changed"  ? std::array<uint8_t, 3>{255, 200, 0}
                                       : s.set == "dual"     ? std::array<uint8_t, 3>{0, 190, 190}
                                                             : std::array<uint8_t, 3>{220, 0, 220};
    overlays.markers.push_back({s.T_world_base.translation().head<2>(), rgb, 4});
  }
  render_top_down_png(world, out / "truth" / "site.png", c.world.size_x_m > 250 ? 0.5 : 0.25,
                      overlays);
  report.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  write_scenario_yaml(out / "scenario.yaml", c, report);
  return report;
}

}  // namespace ishot::sim
