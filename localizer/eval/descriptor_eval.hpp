#pragma once
// Precision-recall of descriptor matching, as in the paper's Sec. IV-B / Fig. 7 / Table II. Each
// query descriptor that was ok and matched gives one record {tau, true_positive}: tau = NNDR of
// its two nearest database rows (eq. 4), true positive = the nearest row's place lies within 5 m
// of the scan's ground truth. For a threshold t a query is accepted when tau <= t, and
//   precision(t) = TP(t) / accepted(t),  recall(t) = TP(t) / (number of records).
// The paper sweeps t over [0.5, 1]; this sweep uses the same grid (51 steps of 0.01 by default)
// and extends it downwards with the same step while the grid stays above the smallest tau seen,
// plus that smallest tau itself, so the curve starts at the best-ranked query instead of at
// recall(0.5). AUC = trapezoid area under precision(recall) over the curve's points in order of
// t, both axes as fractions (the paper's numbers, e.g. SHOT 0.0849 on gator, are such fractions
// of the unit square). Thresholds that accept nothing (precision undefined) are left out; a
// record with a non-finite tau counts in the recall denominator but is never accepted.
// Everything here allocates and is single-threaded (setup-time tooling).
#include <cstddef>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ishot::localizer {

struct QueryRecord {
  float tau = 1.0f;  // NNDR in [0, 1]
  bool true_positive = false;
};

struct PrSweepConfig {
  double tau_min = 0.5;  // the paper's sweep, Sec. IV-B
  double tau_max = 1.0;
  int steps = 51;            // thresholds in [tau_min, tau_max], both ends included (>= 2)
  bool extend_below = true;  // continue the grid down to the smallest tau (see above)
};

struct PrPoint {
  double tau = 0.0;  // threshold t
  std::size_t accepted = 0, true_positives = 0;
  double recall = 0.0, precision = 0.0;  // fractions in [0, 1]
};

struct PrCurve {
  std::vector<PrPoint> points;  // increasing tau (so non-decreasing recall)
  std::size_t queries = 0;      // the recall denominator
  std::size_t true_positives = 0;
  double auc = 0.0;  // trapezoid area under precision(recall), 0 for fewer than 2 points
};

// Throws std::invalid_argument on a bad config (steps < 2, not 0 <= tau_min < tau_max).
[[nodiscard]] PrCurve precision_recall(std::span<const QueryRecord> records,
                                       const PrSweepConfig& config = {});
// The trapezoid rule over (recall, precision) in the given order.
[[nodiscard]] double trapezoid_auc(std::span<const PrPoint> points) noexcept;
// AUC / AUC_reference - 1 (Table II's "rel. AUC"); none when the reference AUC is not > 0.
[[nodiscard]] std::optional<double> relative_auc(double auc, double auc_reference) noexcept;

struct NamedCurve {
  std::string descriptor;  // "shot", "ishot-c", ...
  PrCurve curve;
};

// One CSV for a scan set: descriptor,tau,accepted,true_positives,recall,precision (one row per
// point, %.9g). Throws std::runtime_error naming the path when it cannot be written.
void write_pr_csv(const std::filesystem::path& path, std::span<const NamedCurve> curves);
// Fig. 7-style picture: recall % on x (0 to the largest recall, rounded up to 5 %), precision %
// on y, one coloured line per descriptor. Throws report::PngError when it cannot be written.
void write_pr_png(const std::filesystem::path& path, const std::string& title,
                  std::span<const NamedCurve> curves);

}  // namespace ishot::localizer
