#pragma once
// Everything the on-vehicle runtime (runtime/, docs/runtime.md) needs, with defaults and units.
// Read from vehicle.yaml (config/vehicle_yaml.hpp) or filled by the replay command; validate()
// checks it at start-up, before any thread runs.
#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

#include "localizer/localize/localizer.hpp"
#include "localizer/voting/voter.hpp"
#include "platform/thread.hpp"

namespace ishot::config {

class VehicleConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct MapFiles {         // paths; relative ones are relative to vehicle.yaml's folder
  std::string db;         // place database (ishot build-map)
  std::string model;      // voting model (ishot fit-model); empty: plain vote counting
  std::string intensity;  // intensity LUT; required when the map is ISHOT-C
  std::string mount;      // mount YAML of this vehicle
};

struct SensorInput {
  std::string bind_address = "0.0.0.0";         // IPv4 of the interface the sensor sends to
  uint16_t lidar_port = 2368;                   // Velodyne factory default (driver/io/datagram.hpp)
  uint16_t encoder_port = 2370;                 // ours (docs/encoder.md)
  std::string sensor_model = "vlp16";           // one of kSensorModelNames
  std::string calibration;                      // Velodyne XML; empty: the model's built-in table
  int receive_buffer_bytes = 16 * 1024 * 1024;  // SO_RCVBUF per socket (docs/live.md)
};

// Fixed at start-up; overflow is counted, never a reallocation.
struct Capacities {
  // Datagrams between the receive and assembly stages (~1,900/s for a VLP-16 + 1 kHz encoder:
  // 8192 is ~4 s of slack).
  std::size_t packets_in_flight = 8192;
  // Points of one assembled scan: 2 mount turns at 0.5 rev/s of a VLP-16 (~300k points/s) is
  // 1.2 M; beyond this a scan is discarded as overflow.
  std::size_t points_per_scan = 1'500'000;
  std::size_t results_in_flight = 64;  // localizations waiting for the output thread
};

struct StageThreads {
  platform::ThreadConfig receive{.name = "ishot-rx"};
  platform::ThreadConfig assemble{.name = "ishot-asm"};
  platform::ThreadConfig localize{.name = "ishot-loc"};
  int workers = 2;            // the localize stage's pool, including its own thread
  int first_worker_cpu = -1;  // pin pool worker k to this + k - 1; -1: no pinning
  bool lock_memory = false;   // mlockall at start-up (warns when not permitted)
};

struct Outputs {
  bool json_stdout = true;       // one JSON line per localization on stdout
  std::string pose_file;         // .csv or .tum by extension; empty: none
  std::string udp;               // "address:port" for one datagram per localization; empty: none
  double health_period_s = 1.0;  // health line on stderr (0: only at exit)
};

// One scan's localization at most on a vehicle [ms]: the vehicle's and the CLI's default (the
// library's own is unbounded).
inline constexpr double kVehicleTimeBudgetMs = 1000.0;

// vehicle.yaml's localize: section, read straight into the localizer's and the voter's own
// configs (their defaults are the libraries', docs/vehicle.example.yaml lists the keys), except
// the time budget, bounded on a vehicle.
struct LocalizeSettings {
  localizer::LocalizerConfig localizer = [] {
    localizer::LocalizerConfig c;
    c.time_budget_ms = kVehicleTimeBudgetMs;
    return c;
  }();
  localizer::VoterConfig voter;  // xi
  int rotations = 2;             // mount turns per scan (the paper: 2)
};

struct VehicleConfig {
  MapFiles map;
  SensorInput sensor;
  Capacities capacities;
  StageThreads threads;
  Outputs outputs;
  LocalizeSettings localize;
  // Scans that warm the pipeline up (first-time allocations) before allocations are counted.
  int warmup_scans = 1;
  // Testing only (no vehicle.yaml key): extra wall time in the localize stage per scan, to
  // exercise back-pressure.
  double test_localize_delay_s = 0.0;
};

// The sensor models validate() accepts: the spellings of driver::to_string(SensorModel)
// (driver/decode/sensor.cpp). config/ does not link the driver, so the two lists must agree;
// tests/config/vehicle_yaml_test.cpp checks that they do.
inline constexpr std::array<std::string_view, 5> kSensorModelNames = {
    "vlp16", "puck-lite", "puck-hires", "hdl32e", "vlp32c"};

// Throws VehicleConfigError on the first bad value, naming it by its vehicle.yaml key (the field
// path, except SensorInput::sensor_model is `sensor.model`), e.g.
// "capacities.points_per_scan must be 10000..50000000, got 5". Start-up only (allocates).
void validate(const VehicleConfig& config);

}  // namespace ishot::config
