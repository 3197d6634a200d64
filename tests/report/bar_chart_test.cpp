// report/bar_chart: a written chart read back from its PNG — image size, segment widths along a
// bar's centre line proportional to the values (within the 1 px of rounding), segments tiling the
// bar from the axis origin in kind order, the legend swatches, value labels only where they fit,
// the automatic axis range, and typed errors for bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "report/bar_chart.hpp"
#include "report/line_plot.hpp"
#include "tests/support/temp_dir.hpp"

namespace ishot::report {
namespace {

// Colours that appear nowhere else in a chart (no text, grid, axis or background pixel).
const std::vector<BarKind> kKinds{{"PREPARE", {200, 30, 30}},
                                  {"DESCRIBE", {30, 160, 30}},
                                  {"MATCH", {30, 30, 200}},
                                  {"VERIFY", {200, 160, 0}}};

struct ColourRun {
  Rgb colour;
  int begin_px, length_px;
};

// Maximal runs of equal colour along image row y, between columns x0 and x1.
std::vector<ColourRun> runs(const Image& image, int y, int x0, int x1) {
  std::vector<ColourRun> out;
  for (int x = x0; x <= x1; ++x) {
    const Rgb c = image.get(x, y);
    if (!out.empty() && out.back().colour == c) {
      ++out.back().length_px;
    } else {
      out.push_back({c, x, 1});
    }
  }
  return out;
}

int count_colour(const Image& image, Rgb colour, int y0, int y1) {
  int n = 0;
  for (int y = y0; y <= y1; ++y) {
    for (int x = 0; x < image.width(); ++x) n += image.get(x, y) == colour ? 1 : 0;
  }
  return n;
}

BarChartConfig plain_config() {
  BarChartConfig c;
  c.width_px = 800;
  c.height_px = 300;
  c.title = "PROFILE";
  c.value_max = 4000.0;  // the paper's Fig. 8 axis: 0..4000 ms, a tick every 1000
  c.tick_step = 1000.0;
  c.show_values = false;  // centre lines without text, for the width measurements
  return c;
}

TEST(BarChart, WrittenPngHasTheSizeAndSegmentWidthsProportionalToTheValues) {
  const BarChartConfig c = plain_config();
  // The paper's Fig. 8 values, and a second row with a zero segment.
  const std::vector<BarRow> rows{{"DRIVE", {340.0, 230.0, 2915.0, 280.0}},
                                 {"GATOR", {1000.0, 0.0, 500.0, 1500.0}}};
  const auto path = test::temp_dir() / "profile.png";
  write_bar_chart_png(path, c, kKinds, rows);
  const Image image = read_png(path);
  EXPECT_EQ(image.width(), 800);
  EXPECT_EQ(image.height(), 300);

  const BarChartFrame f = bar_chart_frame(c, kKinds, rows);
  ASSERT_EQ(f.rows, 2);
  const double px_per_ms = (f.right_px - f.left_px) / 4000.0;
  for (int r = 0; r < 2; ++r) {
    const int centre = f.bar_top_px(r) + f.bar_height_px / 2;
    std::vector<ColourRun> bar;
    for (const ColourRun& run : runs(image, centre, f.left_px, f.right_px)) {
      for (const BarKind& k : kKinds) {
        if (run.colour == k.colour) bar.push_back(run);
      }
    }
    std::vector<const BarKind*> expected;  // the kinds with a nonzero value, in kind order
    for (std::size_t k = 0; k < kKinds.size(); ++k) {
      if (rows[r].values[k] > 0.0) expected.push_back(&kKinds[k]);
    }
    ASSERT_EQ(bar.size(), expected.size()) << "row " << r;
    EXPECT_EQ(bar.front().begin_px, f.left_px) << "row " << r;  // starts at the axis origin
    double cumulative = 0.0;
    for (std::size_t k = 0, j = 0; k < kKinds.size(); ++k) {
      if (rows[r].values[k] == 0.0) continue;
      const ColourRun& run = bar[j++];
      EXPECT_EQ(run.colour, kKinds[k].colour) << "row " << r << " kind " << k;
      EXPECT_NEAR(run.length_px, rows[r].values[k] * px_per_ms, 1.0)
          << "row " << r << " kind " << k;
      cumulative += rows[r].values[k];
      // Contiguous: each segment ends where the cumulative value says.
      EXPECT_NEAR(run.begin_px + run.length_px, f.left_px + cumulative * px_per_ms, 0.5);
    }
    // Nothing of a segment colour past the bar's end.
    const int end_px = bar.back().begin_px + bar.back().length_px;
    for (const ColourRun& run : runs(image, centre, end_px, image.width() - 1)) {
      for (const BarKind& k : kKinds) EXPECT_NE(run.colour, k.colour);
    }
  }
  // The bars have the frame's thickness: both rows start with PREPARE, so a column near the
  // origin holds exactly two bar heights of its colour, at the rows the frame gives.
  int coloured = 0;
  for (int y = 0; y < image.height(); ++y) {
    const bool in_bar = (y >= f.bar_top_px(0) && y < f.bar_top_px(0) + f.bar_height_px) ||
                        (y >= f.bar_top_px(1) && y < f.bar_top_px(1) + f.bar_height_px);
    EXPECT_EQ(image.get(f.left_px + 2, y) == kKinds[0].colour, in_bar) << y;
    coloured += in_bar ? 1 : 0;
  }
  EXPECT_EQ(coloured, 2 * f.bar_height_px);
}

TEST(BarChart, LegendShowsOneSwatchPerKindBelowTheAxis) {
  const BarChartConfig c = plain_config();
  const std::vector<BarRow> rows{{"A", {1.0, 1.0, 1.0, 1.0}}};
  const Image image = render_bar_chart(c, kKinds, rows);
  const BarChartFrame f = bar_chart_frame(c, kKinds, rows);
  EXPECT_GT(f.legend_top_px, f.bottom_px);
  const int th = text_height_px(c.font_scale);
  for (const BarKind& k : kKinds) {
    // Exactly one th x th swatch of each colour in the legend band.
    EXPECT_EQ(count_colour(image, k.colour, f.legend_top_px, image.height() - 1), th * th)
        << k.label;
    EXPECT_EQ(count_colour(image, k.colour, f.bottom_px + 1, f.legend_top_px - 1), 0) << k.label;
  }
  // Legend labels are drawn in black to the right of the swatches.
  EXPECT_GT(count_colour(image, {0, 0, 0}, f.legend_top_px, image.height() - 1), 0);
}

TEST(BarChart, ValueLabelsOnlyOnSegmentsWideEnough) {
  BarChartConfig c = plain_config();
  c.show_values = true;
  // 2000 ms is ~350 px (room for "2000"); 10 ms is ~2 px (no room for "10").
  const std::vector<BarRow> rows{{"A", {2000.0, 10.0, 0.0, 0.0}}};
  const Image image = render_bar_chart(c, kKinds, rows);
  const BarChartFrame f = bar_chart_frame(c, kKinds, rows);
  const int y0 = f.bar_top_px(0), y1 = y0 + f.bar_height_px - 1;
  const int wide_end = static_cast<int>(std::lround(f.px(2000.0)));
  int label_px = 0;  // kind 0 is dark red: its label is white
  for (int y = y0; y <= y1; ++y) {
    for (int x = f.left_px; x < wide_end; ++x) label_px += image.get(x, y) == Rgb{255, 255, 255};
  }
  EXPECT_GT(label_px, 0);
  // The narrow segment is all its own colour (no text over it).
  const int narrow_begin = wide_end, narrow_end = static_cast<int>(std::lround(f.px(2010.0)));
  ASSERT_GE(narrow_end - narrow_begin, 1);
  for (int y = y0; y <= y1; ++y) {
    for (int x = narrow_begin; x < narrow_end; ++x) {
      ASSERT_EQ(image.get(x, y), kKinds[1].colour) << x << "," << y;
    }
  }
  // Without show_values the wide segment is plain too.
  c.show_values = false;
  const Image plain = render_bar_chart(c, kKinds, rows);
  for (int y = y0; y <= y1; ++y) {
    for (int x = f.left_px; x < wide_end; ++x) ASSERT_EQ(plain.get(x, y), kKinds[0].colour);
  }
}

TEST(BarChart, AutomaticAxisRoundsTheLargestTotalUpToANiceStep) {
  BarChartConfig c = plain_config();
  c.value_max = 0.0;
  c.tick_step = 0.0;
  std::vector<BarRow> rows{{"A", {340.0, 230.0, 2915.0, 280.0}}, {"B", {1.0, 1.0, 1.0, 1.0}}};
  BarChartFrame f = bar_chart_frame(c, kKinds, rows);  // total 3765: step 1000, max 4000
  EXPECT_DOUBLE_EQ(f.tick_step, 1000.0);
  EXPECT_DOUBLE_EQ(f.value_max, 4000.0);
  rows = {{"A", {0.3, 0.2, 0.4, 0.1}}};  // total 1.0: step 0.2, max 1.0
  f = bar_chart_frame(c, kKinds, rows);
  EXPECT_NEAR(f.tick_step, 0.2, 1e-12);
  EXPECT_NEAR(f.value_max, 1.0, 1e-12);
  rows = {{"A", {0.0, 0.0, 0.0, 0.0}}};  // all zero: still a valid 0..1 axis
  f = bar_chart_frame(c, kKinds, rows);
  EXPECT_DOUBLE_EQ(f.value_max, 1.0);
  const Image image = render_bar_chart(c, kKinds, rows);
  EXPECT_EQ(count_colour(image, kKinds[0].colour, 0, f.bottom_px), 0);
}

TEST(BarChart, ValuesBeyondTheAxisAreClippedAtTheRightEdge) {
  const BarChartConfig c = plain_config();  // axis 0..4000
  const std::vector<BarRow> rows{{"A", {3000.0, 3000.0, 0.0, 0.0}}};
  const Image image = render_bar_chart(c, kKinds, rows);
  const BarChartFrame f = bar_chart_frame(c, kKinds, rows);
  const int centre = f.bar_top_px(0) + f.bar_height_px / 2;
  EXPECT_EQ(image.get(f.right_px - 1, centre), kKinds[1].colour);
  for (int x = f.right_px + 1; x < image.width(); ++x)
    EXPECT_NE(image.get(x, centre), kKinds[1].colour);
}

TEST(BarChart, BadInputThrowsBarChartErrorSayingWhy) {
  const BarChartConfig c = plain_config();
  const auto message = [&](std::vector<BarKind> kinds, std::vector<BarRow> rows,
                           BarChartConfig config) -> std::string {
    try {
      (void)render_bar_chart(config, kinds, rows);
    } catch (const BarChartError& e) {
      return e.what();
    }
    return "(no error)";
  };
  const std::vector<BarRow> ok{{"A", {1.0, 2.0, 3.0, 4.0}}};
  EXPECT_NE(message(kKinds, {}, c).find("no rows"), std::string::npos);
  EXPECT_NE(message({}, ok, c).find("no segment kinds"), std::string::npos);
  EXPECT_NE(message(kKinds, {{"SHORT", {1.0, 2.0}}}, c).find("'SHORT' has 2 values for 4"),
            std::string::npos);
  EXPECT_NE(message(kKinds, {{"NEG", {1.0, -2.0, 3.0, 4.0}}}, c).find("'NEG', segment 'DESCRIBE'"),
            std::string::npos);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NE(message(kKinds, {{"NAN", {1.0, 2.0, nan, 4.0}}}, c).find("'NAN', segment 'MATCH'"),
            std::string::npos);
  EXPECT_NE(message(kKinds, {{"INF", {inf, 2.0, 3.0, 4.0}}}, c).find("not a finite number"),
            std::string::npos);
  EXPECT_NE(
      message({{"X", {1, 2, 3}}, {"Y", {1, 2, 3}}}, {{"A", {1.0, 1.0}}}, c).find("same colour"),
      std::string::npos);
  BarChartConfig bad = c;
  bad.width_px = 100;
  EXPECT_NE(message(kKinds, ok, bad).find("size"), std::string::npos);
  bad = c;
  bad.font_scale = 0;
  EXPECT_NE(message(kKinds, ok, bad).find("font_scale"), std::string::npos);
  bad = c;
  bad.value_max = nan;
  EXPECT_NE(message(kKinds, ok, bad).find("value_max"), std::string::npos);
  bad = c;
  bad.tick_step = 1.0;  // 4000 ticks
  EXPECT_NE(message(kKinds, ok, bad).find("100 ticks"), std::string::npos);
  bad = c;
  bad.height_px = 150;  // 60 rows cannot fit
  EXPECT_NE(message(kKinds, std::vector<BarRow>(60, ok[0]), bad).find("too small"),
            std::string::npos);
  // Writing to a folder that does not exist is the PNG writer's error.
  EXPECT_THROW(write_bar_chart_png(test::temp_dir() / "no/such/dir/p.png", c, kKinds, ok),
               PngError);
}

}  // namespace
}  // namespace ishot::report
