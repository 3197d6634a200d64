#include "calib/intensity_calibration.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

namespace ishot::calib {

namespace {

constexpr int kLevels = kDiffuseRawMax + 1;  // true values and raw values 0..100
constexpr int64_t kGridHalf = int64_t{1} << 20;
constexpr std::size_t kMinTail = std::size_t{1} << 20;

using Column = std::array<float, kLevels>;

// Discretised Gaussian over raw 0..100 centred on t, the mass beyond the ends folded onto 0 and
// 100 as the sensor clamps: P_init(raw | t) of Levinson & Thrun's identity start.
std::array<Column, kLevels> identity_kernel(double sd) {
  std::array<Column, kLevels> k{};  // k[t][raw]
  for (int t = 0; t < kLevels; ++t) {
    const auto cdf = [&](double x) { return 0.5 * std::erfc(-(x - t) / (sd * std::sqrt(2.0))); };
    for (int a = 0; a < kLevels; ++a) {
      const double lo = a == 0 ? 0.0 : cdf(a - 0.5);
      const double hi = a == kDiffuseRawMax ? 1.0 : cdf(a + 0.5);
      k[t][a] = static_cast<float>(std::max(hi - lo, 1e-12));
    }
  }
  return k;
}

// Pool-adjacent-violators: the non-decreasing sequence closest to y in weighted least squares.
void make_monotone(std::vector<double>& y, const std::vector<double>& w) {
  struct Block {
    double sum_wy, sum_w;
    std::size_t n;
  };
  std::vector<Block> blocks;
  for (std::size_t i = 0; i < y.size(); ++i) {
    blocks.push_back({w[i] * y[i], w[i], 1});
    while (blocks.size() > 1) {
      const Block& b = blocks.back();
      const Block& a = blocks[blocks.size() - 2];
      if (a.sum_wy / a.sum_w <= b.sum_wy / b.sum_w) break;
      const Block merged{a.sum_wy + b.sum_wy, a.sum_w + b.sum_w, a.n + b.n};
      blocks.pop_back();
      blocks.back() = merged;
    }
  }
  std::size_t i = 0;
  for (const Block& b : blocks) {
    for (std::size_t k = 0; k < b.n; ++k) y[i++] = b.sum_wy / b.sum_w;
  }
}

}  // namespace

IntensityCalibrator::IntensityCalibrator(IntensityCalibrationConfig config) : config_(config) {
  const auto bad = [](const std::string& what) {
    throw std::invalid_argument("IntensityCalibrationConfig: " + what);
  };
  if (!(config_.cell_size_m > 0.0)) bad("cell_size_m must be > 0");
  if (!(config_.intensity_max_range_m > config_.intensity_min_range_m)) {
    bad("intensity_max_range_m must exceed intensity_min_range_m");
  }
  if (config_.max_cells == 0 || config_.max_cells > std::numeric_limits<uint32_t>::max()) {
    bad("max_cells must be 1..2^32-1");
  }
  if (config_.max_entries == 0) bad("max_entries must be > 0");
  if (config_.min_beams_per_cell < 1) bad("min_beams_per_cell must be >= 1");
  if (config_.max_iterations < 1) bad("max_iterations must be >= 1");
  if (!(config_.init_noise_sd_raw > 0.0)) bad("init_noise_sd_raw must be > 0");
  if (!(config_.response_prior_weight > 0.0)) bad("response_prior_weight must be > 0");
}

void IntensityCalibrator::add(const IntensityObservation& obs) {
  if (obs.ring >= kCalibrationBeams) {
    ++counters_.rejected_ring;
    return;
  }
  ++counters_.observations_added;
  if (!std::isfinite(obs.x_m) || !std::isfinite(obs.y_m) || !std::isfinite(obs.z_m) ||
      !std::isfinite(obs.range_m)) {
    ++counters_.non_finite;
    return;
  }
  if (obs.range_m > config_.intensity_max_range_m || obs.range_m < config_.intensity_min_range_m) {
    ++counters_.rejected_range;
    return;
  }
  if (obs.raw > kDiffuseRawMax) {
    ++counters_.retro_reflective;
    return;
  }
  uint64_t key = 0;
  for (const double v : {obs.x_m, obs.y_m, obs.z_m}) {
    const double index = std::floor(v / config_.cell_size_m);
    if (index < static_cast<double>(-kGridHalf) || index >= static_cast<double>(kGridHalf)) {
      ++counters_.outside_grid;
      return;
    }
    key = (key << 21) | static_cast<uint64_t>(static_cast<int64_t>(index) + kGridHalf);
  }
  uint32_t cell = 0;
  if (const auto it = cell_ids_.find(key); it != cell_ids_.end()) {
    cell = it->second;
  } else if (cell_ids_.size() >= config_.max_cells) {
    ++counters_.dropped_cell_limit;
    return;
  } else {
    cell = static_cast<uint32_t>(cell_ids_.size());
    cell_ids_.emplace(key, cell);
  }
  const Entry entry{cell, obs.ring, obs.raw, 0, 1};
  if (entries_.size() >= config_.max_entries) {
    compact();
    if (entries_.size() >= config_.max_entries) {
      // Full: only entries that already exist can still count.
      const auto less = [](const Entry& a, const Entry& b) {
        return std::tie(a.cell, a.beam, a.raw) < std::tie(b.cell, b.beam, b.raw);
      };
      const auto it = std::lower_bound(entries_.begin(), entries_.end(), entry, less);
      if (it != entries_.end() && !less(entry, *it)) {
        ++it->count;
        ++counters_.accepted;
      } else {
        ++counters_.dropped_entry_limit;
      }
      return;
    }
  }
  if (entries_.size() == entries_.capacity()) {
    // Grow by doubling but never past the bound, so memory stays what the config says.
    entries_.reserve(
        std::min(config_.max_entries, std::max<std::size_t>(1024, 2 * entries_.size())));
  }
  entries_.push_back(entry);
  ++counters_.accepted;
  if (entries_.size() - compacted_size_ >= std::max(compacted_size_, kMinTail)) compact();
}

void IntensityCalibrator::compact() {
  if (compacted_size_ == entries_.size()) return;
  const auto less = [](const Entry& a, const Entry& b) {
    return std::tie(a.cell, a.beam, a.raw) < std::tie(b.cell, b.beam, b.raw);
  };
  const auto mid = entries_.begin() + static_cast<std::ptrdiff_t>(compacted_size_);
  std::sort(mid, entries_.end(), less);
  std::inplace_merge(entries_.begin(), mid, entries_.end(), less);
  std::size_t out = 0;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    if (out > 0 && !less(entries_[out - 1], entries_[i])) {
      entries_[out - 1].count += entries_[i].count;
    } else {
      entries_[out++] = entries_[i];
    }
  }
  entries_.resize(out);
  compacted_size_ = out;
}

IntensityCalibrationResult IntensityCalibrator::solve() {
  compact();
  const IntensityCalibrationConfig& c = config_;
  IntensityCalibrationResult result;
  result.observed.assign(kCalibrationBeams, {});
  auto& warnings = result.warnings;
  if (counters_.dropped_cell_limit > 0) {
    warnings.push_back("cell limit max_cells = " + std::to_string(c.max_cells) +
                       " reached: " + std::to_string(counters_.dropped_cell_limit) +
                       " observations of new cells dropped");
  }
  if (counters_.dropped_entry_limit > 0) {
    warnings.push_back("entry limit max_entries = " + std::to_string(c.max_entries) + " reached: " +
                       std::to_string(counters_.dropped_entry_limit) + " observations dropped");
  }

  // Cell spans over the sorted entries.
  std::vector<std::size_t> starts;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    if (i == 0 || entries_[i].cell != entries_[i - 1].cell) starts.push_back(i);
  }
  starts.push_back(entries_.size());
  const std::size_t n_cells = starts.size() - 1;

  // A cell counts when at least min_beams_per_cell of the `allowed` beams saw it.
  const auto usable_cells = [&](const std::array<bool, kCalibrationBeams>& allowed) {
    std::vector<uint32_t> usable;
    for (std::size_t k = 0; k < n_cells; ++k) {
      uint32_t beams_seen = 0;
      for (std::size_t i = starts[k]; i < starts[k + 1]; ++i) {
        if (allowed[entries_[i].beam]) beams_seen |= 1u << entries_[i].beam;
      }
      if (std::popcount(beams_seen) >= c.min_beams_per_cell)
        usable.push_back(static_cast<uint32_t>(k));
    }
    return usable;
  };
  std::array<bool, kCalibrationBeams> strong{};
  strong.fill(true);
  std::vector<uint32_t> cells = usable_cells(strong);
  std::array<uint64_t, kCalibrationBeams> beam_obs{};
  for (const uint32_t k : cells) {
    for (std::size_t i = starts[k]; i < starts[k + 1]; ++i) {
      const Entry& e = entries_[i];
      beam_obs[e.beam] += e.count;
      result.observed[e.beam][e.raw] += e.count;
    }
  }
  int n_strong = 0;
  for (int b = 0; b < kCalibrationBeams; ++b) {
    strong[b] = beam_obs[b] >= c.min_beam_observations;
    n_strong += strong[b] ? 1 : 0;
  }
  cells = usable_cells(strong);
  result.cells_used = cells.size();
  for (const uint32_t k : cells) {
    for (std::size_t i = starts[k]; i < starts[k + 1]; ++i) {
      const Entry& e = entries_[i];
      if (strong[e.beam]) result.beams[e.beam].observations += e.count;
    }
  }

  // EM over the strong beams. logp[b][a][t] = log P(raw a | beam b, true t) (t contiguous).
  const auto kernel = identity_kernel(c.init_noise_sd_raw);
  std::vector<float> logp(static_cast<std::size_t>(kCalibrationBeams) * kLevels * kLevels);
  const auto at = [](int b, int a, int t) {
    return (static_cast<std::size_t>(b) * kLevels + static_cast<std::size_t>(a)) * kLevels +
           static_cast<std::size_t>(t);
  };
  for (int b = 0; b < kCalibrationBeams; ++b) {
    for (int a = 0; a < kLevels; ++a) {
      for (int t = 0; t < kLevels; ++t) logp[at(b, a, t)] = std::log(kernel[t][a]);
    }
  }
  std::array<double, kLevels> log_prior{};
  log_prior.fill(-std::log(static_cast<double>(kLevels)));
  std::vector<double> counts(logp.size());
  std::array<double, kLevels> prior_acc{};
  std::array<std::array<int, kLevels>, kCalibrationBeams> label{};  // argmax t per beam, raw
  std::array<std::array<double, kLevels>, kCalibrationBeams> posterior_mean{};  // E[t | b, raw]
  uint64_t total_obs = 0;
  for (int b = 0; b < kCalibrationBeams; ++b) total_obs += result.beams[b].observations;
  double previous_ll = -std::numeric_limits<double>::infinity();
  std::array<double, kLevels> lp{};

  const auto compute_labels = [&](const std::array<double, kLevels>& log_pi) {
    int max_change = 0;
    for (int b = 0; b < kCalibrationBeams; ++b) {
      for (int a = 0; a < kLevels; ++a) {
        int best = 0;
        double best_v = -std::numeric_limits<double>::infinity();
        for (int t = 0; t < kLevels; ++t) {
          const double v = logp[at(b, a, t)] + log_pi[t];
          if (v > best_v) best_v = v, best = t;  // ties: the lowest t
        }
        max_change = std::max(max_change, std::abs(best - label[b][a]));
        label[b][a] = best;
      }
    }
    return max_change;
  };
  compute_labels(log_prior);

  if (n_strong == 0 || cells.empty()) {
    warnings.push_back("nothing to calibrate: no cell was seen by " +
                       std::to_string(c.min_beams_per_cell) + " beams with at least " +
                       std::to_string(c.min_beam_observations) + " usable observations each");
  } else {
    for (int iter = 1; iter <= c.max_iterations; ++iter) {
      // (E) Each cell's posterior over t given the beams' responses, Levinson & Thrun's step
      // "cells from beams"; accumulate the expected counts for (M) in the same pass.
      std::fill(counts.begin(), counts.end(), 0.0);
      prior_acc.fill(0.0);
      double ll = 0.0;
      for (const uint32_t k : cells) {
        lp = log_prior;
        for (std::size_t i = starts[k]; i < starts[k + 1]; ++i) {
          const Entry& e = entries_[i];
          if (!strong[e.beam]) continue;
          const float* row = &logp[at(e.beam, e.raw, 0)];
          const double n = e.count;
          for (int t = 0; t < kLevels; ++t) lp[t] += n * row[t];
        }
        const double m = *std::max_element(lp.begin(), lp.end());
        double s = 0.0;
        for (int t = 0; t < kLevels; ++t) s += (lp[t] = std::exp(lp[t] - m));
        ll += m + std::log(s);
        for (int t = 0; t < kLevels; ++t) {
          lp[t] /= s;
          prior_acc[t] += lp[t];
        }
        for (std::size_t i = starts[k]; i < starts[k + 1]; ++i) {
          const Entry& e = entries_[i];
          if (!strong[e.beam]) continue;
          double* row = &counts[at(e.beam, e.raw, 0)];
          for (int t = 0; t < kLevels; ++t) row[t] += e.count * lp[t];
        }
      }
      // (M) Each beam's response from the cells' posteriors ("beams from cells"), with the
      // identity kernel as a weak prior so that a true value a beam never saw keeps a sane
      // column; the prior over true values from the cells.
      for (int b = 0; b < kCalibrationBeams; ++b) {
        if (!strong[b]) continue;
        for (int t = 0; t < kLevels; ++t) {
          double sum = 0.0;
          for (int a = 0; a < kLevels; ++a) {
            sum += counts[at(b, a, t)] + c.response_prior_weight * kernel[t][a];
          }
          for (int a = 0; a < kLevels; ++a) {
            logp[at(b, a, t)] = static_cast<float>(
                std::log((counts[at(b, a, t)] + c.response_prior_weight * kernel[t][a]) / sum));
          }
        }
      }
      const double n_cells_used = static_cast<double>(cells.size());
      for (int t = 0; t < kLevels; ++t) {
        log_prior[t] = std::log((prior_acc[t] + 0.01) / (n_cells_used + 0.01 * kLevels));
      }
      const double ll_per_obs = ll / static_cast<double>(total_obs);
      result.loglik_per_obs.push_back(ll_per_obs);
      result.iterations = iter;
      // Table movement on the t scale (0..100) over the raw values the beams observed.
      double lut_change = compute_labels(log_prior);
      if (c.table_estimate == TableEstimate::kPosteriorMean) {
        lut_change = 0.0;
        for (int b = 0; b < kCalibrationBeams; ++b) {
          if (!strong[b]) continue;
          for (int a = 0; a < kLevels; ++a) {
            if (result.observed[b][a] < c.min_raw_count) continue;
            double n = 0.0, sum = 0.0;
            for (int t = 0; t < kLevels; ++t) {
              n += counts[at(b, a, t)];
              sum += t * counts[at(b, a, t)];
            }
            const double mean = n > 0.0 ? sum / n : 0.0;
            lut_change = std::max(lut_change, std::abs(mean - posterior_mean[b][a]));
            posterior_mean[b][a] = mean;
          }
        }
      }
      // Stopping rule: the log-likelihood (non-decreasing under EM) gains less than the
      // tolerance per observation, or no table entry moved by more than lut_tolerance.
      const bool ll_flat = ll_per_obs - previous_ll < c.loglik_tolerance_per_obs;
      const bool lut_flat = iter >= 3 && lut_change / 100.0 <= c.lut_tolerance;
      previous_ll = ll_per_obs;
      if (ll_flat || lut_flat) {
        result.converged = true;
        break;
      }
    }
    if (!result.converged) {
      warnings.push_back("EM did not converge within max_iterations = " +
                         std::to_string(c.max_iterations) + " (tables are the last iterate)");
    }
  }

  // The label each (beam, raw) gets, on the 0..100 scale of t.
  std::array<std::array<double, kLevels>, kCalibrationBeams> table_label{};
  for (int b = 0; b < kCalibrationBeams; ++b) {
    for (int a = 0; a < kLevels; ++a) table_label[b][a] = label[b][a];
  }
  if (c.table_estimate == TableEstimate::kPosteriorMean && !cells.empty() && n_strong > 0) {
    // counts[b][a][t] holds the last E-step's expected number of (beam b, raw a) observations on
    // cells of true value t: their mean is E[t | b, a].
    for (int b = 0; b < kCalibrationBeams; ++b) {
      if (!strong[b]) continue;
      for (int a = 0; a < kLevels; ++a) {
        double n = 0.0, sum = 0.0;
        for (int t = 0; t < kLevels; ++t) {
          n += counts[at(b, a, t)];
          sum += t * counts[at(b, a, t)];
        }
        if (n > 0.0) table_label[b][a] = sum / n;
      }
    }
  } else if (c.table_prior_smoothing_raw > 0.0) {
    // The table's prior: pi blurred by a Gaussian of table_prior_smoothing_raw, so that the
    // argmax does not snap every raw value onto the few most frequent true values of the site.
    std::array<double, kLevels> smooth{};
    for (int t = 0; t < kLevels; ++t) {
      double s = 0.0, wsum = 0.0;
      for (int u = 0; u < kLevels; ++u) {
        const double z = (u - t) / c.table_prior_smoothing_raw;
        const double w = std::exp(-0.5 * z * z);
        s += w * std::exp(log_prior[u]);
        wsum += w;
      }
      smooth[t] = std::log(s / wsum);
    }
    compute_labels(smooth);
    for (int b = 0; b < kCalibrationBeams; ++b) {
      for (int a = 0; a < kLevels; ++a) table_label[b][a] = label[b][a];
    }
  }

  // Per beam: monotone table on the label scale over the observed raw values, filled between
  // and beyond them.
  std::array<std::array<double, kLevels>, kCalibrationBeams> table{};
  for (int b = 0; b < kCalibrationBeams; ++b) {
    if (!strong[b]) continue;
    std::vector<int> raws;
    std::vector<double> y, w;
    for (int a = 0; a < kLevels; ++a) {
      if (result.observed[b][a] >= c.min_raw_count) {
        raws.push_back(a);
        y.push_back(table_label[b][a]);
        w.push_back(result.observed[b][a]);
      }
    }
    BeamCalibrationReport& report = result.beams[b];
    report.raw_values_observed = static_cast<int>(raws.size());
    if (raws.size() < 2) {
      strong[b] = false;  // cannot form a curve: treat as weak below
      continue;
    }
    make_monotone(y, w);
    const double slope =
        raws.back() > raws.front() ? (y.back() - y.front()) / (raws.back() - raws.front()) : 1.0;
    std::size_t j = 0;
    for (int a = 0; a < kLevels; ++a) {
      double v = 0.0;
      if (a < raws.front()) {
        v = y.front() * a / raws.front();  // towards raw 0 -> true 0
      } else if (a > raws.back()) {
        v = y.back() + slope * (a - raws.back());
      } else {
        while (raws[j + 1 < raws.size() ? j + 1 : j] < a && j + 1 < raws.size()) ++j;
        if (raws[j] == a) {
          v = y[j];
        } else {
          const double f = static_cast<double>(a - raws[j]) / (raws[j + 1] - raws[j]);
          v = y[j] + f * (y[j + 1] - y[j]);
        }
      }
      table[b][a] = std::clamp(v, 0.0, static_cast<double>(kDiffuseRawMax));
    }
    report.raw_values_filled = kLevels - report.raw_values_observed;
  }

  // Scale anchoring (docs/intensity-calibration.md): the factory calibration makes the average
  // beam read raw = true value. The mean forward response over the strong beams,
  // m(t) = mean_b table_b^-1(t) (clamped to 0..100 as the sensor clamps), is the raw value an
  // average beam reports for a surface of label t; the anchored true value is m(t).
  std::array<double, kLevels> anchor{};
  n_strong = 0;
  for (int b = 0; b < kCalibrationBeams; ++b) n_strong += strong[b] ? 1 : 0;
  for (int t = 0; t < kLevels; ++t) {
    double sum = 0.0;
    for (int b = 0; b < kCalibrationBeams; ++b) {
      if (!strong[b]) continue;
      const auto& g = table[b];
      double inv = kDiffuseRawMax;  // never reaches t: saturated
      if (g[0] >= t) {
        inv = 0.0;
      } else {
        for (int a = 1; a < kLevels; ++a) {
          if (g[a] >= t) {
            inv = (a - 1) + (t - g[a - 1]) / (g[a] - g[a - 1]);
            break;
          }
        }
      }
      sum += inv;
    }
    anchor[t] = n_strong > 0 ? sum / n_strong : t;
  }
  const auto anchored = [&](double label_value) {
    const int lo = std::clamp(static_cast<int>(std::floor(label_value)), 0, kLevels - 2);
    const double f = label_value - lo;
    return (anchor[lo] + f * (anchor[lo + 1] - anchor[lo])) / kDiffuseRawMax;
  };

  result.lut.beams.assign(kCalibrationBeams, {});
  for (int b = 0; b < kCalibrationBeams; ++b) {
    if (!strong[b]) continue;
    auto& row = result.lut.beams[b];
    for (int a = 0; a < 256; ++a) {
      // Paper, Sec. III-A: raw 100 and beyond (retro-reflective) -> 1.
      row[a] = a >= kDiffuseRawMax
                   ? 1.0f
                   : static_cast<float>(std::clamp(anchored(table[b][a]), 0.0, 1.0));
    }
  }
  // Weak beams: the mean of the calibrated beams, or the identity when there is none.
  for (int b = 0; b < kCalibrationBeams; ++b) {
    if (strong[b]) continue;
    BeamCalibrationReport& report = result.beams[b];
    auto& row = result.lut.beams[b];
    report.fallback = n_strong > 0 ? BeamFallback::kMeanOfOtherBeams : BeamFallback::kIdentity;
    for (int a = 0; a < 256; ++a) {
      double v = std::min(1.0, a / static_cast<double>(kDiffuseRawMax));
      if (n_strong > 0) {
        double sum = 0.0;
        for (int o = 0; o < kCalibrationBeams; ++o) {
          if (strong[o]) sum += result.lut.beams[o][a];
        }
        v = sum / n_strong;
      }
      row[a] = static_cast<float>(v);
    }
    report.raw_values_filled = kLevels;
    warnings.push_back(
        "beam (ring) " + std::to_string(b) + ": only " + std::to_string(beam_obs[b]) +
        " usable observations (< " + std::to_string(c.min_beam_observations) + "); its table is " +
        (n_strong > 0 ? "the mean of the calibrated beams" : "the identity") + ", not learned");
  }
  return result;
}

std::size_t apply_intensity_lut(const IntensityLut& lut, std::span<const uint8_t> ring,
                                std::span<const uint8_t> raw,
                                std::span<float> calibrated) noexcept {
  const std::size_t n = std::min({ring.size(), raw.size(), calibrated.size()});
  std::size_t bad_rings = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (ring[i] < lut.beams.size()) {
      calibrated[i] = lut.beams[ring[i]][raw[i]];
    } else {
      calibrated[i] = 0.0f;
      ++bad_rings;
    }
  }
  return bad_rings;
}

}  // namespace ishot::calib
