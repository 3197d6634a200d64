#include "runtime/pipeline.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "pipeline/packet_stage.hpp"
#include "platform/clock.hpp"
#include "platform/counters.hpp"
#include "platform/spsc.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"
#include "runtime/latency_histogram.hpp"
#include "workflow/scan_input.hpp"

namespace ishot::runtime {
namespace {

using namespace std::chrono_literals;
using platform::Counter;

// Three scan buffers are enough for the mailbox policy: the assembler fills one, the mailbox
// holds at most one and the localizer works on at most one (docs/runtime.md).
constexpr int kScanSlots = 3;
constexpr int64_t kReceiveTimeoutNs = 50 * platform::kNsPerMs;  // stop requests seen this fast
// Idle stages poll: events come every ~0.5 ms and scans every few seconds, so a short sleep
// costs no latency that matters and no CPU while idle (and needs no condition variable).
constexpr auto kIdleSleep = 500us;

struct RxEvent {
  pipeline::PacketEvent event;
  int32_t points = -1;  // packet buffer (kLidar only)
  bool end = false;     // the stream ended (or receive stopped)
  int64_t queued_mono_ns = 0;
};

struct ScanSlot {
  ScanSlot(std::size_t points, std::size_t max_issues) : cloud(points) {
    report.issues.reserve(max_issues + 2);
  }
  pipeline::AssembledCloud cloud;
  pipeline::AssemblyReport report;
  uint64_t index = 0;
  int64_t completed_mono_ns = 0;
};

// Allocation bookkeeping of one stage thread: the count when warm-up was reached, then the
// count at the end.
class AllocationWatch {
 public:
  explicit AllocationWatch(AllocationCounter counter) : counter_(counter) {}
  void maybe_mark(bool warm) noexcept {
    if (counter_ != nullptr && warm && !marked_) {
      marked_ = true;
      base_ = counter_();
    }
  }
  void finish(StageAllocations& out) noexcept {
    if (counter_ == nullptr || !marked_) return;
    out.measured = true;
    out.after_warmup = counter_() - base_;
  }

 private:
  AllocationCounter counter_;
  bool marked_ = false;
  uint64_t base_ = 0;
};

PipelineStats::Percentiles percentiles(const LatencyHistogram& h) noexcept {
  return {h.count(), h.quantile_ms(0.50), h.quantile_ms(0.95), h.quantile_ms(0.99), h.max_ms()};
}

}  // namespace

struct Pipeline::Impl final : pipeline::ScanSink {
  Impl(const config::VehicleConfig& c, const PipelineSetup& s, DatagramSource& src)
      : config(c),
        setup(s),
        source(src),
        lossless(src.lossless()),
        stage(s.sensor_model, *s.calibration,
              {.lidar_port = c.sensor.lidar_port,
               .encoder_port = c.sensor.encoder_port,
               .reanchor_on_clock_jump = true}),
        scratch_points(0),
        events(c.capacities.packets_in_flight),
        free_packets(c.capacities.packets_in_flight),
        builder(*s.mount, assembly_config(c), stage.packet_points(), *this),
        free_slots(kScanSlots),
        results(c.capacities.results_in_flight) {
    config::validate(c);
    packets.reserve(c.capacities.packets_in_flight);
    for (std::size_t i = 0; i < c.capacities.packets_in_flight; ++i) {
      packets.push_back(std::make_unique<pipeline::PacketPoints>(stage.packet_points()));
      (void)free_packets.push(static_cast<int32_t>(i));
    }
    const pipeline::AssemblyConfig a = assembly_config(c);
    for (int i = 0; i < kScanSlots; ++i) {
      slots[static_cast<std::size_t>(i)] =
          std::make_unique<ScanSlot>(c.capacities.points_per_scan, a.max_issues);
      (void)free_slots.push(i);
    }
    cloud.reserve(c.capacities.points_per_scan);
    if (s.lut != nullptr) calibrated.reserve(c.capacities.points_per_scan);
    viewpoint = s.mount->T_base_mount.translation().cast<float>();
  }

  static pipeline::AssemblyConfig assembly_config(const config::VehicleConfig& c) {
    pipeline::AssemblyConfig a;
    a.rotations = c.localize.rotations;
    a.max_range_m = c.localize.localizer.max_range_m;
    a.lidar_port = c.sensor.lidar_port;
    a.encoder_port = c.sensor.encoder_port;
    return a;
  }

  // --- receive stage ------------------------------------------------------------------------
  void receive_loop() {
    AllocationWatch watch(setup.allocations);
    int32_t spare = -1;
    while (!stop.load(std::memory_order_relaxed)) {
      watch.maybe_mark(warm.load(std::memory_order_relaxed));
      const auto d = source.next(kReceiveTimeoutNs);
      if (!d) {
        if (source.ended()) break;
        continue;
      }
      counts.datagrams.add();
      if (source.live()) receive_latency.record_ns(platform::realtime_ns() - d->receive_ns);
      if (spare < 0) spare = take_packet_buffer();
      if (spare < 0 && d->dst_port == config.sensor.lidar_port) {
        counts.rx_dropped.add();  // the sequence shows the hole to the assembler as lost packets
        continue;
      }
      pipeline::PacketPoints& points =
          spare >= 0 ? *packets[static_cast<std::size_t>(spare)] : scratch_points;
      RxEvent e;
      e.event = stage.process(*d, points);
      mirror_stage_stats();
      if (e.event.kind == pipeline::PacketKind::kLidar) e.points = spare;
      e.queued_mono_ns = platform::monotonic_ns();
      if (push_event(e)) {
        if (e.points >= 0) spare = -1;
      } else {
        counts.rx_dropped.add();
      }
    }
    RxEvent end;
    end.end = true;
    while (!events.push(end) && !assembler_done.load()) std::this_thread::sleep_for(kIdleSleep);
    watch.finish(alloc_receive);
  }

  int32_t take_packet_buffer() noexcept {
    int32_t p = -1;
    while (!free_packets.pop(p)) {
      if (!lossless || stop.load(std::memory_order_relaxed)) return -1;
      std::this_thread::sleep_for(kIdleSleep);
    }
    return p;
  }

  bool push_event(const RxEvent& e) noexcept {
    while (!events.push(e)) {
      if (!lossless || stop.load(std::memory_order_relaxed)) return false;
      std::this_thread::sleep_for(kIdleSleep);
    }
    return true;
  }

  void mirror_stage_stats() noexcept {
    const pipeline::PacketStageStats& s = stage.stats();
    counts.lidar_packets.set(s.lidar);
    counts.encoder_samples.set(s.encoder);
    counts.other.set(s.other);
    counts.malformed.set(s.wrong_size + s.invalid + s.decode_failed + s.encoder_invalid);
    counts.reordered.set(s.reordered);
    counts.duplicates.set(s.duplicates);
    counts.lost_packets.set(s.lost);
    counts.clock_jumps.set(s.clock_jumps);
  }

  // --- assemble stage -----------------------------------------------------------------------
  void assemble_loop() {
    AllocationWatch watch(setup.allocations);
    RxEvent e;
    for (;;) {
      watch.maybe_mark(warm.load(std::memory_order_relaxed));
      if (!events.pop(e)) {
        std::this_thread::sleep_for(kIdleSleep);
        continue;
      }
      if (e.end) break;
      const pipeline::PacketPoints& points =
          e.points >= 0 ? *packets[static_cast<std::size_t>(e.points)] : scratch_points;
      builder.on_event(e.event, points);
      if (e.event.kind == pipeline::PacketKind::kEncoder) {
        counts.encoder_gaps.set(builder.encoder_stats().gaps);
        counts.encoder_missing.set(builder.encoder_stats().missing_sequences);
      }
      if (e.points >= 0) (void)free_packets.push(e.points);  // never full: one entry per buffer
      assemble_latency.record_ns(platform::monotonic_ns() - e.queued_mono_ns);
    }
    builder.finish();  // the scan in progress ends as incomplete (counted)
    watch.finish(alloc_assemble);
  }

  // ScanSink, on the assemble thread.
  pipeline::AssembledCloud* acquire() noexcept override {
    int s = spare_slot;
    spare_slot = -1;
    while (s < 0 && !free_slots.pop(s)) {
      if (stop.load(std::memory_order_relaxed)) return nullptr;
      std::this_thread::sleep_for(kIdleSleep);  // only in lossless mode can all three be taken
    }
    filling = s;
    return &slots[static_cast<std::size_t>(s)]->cloud;
  }

  void release(pipeline::AssembledCloud* filled, const pipeline::AssemblyReport& report,
               pipeline::ScanEnd end) noexcept override {
    const int s = filling;
    filling = -1;
    switch (end) {
      case pipeline::ScanEnd::kComplete:
        counts.scans_complete.add();
        break;
      case pipeline::ScanEnd::kBroken:
        counts.scans_broken.add();
        break;
      case pipeline::ScanEnd::kIncomplete:
        counts.scans_incomplete.add();
        break;
      case pipeline::ScanEnd::kOverflow:
        counts.scans_overflow.add();
        break;
    }
    const uint64_t index = scan_index++;
    if (filled == nullptr || s < 0) return;
    if (end != pipeline::ScanEnd::kComplete) {
      spare_slot = s;
      return;
    }
    ScanSlot& slot = *slots[static_cast<std::size_t>(s)];
    slot.report = report;  // fits the reserved issues: no allocation
    slot.index = index;
    slot.completed_mono_ns = platform::monotonic_ns();
    while (lossless && mailbox.load() >= 0 && !stop.load(std::memory_order_relaxed)) {
      std::this_thread::sleep_for(kIdleSleep);
    }
    const int old = mailbox.exchange(s);
    if (old >= 0) {
      counts.scans_superseded.add();  // the localizer was busy: the newest scan is kept
      spare_slot = old;
    }
  }

  // --- localize stage -----------------------------------------------------------------------
  void localize_loop() {
    AllocationWatch watch(setup.allocations);
    for (;;) {
      const int s = mailbox.exchange(-1);
      if (s < 0) {
        if (assembler_done.load() && mailbox.load() < 0) break;
        std::this_thread::sleep_for(kIdleSleep);
        continue;
      }
      if (stop.load(std::memory_order_relaxed)) {
        counts.scans_dropped_stop.add();
      } else {
        localize_slot(*slots[static_cast<std::size_t>(s)]);
        if (++localized_count == static_cast<uint64_t>(config.warmup_scans)) warm.store(true);
        watch.maybe_mark(warm.load());
        if (warm.load() && localized_count > static_cast<uint64_t>(config.warmup_scans)) {
          counts.localized_after_warmup.add();
        }
      }
      (void)free_slots.push(s);
    }
    watch.finish(alloc_localize);
  }

  void localize_slot(const ScanSlot& slot) {
    // The offline path's conversion (workflow/scan_input.hpp): fast replay gives its pose bits.
    const auto& p = slot.cloud.points;
    workflow::to_localizer_input(slot.cloud, setup.lut, cloud, calibrated);
    const int64_t t0 = platform::monotonic_ns();
    PoseRecord r;
    r.result = setup.localizer->localize(cloud, calibrated, viewpoint, *pool);
    if (config.test_localize_delay_s > 0.0) {
      std::this_thread::sleep_for(std::chrono::duration<double>(config.test_localize_delay_s));
    }
    const int64_t t1 = platform::monotonic_ns();
    localize_latency.record_ns(t1 - t0);
    int64_t none = -1;  // the first scan's localize() time, kept apart from the later ones'
    first_localize_ns.compare_exchange_strong(none, t1 - t0, std::memory_order_relaxed);
    scan_to_pose.record_ns(t1 - slot.completed_mono_ns);
    (r.result.success ? counts.localized : counts.not_localized).add();
    if (r.result.budget_exhausted) counts.budget_exhausted.add();
    r.scan = slot.index;
    r.scan_start_ns = slot.report.start_ns;
    r.scan_end_ns = slot.report.end_ns;
    r.output_realtime_ns = platform::realtime_ns();
    r.latency_ms = static_cast<double>(t1 - slot.completed_mono_ns) * 1e-6;
    r.scan_points = p.size();
    r.lost_packets = slot.report.lost_lidar_packets;
    r.issues = static_cast<uint32_t>(slot.report.issues.size());
    if (!results.push(r)) counts.results_dropped.add();
  }

  // A stage that throws stops the pipeline; its done flag is set either way so the others end.
  std::jthread start_stage(const platform::ThreadConfig& tc, void (Impl::*body)(),
                           std::atomic<bool>& done) {
    return platform::ThreadFactory{}.start(tc, [this, body, &done](std::stop_token) {
      try {
        (this->*body)();
      } catch (...) {
        std::lock_guard lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        stop.store(true);
      }
      done.store(true);
    });
  }

  const config::VehicleConfig config;
  const PipelineSetup setup;
  DatagramSource& source;
  const bool lossless;
  pipeline::PacketStage stage;
  pipeline::PacketPoints scratch_points;  // encoder / other events carry no points
  std::vector<std::unique_ptr<pipeline::PacketPoints>> packets;
  platform::SpscQueue<RxEvent> events;
  platform::SpscQueue<int32_t> free_packets;
  pipeline::ScanBuilder builder;
  std::array<std::unique_ptr<ScanSlot>, kScanSlots> slots;
  std::atomic<int> mailbox{-1};
  platform::SpscQueue<int> free_slots;
  int spare_slot = -1;  // assemble thread
  int filling = -1;     // assemble thread
  uint64_t scan_index = 0;
  platform::SpscQueue<PoseRecord> results;
  std::unique_ptr<platform::WorkerPool> pool;
  localizer::Cloud cloud;
  std::vector<float> calibrated;
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
  uint64_t localized_count = 0;  // localize thread

  std::atomic<bool> stop{false}, warm{false};
  std::atomic<bool> receiver_done{false}, assembler_done{false}, localizer_done{false};
  PipelineCountsOf<Counter> counts;
  LatencyHistogram receive_latency, assemble_latency, localize_latency, scan_to_pose;
  std::atomic<int64_t> first_localize_ns{-1};                      // -1: no scan localized yet
  StageAllocations alloc_receive, alloc_assemble, alloc_localize;  // written at stage end
  std::mutex failure_mutex;
  std::exception_ptr failure;
  std::jthread rx, assembler, loc;  // last: joined first
};

Pipeline::Pipeline(const config::VehicleConfig& config, const PipelineSetup& setup,
                   DatagramSource& source) {
  if (setup.mount == nullptr || setup.localizer == nullptr || setup.calibration == nullptr) {
    throw config::VehicleConfigError("pipeline: setup needs the mount, calibration and localizer");
  }
  impl_ = std::make_unique<Impl>(config, setup, source);
}

Pipeline::~Pipeline() {
  if (!impl_) return;
  request_stop();
  impl_->rx = {};
  impl_->assembler = {};
  impl_->loc = {};
}

void Pipeline::start() {
  Impl& m = *impl_;
  if (m.config.threads.lock_memory) (void)platform::lock_memory();
  m.pool = std::make_unique<platform::WorkerPool>(
      platform::ThreadFactory{}, platform::WorkerPoolConfig{m.config.threads.workers, "ishot-loc-w",
                                                            m.config.threads.first_worker_cpu});
  m.warm.store(m.config.warmup_scans == 0);
  m.loc = m.start_stage(m.config.threads.localize, &Impl::localize_loop, m.localizer_done);
  m.assembler = m.start_stage(m.config.threads.assemble, &Impl::assemble_loop, m.assembler_done);
  m.rx = m.start_stage(m.config.threads.receive, &Impl::receive_loop, m.receiver_done);
}

void Pipeline::request_stop() noexcept { impl_->stop.store(true); }

bool Pipeline::finished() const noexcept {
  return impl_->receiver_done.load() && impl_->assembler_done.load() &&
         impl_->localizer_done.load();
}

bool Pipeline::pop_result(PoseRecord& out) noexcept { return impl_->results.pop(out); }

PipelineStats Pipeline::stats() const noexcept {
  const Impl& m = *impl_;
  PipelineStats s;
  static_cast<PipelineCounts&>(s) = m.counts.map([](const Counter& c) { return c.get(); });
  s.receive = percentiles(m.receive_latency);
  s.assemble = percentiles(m.assemble_latency);
  s.localize = percentiles(m.localize_latency);
  const int64_t first_ns = m.first_localize_ns.load(std::memory_order_relaxed);
  s.first_localize_ms = first_ns < 0 ? 0.0 : static_cast<double>(first_ns) * 1e-6;
  s.scan_to_pose = percentiles(m.scan_to_pose);
  if (finished()) {  // written by the stages as they end
    s.alloc_receive = m.alloc_receive;
    s.alloc_assemble = m.alloc_assemble;
    s.alloc_localize = m.alloc_localize;
  }
  return s;
}

void Pipeline::rethrow_failure() const {
  std::lock_guard lock(impl_->failure_mutex);
  if (impl_->failure) std::rethrow_exception(impl_->failure);
}

}  // namespace ishot::runtime
