// report/png: the in-memory image and its PNG round trip (every pixel back), the file's header
// fields, and typed errors for bad sizes and paths.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <vector>

#include "report/png.hpp"
#include "tests/support/temp_dir.hpp"

namespace ishot::report {
namespace {

uint32_t be32(const std::vector<uint8_t>& b, std::size_t at) {
  return (uint32_t{b[at]} << 24) | (uint32_t{b[at + 1]} << 16) | (uint32_t{b[at + 2]} << 8) |
         b[at + 3];
}

TEST(Image, FillSetGetAndClipping) {
  Image image(3, 2, {1, 2, 3});
  EXPECT_EQ(image.rgb().size(), 18u);
  EXPECT_EQ(image.get(2, 1), (Rgb{1, 2, 3}));
  image.set(2, 1, {9, 8, 7});
  EXPECT_EQ(image.get(2, 1), (Rgb{9, 8, 7}));
  EXPECT_EQ(image.rgb()[(1 * 3 + 2) * 3], 9);  // row-major layout
  image.set(-1, 0, {0, 0, 0});                 // outside: ignored
  image.set(3, 0, {0, 0, 0});
  image.set(0, 2, {0, 0, 0});
  EXPECT_EQ(image.get(0, 0), (Rgb{1, 2, 3}));
  EXPECT_THROW((void)image.get(3, 0), std::out_of_range);
  EXPECT_THROW(Image(0, 5), PngError);
  EXPECT_THROW(Image(5, Image::kMaxSidePx + 1), PngError);
}

TEST(Png, RoundTripsEveryPixelAndWritesAnRgbHeader) {
  Image image(37, 11);
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      image.set(x, y,
                {static_cast<uint8_t>(x * 7), static_cast<uint8_t>(y * 23),
                 static_cast<uint8_t>((x + y) * 5)});
    }
  }
  const auto path = test::temp_dir() / "round_trip.png";
  write_png(path, image);
  const Image back = read_png(path);
  ASSERT_EQ(back.width(), 37);
  ASSERT_EQ(back.height(), 11);
  EXPECT_EQ(back.rgb(), image.rgb());

  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> bytes{std::istreambuf_iterator<char>(in), {}};
  ASSERT_GT(bytes.size(), 33u);
  const std::vector<uint8_t> signature{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_TRUE(std::equal(signature.begin(), signature.end(), bytes.begin()));
  EXPECT_EQ(std::string(bytes.begin() + 12, bytes.begin() + 16), "IHDR");
  EXPECT_EQ(be32(bytes, 16), 37u);
  EXPECT_EQ(be32(bytes, 20), 11u);
  EXPECT_EQ(bytes[24], 8);  // bit depth
  EXPECT_EQ(bytes[25], 2);  // colour type RGB
}

TEST(Png, ErrorsNameThePath) {
  const Image image(4, 4);
  try {
    write_png("/nonexistent-dir/x/a.png", image);
    FAIL() << "expected PngError";
  } catch (const PngError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x/a.png"), std::string::npos);
  }
  EXPECT_THROW((void)read_png("/nonexistent-dir/x/a.png"), PngError);
  const auto not_png = test::temp_dir() / "not.png";
  std::ofstream(not_png) << "hello";
  EXPECT_THROW((void)read_png(not_png), PngError);
}

}  // namespace
}  // namespace ishot::report
