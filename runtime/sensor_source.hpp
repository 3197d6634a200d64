#pragma once
// Where the runtime's datagrams come from, with the sensor model and calibration that decode
// them: the vehicle's UDP ports (`ishot run`) or a recording (`ishot replay`). Setup only: throws
// workflow::InputError for an unknown sensor model, the sources' typed errors for a busy port or
// an unreadable recording.
#include <filesystem>
#include <memory>

#include "config/vehicle_config.hpp"
#include "driver/decode/calibration.hpp"
#include "runtime/datagram_source.hpp"

namespace ishot::runtime {

struct SensorSource {
  std::unique_ptr<DatagramSource> source;
  driver::SensorModel model = driver::SensorModel::kVlp16;
  driver::SensorCalibration calibration;
};

// sensor.model with its built-in table unless sensor.calibration names a file; the LiDAR and
// encoder ports bound on sensor.bind_address.
[[nodiscard]] SensorSource open_live_source(const config::SensorInput& sensor);

// The model and calibration as the offline assembler decides them from the recording (so that a
// fast replay localizes bit for bit like `ishot localize`); `realtime` paces by record time.
[[nodiscard]] SensorSource open_recording_source(const config::SensorInput& sensor,
                                                 const std::filesystem::path& pcap, bool realtime);

}  // namespace ishot::runtime
