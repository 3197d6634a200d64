#pragma once
// Internal to report/: the pixel drawing shared by the charts (line_plot.cpp, bar_chart.cpp) — the
// built-in 5x7 font, filled rectangles and number labels. Not a public interface: callers use the
// charts or the font functions declared in report/line_plot.hpp. Pixels outside the image are
// ignored (Image::set), so shapes may run over the border. Single-threaded per image.
#include <string>
#include <string_view>

#include "report/png.hpp"

namespace ishot::report::draw {

inline constexpr int kGlyphW = 5;
inline constexpr int kGlyphH = 7;
inline constexpr int kAdvance = kGlyphW + 1;  // one font pixel between glyphs

// Text from its top-left corner, one line; lower case is drawn as capitals, unknown chars as '?'.
void text(Image& image, int x_px, int y_px, std::string_view text, int scale, Rgb colour) noexcept;
// Text turned a quarter anticlockwise, reading bottom to top; (x, y) = the bottom-left corner.
void text_up(Image& image, int x_px, int y_px, std::string_view text, int scale,
             Rgb colour) noexcept;
[[nodiscard]] int text_width_px(std::string_view text, int scale) noexcept;
[[nodiscard]] int text_height_px(int scale) noexcept;

// Inclusive bounds; nothing is drawn when x1 < x0 or y1 < y0.
void fill_rect(Image& image, int x0, int y0, int x1, int y1, Rgb colour) noexcept;

// "%.*f" of v, with "-0" and "-0.00" printed without the sign (allocates).
[[nodiscard]] std::string number_label(double v, int decimals);

}  // namespace ishot::report::draw
