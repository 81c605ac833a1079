#include "cubedagger/ui/weight_bars.hpp"

#include <QPainter>
#include <QPainterPath>
#include <algorithm>
#include <cmath>

#include "cubedagger/ui/theme.hpp"

namespace cubedagger::ui {

WeightBars::WeightBars(QWidget* parent) : QWidget(parent) {
  setObjectName("weightBars");
  setAttribute(Qt::WA_OpaquePaintEvent);
  steering_ = tr("waiting for the first step");
}

void WeightBars::clear() {
  valid_ = false;
  weights_.resize(0);
  steering_ = tr("waiting for the first step");
  update();
}

void WeightBars::set_step(const Vec& weights, bool has_expert, ActionSource source, bool stopped) {
  // Unchanged on screen (the expert steering alone, a paused episode, weights that moved by
  // less than a hundredth of a percent, a fraction of a pixel): nothing to redraw.
  bool same = valid_ && weights.size() == weights_.size() && has_expert == has_expert_ &&
              source == source_ && stopped == stopped_;
  shown_.resize(std::size_t(weights.size()));
  for (Eigen::Index k = 0; k < weights.size(); ++k) {
    const double v = weights[k];
    const int w = std::isfinite(v) ? int(std::lround(1e4 * std::clamp(v, 0.0, 1.0))) : -1;
    same = same && shown_[std::size_t(k)] == w;
    shown_[std::size_t(k)] = w;
  }
  weights_ = weights;
  if (same) return;
  has_expert_ = has_expert;
  source_ = source;
  stopped_ = stopped;
  valid_ = weights.size() >= 2;
  const int heads = int(weights.size()) - 1;
  const double expert_share = valid_ && has_expert ? weights[heads] : 0.0;
  if (stopped) {
    steering_ = tr("PROTECTIVE STOP  -  robot held where it is");
  } else if (source == ActionSource::kExpert) {
    steering_ = tr("EXPERT acting");
  } else if (source == ActionSource::kAgent) {
    steering_ = has_expert ? tr("AGENT acting") : tr("AGENT acting alone");
  } else if (source == ActionSource::kMixture) {
    steering_ = tr("MIXTURE  -  expert %1 %").arg(qRound(100 * expert_share));
  } else if (expert_share >= 0.5) {
    steering_ = tr("EXPERT steering  %1 %").arg(qRound(100 * expert_share));
  } else {
    steering_ = has_expert ? tr("AGENTS steering  %1 %").arg(qRound(100 * (1 - expert_share)))
                           : tr("AGENTS steering alone");
  }
  setAccessibleName(steering_);
  update();
}

void WeightBars::paintEvent(QPaintEvent*) {
  ++paints_;
  QPainter p(this);  // antialiased only for the banner's round corners
  p.fillRect(rect(), palette().window());
  const QRectF area = QRectF(rect()).adjusted(6, 4, -6, -4);
  const int heads = valid_ ? int(weights_.size()) - 1 : 0;
  const QRectF bannerRect(area.left(), area.top(), area.width(), 34);
  draw_banner(p, bannerRect, heads);
  const QRectF compRect(area.left(), bannerRect.bottom() + 6, area.width(), 12);
  draw_composition(p, compRect, heads);

  // Bars.
  QFont small = font();
  small.setPointSizeF(small.pointSizeF() * 0.85);
  p.setFont(small);
  const QFontMetricsF fm(small);
  const double labelH = fm.height() + 4;
  const double axisW = fm.horizontalAdvance("100%") + 6;
  const QRectF plot(area.left() + axisW, compRect.bottom() + 8 + labelH, area.width() - axisW,
                    area.bottom() - compRect.bottom() - 8 - 2 * labelH);
  p.fillRect(plot, theme::panel());
  p.setPen(theme::grid());
  for (int g = 0; g <= 4; ++g) {
    const double y = plot.bottom() - plot.height() * g / 4.0;
    p.drawLine(QPointF(plot.left(), y), QPointF(plot.right(), y));
    p.setPen(theme::text_dim());
    p.drawText(QRectF(area.left(), y - labelH / 2, axisW - 4, labelH),
               Qt::AlignRight | Qt::AlignVCenter, QStringLiteral("%1%").arg(g * 25));
    p.setPen(theme::grid());
  }
  if (!valid_) {
    p.setPen(theme::text_dim());
    p.drawText(plot, Qt::AlignCenter, tr("no step yet: start an episode"));
    return;
  }
  draw_bars(p, plot, heads, small, labelH);
}

// Banner: who is steering, in the colour of who has the larger share (red when stopped).
void WeightBars::draw_banner(QPainter& p, const QRectF& bannerRect, int heads) {
  const double expert_share = valid_ && has_expert_
                                  ? (source_ == ActionSource::kExpert  ? 1.0
                                     : source_ == ActionSource::kAgent ? 0.0
                                                                       : weights_[heads])
                                  : 0.0;
  QColor banner = theme::text_dim();
  if (stopped_) {
    banner = theme::stop();
  } else if (valid_) {
    banner = expert_share >= 0.5 ? theme::expert() : theme::agent_mean();
  }
  QPainterPath bp;
  bp.addRoundedRect(bannerRect, 5, 5);
  p.setRenderHint(QPainter::Antialiasing, true);
  p.fillPath(bp, banner);
  p.setRenderHint(QPainter::Antialiasing, false);
  QFont bf = font();
  bf.setBold(true);
  bf.setPointSizeF(bf.pointSizeF() * 1.35);
  p.setFont(bf);
  p.setPen(Qt::white);
  p.drawText(bannerRect, Qt::AlignCenter, steering_);
}

// Composition of a^c: one segment per candidate, the expert's last.
void WeightBars::draw_composition(QPainter& p, const QRectF& compRect, int heads) {
  p.setPen(Qt::NoPen);
  p.fillRect(compRect, theme::grid());
  if (!valid_) return;
  double x = compRect.left();
  for (int k = 0; k <= heads; ++k) {
    const double w = std::clamp(weights_[k], 0.0, 1.0) * compRect.width();
    p.fillRect(QRectF(x, compRect.top(), w, compRect.height()),
               k == heads ? theme::expert() : theme::agent(k, heads));
    x += w;
  }
}

// One bar per candidate and the expert's (grey when there is none), its percentage above it and
// its name below.
void WeightBars::draw_bars(QPainter& p, const QRectF& plot, int heads, const QFont& small,
                           double labelH) {
  const int n = heads + 1;
  const double slot = plot.width() / n;
  const double barW = std::max(4.0, slot * 0.68);
  for (int k = 0; k < n; ++k) {
    const bool isExpert = k == heads;
    const double w = std::clamp(weights_[k], 0.0, 1.0);
    const double cx = plot.left() + slot * (k + 0.5);
    const QRectF bar(cx - barW / 2, plot.bottom() - w * plot.height(), barW, w * plot.height());
    QColor c = isExpert ? theme::expert() : theme::agent(k, heads);
    if (isExpert && !has_expert_) c = theme::grid();
    p.fillRect(bar, c);
    p.setPen(theme::executed());
    p.drawText(QRectF(cx - slot / 2, bar.top() - labelH, slot, labelH),
               Qt::AlignCenter | Qt::AlignBottom, QString::number(qRound(100 * w)));
    QFont lf = small;
    lf.setBold(isExpert);
    p.setFont(lf);
    p.setPen(isExpert ? theme::expert() : theme::text_dim());
    p.drawText(QRectF(cx - slot / 2, plot.bottom() + 2, slot, labelH), Qt::AlignCenter,
               isExpert ? tr("Expert") : QStringLiteral("A%1").arg(k + 1));
    p.setFont(small);
  }
}

}  // namespace cubedagger::ui
