// Levinson & Thrun EM on synthetic observations: known per-beam monotone responses, Gaussian
// noise, cells of known reflectivity spread over many values.
#include "calib/intensity_calibration.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace ishot::calib {
namespace {

struct Beam {
  double offset, gain, gamma, noise_sd;
  [[nodiscard]] double curve(double rho) const {
    return offset + (100.0 - offset) * gain * std::pow(std::clamp(rho, 0.0, 1.0), gamma);
  }
  // The true table, as the simulator writes it: f^-1(raw) clamped to [0, 1]; raw >= 100 -> 1.
  [[nodiscard]] double truth(int raw) const {
    if (raw >= 100) return 1.0;
    const double x = (raw - offset) / ((100.0 - offset) * gain);
    return x <= 0.0 ? 0.0 : std::min(1.0, std::pow(x, 1.0 / gamma));
  }
};

// 16 beams whose forward responses average to the identity: gains and curve exponents in
// mirrored pairs around 1 (the factory calibration the anchoring assumes).
std::array<Beam, kCalibrationBeams> make_beams() {
  std::array<Beam, kCalibrationBeams> beams{};
  for (int b = 0; b < kCalibrationBeams; b += 2) {
    const double d = 0.03 * (b / 2 + 1);                           // 0.03 .. 0.24
    const double lg = std::log(1.25) * ((b / 2) % 4 - 1.5) / 1.5;  // log gamma in +-log 1.25
    beams[b] = {0.0, 1.0 - d, std::exp(lg), 1.0 + 0.25 * (b % 5)};
    beams[b + 1] = {0.0, 1.0 + d * 0.8, std::exp(-lg), 1.0 + 0.25 * ((b + 3) % 5)};
  }
  return beams;
}

struct Synthetic {
  std::vector<IntensityObservation> obs;
  std::vector<double> cell_rho;  // per cell
  std::vector<std::array<int, 3>> cell_index;
};

// Cells on a grid of the default cell size, reflectivity uniform in [0.03, 0.97]; each cell seen by
// `beams_per_cell` random beams, `hits` times each. Beam `starved` (if >= 0) is kept to
// `starved_hits` in total.
Synthetic make_observations(const std::array<Beam, kCalibrationBeams>& beams, int n_cells,
                            int beams_per_cell, int hits, uint32_t seed, int starved = -1,
                            int starved_hits = 0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> rho_dist(0.03, 0.97);
  std::uniform_int_distribution<int> beam_dist(0, kCalibrationBeams - 1);
  const double cell_m = IntensityCalibrationConfig{}.cell_size_m;
  std::uniform_real_distribution<double> jitter(0.05 * cell_m, 0.95 * cell_m);
  std::normal_distribution<double> noise(0.0, 1.0);
  Synthetic s;
  int starved_left = starved_hits;
  for (int k = 0; k < n_cells; ++k) {
    const std::array<int, 3> idx{k % 200, (k / 200) % 200, k / 40000};
    const double rho = rho_dist(rng);
    s.cell_rho.push_back(rho);
    s.cell_index.push_back(idx);
    for (int j = 0; j < beams_per_cell; ++j) {
      int b = beam_dist(rng);
      if (b == starved) {
        if (starved_left <= 0) b = (b + 1) % kCalibrationBeams;
      }
      for (int h = 0; h < hits; ++h) {
        if (b == starved && starved_left-- <= 0) break;
        const double v = beams[b].curve(rho) + beams[b].noise_sd * noise(rng);
        IntensityObservation o;
        o.x_m = idx[0] * cell_m + jitter(rng);
        o.y_m = idx[1] * cell_m + jitter(rng);
        o.z_m = idx[2] * cell_m + jitter(rng);
        o.range_m = 12.0f;
        o.ring = static_cast<uint8_t>(b);
        o.raw = static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 100.0)));
        s.obs.push_back(o);
      }
    }
  }
  return s;
}

// Mean |learned - truth| over the raw values the beam observed, weighted by how often.
double weighted_mae(const IntensityCalibrationResult& r, const std::array<Beam, 16>& beams,
                    int beam) {
  double sum = 0.0, w = 0.0;
  for (int a = 0; a < 256; ++a) {
    const double n = r.observed[beam][a];
    sum += n * std::abs(r.lut.beams[beam][a] - beams[beam].truth(a));
    w += n;
  }
  return w > 0 ? sum / w : 0.0;
}

// Across-beam spread (standard deviation of the per-beam means) of one material's intensity,
// raw (/100) and calibrated, over many noisy hits.
std::pair<double, double> material_spread(const IntensityLut& lut,
                                          const std::array<Beam, 16>& beams, double rho) {
  std::mt19937 rng(99);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> raw_means, cal_means;
  for (int b = 0; b < kCalibrationBeams; ++b) {
    double sr = 0.0, sc = 0.0;
    for (int i = 0; i < 500; ++i) {
      const double v = beams[b].curve(rho) + beams[b].noise_sd * noise(rng);
      const auto raw = static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 100.0)));
      sr += raw / 100.0;
      sc += lut.apply(b, raw);
    }
    raw_means.push_back(sr / 500);
    cal_means.push_back(sc / 500);
  }
  const auto sd = [](const std::vector<double>& v) {
    double m = 0.0, s = 0.0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size()));
  };
  return {sd(raw_means), sd(cal_means)};
}

TEST(IntensityCalibration, RecoversKnownResponses) {
  const auto beams = make_beams();
  const Synthetic s = make_observations(beams, 20000, 4, 3, 1);
  IntensityCalibrator cal;
  cal.add(s.obs);
  EXPECT_EQ(cal.counters().accepted, s.obs.size());
  EXPECT_EQ(cal.cells(), 20000u);
  const IntensityCalibrationResult r = cal.solve();
  ASSERT_EQ(r.lut.beams.size(), 16u);
  EXPECT_TRUE(r.converged);
  EXPECT_GT(r.iterations, 1);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  double total = 0.0;
  for (int b = 0; b < kCalibrationBeams; ++b) {
    const double mae = weighted_mae(r, beams, b);
    EXPECT_LT(mae, 0.03) << "beam " << b;
    EXPECT_EQ(r.beams[b].fallback, BeamFallback::kNone);
    total += mae;
    for (int a = 1; a < 256; ++a) EXPECT_GE(r.lut.beams[b][a], r.lut.beams[b][a - 1]);
    EXPECT_EQ(r.lut.beams[b][100], 1.0f);
    EXPECT_EQ(r.lut.beams[b][255], 1.0f);
  }
  RecordProperty("mae", std::to_string(total / 16));
  std::printf("synthetic: mean MAE over beams %.4f, %d iterations\n", total / 16, r.iterations);
  for (const double rho : {0.2, 0.5, 0.7}) {
    const auto [raw_sd, cal_sd] = material_spread(r.lut, beams, rho);
    std::printf("material rho %.1f: spread raw %.4f calibrated %.4f (%.1fx)\n", rho, raw_sd, cal_sd,
                raw_sd / cal_sd);
    EXPECT_GE(raw_sd / cal_sd, 3.0) << "rho " << rho;
  }
  // The log-likelihood never decreases under EM.
  for (std::size_t i = 1; i < r.loglik_per_obs.size(); ++i) {
    EXPECT_GE(r.loglik_per_obs[i], r.loglik_per_obs[i - 1] - 1e-9);
  }
}

TEST(IntensityCalibration, StoppingRuleTerminatesAndReportsNonConvergence) {
  const auto beams = make_beams();
  const Synthetic s = make_observations(beams, 4000, 4, 3, 2);
  IntensityCalibrationConfig config;
  config.max_iterations = 2;
  config.loglik_tolerance_per_obs = 0.0;  // never flat enough
  config.lut_tolerance = -1.0;
  IntensityCalibrator capped(config);
  capped.add(s.obs);
  const IntensityCalibrationResult r = capped.solve();
  EXPECT_EQ(r.iterations, 2);
  EXPECT_FALSE(r.converged);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.back().find("did not converge"), std::string::npos);

  IntensityCalibrator normal;
  normal.add(s.obs);
  const IntensityCalibrationResult n = normal.solve();
  EXPECT_TRUE(n.converged);
  EXPECT_LT(n.iterations, IntensityCalibrationConfig{}.max_iterations);
  ASSERT_GE(n.loglik_per_obs.size(), 2u);
  // Stopped because the gain per observation fell below the tolerance or the tables froze.
  const double last_gain = n.loglik_per_obs.back() - n.loglik_per_obs[n.loglik_per_obs.size() - 2];
  EXPECT_GE(last_gain, -1e-9);
}

TEST(IntensityCalibration, Deterministic) {
  const auto beams = make_beams();
  const Synthetic s = make_observations(beams, 3000, 4, 3, 3);
  IntensityCalibrator a, b;
  a.add(s.obs);
  b.add(s.obs);
  const auto ra = a.solve();
  const auto rb = b.solve();
  EXPECT_EQ(ra.lut.beams, rb.lut.beams);
  EXPECT_EQ(ra.iterations, rb.iterations);
}

TEST(IntensityCalibration, WeakBeamFallsBackToMeanOfOthersWithWarning) {
  const auto beams = make_beams();
  const Synthetic s = make_observations(beams, 20000, 4, 3, 4, /*starved=*/5, /*hits=*/300);
  IntensityCalibrator cal;
  cal.add(s.obs);
  const IntensityCalibrationResult r = cal.solve();
  EXPECT_EQ(r.beams[5].fallback, BeamFallback::kMeanOfOtherBeams);
  EXPECT_EQ(r.beams[5].observations, 0u);
  bool warned = false;
  for (const auto& w : r.warnings) warned = warned || w.find("ring) 5") != std::string::npos;
  EXPECT_TRUE(warned);
  for (int a = 0; a < 256; ++a) {
    double mean = 0.0;
    for (int b = 0; b < 16; ++b) mean += b == 5 ? 0.0 : r.lut.beams[b][a];
    EXPECT_NEAR(r.lut.beams[5][a], mean / 15, 1e-5);
  }
  // The other beams are still calibrated.
  for (int b = 0; b < 16; ++b) {
    if (b != 5) {
      EXPECT_LT(weighted_mae(r, beams, b), 0.03) << "beam " << b;
    }
  }
}

TEST(IntensityCalibration, NoDataGivesIdentityTablesAndWarning) {
  IntensityCalibrator cal;
  IntensityObservation o;
  o.range_m = 10.0f;
  o.raw = 40;
  cal.add(o);  // one cell, one beam: nothing across beams
  const IntensityCalibrationResult r = cal.solve();
  ASSERT_EQ(r.lut.beams.size(), 16u);
  for (int b = 0; b < 16; ++b) {
    EXPECT_EQ(r.beams[b].fallback, BeamFallback::kIdentity);
    EXPECT_FLOAT_EQ(r.lut.beams[b][40], 0.4f);
    EXPECT_FLOAT_EQ(r.lut.beams[b][150], 1.0f);
  }
  EXPECT_NE(r.warnings.front().find("nothing to calibrate"), std::string::npos);
}

TEST(IntensityCalibration, FiltersRangeRingRetroAndNonFinite) {
  IntensityCalibrator cal;
  IntensityObservation o;
  o.range_m = 30.5f;  // beyond intensity_max_range_m
  cal.add(o);
  o.range_m = 0.5f;  // the vehicle itself
  cal.add(o);
  o.range_m = 10.0f;
  o.ring = 16;
  cal.add(o);
  o.ring = 3;
  o.raw = 180;
  cal.add(o);
  o.raw = 20;
  o.x_m = std::nan("");
  cal.add(o);
  o.x_m = 1e9;
  cal.add(o);
  o.x_m = 1.0;
  cal.add(o);
  const auto& c = cal.counters();
  EXPECT_EQ(c.rejected_range, 2u);
  EXPECT_EQ(c.rejected_ring, 1u);
  EXPECT_EQ(c.retro_reflective, 1u);
  EXPECT_EQ(c.non_finite, 1u);
  EXPECT_EQ(c.outside_grid, 1u);
  EXPECT_EQ(c.accepted, 1u);
  EXPECT_EQ(cal.cells(), 1u);
}

TEST(IntensityCalibration, CellLimitDropsAndCounts) {
  const auto beams = make_beams();
  const Synthetic s = make_observations(beams, 5000, 4, 3, 5);
  IntensityCalibrationConfig config;
  config.max_cells = 1000;
  IntensityCalibrator cal(config);
  cal.add(s.obs);
  EXPECT_EQ(cal.cells(), 1000u);
  const auto& c = cal.counters();
  EXPECT_GT(c.dropped_cell_limit, 0u);
  EXPECT_EQ(c.accepted + c.dropped_cell_limit, s.obs.size());
  const auto r = cal.solve();
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("max_cells"), std::string::npos);
}

TEST(IntensityCalibration, EntryLimitKeepsCountingExistingEntries) {
  IntensityCalibrationConfig config;
  config.max_entries = 10;
  IntensityCalibrator cal(config);
  IntensityObservation o;
  o.range_m = 10.0f;
  for (int raw = 0; raw < 20; ++raw) {  // 20 distinct entries in one cell
    o.raw = static_cast<uint8_t>(raw);
    cal.add(o);
  }
  EXPECT_EQ(cal.counters().accepted, 10u);
  EXPECT_EQ(cal.counters().dropped_entry_limit, 10u);
  o.raw = 3;  // exists: still counted
  cal.add(o);
  EXPECT_EQ(cal.counters().accepted, 11u);
  o.raw = 15;  // does not: dropped
  cal.add(o);
  EXPECT_EQ(cal.counters().dropped_entry_limit, 11u);
}

TEST(IntensityCalibration, InvalidConfigThrows) {
  IntensityCalibrationConfig config;
  config.cell_size_m = 0.0;
  EXPECT_THROW(IntensityCalibrator{config}, std::invalid_argument);
  config = {};
  config.max_cells = 0;
  EXPECT_THROW(IntensityCalibrator{config}, std::invalid_argument);
}

TEST(ApplyIntensityLut, MapsRingAndRawAndCountsBadRings) {
  IntensityLut lut;
  lut.beams.resize(2);
  for (int a = 0; a < 256; ++a) {
    lut.beams[0][a] = static_cast<float>(a) / 255.0f;
    lut.beams[1][a] = 1.0f - static_cast<float>(a) / 255.0f;
  }
  const std::vector<uint8_t> ring{0, 1, 7, 0};
  const std::vector<uint8_t> raw{255, 255, 10, 51};
  std::vector<float> out(4, -1.0f);
  EXPECT_EQ(apply_intensity_lut(lut, ring, raw, out), 1u);
  EXPECT_FLOAT_EQ(out[0], 1.0f);
  EXPECT_FLOAT_EQ(out[1], 0.0f);
  EXPECT_FLOAT_EQ(out[2], 0.0f);
  EXPECT_FLOAT_EQ(out[3], 0.2f);
}

}  // namespace
}  // namespace ishot::calib
