#include "sim/sensor/recording.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>

#include "driver/decode/encoder_datagram.hpp"
#include "driver/io/pcap_writer.hpp"
#include "sim/sensor/hash_random.hpp"

namespace ishot::sim {

namespace {

constexpr std::size_t kPositionBytes = 512;
// Position packet layout, VLP-16 User Manual 9.3.3, Table 9-3 (payload offsets).
constexpr std::size_t kPositionTohOffset = 198;
constexpr std::size_t kPositionPpsOffset = 202;
constexpr std::size_t kPositionNmeaOffset = 206;
constexpr uint8_t kPpsAbsent = 0;
constexpr uint8_t kPpsLocked = 2;

struct CivilDate {
  int year, month, day;
};

// Days since 1970-01-01 -> proleptic Gregorian date (era arithmetic over 400-year cycles of
// 146097 days, March-based years so that the leap day is the last day of a year).
CivilDate civil_from_days(int64_t days) {
  days += 719468;  // shift the epoch to 0000-03-01
  const int64_t era = (days >= 0 ? days : days - 146096) / 146097;
  const int64_t doe = days - era * 146097;                                    // [0, 146096]
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;  // [0, 399]
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);                // [0, 365]
  const int64_t mp = (5 * doy + 2) / 153;                                     // March = 0
  const auto day = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  const auto month = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  const auto year = static_cast<int>(yoe + era * 400 + (month <= 2 ? 1 : 0));
  return {year, month, day};
}

// "$GPRMC,...*HH\r\n" for the last whole UTC second before t_ns (a GPS sends RMC once a second
// and the sensor echoes the latest one). NMEA 0183 checksum: XOR of the bytes between $ and *.
std::string gprmc_sentence(int64_t t_ns, const GpsConfig& gps) {
  const int64_t s = t_ns / 1'000'000'000LL;
  const int64_t days = s / 86400;
  const int64_t sod = s % 86400;
  const CivilDate d = civil_from_days(days);
  const double lat = std::abs(gps.latitude_deg);
  const double lon = std::abs(gps.longitude_deg);
  const int lat_d = static_cast<int>(lat);
  const int lon_d = static_cast<int>(lon);
  char body[128];
  std::snprintf(body, sizeof body,
                "GPRMC,%02d%02d%02d,A,%02d%07.4f,%c,%03d%07.4f,%c,000.0,000.0,%02d%02d%02d,,,A",
                static_cast<int>(sod / 3600), static_cast<int>(sod / 60 % 60),
                static_cast<int>(sod % 60), lat_d, (lat - lat_d) * 60.0,
                gps.latitude_deg < 0 ? 'S' : 'N', lon_d, (lon - lon_d) * 60.0,
                gps.longitude_deg < 0 ? 'W' : 'E', d.day, d.month, d.year % 100);
  uint8_t checksum = 0;
  for (const char* p = body; *p != '\0'; ++p) checksum ^= static_cast<uint8_t>(*p);
  char out[160];
  std::snprintf(out, sizeof out, "$%s*%02X\r\n", body, checksum);
  return out;
}

void store_le32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFF);
}

// Receive stamp of a datagram sent at `send_ns` on a link whose previous frame arrived at
// `previous_ns`: latency with Gaussian jitter, frames in order at least min_spacing apart.
int64_t receive_time(int64_t send_ns, int64_t previous_ns, uint64_t key, const NetworkConfig& net) {
  const double jitter = static_cast<double>(net.latency_jitter_sd_ns) * normal01(key);
  const auto latency = std::max<int64_t>(net.latency_ns / 2, net.latency_ns + std::llround(jitter));
  return std::max(send_ns + latency, previous_ns + net.min_spacing_ns);
}

}  // namespace

RecordingSummary write_recording(const Scene& scene, const RecordingConfig& config_in,
                                 const Trajectory& trajectory, int64_t t_start_ns,
                                 int64_t duration_ns, const std::filesystem::path& pcap) {
  RecordingConfig config = config_in;
  if (config.gps.enabled) config.lidar.sensor_clock_offset_ns = 0;  // PPS-disciplined: UTC
  if (duration_ns <= 0) throw std::invalid_argument("write_recording: duration_ns must be > 0");
  if (t_start_ns < 0) throw std::invalid_argument("write_recording: t_start_ns must be >= 0");
  for (const double p :
       {config.network.data_loss_probability, config.network.data_reorder_probability}) {
    if (!(p >= 0.0 && p < 1.0)) {
      throw std::invalid_argument(
          "NetworkConfig: data loss / reorder probability must be in [0, 1)");
    }
  }
  if (!(config.position_interval_min_ms > 0.0) ||
      config.position_interval_max_ms < config.position_interval_min_ms) {
    throw std::invalid_argument("RecordingConfig: position_interval_min_ms must be > 0 and <= max");
  }
  const int64_t t_end_ns = t_start_ns + duration_ns;
  if (!trajectory.covers(t_start_ns, t_end_ns)) {
    throw TrajectoryError(
        "write_recording: the trajectory (" + std::to_string(trajectory.start_ns()) + ".." +
        std::to_string(trajectory.end_ns()) + " ns) does not cover the recording (" +
        std::to_string(t_start_ns) + ".." + std::to_string(t_end_ns) + " ns)");
  }
  const uint64_t seed = config.seed;
  const SimLidar lidar(config.lidar, t_start_ns, hash_key(seed, 0x11DA2));
  const Mount mount(config.mount, t_start_ns);
  const NetworkConfig& net = config.network;
  const LidarPoseFn pose = [&](int64_t t) { return trajectory.pose_at(t) * mount.T_base_lidar(t); };

  driver::PcapWriter writer(pcap);
  RecordingSummary summary;
  const int64_t period = lidar.packet_period_ns();
  const auto n_data = static_cast<uint64_t>(duration_ns / period);
  std::array<uint8_t, vlp16::kPacketBytes> data{};
  std::array<uint8_t, kPositionBytes> position{};
  std::array<uint8_t, driver::kEncoderDatagramBytes> encoder{};
  // A data packet held back by the network: written right after the next data packet.
  std::array<uint8_t, vlp16::kPacketBytes> late{};
  bool late_pending = false;

  // Sensor link (data + position packets in send order) and encoder link, merged by receive time.
  uint64_t next_data = 0;
  uint64_t next_position = 0;
  int64_t position_send_ns = t_start_ns + std::llround(uniform01(hash_key(seed, 0x9051, 0)) *
                                                       config.position_interval_max_ms * 1e6);
  int64_t sensor_previous_ns = 0;
  uint64_t next_encoder = 0;
  int64_t encoder_previous_ns = 0;

  struct Pending {
    bool valid = false;
    int64_t receive_ns = 0;
    bool is_data = false;
    int64_t send_ns = 0;
  };
  Pending sensor;
  auto advance_sensor = [&] {
    sensor.valid = false;
    const bool have_data = next_data < n_data;
    const bool have_position = position_send_ns < t_end_ns;
    if (!have_data && !have_position) return;
    const int64_t data_send = t_start_ns + static_cast<int64_t>(next_data + 1) * period;
    sensor.is_data = have_data && (!have_position || data_send <= position_send_ns);
    sensor.send_ns = sensor.is_data ? data_send : position_send_ns;
    const uint64_t key =
        hash_key(seed, 0x1A7E, sensor.is_data ? 1 : 2, sensor.is_data ? next_data : next_position);
    sensor.receive_ns = receive_time(sensor.send_ns, sensor_previous_ns, key, net);
    sensor_previous_ns = sensor.receive_ns;
    sensor.valid = true;
  };
  Pending enc;
  auto advance_encoder = [&] {
    enc.valid = false;
    if (!config.encoder) return;
    const int64_t t = mount.encoder_true_time_ns(next_encoder);
    if (t >= t_end_ns) return;
    enc.send_ns = t;
    enc.receive_ns =
        receive_time(t, encoder_previous_ns, hash_key(seed, 0x1A7E, 3, next_encoder), net);
    encoder_previous_ns = enc.receive_ns;
    enc.valid = true;
  };
  advance_sensor();
  advance_encoder();

  while (sensor.valid || enc.valid) {
    const bool take_sensor = sensor.valid && (!enc.valid || sensor.receive_ns <= enc.receive_ns);
    driver::Datagram d;
    if (take_sensor) {
      d.receive_ns = sensor.receive_ns;
      d.src_ip = net.lidar_ip;
      d.dst_ip = net.destination_ip;
      if (sensor.is_data) {
        const int64_t t_first = sensor.send_ns - period;
        lidar.fill_packet(scene, pose, t_first, data);
        d.src_port = d.dst_port = net.lidar_port;
        d.payload = data;
        if (next_data == 0) {
          summary.first_firing_ns = t_first;
          summary.first_lidar_record_ns = d.receive_ns;
        }
        // The first data packet always arrives: it is the recording's time reference.
        const uint64_t k = next_data++;
        if (k > 0 && uniform01(hash_key(seed, 0x1055, k)) < net.data_loss_probability) {
          ++summary.lost_data_packets;
          advance_sensor();
          continue;
        }
        ++summary.lidar_packets;
        if (k > 0 && !late_pending &&
            uniform01(hash_key(seed, 0x2E0D, k)) < net.data_reorder_probability) {
          late = data;
          late_pending = true;
          ++summary.reordered_data_packets;
          advance_sensor();
          continue;
        }
        writer.write(d);
        if (late_pending) {  // the held packet arrives just after this one
          driver::Datagram held = d;
          held.receive_ns = d.receive_ns + 1;
          held.payload = late;
          writer.write(held);
          late_pending = false;
        }
        advance_sensor();
        continue;
      } else {
        position.fill(0);
        store_le32(position.data() + kPositionTohOffset, lidar.toh_us(sensor.send_ns));
        position[kPositionPpsOffset] = config.gps.enabled ? kPpsLocked : kPpsAbsent;
        if (config.gps.enabled) {
          const std::string nmea = gprmc_sentence(sensor.send_ns, config.gps);
          std::memcpy(position.data() + kPositionNmeaOffset, nmea.data(), nmea.size());
        }
        d.src_port = d.dst_port = net.position_port;
        d.payload = position;
        ++next_position;
        ++summary.position_packets;
        const double interval_ms =
            uniform(hash_key(seed, 0x9051, next_position), config.position_interval_min_ms,
                    config.position_interval_max_ms);
        position_send_ns += std::llround(interval_ms * 1e6);
      }
      writer.write(d);
      advance_sensor();
    } else {
      const driver::EncoderSample sample =
          mount.encoder_sample(next_encoder, hash_key(seed, 0xE4C));
      driver::serialize_encoder_datagram(sample, encoder);
      d.receive_ns = enc.receive_ns;
      d.src_ip = net.encoder_ip;
      d.dst_ip = net.destination_ip;
      d.src_port = d.dst_port = net.encoder_port;
      d.payload = encoder;
      writer.write(d);
      ++next_encoder;
      ++summary.encoder_packets;
      advance_encoder();
    }
  }
  if (late_pending) {  // held back at the end of the recording: it never arrived
    --summary.reordered_data_packets;
    --summary.lidar_packets;
    ++summary.lost_data_packets;
  }
  writer.flush();
  summary.mount = mount.model(summary.lidar_time_bias_ns() - config.mount.encoder_clock_offset_ns);
  return summary;
}

}  // namespace ishot::sim
