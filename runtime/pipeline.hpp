#pragma once
// The on-vehicle runtime (docs/runtime.md): three fixed threads made once by platform, handing
// over indices of preallocated buffers through lock-free queues:
//   receive  (ishot-rx):  DatagramSource -> PacketStage (sequence, time base, decode)
//                         --SPSC events + packet buffers-->
//   assemble (ishot-asm): ScanBuilder (encoder wait, mount angle, cut, deskew), static scans of
//                         `rotations` turns back to back into three scan buffers
//                         --latest-scan mailbox-->
//   localize (ishot-loc): calibrate (LUT), range cut, Localizer (voxels, ISS-BR, ISHOT voting,
//                         verification, ICP) on its worker pool --SPSC--> results.
// Back-pressure: live (and realtime replay) never blocks the receiver: a datagram without a free
// buffer is dropped and counted; a scan completed while the localizer is busy replaces the one
// waiting in the mailbox, which is counted as superseded (the newest scan is kept). Fast replay
// is lossless instead: every stage waits for the next, so each scan is localized exactly as
// `ishot localize` would. Capacities come from config::VehicleConfig and are fixed at start().
// The owner polls results with pop_result() and stats() from its own thread (the supervisor).
#include <atomic>
#include <cstdint>
#include <memory>

#include <Eigen/Geometry>

#include "calib/intensity_lut.hpp"
#include "calib/mount_model.hpp"
#include "config/vehicle_config.hpp"
#include "driver/decode/calibration.hpp"
#include "driver/decode/sensor.hpp"
#include "localizer/localize/localizer.hpp"
#include "pipeline/scan_builder.hpp"
#include "runtime/datagram_source.hpp"

namespace ishot::runtime {

// One localization, as the outputs write it.
struct PoseRecord {
  uint64_t scan = 0;          // index of the completed scan since start (superseded ones count)
  int64_t scan_start_ns = 0;  // first / last point, LiDAR time line (host realtime clock)
  int64_t scan_end_ns = 0;
  int64_t output_realtime_ns = 0;  // when the pose was ready
  double latency_ms = 0.0;         // scan complete -> pose ready (monotonic)
  uint64_t scan_points = 0;
  uint64_t lost_packets = 0;  // inside the scan
  uint32_t issues = 0;        // AssemblyReport issues of the scan (gaps, stopped motor)
  localizer::LocalizeResult result;
};

// Test hook: the calling thread's heap allocations so far (a counting operator new's
// thread-local counter). Null in production.
using AllocationCounter = uint64_t (*)() noexcept;

struct StageAllocations {  // heap allocations of a stage's thread after warm-up
  bool measured = false;   // warm-up was reached while the stage ran
  uint64_t after_warmup = 0;
};

// The pipeline's event counts, declared once: the stages bump PipelineCountsOf<platform::Counter>
// (relaxed atomics) and stats() returns the same struct of plain numbers (map()).
template <typename Count>
struct PipelineCountsOf {
  // receive
  Count datagrams{}, lidar_packets{}, encoder_samples{}, other{};
  Count malformed{};  // wrong size, bad flag/stamp, failed decode or encoder check
  Count reordered{}, duplicates{}, lost_packets{}, clock_jumps{};
  Count rx_dropped{};  // no free packet buffer / queue full (live): dropped
  // encoder stream (assemble thread's track): gaps > max_encoder_gap_ns, sequence numbers missed
  Count encoder_gaps{}, encoder_missing{};
  // assemble
  Count scans_complete{}, scans_broken{}, scans_incomplete{}, scans_overflow{};
  Count scans_superseded{};    // replaced in the mailbox by a newer scan (localizer busy)
  Count scans_dropped_stop{};  // waiting when a stop was requested
  // localize
  Count localized{}, not_localized{};
  Count budget_exhausted{};        // scans whose localize() ran out of time_budget_ms
  Count results_dropped{};         // the owner did not poll results fast enough
  Count localized_after_warmup{};  // scans the localize allocations are over

  // Every count through f, into the same struct of f's type. Designated in declaration order:
  // the compiler rejects a misordered one and warns about a missing one (-Wextra).
  template <typename F>
  [[nodiscard]] auto map(F f) const -> PipelineCountsOf<decltype(f(datagrams))> {
    return {.datagrams = f(datagrams),
            .lidar_packets = f(lidar_packets),
            .encoder_samples = f(encoder_samples),
            .other = f(other),
            .malformed = f(malformed),
            .reordered = f(reordered),
            .duplicates = f(duplicates),
            .lost_packets = f(lost_packets),
            .clock_jumps = f(clock_jumps),
            .rx_dropped = f(rx_dropped),
            .encoder_gaps = f(encoder_gaps),
            .encoder_missing = f(encoder_missing),
            .scans_complete = f(scans_complete),
            .scans_broken = f(scans_broken),
            .scans_incomplete = f(scans_incomplete),
            .scans_overflow = f(scans_overflow),
            .scans_superseded = f(scans_superseded),
            .scans_dropped_stop = f(scans_dropped_stop),
            .localized = f(localized),
            .not_localized = f(not_localized),
            .budget_exhausted = f(budget_exhausted),
            .results_dropped = f(results_dropped),
            .localized_after_warmup = f(localized_after_warmup)};
  }
};
using PipelineCounts = PipelineCountsOf<uint64_t>;

struct PipelineStats : PipelineCounts {
  // latency [ms]: p50 / p95 / p99 / max
  struct Percentiles {
    uint64_t count = 0;
    double p50 = 0, p95 = 0, p99 = 0, max = 0;
  };
  Percentiles receive;           // kernel receive stamp -> decoded (live only)
  Percentiles assemble;          // event queued -> assembled
  Percentiles localize;          // localize() per scan
  double first_localize_ms = 0;  // the first scan's localize() (0: none yet), also in `localize`
  Percentiles scan_to_pose;      // scan complete -> pose ready
  StageAllocations alloc_receive, alloc_assemble, alloc_localize;
};

struct PipelineSetup {  // made by the caller at start-up; must outlive the Pipeline
  const calib::MountModel* mount = nullptr;
  const calib::IntensityLut* lut = nullptr;  // needed when the map is ISHOT-C
  localizer::Localizer* localizer = nullptr;
  driver::SensorModel sensor_model = driver::SensorModel::kVlp16;
  const driver::SensorCalibration* calibration = nullptr;
  AllocationCounter allocations = nullptr;
};

class Pipeline {
 public:
  // Allocates every buffer (throws std::bad_alloc / config::VehicleConfigError); starts nothing.
  Pipeline(const config::VehicleConfig& config, const PipelineSetup& setup, DatagramSource& source);
  ~Pipeline();  // request_stop() and join
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  void start();                  // the three threads (and the localize pool)
  void request_stop() noexcept;  // async-signal-safe: receive stops, the scan being
                                 // localized is finished, a waiting one dropped and counted
  [[nodiscard]] bool finished() const noexcept;  // every stage ended (source end or stop)
  [[nodiscard]] bool pop_result(PoseRecord& out) noexcept;  // owner thread only
  [[nodiscard]] PipelineStats stats() const noexcept;
  // A stage's exception, rethrown on the owner's thread (after finished()); no-op otherwise.
  void rethrow_failure() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ishot::runtime
