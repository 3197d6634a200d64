#include "report/bar_chart.hpp"

#include <algorithm>
#include <cmath>

#include "report/draw.hpp"

namespace ishot::report {

namespace {

using draw::fill_rect;
using draw::text_height_px;
using draw::text_width_px;

constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kGrid{225, 225, 225};
constexpr double kBarFill = 0.6;  // bar thickness / row pitch (pgfplots' bar width vs. y step)

// 1, 2, 2.5 or 5 times a power of ten, the smallest of them >= raw (raw > 0).
double nice_step(double raw) {
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 2.5, 5.0}) {
    if (raw <= m * magnitude * (1.0 + 1e-9)) return m * magnitude;
  }
  return 10.0 * magnitude;
}

// Fewest decimals (0..6) that print the step exactly, so ticks 0, 2.5, 5 read as such.
int step_decimals(double step) {
  for (int d = 0; d < 6; ++d) {
    const double scaled = step * std::pow(10.0, d);
    if (std::abs(scaled - std::round(scaled)) < 1e-6 * std::max(1.0, scaled)) return d;
  }
  return 6;
}

std::string axis_label(const BarChartConfig& c) {
  if (c.unit.empty()) return c.axis_title;
  return c.axis_title.empty() ? c.unit : c.axis_title + " (" + c.unit + ")";
}

void validate(const BarChartConfig& c, std::span<const BarKind> kinds,
              std::span<const BarRow> rows) {
  if (c.width_px < 300 || c.width_px > 8000 || c.height_px < 150 || c.height_px > 8000) {
    throw BarChartError("bar chart: size must be 300..8000 x 150..8000 px");
  }
  if (c.font_scale < 1 || c.font_scale > 4) {
    throw BarChartError("bar chart: font_scale must be 1..4");
  }
  if (c.legend_columns < 1 || c.legend_columns > 8) {
    throw BarChartError("bar chart: legend_columns must be 1..8");
  }
  if (c.value_decimals < 0 || c.value_decimals > 6) {
    throw BarChartError("bar chart: value_decimals must be 0..6");
  }
  if (!std::isfinite(c.value_max) || c.value_max < 0.0) {
    throw BarChartError("bar chart: value_max must be finite and >= 0 (0 = automatic)");
  }
  if (!std::isfinite(c.tick_step) || c.tick_step < 0.0) {
    throw BarChartError("bar chart: tick_step must be finite and >= 0 (0 = automatic)");
  }
  if (kinds.empty()) throw BarChartError("bar chart: no segment kinds (legend entries)");
  if (rows.empty()) throw BarChartError("bar chart: no rows to draw");
  for (std::size_t a = 0; a < kinds.size(); ++a) {
    for (std::size_t b = a + 1; b < kinds.size(); ++b) {
      if (kinds[a].colour == kinds[b].colour) {
        throw BarChartError("bar chart: kinds '" + kinds[a].label + "' and '" + kinds[b].label +
                            "' have the same colour");
      }
    }
  }
  for (const BarRow& row : rows) {
    if (row.values.size() != kinds.size()) {
      throw BarChartError("bar chart: row '" + row.label + "' has " +
                          std::to_string(row.values.size()) + " values for " +
                          std::to_string(kinds.size()) + " segment kinds");
    }
    for (std::size_t k = 0; k < row.values.size(); ++k) {
      if (!std::isfinite(row.values[k]) || row.values[k] < 0.0) {
        throw BarChartError("bar chart: row '" + row.label + "', segment '" + kinds[k].label +
                            "': value " + std::to_string(row.values[k]) +
                            " is not a finite number >= 0");
      }
    }
  }
}

// The axis range and step: the caller's, or the largest row total rounded up to a nice step.
void choose_scale(const BarChartConfig& c, std::span<const BarRow> rows, double& value_max,
                  double& step) {
  double largest = 0.0;
  for (const BarRow& row : rows) {
    double total = 0.0;
    for (const double v : row.values) total += v;
    largest = std::max(largest, total);
  }
  value_max = c.value_max > 0.0 ? c.value_max : largest;
  if (!(value_max > 0.0)) value_max = 1.0;  // all rows zero: an axis 0..1
  step = c.tick_step > 0.0 ? c.tick_step : nice_step(value_max / 5.0);
  if (c.value_max == 0.0) value_max = std::ceil(value_max / step - 1e-9) * step;
  if (value_max / step > 100.0) {
    throw BarChartError("bar chart: tick_step gives more than 100 ticks up to value_max");
  }
}

std::vector<double> ticks(const BarChartFrame& f) {
  std::vector<double> out;
  const auto n = static_cast<int>(std::floor(f.value_max / f.tick_step + 1e-9));
  for (int k = 0; k <= n; ++k) out.push_back(k * f.tick_step);
  return out;
}

struct LegendLayout {
  int columns = 1, rows = 1, pitch_px = 0, x0_px = 0, height_px = 0;
};

LegendLayout legend_layout(const BarChartConfig& c, std::span<const BarKind> kinds) {
  const int s = c.font_scale, gap = 4 * s, th = text_height_px(s);
  int label_w = 0;
  for (const BarKind& k : kinds) label_w = std::max(label_w, text_width_px(k.label, s));
  LegendLayout l;
  l.pitch_px = th + gap + label_w + 3 * gap;
  l.columns = std::min<int>(c.legend_columns, static_cast<int>(kinds.size()));
  const auto total = [&] { return l.columns * l.pitch_px - 3 * gap; };
  while (l.columns > 1 && total() > c.width_px - 2 * gap) --l.columns;
  if (total() > c.width_px - 2 * gap) {
    throw BarChartError("bar chart: a legend label is wider than the image");
  }
  l.rows = (static_cast<int>(kinds.size()) + l.columns - 1) / l.columns;
  l.x0_px = (c.width_px - total()) / 2;
  l.height_px = l.rows * (th + gap) - gap;
  return l;
}

int label_decimals(const BarChartFrame& f) { return step_decimals(f.tick_step); }

// Light fills get black value labels, dark ones white (ITU-R BT.601 luma).
Rgb label_colour(Rgb fill) noexcept {
  const double luma = 0.299 * fill[0] + 0.587 * fill[1] + 0.114 * fill[2];
  return luma < 140.0 ? kWhite : kBlack;
}

}  // namespace

double BarChartFrame::px(double value) const noexcept {
  return left_px + value / value_max * (right_px - left_px);
}

int BarChartFrame::bar_top_px(int row) const noexcept {
  const double pitch = static_cast<double>(bottom_px - top_px + 1) / rows;
  return top_px + static_cast<int>(std::lround(pitch * (row + 0.5 * (1.0 - kBarFill))));
}

BarChartFrame bar_chart_frame(const BarChartConfig& config, std::span<const BarKind> kinds,
                              std::span<const BarRow> rows) {
  validate(config, kinds, rows);
  const int s = config.font_scale, gap = 4 * s, th = text_height_px(s);
  BarChartFrame f;
  choose_scale(config, rows, f.value_max, f.tick_step);
  f.rows = static_cast<int>(rows.size());
  int label_w = 0;
  for (const BarRow& row : rows) label_w = std::max(label_w, text_width_px(row.label, s));
  const LegendLayout legend = legend_layout(config, kinds);
  const std::string last_tick = draw::number_label(ticks(f).back(), label_decimals(f));
  f.left_px = gap + label_w + gap;
  f.right_px = config.width_px - 1 - std::max(gap, text_width_px(last_tick, s) / 2 + gap);
  f.top_px = config.title.empty() ? gap : gap + th + gap;
  // Below the plot area: tick marks, tick labels, the axis title, the legend.
  const int axis_title_h = axis_label(config).empty() ? 0 : th + gap;
  f.bottom_px =
      config.height_px - 1 - (3 * s + gap + th + gap + axis_title_h + gap + legend.height_px + gap);
  f.legend_top_px = f.bottom_px + 3 * s + gap + th + gap + axis_title_h + gap;
  const double pitch = static_cast<double>(f.bottom_px - f.top_px + 1) / f.rows;
  f.bar_height_px = std::max(1, static_cast<int>(std::lround(pitch * kBarFill)));
  if (f.right_px - f.left_px < 50 || pitch < 4.0) {
    throw BarChartError("bar chart: the image is too small for its labels and " +
                        std::to_string(rows.size()) + " rows (plot area " +
                        std::to_string(f.right_px - f.left_px + 1) + " x " +
                        std::to_string(f.bottom_px - f.top_px + 1) + " px)");
  }
  return f;
}

Image render_bar_chart(const BarChartConfig& config, std::span<const BarKind> kinds,
                       std::span<const BarRow> rows) {
  const BarChartFrame f = bar_chart_frame(config, kinds, rows);
  const int s = config.font_scale, gap = 4 * s, th = text_height_px(s);
  Image image(config.width_px, config.height_px, kWhite);

  // Value axis: grid lines behind the bars, tick marks and labels below, the axis line.
  const int decimals = label_decimals(f);
  for (const double v : ticks(f)) {
    const int x = static_cast<int>(std::lround(f.px(v)));
    fill_rect(image, x, f.top_px, x, f.bottom_px, kGrid);
    fill_rect(image, x, f.bottom_px, x, f.bottom_px + 3 * s, kBlack);
    const std::string label = draw::number_label(v, decimals);
    draw::text(image, x - text_width_px(label, s) / 2, f.bottom_px + 3 * s + gap, label, s, kBlack);
  }
  fill_rect(image, f.left_px, f.bottom_px, f.right_px, f.bottom_px, kBlack);

  // Bars: segment edges at rounded cumulative values, so the segments tile the bar exactly.
  for (int r = 0; r < f.rows; ++r) {
    const BarRow& row = rows[static_cast<std::size_t>(r)];
    const int y0 = f.bar_top_px(r), y1 = y0 + f.bar_height_px - 1;
    double cumulative = 0.0;
    for (std::size_t k = 0; k < kinds.size(); ++k) {
      const double begin = std::min(cumulative, f.value_max);
      cumulative += row.values[k];
      const double end = std::min(cumulative, f.value_max);
      const int x0 = static_cast<int>(std::lround(f.px(begin)));
      const int x1 = static_cast<int>(std::lround(f.px(end))) - 1;
      if (x1 < x0) continue;
      fill_rect(image, x0, y0, x1, y1, kinds[k].colour);
      const std::string value = draw::number_label(row.values[k], config.value_decimals);
      const int w = text_width_px(value, s);
      if (config.show_values && w + 4 * s <= x1 - x0 + 1 && th + 2 * s <= f.bar_height_px) {
        draw::text(image, (x0 + x1 + 1 - w) / 2, (y0 + y1 + 1 - th) / 2, value, s,
                   label_colour(kinds[k].colour));
      }
    }
    draw::text(image, f.left_px - gap - text_width_px(row.label, s), (y0 + y1 + 1 - th) / 2,
               row.label, s, kBlack);
  }

  // Titles.
  if (!config.title.empty()) {
    draw::text(image, (config.width_px - text_width_px(config.title, s)) / 2, gap, config.title, s,
               kBlack);
  }
  const std::string axis_title = axis_label(config);
  if (!axis_title.empty()) {
    draw::text(image, (f.left_px + f.right_px + 1 - text_width_px(axis_title, s)) / 2,
               f.bottom_px + 3 * s + gap + th + gap, axis_title, s, kBlack);
  }

  // Legend: a swatch and a label per kind, row by row (the paper's `legend columns=2`).
  const LegendLayout legend = legend_layout(config, kinds);
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    const int column = static_cast<int>(k) % legend.columns;
    const int line = static_cast<int>(k) / legend.columns;
    const int x = legend.x0_px + column * legend.pitch_px;
    const int y = f.legend_top_px + line * (th + gap);
    fill_rect(image, x, y, x + th - 1, y + th - 1, kinds[k].colour);
    draw::text(image, x + th + gap, y, kinds[k].label, s, kBlack);
  }
  return image;
}

void write_bar_chart_png(const std::filesystem::path& path, const BarChartConfig& config,
                         std::span<const BarKind> kinds, std::span<const BarRow> rows) {
  write_png(path, render_bar_chart(config, kinds, rows));
}

}  // namespace ishot::report
