#pragma once
// The voting-precision model of the paper's Sec. IV-D (eq. 6, Fig. 4): per tau range (NNDR,
// eq. 4), the distance d between the voted place and the true position is a mixture
//   p(d) = lambda * HN(d; sigma) + (1 - lambda) * U(0, d_max),  HN = sqrt(2/pi)/sigma e^(-d^2/2s^2)
// and lambda, sigma are fitted by least squares on the CDF
//   F(d) = lambda * erf(d / (sigma sqrt 2)) + (1 - lambda) * min(d / d_max, 1)
// against the empirical CDF of training votes on a regular distance grid, as the paper does
// (Fig. 4 lower: every 5 m). Units: metres.
// Fit: for a fixed sigma the best lambda is linear least squares (closed form, clamped); sigma is
// a log-spaced grid then golden-section refinement: deterministic, no random start.
// Setup-time code: allocates; throws VotingModelError with the field and the reason.
#include <array>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace ishot::localizer {

class VotingModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Upper tau edges of the paper's bins <0.5, 0.5-0.707, 0.707-0.866, 0.866-0.922, 0.922-0.975,
// 0.975-1 (the squares are 0.25, 0.5, 0.75, 0.85, 0.95: Lowe's ratio test on squared distances).
inline constexpr std::array<double, 6> kPaperTauEdges = {0.5, 0.707, 0.866, 0.922, 0.975, 1.0};

struct VotingBin {
  double tau_max = 1.0;        // the bin holds tau in [previous tau_max, tau_max); last: to 1
  double lambda = 0.5;         // weight of the half-normal, [0, 1]
  double sigma_m = 10.0;       // half-normal scale, m, > 0
  uint64_t votes = 0;          // training votes fitted (information only)
  double cdf_rms_error = 0.0;  // RMS of F - F_empirical at the fitted points (information only)
};

struct VotingModel {
  std::string descriptor = "ishot";  // the votes' descriptor, [a-z0-9_-]{1,32} (information)
  double d_max_m = 400.0;            // support of the uniform part, m
  std::vector<VotingBin> bins;       // tau_max strictly increasing, the last == 1

  // Bin index of tau; tau >= 1 goes to the last bin; -1 for NaN or tau < 0.
  [[nodiscard]] int bin_of(double tau) const noexcept;
  [[nodiscard]] double pdf(std::size_t bin, double d_m) const noexcept;  // eq. 6
  [[nodiscard]] double cdf(std::size_t bin, double d_m) const noexcept;
  // Throws VotingModelError naming the bad field ("bins[2].sigma_m: ...").
  void validate() const;
};

[[nodiscard]] double mixture_cdf(double lambda, double sigma_m, double d_max_m,
                                 double d_m) noexcept;

struct FitConfig {
  std::vector<double> tau_edges{kPaperTauEdges.begin(), kPaperTauEdges.end()};
  double d_max_m = 0.0;        // uniform support; <= 0: the largest training distance
  int min_votes_per_bin = 10;  // fewer: the bin gets lambda 0 (all votes treated as random)
  double cdf_step_m = 1.0;     // empirical CDF evaluated every this many m, 0..d_max (paper: 5)
  double sigma_min_m = 0.1, sigma_max_m = 200.0;  // search range of sigma
  double lambda_max = 0.999;  // keeps a random-vote floor: one vote never rules a place out
};

// Least-squares fit of lambda, sigma to CDF points (d_m[k], F[k]); F need not be normalised.
struct MixtureFit {
  double lambda = 0.0, sigma_m = 1.0, cdf_rms_error = 0.0;
};
[[nodiscard]] MixtureFit fit_mixture_cdf(std::span<const double> d_m, std::span<const double> cdf,
                                         double d_max_m, const FitConfig& config);

// One training vote: tau of the match, centre of the voted place, true position of the scan.
struct TrainingVote {
  double tau = 1.0;
  Eigen::Vector3d voted_place_m = Eigen::Vector3d::Zero();  // world frame
  Eigen::Vector3d truth_m = Eigen::Vector3d::Zero();        // world frame
};

// Distances ||voted - truth|| of the votes in each bin of `tau_edges` (votes with NaN or negative
// tau are skipped). Throws VotingModelError for bad edges.
[[nodiscard]] std::vector<std::vector<double>> bin_distances(std::span<const TrainingVote> votes,
                                                             std::span<const double> tau_edges);
// Bins the votes, fits each bin on its empirical CDF, validates the result.
[[nodiscard]] VotingModel fit_voting_model(std::span<const TrainingVote> votes,
                                           const FitConfig& config);
// The same from distances already binned (bins.size() == config.tau_edges.size()).
[[nodiscard]] VotingModel fit_voting_model(const std::vector<std::vector<double>>& distances_m,
                                           const FitConfig& config);

}  // namespace ishot::localizer
