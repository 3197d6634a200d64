// Scans with missing data are flagged with what is missing, never silently stitched: an encoder
// gap (datagrams removed from the pcap), a LiDAR gap (data packets removed), a stopped motor, a
// recording too short for the turns asked for, a lossy network.
#include <gtest/gtest.h>

#include "driver/io/capture_replay.hpp"
#include "pipeline/scan_assembler.hpp"
#include "tests/pipeline/sim_recording.hpp"
#include "tests/support/temp_dir.hpp"

namespace ishot::pipeline {
namespace {

using test::count_issues;

const ScanIssue* first_issue(const AssemblyReport& r, IssueKind kind) {
  for (const ScanIssue& i : r.issues) {
    if (i.kind == kind) return &i;
  }
  return nullptr;
}

class FlaggedScans : public ::testing::Test {
 protected:
  void SetUp() override {
    rec_ =
        test::write_static_scan(test::temp_dir() / "scan.pcap", 1.4, test::recording_config(1.0));
    config_.rotations = 1;
    const Scan clean = assemble_scan(rec_.pcap, rec_.summary.mount, nullptr, config_);
    ASSERT_TRUE(clean.report.ok()) << clean.report.summary();
    ASSERT_TRUE(clean.report.complete);
    clean_points_ = clean.cloud.size();
  }
  test::SimRecording rec_;
  AssemblyConfig config_;
  std::size_t clean_points_ = 0;
};

TEST_F(FlaggedScans, EncoderGapIsReportedWithItsTimesAndMissingSamples) {
  const int64_t from = test::kRecordingStartNs + 500'000'000;
  const int64_t to = from + 100'000'000;
  const auto cut = test::temp_dir() / "encoder_gap.pcap";
  const std::size_t removed = test::rewrite_pcap(rec_.pcap, cut, [&](const driver::Datagram& d) {
    return d.dst_port == 2370 && d.receive_ns >= from && d.receive_ns < to;
  });
  ASSERT_NEAR(static_cast<double>(removed), 100.0, 1.0);  // 1 kHz encoder
  const Scan scan = assemble_scan(cut, rec_.summary.mount, nullptr, config_);
  EXPECT_FALSE(scan.report.ok());
  EXPECT_TRUE(scan.report.complete);  // the counter bridges the gap: still one whole turn
  ASSERT_EQ(count_issues(scan.report, IssueKind::kEncoderGap), 1u) << scan.report.summary();
  const ScanIssue* gap = first_issue(scan.report, IssueKind::kEncoderGap);
  EXPECT_EQ(gap->missing, removed);
  EXPECT_NEAR(static_cast<double>(gap->end_ns - gap->start_ns) * 1e-6, 101.0, 2.0);
  EXPECT_NEAR(static_cast<double>(gap->start_ns - from) * 1e-6, 0.0, 4.0);  // encoder/LiDAR clocks
  EXPECT_EQ(scan.report.missing_encoder_samples, removed);
  // ~100 ms of a 1 s turn has no angle: those points are dropped, not guessed.
  EXPECT_GT(scan.report.dropped_no_angle, clean_points_ / 20);
  EXPECT_NE(gap->describe().find("encoder gap"), std::string::npos);
  EXPECT_NE(scan.report.summary().find("sequence numbers missing"), std::string::npos);
  EXPECT_EQ(count_issues(scan.report, IssueKind::kLidarGap), 0u);
}

TEST_F(FlaggedScans, LidarGapIsReportedWithTheLostPacketCount) {
  const int64_t from = test::kRecordingStartNs + 400'000'000;
  std::size_t seen = 0;
  const auto cut = test::temp_dir() / "lidar_gap.pcap";
  const std::size_t removed = test::rewrite_pcap(rec_.pcap, cut, [&](const driver::Datagram& d) {
    if (d.dst_port != 2368 || d.receive_ns < from) return false;
    return seen++ < 10;  // ten consecutive data packets
  });
  ASSERT_EQ(removed, 10u);
  const Scan scan = assemble_scan(cut, rec_.summary.mount, nullptr, config_);
  EXPECT_FALSE(scan.report.ok());
  ASSERT_EQ(count_issues(scan.report, IssueKind::kLidarGap), 1u) << scan.report.summary();
  const ScanIssue* gap = first_issue(scan.report, IssueKind::kLidarGap);
  EXPECT_EQ(gap->missing, 10u);
  EXPECT_EQ(scan.report.lost_lidar_packets, 10u);
  // 11 packet periods of 1.327104 ms between the packets either side.
  EXPECT_NEAR(static_cast<double>(gap->end_ns - gap->start_ns), 11 * 1'327'104.0, 5'000.0);
  EXPECT_NE(gap->describe().find("10 data packets lost"), std::string::npos) << gap->describe();
}

TEST_F(FlaggedScans, LidarGapOutsideTheScanWindowIsNotAnIssue) {
  // The scan is the first turn (about 0.0 .. 1.0 s); packets lost at 1.2 s do not matter to it.
  const int64_t from = test::kRecordingStartNs + 1'200'000'000;
  std::size_t seen = 0;
  const auto cut = test::temp_dir() / "late_gap.pcap";
  (void)test::rewrite_pcap(rec_.pcap, cut, [&](const driver::Datagram& d) {
    return d.dst_port == 2368 && d.receive_ns >= from && seen++ < 5;
  });
  const Scan scan = assemble_scan(cut, rec_.summary.mount, nullptr, config_);
  EXPECT_TRUE(scan.report.ok()) << scan.report.summary();
  EXPECT_EQ(scan.cloud.size(), clean_points_);
}

// A lossy network (the simulator's NetworkConfig: 1 % of the data packets lost, 1 % delivered
// after the next): the driver counts exactly what the recording lost and reordered, and the scan
// reports the gaps of both (a late packet is dropped: its points are missing too).
TEST(FlaggedScan, NetworkLossAndReorderingAreCountedExactly) {
  sim::RecordingConfig rc = test::recording_config(1.0);
  rc.network.data_loss_probability = 0.01;
  rc.network.data_reorder_probability = 0.01;
  const auto rec = test::write_static_scan(test::temp_dir() / "lossy.pcap", 1.4, rc);
  ASSERT_GT(rec.summary.lost_data_packets, 3u);  // of ~1,050: 1 % is ~10 each
  ASSERT_GT(rec.summary.reordered_data_packets, 3u);
  driver::CaptureReplay replay(rec.pcap);
  const driver::CaptureSummary s = replay.run([](uint64_t, const driver::PointCloud&) {});
  EXPECT_EQ(s.lost_packets, rec.summary.lost_data_packets);
  EXPECT_EQ(s.reordered_dropped, rec.summary.reordered_data_packets);
  EXPECT_EQ(s.lidar_packets + s.reordered_dropped, rec.summary.lidar_packets);  // all written
  EXPECT_EQ(s.malformed_packets, 0u);

  AssemblyConfig config;
  config.rotations = 1;
  const Scan scan = assemble_scan(rec.pcap, rec.summary.mount, nullptr, config);
  EXPECT_TRUE(scan.report.complete);
  EXPECT_FALSE(scan.report.ok());
  EXPECT_GE(count_issues(scan.report, IssueKind::kLidarGap), 1u) << scan.report.summary();
  // Within the one turn (about 1 s of the 1.4 s): at most what the recording lost and held back.
  EXPECT_GT(scan.report.lost_lidar_packets, 0u);
  EXPECT_LE(scan.report.lost_lidar_packets,
            rec.summary.lost_data_packets + rec.summary.reordered_data_packets);
  // The recording without them, the same seed: the same bytes otherwise (no packet is lost or
  // held back with probabilities of 0).
  const auto clean =
      test::write_static_scan(test::temp_dir() / "clean.pcap", 1.4, test::recording_config(1.0));
  EXPECT_EQ(clean.summary.lost_data_packets, 0u);
  EXPECT_EQ(clean.summary.lidar_packets, rec.summary.lidar_packets + rec.summary.lost_data_packets);
}

TEST(FlaggedScan, StoppedMotorAndIncompleteScan) {
  sim::RecordingConfig rc = test::recording_config(0.0);  // the motor does not turn
  const auto rec = test::write_static_scan(test::temp_dir() / "stopped.pcap", 1.0, rc);
  AssemblyConfig config;  // 2 turns asked for
  const Scan scan = assemble_scan(rec.pcap, rec.summary.mount, nullptr, config);
  EXPECT_FALSE(scan.report.ok());
  EXPECT_FALSE(scan.report.complete);
  EXPECT_LT(scan.report.rotations_covered, 1e-3);
  ASSERT_GE(count_issues(scan.report, IssueKind::kMotorStopped), 1u) << scan.report.summary();
  ASSERT_EQ(count_issues(scan.report, IssueKind::kIncomplete), 1u) << scan.report.summary();
  const ScanIssue* stopped = first_issue(scan.report, IssueKind::kMotorStopped);
  EXPECT_GT(stopped->end_ns - stopped->start_ns, 500'000'000);  // most of the 1 s recording
  EXPECT_LT(stopped->detail, 0.01);
  EXPECT_NE(scan.report.summary().find("incomplete scan"), std::string::npos);
}

TEST(FlaggedScan, ShortRecordingIsIncomplete) {
  const auto rec =
      test::write_static_scan(test::temp_dir() / "short.pcap", 1.4, test::recording_config(1.0));
  AssemblyConfig config;
  config.rotations = 2;  // the recording holds about 1.4 turns
  const Scan scan = assemble_scan(rec.pcap, rec.summary.mount, nullptr, config);
  EXPECT_FALSE(scan.report.complete);
  ASSERT_EQ(count_issues(scan.report, IssueKind::kIncomplete), 1u) << scan.report.summary();
  EXPECT_NEAR(scan.report.rotations_covered, 1.4, 0.05);
  EXPECT_EQ(count_issues(scan.report, IssueKind::kMotorStopped), 0u);
}

TEST(FlaggedScan, RecordingWithoutEncoder) {
  sim::RecordingConfig rc = test::recording_config(1.0);
  rc.encoder = false;
  const auto rec = test::write_static_scan(test::temp_dir() / "no_encoder.pcap", 0.5, rc);
  const Scan scan = assemble_scan(rec.pcap, rec.summary.mount, nullptr, AssemblyConfig{});
  EXPECT_EQ(scan.cloud.size(), 0u);
  ASSERT_EQ(count_issues(scan.report, IssueKind::kNoEncoder), 1u) << scan.report.summary();
}

TEST(AssemblyConfigCheck, InvalidValuesAreRefusedByName) {
  const calib::MountModel mount;
  AssemblyConfig c;
  c.max_range_m = -1.0;
  try {
    (void)assemble_stream("/nonexistent.pcap", mount, nullptr, c, {});
    FAIL();
  } catch (const AssemblyError& e) {
    EXPECT_NE(std::string(e.what()).find("max_range_m"), std::string::npos);
  }
  c = {};
  c.rotations = -1;
  EXPECT_THROW((void)assemble_stream("/nonexistent.pcap", mount, nullptr, c, {}), AssemblyError);
}

}  // namespace
}  // namespace ishot::pipeline
