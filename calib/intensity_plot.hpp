#pragma once
// Picture of per-beam intensity tables, like the ISHOT paper's Fig. 6: one curve per beam, x =
// raw intensity 0..x_max_raw, y = calibrated intensity 0..1; an optional second table (the
// simulator's truth) drawn dashed and lighter in the same colour. Axes with tick marks every 10
// raw / 0.1, tick labels in a built-in 3x5 pixel digit font (no axis titles: x is raw, y is
// calibrated). RGB PNG through report/png. Setup-time: throws IntensityPlotError.
#include <filesystem>
#include <stdexcept>

#include "calib/intensity_lut.hpp"

namespace ishot::calib {

class IntensityPlotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct IntensityPlotConfig {
  int width_px = 900;
  int height_px = 600;
  int x_max_raw = 110;  // the paper shows 0..100; a little beyond shows the raw >= 100 -> 1 step
};

void write_intensity_plot_png(const std::filesystem::path& path, const IntensityLut& lut,
                              const IntensityLut* truth = nullptr,
                              const IntensityPlotConfig& config = {});

}  // namespace ishot::calib
