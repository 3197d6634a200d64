#pragma once
// Unsupervised per-beam intensity calibration (Levinson & Thrun, "Unsupervised Calibration for
// Multi-beam Lasers", ISER 2010, remittance part; the ISHOT paper, Sec. III-A, uses it on the
// VLP-16). docs/intensity-calibration.md has the model, the EM steps, the stopping rule and the
// scale anchoring.
//
// Input: world-frame observations (x, y, z, ring, raw, range) of a calibration drive. They are
// binned into voxel cells; every cell has an unknown true reflectivity t on a grid of 0..100 (raw
// units = % diffuse reflectivity), every beam an unknown response P(raw | beam, t). EM alternates
// (E) each cell's posterior over t given the beams' responses and (M) each beam's response from
// the cells' posteriors. Output: calib::IntensityLut, g_beam(raw) = argmax_t P(t | raw, beam),
// anchored so that the mean beam reads t (the factory calibration), rescaled to [0, 1] with
// raw >= 100 -> 1 (the paper).
//
// Memory is bounded by the config (max_cells, max_entries: about 12 B per stored (cell, beam,
// raw) entry plus about 40 B per cell); beyond it, observations are dropped and counted, never a
// crash. Not thread-safe; add() allocates amortised until the bounds are reached.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "calib/intensity_lut.hpp"

namespace ishot::calib {

inline constexpr int kCalibrationBeams = 16;  // VLP-16 rings 0..15
inline constexpr int kDiffuseRawMax = 100;    // raw 0..100 diffuse, 101..255 retro-reflective

// How the table reads a true value off the EM for (beam, raw): the posterior mean
// E[t | beam, raw] over the cells where the beam returned that raw value, or the most likely t
// (Levinson & Thrun's argmax), which snaps raw values onto the site's few frequent materials.
enum class TableEstimate : uint8_t { kPosteriorMean, kMostLikely };

struct IntensityCalibrationConfig {
  double cell_size_m = 0.2;             // voxel edge of a map cell (0.3 m mixes surfaces)
  double intensity_max_range_m = 30.0;  // farther returns are not trusted (paper, Sec. III-A)
  double intensity_min_range_m = 1.0;   // the vehicle and the mount itself
  std::size_t max_cells = 1'000'000;    // about 40 B each; new cells beyond are dropped
  std::size_t max_entries = 8'000'000;  // distinct (cell, beam, raw) entries, 12 B each
  int min_beams_per_cell = 2;           // a cell seen by one beam says nothing across beams
  int max_iterations = 60;
  // Stop when the log-likelihood gains less than this per observation (nats) between
  // iterations, or when no table entry moves by more than lut_tolerance on the [0, 1] scale.
  double loglik_tolerance_per_obs = 1e-6;
  double lut_tolerance = 1e-3;
  double init_noise_sd_raw = 3.0;      // identity response blurred by this Gaussian at start
  double response_prior_weight = 0.5;  // pseudo-counts of that kernel kept in every column
  TableEstimate table_estimate = TableEstimate::kPosteriorMean;
  double table_prior_smoothing_raw = 8.0;  // kMostLikely: blur of the cells' prior (0: none)
  uint64_t min_beam_observations = 2000;   // fewer usable observations: the beam falls back
  uint32_t min_raw_count = 3;              // a raw value seen fewer times is "not observed"
};

enum class BeamFallback : uint8_t { kNone, kMeanOfOtherBeams, kIdentity };

struct BeamCalibrationReport {
  uint64_t observations = 0;    // used by EM (0 for a fallback beam)
  int raw_values_observed = 0;  // diffuse raw values (0..100) with >= min_raw_count uses
  int raw_values_filled = 0;    // diffuse raw values interpolated or extrapolated
  BeamFallback fallback = BeamFallback::kNone;
};

struct IntensityCalibrationCounters {
  uint64_t observations_added = 0;   // calls of add() with a valid ring
  uint64_t accepted = 0;             // stored (range and value tests passed, memory available)
  uint64_t rejected_range = 0;       // beyond intensity_max_range_m or below the minimum
  uint64_t rejected_ring = 0;        // ring outside 0..15
  uint64_t retro_reflective = 0;     // raw > 100: mapped to 1, not used by EM
  uint64_t dropped_cell_limit = 0;   // observations of new cells beyond max_cells
  uint64_t dropped_entry_limit = 0;  // observations beyond max_entries after compaction
  uint64_t non_finite = 0;           // NaN/inf coordinates or range
  uint64_t outside_grid = 0;         // beyond +-2^20 cells from the origin
};

struct IntensityCalibrationResult {
  IntensityLut lut;  // 16 rows, [0, 1]
  std::array<BeamCalibrationReport, kCalibrationBeams> beams{};
  // Observed raw histogram per beam (all 256 values, usable observations only): what
  // eval-calibration weights by (calib/intensity_histogram.hpp writes it next to the LUT).
  std::vector<std::array<uint32_t, 256>> observed;
  std::size_t cells_used = 0;  // cells with >= min_beams_per_cell beams
  int iterations = 0;
  bool converged = false;
  std::vector<double> loglik_per_obs;  // after each E-step
  std::vector<std::string> warnings;   // weak beams, limits reached, nothing to calibrate
};

struct IntensityObservation {
  double x_m = 0, y_m = 0, z_m = 0;  // world frame
  float range_m = 0;                 // sensor range of the return
  uint8_t ring = 0;                  // 0 = lowest beam
  uint8_t raw = 0;                   // the sensor's 8-bit intensity
};

class IntensityCalibrator {
 public:
  explicit IntensityCalibrator(IntensityCalibrationConfig config = {});

  // Bins one observation. Never throws for bad data: it is counted instead.
  void add(const IntensityObservation& obs);
  void add(std::span<const IntensityObservation> obs) {
    for (const auto& o : obs) add(o);
  }
  [[nodiscard]] const IntensityCalibrationCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] std::size_t cells() const noexcept { return cell_ids_.size(); }
  [[nodiscard]] const IntensityCalibrationConfig& config() const noexcept { return config_; }

  // Runs EM over everything added so far (deterministic: fixed order, no threads).
  [[nodiscard]] IntensityCalibrationResult solve();

 private:
  struct Entry {
    uint32_t cell;
    uint8_t beam;
    uint8_t raw;
    uint16_t pad;
    uint32_t count;
  };
  void compact();

  IntensityCalibrationConfig config_;
  IntensityCalibrationCounters counters_;
  std::unordered_map<uint64_t, uint32_t> cell_ids_;
  std::vector<Entry> entries_;
  std::size_t compacted_size_ = 0;  // entries_[0, compacted_size_) are sorted and unique
};

// The pipeline stage that applies a table: calibrated intensity in [0, 1] for every point.
// Rings outside the table give 0 and are counted in the return value. noexcept, no allocation;
// the three spans must have the same length (extra elements of the longer ones are ignored).
[[nodiscard]] std::size_t apply_intensity_lut(const IntensityLut& lut,
                                              std::span<const uint8_t> ring,
                                              std::span<const uint8_t> raw,
                                              std::span<float> calibrated) noexcept;

}  // namespace ishot::calib
