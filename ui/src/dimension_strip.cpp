#include "cubedagger/ui/dimension_strip.hpp"

#include <QPainter>
#include <QPainterPath>
#include <algorithm>
#include <cmath>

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

void DimensionStrip::paintEvent(QPaintEvent*) {
  // Frames, grid and the candidates are drawn without antialiasing (crisp 1 px lines, and far
  // cheaper); only the two series on top and the sparkline are antialiased.
  QPainter p(this);
  p.fillRect(rect(), palette().window());
  const QRectF area = QRectF(rect()).adjusted(4, 3, -4, -3);
  const double readoutW = 150;
  const QRectF readout(area.left(), area.top(), readoutW, area.height());
  const QRectF trace(area.left() + readoutW + 8, area.top(), area.width() - readoutW - 8,
                     area.height());

  // Readout: label, p_i, rho_i, and the sparkline of log10 p_i (1 .. 1e3).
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
  QFont small = theme::mono(int(font().pointSizeF() * 0.9));
  p.setFont(small);
  p.setPen(theme::text_dim());
  p.drawText(readout.adjusted(6, readout.height() * 0.40, -6, 0), Qt::AlignRight | Qt::AlignTop,
             QStringLiteral("rho ") + rho_text_);
  // The p_i history on a log scale fitted to what it shows (at least a factor of 2, so that a
  // steady p stays readable), with its range written beside it.
  const QRectF spark_box(readout.left() + 6, readout.top() + readout.height() * 0.62,
                         readout.width() - 12, readout.height() * 0.36);
  const int n = history_->size();
  if (n >= 2) {
    double lo = 1e300, hi = -1e300;
    for (int i = 0; i < n; ++i) {
      const auto& s = history_->at(i);
      if (s.p.size() <= dim_ || !std::isfinite(s.p[dim_])) continue;
      const double v = std::log10(std::clamp(s.p[dim_], 1.0, 1e6));
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (lo <= hi) {
      const double min_span = std::log10(2.0);
      if (hi - lo < min_span) {
        const double mid = 0.5 * (hi + lo);
        lo = std::max(0.0, mid - min_span / 2);
        hi = lo + min_span;
      }
      p.setFont(small);
      const QFontMetricsF sm(small);
      const QString top = format_p(std::pow(10.0, hi)), bottom = format_p(std::pow(10.0, lo));
      const double labelW = std::max(sm.horizontalAdvance(top), sm.horizontalAdvance(bottom)) + 4;
      const QRectF spark = spark_box.adjusted(labelW, 1, 0, -1);
      p.setPen(theme::text_dim());
      p.drawText(QRectF(spark_box.left(), spark_box.top() - 2, labelW - 3, sm.height()),
                 Qt::AlignRight | Qt::AlignTop, top);
      p.drawText(
          QRectF(spark_box.left(), spark_box.bottom() - sm.height() + 2, labelW - 3, sm.height()),
          Qt::AlignRight | Qt::AlignBottom, bottom);
      p.setPen(theme::grid());
      p.drawRect(spark);
      const double l2 = std::log10(2.0);  // p = 2: the arithmetic mean
      if (l2 > lo && l2 < hi) {
        const double y2 = spark.bottom() - spark.height() * (l2 - lo) / (hi - lo);
        p.drawLine(QPointF(spark.left(), y2), QPointF(spark.right(), y2));
      }
      QPolygonF line;
      line.reserve(n);
      for (int i = 0; i < n; ++i) {
        const auto& s = history_->at(i);
        if (s.p.size() <= dim_ || !std::isfinite(s.p[dim_])) continue;
        const double v = (std::log10(std::clamp(s.p[dim_], 1.0, 1e6)) - lo) / (hi - lo);
        line.append(QPointF(spark.left() + spark.width() * i / (n - 1),
                            spark.bottom() - v * spark.height()));
      }
      p.setPen(QPen(theme::agent_mean(), 1.4));
      p.setRenderHint(QPainter::Antialiasing, true);
      p.drawPolyline(simplified(line));
      p.setRenderHint(QPainter::Antialiasing, false);
    }
  }

  // Trace: candidates (thin blue), the expert (orange), a^c (thick dark) in [-1, 1].
  p.fillRect(trace, theme::panel());
  p.setPen(theme::grid());
  p.drawRect(trace);
  auto ymap = [&](double v) {
    return trace.center().y() - std::clamp(v, -1.05, 1.05) * trace.height() * 0.46;
  };
  for (double g : {-1.0, -0.5, 0.0, 0.5, 1.0}) {
    p.setPen(QPen(theme::grid(), g == 0.0 ? 1.4 : 1.0));
    p.drawLine(QPointF(trace.left(), ymap(g)), QPointF(trace.right(), ymap(g)));
  }
  drawn_ = 0;
  if (n >= 2) {
    const int cap = history_->capacity();
    auto xmap = [&](int i) {
      return trace.right() - trace.width() * double(n - 1 - i) / double(cap - 1);
    };
    const int heads = int(history_->newest().candidates.rows());
    // Candidates: plain polylines without antialiasing (K x 300 segments per frame is the
    // widget's main cost); the expert and a^c below are antialiased.
    p.setRenderHint(QPainter::Antialiasing, false);
    QPolygonF poly;
    poly.reserve(n);
    for (int k = 0; k < heads; ++k) {
      poly.clear();
      for (int i = 0; i < n; ++i) {
        const auto& s = history_->at(i);
        if (s.candidates.rows() <= k || s.candidates.cols() <= dim_) continue;
        poly.append(QPointF(xmap(i), ymap(s.candidates(k, dim_))));
      }
      // The candidate's colour at 43 % over the panel, opaque: no blending per pixel.
      const QColor c = theme::agent(k, heads), bg = theme::panel();
      const auto mix = [](int a, int b) { return (a * 110 + b * 145) / 255; };
      p.setPen(
          QPen(QColor(mix(c.red(), bg.red()), mix(c.green(), bg.green()), mix(c.blue(), bg.blue())),
               1.0));
      p.drawPolyline(simplified(poly));
    }
    p.setRenderHint(QPainter::Antialiasing, true);
    // A series is drawn as polylines (one per run of valid samples) without the points inside
    // level stretches, which change nothing on screen.
    auto series = [&](auto value, auto valid, const QPen& pen) {
      p.setPen(pen);
      QPolygonF run;
      run.reserve(n);
      for (int i = 0; i <= n; ++i) {
        if (i < n && valid(history_->at(i))) {
          run.append(QPointF(xmap(i), ymap(value(history_->at(i)))));
          continue;
        }
        if (run.size() >= 2) p.drawPolyline(simplified(run));
        run.clear();
      }
    };
    const int d = dim_;
    // a^c under a, so that both stay visible when the expert steers alone.
    series([d](const StepHistory::Sample& s) { return s.command[d]; },
           [d](const StepHistory::Sample& s) { return s.command.size() > d; },
           QPen(theme::executed(), 3.4));
    series([d](const StepHistory::Sample& s) { return s.expert[d]; },
           [d](const StepHistory::Sample& s) { return s.has_expert && s.expert.size() > d; },
           QPen(theme::expert(), 1.6));
    drawn_ = n;
  } else {
    p.setPen(theme::text_dim());
    p.drawText(trace, Qt::AlignCenter, tr("trace of a, the candidates and a^c"));
  }
}

}  // namespace cubedagger::ui
