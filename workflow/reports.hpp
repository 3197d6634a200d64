#pragma once
// The JSON reports that the CLI prints (`ishot info`, `localize`, `db-info` with --json) and the
// Python module returns as dicts: one definition each, so both say the same thing. Numbers are
// written so that they parse back to the same double (poses compare bit for bit).
#include <cstdint>
#include <string>

#include "driver/io/capture_replay.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/place_db/place_db.hpp"

namespace ishot::workflow {

// packets by kind, sensor model and why, return mode, rpm, rotations, frames, duration [s],
// gaps, $GPRMC count, encoder samples and gaps, whether the file ends inside a record.
[[nodiscard]] std::string capture_summary_json(const driver::CaptureSummary& s);

// success, status, pose [x y z qx qy qz qw] (map frame, m), place, probability, the ICP and
// acceptance measures, counts, the vote's top places, refusals per gate and stage times [ms].
[[nodiscard]] std::string localize_result_json(const localizer::LocalizeResult& r);

// How many keypoints the places hold (all 0 for a database without places).
struct KeypointSpread {
  uint64_t min = 0, max = 0;
  double mean = 0.0;
};
[[nodiscard]] KeypointSpread keypoint_spread(const localizer::PlaceDbView& db);

// file, file_size, format_version, places, keypoints, keypoints_per_place {min, max, mean},
// voxels, descriptors [{name, dims, rows, ok_rows}], metadata, checksums, sections.
[[nodiscard]] std::string place_db_json(const localizer::MappedPlaceDb& db,
                                        const std::string& path);

}  // namespace ishot::workflow
