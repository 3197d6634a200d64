// report/line_plot: the data-to-pixel mapping, series drawn where the data says and clipped to the
// axes, glyphs exactly as the font table, legend, and config errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "report/line_plot.hpp"
#include "tests/support/temp_dir.hpp"

namespace ishot::report {
namespace {

constexpr Rgb kRed{220, 0, 0};
constexpr Rgb kWhite{255, 255, 255};

int count_colour(const Image& image, Rgb colour, int x0 = 0, int y0 = 0, int x1 = -1, int y1 = -1) {
  if (x1 < 0) x1 = image.width() - 1;
  if (y1 < 0) y1 = image.height() - 1;
  int n = 0;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) n += image.get(x, y) == colour ? 1 : 0;
  }
  return n;
}

LinePlotConfig plain_config() {
  LinePlotConfig c;
  c.width_px = 400;
  c.height_px = 300;
  c.legend = LegendCorner::kNone;
  c.marker_size_px = 0;
  return c;
}

TEST(LinePlot, FrameMapsAxisCornersToTheFrame) {
  LinePlotConfig c = plain_config();
  c.x = {"RECALL", 0.0, 30.0, 5.0, 0};
  c.y = {"PRECISION", 0.0, 100.0, 20.0, 0};
  const PlotFrame f = plot_frame(c);
  EXPECT_DOUBLE_EQ(f.px(0.0), f.left_px);
  EXPECT_DOUBLE_EQ(f.px(30.0), f.right_px);
  EXPECT_DOUBLE_EQ(f.py(0.0), f.bottom_px);  // y grows upwards
  EXPECT_DOUBLE_EQ(f.py(100.0), f.top_px);
  EXPECT_DOUBLE_EQ(f.px(15.0), 0.5 * (f.left_px + f.right_px));
  EXPECT_GT(f.left_px, 0);
  EXPECT_LT(f.right_px, c.width_px);
  EXPECT_LT(f.bottom_px, c.height_px);
}

TEST(LinePlot, HorizontalSeriesLandsOnItsRowAndIsClippedToTheAxes) {
  LinePlotConfig c = plain_config();
  c.line_width_px = 1;
  const PlotFrame f = plot_frame(c);
  // y = 0.55 sits between grid lines; x runs far beyond both ends of the axis.
  const std::vector<Series> series{{"A", kRed, {{-5.0, 0.55}, {5.0, 0.55}}}};
  const Image image = render_line_plot(c, series);
  const int row = static_cast<int>(std::lround(f.py(0.55)));
  // The whole row inside the frame is red, nothing outside the frame is.
  EXPECT_EQ(count_colour(image, kRed, f.left_px, row, f.right_px, row), f.right_px - f.left_px + 1);
  EXPECT_EQ(count_colour(image, kRed), f.right_px - f.left_px + 1);
}

TEST(LinePlot, DiagonalPassesThroughItsMidpointAndNonFiniteBreaksTheLine) {
  LinePlotConfig c = plain_config();
  const PlotFrame f = plot_frame(c);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Series> series{{"A", kRed, {{0.1, 0.1}, {0.9, 0.9}, {nan, nan}, {0.9, 0.1}}}};
  const Image image = render_line_plot(c, series);
  EXPECT_EQ(
      image.get(static_cast<int>(std::lround(f.px(0.5))), static_cast<int>(std::lround(f.py(0.5)))),
      kRed);
  // No segment from (0.9, 0.9) to (0.9, 0.1): the NaN breaks it, and a lone point draws nothing.
  EXPECT_NE(
      image.get(static_cast<int>(std::lround(f.px(0.9))), static_cast<int>(std::lround(f.py(0.5)))),
      kRed);
}

TEST(LinePlot, MarkersAreSquaresOfTheConfiguredSize) {
  LinePlotConfig c = plain_config();
  c.marker_size_px = 5;
  const PlotFrame f = plot_frame(c);
  const std::vector<Series> series{{"A", kRed, {{0.55, 0.55}}}};  // one point: marker only
  const Image image = render_line_plot(c, series);
  EXPECT_EQ(count_colour(image, kRed), 25);
  EXPECT_EQ(image.get(static_cast<int>(std::lround(f.px(0.55))),
                      static_cast<int>(std::lround(f.py(0.55)))),
            kRed);
}

TEST(LinePlot, TextFollowsTheFontTable) {
  Image image(40, 20);
  draw_text(image, 2, 3, "1", 1, {0, 0, 0});
  // '1' = rows 0x04 0x0C 0x04 0x04 0x04 0x04 0x0E.
  const std::vector<std::string> expected{"..#..", ".##..", "..#..", "..#..",
                                          "..#..", "..#..", ".###."};
  for (int row = 0; row < 7; ++row) {
    for (int col = 0; col < 5; ++col) {
      EXPECT_EQ(image.get(2 + col, 3 + row) == (Rgb{0, 0, 0}), expected[row][col] == '#')
          << "row " << row << " col " << col;
    }
  }
  EXPECT_EQ(count_colour(image, {0, 0, 0}), 10);
  EXPECT_EQ(text_width_px("AB", 2), (2 * 6 - 1) * 2);
  EXPECT_EQ(text_height_px(3), 21);
  // Lower case is drawn as capitals; unknown characters as '?'.
  Image a(20, 10), b(20, 10), q(20, 10), r(20, 10);
  draw_text(a, 0, 0, "a", 1, {0, 0, 0});
  draw_text(b, 0, 0, "A", 1, {0, 0, 0});
  draw_text(q, 0, 0, "~", 1, {0, 0, 0});
  draw_text(r, 0, 0, "?", 1, {0, 0, 0});
  EXPECT_EQ(a.rgb(), b.rgb());
  EXPECT_EQ(q.rgb(), r.rgb());
}

TEST(LinePlot, LegendShowsEachSeriesColour) {
  LinePlotConfig c = plain_config();
  c.legend = LegendCorner::kTopRight;
  const PlotFrame f = plot_frame(c);
  const Rgb blue{0, 0, 200};
  // Data far from the legend corner (bottom left), so the colours in the top right are legend.
  const std::vector<Series> series{{"SHOT", kRed, {{0.0, 0.0}, {0.1, 0.1}}},
                                   {"ISHOT", blue, {{0.0, 0.1}, {0.1, 0.0}}}};
  const Image image = render_line_plot(c, series);
  const int mid_x = (f.left_px + f.right_px) / 2, mid_y = (f.top_px + f.bottom_px) / 2;
  EXPECT_GT(count_colour(image, kRed, mid_x, f.top_px, f.right_px, mid_y), 10);
  EXPECT_GT(count_colour(image, blue, mid_x, f.top_px, f.right_px, mid_y), 10);
  c.legend = LegendCorner::kNone;
  const Image bare = render_line_plot(c, series);
  EXPECT_EQ(count_colour(bare, kRed, mid_x, f.top_px, f.right_px, mid_y), 0);
}

TEST(LinePlot, TitlesAndTickLabelsAreDrawnOutsideThePlotArea) {
  LinePlotConfig c = plain_config();
  c.title = "PR GATOR";
  c.x.title = "RECALL";
  c.y.title = "PRECISION";
  const PlotFrame f = plot_frame(c);
  const Image image = render_line_plot(c, {});
  const Rgb black{0, 0, 0};
  EXPECT_GT(count_colour(image, black, 0, 0, f.left_px - 2, image.height() - 1), 50);  // y labels
  EXPECT_GT(count_colour(image, black, 0, f.bottom_px + 2, image.width() - 1, image.height() - 1),
            50);                                                                     // x labels
  EXPECT_GT(count_colour(image, black, 0, 0, image.width() - 1, f.top_px - 2), 20);  // title
  EXPECT_EQ(image.get(f.right_px - 1, f.top_px + 1), kWhite);  // inside: background
}

TEST(LinePlot, WritesAPngAndRejectsBadConfigs) {
  LinePlotConfig c = plain_config();
  const auto path = test::temp_dir() / "plot.png";
  const std::vector<Series> series{{"A", kRed, {{0.0, 1.0}, {1.0, 0.0}}}};
  write_line_plot_png(path, c, series);
  EXPECT_EQ(read_png(path).rgb(), render_line_plot(c, series).rgb());
  EXPECT_THROW(write_line_plot_png("/nonexistent-dir/x/p.png", c, series), PngError);

  LinePlotConfig bad = c;
  bad.width_px = 100;
  EXPECT_THROW((void)render_line_plot(bad, series), LinePlotError);
  bad = c;
  bad.x.max = bad.x.min;
  EXPECT_THROW((void)render_line_plot(bad, series), LinePlotError);
  bad = c;
  bad.y.tick_step = 0.0;
  EXPECT_THROW((void)render_line_plot(bad, series), LinePlotError);
  bad = c;
  bad.y.tick_step = 0.001;  // 1000 ticks
  EXPECT_THROW((void)render_line_plot(bad, series), LinePlotError);
  bad = c;
  bad.font_scale = 0;
  EXPECT_THROW((void)render_line_plot(bad, series), LinePlotError);
}

TEST(LinePlot, PaletteWrapsAround) {
  EXPECT_EQ(palette_colour(0), (Rgb{0, 114, 189}));
  EXPECT_EQ(palette_colour(7), palette_colour(0));
  EXPECT_NE(palette_colour(1), palette_colour(0));
}

}  // namespace
}  // namespace ishot::report
