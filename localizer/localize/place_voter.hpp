#pragma once
// What the Localizer needs from a place voter (paper Sec. IV-C..E): it feeds the votes {place,
// tau} of each batch, asks whether a place is decided (posterior above xi), and takes the
// candidates in posterior order for verification. The probabilistic voter of localizer/voting
// (VotingModel + Voter, eq. 5-6) plugs in through this interface; CountingVoter is the plain
// vote count of Bosse and Zlot 2013 (one vote per match with tau <= max_tau, normalised by the
// place's keypoint count), which never decides early.
// Places are indices 0..place_count-1 into the database's place arrays (not place ids).
// Thread-safety: one localization at a time per voter. reset/add_votes/candidates do not
// allocate after the first call with the same place count.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace ishot::localizer {

struct PlaceVote {
  uint32_t place = 0;  // place index of the nearest database row
  float tau = 1.0f;    // NNDR of that match, eq. 4
};

struct PlaceScore {
  uint32_t place = 0;        // place index
  double probability = 0.0;  // posterior (or normalised score), in [0, 1]
};

class PlaceVoter {
 public:
  virtual ~PlaceVoter() = default;
  virtual void reset() = 0;                                      // uniform prior, no votes
  virtual void add_votes(std::span<const PlaceVote> votes) = 0;  // one batch
  [[nodiscard]] virtual bool decided() const = 0;                // stop describing keypoints
  // Verification failed at `place`: it is no candidate any more (probability 0, the others
  // renormalised, later votes for it ignored) until reset().
  virtual void reject(uint32_t place) = 0;
  // The best `max_candidates` places, best first (ties: lower index), probability > 0 only.
  virtual void candidates(std::size_t max_candidates, std::vector<PlaceScore>& out) const = 0;
};

struct CountingVoterConfig {
  float max_tau = 0.9f;  // votes with a larger NNDR are ignored (Lowe 2004's 0.8 is stricter)
};

class CountingVoter final : public PlaceVoter {
 public:
  // keypoints_per_place[i]: database keypoints of place i (score = votes / sqrt(keypoints), so a
  // dense place does not win by size alone).
  CountingVoter(std::span<const uint64_t> keypoints_per_place, const CountingVoterConfig& config);
  void reset() override;
  void add_votes(std::span<const PlaceVote> votes) override;
  [[nodiscard]] bool decided() const override { return false; }
  void reject(uint32_t place) override;
  void candidates(std::size_t max_candidates, std::vector<PlaceScore>& out) const override;

 private:
  CountingVoterConfig config_;
  std::vector<double> weight_;  // 1 / sqrt(keypoints), 0 for a place without keypoints
  std::vector<double> score_;
  std::vector<uint8_t> rejected_;
};

}  // namespace ishot::localizer
