// The continuous ScanBuilder on a hand-made stream: how a scan in progress ends when the stream
// stops, and when the encoder stops in the middle of it.
#include "pipeline/scan_builder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "platform/clock.hpp"

namespace ishot::pipeline {
namespace {

constexpr int64_t kMs = platform::kNsPerMs;
constexpr uint32_t kCountsPerRev = 4096;
constexpr int64_t kTurnNs = 2000 * kMs;  // the mount turns at 0.5 rev/s

class RecordingSink final : public ScanSink {
 public:
  AssembledCloud* acquire() noexcept override { return &cloud_; }
  void release(AssembledCloud* /*filled*/, const AssemblyReport& report,
               ScanEnd end) noexcept override {
    ends.push_back(end);
    points.push_back(report.points_out);
  }
  std::vector<ScanEnd> ends;
  std::vector<uint64_t> points;

 private:
  AssembledCloud cloud_{100'000};
};

// Feeds encoder samples every 1 ms over [0, encoder_end_ns) except inside [gap_start, gap_end),
// and one LiDAR packet of 4 points (5 m away) every 1 ms over [0, lidar_end_ns).
struct Stream {
  int64_t encoder_end_ns = 0;
  int64_t lidar_end_ns = 0;
  int64_t gap_start_ns = -1;
  int64_t gap_end_ns = -1;
};

RecordingSink run(const Stream& s) {
  calib::MountModel mount;
  mount.counts_per_rev = kCountsPerRev;
  AssemblyConfig config;
  config.rotations = 1;
  PacketPoints points(4);
  RecordingSink sink;
  ScanBuilder builder(mount, config, points.cloud.capacity(), sink);
  uint32_t sequence = 0;
  for (int64_t t = 0; t < std::max(s.encoder_end_ns, s.lidar_end_ns); t += kMs) {
    const bool in_gap = t >= s.gap_start_ns && t < s.gap_end_ns;
    if (t < s.encoder_end_ns && !in_gap) {
      PacketEvent e;
      e.kind = PacketKind::kEncoder;
      e.record_ns = t;
      e.sample.t_ns = t;
      e.sample.sequence = sequence;
      e.sample.count = static_cast<uint32_t>(t * kCountsPerRev / kTurnNs);
      e.sample.counts_per_rev = kCountsPerRev;
      builder.on_event(e, points);
    }
    if (!in_gap) ++sequence;
    if (t < s.lidar_end_ns) {
      points.cloud.clear();
      for (int k = 0; k < 4; ++k) {
        (void)points.cloud.push(5.0f, 0.0f, 0.0f, 10, static_cast<uint8_t>(k), 0, t + k * kMs / 4,
                                0);
      }
      points.record_ns = t;
      points.last_t_ns = t + 3 * kMs / 4;
      PacketEvent e;
      e.kind = PacketKind::kLidar;
      e.record_ns = t;
      builder.on_event(e, points);
    }
  }
  (void)builder.finish();
  return sink;
}

TEST(ScanBuilder, LidarOutlastingTheEncoderAtTheEndIsIncompleteNotBroken) {
  // 1.5 turns of both streams, and LiDAR packets for 30 ms after the last encoder sample, as a
  // recording whose encoder stream was cut first.
  const RecordingSink sink =
      run({.encoder_end_ns = 3 * kTurnNs / 2, .lidar_end_ns = 3 * kTurnNs / 2 + 30 * kMs});
  ASSERT_EQ(sink.ends.size(), 2u);
  EXPECT_EQ(sink.ends[0], ScanEnd::kComplete);
  EXPECT_EQ(sink.ends[1], ScanEnd::kIncomplete);
  EXPECT_NEAR(static_cast<double>(sink.points[0]), 4.0 * 2000, 8.0);  // one turn of 1 ms packets
}

TEST(ScanBuilder, AnEncoderGapInsideAScanBreaksIt) {
  // The encoder is silent for 100 ms in the second turn (a gap: longer than max_encoder_gap_ns)
  // while LiDAR packets keep coming; the scan around it is broken, the next one starts after it.
  const RecordingSink sink = run({.encoder_end_ns = 5 * kTurnNs / 2,
                                  .lidar_end_ns = 5 * kTurnNs / 2,
                                  .gap_start_ns = 3 * kTurnNs / 2,
                                  .gap_end_ns = 3 * kTurnNs / 2 + 100 * kMs});
  ASSERT_GE(sink.ends.size(), 3u);
  EXPECT_EQ(sink.ends[0], ScanEnd::kComplete);
  EXPECT_EQ(sink.ends[1], ScanEnd::kBroken);
  EXPECT_EQ(sink.ends.back(), ScanEnd::kIncomplete);
}

}  // namespace
}  // namespace ishot::pipeline
