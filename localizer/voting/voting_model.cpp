#include "localizer/voting/voting_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace ishot::localizer {

namespace {

using E = VotingModelError;

void check_edges(std::span<const double> edges, const std::string& what) {
  if (edges.empty()) throw E(what + ": needs at least one bin");
  double previous = 0.0;
  for (std::size_t k = 0; k < edges.size(); ++k) {
    const std::string where = what + "[" + std::to_string(k) + "]";
    if (!(edges[k] > previous) || !(edges[k] <= 1.0)) {
      throw E(where + ": tau edges must increase strictly within (0, 1], got " +
              std::to_string(edges[k]));
    }
    previous = edges[k];
  }
  if (edges.back() != 1.0) throw E(what + ": the last tau edge must be 1");
}

// F(d) = lambda * a(d) + b(d): the CDF is linear in lambda for a fixed sigma.
double erf_term(double sigma_m, double d_m) noexcept {
  return std::erf(d_m / (sigma_m * std::numbers::sqrt2));
}
double uniform_term(double d_max_m, double d_m) noexcept {
  return std::clamp(d_m / d_max_m, 0.0, 1.0);
}

struct Evaluated {
  double lambda = 0.0, cost = 0.0;
};

// The least-squares lambda for one sigma (closed form, clamped to [0, lambda_max]) and its cost.
Evaluated evaluate(std::span<const double> d_m, std::span<const double> cdf, double d_max_m,
                   double sigma_m, double lambda_max) noexcept {
  double aa = 0.0, ar = 0.0;
  for (std::size_t k = 0; k < d_m.size(); ++k) {
    const double b = uniform_term(d_max_m, d_m[k]);
    const double a = erf_term(sigma_m, d_m[k]) - b;
    aa += a * a;
    ar += a * (cdf[k] - b);
  }
  Evaluated out;
  out.lambda = aa > 0.0 ? std::clamp(ar / aa, 0.0, lambda_max) : 0.0;
  for (std::size_t k = 0; k < d_m.size(); ++k) {
    const double r = mixture_cdf(out.lambda, sigma_m, d_max_m, d_m[k]) - cdf[k];
    out.cost += r * r;
  }
  return out;
}

// Empirical CDF F(x) = #(d < x) / n on the regular grid x = 0, step, 2 step, .. d_max, as the
// paper's Fig. 4 evaluates it (every 5 m). A grid rather than the sample quantiles, so that the
// long flat tail, whose level is what fixes lambda, weighs in even when few votes lie there.
void empirical_cdf(std::vector<double> sorted, double step_m, double d_max_m,
                   std::vector<double>& x, std::vector<double>& y) {
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(sorted.size());
  x.clear();
  y.clear();
  const auto steps = static_cast<std::size_t>(std::ceil(d_max_m / step_m - 1e-9));
  for (std::size_t k = 0; k <= steps; ++k) {
    const double at = std::min(static_cast<double>(k) * step_m, d_max_m);
    x.push_back(at);
    y.push_back(
        static_cast<double>(std::lower_bound(sorted.begin(), sorted.end(), at) - sorted.begin()) /
        n);
  }
}

}  // namespace

double mixture_cdf(double lambda, double sigma_m, double d_max_m, double d_m) noexcept {
  if (d_m <= 0.0) return 0.0;
  return lambda * erf_term(sigma_m, d_m) + (1.0 - lambda) * uniform_term(d_max_m, d_m);
}

int VotingModel::bin_of(double tau) const noexcept {
  if (!(tau >= 0.0)) return -1;
  for (std::size_t k = 0; k + 1 < bins.size(); ++k) {
    if (tau < bins[k].tau_max) return static_cast<int>(k);
  }
  return bins.empty() ? -1 : static_cast<int>(bins.size() - 1);
}

double VotingModel::pdf(std::size_t bin, double d_m) const noexcept {
  if (d_m < 0.0) return 0.0;
  const VotingBin& b = bins[bin];
  const double half_normal = std::numbers::sqrt2 / (b.sigma_m * std::sqrt(std::numbers::pi)) *
                             std::exp(-d_m * d_m / (2.0 * b.sigma_m * b.sigma_m));
  const double uniform = d_m <= d_max_m ? 1.0 / d_max_m : 0.0;
  return b.lambda * half_normal + (1.0 - b.lambda) * uniform;
}

double VotingModel::cdf(std::size_t bin, double d_m) const noexcept {
  return mixture_cdf(bins[bin].lambda, bins[bin].sigma_m, d_max_m, d_m);
}

void VotingModel::validate() const {
  const bool name_ok =
      !descriptor.empty() && descriptor.size() <= 32 &&
      std::all_of(descriptor.begin(), descriptor.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
      });
  if (!name_ok) throw E("descriptor: 1..32 characters of [a-z0-9_-], got '" + descriptor + "'");
  if (!(std::isfinite(d_max_m) && d_max_m > 0.0)) {
    throw E("d_max_m: must be a finite distance > 0, got " + std::to_string(d_max_m));
  }
  if (bins.empty() || bins.size() > 64) throw E("bins: needs 1..64 bins");
  std::vector<double> edges;
  for (const VotingBin& b : bins) edges.push_back(b.tau_max);
  check_edges(edges, "bins.tau_max");
  for (std::size_t k = 0; k < bins.size(); ++k) {
    const std::string where = "bins[" + std::to_string(k) + "].";
    const VotingBin& b = bins[k];
    if (!(b.lambda >= 0.0 && b.lambda <= 1.0)) {
      throw E(where + "lambda: must be within [0, 1], got " + std::to_string(b.lambda));
    }
    if (!(std::isfinite(b.sigma_m) && b.sigma_m > 0.0 && b.sigma_m <= 1e6)) {
      throw E(where + "sigma_m: must be within (0, 1e6] m, got " + std::to_string(b.sigma_m));
    }
    if (!(std::isfinite(b.cdf_rms_error) && b.cdf_rms_error >= 0.0)) {
      throw E(where + "cdf_rms_error: must be finite and >= 0");
    }
  }
}

MixtureFit fit_mixture_cdf(std::span<const double> d_m, std::span<const double> cdf, double d_max_m,
                           const FitConfig& config) {
  if (d_m.size() != cdf.size()) throw E("fit: distance and CDF point counts differ");
  if (d_m.empty()) throw E("fit: no CDF points");
  if (!(d_max_m > 0.0) || !std::isfinite(d_max_m)) throw E("fit: d_max_m must be > 0");
  if (!(config.sigma_min_m > 0.0 && config.sigma_max_m > config.sigma_min_m)) {
    throw E("fit: need 0 < sigma_min_m < sigma_max_m");
  }
  if (!(config.lambda_max >= 0.0 && config.lambda_max <= 1.0)) {
    throw E("fit: lambda_max must be within [0, 1]");
  }
  // Coarse log-spaced grid over sigma (the cost can have a shallow second valley where the
  // half-normal imitates the uniform part), then golden-section search in the best cell.
  constexpr int kGrid = 200;
  const double log_lo = std::log(config.sigma_min_m), log_hi = std::log(config.sigma_max_m);
  const auto sigma_at = [&](int i) {
    return std::exp(log_lo + (log_hi - log_lo) * static_cast<double>(i) / (kGrid - 1));
  };
  int best_i = 0;
  double best_cost = 0.0;
  for (int i = 0; i < kGrid; ++i) {
    const double cost = evaluate(d_m, cdf, d_max_m, sigma_at(i), config.lambda_max).cost;
    if (i == 0 || cost < best_cost) best_i = i, best_cost = cost;
  }
  double a = std::log(sigma_at(std::max(best_i - 1, 0)));
  double b = std::log(sigma_at(std::min(best_i + 1, kGrid - 1)));
  const double inv_phi = (std::sqrt(5.0) - 1.0) / 2.0;
  double c = b - inv_phi * (b - a), d = a + inv_phi * (b - a);
  double fc = evaluate(d_m, cdf, d_max_m, std::exp(c), config.lambda_max).cost;
  double fd = evaluate(d_m, cdf, d_max_m, std::exp(d), config.lambda_max).cost;
  for (int it = 0; it < 80; ++it) {
    if (fc <= fd) {
      b = d, d = c, fd = fc;
      c = b - inv_phi * (b - a);
      fc = evaluate(d_m, cdf, d_max_m, std::exp(c), config.lambda_max).cost;
    } else {
      a = c, c = d, fc = fd;
      d = a + inv_phi * (b - a);
      fd = evaluate(d_m, cdf, d_max_m, std::exp(d), config.lambda_max).cost;
    }
  }
  double sigma = std::exp(fc <= fd ? c : d);
  Evaluated e = evaluate(d_m, cdf, d_max_m, sigma, config.lambda_max);
  if (best_cost < e.cost) {
    sigma = sigma_at(best_i);
    e = evaluate(d_m, cdf, d_max_m, sigma, config.lambda_max);
  }
  return MixtureFit{e.lambda, sigma, std::sqrt(e.cost / static_cast<double>(d_m.size()))};
}

std::vector<std::vector<double>> bin_distances(std::span<const TrainingVote> votes,
                                               std::span<const double> tau_edges) {
  check_edges(tau_edges, "tau_edges");
  VotingModel binner;
  for (const double edge : tau_edges) binner.bins.push_back(VotingBin{.tau_max = edge});
  std::vector<std::vector<double>> out(tau_edges.size());
  for (const TrainingVote& v : votes) {
    const int bin = binner.bin_of(v.tau);
    if (bin < 0) continue;
    out[static_cast<std::size_t>(bin)].push_back((v.voted_place_m - v.truth_m).norm());
  }
  return out;
}

VotingModel fit_voting_model(std::span<const TrainingVote> votes, const FitConfig& config) {
  return fit_voting_model(bin_distances(votes, config.tau_edges), config);
}

VotingModel fit_voting_model(const std::vector<std::vector<double>>& distances_m,
                             const FitConfig& config) {
  check_edges(config.tau_edges, "tau_edges");
  if (distances_m.size() != config.tau_edges.size()) {
    throw E("fit: " + std::to_string(distances_m.size()) + " distance bins for " +
            std::to_string(config.tau_edges.size()) + " tau edges");
  }
  if (!(config.cdf_step_m > 0.0) || !std::isfinite(config.cdf_step_m)) {
    throw E("fit: cdf_step_m must be > 0");
  }
  VotingModel model;
  model.d_max_m = config.d_max_m;
  if (model.d_max_m <= 0.0) {
    model.d_max_m = 0.0;
    for (const auto& bin : distances_m) {
      for (const double d : bin) model.d_max_m = std::max(model.d_max_m, d);
    }
    if (model.d_max_m <= 0.0) throw E("fit: no training vote with a distance > 0 (d_max_m)");
  }
  std::vector<double> x, y;
  for (std::size_t k = 0; k < distances_m.size(); ++k) {
    VotingBin bin{.tau_max = config.tau_edges[k], .lambda = 0.0, .sigma_m = 10.0};
    bin.votes = distances_m[k].size();
    if (bin.votes >= static_cast<uint64_t>(std::max(config.min_votes_per_bin, 1))) {
      if (model.d_max_m / config.cdf_step_m > 1e6) throw E("fit: cdf_step_m too small for d_max");
      empirical_cdf(distances_m[k], config.cdf_step_m, model.d_max_m, x, y);
      const MixtureFit fit = fit_mixture_cdf(x, y, model.d_max_m, config);
      bin.lambda = fit.lambda;
      bin.sigma_m = fit.sigma_m;
      bin.cdf_rms_error = fit.cdf_rms_error;
    }
    model.bins.push_back(bin);
  }
  model.validate();
  return model;
}

}  // namespace ishot::localizer
