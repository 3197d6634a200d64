// Uses the installed headers and libraries: prints the version, the built-in VLP-16 table's
// laser count and how many 0.4 m voxels a 1 m line of points falls into. tests/package/check.sh
// compares the output with the expected text.
#include <cstdio>

#include "driver/decode/calibration.hpp"
#include "ishot/version.hpp"
#include "localizer/features/voxel_grid.hpp"

int main() {
  using namespace ishot;
  const driver::SensorCalibration vlp16 = driver::builtin_calibration(driver::SensorModel::kVlp16);
  localizer::Cloud line, voxels;
  for (int i = 0; i < 100; ++i) line.push_back(0.01f * static_cast<float>(i) + 0.005f, 0, 0, 1);
  localizer::voxelize(line, {}, voxels);
  std::printf("ishot %s: %zu lasers, %zu voxels\n", version(), vlp16.lasers.size(), voxels.size());
  return 0;
}
