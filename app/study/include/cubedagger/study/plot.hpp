#pragma once
// Plotting without a widget toolkit: one set of drawing calls renders both an SVG and a PNG,
// through one drawing code on Cairo (antialiased; text in DejaVu Sans through Cairo's FreeType
// backend, package fonts-dejavu-core, or the family fontconfig finds for that name otherwise).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace cubedagger::study::plot {

struct Color {
  std::uint8_t r = 0, g = 0, b = 0;
};
Color hex(std::uint32_t rgb);

struct Point {
  double x = 0, y = 0;
};

enum class HAlign { kLeft, kCenter, kRight };
enum class VAlign { kTop, kMiddle, kBaseline, kBottom };

struct Stroke {
  Color color;
  double width = 1.0;   ///< px
  bool dashed = false;  ///< 6 px on, 4 px off (scaled by width)
  double alpha = 1.0;
};

/// Drawing surface in pixels, origin top-left, y down.
class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void polyline(const std::vector<Point>& pts, const Stroke& stroke) = 0;
  virtual void fill_polygon(const std::vector<Point>& pts, Color color, double alpha) = 0;
  virtual void fill_rect(double x, double y, double w, double h, Color color, double alpha) = 0;
  virtual void circle(double x, double y, double r, Color fill, double alpha) = 0;
  /// Text at (x, y); `size` is the font size in px; vertical text reads bottom to top.
  virtual void text(double x, double y, const std::string& s, double size, Color color,
                    HAlign h = HAlign::kLeft, VAlign v = VAlign::kBaseline, bool vertical = false,
                    bool bold = false) = 0;
  /// Width in px of `s` at `size` (unhinted font metrics, the same in both formats).
  virtual double text_width(const std::string& s, double size, bool bold = false) const = 0;

  void line(double x0, double y0, double x1, double y1, const Stroke& stroke) {
    polyline({{x0, y0}, {x1, y1}}, stroke);
  }
};

/// Records the drawing calls and replays them into an SVG document and a PNG image.
class Figure : public Canvas {
 public:
  Figure(int width_px, int height_px);
  ~Figure() override;
  Figure(Figure&&) noexcept;
  Figure& operator=(Figure&&) noexcept;
  int width() const { return width_; }
  int height() const { return height_; }

  void polyline(const std::vector<Point>& pts, const Stroke& stroke) override;
  void fill_polygon(const std::vector<Point>& pts, Color color, double alpha) override;
  void fill_rect(double x, double y, double w, double h, Color color, double alpha) override;
  void circle(double x, double y, double r, Color fill, double alpha) override;
  void text(double x, double y, const std::string& s, double size, Color color,
            HAlign h = HAlign::kLeft, VAlign v = VAlign::kBaseline, bool vertical = false,
            bool bold = false) override;
  double text_width(const std::string& s, double size, bool bold = false) const override;

  std::string svg() const;
  std::string png() const;  ///< the PNG file's bytes
  /// Write `<base>.svg` and `<base>.png` (atomically). Throws std::runtime_error on failure.
  void save(const std::filesystem::path& base) const;
  /// Write only the PNG / only the SVG.
  void save_png(const std::filesystem::path& file) const;
  void save_svg(const std::filesystem::path& file) const;

 private:
  struct Impl;
  int width_, height_;
  std::unique_ptr<Impl> impl_;
};

/// "Nice" tick positions covering [lo, hi], about `target` of them (1, 2, 5 x 10^k steps).
std::vector<double> nice_ticks(double lo, double hi, int target = 5);
/// A tick label with as many decimals as the step needs.
std::string tick_label(double value, double step);

/// A rectangular plot area with data ranges, drawn with frame, grid, ticks and labels.
class Axes {
 public:
  Axes(double x_px, double y_px, double w_px, double h_px)
      : x_(x_px), y_(y_px), w_(w_px), h_(h_px) {}
  void set_x_range(double lo, double hi) { xlo_ = lo, xhi_ = hi; }
  void set_y_range(double lo, double hi) { ylo_ = lo, yhi_ = hi; }
  /// Extend the y range to nice tick values (call after set_y_range).
  void nice_y(int target = 5);
  double px(double x) const { return x_ + (x - xlo_) / (xhi_ - xlo_) * w_; }
  double py(double y) const { return y_ + h_ - (y - ylo_) / (yhi_ - ylo_) * h_; }
  double left() const { return x_; }
  double top() const { return y_; }
  double width() const { return w_; }
  double height() const { return h_; }

  /// Background, grid, frame, numeric ticks on both axes (or category labels on x when
  /// `categories` is not empty: one at x = 0, 1, ...), axis labels and a title.
  void draw(Canvas& c, const std::string& title, const std::string& xlabel,
            const std::string& ylabel, const std::vector<std::string>& categories = {}) const;
  /// Clip a polyline to the plot area's y range (values outside are clamped).
  std::vector<Point> map(const std::vector<double>& xs, const std::vector<double>& ys) const;

 private:
  double x_, y_, w_, h_;
  double xlo_ = 0, xhi_ = 1, ylo_ = 0, yhi_ = 1;
  std::vector<double> yticks_;
};

/// Colour of a condition: the paper's five get fixed colours, others a fallback palette.
Color condition_color(const std::string& method, int index);

}  // namespace cubedagger::study::plot
