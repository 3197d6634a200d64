#pragma once
// An 8-bit RGB image in memory and its PNG file form. Pixel (0, 0) is the top-left corner; x grows
// to the right, y downwards. Setup-time code (tools, reports): allocates, single-threaded, and
// reports failures by throwing PngError with the path and the reason.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <vector>

namespace ishot::report {

using Rgb = std::array<uint8_t, 3>;

class PngError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Image {
 public:
  // Throws PngError unless 1 <= width_px, height_px <= kMaxSidePx.
  Image(int width_px, int height_px, Rgb fill = {255, 255, 255});

  static constexpr int kMaxSidePx = 16384;
  [[nodiscard]] int width() const noexcept { return width_; }
  [[nodiscard]] int height() const noexcept { return height_; }
  // Pixels outside the image are ignored by set() (drawing may run over the border).
  void set(int x, int y, Rgb colour) noexcept;
  [[nodiscard]] Rgb get(int x, int y) const;  // throws std::out_of_range outside the image
  // Row-major r, g, b bytes, width * height * 3 of them.
  [[nodiscard]] const std::vector<uint8_t>& rgb() const noexcept { return rgb_; }

 private:
  int width_;
  int height_;
  std::vector<uint8_t> rgb_;
};

// Writes an 8-bit RGB, non-interlaced PNG; replaces an existing file.
void write_png(const std::filesystem::path& path, const Image& image);
// Reads a PNG written by write_png (any 8-bit RGB or RGBA PNG; alpha is dropped).
[[nodiscard]] Image read_png(const std::filesystem::path& path);

}  // namespace ishot::report
