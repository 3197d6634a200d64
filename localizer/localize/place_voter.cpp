#include "localizer/localize/place_voter.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ishot::localizer {

CountingVoter::CountingVoter(std::span<const uint64_t> keypoints_per_place,
                             const CountingVoterConfig& config)
    : config_(config),
      weight_(keypoints_per_place.size()),
      score_(keypoints_per_place.size()),
      rejected_(keypoints_per_place.size()) {
  if (!(config_.max_tau > 0.0f && config_.max_tau <= 1.0f)) {
    throw std::invalid_argument("CountingVoterConfig.max_tau must be in (0, 1]");
  }
  for (std::size_t i = 0; i < weight_.size(); ++i) {
    const auto k = static_cast<double>(keypoints_per_place[i]);
    weight_[i] = k > 0.0 ? 1.0 / std::sqrt(k) : 0.0;
  }
}

void CountingVoter::reset() {
  std::fill(score_.begin(), score_.end(), 0.0);
  std::fill(rejected_.begin(), rejected_.end(), uint8_t{0});
}

void CountingVoter::add_votes(std::span<const PlaceVote> votes) {
  for (const PlaceVote& v : votes) {
    if (v.place < score_.size() && rejected_[v.place] == 0 && v.tau <= config_.max_tau) {
      score_[v.place] += weight_[v.place];
    }
  }
}

void CountingVoter::reject(uint32_t place) {
  if (place >= score_.size()) return;
  rejected_[place] = 1;
  score_[place] = 0.0;
}

void CountingVoter::candidates(std::size_t max_candidates, std::vector<PlaceScore>& out) const {
  out.clear();
  double total = 0.0;
  for (const double s : score_) total += s;
  if (total <= 0.0) return;
  for (std::size_t i = 0; i < score_.size(); ++i) {
    if (score_[i] > 0.0) out.push_back({static_cast<uint32_t>(i), score_[i] / total});
  }
  const auto better = [](const PlaceScore& a, const PlaceScore& b) {
    return a.probability != b.probability ? a.probability > b.probability : a.place < b.place;
  };
  const std::size_t keep = std::min(max_candidates, out.size());
  std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(keep), out.end(),
                    better);
  out.resize(keep);
}

}  // namespace ishot::localizer
