#include "cubedagger/ui/dimension_strip.hpp"

#include <QEvent>
#include <QPainter>
#include <QPainterPath>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "cubedagger/ui/theme.hpp"

namespace cubedagger::ui {

QString format_p(double p) {
  if (!std::isfinite(p)) return QStringLiteral("-");
  if (p >= 1e6) return QStringLiteral("inf");
  if (p >= 1000) return QString::number(p, 'e', 1);
  if (p >= 100) return QString::number(p, 'f', 0);
  return QString::number(p, 'f', 2);
}

namespace {

// `line` without the points inside level stretches (within a quarter pixel of both neighbours'
// height): the same picture with far fewer segments to stroke when an action holds still.
QPolygonF simplified(const QPolygonF& line) {
  if (line.size() < 3) return line;
  QPolygonF out;
  out.reserve(line.size());
  out.append(line.front());
  for (qsizetype i = 1; i + 1 < line.size(); ++i) {
    const double y = line[i].y();
    if (std::abs(y - out.back().y()) < 0.25 && std::abs(line[i + 1].y() - y) < 0.25) continue;
    out.append(line[i]);
  }
  out.append(line.back());
  return out;
}

}  // namespace

DimensionStrip::DimensionStrip(int dimension, const StepHistory* history, QWidget* parent)
    : QWidget(parent), dim_(dimension), history_(history) {
  setObjectName(QStringLiteral("dimension%1").arg(dimension));
  label_ = QStringLiteral("a%1").arg(dimension + 1);
  setAttribute(Qt::WA_OpaquePaintEvent);
  p_text_ = rho_text_ = QStringLiteral("-");
}

void DimensionStrip::refresh() {
  if (history_->size() > 0) {
    const auto& s = history_->newest();
    if (s.p.size() > dim_) {
      p_text_ = format_p(s.p[dim_]);
      rho_text_ = QString::number(s.rho[dim_], 'f', 3);
    }
  }
  update();
}

namespace {

constexpr double kTraceScale = 0.46;  // |v| = 1 reaches 46 % of the trace's height from its middle

double trace_y(double v, double height) {
  return height / 2 - std::clamp(v, -1.05, 1.05) * height * kTraceScale;
}

void draw_grid(QPainter& p, double left, double right, double height) {
  for (double g : {-1.0, -0.5, 0.0, 0.5, 1.0}) {
    p.setPen(QPen(theme::grid(), g == 0.0 ? 1.4 : 1.0));
    p.drawLine(QPointF(left, trace_y(g, height)), QPointF(right, trace_y(g, height)));
  }
}

// Resolution of text drawn into an image as on the widget.
void match_dpi(QImage& image, const QWidget& w) {
  image.setDotsPerMeterX(qRound(w.logicalDpiX() / 0.0254));
  image.setDotsPerMeterY(qRound(w.logicalDpiY() / 0.0254));
}

}  // namespace

namespace {

// The sparkline of log10 p_i in the readout: its box (with the range's labels at its left), the
// plot inside it, the range and the line.
struct Sparkline {
  QRectF box, plot;
  QString top, bottom;
  double lo, hi;
  const QPolygonF& line;
};

void draw_sparkline(QPainter& p, const Sparkline& s, const QFont& small) {
  const QFontMetricsF sm(small);
  const double labelW = s.plot.left() - s.box.left();
  p.drawText(QRectF(s.box.left(), s.box.top() - 2, labelW - 3, sm.height()),
             Qt::AlignRight | Qt::AlignTop, s.top);
  p.drawText(QRectF(s.box.left(), s.box.bottom() - sm.height() + 2, labelW - 3, sm.height()),
             Qt::AlignRight | Qt::AlignBottom, s.bottom);
  p.setPen(theme::grid());
  p.drawRect(s.plot);
  const double l2 = std::log10(2.0);  // p = 2: the arithmetic mean
  if (l2 > s.lo && l2 < s.hi) {
    const double y2 = s.plot.bottom() - s.plot.height() * (l2 - s.lo) / (s.hi - s.lo);
    p.drawLine(QPointF(s.plot.left(), y2), QPointF(s.plot.right(), y2));
  }
  p.setPen(QPen(theme::agent_mean(), 1.4));
  p.setRenderHint(QPainter::Antialiasing, true);
  p.drawPolyline(s.line);
}

}  // namespace

std::pair<double, double> DimensionStrip::spark_range() const {
  const int n = history_->size();
  double lo = 1e300, hi = -1e300;
  if (n >= 2) {
    for (int i = 0; i < n; ++i) {
      const auto& s = history_->at(i);
      if (s.p.size() <= dim_ || !std::isfinite(s.p[dim_])) continue;
      const double v = std::log10(std::clamp(s.p[dim_], 1.0, 1e6));
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (lo <= hi) {
    const double min_span = std::log10(2.0);
    if (hi - lo < min_span) {
      const double mid = 0.5 * (hi + lo);
      lo = std::max(0.0, mid - min_span / 2);
      hi = lo + min_span;
    }
  }
  return {lo, hi};
}

void DimensionStrip::measure_range_labels(const QString& top, const QString& bottom,
                                          const QFont& small) {
  if (top == label_top_ && bottom == label_bottom_ && small == label_font_) return;
  // Measured when the range's labels change (text shaping is the costly part of a frame).
  const QFontMetricsF sm(small);
  label_top_ = top;
  label_bottom_ = bottom;
  label_font_ = small;
  label_width_ = std::max(sm.horizontalAdvance(top), sm.horizontalAdvance(bottom)) + 4;
}

QPolygonF DimensionStrip::spark_points(const QRectF& spark, double lo, double hi) const {
  const int n = history_->size();
  QPolygonF points;
  points.reserve(n);
  for (int i = 0; i < n; ++i) {
    const auto& s = history_->at(i);
    if (s.p.size() <= dim_ || !std::isfinite(s.p[dim_])) continue;
    const double v = (std::log10(std::clamp(s.p[dim_], 1.0, 1e6)) - lo) / (hi - lo);
    points.append(
        QPointF(spark.left() + spark.width() * i / (n - 1), spark.bottom() - v * spark.height()));
  }
  return simplified(points);
}

void DimensionStrip::draw_readout_texts(QPainter& p, const QRectF& readout,
                                        const QFont& small) const {
  p.fillRect(readout, theme::panel());
  p.setPen(theme::grid());
  p.drawRect(readout);
  QFont f = font();
  f.setBold(true);
  p.setFont(f);
  p.setPen(theme::executed());
  p.drawText(readout.adjusted(6, 2, -4, 0), Qt::AlignLeft | Qt::AlignTop, label_);
  QFont big = theme::mono(int(font().pointSizeF() * 1.45));
  big.setBold(true);
  p.setFont(big);
  p.drawText(readout.adjusted(34, 0, -6, 0).adjusted(0, 0, 0, -readout.height() * 0.55),
             Qt::AlignRight | Qt::AlignVCenter, QStringLiteral("p ") + p_text_);
  p.setFont(small);
  p.setPen(theme::text_dim());
  p.drawText(readout.adjusted(6, readout.height() * 0.40, -6, 0), Qt::AlignRight | Qt::AlignTop,
             QStringLiteral("rho ") + rho_text_);
}

void DimensionStrip::paint_readout(const QRectF& readout, qreal dpr) {
  // What the readout shows: the texts and the sparkline of log10 p_i (1 .. 1e6) on a log scale
  // fitted to what it shows (at least a factor of 2, so that a steady p stays readable), with
  // its range written beside it. It is redrawn only when one of them changed.
  const QFont small = theme::mono(int(font().pointSizeF() * 0.9));
  const QRectF spark_box(readout.left() + 6, readout.top() + readout.height() * 0.62,
                         readout.width() - 12, readout.height() * 0.36);
  QString top, bottom;
  QRectF spark;
  QPolygonF line;
  const auto [lo, hi] = spark_range();
  if (lo <= hi) {
    top = format_p(std::pow(10.0, hi));
    bottom = format_p(std::pow(10.0, lo));
    measure_range_labels(top, bottom, small);
    spark = spark_box.adjusted(label_width_, 1, 0, -1);
    line = spark_points(spark, lo, hi);
  }
  const QSize px(int(std::ceil((readout.width() + 1) * dpr)),
                 int(std::ceil((readout.height() + 1) * dpr)));
  QString key = label_ + QChar('\n') + p_text_ + QChar('\n') + rho_text_ + QChar('\n') + top +
                QChar('\n') + bottom;
  if (!readout_.isNull() && readout_.size() == px && readout_.devicePixelRatio() == dpr &&
      key == readout_key_ && line == spark_line_)
    return;
  readout_key_ = std::move(key);
  spark_line_ = line;
  ++readout_draws_;
  if (readout_.size() != px || readout_.devicePixelRatio() != dpr) {
    readout_ = QImage(px, QImage::Format_RGB32);
    readout_.setDevicePixelRatio(dpr);
    match_dpi(readout_, *this);
  }
  readout_.fill(palette().window().color());
  QPainter p(&readout_);
  p.translate(-readout.topLeft());
  draw_readout_texts(p, readout, small);
  if (top.isEmpty()) return;
  draw_sparkline(p, Sparkline{spark_box, spark, top, bottom, lo, hi, line}, small);
}

void DimensionStrip::draw_trace(QPainter& p, int first, double dx, double height) const {
  // Candidates (thin, without antialiasing, in their colour at 43 % over the panel, opaque: no
  // blending per pixel), then a^c (thick dark) under the expert's a (orange), antialiased. A
  // series is one polyline per run of valid samples.
  const int n = history_->size();
  const qreal dpr = trace_.devicePixelRatio();
  auto x_of = [&](const StepHistory::Sample& s) { return (double(s.serial) * dx - x0_) / dpr; };
  QPolygonF run;
  run.reserve(n - first);
  auto series = [&](auto value, const QPen& pen) {
    p.setPen(pen);
    run.clear();
    for (int i = first; i <= n; ++i) {
      if (i < n) {
        const auto& s = history_->at(i);
        const double v = value(s);
        if (std::isfinite(v)) {
          run.append(QPointF(x_of(s), trace_y(v, height)));
          continue;
        }
      }
      if (run.size() >= 2) p.drawPolyline(run);
      run.clear();
    }
  };
  const int d = dim_;
  const double none = std::numeric_limits<double>::quiet_NaN();
  p.setRenderHint(QPainter::Antialiasing, false);
  const QColor bg = theme::panel();
  const auto mix = [](int a, int b) { return (a * 110 + b * 145) / 255; };
  for (int k = 0; k < trace_heads_; ++k) {
    const QColor c = theme::agent(k, trace_heads_);
    series(
        [k, d, none](const StepHistory::Sample& s) {
          return s.candidates.rows() > k && s.candidates.cols() > d ? s.candidates(k, d) : none;
        },
        QPen(QColor(mix(c.red(), bg.red()), mix(c.green(), bg.green()), mix(c.blue(), bg.blue())),
             1.0));
  }
  p.setRenderHint(QPainter::Antialiasing, true);
  series([d, none](
             const StepHistory::Sample& s) { return s.command.size() > d ? s.command[d] : none; },
         QPen(theme::executed(), 3.4));
  series(
      [d, none](const StepHistory::Sample& s) {
        return s.has_expert && s.expert.size() > d ? s.expert[d] : none;
      },
      QPen(theme::expert(), 1.6));
}

void DimensionStrip::update_trace(const QSizeF& size, qreal dpr) {
  const int n = history_->size();
  const auto& newest = history_->newest();
  const double width = size.width() * dpr;  // device pixels
  const double dx = width / double(history_->capacity() - 1);
  const int height = int(std::ceil(size.height() * dpr));
  // Room on both sides of a new segment for the thick line's half width and its antialiasing.
  const int pad = int(std::ceil(2 * dpr)) + 2;
  const int image_width = int(std::ceil(2 * width)) + 2 * pad + 16;
  const int heads = int(newest.candidates.rows());
  const bool full = trace_.isNull() || trace_.width() != image_width || trace_.height() != height ||
                    trace_.devicePixelRatio() != dpr ||
                    trace_generation_ != history_->generation() || heads != trace_heads_ ||
                    trace_serial_ < history_->at(0).serial || trace_serial_ > newest.serial;
  const double h = size.height();
  if (full) {
    ++full_draws_;
    if (trace_.width() != image_width || trace_.height() != height ||
        trace_.devicePixelRatio() != dpr) {
      trace_ = QImage(image_width, height, QImage::Format_RGB32);
      trace_.setDevicePixelRatio(dpr);
    }
    trace_generation_ = history_->generation();
    trace_heads_ = heads;
    // The newest sample 8 px right of the middle: half the image is room for new steps.
    x0_ = std::floor(double(newest.serial) * dx) - std::ceil(width) - 8;
    trace_.fill(theme::panel());
    QPainter p(&trace_);
    draw_grid(p, 0, image_width / dpr, h);
    draw_trace(p, 0, dx, h);
    trace_serial_ = newest.serial;
    return;
  }
  if (trace_serial_ == newest.serial) return;
  QPainter p(&trace_);
  if (double(newest.serial) * dx - x0_ + pad + 2 > image_width) {
    // Shift the image left (the window shown keeps its place among the samples) and clear the
    // freed columns.
    const int shift = int(std::floor(double(newest.serial) * dx - x0_)) - int(std::ceil(width)) - 8;
    p.end();
    for (int y = 0; y < trace_.height(); ++y) {
      auto* row = reinterpret_cast<QRgb*>(trace_.scanLine(y));
      std::memmove(row, row + shift, std::size_t(image_width - shift) * sizeof(QRgb));
    }
    x0_ += shift;
    p.begin(&trace_);
    const QRectF freed((image_width - shift) / dpr, 0, shift / dpr, height / dpr);
    p.fillRect(freed, theme::panel());
    p.setClipRect(freed);
    draw_grid(p, freed.left(), freed.right(), h);
    p.setClipping(false);
  }
  // Redraw the columns from the last drawn sample to the newest, with every segment that
  // reaches into them, in the order of a full drawing.
  const int last = n - 1 - int(newest.serial - trace_serial_);
  const double left = std::floor(double(trace_serial_) * dx - x0_) - pad;
  const double right = std::ceil(double(newest.serial) * dx - x0_) + pad;
  const QRectF clip(left / dpr, 0, (right - left) / dpr, height / dpr);
  p.setClipRect(clip);
  p.fillRect(clip, theme::panel());
  draw_grid(p, clip.left(), clip.right(), h);
  draw_trace(p, std::max(0, last - int(std::ceil(2 * pad / dx)) - 1), dx, h);
  trace_serial_ = newest.serial;
}

void DimensionStrip::changeEvent(QEvent* e) {
  // Another font or palette: the cached readout and trace are drawn anew.
  if (e->type() == QEvent::FontChange || e->type() == QEvent::PaletteChange) {
    readout_ = QImage();
    trace_ = QImage();
    label_font_ = QFont();
    label_top_.clear();
    update();
  }
  QWidget::changeEvent(e);
}

void DimensionStrip::paintEvent(QPaintEvent*) {
  QPainter p(this);
  const qreal dpr = devicePixelRatioF();
  const QRectF area = QRectF(rect()).adjusted(4, 3, -4, -3);
  const double readoutW = 150;
  const QRectF readout(area.left(), area.top(), readoutW, area.height());
  const QRectF trace(area.left() + readoutW + 8, area.top(), area.width() - readoutW - 8,
                     area.height());
  // The background where the readout and the trace do not cover it.
  const QColor window = palette().window().color();
  p.fillRect(QRectF(0, 0, width(), area.top()), window);
  p.fillRect(QRectF(0, area.bottom() + 1, width(), height() - area.bottom() - 1), window);
  p.fillRect(QRectF(0, area.top(), area.left(), area.height() + 1), window);
  p.fillRect(QRectF(readout.right() + 1, area.top(), trace.left() - readout.right() - 1,
                    area.height() + 1),
             window);
  p.fillRect(QRectF(trace.right() + 1, area.top(), width() - trace.right() - 1, area.height() + 1),
             window);
  paint_readout(readout, dpr);
  p.drawImage(readout.topLeft(), readout_);

  // Trace: candidates (thin blue), the expert (orange), a^c (thick dark) in [-1, 1]; drawn into
  // the cached image step by step and shown through a window that ends at the newest sample.
  const int n = history_->size();
  drawn_ = 0;
  if (n >= 2 && trace.width() > 1 && trace.height() > 1) {
    update_trace(trace.size(), dpr);
    const double width = trace.width() * dpr;
    const double dx = width / double(history_->capacity() - 1);
    const double src = std::round(double(history_->newest().serial) * dx - width - x0_);
    p.drawImage(trace, trace_, QRectF(src, 0, width, trace.height() * dpr));
    drawn_ = n;
  } else {
    p.fillRect(trace, theme::panel());
    p.save();
    p.translate(0, trace.top());
    draw_grid(p, trace.left(), trace.right(), trace.height());
    p.restore();
    p.setPen(theme::text_dim());
    p.drawText(trace, Qt::AlignCenter, tr("trace of a, the candidates and a^c"));
  }
  // The frame (as drawRect with a 1 px pen would draw it, in four fills).
  const QColor grid = theme::grid();
  p.fillRect(QRectF(trace.left(), trace.top(), trace.width() + 1, 1), grid);
  p.fillRect(QRectF(trace.left(), trace.bottom(), trace.width() + 1, 1), grid);
  p.fillRect(QRectF(trace.left(), trace.top(), 1, trace.height() + 1), grid);
  p.fillRect(QRectF(trace.right(), trace.top(), 1, trace.height() + 1), grid);
}

}  // namespace cubedagger::ui
