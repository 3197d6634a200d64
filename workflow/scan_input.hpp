#pragma once
// An assembled scan as the localizer's input: the one conversion that `ishot localize`,
// eval-localization, the on-vehicle runtime and the benchmarks share, so that a fast replay gives
// `localize`'s pose bits by construction. Positions as assembled (base frame, m), the raw
// intensity byte as float, and with a LUT the calibrated intensity parallel (0 for a ring the
// LUT does not cover).
#include <cstdint>
#include <vector>

#include "calib/intensity_lut.hpp"
#include "localizer/features/cloud.hpp"
#include "pipeline/scan_assembler.hpp"

namespace ishot::workflow {

// Calibrated intensity of a return, 0 without a LUT or for a ring the LUT does not cover.
[[nodiscard]] inline float calibrated_intensity(const calib::IntensityLut* lut, uint8_t ring,
                                                uint8_t raw) noexcept {
  return lut != nullptr && ring < lut->beams.size() ? lut->apply(ring, raw) : 0.0f;
}

// Into the caller's buffers, cleared first: they keep their capacity, so a caller that reserved
// them (the runtime) does not allocate. `calibrated` stays empty without a LUT.
void to_localizer_input(const pipeline::AssembledCloud& scan, const calib::IntensityLut* lut,
                        localizer::Cloud& cloud, std::vector<float>& calibrated);

}  // namespace ishot::workflow
