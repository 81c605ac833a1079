#pragma once
// The consensus weights: one bar per agent candidate and one for the expert, under a banner that
// says who is steering (the expert's share of the executed action, or for the switching rules,
// whose action runs).

#include <QWidget>
#include <vector>

#include "cubedagger/types.hpp"

namespace cubedagger::ui {

class WeightBars : public QWidget {
  Q_OBJECT
 public:
  explicit WeightBars(QWidget* parent = nullptr);
  /// `weights` has K+1 entries, the last the expert's. `has_expert` false greys the expert bar.
  void set_step(const Vec& weights, bool has_expert, ActionSource source, bool stopped);
  void clear();
  QSize sizeHint() const override { return {420, 230}; }
  QSize minimumSizeHint() const override { return {300, 180}; }

  /// What the banner says, e.g. "EXPERT 83 %" (for tests and the accessible name).
  QString steering_text() const { return steering_; }
  const Vec& weights() const { return weights_; }
  /// Repaints since construction (the GUI frame-rate figure counts these).
  std::int64_t paints() const { return paints_; }

 protected:
  void paintEvent(QPaintEvent*) override;

 private:
  // The parts paintEvent draws top to bottom (`heads` = K, the expert's weight is weights_[K]).
  void draw_banner(QPainter& p, const QRectF& bannerRect, int heads);
  void draw_composition(QPainter& p, const QRectF& compRect, int heads);
  void draw_bars(QPainter& p, const QRectF& plot, int heads, const QFont& small, double labelH);

  Vec weights_;
  std::vector<int> shown_;  // the weights as drawn, in hundredths of a percent
  bool has_expert_ = false, stopped_ = false, valid_ = false;
  ActionSource source_ = ActionSource::kExpert;
  QString steering_;
  std::int64_t paints_ = 0;
};

}  // namespace cubedagger::ui
