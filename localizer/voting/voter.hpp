#pragma once
// The probabilistic place voter of the paper's Sec. IV-C/E. A vote v = {place rho_v, tau_v}
// (eq. 4) multiplies into the posterior over places (eq. 5) the precomputed vector
//   P(rho_i | v) = eta * [lambda_b HN(d(rho_v, rho_i); sigma_b) + (1 - lambda_b) / d_max]
// of its tau bin b, normalised over all places (eq. 6, the true place approximated by rho_v).
// Keypoint density (Sec. IV-E "additional normalization"): a random non-match lands on a place
// in proportion to its share of the database keypoints, so a dense place would win from noise.
// Each vote's log-vector is therefore weighted by alpha_v = (mean keypoints per place) / n_v,
// clamped to [1/max_vote_weight, max_vote_weight]: random votes then give every place the same
// expected evidence (sum over v of P(v) alpha_v = 1 / places). With equal densities alpha = 1 and
// this is exactly eq. 5. Vote score (the fallback order): sum of alpha_v * lambda_b of the votes
// a place received = its density-normalised count of expected correct votes.
// Memory: places^2 x bins doubles (438 places, 6 bins: 9.2 MB). Not thread-safe; one scan at a
// time. add_votes() and reset() never allocate; the constructor throws VoterError.
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "localizer/match/matcher.hpp"
#include "localizer/voting/voting_model.hpp"

namespace ishot::localizer {

class VoterError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

using PlacePosition = Eigen::Vector3d;  // place centre, world frame, m

struct Vote {
  uint32_t place = 0;  // place index, 0..places-1 (not the database's place_id)
  float tau = 1.0f;    // NNDR, eq. 4
};

struct VoterConfig {
  double xi = 0.15;               // decided once a posterior exceeds this (paper Sec. V-C: 15 %)
  bool normalize_density = true;  // the alpha_v weighting above; false = plain eq. 5
  double max_vote_weight = 10.0;  // alpha_v clamp, >= 1
  std::size_t max_table_bytes = std::size_t{1} << 30;  // refuse larger likelihood tables
};

struct Candidate {
  uint32_t place = 0;
  double probability = 0.0;  // posterior
  double score = 0.0;        // density-normalised expected correct votes
  uint32_t votes = 0;        // votes whose nearest neighbour lay in this place
};

class Voter {
 public:
  // keypoints_per_place.size() == places.size() >= 1; the model is validated.
  Voter(const VotingModel& model, std::span<const PlacePosition> places,
        std::span<const uint32_t> keypoints_per_place, const VoterConfig& config = {});

  void reset() noexcept;  // uniform prior, no votes
  // Eq. 5 in log space, then one renormalisation. Votes with a place out of range or a NaN or
  // negative tau are skipped and counted in votes_rejected().
  void add_votes(std::span<const Vote> votes) noexcept;
  // Verification failed at `place` (Sec. IV-F): its posterior becomes 0 and the others are
  // renormalised, so another place may now pass xi; its score is cleared and later votes keep it
  // at 0. Until reset(). Out of range: ignored.
  void reject(std::size_t place) noexcept;
  [[nodiscard]] std::size_t places_rejected() const noexcept { return places_rejected_; }

  [[nodiscard]] double max_probability() const noexcept { return max_probability_; }
  [[nodiscard]] uint32_t best_place() const noexcept { return best_place_; }  // lowest on ties
  [[nodiscard]] bool decided() const noexcept { return max_probability_ > config_.xi; }
  [[nodiscard]] double probability(std::size_t place) const noexcept;
  [[nodiscard]] std::span<const double> log_posterior() const noexcept { return log_post_; }
  // The k most probable places (ties: lower index), or by score, then probability, then index.
  // Allocates only while `out` grows (to places.size()).
  void candidates(std::size_t k, std::vector<Candidate>& out) const;
  void candidates_by_score(std::size_t k, std::vector<Candidate>& out) const;

  [[nodiscard]] std::size_t place_count() const noexcept { return log_post_.size(); }
  [[nodiscard]] std::size_t votes_used() const noexcept { return votes_used_; }
  [[nodiscard]] std::size_t votes_rejected() const noexcept { return votes_rejected_; }
  [[nodiscard]] double vote_weight(std::size_t place) const noexcept { return weight_[place]; }
  // log P(rho_i | rho_v = voted, bin), i = 0..places-1 (sums to 1 after exp).
  [[nodiscard]] std::span<const double> log_likelihood(std::size_t bin,
                                                       std::size_t voted) const noexcept;

 private:
  void fill(std::vector<Candidate>& out) const;
  void normalize() noexcept;  // log-sum-exp to 0, best place and max probability
  VotingModel model_;
  VoterConfig config_;
  std::vector<double> table_;     // [bin][voted][place]
  std::vector<double> weight_;    // alpha per place
  std::vector<double> log_post_;  // normalised: log-sum-exp == 0
  std::vector<double> score_;
  std::vector<uint32_t> votes_;
  std::vector<uint8_t> rejected_;  // 1 = verification failed there
  double max_probability_ = 0.0;
  uint32_t best_place_ = 0;
  std::size_t votes_used_ = 0, votes_rejected_ = 0, places_rejected_ = 0;
};

// A seeded random permutation of 0..keypoints-1 (splitmix64 + Fisher-Yates, identical on every
// platform); the voting batches are its consecutive runs of 16. Allocates only while `order` grows.
void random_batch_order(std::size_t keypoints, uint64_t seed, std::vector<uint32_t>& order);

// Votes from 2-NN matches: out[j] = {place_of_row[best], tau} for each valid match (in order);
// returns how many were written (<= out.size()). Matches whose row is outside place_of_row are
// skipped.
std::size_t make_votes(std::span<const Match2> matches, std::span<const uint32_t> place_of_row,
                       std::span<Vote> out) noexcept;

}  // namespace ishot::localizer
