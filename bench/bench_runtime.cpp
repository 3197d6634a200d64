// The on-vehicle runtime (runtime/pipeline.hpp, docs/runtime.md) in fast replay, beside the two
// baselines it has to be judged against, measured in the same run on the same scans:
//  (a) runtime: each test scan (DIR/test/*/scan_000.pcap, its mount beside it) replayed through
//      the Pipeline as `ishot replay --fast` does (lossless: every scan localized); wall time from
//      start() until every stage ended, scans/s, datagrams/s, and scan complete -> pose latency.
//  (b) offline: the same scan the way `ishot localize` does it: pipeline::assemble_scan, the
//      same conversion (raw + LUT-calibrated intensity), Localizer::localize. The ratio runtime /
//      offline is the cost of the staged threads and queues on one scan (1.0 = none). The poses
//      of (a) and (b) must be equal bit for bit (the runtime's own contract): checked per scan.
//  (c) receive + assemble alone: PacketStage + continuous ScanBuilder (into a trivial ScanSink) on
//      the recording's datagrams read into memory first, so neither the file nor the localizer is
//      timed: datagrams/s, and the LiDAR data packet rate as a multiple of the VLP-16's 754
//      packets/s (single return: 18,080 firings/s / 24 per packet; VLP-16 manual, "Packet rate"),
//      i.e. how much headroom the decode + deskew stages have over real time.
// Timing: every repeat runs (a), (b) and (c) of every scan in turn, so all see the same machine
// load; the tables give the median over repeats and the best. Pipeline construction (it
// allocates every buffer up front) is timed on its own and not part of (a)'s wall time.
//
// Usage: bench_runtime --scenario-dir DIR [--repeat N] [--workers N] [--ishot PATH]
//   DIR holds a simulated scenario with map.ishotdb, model.yaml, intensity.yaml (made as
//   tests/support/tiny_map.hpp does). Missing and --ishot given: the tiny one is made in DIR.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bench/runtime_map.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "config/vehicle_config.hpp"
#include "driver/io/capture_replay.hpp"
#include "driver/io/pcap_reader.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/localize/model_voter.hpp"
#include "localizer/place_db/place_db.hpp"
#include "pipeline/packet_stage.hpp"
#include "pipeline/scan_assembler.hpp"
#include "pipeline/scan_builder.hpp"
#include "platform/clock.hpp"
#include "platform/statistics.hpp"
#include "platform/worker_pool.hpp"
#include "runtime/datagram_source.hpp"
#include "runtime/pipeline.hpp"
#include "workflow/scan_input.hpp"

namespace {

using namespace ishot;
namespace fs = std::filesystem;

constexpr double kVlp16PacketsPerS = 754.0;  // single return (VLP-16 user manual)
constexpr int kBadUsage = 2;

struct Options {
  fs::path scenario;
  fs::path ishot;  // optional: makes the tiny scenario when DIR has none
  int repeat = 5;
  int workers = 2;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--scenario-dir")
      o.scenario = value();
    else if (a == "--ishot")
      o.ishot = value();
    else if (a == "--repeat")
      o.repeat = std::stoi(value());
    else if (a == "--workers")
      o.workers = std::stoi(value());
    else
      throw std::invalid_argument("unknown option " + a + " (see the header of bench_runtime.cpp)");
  }
  if (o.scenario.empty()) throw std::invalid_argument("--scenario-dir DIR is required");
  if (o.repeat < 1 || o.workers < 1) throw std::invalid_argument("--repeat, --workers >= 1");
  return o;
}

// ---- the scenario ------------------------------------------------------------------------------

bool has_map(const fs::path& dir) {
  return fs::is_regular_file(dir / "map.ishotdb") && fs::is_regular_file(dir / "model.yaml") &&
         fs::is_regular_file(dir / "intensity.yaml") && fs::is_directory(dir / "test");
}

// The commands of tests/support/tiny_map.hpp, in the order they depend on each other.
std::vector<std::string> tiny_commands(const fs::path& ishot, const fs::path& dir) {
  const std::string b = ishot.string(), w = dir.string();
  return {b + " simulate --scenario tiny --seed 3 --out " + w,
          b + " calibrate-intensity " + w + "/calibration/drive.pcap --mount " + w +
              "/calibration/mount.yaml --trajectory " + w +
              "/calibration/trajectory.tum --quiet --out " + w + "/intensity.yaml",
          b + " build-map --recording " + w + "/map --intensity " + w +
              "/intensity.yaml --threads 2 --out " + w + "/map.ishotdb",
          b + " fit-model --db " + w + "/map.ishotdb --scans " + w + "/train --intensity " + w +
              "/intensity.yaml --threads 2 --out " + w + "/model.yaml"};
}

bool ensure_scenario(const Options& o) {
  if (has_map(o.scenario)) return true;
  const auto commands = tiny_commands(o.ishot.empty() ? "ishot" : o.ishot, o.scenario);
  if (o.ishot.empty()) {
    std::fprintf(stderr,
                 "bench_runtime: %s has no map.ishotdb + model.yaml + intensity.yaml + test/.\n"
                 "Make the tiny scenario (~20 s) with --ishot build/tools/ishot, or by hand:\n",
                 o.scenario.c_str());
    for (const auto& c : commands) std::fprintf(stderr, "  %s\n", c.c_str());
    return false;
  }
  std::printf("making the tiny scenario in %s\n", o.scenario.c_str());
  for (const auto& c : commands) {
    const std::string quiet = c + " > /dev/null";
    if (std::system(quiet.c_str()) != 0) {
      std::fprintf(stderr, "bench_runtime: failed: %s\n", c.c_str());
      return false;
    }
  }
  return has_map(o.scenario);
}

struct TestScan {
  std::string name;  // test set / scan
  fs::path pcap;
  calib::MountModel mount;
  driver::SensorModel model = driver::SensorModel::kVlp16;
  driver::SensorCalibration calibration;
  std::vector<uint8_t> bytes;  // (c): every datagram's payload, back to back
  std::vector<driver::Datagram> datagrams;
};

std::vector<TestScan> test_scans(const fs::path& dir) {
  std::vector<fs::path> sets;
  for (const auto& e : fs::directory_iterator(dir / "test")) {
    if (fs::is_regular_file(e.path() / "scan_000.pcap")) sets.push_back(e.path());
  }
  std::sort(sets.begin(), sets.end());
  std::vector<TestScan> out;
  for (const auto& set : sets) {
    TestScan s;
    s.name = set.filename().string() + "/scan_000";
    s.pcap = set / "scan_000.pcap";
    // The scan's own mount (pole: per-scan height), else the set's, as `ishot localize` picks.
    const fs::path own = set / "scan_000.mount.yaml";
    s.mount = config::read_mount_yaml(fs::is_regular_file(own) ? own : set / "mount.yaml");
    // Model and calibration as `ishot replay` decides them (the offline assembler's probe).
    const driver::CaptureReplay probe(s.pcap);
    s.model = probe.model().model;
    s.calibration = probe.calibration();
    driver::PcapReader reader(s.pcap);
    std::vector<std::size_t> offsets;
    while (const auto d = reader.next()) {
      offsets.push_back(s.bytes.size());
      s.bytes.insert(s.bytes.end(), d->payload.begin(), d->payload.end());
      s.datagrams.push_back(*d);
    }
    for (std::size_t i = 0; i < s.datagrams.size(); ++i) {  // views into `bytes`, now final
      s.datagrams[i].payload = {s.bytes.data() + offsets[i], s.datagrams[i].payload.size()};
    }
    out.push_back(std::move(s));
  }
  if (out.empty()) throw std::runtime_error((dir / "test").string() + ": no */scan_000.pcap");
  return out;
}

using Map = bench::RuntimeMap;

// ---- statistics ----------------------------------------------------------------------------

double best(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end());
}
double sum(const std::vector<double>& v) {
  double s = 0.0;
  for (const double x : v) s += x;
  return s;
}

double ms_since(int64_t t0_ns) {
  return static_cast<double>(platform::monotonic_ns() - t0_ns) * 1e-6;
}

// ---- (a) runtime ---------------------------------------------------------------------------

struct RuntimeRun {
  double construct_ms = 0, wall_ms = 0;
  runtime::PipelineStats stats;
  std::vector<runtime::PoseRecord> poses;
};

RuntimeRun run_runtime(const config::VehicleConfig& c, Map& map, const TestScan& s) {
  runtime::PipelineSetup setup;
  setup.mount = &s.mount;
  setup.lut = &map.lut;
  setup.localizer = &map.localizer;
  setup.sensor_model = s.model;
  setup.calibration = &s.calibration;
  runtime::PcapSource source(s.pcap, /*realtime=*/false);
  RuntimeRun r;
  int64_t t0 = platform::monotonic_ns();
  runtime::Pipeline pipeline(c, setup, source);
  r.construct_ms = ms_since(t0);
  t0 = platform::monotonic_ns();
  pipeline.start();
  runtime::PoseRecord pose;
  while (!pipeline.finished()) {
    while (pipeline.pop_result(pose)) r.poses.push_back(pose);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  r.wall_ms = ms_since(t0);
  while (pipeline.pop_result(pose)) r.poses.push_back(pose);
  pipeline.rethrow_failure();
  r.stats = pipeline.stats();
  return r;
}

// ---- (b) offline ---------------------------------------------------------------------------

struct OfflineRun {
  double assemble_ms = 0, convert_ms = 0, localize_ms = 0;
  localizer::LocalizeResult result;
  [[nodiscard]] double total_ms() const { return assemble_ms + convert_ms + localize_ms; }
};

// Assembled, converted (workflow/scan_input.hpp) and localized as `ishot localize` does.
OfflineRun run_offline(Map& map, const TestScan& s, platform::WorkerPool& pool) {
  OfflineRun r;
  int64_t t0 = platform::monotonic_ns();
  const pipeline::Scan scan =
      pipeline::assemble_scan(s.pcap, s.mount, nullptr, pipeline::AssemblyConfig{});
  r.assemble_ms = ms_since(t0);
  t0 = platform::monotonic_ns();
  localizer::Cloud cloud;
  std::vector<float> calibrated;
  workflow::to_localizer_input(scan.cloud, &map.lut, cloud, calibrated);
  const Eigen::Vector3f viewpoint = s.mount.T_base_mount.translation().cast<float>();
  r.convert_ms = ms_since(t0);
  t0 = platform::monotonic_ns();
  r.result = map.localizer.localize(cloud, calibrated, viewpoint, pool);
  r.localize_ms = ms_since(t0);
  return r;
}

bool same_pose(const localizer::LocalizeResult& a, const localizer::LocalizeResult& b) {
  return a.success == b.success && a.place_id == b.place_id &&
         a.T_map_base.matrix() == b.T_map_base.matrix();
}

// ---- (c) receive + assemble ------------------------------------------------------------------

class CountingSink final : public pipeline::ScanSink {
 public:
  explicit CountingSink(std::size_t capacity) : cloud_(capacity) {}
  pipeline::AssembledCloud* acquire() noexcept override { return &cloud_; }
  void release(pipeline::AssembledCloud*, const pipeline::AssemblyReport& report,
               pipeline::ScanEnd end) noexcept override {
    if (end == pipeline::ScanEnd::kComplete) ++complete, points += report.points_out;
  }
  uint64_t complete = 0, points = 0;

 private:
  pipeline::AssembledCloud cloud_;
};

struct AssembleRun {
  double ms = 0;
  uint64_t lidar = 0, complete = 0, points = 0;
};

AssembleRun run_assemble(const config::VehicleConfig& c, const TestScan& s) {
  // The runtime's own settings (runtime/pipeline.cpp Impl: stage and assembly config).
  pipeline::PacketStage stage(s.model, s.calibration,
                              {.lidar_port = c.sensor.lidar_port,
                               .encoder_port = c.sensor.encoder_port,
                               .reanchor_on_clock_jump = true});
  pipeline::AssemblyConfig a;
  a.rotations = c.localize.rotations;
  a.max_range_m = c.localize.localizer.max_range_m;
  a.lidar_port = c.sensor.lidar_port;
  a.encoder_port = c.sensor.encoder_port;
  CountingSink sink(c.capacities.points_per_scan);
  pipeline::ScanBuilder builder(s.mount, a, stage.packet_points(), sink);
  pipeline::PacketPoints points(stage.packet_points());
  const int64_t t0 = platform::monotonic_ns();
  for (const driver::Datagram& d : s.datagrams) builder.on_event(stage.process(d, points), points);
  builder.finish();
  AssembleRun r;
  r.ms = ms_since(t0);
  r.lidar = stage.stats().lidar;
  r.complete = sink.complete;
  r.points = sink.points;
  return r;
}

// ---- the run ---------------------------------------------------------------------------------

struct PerScan {  // every repeat of one scan
  std::vector<double> construct_ms, wall_ms, latency_ms, localize_ms;
  std::vector<double> offline_ms, off_assemble_ms, off_localize_ms;
  std::vector<double> assemble_ms;
  uint64_t datagrams = 0, lidar = 0, localized = 0, runs = 0, complete_c = 0;
  uint64_t differing = 0;  // repeats whose runtime pose != offline pose
  uint64_t success = 0;    // runtime localizations that succeeded
  uint64_t lost = 0, dropped = 0, superseded = 0;
};

int run(const Options& o) {
  if (!ensure_scenario(o)) return kBadUsage;
  config::VehicleConfig c;  // defaults, as `ishot replay --db --mount` without a vehicle.yaml
  c.threads.workers = o.workers;
  c.map.db = (o.scenario / "map.ishotdb").string();
  c.map.model = (o.scenario / "model.yaml").string();
  c.map.intensity = (o.scenario / "intensity.yaml").string();
  c.map.mount = "per scan";  // each scan's own (TestScan::mount); validate() wants one named
  config::validate(c);
  std::vector<TestScan> scans = test_scans(o.scenario);
  Map map(o.scenario, c);
  platform::WorkerPool pool(platform::ThreadFactory{}, {o.workers, "bench-loc", -1});

  std::vector<PerScan> per(scans.size());
  for (int rep = 0; rep < o.repeat; ++rep) {
    for (std::size_t k = 0; k < scans.size(); ++k) {
      const TestScan& s = scans[k];
      PerScan& m = per[k];
      const RuntimeRun rt = run_runtime(c, map, s);
      const OfflineRun off = run_offline(map, s, pool);
      const AssembleRun as = run_assemble(c, s);
      m.construct_ms.push_back(rt.construct_ms);
      m.wall_ms.push_back(rt.wall_ms);
      for (const auto& p : rt.poses) {
        m.latency_ms.push_back(p.latency_ms);
        if (p.result.success) ++m.success;
      }
      m.localize_ms.push_back(rt.stats.localize.p50);
      m.offline_ms.push_back(off.total_ms());
      m.off_assemble_ms.push_back(off.assemble_ms);
      m.off_localize_ms.push_back(off.localize_ms);
      m.assemble_ms.push_back(as.ms);
      m.datagrams += rt.stats.datagrams;
      m.lidar = as.lidar;
      m.localized += rt.poses.size();
      m.complete_c = as.complete;
      m.lost += rt.stats.lost_packets;
      m.dropped += rt.stats.rx_dropped + rt.stats.results_dropped;
      m.superseded += rt.stats.scans_superseded;
      if (rt.poses.size() != 1 || !same_pose(rt.poses.front().result, off.result)) ++m.differing;
      ++m.runs;
    }
  }

  std::printf(
      "\nbench_runtime: %s, %zu test scans x %d repeats, %d localize workers, "
      "%u hardware threads\n",
      o.scenario.c_str(), scans.size(), o.repeat, o.workers, std::thread::hardware_concurrency());
  std::printf("times: median over repeats (best in brackets)\n\n");

  std::printf("(a) runtime fast replay vs (b) offline assemble_scan + localize, per scan\n");
  std::printf("%-20s %9s %16s %16s %16s %8s %8s %10s %9s\n", "scan", "datagrams", "runtime wall ms",
              "offline ms", "  of it localize", "rt/off", "constr", "same pose", "localized");
  std::vector<double> all_latency;
  double wall_total = 0, offline_total = 0, datagrams_total = 0, scans_total = 0;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const PerScan& m = per[k];
    std::printf(
        "%-20s %9llu %8.1f (%5.1f) %8.1f (%5.1f) %8.1f (%5.1f) %8.3f %6.1fms %6llu/%llu "
        "%6llu/%llu\n",
        scans[k].name.c_str(), static_cast<unsigned long long>(m.datagrams / m.runs),
        platform::median(m.wall_ms), best(m.wall_ms), platform::median(m.offline_ms),
        best(m.offline_ms), platform::median(m.off_localize_ms), best(m.off_localize_ms),
        platform::median(m.wall_ms) / platform::median(m.offline_ms),
        platform::median(m.construct_ms), static_cast<unsigned long long>(m.runs - m.differing),
        static_cast<unsigned long long>(m.runs), static_cast<unsigned long long>(m.success),
        static_cast<unsigned long long>(m.runs));
    all_latency.insert(all_latency.end(), m.latency_ms.begin(), m.latency_ms.end());
    wall_total += sum(m.wall_ms);
    offline_total += sum(m.offline_ms);
    datagrams_total += static_cast<double>(m.datagrams);
    scans_total += static_cast<double>(m.localized);
  }
  std::printf("%-20s %9s %16.1f %16.1f %16s %8.3f\n", "all (sum of runs)", "", wall_total,
              offline_total, "", wall_total / offline_total);

  uint64_t lost = 0, dropped = 0, superseded = 0;
  for (const auto& m : per) lost += m.lost, dropped += m.dropped, superseded += m.superseded;
  std::printf("\n(a) runtime fast replay, sustained over every run\n");
  std::printf("%-44s %12s\n", "quantity", "value");
  std::printf("%-44s %12.2f\n", "scans localized / s", scans_total / (wall_total * 1e-3));
  std::printf("%-44s %12.0f\n", "datagrams / s (LiDAR + encoder)",
              datagrams_total / (wall_total * 1e-3));
  std::printf("%-44s %12.1f\n", "scan complete -> pose p50 [ms]",
              platform::percentile(all_latency, 0.50));
  std::printf("%-44s %12.1f\n", "scan complete -> pose p95 [ms]",
              platform::percentile(all_latency, 0.95));
  std::printf("%-44s %12.1f\n", "scan complete -> pose p99 [ms]",
              platform::percentile(all_latency, 0.99));
  std::printf("%-44s %12zu\n", "  over scans", all_latency.size());
  std::printf("%-44s %12llu\n", "lost / dropped / superseded (must be 0)",
              static_cast<unsigned long long>(lost + dropped + superseded));

  std::printf("\n(c) receive + assemble alone (PacketStage + ScanBuilder, datagrams in memory)\n");
  std::printf("%-20s %9s %9s %14s %14s %14s %10s %9s\n", "scan", "datagrams", "LiDAR", "time ms",
              "datagrams/s", "LiDAR pkts/s", "x realtime", "complete");
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const PerScan& m = per[k];
    const TestScan& s = scans[k];
    const double ms = platform::median(m.assemble_ms);
    const double n = static_cast<double>(s.datagrams.size());
    const double lidar_per_s = static_cast<double>(m.lidar) / (ms * 1e-3);
    std::printf("%-20s %9zu %9llu %6.1f (%5.1f) %14.0f %14.0f %10.1f %9llu\n", s.name.c_str(),
                s.datagrams.size(), static_cast<unsigned long long>(m.lidar), ms,
                best(m.assemble_ms), n / (ms * 1e-3), lidar_per_s, lidar_per_s / kVlp16PacketsPerS,
                static_cast<unsigned long long>(m.complete_c));
  }
  std::printf(
      "\nrt/off: runtime wall / offline time (medians). constr: Pipeline construction (buffers), "
      "not in the wall time.\nx realtime: LiDAR packets/s over the VLP-16's %.0f packets/s.\n",
      kVlp16PacketsPerS);
  bool all_same = true;
  for (const auto& m : per) all_same = all_same && m.differing == 0;
  if (!all_same) std::printf("WARNING: some runtime poses differ from the offline ones\n");
  return all_same && lost + dropped + superseded == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "bench_runtime: %s\n", e.what());
    return kBadUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_runtime: error: %s\n", e.what());
    return 1;
  }
}
