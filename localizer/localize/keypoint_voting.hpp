#pragma once
// The voting loop of localize() (paper Sec. IV-E): the scan's keypoints in a seeded random
// order, in batches of batch_size, each batch's ISHOT(-C) described, 2-NN matched against the
// database's voting rows (eq. 4) in place (a view of the memory-mapped section, no copy), and
// its votes {place, tau} given to the PlaceVoter. Scratch kept across scans; one scan at a time.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "localizer/features/extract.hpp"
#include "localizer/localize/localize_result.hpp"
#include "localizer/localize/place_voter.hpp"
#include "localizer/localize/scan_budget.hpp"
#include "localizer/match/matcher.hpp"
#include "localizer/place_db/place_db.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

struct KeypointVotingConfig {
  int batch_size = 16;  // keypoints described and matched per voting step (Sec. V-C), >= 1
  MatcherConfig matcher;
};

class KeypointVoting {
 public:
  // Throws PlaceDbError when db lacks the voting section of `intensity`, or its keypoint spans
  // lie beyond the rows. db must outlive this.
  KeypointVoting(const PlaceDbView& db, const FeatureConfig& features, IntensityChannel intensity,
                 const KeypointVotingConfig& config, int workers);

  // A new scan (kept by reference until the next): its keypoints in the order of `seed`.
  void start_scan(const PreparedCloud& scan, uint64_t seed);

  // One batch, keypoints [next, next + batch_size) of the order (at most `use`): described,
  // matched and voted; next moves past it. Adds r's describe, match and vote times, described
  // and batches.
  void vote_batch(std::size_t& next, std::size_t use, PlaceVoter& voter, platform::WorkerPool& pool,
                  LocalizeResult& r);
  // Batches from `next` until the voter is decided, `use` keypoints are described, the budget
  // is spent or (after one batch) voting's share of it is over; returns voter.decided().
  bool vote(std::size_t& next, std::size_t use, PlaceVoter& voter, ScanBudget& budget,
            platform::WorkerPool& pool, LocalizeResult& r);

  // Training (fit-model): every keypoint of `scan`, in index order, without a voter; one vote
  // per ok descriptor.
  void vote_all(const PreparedCloud& scan, platform::WorkerPool& pool, std::vector<PlaceVote>& out);

  [[nodiscard]] int dims() const noexcept { return vote_db_.dims(); }  // of the voting rows

 private:
  void describe_batch(std::size_t begin, std::size_t end, platform::WorkerPool& pool);
  void collect_votes();

  FeatureConfig features_;
  IntensityChannel intensity_;
  int batch_size_;
  DescriptorDatabase vote_db_;
  Matcher matcher_;
  const PreparedCloud* scan_ = nullptr;
  std::vector<uint32_t> order_;  // keypoint positions in random order
  Keypoints batch_;              // cloud indices of one batch
  DescriptorBlock batch_block_;
  std::vector<Match2> matches_;
  std::vector<PlaceVote> votes_;
};

}  // namespace ishot::localizer
