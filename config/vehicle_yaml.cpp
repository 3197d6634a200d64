#include "config/vehicle_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <concepts>
#include <limits>
#include <optional>
#include <utility>

#include "config/yaml_util.hpp"

namespace ishot::config {

namespace {

constexpr const char* kFormat = "ishot-vehicle";
using E = VehicleConfigError;
namespace yu = yaml_util;

// One mapping of the file and its key path ("threads.receive"; empty at the top level), so that
// every message names the full key.
struct Section {
  YAML::Node node;
  std::string source;
  std::string path;

  [[nodiscard]] std::string key_path(const std::string& key) const {
    return path.empty() ? key : path + "." + key;
  }
  [[nodiscard]] std::string where() const { return path.empty() ? source : source + ": " + path; }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw E(source + ": " + key_path(key) + ": " + what);
  }
};

std::string shown(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  return n.IsNull() ? "no value" : n.IsSequence() ? "a sequence" : "a mapping";
}

// The optional mapping `key` of `parent`, its keys checked against `known`. Absent or empty
// (`outputs:` with nothing under it): nullopt, the defaults stay.
std::optional<Section> section(const Section& parent, const std::string& key,
                               std::initializer_list<std::string_view> known) {
  const YAML::Node n = parent.node[key];
  if (!n || n.IsNull()) return std::nullopt;
  if (!n.IsMap()) parent.fail(key, "expected a mapping, got " + shown(n));
  Section child{n, parent.source, parent.key_path(key)};
  yu::reject_unknown_keys<E>(n, known, child.where());
  return child;
}

// The readers leave `out` alone when the key is absent. A key without a value is the empty
// string for strings (`pose_file:` = none) and a type error for everything else.
void read(const Section& s, const std::string& key, std::string& out) {
  const YAML::Node n = s.node[key];
  if (!n) return;
  if (n.IsNull()) {
    out.clear();
  } else if (n.IsScalar()) {
    out = n.Scalar();
  } else {
    s.fail(key, "expected a string, got " + shown(n));
  }
}

// The scalar `n` as a T, or nullopt when it is not a scalar or not a T.
template <typename T>
std::optional<T> convert(const YAML::Node& n) {
  if (!n.IsScalar()) return std::nullopt;
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    return std::nullopt;
  }
}

void read(const Section& s, const std::string& key, bool& out) {
  const YAML::Node n = s.node[key];
  if (!n) return;
  const auto value = convert<bool>(n);
  if (!value) s.fail(key, "expected true or false, got " + shown(n));
  out = *value;
}

void read(const Section& s, const std::string& key, double& out) {
  const YAML::Node n = s.node[key];
  if (!n) return;
  const auto value = convert<double>(n);
  if (!value) s.fail(key, "expected a number, got " + shown(n));
  out = *value;
}

void read(const Section& s, const std::string& key, float& out) {  // the libraries' float knobs
  double value = out;
  read(s, key, value);
  out = static_cast<float>(value);
}

// Integers are read at full width, then range-checked into the field's type; a '-' is refused
// for unsigned fields because yaml-cpp would wrap "-1" into a huge value.
template <std::integral T>
void read(const Section& s, const std::string& key, T& out) {
  const YAML::Node n = s.node[key];
  if (!n) return;
  using Wide = std::conditional_t<std::is_signed_v<T>, long long, unsigned long long>;
  const bool negative = n.IsScalar() && n.Scalar().find('-') != std::string::npos;
  const auto value = std::is_unsigned_v<T> && negative ? std::nullopt : convert<Wide>(n);
  if (!value) {
    s.fail(key,
           std::string(std::is_signed_v<T> ? "expected an integer" : "expected an integer >= 0") +
               ", got " + shown(n));
  }
  if (!std::in_range<T>(*value)) {
    s.fail(key, "out of range " + std::to_string(std::numeric_limits<T>::min()) + ".." +
                    std::to_string(std::numeric_limits<T>::max()) + ": " + n.Scalar());
  }
  out = static_cast<T>(*value);
}

void read_thread(const Section& threads, const std::string& key, platform::ThreadConfig& out) {
  const auto t = section(threads, key, {"name", "cpu", "fifo_priority"});
  if (!t) return;
  read(*t, "name", out.name);
  read(*t, "cpu", out.cpu);
  read(*t, "fifo_priority", out.fifo_priority);
}

// Everything but validate(): read_vehicle_yaml resolves the paths first.
VehicleConfig parse_unvalidated(const std::string& text, const std::string& source) {
  YAML::Node root_node;
  try {
    root_node = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw E(source + ": not valid YAML: " + e.what());
  }
  yu::reject_unknown_keys<E>(root_node,
                             {"format", "version", "map", "sensor", "capacities", "threads",
                              "outputs", "localize", "warmup_scans"},
                             source);
  if (yu::scalar<std::string, E>(root_node, "format", source) != kFormat) {
    throw E(source + ": format: expected '" + std::string(kFormat) + "'");
  }
  if (yu::scalar<int, E>(root_node, "version", source) != kVehicleYamlVersion) {
    throw E(source + ": version: only version 1 is supported");
  }
  const Section root{root_node, source, ""};
  VehicleConfig c;

  yu::require<E>(root_node, "map", source);
  const auto map = section(root, "map", {"db", "model", "intensity", "mount"});
  if (!map) throw E(source + ": map: expected a mapping with db and mount");
  yu::require<E>(map->node, "db", map->where());
  yu::require<E>(map->node, "mount", map->where());
  read(*map, "db", c.map.db);
  read(*map, "model", c.map.model);
  read(*map, "intensity", c.map.intensity);
  read(*map, "mount", c.map.mount);

  if (const auto s = section(root, "sensor",
                             {"bind_address", "lidar_port", "encoder_port", "model", "calibration",
                              "receive_buffer_bytes"})) {
    read(*s, "bind_address", c.sensor.bind_address);
    read(*s, "lidar_port", c.sensor.lidar_port);
    read(*s, "encoder_port", c.sensor.encoder_port);
    read(*s, "model", c.sensor.sensor_model);
    read(*s, "calibration", c.sensor.calibration);
    read(*s, "receive_buffer_bytes", c.sensor.receive_buffer_bytes);
  }
  if (const auto s =
          section(root, "capacities",
                  {"packets_in_flight", "points_per_scan", "max_keypoints", "results_in_flight"})) {
    read(*s, "packets_in_flight", c.capacities.packets_in_flight);
    read(*s, "points_per_scan", c.capacities.points_per_scan);
    read(*s, "max_keypoints", c.localize.localizer.max_keypoints);
    read(*s, "results_in_flight", c.capacities.results_in_flight);
  }
  if (const auto s = section(
          root, "threads",
          {"receive", "assemble", "localize", "workers", "first_worker_cpu", "lock_memory"})) {
    read_thread(*s, "receive", c.threads.receive);
    read_thread(*s, "assemble", c.threads.assemble);
    read_thread(*s, "localize", c.threads.localize);
    read(*s, "workers", c.threads.workers);
    read(*s, "first_worker_cpu", c.threads.first_worker_cpu);
    read(*s, "lock_memory", c.threads.lock_memory);
  }
  if (const auto s =
          section(root, "outputs", {"json_stdout", "pose_file", "udp", "health_period_s"})) {
    read(*s, "json_stdout", c.outputs.json_stdout);
    read(*s, "pose_file", c.outputs.pose_file);
    read(*s, "udp", c.outputs.udp);
    read(*s, "health_period_s", c.outputs.health_period_s);
  }
  if (const auto s = section(
          root, "localize",
          {"seed", "xi", "max_candidates", "rotations", "max_range_m", "dense_residual_m2",
           "max_free_space_violation", "min_weakest_constraint", "competitors", "search_every_scan",
           "rest_of_map", "search_fit_ratio", "search_residual_m2", "time_budget_ms"})) {
    localizer::LocalizerConfig& l = c.localize.localizer;
    read(*s, "seed", l.seed);
    read(*s, "xi", c.localize.voter.xi);
    read(*s, "max_candidates", l.max_candidates);
    read(*s, "rotations", c.localize.rotations);
    read(*s, "max_range_m", l.max_range_m);
    read(*s, "dense_residual_m2", l.dense_fallback.accept_residual_m2);
    read(*s, "max_free_space_violation", l.max_free_space_violation);
    read(*s, "min_weakest_constraint", l.min_weakest_constraint);
    read(*s, "competitors", l.uniqueness.competitors);
    read(*s, "search_every_scan", l.search_every_scan);
    read(*s, "rest_of_map", l.dense_fallback.rest_of_map);
    read(*s, "search_fit_ratio", l.search_accept_fit_ratio);
    read(*s, "search_residual_m2", l.search_accept_residual_m2);
    read(*s, "time_budget_ms", l.time_budget_ms);
  }
  read(root, "warmup_scans", c.warmup_scans);
  // test_localize_delay_s has no key on purpose: it is for tests, never for a vehicle.
  return c;
}

void validate_from(const VehicleConfig& c, const std::string& source) {
  try {
    validate(c);
  } catch (const VehicleConfigError& e) {
    throw E(source + ": " + e.what());
  }
}

void resolve(const std::filesystem::path& folder, std::string& path) {
  if (path.empty() || std::filesystem::path(path).is_absolute()) return;
  path = (folder / path).lexically_normal().string();
}

}  // namespace

VehicleConfig parse_vehicle_yaml(const std::string& text, const std::string& source) {
  VehicleConfig c = parse_unvalidated(text, source);
  validate_from(c, source);
  return c;
}

VehicleConfig read_vehicle_yaml(const std::filesystem::path& path) {
  VehicleConfig c = parse_unvalidated(yu::read_text<E>(path), path.string());
  // Absolute, so that the runtime may change its working directory later.
  const std::filesystem::path folder = std::filesystem::absolute(path).parent_path();
  for (std::string* p : {&c.map.db, &c.map.model, &c.map.intensity, &c.map.mount,
                         &c.sensor.calibration, &c.outputs.pose_file}) {
    resolve(folder, *p);
  }
  validate_from(c, path.string());
  return c;
}

}  // namespace ishot::config
