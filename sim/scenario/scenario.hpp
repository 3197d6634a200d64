#pragma once
// Scenario generation: the paper's datasets, simulated (`ishot simulate`). One seeded world; a
// mapping drive along its roads; a calibration drive; a training set of static scans; test sets
// gator (vehicle, within 10 m of the mapping route, random heading), pole (no vehicle, sensor
// levelled at 0.8-2.5 m), occlusion (next to structures, with people and crates close by that
// the map does not have), offroute (vehicle, 8-15 m from every part of the mapping route) and
// changed (vehicle, near the route, on a site whose movable things changed since the mapping)
// and dual (vehicle, near the route, recorded in dual-return mode).
// Output layout: docs/simulator.md. Same config -> same bytes.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/scenario/route.hpp"
#include "sim/scenario/site_changes.hpp"
#include "sim/sensor/recording.hpp"
#include "sim/world/world.hpp"

namespace ishot::sim {

enum class ScenarioSize : uint8_t { kTiny, kSmall, kPaper };

[[nodiscard]] std::optional<ScenarioSize> parse_scenario_size(const std::string& name) noexcept;
[[nodiscard]] const char* to_string(ScenarioSize size) noexcept;

struct ScanSetConfig {
  int scans = 0;
  double max_offset_from_route_m = 10.0;  // scan positions within this of the mapping route
  // > 0: and at least this far from every part of the route (the offroute set).
  double min_offset_from_route_m = 0.0;
  double clearance_m = 3.0;  // free ground around the sensor (vehicle footprint)
  // < 1: every other scan (the odd ones) stands where at most this share of the route within
  // 40 m sees its sensor (a line of sight at mount height): behind sheds, containers and
  // vehicles, in parts of the site the mapping drive saw partly; where the site has no such
  // spot, the least visible of 200 free ones (truth/scans.csv has each scan's visibility).
  double hidden_max_route_visibility = 1.0;
  // The odd scans' recordings on a real network: this share of their LiDAR data packets lost,
  // this share arriving after the next (NetworkConfig; truth/scans.csv counts both per scan).
  double odd_scans_packet_loss = 0.0;
  double odd_scans_packet_reorder = 0.0;
  // Recorded in the VLP-16's dual-return mode (each firing's strongest and last echo; the
  // second strongest when they are one), not in the mapping drive's strongest-return mode.
  bool dual_return = false;
};

struct ScenarioConfig {
  ScenarioSize size = ScenarioSize::kSmall;
  uint64_t seed = 1;
  WorldConfig world;
  RouteConfig route;
  RecordingConfig recording;  // sensor, vehicle mount, network; seed replaced per recording
  double calibration_drive_s = 120.0;
  double scan_duration_s = 4.6;  // two mount rotations at 0.5 rev/s plus 0.3 s either side
  ScanSetConfig train, gator, pole, occlusion;
  // Vehicle scans 8-15 m from the mapping route, any heading, every other one hidden from most of
  // the route: the parts of the site the mapping drive saw only partly (a real vehicle stops off
  // the mapped route). Made only with scans > 0.
  ScanSetConfig offroute{.scans = 0,
                         .max_offset_from_route_m = 15.0,
                         .min_offset_from_route_m = 8.0,
                         .clearance_m = 3.0,
                         .hidden_max_route_visibility = 0.25};
  // Vehicle scans near the route (as gator) of a site that changed after the mapping drive:
  // vehicles and containers removed, moved and added, people about (site_changes.hpp); the odd
  // ones recorded on a lossy network (0.1 % of the data packets lost, 0.1 % late). Made only
  // with scans > 0.
  ScanSetConfig changed{
      .scans = 0, .odd_scans_packet_loss = 0.001, .odd_scans_packet_reorder = 0.001};
  // Vehicle scans near the route (as gator) recorded in dual-return mode: about twice the
  // points, the second echoes off edges, foliage and through gaps, against a map recorded with
  // the strongest return. Made only with scans > 0.
  ScanSetConfig dual{.scans = 0, .dual_return = true};
  SiteChangeConfig site_changes;
  double pole_height_min_m = 0.8;
  double pole_height_max_m = 2.5;
  int occluders_min = 1, occluders_max = 3;      // people / crates placed 1.2-3.5 m from the sensor
  int64_t epoch_ns = 1'772'413'200'000'000'000;  // 2026-03-02T01:00:00Z: first recording's start
  int threads = 2;                               // recordings are written in parallel
};

// The preset of a size: tiny (unit tests, seconds), small (the demo), paper (438 places' worth,
// 58/41/31 test scans, 30 offroute, 30 changed and 20 dual).
[[nodiscard]] ScenarioConfig scenario_preset(ScenarioSize size, uint64_t seed);

struct ScenarioReport {
  int recordings = 0;
  double lidar_seconds = 0.0;  // simulated LiDAR time over all recordings
  double wall_seconds = 0.0;
  uint64_t lidar_packets = 0;
  double route_length_m = 0.0;
};

using ScenarioProgress = std::function<void(const std::string& line)>;

// Writes the scenario folder `out` (created; existing files are overwritten). Throws on setup
// errors (unwritable folder, impossible config) with a message naming the problem.
ScenarioReport generate_scenario(const ScenarioConfig& config, const std::filesystem::path& out,
                                 const ScenarioProgress& progress = {});

}  // namespace ishot::sim
