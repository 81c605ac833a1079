#pragma once
// One action dimension i: the live p_i and rho_i readout with a short p_i history, and a trace of
// the expert's action, the agent candidates and the executed action a^c over the last seconds.

#include <QImage>
#include <QPolygonF>
#include <QWidget>
#include <utility>

#include "cubedagger/ui/history.hpp"

namespace cubedagger::ui {

class DimensionStrip : public QWidget {
  Q_OBJECT
 public:
  DimensionStrip(int dimension, const StepHistory* history, QWidget* parent = nullptr);
  void set_label(const QString& label) { label_ = label; }
  /// Re-read the newest values of the history (call after it changed).
  void refresh();
  QSize sizeHint() const override { return {640, 104}; }
  QSize minimumSizeHint() const override { return {360, 80}; }

  int dimension() const { return dim_; }
  QString p_text() const { return p_text_; }
  QString rho_text() const { return rho_text_; }
  /// Samples the trace showed in the last paint (for tests).
  int drawn_samples() const { return drawn_; }
  /// Times the whole trace was drawn from the history, and the readout redrawn (for tests: a
  /// new step adds its segment to the cached trace, it does not redraw it).
  int trace_full_draws() const { return full_draws_; }
  int readout_draws() const { return readout_draws_; }

 protected:
  void paintEvent(QPaintEvent*) override;
  void changeEvent(QEvent* e) override;

 private:
  void paint_readout(const QRectF& readout, qreal dpr);
  // The steps of paint_readout: the range of log10 p_i over the history (lo > hi: none), the
  // width of its labels, the sparkline's points, and the label, p and rho texts.
  std::pair<double, double> spark_range() const;
  void measure_range_labels(const QString& top, const QString& bottom, const QFont& small);
  QPolygonF spark_points(const QRectF& spark, double lo, double hi) const;
  void draw_readout_texts(QPainter& p, const QRectF& readout, const QFont& small) const;
  void update_trace(const QSizeF& size, qreal dpr);
  void draw_trace(QPainter& p, int first, double dx, double height) const;

  int dim_;
  const StepHistory* history_;
  QString label_, p_text_, rho_text_;
  int drawn_ = 0, full_draws_ = 0, readout_draws_ = 0;

  // The readout (label, p, rho, sparkline) as last drawn, and what it showed.
  QImage readout_;
  QPolygonF spark_line_;
  QString readout_key_;
  QString label_top_, label_bottom_;  // the sparkline's range labels and their measured width
  QFont label_font_;
  double label_width_ = 0;

  // The trace drawn in a wide image in steps: sample s sits at x = s * dx - x0_ (device pixels),
  // so a new step only adds its segments at the right and the view scrolls by picking the
  // window to show; the image shifts left when the newest sample nears its right edge.
  QImage trace_;
  double x0_ = 0;                   // device pixels, integral
  std::int64_t trace_serial_ = -1;  // the newest sample drawn into trace_
  std::int64_t trace_generation_ = -1;
  int trace_heads_ = -1, trace_width_ = 0;
};

/// Formats p_i for display: "1.00" .. "999", then "1.2e4"; "inf" above 1e6.
QString format_p(double p);

}  // namespace cubedagger::ui
