#include "localizer/localize/keypoint_voting.hpp"

#include <algorithm>
#include <string>
#include <utility>

#include "localizer/localize/map_builder.hpp"
#include "localizer/voting/voter.hpp"
#include "platform/clock.hpp"

namespace ishot::localizer {

namespace {

using platform::ms_since;

// The voting rows as a matcher database without a copy: a view into the (memory-mapped)
// section, entry = {place index, keypoint within the place}. Throws PlaceDbError without it.
DescriptorDatabase voting_view(const PlaceDbView& db, IntensityChannel intensity) {
  const DescriptorSectionView* voting = db.find_descriptors(voting_section(intensity));
  if (voting == nullptr) {
    throw PlaceDbError(
        std::string("place database lacks the \"") + voting_section(intensity) + "\" section",
        "section table");
  }
  std::vector<DatabaseEntry> entries(voting->rows());
  for (std::size_t p = 0; p < db.place_count(); ++p) {
    const uint64_t first = db.keypoint_first(p), count = db.keypoint_count(p);
    if (first + count > entries.size()) {
      throw PlaceDbError("place " + std::to_string(p) + "'s keypoints lie beyond the \"" +
                             voting_section(intensity) + "\" rows",
                         voting_section(intensity));
    }
    for (uint64_t k = 0; k < count; ++k) {
      entries[first + k] = {static_cast<uint32_t>(p), static_cast<uint32_t>(k)};
    }
  }
  return DescriptorDatabase(voting->dims, voting->values, voting->status, std::move(entries));
}

}  // namespace

KeypointVoting::KeypointVoting(const PlaceDbView& db, const FeatureConfig& features,
                               IntensityChannel intensity, const KeypointVotingConfig& config,
                               int workers)
    : features_(features),
      intensity_(intensity),
      batch_size_(config.batch_size),
      vote_db_(voting_view(db, intensity)),
      matcher_(config.matcher, workers) {
  batch_.reserve(static_cast<std::size_t>(std::max(config.batch_size, 1)));
}

void KeypointVoting::start_scan(const PreparedCloud& scan, uint64_t seed) {
  scan_ = &scan;
  random_batch_order(scan.keypoints.size(), seed, order_);  // seeded, platform-independent
}

// ISHOT(-C) of scan_->keypoints[order_[begin..end)] into batch_block_.
void KeypointVoting::describe_batch(std::size_t begin, std::size_t end,
                                    platform::WorkerPool& pool) {
  const PreparedCloud& s = *scan_;
  batch_.clear();
  for (std::size_t k = begin; k < end; ++k) batch_.push_back(s.keypoints[order_[k]]);
  if (intensity_ == IntensityChannel::kCalibrated) {
    IshotConfig calibrated = features_.ishot;
    calibrated.intensity_scale = features_.calibrated_intensity_scale;
    compute_ishot(s.voxels_calibrated, s.normals, *s.search_calibrated, batch_, calibrated, pool,
                  batch_block_);
  } else {
    compute_ishot(s.voxels, s.normals, *s.search, batch_, features_.ishot, pool, batch_block_);
  }
}

void KeypointVoting::collect_votes() {
  votes_.clear();
  for (std::size_t q = 0; q < batch_block_.rows(); ++q) {
    if (batch_block_.status(q) != FeatureStatus::kOk || !matches_[q].valid()) continue;
    votes_.push_back({vote_db_.entry(matches_[q].best).place_id, matches_[q].tau()});
  }
}

void KeypointVoting::vote_batch(std::size_t& next, std::size_t use, PlaceVoter& voter,
                                platform::WorkerPool& pool, LocalizeResult& r) {
  const std::size_t end = std::min(use, next + static_cast<std::size_t>(batch_size_));
  int64_t t = platform::monotonic_ns();
  describe_batch(next, end, pool);
  r.time_ms.describe += ms_since(t);
  t = platform::monotonic_ns();
  matcher_.match(vote_db_, batch_block_, pool, matches_);
  r.time_ms.match += ms_since(t);
  t = platform::monotonic_ns();
  collect_votes();
  voter.add_votes(votes_);
  r.described += static_cast<int>(batch_block_.count_ok());
  ++r.batches;
  r.time_ms.vote += ms_since(t);
  next = end;
}

bool KeypointVoting::vote(std::size_t& next, std::size_t use, PlaceVoter& voter, ScanBudget& budget,
                          platform::WorkerPool& pool, LocalizeResult& r) {
  while (next < use && !voter.decided() && !budget.expired(r.budget_exhausted) &&
         !(r.batches > 0 && budget.voting_over())) {
    vote_batch(next, use, voter, pool, r);
  }
  return voter.decided();
}

void KeypointVoting::vote_all(const PreparedCloud& scan, platform::WorkerPool& pool,
                              std::vector<PlaceVote>& out) {
  scan_ = &scan;
  const std::size_t n = scan.keypoints.size();
  order_.resize(n);
  for (std::size_t i = 0; i < n; ++i) order_[i] = static_cast<uint32_t>(i);
  out.clear();
  // Larger batches than localize()'s: nothing waits for a decision here.
  const auto batch = static_cast<std::size_t>(std::max(batch_size_, 256));
  for (std::size_t begin = 0; begin < n; begin += batch) {
    describe_batch(begin, std::min(n, begin + batch), pool);
    matcher_.match(vote_db_, batch_block_, pool, matches_);
    collect_votes();
    out.insert(out.end(), votes_.begin(), votes_.end());
  }
}

}  // namespace ishot::localizer
