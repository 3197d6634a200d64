#include "localizer/voting/voter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace ishot::localizer {

namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

double log_add(double a, double b) noexcept {
  if (a == kNegInf) return b;
  if (b == kNegInf) return a;
  const double m = std::max(a, b);
  return m + std::log1p(std::exp(-std::abs(a - b)));
}

// log sum exp over the span (at least one term must be finite; -inf terms add nothing).
double log_sum_exp(std::span<const double> values) noexcept {
  double m = kNegInf;
  for (const double v : values) m = std::max(m, v);
  double sum = 0.0;
  for (const double v : values) sum += std::exp(v - m);
  return m + std::log(sum);
}

double safe_log(double x) noexcept { return x > 0.0 ? std::log(x) : kNegInf; }

// splitmix64 (Steele, Lea, Flood 2014): a fixed, portable generator, unlike std:: distributions.
uint64_t splitmix64(uint64_t& state) noexcept {
  uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Uniform in [0, bound) without modulo bias (rejection of the short last interval).
uint64_t uniform_below(uint64_t& state, uint64_t bound) noexcept {
  const uint64_t limit =
      std::numeric_limits<uint64_t>::max() - std::numeric_limits<uint64_t>::max() % bound;
  uint64_t r = splitmix64(state);
  while (r >= limit) r = splitmix64(state);
  return r % bound;
}

}  // namespace

Voter::Voter(const VotingModel& model, std::span<const PlacePosition> places,
             std::span<const uint32_t> keypoints_per_place, const VoterConfig& config)
    : model_(model), config_(config) {
  try {
    model_.validate();
  } catch (const VotingModelError& e) {
    throw VoterError(std::string("voting model: ") + e.what());
  }
  const std::size_t n = places.size();
  const std::size_t bins = model_.bins.size();
  if (n == 0) throw VoterError("Voter: the map has no places");
  if (keypoints_per_place.size() != n) {
    throw VoterError("Voter: " + std::to_string(keypoints_per_place.size()) +
                     " keypoint counts for " + std::to_string(n) + " places");
  }
  if (!(config_.xi > 0.0 && config_.xi < 1.0))
    throw VoterError("VoterConfig.xi: must be in (0, 1)");
  if (!(config_.max_vote_weight >= 1.0) || !std::isfinite(config_.max_vote_weight)) {
    throw VoterError("VoterConfig.max_vote_weight: must be finite and >= 1");
  }
  if (n > 0xFFFFFFFFULL || n * n * bins > config_.max_table_bytes / sizeof(double)) {
    throw VoterError("Voter: " + std::to_string(n) + " places x " + std::to_string(bins) +
                     " bins need a " + std::to_string(n * n * bins * sizeof(double) >> 20) +
                     " MiB likelihood table, above VoterConfig.max_table_bytes; use fewer places");
  }
  for (const PlacePosition& p : places) {
    if (!p.allFinite()) throw VoterError("Voter: a place position is not finite");
  }

  // Eq. 6 per (bin, voted place) over all places, in log space so that lambda = 1 and far places
  // stay finite; each row normalised to sum 1 (Sec. IV-E).
  table_.resize(bins * n * n);
  for (std::size_t b = 0; b < bins; ++b) {
    const VotingBin& bin = model_.bins[b];
    const double log_hn0 =
        safe_log(bin.lambda) +
        std::log(std::numbers::sqrt2 / (bin.sigma_m * std::sqrt(std::numbers::pi)));
    const double log_uniform = safe_log(1.0 - bin.lambda) - std::log(model_.d_max_m);
    for (std::size_t v = 0; v < n; ++v) {
      const std::span<double> row(table_.data() + (b * n + v) * n, n);
      for (std::size_t i = 0; i < n; ++i) {
        const double d = (places[v] - places[i]).norm();
        row[i] = log_add(log_hn0 - d * d / (2.0 * bin.sigma_m * bin.sigma_m), log_uniform);
      }
      const double lse = log_sum_exp(row);
      for (double& x : row) x -= lse;
    }
  }

  weight_.assign(n, 1.0);
  if (config_.normalize_density) {
    double total = 0.0;
    for (const uint32_t k : keypoints_per_place) total += k;
    const double mean = total / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double w =
          keypoints_per_place[i] > 0 ? mean / keypoints_per_place[i] : config_.max_vote_weight;
      weight_[i] = std::clamp(w, 1.0 / config_.max_vote_weight, config_.max_vote_weight);
    }
  }
  log_post_.resize(n);
  score_.resize(n);
  votes_.resize(n);
  rejected_.resize(n);
  reset();
}

void Voter::reset() noexcept {
  const double uniform = -std::log(static_cast<double>(log_post_.size()));
  std::fill(log_post_.begin(), log_post_.end(), uniform);
  std::fill(score_.begin(), score_.end(), 0.0);
  std::fill(votes_.begin(), votes_.end(), 0u);
  std::fill(rejected_.begin(), rejected_.end(), uint8_t{0});
  max_probability_ = 1.0 / static_cast<double>(log_post_.size());
  best_place_ = 0;
  votes_used_ = votes_rejected_ = places_rejected_ = 0;
}

void Voter::add_votes(std::span<const Vote> votes) noexcept {
  const std::size_t n = log_post_.size();
  bool changed = false;
  for (const Vote& vote : votes) {
    const int bin = model_.bin_of(vote.tau);
    if (bin < 0 || vote.place >= n) {
      ++votes_rejected_;
      continue;
    }
    // Eq. 5: log P(kappa = rho_i) += alpha_v log P(rho_i | v).
    const double* row = table_.data() + (static_cast<std::size_t>(bin) * n + vote.place) * n;
    const double w = weight_[vote.place];
    for (std::size_t i = 0; i < n; ++i) log_post_[i] += w * row[i];  // rejected: -inf stays
    if (rejected_[vote.place] == 0) {
      score_[vote.place] += w * model_.bins[static_cast<std::size_t>(bin)].lambda;
    }
    ++votes_[vote.place];
    ++votes_used_;
    changed = true;
  }
  if (changed) normalize();  // eta of eq. 5, once per batch
}

void Voter::reject(std::size_t place) noexcept {
  if (place >= log_post_.size() || rejected_[place] != 0) return;
  rejected_[place] = 1;
  ++places_rejected_;
  log_post_[place] = kNegInf;
  score_[place] = 0.0;
  normalize();
}

void Voter::normalize() noexcept {
  if (places_rejected_ == log_post_.size()) {  // nothing left to normalise over
    max_probability_ = 0.0;
    best_place_ = 0;
    return;
  }
  const double lse = log_sum_exp(log_post_);  // finite: some place is not rejected
  double best = kNegInf;
  for (std::size_t i = 0; i < log_post_.size(); ++i) {
    log_post_[i] -= lse;
    if (log_post_[i] > best) best = log_post_[i], best_place_ = static_cast<uint32_t>(i);
  }
  max_probability_ = std::exp(best);
}

double Voter::probability(std::size_t place) const noexcept {
  return place < log_post_.size() ? std::exp(log_post_[place]) : 0.0;
}

std::span<const double> Voter::log_likelihood(std::size_t bin, std::size_t voted) const noexcept {
  const std::size_t n = log_post_.size();
  if (bin >= model_.bins.size() || voted >= n) return {};
  return {table_.data() + (bin * n + voted) * n, n};
}

void Voter::fill(std::vector<Candidate>& out) const {
  out.resize(log_post_.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = Candidate{static_cast<uint32_t>(i), std::exp(log_post_[i]), score_[i], votes_[i]};
  }
}

void Voter::candidates(std::size_t k, std::vector<Candidate>& out) const {
  fill(out);
  k = std::min(k, out.size());
  std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(k), out.end(),
                    [this](const Candidate& a, const Candidate& b) {
                      // Compare log posteriors: exp() may underflow distinct values to 0.
                      const double la = log_post_[a.place], lb = log_post_[b.place];
                      return la != lb ? la > lb : a.place < b.place;
                    });
  out.resize(k);
}

void Voter::candidates_by_score(std::size_t k, std::vector<Candidate>& out) const {
  fill(out);
  k = std::min(k, out.size());
  std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(k), out.end(),
                    [this](const Candidate& a, const Candidate& b) {
                      if (a.score != b.score) return a.score > b.score;
                      const double la = log_post_[a.place], lb = log_post_[b.place];
                      return la != lb ? la > lb : a.place < b.place;
                    });
  out.resize(k);
}

void random_batch_order(std::size_t keypoints, uint64_t seed, std::vector<uint32_t>& order) {
  order.resize(keypoints);
  for (std::size_t i = 0; i < keypoints; ++i) order[i] = static_cast<uint32_t>(i);
  uint64_t state = seed;
  for (std::size_t i = keypoints; i > 1; --i) {
    const std::size_t j = uniform_below(state, i);
    std::swap(order[i - 1], order[j]);
  }
}

std::size_t make_votes(std::span<const Match2> matches, std::span<const uint32_t> place_of_row,
                       std::span<Vote> out) noexcept {
  std::size_t written = 0;
  for (const Match2& m : matches) {
    if (written == out.size()) break;
    if (!m.valid() || m.best >= place_of_row.size()) continue;
    out[written++] = Vote{place_of_row[m.best], m.tau()};
  }
  return written;
}

}  // namespace ishot::localizer
