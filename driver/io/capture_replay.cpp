#include "driver/io/capture_replay.hpp"

#include <algorithm>
#include <cmath>

#include "driver/decode/encoder_datagram.hpp"
#include "driver/decode/frame_cutter.hpp"
#include "driver/decode/packet_sequence.hpp"
#include "driver/decode/position_packet.hpp"
#include "driver/decode/velodyne_packet.hpp"
#include "platform/statistics.hpp"

namespace ishot::driver {
namespace {

bool is_data_packet(const Datagram& d, uint16_t port) {
  return d.dst_port == port && d.payload.size() == kDataPacketBytes;
}

const char* pps_name(PpsStatus s) {
  switch (s) {
    case PpsStatus::kAbsent:
      return "absent";
    case PpsStatus::kSynchronizing:
      return "synchronizing";
    case PpsStatus::kLocked:
      return "locked";
    case PpsStatus::kError:
      return "error";
    default:
      return "unknown";
  }
}

}  // namespace

CaptureReplay::CaptureReplay(std::filesystem::path path, CaptureReplayConfig config)
    : path_(std::move(path)), config_(std::move(config)) {
  if (config_.calibration) calibration_ = load_calibration(*config_.calibration);
  // Probe: the first data packets tell the product byte, return mode and packet period.
  ModelEvidence evidence;
  evidence.calibration_lasers = config_.calibration ? calibration_.distinct_lasers() : 0;
  PcapReader probe(path_);
  std::vector<double> periods;
  bool first = true;
  uint32_t last_toh = 0;
  int seen = 0;
  while (seen < config_.probe_packets) {
    const auto d = probe.next();
    if (!d) break;
    if (!is_data_packet(*d, config_.lidar_port)) continue;
    RawDataPacket raw;
    if (!load_data_packet(d->payload, raw)) continue;
    const auto mode = return_mode_from_byte(raw.return_mode);
    if (!mode) continue;
    const uint32_t toh = load_le32(raw.timestamp_us);
    if (first) {
      evidence.product_id = raw.product_id;
      evidence.return_mode = *mode;
      first = false;
    } else if (toh > last_toh) {
      periods.push_back(static_cast<double>(toh - last_toh) * 1e3);
    }
    last_toh = toh;
    ++seen;
  }
  if (first && !config_.model) {
    throw PcapError(path_.string() + ": no 1206-byte LiDAR data packets on UDP port " +
                    std::to_string(config_.lidar_port) + " (wrong --lidar-port?)");
  }
  evidence.packet_period_ns = periods.empty() ? 0.0 : platform::median(periods);
  product_id_ = evidence.product_id;
  decision_ = decide_sensor_model(evidence, config_.model);
  if (!config_.calibration) calibration_ = builtin_calibration(decision_.model);
}

CaptureSummary CaptureReplay::run(const FrameCallback& on_frame) {
  CaptureSummary s;
  s.model = decision_;
  s.product_id = product_id_;
  PacketDecoder decoder({decision_.model, config_.interpolation}, calibration_);
  const SensorTiming& timing = sensor_timing(decision_.model);
  // Frame buffer: max_frame_s of the fastest stream this model sends (dual return).
  const auto packets_per_frame = static_cast<std::size_t>(
      std::ceil(config_.max_frame_s * 1e9 /
                static_cast<double>(packet_period_ns(decision_.model, ReturnMode::kDual))));
  FiringColumns columns(timing.lasers, (packets_per_frame + 1) * decoder.max_columns_per_packet());
  PointCloud cloud(columns.capacity() * static_cast<std::size_t>(timing.lasers));
  PointConverter converter(calibration_, config_.points);
  FrameCutter cutter;
  PacketSequence sequence;
  TimeBase time_base(config_.time);
  EncoderTrack encoder(config_.encoder);
  std::vector<double> rpm_samples;
  uint32_t prev_toh = 0;
  int prev_azimuth = -1;

  auto emit = [&](std::size_t end_column) {
    cloud.clear();
    s.points_dropped += converter.convert(columns, 0, end_column, cloud);
    if (on_frame) on_frame(s.frames, cloud);
    s.points_per_frame.push_back(cloud.size());
    ++s.frames;
    columns.erase_front(end_column);
  };

  PcapReader reader(path_, config_.pcap);
  while (const auto d = reader.next()) {
    if (d->dst_port == config_.lidar_port) {
      if (d->payload.size() != kDataPacketBytes) {
        ++s.malformed_packets;
        continue;
      }
      const PacketSequenceResult order = sequence.observe(d->payload);
      if (order.order == PacketOrder::kReordered) {
        ++s.reordered_dropped;
        continue;
      }
      if (order.order == PacketOrder::kDuplicate) {
        ++s.duplicates_dropped;
        continue;
      }
      const uint32_t toh = load_le32(d->payload.data() + 1200);
      const int64_t t_ns = time_base.map(toh, d->receive_ns);
      if (columns.size() + decoder.max_columns_per_packet() > columns.capacity()) {
        ++s.forced_cuts;
        emit(columns.size());
        cutter.reset();
      }
      const auto decoded = decoder.decode(d->payload, t_ns, columns);
      if (!decoded) {
        ++s.malformed_packets;
        continue;
      }
      ++s.lidar_packets;
      if (s.lidar_packets == 1) {
        s.first_packet_ns = t_ns;
        s.return_mode = std::string(to_string(decoded->return_mode));
      }
      s.last_packet_ns = t_ns;
      if (prev_azimuth >= 0 && toh > prev_toh) {
        const int step = (36000 + decoded->first_azimuth_cdeg - prev_azimuth) % 36000;
        // rev/min = (step / 36000 rev) / (dt_us / 6e7 us/min)
        rpm_samples.push_back(step / 36000.0 / (static_cast<double>(toh - prev_toh) / 6e7));
      }
      prev_toh = toh;
      prev_azimuth = decoded->first_azimuth_cdeg;
      const std::size_t begin = decoded->first_column;
      if (const auto cut = cutter.observe(columns, begin, begin + decoded->columns);
          cut && *cut > 0) {
        emit(*cut);
      }
    } else if (d->dst_port == config_.position_port) {
      const auto position =
          parse_position_packet(d->payload, decision_.model != SensorModel::kHdl32e);
      if (!position) {
        ++s.malformed_packets;
        continue;
      }
      ++s.position_packets;
      if (position->rmc) ++s.gprmc_valid;
      s.last_pps = pps_name(position->pps);
      time_base.set_pps_locked(position->pps == PpsStatus::kLocked);
    } else if (d->dst_port == config_.encoder_port || is_encoder_datagram(d->payload)) {
      if (const auto sample = parse_encoder_datagram(d->payload)) {
        ++s.encoder_packets;
        const int64_t previous_ns = encoder.newest_ns();
        if (encoder.push(*sample) == EncoderPush::kAccepted && encoder.size() > 1) {
          if (const auto turned = encoder.rotations_between(previous_ns, encoder.newest_ns())) {
            s.mount_rotations += *turned;
          }
        }
      } else {
        ++s.malformed_packets;
      }
    } else {
      ++s.other_packets;
    }
  }
  if (columns.size() > 0) emit(columns.size());
  s.pcap = reader.stats();
  s.lost_packets = sequence.stats().lost;
  s.gaps = sequence.stats().gaps;
  s.time_rollovers = time_base.stats().rollovers;
  s.rpm = rpm_samples.empty() ? 0.0 : platform::median(rpm_samples);
  s.encoder = encoder.stats();
  s.encoder_counts_per_rev = encoder.counts_per_rev();
  return s;
}

}  // namespace ishot::driver
