#include "report/png.hpp"

#include <png.h>

#include <string>

namespace ishot::report {

Image::Image(int width_px, int height_px, Rgb fill) : width_(width_px), height_(height_px) {
  if (width_px < 1 || height_px < 1 || width_px > kMaxSidePx || height_px > kMaxSidePx) {
    throw PngError("report::Image: size must be 1.." + std::to_string(kMaxSidePx) +
                   " px a side, got " + std::to_string(width_px) + " x " +
                   std::to_string(height_px));
  }
  rgb_.resize(static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px) * 3);
  for (std::size_t i = 0; i < rgb_.size(); i += 3) {
    rgb_[i] = fill[0];
    rgb_[i + 1] = fill[1];
    rgb_[i + 2] = fill[2];
  }
}

void Image::set(int x, int y, Rgb colour) noexcept {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
  const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + x) * 3;
  rgb_[i] = colour[0];
  rgb_[i + 1] = colour[1];
  rgb_[i + 2] = colour[2];
}

Rgb Image::get(int x, int y) const {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) {
    throw std::out_of_range("report::Image::get: pixel (" + std::to_string(x) + ", " +
                            std::to_string(y) + ") is outside the image");
  }
  const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + x) * 3;
  return {rgb_[i], rgb_[i + 1], rgb_[i + 2]};
}

// libpng's simplified API (1.6+) reports errors in png_image::message instead of longjmp, so no
// setjmp frame is needed here.
void write_png(const std::filesystem::path& path, const Image& image) {
  png_image info{};
  info.version = PNG_IMAGE_VERSION;
  info.width = static_cast<png_uint_32>(image.width());
  info.height = static_cast<png_uint_32>(image.height());
  info.format = PNG_FORMAT_RGB;
  const int ok = png_image_write_to_file(&info, path.string().c_str(), 0, image.rgb().data(),
                                         image.width() * 3, nullptr);
  const std::string reason = info.message;
  png_image_free(&info);
  if (ok == 0) {
    throw PngError(path.string() + ": cannot write the PNG (" +
                   (reason.empty() ? std::string("unknown libpng error") : reason) + ")");
  }
}

Image read_png(const std::filesystem::path& path) {
  png_image info{};
  info.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&info, path.string().c_str()) == 0) {
    const std::string reason = info.message;
    png_image_free(&info);
    throw PngError(path.string() + ": cannot read the PNG (" + reason + ")");
  }
  info.format = PNG_FORMAT_RGB;
  if (info.width < 1 || info.height < 1 || info.width > Image::kMaxSidePx ||
      info.height > Image::kMaxSidePx) {
    png_image_free(&info);
    throw PngError(path.string() + ": PNG size out of range");
  }
  Image image(static_cast<int>(info.width), static_cast<int>(info.height));
  std::vector<uint8_t> buffer(PNG_IMAGE_SIZE(info));
  if (png_image_finish_read(&info, nullptr, buffer.data(), 0, nullptr) == 0) {
    const std::string reason = info.message;
    png_image_free(&info);
    throw PngError(path.string() + ": cannot decode the PNG (" + reason + ")");
  }
  png_image_free(&info);
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const std::size_t i = (static_cast<std::size_t>(y) * image.width() + x) * 3;
      image.set(x, y, {buffer[i], buffer[i + 1], buffer[i + 2]});
    }
  }
  return image;
}

}  // namespace ishot::report
