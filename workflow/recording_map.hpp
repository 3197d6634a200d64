#pragma once
// A place database from a recorded mapping drive (`ishot build-map --recording`): the drive
// assembled in the world frame along its trajectory and cut into places (paper Sec. III-B,
// localizer::PlaceCutter), each place described from its centre's sensor position, then the
// map's fit level stored (fit_level.hpp).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>

#include "calib/intensity_lut.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/place_db/place_db.hpp"
#include "localizer/places/place_cut.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::workflow {

struct RecordingMapInputs {
  std::filesystem::path pcap, mount, trajectory;  // drive.pcap, mount.yaml, trajectory.tum
  // Calibrates the intensity (an ISHOT-C map); null: raw intensity (ISHOT).
  const calib::IntensityLut* lut = nullptr;
  float intensity_scale = 0.0f;  // ISHOT's last bin [intensity units]; 0: the library's 100
  localizer::PlaceCutConfig places;
};

struct RecordingMap {
  localizer::PlaceDb db;
  localizer::MapBuildStats stats;
  std::optional<double> fit_level_m2;  // nullopt: no pair of places to measure it on
  uint64_t points = 0;                 // assembled points offered to the place cutter
};

// Throws InputError for a missing file or a drive that assembles no point; the readers' typed
// errors pass through. `progress(done, total)` after each place when given.
[[nodiscard]] RecordingMap build_recording_map(
    const RecordingMapInputs& in, platform::WorkerPool& pool,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace ishot::workflow
