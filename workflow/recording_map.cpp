#include "workflow/recording_map.hpp"

#include "calib/trajectory.hpp"
#include "config/mount_yaml.hpp"
#include "workflow/cloud_map.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::workflow {

RecordingMap build_recording_map(const RecordingMapInputs& in, platform::WorkerPool& pool,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  const calib::MountModel mount = config::read_mount_yaml(in.mount);
  const calib::Trajectory trajectory = calib::read_tum(in.trajectory);
  MapDrive drive = cut_map_drive(in.pcap, mount, trajectory, in.lut, in.places);
  if (drive.points == 0) throw InputError("--recording: the drive assembled no points");
  localizer::MapBuildConfig config;
  config.intensity =
      in.lut ? localizer::IntensityChannel::kCalibrated : localizer::IntensityChannel::kRaw;
  if (in.intensity_scale > 0.0f) config.features.ishot.intensity_scale = in.intensity_scale;
  config.features.max_range_m = 0.0f;  // the place cut already dropped points beyond the range
  localizer::MapBuilder builder(config);
  builder.add_metadata("source", in.pcap.string());
  // Each place is described from its centre's sensor position (normals face it).
  const Eigen::Vector3d sensor_in_base = mount.T_base_mount.translation();
  for (std::size_t i = 0; i < drive.places.size(); ++i) {
    const localizer::Place& place = drive.places[i];
    builder.add_place(place, (place.T_world_base * sensor_in_base).cast<float>(), pool);
    if (progress) progress(i + 1, drive.places.size());
  }
  RecordingMap out;
  out.points = drive.points;
  out.fit_level_m2 = store_fit_level(builder, pool);
  out.stats = builder.stats();
  out.db = builder.take();
  return out;
}

}  // namespace ishot::workflow
