#include "workflow/eval/nearest_places_voter.hpp"

#include <algorithm>

namespace ishot::workflow {

NearestPlacesVoter::NearestPlacesVoter(const localizer::PlaceDbView& db)
    : rejected_(db.place_count()) {
  for (std::size_t p = 0; p < db.place_count(); ++p) {
    centres_.push_back(db.T_world_base(p).translation());
  }
}

void NearestPlacesVoter::reset() {
  std::fill(rejected_.begin(), rejected_.end(), uint8_t{0});
  voted_ = false;
}

void NearestPlacesVoter::reject(uint32_t place) {
  if (place < rejected_.size()) rejected_[place] = 1;
}

void NearestPlacesVoter::candidates(std::size_t max_candidates,
                                    std::vector<localizer::PlaceScore>& out) const {
  out.clear();
  for (uint32_t p = 0; p < centres_.size(); ++p) {
    if (rejected_[p] == 0) out.push_back({p, 1.0});
  }
  const auto nearer = [this](const localizer::PlaceScore& a, const localizer::PlaceScore& b) {
    return (centres_[a.place] - truth_).squaredNorm() < (centres_[b.place] - truth_).squaredNorm();
  };
  const std::size_t keep = std::min(max_candidates, out.size());
  std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(keep), out.end(),
                    nearer);
  out.resize(keep);
}

}  // namespace ishot::workflow
