// TopDownImage: ground metres to pixels, the image's size, the scale bar's length and the refusal
// of a bad window.
#include <gtest/gtest.h>

#include <limits>
#include <utility>

#include "report/top_down.hpp"

namespace {

using ishot::report::Rgb;
using ishot::report::TopDownConfig;
using ishot::report::TopDownError;
using ishot::report::TopDownImage;

TopDownConfig window_100_by_50() {
  TopDownConfig c;
  c.u_min_m = 0.0;
  c.u_max_m = 100.0;
  c.v_min_m = 0.0;
  c.v_max_m = 50.0;
  c.px_per_m = 4.0;
  c.margin_px = 40;
  c.min_width_px = 100;
  c.legend_rows = 0;
  return c;
}

TEST(TopDown, MapsMetresToPixelsWithVUpwards) {
  const TopDownImage image(window_100_by_50());
  EXPECT_EQ(image.image().width(), 400 + 2 * 40);
  EXPECT_EQ(image.image().height(), 200 + 2 * 40);
  EXPECT_EQ(image.pixel(0.0, 50.0), std::make_pair(40.0, 40.0));     // top-left of the map area
  EXPECT_EQ(image.pixel(100.0, 0.0), std::make_pair(440.0, 240.0));  // bottom-right
  EXPECT_EQ(image.pixel(25.0, 40.0), std::make_pair(140.0, 80.0));
}

TEST(TopDown, DrawsWhereTheGroundPointIs) {
  TopDownImage image(window_100_by_50());
  const Rgb red{200, 0, 0};
  image.dot(25.0, 40.0, red, 3);
  EXPECT_EQ(image.image().get(140, 80), red);
  EXPECT_EQ(image.image().get(141, 81), red);
  EXPECT_EQ(image.image().get(143, 80), (Rgb{255, 255, 255}));
  image.ring(50.0, 25.0, 10.0, 2, red);  // centre (240, 140)
  EXPECT_EQ(image.image().get(250, 140), red);
  EXPECT_EQ(image.image().get(240, 130), red);
  EXPECT_EQ(image.image().get(240, 140), (Rgb{255, 255, 255}));  // a ring is hollow
}

TEST(TopDown, ScaleBarIsANiceLengthNearAFifthOfTheWidth) {
  TopDownImage image(window_100_by_50());
  image.scale_bar();  // 100 m wide: 20 m = 80 px, from x = 40 on the row 20 px under the map
  const int y = 240 + 20;
  for (int x = 40; x <= 120; ++x) EXPECT_EQ(image.image().get(x, y), (Rgb{0, 0, 0})) << x;
  EXPECT_EQ(image.image().get(125, y), (Rgb{255, 255, 255}));  // the bar ends, its label is
                                                               // further right
}

TEST(TopDown, ALargeAreaIsDrawnAtALowerScale) {
  TopDownConfig c = window_100_by_50();
  c.u_max_m = 10000.0;
  c.max_side_px = 2000;
  const TopDownImage image(c);
  EXPECT_DOUBLE_EQ(image.px_per_m(), 0.2);
  EXPECT_EQ(image.image().width(), 2000 + 80);
}

TEST(TopDown, RefusesAnEmptyOrNonFiniteWindow) {
  TopDownConfig c = window_100_by_50();
  c.u_max_m = c.u_min_m;
  EXPECT_THROW(TopDownImage{c}, TopDownError);
  c.u_max_m = std::numeric_limits<double>::infinity();
  EXPECT_THROW(TopDownImage{c}, TopDownError);
  c = window_100_by_50();
  c.font_scale = 9;
  EXPECT_THROW(TopDownImage{c}, TopDownError);
}

}  // namespace
