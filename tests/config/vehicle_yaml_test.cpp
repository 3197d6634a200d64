// vehicle.yaml -> VehicleConfig: every key read into its field, defaults kept for absent keys,
// relative paths resolved against the file's folder, strictness (unknown keys, wrong types,
// format/version) and validate()'s range checks, each naming the key.
#include "config/vehicle_yaml.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "config/vehicle_config.hpp"
#include "driver/decode/sensor.hpp"
#include "tests/support/temp_dir.hpp"

namespace ishot::config {
namespace {

using ::testing::HasSubstr;

constexpr const char* kHeader = "format: ishot-vehicle\nversion: 1\n";
constexpr const char* kMinimal =
    "format: ishot-vehicle\nversion: 1\nmap:\n  db: map.ishotdb\n  mount: mount.yaml\n";

// The message of the VehicleConfigError `body` throws, or "" (and a failure) when it does not.
std::string error_of(const std::function<void()>& body) {
  try {
    body();
  } catch (const VehicleConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no exception";
  return "";
}

std::string parse_error(const std::string& text) {
  return error_of([&] { (void)parse_vehicle_yaml(text, "v.yaml"); });
}

void expect_same_thread(const platform::ThreadConfig& a, const platform::ThreadConfig& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.cpu, b.cpu);
  EXPECT_EQ(a.fifo_priority, b.fifo_priority);
}

// Field by field (the structs have no operator==; ThreadConfig is platform's).
void expect_same(const VehicleConfig& a, const VehicleConfig& b) {
  EXPECT_EQ(a.map.db, b.map.db);
  EXPECT_EQ(a.map.model, b.map.model);
  EXPECT_EQ(a.map.intensity, b.map.intensity);
  EXPECT_EQ(a.map.mount, b.map.mount);
  EXPECT_EQ(a.sensor.bind_address, b.sensor.bind_address);
  EXPECT_EQ(a.sensor.lidar_port, b.sensor.lidar_port);
  EXPECT_EQ(a.sensor.encoder_port, b.sensor.encoder_port);
  EXPECT_EQ(a.sensor.sensor_model, b.sensor.sensor_model);
  EXPECT_EQ(a.sensor.calibration, b.sensor.calibration);
  EXPECT_EQ(a.sensor.receive_buffer_bytes, b.sensor.receive_buffer_bytes);
  EXPECT_EQ(a.capacities.packets_in_flight, b.capacities.packets_in_flight);
  EXPECT_EQ(a.capacities.points_per_scan, b.capacities.points_per_scan);
  EXPECT_EQ(a.localize.localizer.max_keypoints, b.localize.localizer.max_keypoints);
  EXPECT_EQ(a.capacities.results_in_flight, b.capacities.results_in_flight);
  expect_same_thread(a.threads.receive, b.threads.receive);
  expect_same_thread(a.threads.assemble, b.threads.assemble);
  expect_same_thread(a.threads.localize, b.threads.localize);
  EXPECT_EQ(a.threads.workers, b.threads.workers);
  EXPECT_EQ(a.threads.first_worker_cpu, b.threads.first_worker_cpu);
  EXPECT_EQ(a.threads.lock_memory, b.threads.lock_memory);
  EXPECT_EQ(a.outputs.json_stdout, b.outputs.json_stdout);
  EXPECT_EQ(a.outputs.pose_file, b.outputs.pose_file);
  EXPECT_EQ(a.outputs.udp, b.outputs.udp);
  EXPECT_EQ(a.outputs.health_period_s, b.outputs.health_period_s);
  EXPECT_EQ(a.localize.localizer.seed, b.localize.localizer.seed);
  EXPECT_EQ(a.localize.voter.xi, b.localize.voter.xi);
  EXPECT_EQ(a.localize.localizer.max_candidates, b.localize.localizer.max_candidates);
  EXPECT_EQ(a.localize.rotations, b.localize.rotations);
  EXPECT_EQ(a.localize.localizer.max_range_m, b.localize.localizer.max_range_m);
  EXPECT_EQ(a.localize.localizer.dense_fallback.accept_residual_m2,
            b.localize.localizer.dense_fallback.accept_residual_m2);
  EXPECT_EQ(a.localize.localizer.max_free_space_violation,
            b.localize.localizer.max_free_space_violation);
  EXPECT_EQ(a.localize.localizer.min_weakest_constraint,
            b.localize.localizer.min_weakest_constraint);
  EXPECT_EQ(a.localize.localizer.uniqueness.competitors,
            b.localize.localizer.uniqueness.competitors);
  EXPECT_EQ(a.localize.localizer.search_every_scan, b.localize.localizer.search_every_scan);
  EXPECT_EQ(a.localize.localizer.dense_fallback.rest_of_map,
            b.localize.localizer.dense_fallback.rest_of_map);
  EXPECT_EQ(a.localize.localizer.search_accept_fit_ratio,
            b.localize.localizer.search_accept_fit_ratio);
  EXPECT_EQ(a.localize.localizer.search_accept_residual_m2,
            b.localize.localizer.search_accept_residual_m2);
  EXPECT_EQ(a.localize.localizer.time_budget_ms, b.localize.localizer.time_budget_ms);
  EXPECT_EQ(a.warmup_scans, b.warmup_scans);
  EXPECT_EQ(a.test_localize_delay_s, b.test_localize_delay_s);
}

VehicleConfig defaults_with_map() {
  VehicleConfig c;
  c.map.db = "map.ishotdb";
  c.map.mount = "mount.yaml";
  return c;
}

TEST(VehicleYaml, FullFileIsReadFieldByField) {
  const VehicleConfig c = parse_vehicle_yaml(std::string(kHeader) + R"(
map:
  db: /maps/site.ishotdb
  model: /maps/model.yaml
  intensity: /maps/lut.yaml
  mount: /maps/mount.yaml
sensor:
  bind_address: 192.168.1.77
  lidar_port: 2400
  encoder_port: 2401
  model: vlp32c
  calibration: /cal/vlp32c.xml
  receive_buffer_bytes: 4194304
capacities:
  packets_in_flight: 1024
  points_per_scan: 600000
  max_keypoints: 300
  results_in_flight: 8
threads:
  receive: {name: rx, cpu: 1, fifo_priority: 80}
  assemble: {name: asm, cpu: 2, fifo_priority: 70}
  localize:
    name: loc
    cpu: 3
    fifo_priority: 0
  workers: 4
  first_worker_cpu: 4
  lock_memory: true
outputs:
  json_stdout: false
  pose_file: /log/poses.tum
  udp: 10.0.0.5:5600
  health_period_s: 2.5
localize:
  seed: 18446744073709551615
  xi: 0.3
  max_candidates: 7
  rotations: 3
  max_range_m: 55.5
  dense_residual_m2: 0.01
  max_free_space_violation: 0.2
  min_weakest_constraint: 0.001
  competitors: 5
  search_every_scan: false
  rest_of_map: false
  search_fit_ratio: 2.5
  search_residual_m2: 0.04
  time_budget_ms: 800
warmup_scans: 4
)",
                                             "full.yaml");
  EXPECT_EQ(c.map.db, "/maps/site.ishotdb");
  EXPECT_EQ(c.map.model, "/maps/model.yaml");
  EXPECT_EQ(c.map.intensity, "/maps/lut.yaml");
  EXPECT_EQ(c.map.mount, "/maps/mount.yaml");
  EXPECT_EQ(c.sensor.bind_address, "192.168.1.77");
  EXPECT_EQ(c.sensor.lidar_port, 2400);
  EXPECT_EQ(c.sensor.encoder_port, 2401);
  EXPECT_EQ(c.sensor.sensor_model, "vlp32c");
  EXPECT_EQ(c.sensor.calibration, "/cal/vlp32c.xml");
  EXPECT_EQ(c.sensor.receive_buffer_bytes, 4194304);
  EXPECT_EQ(c.capacities.packets_in_flight, 1024u);
  EXPECT_EQ(c.capacities.points_per_scan, 600000u);
  EXPECT_EQ(c.localize.localizer.max_keypoints, 300);
  EXPECT_EQ(c.capacities.results_in_flight, 8u);
  EXPECT_EQ(c.threads.receive.name, "rx");
  EXPECT_EQ(c.threads.receive.cpu, 1);
  EXPECT_EQ(c.threads.receive.fifo_priority, 80);
  EXPECT_EQ(c.threads.assemble.name, "asm");
  EXPECT_EQ(c.threads.assemble.cpu, 2);
  EXPECT_EQ(c.threads.assemble.fifo_priority, 70);
  EXPECT_EQ(c.threads.localize.name, "loc");
  EXPECT_EQ(c.threads.localize.cpu, 3);
  EXPECT_EQ(c.threads.localize.fifo_priority, 0);
  EXPECT_EQ(c.threads.workers, 4);
  EXPECT_EQ(c.threads.first_worker_cpu, 4);
  EXPECT_TRUE(c.threads.lock_memory);
  EXPECT_FALSE(c.outputs.json_stdout);
  EXPECT_EQ(c.outputs.pose_file, "/log/poses.tum");
  EXPECT_EQ(c.outputs.udp, "10.0.0.5:5600");
  EXPECT_EQ(c.outputs.health_period_s, 2.5);
  EXPECT_EQ(c.localize.localizer.seed, std::numeric_limits<uint64_t>::max());
  EXPECT_EQ(c.localize.voter.xi, 0.3);
  EXPECT_EQ(c.localize.localizer.max_candidates, 7);
  EXPECT_EQ(c.localize.rotations, 3);
  EXPECT_EQ(c.localize.localizer.max_range_m, 55.5f);
  EXPECT_EQ(c.localize.localizer.dense_fallback.accept_residual_m2, 0.01);
  EXPECT_EQ(c.localize.localizer.max_free_space_violation, 0.2);
  EXPECT_EQ(c.localize.localizer.min_weakest_constraint, 0.001);
  EXPECT_EQ(c.localize.localizer.uniqueness.competitors, 5);
  EXPECT_FALSE(c.localize.localizer.search_every_scan);
  EXPECT_FALSE(c.localize.localizer.dense_fallback.rest_of_map);
  EXPECT_EQ(c.localize.localizer.search_accept_fit_ratio, 2.5);
  EXPECT_EQ(c.localize.localizer.search_accept_residual_m2, 0.04);
  EXPECT_EQ(c.localize.localizer.time_budget_ms, 800.0);
  EXPECT_EQ(c.warmup_scans, 4);
  EXPECT_EQ(c.test_localize_delay_s, 0.0);  // never read from a file
}

TEST(VehicleYaml, MinimalFileGivesTheDefaults) {
  expect_same(parse_vehicle_yaml(kMinimal, "min.yaml"), defaults_with_map());
}

TEST(VehicleYaml, EmptySectionsAndPartialSectionsKeepTheDefaults) {
  const VehicleConfig c = parse_vehicle_yaml(
      std::string(kMinimal) + "sensor:\noutputs:\n  udp:\nthreads:\n  receive: {cpu: 5}\n",
      "partial.yaml");
  VehicleConfig expected = defaults_with_map();
  expected.threads.receive.cpu = 5;  // name and priority keep theirs
  expect_same(c, expected);
}

TEST(VehicleYaml, ParseKeepsPathsAsWritten) {
  const VehicleConfig c = parse_vehicle_yaml(
      std::string(kMinimal) + "sensor: {calibration: cal/x.xml}\noutputs: {pose_file: p.csv}\n",
      "v.yaml");
  EXPECT_EQ(c.map.db, "map.ishotdb");
  EXPECT_EQ(c.sensor.calibration, "cal/x.xml");
  EXPECT_EQ(c.outputs.pose_file, "p.csv");
}

TEST(VehicleYaml, ReadResolvesRelativePathsAgainstTheFilesFolder) {
  const std::filesystem::path dir = std::filesystem::absolute(test::temp_dir()) / "site";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "vehicle.yaml";
  std::ofstream(file) << kHeader << R"(
map:
  db: maps/../maps/site.ishotdb
  model: model.yaml
  intensity: /abs/lut.yaml
  mount: ./mount.yaml
sensor:
  calibration: cal/vlp16.xml
outputs:
  pose_file: ../log/poses.csv
  udp: 127.0.0.1:5600
)";
  const VehicleConfig c = read_vehicle_yaml(file);
  EXPECT_EQ(c.map.db, (dir / "maps/site.ishotdb").string());
  EXPECT_EQ(c.map.model, (dir / "model.yaml").string());
  EXPECT_EQ(c.map.intensity, "/abs/lut.yaml");  // absolute: unchanged
  EXPECT_EQ(c.map.mount, (dir / "mount.yaml").string());
  EXPECT_EQ(c.sensor.calibration, (dir / "cal/vlp16.xml").string());
  EXPECT_EQ(c.outputs.pose_file, (dir.parent_path() / "log/poses.csv").string());
  EXPECT_EQ(c.outputs.udp, "127.0.0.1:5600");  // not a path

  // Empty paths stay empty (= none), not the folder.
  std::ofstream(file) << kMinimal;
  const VehicleConfig m = read_vehicle_yaml(file);
  EXPECT_EQ(m.map.model, "");
  EXPECT_EQ(m.sensor.calibration, "");
  EXPECT_EQ(m.outputs.pose_file, "");
  EXPECT_EQ(m.map.db, (dir / "map.ishotdb").string());
}

TEST(VehicleYaml, ReadOfAMissingFileNamesIt) {
  const std::filesystem::path file = test::temp_dir() / "absent.yaml";
  const std::string message = error_of([&] { (void)read_vehicle_yaml(file); });
  EXPECT_THAT(message, HasSubstr(file.string()));
  EXPECT_THAT(message, HasSubstr("cannot open"));
}

TEST(VehicleYaml, ValidationErrorsOfAFileNameTheFileAndTheKey) {
  const std::string message =
      parse_error(std::string(kMinimal) + "capacities: {points_per_scan: 5}\n");
  EXPECT_THAT(message,
              HasSubstr("v.yaml: capacities.points_per_scan must be 10000..50000000, got 5"));
}

TEST(VehicleYaml, UnknownKeysAreRefusedNamingThem) {
  struct Case {
    std::string yaml;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {std::string(kMinimal) + "warmup: 3\n", "v.yaml: unknown key 'warmup'"},
      {std::string(kMinimal) + "test_localize_delay_s: 1\n", "unknown key 'test_localize_delay_s'"},
      {std::string(kHeader) + "map: {db: a, mount: b, dbase: c}\n", "map: unknown key 'dbase'"},
      {std::string(kMinimal) + "sensor: {port: 1}\n", "sensor: unknown key 'port'"},
      {std::string(kMinimal) + "threads:\n  receive: {name: rx, priority: 3}\n",
       "threads.receive: unknown key 'priority'"},
      {std::string(kMinimal) + "localize: {xi_v: 0.2}\n", "localize: unknown key 'xi_v'"},
      {std::string(kMinimal) + "outputs: {csv: a.csv}\n", "outputs: unknown key 'csv'"},
      {std::string(kMinimal) + "capacities: {points: 3}\n", "capacities: unknown key 'points'"},
  };
  for (const Case& c : cases) EXPECT_THAT(parse_error(c.yaml), HasSubstr(c.expected)) << c.yaml;
}

TEST(VehicleYaml, WrongTypesAreRefusedNamingTheKey) {
  struct Case {
    std::string yaml;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"sensor: {lidar_port: abc}", "sensor.lidar_port: expected an integer >= 0, got 'abc'"},
      {"sensor: {lidar_port: 70000}", "sensor.lidar_port: out of range 0..65535: 70000"},
      {"sensor: {encoder_port: -1}", "sensor.encoder_port: expected an integer >= 0"},
      {"sensor: {model: [vlp16]}", "sensor.model: expected a string, got a sequence"},
      {"sensor: 3", "sensor: expected a mapping, got '3'"},
      {"capacities: {points_per_scan: -5}", "capacities.points_per_scan: expected an integer >= 0"},
      {"capacities: {max_keypoints: 1.5}", "capacities.max_keypoints: expected an integer"},
      {"capacities: {max_keypoints: 99999999999}", "capacities.max_keypoints: out of range"},
      {"threads: {workers: two}", "threads.workers: expected an integer, got 'two'"},
      {"threads: {receive: 5}", "threads.receive: expected a mapping"},
      {"threads: {assemble: {cpu: first}}", "threads.assemble.cpu: expected an integer"},
      {"threads: {lock_memory: maybe}", "threads.lock_memory: expected true or false"},
      {"outputs: {json_stdout: 1.0}", "outputs.json_stdout: expected true or false"},
      {"outputs: {health_period_s: soon}", "outputs.health_period_s: expected a number"},
      {"outputs: {health_period_s: }", "outputs.health_period_s: expected a number, got no value"},
      {"localize: {xi: [0.1]}", "localize.xi: expected a number, got a sequence"},
      {"localize: {seed: -1}", "localize.seed: expected an integer >= 0"},
      {"warmup_scans: {n: 1}", "warmup_scans: expected an integer, got a mapping"},
  };
  for (const Case& c : cases) {
    EXPECT_THAT(parse_error(std::string(kMinimal) + c.yaml + "\n"), HasSubstr(c.expected))
        << c.yaml;
  }
  EXPECT_THAT(parse_error(std::string(kHeader) + "map: {db: {a: 1}, mount: b}\n"),
              HasSubstr("map.db: expected a string, got a mapping"));
}

TEST(VehicleYaml, HeaderAndRequiredKeysAreChecked) {
  EXPECT_THAT(parse_error("format: ishot-mount\nversion: 1\nmap: {db: a, mount: b}\n"),
              HasSubstr("format: expected 'ishot-vehicle'"));
  EXPECT_THAT(parse_error("format: ishot-vehicle\nversion: 2\nmap: {db: a, mount: b}\n"),
              HasSubstr("version: only version 1 is supported"));
  EXPECT_THAT(parse_error("version: 1\nmap: {db: a, mount: b}\n"),
              HasSubstr("missing key 'format'"));
  EXPECT_THAT(parse_error("format: ishot-vehicle\nmap: {db: a, mount: b}\n"),
              HasSubstr("missing key 'version'"));
  EXPECT_THAT(parse_error(kHeader), HasSubstr("missing key 'map'"));
  EXPECT_THAT(parse_error(std::string(kHeader) + "map:\n"), HasSubstr("map: expected a mapping"));
  EXPECT_THAT(parse_error(std::string(kHeader) + "map: {mount: b}\n"),
              HasSubstr("map: missing key 'db'"));
  EXPECT_THAT(parse_error(std::string(kHeader) + "map: {db: a}\n"),
              HasSubstr("map: missing key 'mount'"));
  EXPECT_THAT(parse_error(std::string(kHeader) + "map: {db: \"\", mount: b}\n"),
              HasSubstr("map.db must be set"));
  EXPECT_THAT(parse_error(""), HasSubstr("v.yaml: expected a mapping"));
  EXPECT_THAT(parse_error("format: [unclosed\n"), HasSubstr("v.yaml: not valid YAML"));
}

TEST(VehicleConfigValidate, DefaultsWithAMapPass) {
  EXPECT_NO_THROW(validate(defaults_with_map()));
}

TEST(VehicleConfigValidate, BoundaryValuesPass) {
  VehicleConfig c = defaults_with_map();
  c.sensor.bind_address = "255.255.255.255";
  c.sensor.lidar_port = 1;
  c.sensor.encoder_port = 65535;
  c.sensor.receive_buffer_bytes = 64 * 1024;
  c.capacities.packets_in_flight = std::size_t{1} << 22;
  c.capacities.points_per_scan = 10'000;
  c.capacities.results_in_flight = 1;
  c.threads.receive.cpu = -1;
  c.threads.receive.fifo_priority = 99;
  c.threads.workers = 64;
  c.outputs.pose_file = "poses.tum";
  c.outputs.udp = "0.0.0.0:65535";
  c.outputs.health_period_s = 0.0;
  c.localize.voter.xi = 1e-9;
  c.localize.rotations = 100;
  c.localize.localizer.max_range_m = 1e-3f;
  c.warmup_scans = 0;
  EXPECT_NO_THROW(validate(c));
  c.capacities.packets_in_flight = 64;
  c.capacities.points_per_scan = 50'000'000;
  c.threads.workers = 1;
  c.localize.rotations = 1;
  c.localize.voter.xi = 0.999;
  c.outputs.udp = "10.1.2.3:1";
  c.outputs.pose_file = "/a.b/poses.csv";
  EXPECT_NO_THROW(validate(c));
}

TEST(VehicleConfigValidate, EachBadValueIsNamed) {
  struct Case {
    std::string what;
    std::function<void(VehicleConfig&)> spoil;
    std::string expected;
  };
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  constexpr double inf = std::numeric_limits<double>::infinity();
  const std::vector<Case> cases = {
      {"db", [](VehicleConfig& c) { c.map.db.clear(); }, "map.db must be set"},
      {"mount", [](VehicleConfig& c) { c.map.mount.clear(); }, "map.mount must be set"},
      {"bind", [](VehicleConfig& c) { c.sensor.bind_address = "localhost"; },
       "sensor.bind_address must be an IPv4 address"},
      {"bind 3 parts", [](VehicleConfig& c) { c.sensor.bind_address = "10.0.1"; }, "got '10.0.1'"},
      {"bind v6", [](VehicleConfig& c) { c.sensor.bind_address = "::1"; }, "sensor.bind_address"},
      {"lidar 0", [](VehicleConfig& c) { c.sensor.lidar_port = 0; },
       "sensor.lidar_port must be 1..65535, got 0"},
      {"encoder 0", [](VehicleConfig& c) { c.sensor.encoder_port = 0; },
       "sensor.encoder_port must be 1..65535, got 0"},
      {"same ports", [](VehicleConfig& c) { c.sensor.encoder_port = c.sensor.lidar_port; },
       "sensor.encoder_port must differ from sensor.lidar_port, both are 2368"},
      {"model", [](VehicleConfig& c) { c.sensor.sensor_model = "VLP-16"; },
       "sensor.model must be one of vlp16, puck-lite, puck-hires, hdl32e, vlp32c, got 'VLP-16'"},
      {"rcvbuf", [](VehicleConfig& c) { c.sensor.receive_buffer_bytes = 65535; },
       "sensor.receive_buffer_bytes must be >= 65536, got 65535"},
      {"packets low", [](VehicleConfig& c) { c.capacities.packets_in_flight = 63; },
       "capacities.packets_in_flight must be 64..4194304, got 63"},
      {"packets high",
       [](VehicleConfig& c) { c.capacities.packets_in_flight = (std::size_t{1} << 22) + 1; },
       "capacities.packets_in_flight must be 64..4194304, got 4194305"},
      {"points low", [](VehicleConfig& c) { c.capacities.points_per_scan = 9'999; },
       "capacities.points_per_scan must be 10000..50000000, got 9999"},
      {"points high", [](VehicleConfig& c) { c.capacities.points_per_scan = 50'000'001; },
       "capacities.points_per_scan must be 10000..50000000, got 50000001"},
      {"keypoints", [](VehicleConfig& c) { c.localize.localizer.max_keypoints = -1; },
       "capacities.max_keypoints must be >= 0, got -1"},
      {"results", [](VehicleConfig& c) { c.capacities.results_in_flight = 0; },
       "capacities.results_in_flight must be >= 1, got 0"},
      {"workers 0", [](VehicleConfig& c) { c.threads.workers = 0; },
       "threads.workers must be 1..64, got 0"},
      {"workers 65", [](VehicleConfig& c) { c.threads.workers = 65; },
       "threads.workers must be 1..64, got 65"},
      {"rx cpu", [](VehicleConfig& c) { c.threads.receive.cpu = -2; },
       "threads.receive.cpu must be >= -1, got -2"},
      {"asm prio", [](VehicleConfig& c) { c.threads.assemble.fifo_priority = 100; },
       "threads.assemble.fifo_priority must be 0..99, got 100"},
      {"loc prio", [](VehicleConfig& c) { c.threads.localize.fifo_priority = -1; },
       "threads.localize.fifo_priority must be 0..99, got -1"},
      {"loc cpu", [](VehicleConfig& c) { c.threads.localize.cpu = -5; },
       "threads.localize.cpu must be >= -1"},
      {"first cpu", [](VehicleConfig& c) { c.threads.first_worker_cpu = -2; },
       "threads.first_worker_cpu must be >= -1, got -2"},
      {"health <0", [](VehicleConfig& c) { c.outputs.health_period_s = -1.0; },
       "outputs.health_period_s must be a finite number >= 0, got -1"},
      {"health nan", [](VehicleConfig& c) { c.outputs.health_period_s = nan; },
       "outputs.health_period_s must be a finite number"},
      {"health inf", [](VehicleConfig& c) { c.outputs.health_period_s = inf; },
       "outputs.health_period_s must be a finite number"},
      {"pose ext", [](VehicleConfig& c) { c.outputs.pose_file = "poses.txt"; },
       "outputs.pose_file must end in .csv or .tum (the format), got 'poses.txt'"},
      {"pose no ext", [](VehicleConfig& c) { c.outputs.pose_file = "/log/csv"; },
       "outputs.pose_file must end in .csv or .tum"},
      {"udp no port", [](VehicleConfig& c) { c.outputs.udp = "10.0.0.1"; },
       "outputs.udp must be IPv4:port like 192.168.1.10:5600, got '10.0.0.1'"},
      {"udp port 0", [](VehicleConfig& c) { c.outputs.udp = "10.0.0.1:0"; }, "outputs.udp"},
      {"udp port big", [](VehicleConfig& c) { c.outputs.udp = "10.0.0.1:65536"; }, "outputs.udp"},
      {"udp port text", [](VehicleConfig& c) { c.outputs.udp = "10.0.0.1:http"; }, "outputs.udp"},
      {"udp host", [](VehicleConfig& c) { c.outputs.udp = "ground:5600"; }, "outputs.udp"},
      {"udp empty port", [](VehicleConfig& c) { c.outputs.udp = "10.0.0.1:"; }, "outputs.udp"},
      {"xi 0", [](VehicleConfig& c) { c.localize.voter.xi = 0.0; },
       "localize.xi must be in (0, 1) (a probability), got 0"},
      {"xi 1", [](VehicleConfig& c) { c.localize.voter.xi = 1.0; },
       "localize.xi must be in (0, 1)"},
      {"xi nan", [](VehicleConfig& c) { c.localize.voter.xi = nan; },
       "localize.xi must be in (0, 1)"},
      {"candidates", [](VehicleConfig& c) { c.localize.localizer.max_candidates = 0; },
       "localize.max_candidates must be >= 1, got 0"},
      {"dense residual",
       [](VehicleConfig& c) { c.localize.localizer.dense_fallback.accept_residual_m2 = 0.0; },
       "localize.dense_residual_m2 must be a finite number > 0 [m^2], got 0"},
      {"free space", [](VehicleConfig& c) { c.localize.localizer.max_free_space_violation = 1.5; },
       "localize.max_free_space_violation must be in [0, 1] (a share; 1 = no test), got 1.5"},
      {"constraint", [](VehicleConfig& c) { c.localize.localizer.min_weakest_constraint = -0.1; },
       "localize.min_weakest_constraint must be in [0, 1]"},
      {"competitors", [](VehicleConfig& c) { c.localize.localizer.uniqueness.competitors = -1; },
       "localize.competitors must be 0..100, got -1"},
      {"fit ratio", [](VehicleConfig& c) { c.localize.localizer.search_accept_fit_ratio = nan; },
       "localize.search_fit_ratio"},
      {"budget", [](VehicleConfig& c) { c.localize.localizer.time_budget_ms = -1.0; },
       "localize.time_budget_ms"},
      {"search residual",
       [](VehicleConfig& c) { c.localize.localizer.search_accept_residual_m2 = 0.0; },
       "localize.search_residual_m2 must be a finite number > 0 [m^2], got 0"},
      {"rotations 0", [](VehicleConfig& c) { c.localize.rotations = 0; },
       "localize.rotations must be 1..100, got 0"},
      {"rotations 101", [](VehicleConfig& c) { c.localize.rotations = 101; },
       "localize.rotations must be 1..100, got 101"},
      {"range 0", [](VehicleConfig& c) { c.localize.localizer.max_range_m = 0.0; },
       "localize.max_range_m must be a finite number > 0, got 0"},
      {"range inf", [](VehicleConfig& c) { c.localize.localizer.max_range_m = inf; },
       "localize.max_range_m must be a finite number > 0"},
      {"warmup", [](VehicleConfig& c) { c.warmup_scans = -1; },
       "warmup_scans must be >= 0, got -1"},
      {"delay", [](VehicleConfig& c) { c.test_localize_delay_s = -0.5; },
       "test_localize_delay_s must be a finite number >= 0, got -0.5"},
  };
  for (const Case& c : cases) {
    VehicleConfig config = defaults_with_map();
    c.spoil(config);
    EXPECT_THAT(error_of([&] { validate(config); }), HasSubstr(c.expected)) << c.what;
  }
}

// config/ does not link the driver, so it keeps its own list of model names: it must be exactly
// the driver's spellings.
TEST(VehicleConfigValidate, SensorModelNamesAgreeWithTheDriver) {
  for (const std::string_view name : kSensorModelNames) {
    const auto model = driver::parse_sensor_model(name);
    ASSERT_TRUE(model.has_value()) << name;
    EXPECT_EQ(driver::to_string(*model), name);
    VehicleConfig c = defaults_with_map();
    c.sensor.sensor_model = std::string(name);
    EXPECT_NO_THROW(validate(c)) << name;
  }
  // Every model the driver knows (the enum's values are 0..n-1) is accepted.
  int known = 0;
  for (uint8_t i = 0; i < 32; ++i) {
    const std::string_view name = driver::to_string(static_cast<driver::SensorModel>(i));
    if (name == "unknown") continue;
    ++known;
    VehicleConfig c = defaults_with_map();
    c.sensor.sensor_model = std::string(name);
    EXPECT_NO_THROW(validate(c)) << name;
  }
  EXPECT_EQ(known, static_cast<int>(kSensorModelNames.size()));
}

// The documented example parses, and every value it shows is the default (as it says).
TEST(VehicleYaml, TheDocumentedExampleParsesToTheDefaults) {
  // The source tree from this file's own path (tests/config/ -> the repository root).
  const std::filesystem::path example =
      std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "docs" /
      "vehicle.example.yaml";
  if (!std::filesystem::exists(example)) GTEST_SKIP() << "not found: " << example;
  std::ifstream in(example);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  expect_same(parse_vehicle_yaml(text, example.string()), defaults_with_map());
  // Every section and key is present in the example: removing any would be silently fine for
  // the parser, so check the text.
  for (const char* key : {"map:",
                          "db:",
                          "mount:",
                          "model:",
                          "intensity:",
                          "sensor:",
                          "bind_address:",
                          "lidar_port:",
                          "encoder_port:",
                          "calibration:",
                          "receive_buffer_bytes:",
                          "capacities:",
                          "packets_in_flight:",
                          "points_per_scan:",
                          "max_keypoints:",
                          "results_in_flight:",
                          "threads:",
                          "receive:",
                          "assemble:",
                          "localize:",
                          "name:",
                          "cpu:",
                          "fifo_priority:",
                          "workers:",
                          "first_worker_cpu:",
                          "lock_memory:",
                          "outputs:",
                          "json_stdout:",
                          "pose_file:",
                          "udp:",
                          "health_period_s:",
                          "seed:",
                          "xi:",
                          "max_candidates:",
                          "rotations:",
                          "max_range_m:",
                          "dense_residual_m2:",
                          "max_free_space_violation:",
                          "min_weakest_constraint:",
                          "competitors:",
                          "search_every_scan:",
                          "rest_of_map:",
                          "search_fit_ratio:",
                          "search_residual_m2:",
                          "time_budget_ms:",
                          "warmup_scans:"}) {
    EXPECT_THAT(text, HasSubstr(key)) << key;
  }
}

}  // namespace
}  // namespace ishot::config
