#pragma once
// The runtime benches' localizer: a scenario folder's map.ishotdb, model.yaml and intensity.yaml
// set up as `ishot replay` sets them up (workflow::LocalizeSetup, vehicle.yaml's localize:
// settings).
#include <filesystem>

#include "calib/intensity_lut.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/vehicle_config.hpp"
#include "localizer/localize/localizer.hpp"
#include "workflow/localize_setup.hpp"

namespace ishot::bench {

struct RuntimeMap {
  RuntimeMap(const std::filesystem::path& dir, const config::VehicleConfig& c)
      : setup(dir / "map.ishotdb", (dir / "model.yaml").string(), c.localize.localizer,
              c.threads.workers, c.localize.voter),
        lut(config::read_intensity_lut(dir / "intensity.yaml")),
        localizer(*setup.localizer) {}

  workflow::LocalizeSetup setup;
  calib::IntensityLut lut;
  localizer::Localizer& localizer;
};

}  // namespace ishot::bench
