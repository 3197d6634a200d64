#include "localizer/features/descriptor.hpp"

#include <algorithm>

namespace ishot::localizer {

const char* to_string(FeatureStatus status) noexcept {
  switch (status) {
    case FeatureStatus::kOk:
      return "ok";
    case FeatureStatus::kTooFewNeighbors:
      return "too few neighbours";
    case FeatureStatus::kDegenerateFrame:
      return "degenerate reference frame";
    case FeatureStatus::kNoNormal:
      return "no valid normal";
  }
  return "unknown";
}

void DescriptorBlock::resize(std::size_t rows, int dims) {
  dims_ = dims;
  values_.assign(rows * static_cast<std::size_t>(dims), 0.0f);
  status_.assign(rows, FeatureStatus::kOk);
}

std::size_t DescriptorBlock::count_ok() const noexcept {
  return static_cast<std::size_t>(std::count(status_.begin(), status_.end(), FeatureStatus::kOk));
}

}  // namespace ishot::localizer
