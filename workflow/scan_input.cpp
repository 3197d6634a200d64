#include "workflow/scan_input.hpp"

namespace ishot::workflow {

void to_localizer_input(const pipeline::AssembledCloud& scan, const calib::IntensityLut* lut,
                        localizer::Cloud& cloud, std::vector<float>& calibrated) {
  const driver::PointCloud& p = scan.points;
  cloud.clear();
  calibrated.clear();
  for (std::size_t i = 0; i < p.size(); ++i) {
    cloud.push_back(p.x[i], p.y[i], p.z[i], static_cast<float>(p.intensity_raw[i]));
    if (lut != nullptr)
      calibrated.push_back(calibrated_intensity(lut, p.ring[i], p.intensity_raw[i]));
  }
}

}  // namespace ishot::workflow
