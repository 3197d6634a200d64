#include "localizer/eval/descriptor_eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "report/line_plot.hpp"

namespace ishot::localizer {

PrCurve precision_recall(std::span<const QueryRecord> records, const PrSweepConfig& config) {
  if (config.steps < 2) throw std::invalid_argument("precision_recall: steps must be >= 2");
  if (!(config.tau_min >= 0.0 && config.tau_min < config.tau_max)) {
    throw std::invalid_argument("precision_recall: need 0 <= tau_min < tau_max");
  }
  PrCurve curve;
  curve.queries = records.size();
  // Sorted finite taus: accepted(t) = number of taus <= t (upper_bound).
  std::vector<double> taus;
  std::vector<double> tp_taus;
  taus.reserve(records.size());
  for (const QueryRecord& r : records) {
    if (r.true_positive) ++curve.true_positives;
    if (!std::isfinite(r.tau)) continue;
    taus.push_back(r.tau);
    if (r.true_positive) tp_taus.push_back(r.tau);
  }
  std::sort(taus.begin(), taus.end());
  std::sort(tp_taus.begin(), tp_taus.end());

  const double step = (config.tau_max - config.tau_min) / (config.steps - 1);
  std::vector<double> thresholds;
  if (config.extend_below && !taus.empty() && taus.front() < config.tau_min) {
    // The grid continued downwards to the last value >= the smallest tau, then that tau itself,
    // so that the lowest threshold accepts the best-ranked query however the grid rounds.
    const double smallest = taus.front();
    const auto k_max = static_cast<int>(std::floor((config.tau_min - smallest) / step + 1e-9));
    const double lowest_grid = config.tau_min - k_max * step;
    if (lowest_grid > smallest) thresholds.push_back(smallest);
    for (int k = k_max; k >= 1; --k) {
      thresholds.push_back(k == k_max ? std::max(lowest_grid, smallest)
                                      : config.tau_min - k * step);
    }
  }
  for (int i = 0; i < config.steps; ++i) {
    // The last one exactly tau_max, whatever the rounding of i * step.
    thresholds.push_back(i == config.steps - 1 ? config.tau_max : config.tau_min + i * step);
  }

  for (const double t : thresholds) {
    PrPoint p;
    p.tau = t;
    p.accepted =
        static_cast<std::size_t>(std::upper_bound(taus.begin(), taus.end(), t) - taus.begin());
    p.true_positives = static_cast<std::size_t>(
        std::upper_bound(tp_taus.begin(), tp_taus.end(), t) - tp_taus.begin());
    if (p.accepted == 0) continue;  // precision undefined
    p.precision = static_cast<double>(p.true_positives) / static_cast<double>(p.accepted);
    p.recall = static_cast<double>(p.true_positives) / static_cast<double>(curve.queries);
    curve.points.push_back(p);
  }
  curve.auc = trapezoid_auc(curve.points);
  return curve;
}

double trapezoid_auc(std::span<const PrPoint> points) noexcept {
  double area = 0.0;
  for (std::size_t k = 1; k < points.size(); ++k) {
    area += 0.5 * (points[k].precision + points[k - 1].precision) *
            (points[k].recall - points[k - 1].recall);
  }
  return area;
}

std::optional<double> relative_auc(double auc, double auc_reference) noexcept {
  if (!(auc_reference > 0.0) || !std::isfinite(auc)) return std::nullopt;
  return auc / auc_reference - 1.0;
}

void write_pr_csv(const std::filesystem::path& path, std::span<const NamedCurve> curves) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path.string() + ": cannot open for writing");
  out << "descriptor,tau,accepted,true_positives,recall,precision\n";
  char line[256];
  for (const NamedCurve& c : curves) {
    for (const PrPoint& p : c.curve.points) {
      std::snprintf(line, sizeof line, "%s,%.9g,%zu,%zu,%.9g,%.9g\n", c.descriptor.c_str(), p.tau,
                    p.accepted, p.true_positives, p.recall, p.precision);
      out << line;
    }
  }
  out.flush();
  if (!out) throw std::runtime_error(path.string() + ": write failed");
}

void write_pr_png(const std::filesystem::path& path, const std::string& title,
                  std::span<const NamedCurve> curves) {
  double max_recall_pct = 0.0;
  for (const NamedCurve& c : curves) {
    for (const PrPoint& p : c.curve.points)
      max_recall_pct = std::max(max_recall_pct, 100.0 * p.recall);
  }
  report::LinePlotConfig plot;
  plot.title = title;
  const double x_max = std::clamp(5.0 * std::ceil(max_recall_pct / 5.0 - 1e-9), 5.0, 100.0);
  plot.x = {"RECALL %", 0.0, x_max, x_max <= 30.0 ? 5.0 : 10.0, 0};
  plot.y = {"PRECISION %", 0.0, 100.0, 10.0, 0};
  std::vector<report::Series> series;
  for (std::size_t k = 0; k < curves.size(); ++k) {
    report::Series s;
    s.label = curves[k].descriptor;
    s.colour = report::palette_colour(static_cast<int>(k));
    for (const PrPoint& p : curves[k].curve.points) {
      s.points.push_back({100.0 * p.recall, 100.0 * p.precision});
    }
    series.push_back(std::move(s));
  }
  report::write_line_plot_png(path, plot, series);
}

}  // namespace ishot::localizer
