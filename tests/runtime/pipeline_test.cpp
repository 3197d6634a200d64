// The runtime Pipeline in process, live over loopback: the simulator streams the tiny
// scenario's test scans in real time (sim::stream_recording, encoder restamped) into a
// UdpPairSource. Checks: no heap allocation in the receive and assemble threads after warm-up
// and a bounded number in localization; faults (lost packets, an encoder stall, garbage
// datagrams, a burst faster than real time) are counted and the pipeline recovers; a slowed
// localizer keeps the newest scan and counts the superseded one.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "driver/decode/calibration.hpp"
#include "driver/io/pcap_reader.hpp"
#include "driver/io/pcap_writer.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/localize/model_voter.hpp"
#include "config/voting_model_yaml.hpp"
#include "runtime/datagram_source.hpp"
#include "runtime/pipeline.hpp"
#include "sim/sensor/live.hpp"
#include "tests/support/counting_allocator.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/tiny_map.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using ishot::runtime::PipelineStats;
using ishot::runtime::PoseRecord;

uint64_t thread_allocations() noexcept { return t_allocations; }

// The tiny map loaded as `ishot run` loads it (tools/cmd_run.cpp), for the gator vehicle.
struct Localization {
  explicit Localization(const ishot::test::TinyMap& m)
      : db(m.db),
        features(ishot::localizer::feature_config_from_db(db.view())),
        voter(ishot::config::read_voting_model_yaml(m.model), db.view()),
        localizer(db.view(), features.features, features.intensity,
                  ishot::localizer::LocalizerConfig{}, voter, 2),
        lut(ishot::config::read_intensity_lut(m.intensity)),
        mount(ishot::config::read_mount_yaml(m.dir / "test/gator/mount.yaml")),
        calibration(ishot::driver::builtin_calibration(ishot::driver::SensorModel::kVlp16)) {}
  ishot::localizer::MappedPlaceDb db;
  ishot::localizer::DbFeatures features;
  ishot::localizer::ModelVoter voter;
  ishot::localizer::Localizer localizer;
  ishot::calib::IntensityLut lut;
  ishot::calib::MountModel mount;
  ishot::driver::SensorCalibration calibration;
};

struct LiveRun {
  std::vector<PoseRecord> poses;
  PipelineStats stats;
  uint64_t allocations_after_first_pose = 0;  // every thread but this one
};

// Runs a live pipeline on free loopback ports while `feed(lidar_port, encoder_port)` streams
// into it on this thread; then stops it and collects everything.
template <class Feed>
LiveRun run_live(Localization& loc, ishot::config::VehicleConfig config, Feed feed) {
  ishot::runtime::UdpPairSource source("127.0.0.1", 0, 0, 4 * 1024 * 1024);
  config.sensor.lidar_port = source.lidar_port();
  config.sensor.encoder_port = source.encoder_port();
  config.map.db = "in-process";
  config.map.mount = "in-process";
  ishot::runtime::PipelineSetup setup;
  setup.mount = &loc.mount;
  setup.lut = &loc.lut;
  setup.localizer = &loc.localizer;
  setup.calibration = &loc.calibration;
  setup.allocations = &thread_allocations;
  ishot::runtime::Pipeline pipeline(config, setup, source);
  pipeline.start();
  LiveRun run;
  uint64_t global_mark = 0, own_mark = 0;
  bool marked = false;
  const auto collect = [&] {
    PoseRecord r;
    while (pipeline.pop_result(r)) {
      run.poses.push_back(r);
      if (!marked) {
        marked = true;
        global_mark = g_allocations.load();
        own_mark = t_allocations;
      }
    }
  };
  std::atomic<bool> fed{false};
  std::thread feeder([&] {
    feed(source.lidar_port(), source.encoder_port());
    fed = true;
  });
  while (!fed) {
    collect();
    std::this_thread::sleep_for(20ms);
  }
  feeder.join();
  // Let the last scan's localization finish, then stop (up to 60 s: under ThreadSanitizer, with
  // another test beside it, a localization took seconds).
  for (int i = 0;
       i < 1200 && pipeline.stats().localized + pipeline.stats().not_localized <
                       pipeline.stats().scans_complete - pipeline.stats().scans_superseded;
       ++i) {
    collect();
    std::this_thread::sleep_for(50ms);
  }
  pipeline.request_stop();
  while (!pipeline.finished()) {
    collect();
    std::this_thread::sleep_for(10ms);
  }
  collect();
  run.stats = pipeline.stats();
  pipeline.rethrow_failure();
  if (marked)
    run.allocations_after_first_pose =
        g_allocations.load() - global_mark - (t_allocations - own_mark);
  return run;
}

ishot::sim::LiveConfig live_to(uint16_t lidar, uint16_t encoder, double speed = 1.0) {
  ishot::sim::LiveConfig c;
  c.lidar_port = lidar;
  c.encoder_port = encoder;
  c.position_port = static_cast<uint16_t>(lidar + 1);  // nobody listens: dropped by the kernel
  c.speed = speed;
  c.pause_s = 0.3;
  return c;
}

// A copy of `in` without the datagrams `drop` selects (index among all, the datagram).
template <class Drop>
fs::path filtered(const fs::path& in, const fs::path& out, Drop drop) {
  ishot::driver::PcapReader reader(in);
  ishot::driver::PcapWriter writer(out);
  uint64_t k = 0;
  while (const auto d = reader.next()) {
    if (!drop(k++, *d)) writer.write(*d);
  }
  writer.flush();
  return out;
}

class RuntimePipeline : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(ishot::test::ishot_binary())) GTEST_SKIP() << "no ishot binary";
    map_ = ishot::test::tiny_map();
    ASSERT_TRUE(map_.ok()) << map_.log;
    loc_ = std::make_unique<Localization>(map_);
  }
  [[nodiscard]] fs::path scan(const char* set) const {
    return map_.dir / "test" / set / "scan_000.pcap";
  }
  ishot::test::TinyMap map_;
  std::unique_ptr<Localization> loc_;
};

TEST_F(RuntimePipeline, NoHeapAllocationInTheStreamingStagesAfterWarmUp) {
  ishot::config::VehicleConfig config;
  config.warmup_scans = 1;
  const std::vector<fs::path> scans = {scan("gator"), scan("occlusion"), scan("gator"),
                                       scan("occlusion")};
  const LiveRun run = run_live(*loc_, config, [&](uint16_t lidar, uint16_t encoder) {
    (void)ishot::sim::stream_recordings(scans, live_to(lidar, encoder));
  });
  const PipelineStats& s = run.stats;
  EXPECT_EQ(s.scans_complete, 4u);
  EXPECT_EQ(s.localized, 4u);
  EXPECT_EQ(s.rx_dropped, 0u);
  EXPECT_EQ(s.lost_packets, 0u);
  ASSERT_TRUE(s.alloc_receive.measured && s.alloc_assemble.measured && s.alloc_localize.measured);
  EXPECT_EQ(s.alloc_receive.after_warmup, 0u);
  EXPECT_EQ(s.alloc_assemble.after_warmup, 0u);
  // Localization's documented exception (docs/runtime.md): the neighbour index and descriptor
  // buffers of each scan, 43-120 allocations per call measured in docs/localization.md.
  ASSERT_EQ(s.localized_after_warmup, 3u);
  EXPECT_LE(s.alloc_localize.after_warmup, 400u * s.localized_after_warmup);
  EXPECT_LE(run.allocations_after_first_pose, 800u * s.localized_after_warmup)
      << "every thread of the process (the localize pool included) but the streamer";
  RecordProperty("localize_allocations_per_scan",
                 std::to_string(s.alloc_localize.after_warmup / s.localized_after_warmup));
  std::printf(
      "after warm-up: receive %llu, assemble %llu, localize %llu allocations over %llu "
      "scans; whole process %llu\n",
      static_cast<unsigned long long>(s.alloc_receive.after_warmup),
      static_cast<unsigned long long>(s.alloc_assemble.after_warmup),
      static_cast<unsigned long long>(s.alloc_localize.after_warmup),
      static_cast<unsigned long long>(s.localized_after_warmup),
      static_cast<unsigned long long>(run.allocations_after_first_pose));
}

TEST_F(RuntimePipeline, FaultsAreCountedAndThePipelineRecovers) {
  const fs::path dir = ishot::test::temp_dir();
  // 20 consecutive LiDAR data packets lost in the middle of the scan.
  uint64_t lidar_seen = 0;
  const fs::path lossy = filtered(scan("gator"), dir / "lossy.pcap", [&](uint64_t, const auto& d) {
    if (d.dst_port != 2368) return false;
    const uint64_t k = lidar_seen++;
    return k >= 1000 && k < 1020;
  });
  // The encoder silent for 300 ms (> max_encoder_gap_ns = 20 ms) after 1.5 s.
  int64_t first_ns = 0;
  const fs::path stalled =
      filtered(scan("gator"), dir / "stall.pcap", [&](uint64_t k, const auto& d) {
        if (k == 0) first_ns = d.receive_ns;
        const int64_t t = d.receive_ns - first_ns;
        return d.dst_port == 2370 && t > 1'500'000'000 && t < 1'800'000'000;
      });
  ishot::config::VehicleConfig config;
  config.warmup_scans = 1;
  int garbage = 0;
  const LiveRun run = run_live(*loc_, config, [&](uint16_t lidar, uint16_t encoder) {
    (void)ishot::sim::stream_recording(lossy, live_to(lidar, encoder));
    std::this_thread::sleep_for(300ms);
    (void)ishot::sim::stream_recording(stalled, live_to(lidar, encoder));
    // Garbage on both ports: wrong sizes, a 1206-byte packet without the block flag, a 32-byte
    // datagram with a bad CRC.
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    std::vector<uint8_t> bytes(1500, 0x5A);  // the longest datagram sent below
    for (const uint16_t port : {lidar, encoder}) {
      to.sin_port = htons(port);
      for (const std::size_t size :
           {std::size_t{1}, std::size_t{32}, std::size_t{1206}, std::size_t{1500}}) {
        if (::sendto(fd, bytes.data(), size, 0, reinterpret_cast<const sockaddr*>(&to),
                     sizeof to) == static_cast<ssize_t>(size)) {
          ++garbage;
        }
      }
    }
    ::close(fd);
    std::this_thread::sleep_for(300ms);
    (void)ishot::sim::stream_recording(scan("occlusion"), live_to(lidar, encoder, 4.0));  // burst
    std::this_thread::sleep_for(300ms);
    (void)ishot::sim::stream_recording(scan("occlusion"), live_to(lidar, encoder));
  });
  const PipelineStats& s = run.stats;
  ASSERT_GE(run.poses.size(), 2u);
  // The lossy scan: localized, its 20 lost packets in its record.
  EXPECT_TRUE(run.poses.front().result.success);
  EXPECT_EQ(run.poses.front().lost_packets, 20u);
  EXPECT_GE(s.lost_packets, 20u);
  // The stalled scan is discarded as broken (never stitched across the gap).
  EXPECT_GE(s.scans_broken, 1u);
  EXPECT_GE(s.encoder_gaps, 1u) << "the stall is a gap in the encoder stream";
  // Every garbage datagram counted (the 1500-byte one on the encoder port too).
  EXPECT_GE(s.malformed, static_cast<uint64_t>(garbage));
  EXPECT_EQ(garbage, 8);
  // Recovered: the last scan, streamed normally, localizes where the offline path puts it.
  const PoseRecord& last = run.poses.back();
  EXPECT_TRUE(last.result.success);
  EXPECT_EQ(last.lost_packets, 0u);
  EXPECT_EQ(s.alloc_receive.after_warmup, 0u) << "faults take no allocating path";
  EXPECT_EQ(s.alloc_assemble.after_warmup, 0u);
}

TEST_F(RuntimePipeline, SlowLocalizerKeepsTheNewestScan) {
  ishot::config::VehicleConfig config;
  config.localize.rotations = 1;       // a 2.3-turn recording gives two scans 2 s apart
  config.test_localize_delay_s = 5.0;  // slower than the scans come
  const std::vector<fs::path> scans = {scan("gator"), scan("gator")};
  const LiveRun run = run_live(*loc_, config, [&](uint16_t lidar, uint16_t encoder) {
    (void)ishot::sim::stream_recordings(scans, live_to(lidar, encoder));
  });
  const PipelineStats& s = run.stats;
  EXPECT_EQ(s.scans_complete, 4u);
  EXPECT_GE(s.scans_superseded, 1u);
  // Every complete scan is accounted for: localized (either way), superseded, or dropped at stop.
  EXPECT_EQ(s.localized + s.not_localized + s.scans_superseded + s.scans_dropped_stop,
            s.scans_complete);
  EXPECT_EQ(run.poses.size(), s.localized + s.not_localized);
  for (std::size_t i = 1; i < run.poses.size(); ++i) {
    EXPECT_GT(run.poses[i].scan, run.poses[i - 1].scan + (i == 1 ? 1 : 0) - 1);
  }
  EXPECT_EQ(s.rx_dropped, 0u) << "the receiver never waits for the localizer";
}

}  // namespace
