#include "runtime/sensor_source.hpp"

#include "driver/io/capture_replay.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::runtime {

SensorSource open_live_source(const config::SensorInput& sensor) {
  const auto parsed = driver::parse_sensor_model(sensor.sensor_model);
  if (!parsed) throw workflow::InputError("sensor.model '" + sensor.sensor_model + "' is unknown");
  SensorSource s;
  s.model = *parsed;
  s.calibration = sensor.calibration.empty() ? driver::builtin_calibration(s.model)
                                             : driver::load_calibration(sensor.calibration);
  s.source = std::make_unique<UdpPairSource>(sensor.bind_address, sensor.lidar_port,
                                             sensor.encoder_port, sensor.receive_buffer_bytes);
  return s;
}

SensorSource open_recording_source(const config::SensorInput& sensor,
                                   const std::filesystem::path& pcap, bool realtime) {
  workflow::require_file(pcap, "RECORDING");
  driver::CaptureReplayConfig probe_config;
  probe_config.lidar_port = sensor.lidar_port;
  probe_config.encoder_port = sensor.encoder_port;
  if (!sensor.calibration.empty()) probe_config.calibration = sensor.calibration;
  const driver::CaptureReplay probe(pcap, probe_config);
  SensorSource s;
  s.model = probe.model().model;
  s.calibration = probe.calibration();
  s.source = std::make_unique<PcapSource>(pcap, realtime);
  return s;
}

}  // namespace ishot::runtime
