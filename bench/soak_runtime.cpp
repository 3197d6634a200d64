// Soak of the live runtime (runtime/pipeline.hpp, docs/runtime.md) on loopback: a Pipeline on a
// UdpPairSource (127.0.0.1, kernel-picked ports, live drop policies) fed in real time by a
// streamer thread that loops sim::stream_recordings over the test scans of one vehicle (gator +
// occlusion: they share test/gator/mount.yaml) for --minutes. Every --report-s seconds a row:
// resident memory, receive counters, scan ends, localizations and the latency percentiles, so a
// leak (RSS creeping), a drop (rx dropped, lost, superseded) or a latency drift shows. At the
// end: whether RSS grew by more than 5 % after the first report, and every drop. Not in CI (it
// runs for minutes); docs/runtime-bench.md has the measured table.
//
// Usage: soak_runtime --scenario-dir DIR [--minutes M (10)] [--report-s S (60)] [--workers N]
//   DIR: a scenario with map.ishotdb, model.yaml, intensity.yaml (tests/support/tiny_map.hpp;
//   bench_runtime --ishot makes it). Exit 0 clean (no drops, RSS steady), 1 otherwise, 2 usage.
//   SIGINT/SIGTERM end the soak early (with the final report).
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bench/runtime_map.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "config/vehicle_config.hpp"
#include "driver/decode/calibration.hpp"
#include "driver/decode/sensor.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/localize/model_voter.hpp"
#include "localizer/place_db/place_db.hpp"
#include "platform/clock.hpp"
#include "platform/signals.hpp"
#include "platform/thread.hpp"
#include "runtime/datagram_source.hpp"
#include "runtime/pipeline.hpp"
#include "sim/sensor/live.hpp"

namespace {

using namespace ishot;
namespace fs = std::filesystem;

constexpr int kBadUsage = 2;
constexpr double kRssGrowthLimit = 0.05;  // the "steady memory": +5 % after warm-up
constexpr int64_t kPollNs = 10 * platform::kNsPerMs;  // results_in_flight (64) never fills

struct Options {
  fs::path scenario;
  double minutes = 10.0;
  double report_s = 60.0;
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
    else if (a == "--minutes")
      o.minutes = std::stod(value());
    else if (a == "--report-s")
      o.report_s = std::stod(value());
    else if (a == "--workers")
      o.workers = std::stoi(value());
    else
      throw std::invalid_argument("unknown option " + a + " (see the header of soak_runtime.cpp)");
  }
  if (o.scenario.empty()) throw std::invalid_argument("--scenario-dir DIR is required");
  if (!(o.minutes > 0.0) || !(o.report_s > 0.0) || o.workers < 1) {
    throw std::invalid_argument("--minutes, --report-s > 0, --workers >= 1");
  }
  return o;
}

double rss_mib() {  // resident set: the second field of /proc/self/statm, in pages
  std::ifstream statm("/proc/self/statm");
  uint64_t size = 0, resident = 0;
  statm >> size >> resident;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) /
         (1024.0 * 1024.0);
}

double quantile(std::vector<double> v, double q) {  // nearest rank; 0 for none
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(q * static_cast<double>(v.size()) + 0.999999);
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

using Map = bench::RuntimeMap;

void print_header() {
  std::printf("%7s %8s %10s %7s %6s %17s %11s %8s %8s %8s %8s %9s %9s\n", "elapsed", "RSS",
              "datagrams", "rx drop", "lost", "scans c/b/sup", "loc/not", "s2p p50", "s2p p95",
              "s2p p99", "loc p50", "win p50", "win p99");
  std::printf("%7s %8s %10s %7s %6s %17s %11s %8s %8s %8s %8s %9s %9s\n", "[s]", "[MiB]", "", "",
              "", "", "", "[ms]", "[ms]", "[ms]", "[ms]", "[ms]", "[ms]");
}

void print_row(double elapsed_s, double rss, const runtime::PipelineStats& s,
               const std::vector<double>& window_ms) {
  const std::string scans = std::to_string(s.scans_complete) + "/" +
                            std::to_string(s.scans_broken) + "/" +
                            std::to_string(s.scans_superseded);
  const std::string loc = std::to_string(s.localized) + "/" + std::to_string(s.not_localized);
  std::printf("%7.0f %8.1f %10llu %7llu %6llu %17s %11s %8.1f %8.1f %8.1f %8.1f %9.1f %9.1f\n",
              elapsed_s, rss, static_cast<unsigned long long>(s.datagrams),
              static_cast<unsigned long long>(s.rx_dropped),
              static_cast<unsigned long long>(s.lost_packets), scans.c_str(), loc.c_str(),
              s.scan_to_pose.p50, s.scan_to_pose.p95, s.scan_to_pose.p99, s.localize.p50,
              quantile(window_ms, 0.50), quantile(window_ms, 0.99));
  std::fflush(stdout);
}

int run(const Options& o) {
  // Before any thread exists, so that every thread inherits the blocked mask.
  const platform::BlockedStopSignals signals;
  const fs::path gator = o.scenario / "test" / "gator",
                 occlusion = o.scenario / "test" / "occlusion";
  for (const fs::path& f :
       {o.scenario / "map.ishotdb", o.scenario / "model.yaml", o.scenario / "intensity.yaml",
        gator / "scan_000.pcap", gator / "mount.yaml", occlusion / "scan_000.pcap"}) {
    if (!fs::is_regular_file(f)) {
      std::fprintf(stderr,
                   "soak_runtime: %s is missing; make the scenario with `bench_runtime "
                   "--scenario-dir %s --ishot build/tools/ishot --repeat 1` (or as "
                   "tests/support/tiny_map.hpp does)\n",
                   f.c_str(), o.scenario.c_str());
      return kBadUsage;
    }
  }

  config::VehicleConfig c;  // the defaults of a vehicle.yaml without keys, live policies
  c.threads.workers = o.workers;
  runtime::UdpPairSource source("127.0.0.1", 0, 0, c.sensor.receive_buffer_bytes);
  // The packet stage classifies by port: the config must name the bound ones before the
  // Pipeline is made.
  c.sensor.bind_address = "127.0.0.1";
  c.sensor.lidar_port = source.lidar_port();
  c.sensor.encoder_port = source.encoder_port();
  c.map.db = (o.scenario / "map.ishotdb").string();
  c.map.model = (o.scenario / "model.yaml").string();
  c.map.intensity = (o.scenario / "intensity.yaml").string();
  c.map.mount = (gator / "mount.yaml").string();
  config::validate(c);
  const calib::MountModel mount = config::read_mount_yaml(gator / "mount.yaml");
  const driver::SensorModel model = *driver::parse_sensor_model(c.sensor.sensor_model);
  const driver::SensorCalibration calibration = driver::builtin_calibration(model);
  Map map(o.scenario, c);

  runtime::PipelineSetup setup;
  setup.mount = &mount;
  setup.lut = &map.lut;
  setup.localizer = &map.localizer;
  setup.sensor_model = model;
  setup.calibration = &calibration;
  runtime::Pipeline pipeline(c, setup, source);

  sim::LiveConfig live;
  live.lidar_port = c.sensor.lidar_port;
  live.encoder_port = c.sensor.encoder_port;
  std::atomic<bool> stop_stream{false};
  std::mutex stream_mutex;  // guards the two below
  sim::LiveStats streamed;
  uint64_t loops = 0;
  std::string stream_error;

  std::printf("soak_runtime: %s, %.1f min, report every %.0f s, lidar:%u encoder:%u, %d workers\n",
              o.scenario.c_str(), o.minutes, o.report_s, c.sensor.lidar_port, c.sensor.encoder_port,
              o.workers);
  pipeline.start();
  std::jthread streamer =
      platform::ThreadFactory{}.start({.name = "soak-stream"}, [&](std::stop_token) {
        try {
          while (!stop_stream.load()) {
            const sim::LiveStats s = sim::stream_recordings(
                {gator / "scan_000.pcap", occlusion / "scan_000.pcap"}, live, &stop_stream);
            std::lock_guard lock(stream_mutex);
            streamed.lidar += s.lidar;
            streamed.encoder += s.encoder;
            streamed.send_errors += s.send_errors;
            streamed.skipped += s.skipped;
            ++loops;
          }
        } catch (const std::exception& e) {
          std::lock_guard lock(stream_mutex);
          stream_error = e.what();
        }
      });
  print_header();

  const int64_t t0 = platform::monotonic_ns();
  const auto end_ns = t0 + static_cast<int64_t>(o.minutes * 60.0 * 1e9);
  const auto report_ns = static_cast<int64_t>(o.report_s * 1e9);
  int64_t next_report = t0 + report_ns;
  std::vector<double> window_ms, rss_rows;
  runtime::PoseRecord pose;
  int signal = 0;
  auto report = [&](int64_t now) {
    const double rss = rss_mib();
    rss_rows.push_back(rss);
    print_row(static_cast<double>(now - t0) * 1e-9, rss, pipeline.stats(), window_ms);
    window_ms.clear();
  };
  while (signal == 0 && !pipeline.finished()) {
    signal = signals.wait(kPollNs);
    while (pipeline.pop_result(pose)) window_ms.push_back(pose.latency_ms);
    const int64_t now = platform::monotonic_ns();
    if (now >= next_report) {
      report(now);
      next_report += report_ns;
    }
    if (now >= end_ns) break;
  }
  stop_stream.store(true);
  streamer.join();
  // Scans still in flight finish; then the stages stop.
  std::this_thread::sleep_for(std::chrono::seconds(1));
  pipeline.request_stop();
  while (!pipeline.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  pipeline.rethrow_failure();
  while (pipeline.pop_result(pose)) window_ms.push_back(pose.latency_ms);
  const int64_t now = platform::monotonic_ns();
  if (!window_ms.empty() || rss_rows.empty()) report(now);

  const runtime::PipelineStats s = pipeline.stats();
  std::printf("\nstreamed %llu loops: %llu LiDAR + %llu encoder datagrams, %llu send errors%s%s\n",
              static_cast<unsigned long long>(loops),
              static_cast<unsigned long long>(streamed.lidar),
              static_cast<unsigned long long>(streamed.encoder),
              static_cast<unsigned long long>(streamed.send_errors),
              stream_error.empty() ? "" : "; streamer failed: ", stream_error.c_str());
  if (signal != 0) std::printf("stopped early by signal %d\n", signal);
  const double growth = rss_rows.size() >= 2 ? rss_rows.back() / rss_rows.front() - 1.0 : 0.0;
  const bool rss_steady = growth <= kRssGrowthLimit;
  std::printf("RSS: %.1f MiB at the first report, %.1f at the end: %+.1f %% (%s %.0f %%)\n",
              rss_rows.front(), rss_rows.back(), growth * 100.0,
              rss_steady ? "steady, within" : "GREW by more than", kRssGrowthLimit * 100.0);
  const uint64_t drops = s.rx_dropped + s.lost_packets + s.scans_superseded + s.results_dropped +
                         s.scans_overflow + streamed.send_errors;
  std::printf(
      "drops: rx dropped %llu, lost packets %llu, superseded %llu, results dropped %llu, "
      "overflow %llu, send errors %llu: %s\n",
      static_cast<unsigned long long>(s.rx_dropped),
      static_cast<unsigned long long>(s.lost_packets),
      static_cast<unsigned long long>(s.scans_superseded),
      static_cast<unsigned long long>(s.results_dropped),
      static_cast<unsigned long long>(s.scans_overflow),
      static_cast<unsigned long long>(streamed.send_errors), drops == 0 ? "none" : "SOME");
  std::printf(
      "scans: %llu complete, %llu broken, %llu incomplete; %llu localized, %llu not; "
      "malformed %llu, clock jumps %llu\n",
      static_cast<unsigned long long>(s.scans_complete),
      static_cast<unsigned long long>(s.scans_broken),
      static_cast<unsigned long long>(s.scans_incomplete),
      static_cast<unsigned long long>(s.localized),
      static_cast<unsigned long long>(s.not_localized),
      static_cast<unsigned long long>(s.malformed), static_cast<unsigned long long>(s.clock_jumps));
  return rss_steady && drops == 0 && stream_error.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "soak_runtime: %s\n", e.what());
    return kBadUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak_runtime: error: %s\n", e.what());
    return 1;
  }
}
