#include "localizer/voting/model_plot.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "report/line_plot.hpp"
#include "report/png.hpp"

namespace ishot::localizer {

namespace {

using E = VotingModelError;
constexpr const char* kCsvHeader =
    "tau,voted_x_m,voted_y_m,voted_z_m,truth_x_m,truth_y_m,truth_z_m";

std::string fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string bin_label(const VotingModel& model, std::size_t k) {
  const std::string hi = fixed(model.bins[k].tau_max, 3);
  if (k == 0) return "TAU<" + hi;
  return fixed(model.bins[k - 1].tau_max, 3) + "-" + hi;
}

// A tick step of 1, 2 or 5 x 10^k giving about `ticks` intervals over `range`.
double nice_step(double range, int ticks) {
  const double raw = range / ticks;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10.0 * p;
}

int decimals_for(double step) {
  return step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
}

void blit(const report::Image& from, report::Image& to, int top_px) {
  for (int y = 0; y < from.height(); ++y) {
    for (int x = 0; x < from.width(); ++x) to.set(x, y + top_px, from.get(x, y));
  }
}

}  // namespace

void write_training_votes_csv(const std::filesystem::path& path,
                              std::span<const TrainingVote> votes) {
  std::ofstream out(path);
  if (!out) throw E(path.string() + ": cannot create the file");
  out << kCsvHeader << "\n";
  char buf[256];
  for (const TrainingVote& v : votes) {
    std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", v.tau,
                  v.voted_place_m.x(), v.voted_place_m.y(), v.voted_place_m.z(), v.truth_m.x(),
                  v.truth_m.y(), v.truth_m.z());
    out << buf;
  }
  out.flush();
  if (!out) throw E(path.string() + ": write failed");
}

std::vector<TrainingVote> read_training_votes_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw E(path.string() + ": cannot open the file");
  std::string line;
  if (!std::getline(in, line) || line != kCsvHeader) {
    throw E(path.string() + ":1: expected the header '" + std::string(kCsvHeader) + "'");
  }
  std::vector<TrainingVote> votes;
  for (std::size_t number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    double v[7];
    const char* p = line.data();
    const char* end = line.data() + line.size();
    for (int i = 0; i < 7; ++i) {
      const auto r = std::from_chars(p, end, v[i]);
      const bool sep_ok = i < 6 ? (r.ptr < end && *r.ptr == ',') : r.ptr == end;
      if (r.ec != std::errc{} || !sep_ok || !std::isfinite(v[i])) {
        throw E(path.string() + ":" + std::to_string(number) + ": expected 7 finite numbers " +
                "separated by commas");
      }
      p = r.ptr + 1;
    }
    TrainingVote t;
    t.tau = v[0];
    t.voted_place_m = Eigen::Vector3d(v[1], v[2], v[3]);
    t.truth_m = Eigen::Vector3d(v[4], v[5], v[6]);
    votes.push_back(t);
  }
  return votes;
}

void write_voting_model_plot_png(const std::filesystem::path& path, const VotingModel& model,
                                 std::span<const TrainingVote> votes,
                                 const ModelPlotConfig& config) {
  model.validate();
  if (!(config.bin_m > 0.0) || !(config.pdf_max_m > config.bin_m)) {
    throw E("plot: need 0 < bin_m < pdf_max_m");
  }
  std::vector<double> edges;
  for (const VotingBin& b : model.bins) edges.push_back(b.tau_max);
  const std::vector<std::vector<double>> distances = bin_distances(votes, edges);
  std::size_t total = 0;
  for (const auto& d : distances) total += d.size();
  const bool have_votes = total > 0;
  const int hist_bins = static_cast<int>(std::ceil(config.pdf_max_m / config.bin_m));

  // Upper panel: fraction of all votes per distance bin (the paper's stacked bars as lines), or
  // without votes the fitted probability of each distance bin per tau bin.
  std::vector<report::Series> upper;
  double y_max = 0.0;
  for (std::size_t k = 0; k < model.bins.size(); ++k) {
    report::Series s;
    s.label = bin_label(model, k);
    s.colour = report::palette_colour(static_cast<int>(k));
    if (have_votes && distances[k].empty()) continue;
    for (int h = 0; h < hist_bins; ++h) {
      const double lo = h * config.bin_m, hi = lo + config.bin_m;
      double value = 0.0;
      if (have_votes) {
        const auto count = std::count_if(distances[k].begin(), distances[k].end(),
                                         [&](double d) { return d >= lo && d < hi; });
        value = static_cast<double>(count) / static_cast<double>(total);
      } else {
        value = model.cdf(k, hi) - model.cdf(k, lo);
      }
      y_max = std::max(y_max, value);
      s.points.push_back({lo + 0.5 * config.bin_m, value});
    }
    upper.push_back(std::move(s));
  }
  report::LinePlotConfig top;
  top.width_px = config.width_px;
  top.height_px = config.panel_height_px;
  top.title = have_votes ? "VOTES PER DISTANCE BIN (FRACTION OF ALL " + std::to_string(total) + ")"
                         : "FITTED PROBABILITY PER DISTANCE BIN";
  top.x = {"DISTANCE, M", 0.0, config.pdf_max_m, nice_step(config.pdf_max_m, 10), 0};
  top.x.tick_decimals = decimals_for(top.x.tick_step);
  const double y_step = nice_step(std::max(y_max, 1e-3), 6);
  top.y = {"PROBABILITY", 0.0, y_step * std::ceil(std::max(y_max, 1e-3) / y_step), y_step, 0};
  top.y.tick_decimals = decimals_for(y_step);
  top.marker_size_px = 0;
  const report::Image upper_image = report::render_line_plot(top, upper);

  // Lower panel: fitted CDF lines, empirical CDF every bin_m as square markers on top.
  report::LinePlotConfig bottom = top;
  bottom.title = "CUMULATIVE DENSITY: EMPIRICAL (SQUARES) AND FITTED (LINES)";
  bottom.x = {"DISTANCE, M", 0.0, model.d_max_m, nice_step(model.d_max_m, 8), 0};
  bottom.x.tick_decimals = decimals_for(bottom.x.tick_step);
  bottom.y = {"CUMULATIVE DENSITY", 0.0, 1.0, 0.1, 1};
  bottom.legend = report::LegendCorner::kBottomRight;
  std::vector<report::Series> lower;
  const double step_m = model.d_max_m / 400.0;
  for (std::size_t k = 0; k < model.bins.size(); ++k) {
    if (have_votes && distances[k].empty()) continue;
    report::Series s;
    s.label = bin_label(model, k) + ": L=" + fixed(model.bins[k].lambda, 3) +
              " S=" + fixed(model.bins[k].sigma_m, 1) + "M";
    s.colour = report::palette_colour(static_cast<int>(k));
    for (int i = 0; i <= 400; ++i) s.points.push_back({i * step_m, model.cdf(k, i * step_m)});
    lower.push_back(std::move(s));
  }
  report::Image lower_image = report::render_line_plot(bottom, lower);
  if (have_votes) {
    const report::PlotFrame frame = report::plot_frame(bottom);
    for (std::size_t k = 0; k < model.bins.size(); ++k) {
      std::vector<double> d = distances[k];
      if (d.empty()) continue;
      std::sort(d.begin(), d.end());
      const report::Rgb colour = report::palette_colour(static_cast<int>(k));
      for (double x = 0.0; x <= model.d_max_m; x += config.bin_m) {
        const double f = static_cast<double>(std::lower_bound(d.begin(), d.end(), x) - d.begin()) /
                         static_cast<double>(d.size());
        const int cx = static_cast<int>(std::lround(frame.px(x)));
        const int cy = static_cast<int>(std::lround(frame.py(f)));
        for (int dy = -2; dy <= 2; ++dy) {
          for (int dx = -2; dx <= 2; ++dx) {
            if (std::abs(dx) == 2 || std::abs(dy) == 2) lower_image.set(cx + dx, cy + dy, colour);
          }
        }
      }
    }
  }
  report::Image out(config.width_px, 2 * config.panel_height_px);
  blit(upper_image, out, 0);
  blit(lower_image, out, config.panel_height_px);
  report::write_png(path, out);
}

}  // namespace ishot::localizer
