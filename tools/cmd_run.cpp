// ishot run / ishot replay: the on-vehicle runtime (runtime/, docs/runtime.md) on the sensor's
// UDP ports or on a recording. This file only wires the config, the map and the outputs.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "config/mount_yaml.hpp"
#include "config/vehicle_yaml.hpp"
#include "platform/signals.hpp"
#include "runtime/datagram_source.hpp"
#include "runtime/pipeline.hpp"
#include "runtime/pose_output.hpp"
#include "runtime/sensor_source.hpp"
#include "runtime/supervisor.hpp"
#include "tools/commands.hpp"
#include "tools/localize_options.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::tools {
namespace {

namespace fs = std::filesystem;

struct Options {
  std::string config;
  std::string recording;  // replay only
  bool realtime = false;
  bool fast = false;  // the default; the flag only documents it
  // Overrides of the config's map files (replay without a vehicle.yaml).
  std::string db, model, intensity, mount;
  std::string pose_file;
  bool quiet_health = false;
  std::optional<double> time_budget_ms;
};

// Exit codes: 0 ran and stopped cleanly (end of the recording, SIGINT or SIGTERM); 1 a stage
// failed at run time; 2 bad config or input (nothing started).
constexpr int kStageFailed = 1;
constexpr int kBadInput = 2;

config::VehicleConfig load_config(const Options& o) {
  config::VehicleConfig c;
  if (!o.config.empty()) {
    workflow::require_file(o.config, "--config");
    c = config::read_vehicle_yaml(o.config);
  }
  if (!o.db.empty()) c.map.db = o.db;
  if (!o.model.empty()) c.map.model = o.model;
  if (!o.intensity.empty()) c.map.intensity = o.intensity;
  if (!o.mount.empty()) c.map.mount = o.mount;
  if (!o.pose_file.empty()) c.outputs.pose_file = o.pose_file;
  if (o.quiet_health) c.outputs.health_period_s = 0.0;
  if (o.time_budget_ms) c.localize.localizer.time_budget_ms = *o.time_budget_ms;
  if (c.map.mount.empty() && !o.recording.empty()) {  // as `ishot localize`: beside the scan
    c.map.mount = workflow::default_scan_mount(o.recording).string();
  }
  if (c.map.db.empty() || c.map.mount.empty()) {
    throw workflow::InputError(
        "no map: give --config vehicle.yaml (map.db, map.mount) or --db and --mount");
  }
  config::validate(c);
  return c;
}

int run_pipeline(const Options& o, bool live) {
  // Before any thread exists, so every thread inherits the blocked mask.
  const platform::BlockedStopSignals signals;
  const config::VehicleConfig c = load_config(o);
  workflow::require_file(c.map.mount, "map.mount");
  const calib::MountModel mount = config::read_mount_yaml(c.map.mount);

  const runtime::SensorSource in =
      live ? runtime::open_live_source(c.sensor)
           : runtime::open_recording_source(c.sensor, o.recording, o.realtime);
  runtime::DatagramSource& source = *in.source;

  workflow::LocalizeSetup setup(c.map.db, c.map.model, c.localize.localizer, c.threads.workers,
                                c.localize.voter);
  const std::optional<calib::IntensityLut> lut =
      workflow::read_lut_for(setup.features, c.map.intensity);

  runtime::PipelineSetup ps;
  ps.mount = &mount;
  ps.lut = lut ? &*lut : nullptr;
  ps.localizer = setup.localizer.get();
  ps.sensor_model = in.model;
  ps.calibration = &in.calibration;
  runtime::PoseOutputs outputs(c.outputs);
  runtime::Pipeline pipeline(c, ps, source);
  pipeline.start();
  if (live) {  // only now: a sensor stream that starts before this waits in the socket buffers
    const auto& udp = static_cast<const runtime::UdpPairSource&>(source);
    std::fprintf(stderr, "ishot run: listening on %s lidar:%u encoder:%u (Ctrl-C stops)\n",
                 c.sensor.bind_address.c_str(), udp.lidar_port(), udp.encoder_port());
  }
  try {
    const runtime::SupervisorResult r =
        runtime::supervise(pipeline, outputs, c.outputs.health_period_s, signals, stderr);
    std::fprintf(stderr, "ishot %s: %llu scans localized, %llu not; %s%s\n",
                 live ? "run" : "replay", static_cast<unsigned long long>(r.stats.localized),
                 static_cast<unsigned long long>(r.stats.not_localized), source.describe().c_str(),
                 outputs.write_errors() > 0 ? "; some outputs failed to write" : "");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ishot %s: error: a stage failed: %s\n", live ? "run" : "replay",
                 e.what());
    return kStageFailed;
  }
  return 0;
}

void add_common(CLI::App& cmd, Options& o) {
  cmd.add_option("--db", o.db, "Place database (overrides map.db)");
  cmd.add_option("--model", o.model, "Voting model YAML (overrides map.model)");
  cmd.add_option("--intensity", o.intensity, "Intensity LUT (overrides map.intensity)");
  cmd.add_option("--mount", o.mount,
                 "Mount YAML (overrides map.mount; replay: default RECORDING.mount.yaml or "
                 "mount.yaml beside it)");
  cmd.add_option("--pose-file", o.pose_file,
                 "Also write poses to this .csv or .tum file (overrides outputs.pose_file)");
  cmd.add_flag("--no-health", o.quiet_health,
               "No periodic health line (only the one at exit; overrides outputs.health_period_s)");
  cmd.add_option("--time-budget-ms", o.time_budget_ms,
                 "Wall-clock budget of one scan's localization [ms], 0 = unbounded (overrides "
                 "localize.time_budget_ms, default " +
                     std::to_string(std::lround(config::kVehicleTimeBudgetMs)) + ")")
      ->check(CLI::Range(workflow::knobs::kTimeBudgetMs.min, workflow::knobs::kTimeBudgetMs.max));
}

void wire(CLI::App* cmd, const std::shared_ptr<Options>& o, bool live) {
  cmd->callback([o, live] {
    int code = 0;
    try {
      code = run_pipeline(*o, live);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ishot %s: error: %s\n", live ? "run" : "replay", e.what());
      code = kBadInput;
    }
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace

void add_run_commands(CLI::App& app) {
  constexpr const char* kOutputs =
      "Poses: one JSON line per localized scan on stdout ({scan, t_start, t_end [s, LiDAR time "
      "line], success, status, pose: [x y z qx qy qz qw] (map frame, m), place_id, probability, "
      "icp_residual [m^2], latency_ms (scan complete -> pose), points, lost_packets, issues, "
      "time_ms}), optionally a CSV/TUM file and a UDP datagram; health and counters as a JSON "
      "line on stderr every second and at exit. Exit code 0 clean stop (end of recording, "
      "SIGINT, SIGTERM), 1 a stage failed, 2 bad config or input";
  auto run = std::make_shared<Options>();
  CLI::App* r = app.add_subcommand(
      "run", std::string("Live global localization on the vehicle: the VLP-16 and encoder UDP "
                         "ports through the staged pipeline (receive+decode, assemble+deskew, "
                         "calibrate+localize on fixed threads; the newest scan is kept when the "
                         "localizer is busy). ") +
                 kOutputs);
  r->add_option("--config", run->config, "vehicle.yaml (docs/vehicle.example.yaml)")->required();
  add_common(*r, *run);
  wire(r, run, true);

  auto replay = std::make_shared<Options>();
  CLI::App* p = app.add_subcommand(
      "replay", std::string("The same pipeline on a recording: --fast (default) as fast as it "
                            "goes and lossless, every scan localized bit for bit as `ishot "
                            "localize` would; --realtime paced by the record times with the "
                            "live drop policies. ") +
                    kOutputs);
  p->add_option("RECORDING", replay->recording, "Recording (.pcap with LiDAR and encoder data)")
      ->required();
  p->add_option("--config", replay->config, "vehicle.yaml (optional with --db and --mount)");
  auto* fast = p->add_flag("--fast", replay->fast, "As fast as possible, lossless (default)");
  p->add_flag("--realtime", replay->realtime, "Paced by the record times, live drop policies")
      ->excludes(fast);
  add_common(*p, *replay);
  wire(p, replay, false);
}

}  // namespace ishot::tools
