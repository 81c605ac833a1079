#include "cubedagger/study/plot.hpp"

#include <cairo-ft.h>
#include <cairo-svg.h>
#include <cairo.h>
#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "cubedagger/study/table.hpp"

namespace cubedagger::study::plot {

namespace fs = std::filesystem;

Color hex(std::uint32_t rgb) {
  return {static_cast<std::uint8_t>((rgb >> 16) & 0xff),
          static_cast<std::uint8_t>((rgb >> 8) & 0xff), static_cast<std::uint8_t>(rgb & 0xff)};
}

Color condition_color(const std::string& method, int index) {
  if (method == "EV1") return hex(0xd62728);
  if (method == "EV2") return hex(0xff7f0e);
  if (method == "C1") return hex(0x2ca02c);
  if (method == "C2") return hex(0x1f77b4);
  if (method == "C3") return hex(0x9467bd);
  static const std::uint32_t kOthers[] = {0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22, 0x17becf};
  return hex(kOthers[static_cast<std::size_t>(index) % 5]);
}

// ---------------------------------------------------------------------------------------------
// Fonts: DejaVu Sans through Cairo's FreeType backend.

namespace {

const char* const kFontRegular[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                                    "/usr/share/fonts/TTF/DejaVuSans.ttf"};
const char* const kFontBold[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
                                 "/usr/share/fonts/TTF/DejaVuSans-Bold.ttf"};

const cairo_user_data_key_t kFaceKey{};

// A Cairo font face over the first of `paths` that FreeType opens; the FreeType face lives as
// long as the Cairo face. Without the file, Cairo's own lookup of the family (fontconfig, the
// same FreeType backend).
cairo_font_face_t* load_face(FT_Library ft, const char* const* paths, std::size_t n, bool bold) {
  for (std::size_t i = 0; ft && i < n; ++i) {
    FT_Face face = nullptr;
    if (!fs::exists(paths[i]) || FT_New_Face(ft, paths[i], 0, &face) != 0) continue;
    cairo_font_face_t* cf = cairo_ft_font_face_create_for_ft_face(face, 0);
    if (cairo_font_face_set_user_data(cf, &kFaceKey, face, [](void* f) {
          FT_Done_Face(static_cast<FT_Face>(f));
        }) == CAIRO_STATUS_SUCCESS)
      return cf;
    cairo_font_face_destroy(cf);
    FT_Done_Face(face);
  }
  return cairo_toy_font_face_create("DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                                    bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
}

struct Fonts {
  cairo_font_face_t* regular = nullptr;
  cairo_font_face_t* bold = nullptr;
};

// Loaded once per process and kept for its life.
const Fonts& fonts() {
  static const Fonts f = [] {
    FT_Library ft = nullptr;
    if (FT_Init_FreeType(&ft) != 0) ft = nullptr;
    return Fonts{load_face(ft, kFontRegular, 2, false), load_face(ft, kFontBold, 2, true)};
  }();
  return f;
}

// Unhinted advances, so that text measures the same on the PNG and in the SVG.
void set_font(cairo_t* cr, double size, bool bold) {
  cairo_set_font_face(cr, bold ? fonts().bold : fonts().regular);
  cairo_set_font_size(cr, size);
  cairo_font_options_t* o = cairo_font_options_create();
  cairo_font_options_set_hint_metrics(o, CAIRO_HINT_METRICS_OFF);
  cairo_font_options_set_hint_style(o, CAIRO_HINT_STYLE_NONE);
  cairo_set_font_options(cr, o);
  cairo_font_options_destroy(o);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Figure: a display list replayed into both formats.

struct Figure::Impl {
  enum class Kind { kPolyline, kPolygon, kRect, kCircle, kText };
  struct Op {
    Kind kind = Kind::kPolyline;
    std::vector<Point> pts;
    Stroke stroke;
    Color color;
    double alpha = 1;
    double a = 0, b = 0, c = 0, d = 0;  // rect x y w h / circle x y r / text x y size
    std::string text;
    HAlign h = HAlign::kLeft;
    VAlign v = VAlign::kBaseline;
    bool vertical = false, bold = false;
  };
  std::vector<Op> ops;
  /// Draw every operation onto `cr` (one drawing code for the PNG and the SVG).
  void replay(cairo_t* cr) const;

  static Op make(Kind kind, Color color, double alpha) {
    Op op;
    op.kind = kind;
    op.color = color;
    op.alpha = alpha;
    return op;
  }
};

Figure::Figure(int width_px, int height_px)
    : width_(width_px), height_(height_px), impl_(std::make_unique<Impl>()) {}
Figure::~Figure() = default;
Figure::Figure(Figure&&) noexcept = default;
Figure& Figure::operator=(Figure&&) noexcept = default;

void Figure::polyline(const std::vector<Point>& pts, const Stroke& stroke) {
  if (pts.size() < 2) return;
  Impl::Op op = Impl::make(Impl::Kind::kPolyline, stroke.color, stroke.alpha);
  op.pts = pts;
  op.stroke = stroke;
  impl_->ops.push_back(op);
}

void Figure::fill_polygon(const std::vector<Point>& pts, Color color, double alpha) {
  if (pts.size() < 3) return;
  Impl::Op op = Impl::make(Impl::Kind::kPolygon, color, alpha);
  op.pts = pts;
  impl_->ops.push_back(op);
}

void Figure::fill_rect(double x, double y, double w, double h, Color color, double alpha) {
  Impl::Op op = Impl::make(Impl::Kind::kRect, color, alpha);
  op.a = x, op.b = y, op.c = w, op.d = h;
  impl_->ops.push_back(op);
}

void Figure::circle(double x, double y, double r, Color fill, double alpha) {
  Impl::Op op = Impl::make(Impl::Kind::kCircle, fill, alpha);
  op.a = x, op.b = y, op.c = r;
  impl_->ops.push_back(op);
}

void Figure::text(double x, double y, const std::string& s, double size, Color color, HAlign h,
                  VAlign v, bool vertical, bool bold) {
  Impl::Op op = Impl::make(Impl::Kind::kText, color, 1.0);
  op.a = x, op.b = y, op.c = size;
  op.text = s;
  op.h = h, op.v = v, op.vertical = vertical, op.bold = bold;
  impl_->ops.push_back(op);
}

double Figure::text_width(const std::string& s, double size, bool bold) const {
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_A8, 1, 1);
  cairo_t* cr = cairo_create(surface);
  set_font(cr, size, bold);
  cairo_text_extents_t e{};
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
  return e.x_advance;
}

namespace {
// Offset from the anchor to the baseline-left corner, for text of width w and font size s.
Point text_origin(double w, double s, HAlign h, VAlign v) {
  Point o;
  o.x = h == HAlign::kLeft ? 0 : h == HAlign::kCenter ? -w / 2 : -w;
  switch (v) {
    case VAlign::kTop:
      o.y = 0.76 * s;
      break;
    case VAlign::kMiddle:
      o.y = 0.36 * s;
      break;
    case VAlign::kBaseline:
      o.y = 0;
      break;
    case VAlign::kBottom:
      o.y = -0.24 * s;
      break;
  }
  return o;
}
}  // namespace

namespace {

void set_color(cairo_t* cr, Color c, double alpha) {
  cairo_set_source_rgba(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0, alpha);
}

void path(cairo_t* cr, const std::vector<Point>& pts) {
  cairo_move_to(cr, pts[0].x, pts[0].y);
  for (std::size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].x, pts[i].y);
}

void draw_text(cairo_t* cr, double x, double y, const std::string& s, double size, Color color,
               HAlign h, VAlign v, bool vertical, bool bold) {
  set_font(cr, size, bold);
  cairo_text_extents_t e{};
  cairo_text_extents(cr, s.c_str(), &e);
  const Point off = text_origin(e.x_advance, size, h, v);
  cairo_save(cr);
  cairo_translate(cr, x, y);
  if (vertical) cairo_rotate(cr, -std::numbers::pi / 2);
  cairo_move_to(cr, off.x, off.y);
  set_color(cr, color, 1.0);
  cairo_show_text(cr, s.c_str());
  cairo_restore(cr);
}

// The cairo_write_func_t of a std::string.
cairo_status_t append(void* out, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(out)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

void check(cairo_status_t status, const std::string& what) {
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(what + ": " + cairo_status_to_string(status));
}

}  // namespace

void Figure::Impl::replay(cairo_t* cr) const {
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  for (const auto& op : ops) {
    switch (op.kind) {
      case Kind::kPolyline: {
        const double w = op.stroke.width;
        const double dash[2] = {6 * w, 4 * w};
        cairo_set_dash(cr, dash, op.stroke.dashed ? 2 : 0, 0);
        cairo_set_line_width(cr, w);
        path(cr, op.pts);
        set_color(cr, op.stroke.color, op.stroke.alpha);
        cairo_stroke(cr);
        break;
      }
      case Kind::kPolygon:
        path(cr, op.pts);
        cairo_close_path(cr);
        set_color(cr, op.color, op.alpha);
        cairo_fill(cr);
        break;
      case Kind::kRect:
        cairo_rectangle(cr, op.a, op.b, op.c, op.d);
        set_color(cr, op.color, op.alpha);
        cairo_fill(cr);
        break;
      case Kind::kCircle:
        cairo_new_sub_path(cr);
        cairo_arc(cr, op.a, op.b, op.c, 0, 2 * std::numbers::pi);
        set_color(cr, op.color, op.alpha);
        cairo_fill(cr);
        break;
      case Kind::kText:
        draw_text(cr, op.a, op.b, op.text, op.c, op.color, op.h, op.v, op.vertical, op.bold);
        break;
    }
  }
}

std::string Figure::svg() const {
  std::string out;
  cairo_surface_t* surface = cairo_svg_surface_create_for_stream(append, &out, width_, height_);
  cairo_svg_surface_set_document_unit(surface, CAIRO_SVG_UNIT_PX);
  cairo_t* cr = cairo_create(surface);
  impl_->replay(cr);
  const cairo_status_t drawn = cairo_status(cr);
  cairo_destroy(cr);
  cairo_surface_finish(surface);
  const cairo_status_t written = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  check(drawn, "SVG drawing failed");
  check(written, "SVG writing failed");
  return out;
}

std::string Figure::png() const {
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width_, height_);
  cairo_t* cr = cairo_create(surface);
  impl_->replay(cr);
  const cairo_status_t drawn = cairo_status(cr);
  cairo_destroy(cr);
  std::string out;
  const cairo_status_t written = drawn == CAIRO_STATUS_SUCCESS
                                     ? cairo_surface_write_to_png_stream(surface, append, &out)
                                     : drawn;
  cairo_surface_destroy(surface);
  check(drawn, "PNG drawing failed");
  check(written, "PNG encoding failed");
  return out;
}

void Figure::save_png(const fs::path& file) const { write_text_atomic(file, png()); }

void Figure::save_svg(const fs::path& file) const { write_text_atomic(file, svg()); }

void Figure::save(const fs::path& base) const {
  save_svg(fs::path(base.string() + ".svg"));
  save_png(fs::path(base.string() + ".png"));
}

// ---------------------------------------------------------------------------------------------
// Axes.

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return ticks;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (double t = first; t <= hi + step * 1e-9; t += step) {
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  }
  return ticks;
}

std::string tick_label(double value, double step) {
  int decimals = 0;
  if (step > 0 && step < 1) {
    decimals = static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
    if (std::abs(step * std::pow(10, decimals) - std::round(step * std::pow(10, decimals))) > 1e-6)
      ++decimals;
  }
  char buf[32];
  if (std::abs(value) >= 1e5 || (std::abs(value) > 0 && std::abs(value) < 1e-4)) {
    std::snprintf(buf, sizeof buf, "%.1e", value);
  } else {
    std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  }
  std::string s = buf;
  if (s == "-0" || s == "-0.0" || s == "-0.00") s = s.substr(1);
  return s;
}

void Axes::nice_y(int target) {
  if (!(yhi_ > ylo_)) {
    const double c = ylo_;
    const double pad = std::abs(c) > 0 ? std::abs(c) * 0.1 : 1.0;
    ylo_ = c - pad;
    yhi_ = c + pad;
  }
  yticks_ = nice_ticks(ylo_, yhi_, target);
  if (yticks_.size() >= 2) {
    const double step = yticks_[1] - yticks_[0];
    if (yticks_.front() > ylo_ + 1e-12) yticks_.insert(yticks_.begin(), yticks_.front() - step);
    if (yticks_.back() < yhi_ - 1e-12) yticks_.push_back(yticks_.back() + step);
    ylo_ = yticks_.front();
    yhi_ = yticks_.back();
  }
}

void Axes::draw(Canvas& c, const std::string& title, const std::string& xlabel,
                const std::string& ylabel, const std::vector<std::string>& categories) const {
  const Color grid = hex(0xe6e6e6), frame = hex(0x555555), ink = hex(0x222222);
  const double font = 12;
  c.fill_rect(x_, y_, w_, h_, hex(0xfbfbfb), 1.0);
  // y grid and ticks
  std::vector<double> yt = yticks_.empty() ? nice_ticks(ylo_, yhi_, 5) : yticks_;
  const double ystep = yt.size() >= 2 ? yt[1] - yt[0] : 1.0;
  for (double t : yt) {
    const double y = py(t);
    if (y < y_ - 0.5 || y > y_ + h_ + 0.5) continue;
    c.line(x_, y, x_ + w_, y, {grid, 1.0});
    c.line(x_ - 4, y, x_, y, {frame, 1.0});
    c.text(x_ - 7, y, tick_label(t, ystep), font, ink, HAlign::kRight, VAlign::kMiddle);
  }
  // x ticks
  if (categories.empty()) {
    const auto xt = nice_ticks(xlo_, xhi_, std::max(3, static_cast<int>(w_ / 70)));
    const double xstep = xt.size() >= 2 ? xt[1] - xt[0] : 1.0;
    for (double t : xt) {
      const double x = px(t);
      c.line(x, y_, x, y_ + h_, {grid, 1.0});
      c.line(x, y_ + h_, x, y_ + h_ + 4, {frame, 1.0});
      c.text(x, y_ + h_ + 7, tick_label(t, xstep), font, ink, HAlign::kCenter, VAlign::kTop);
    }
  } else {
    for (std::size_t i = 0; i < categories.size(); ++i) {
      const double x = px(static_cast<double>(i));
      c.line(x, y_ + h_, x, y_ + h_ + 4, {frame, 1.0});
      c.text(x, y_ + h_ + 7, categories[i], font + 1, ink, HAlign::kCenter, VAlign::kTop, false,
             true);
    }
  }
  // frame
  c.polyline({{x_, y_}, {x_ + w_, y_}, {x_ + w_, y_ + h_}, {x_, y_ + h_}, {x_, y_}}, {frame, 1.0});
  if (!title.empty()) {
    c.text(x_ + w_ / 2, y_ - 9, title, font + 2, ink, HAlign::kCenter, VAlign::kBottom, false,
           true);
  }
  if (!xlabel.empty()) {
    c.text(x_ + w_ / 2, y_ + h_ + 26, xlabel, font, ink, HAlign::kCenter, VAlign::kTop);
  }
  if (!ylabel.empty()) {
    double widest = 0;
    for (double t : yt) widest = std::max(widest, c.text_width(tick_label(t, ystep), font));
    c.text(x_ - 14 - widest, y_ + h_ / 2, ylabel, font, ink, HAlign::kCenter, VAlign::kBottom,
           true);
  }
}

std::vector<Point> Axes::map(const std::vector<double>& xs, const std::vector<double>& ys) const {
  std::vector<Point> out;
  const std::size_t n = std::min(xs.size(), ys.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(ys[i])) continue;
    const double y = std::clamp(ys[i], ylo_, yhi_);
    out.push_back({px(xs[i]), py(y)});
  }
  return out;
}

}  // namespace cubedagger::study::plot
