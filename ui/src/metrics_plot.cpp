#include "cubedagger/ui/metrics_plot.hpp"

#include <QPainter>
#include <QPainterPath>
#include <algorithm>
#include <cmath>
#include <optional>

#include "cubedagger/ui/theme.hpp"

namespace cubedagger::ui {

MetricsPlot::MetricsPlot(QWidget* parent) : QWidget(parent) {
  setObjectName("metricsPlot");
  setAttribute(Qt::WA_OpaquePaintEvent);
}

void MetricsPlot::set_episodes(
    std::shared_ptr<const std::vector<session::EpisodeSummary>> episodes) {
  if (episodes == episodes_) return;
  episodes_ = std::move(episodes);
  update();
}

void MetricsPlot::set_current(bool active, std::int64_t episode, double score, double diff,
                              bool evaluation) {
  current_active_ = active;
  current_episode_ = episode;
  current_score_ = score;
  current_diff_ = diff;
  current_eval_ = evaluation;
  update();
}

QString MetricsPlot::evaluation_text() const {
  if (!episodes_) return {};
  const session::EpisodeSummary* last = nullptr;
  int n = 0;
  for (const auto& e : *episodes_) {
    if (!e.evaluation) continue;
    last = &e;
    ++n;
  }
  if (!last) return {};
  return tr("agent alone, episode %1: score %2 (evaluation %3)")
      .arg(last->episode)
      .arg(last->score, 0, 'g', 4)
      .arg(n);
}

void MetricsPlot::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.fillRect(rect(), palette().window());
  const QRectF a = QRectF(rect()).adjusted(4, 2, -6, -2);
  const double h = a.height() / 2;
  draw_panel(p, QRectF(a.left(), a.top(), a.width(), h - 4), tr("|a - a^c| per episode"), false);
  const QRectF lower(a.left(), a.top() + h + 4, a.width(), h - 4);
  draw_panel(p, lower, tr("Score per episode"), true);
}

namespace {

// One marker of a panel: an episode's value, whether it was an evaluation of the agent alone and
// whether it is the episode in progress (drawn hollow).
struct PanelPoint {
  double x, y;
  bool eval, hollow;
};

// The value range a panel shows and its mapping to the plot's pixels.
struct PanelScale {
  QRectF plot;
  double ymin, ymax, xmax, xspan;
  QPointF map(double x, double y) const {
    return QPointF(plot.left() + 8 + (plot.width() - 16) * x / xspan,
                   plot.bottom() - (plot.height() - 6) * (y - ymin) / (ymax - ymin) - 3);
  }
};

// The range of the points with a margin; Diff (score false) starts at 0.
PanelScale scale_for(const QRectF& plot, const std::vector<PanelPoint>& pts, bool score) {
  double ymin = pts[0].y, ymax = pts[0].y, xmax = 0;
  for (const auto& q : pts) {
    ymin = std::min(ymin, q.y);
    ymax = std::max(ymax, q.y);
    xmax = std::max(xmax, q.x);
  }
  if (!score) ymin = 0;
  if (ymax - ymin < 1e-9) {
    ymax += 0.5 * std::max(1e-3, std::abs(ymax));
    ymin -= score ? 0.5 * std::max(1e-3, std::abs(ymin)) : 0;
  }
  const double pad = 0.08 * (ymax - ymin);
  ymax += pad;
  if (score) ymin -= pad;
  return {plot, ymin, ymax, xmax, std::max(1.0, xmax)};
}

// Three grid lines with their values in the axis column left of the plot, and the last episode
// under its right end.
void draw_axes(QPainter& p, const QRectF& r, const PanelScale& sc, double axis_w,
               const QFontMetricsF& sm, const QString& episode_label) {
  for (int g = 0; g <= 2; ++g) {
    const double y = sc.ymin + (sc.ymax - sc.ymin) * g / 2.0;
    const QPointF pt = sc.map(0, y);
    p.setPen(theme::grid());
    p.drawLine(QPointF(sc.plot.left(), pt.y()), QPointF(sc.plot.right(), pt.y()));
    p.setPen(theme::text_dim());
    p.drawText(QRectF(r.left(), pt.y() - sm.height() / 2, axis_w - 4, sm.height()),
               Qt::AlignRight | Qt::AlignVCenter, QString::number(y, 'g', 3));
  }
  p.drawText(QRectF(sc.plot.left(), sc.plot.bottom(), sc.plot.width(), sm.height()), Qt::AlignRight,
             episode_label);
}

// The teaching episodes joined by a line (evaluations and the episode in progress are not).
void draw_teaching_line(QPainter& p, const PanelScale& sc, const std::vector<PanelPoint>& pts,
                        const QColor& teach) {
  QPainterPath line;
  bool first = true;
  for (const auto& q : pts) {
    if (q.eval || q.hollow) continue;
    const QPointF pt = sc.map(q.x, q.y);
    if (first) {
      line.moveTo(pt);
      first = false;
    } else {
      line.lineTo(pt);
    }
  }
  p.setPen(QPen(teach, 1.6));
  p.drawPath(line);
}

// A finished evaluation's value beside its diamond: above it, or below where the plot's top
// would cut it.
void draw_evaluation_value(QPainter& p, const PanelScale& sc, const QPointF& pt, double value,
                           const QFont& small, const QFontMetricsF& sm) {
  p.setPen(theme::evaluation().darker(130));
  p.setFont(small);
  const QString v = QString::number(value, 'g', 3);
  const double w = sm.horizontalAdvance(v);
  const double x = std::clamp(pt.x() - w / 2, sc.plot.left() + 1, sc.plot.right() - w - 1);
  const double y = pt.y() - 7 - sm.height() < sc.plot.top() ? pt.y() + 7 : pt.y() - 7 - sm.height();
  p.drawText(QRectF(x, y, w + 1, sm.height()), Qt::AlignCenter, v);
}

// Teaching episodes as dots, evaluations as diamonds with their value, the episode in progress
// hollow.
void draw_markers(QPainter& p, const PanelScale& sc, const std::vector<PanelPoint>& pts,
                  const QColor& teach, const QFont& small, const QFontMetricsF& sm) {
  for (const auto& q : pts) {
    const QPointF pt = sc.map(q.x, q.y);
    const QColor c = q.eval ? theme::evaluation() : teach;
    p.setPen(QPen(c, 1.6));
    p.setBrush(q.hollow ? QBrush(Qt::NoBrush) : QBrush(c));
    if (q.eval && !q.hollow) {
      draw_evaluation_value(p, sc, pt, q.y, small, sm);
      p.setPen(QPen(c, 1.6));
    }
    if (q.eval) {
      QPolygonF diamond(
          {pt + QPointF(0, -5), pt + QPointF(5, 0), pt + QPointF(0, 5), pt + QPointF(-5, 0)});
      p.drawPolygon(diamond);
    } else {
      p.drawEllipse(pt, 3.2, 3.2);
    }
  }
  p.setBrush(Qt::NoBrush);
}

// The session's episodes (Diff leaves the evaluations out: it is a data-collection measure) and
// the episode in progress.
std::vector<PanelPoint> panel_points(const std::vector<session::EpisodeSummary>* episodes,
                                     const std::optional<PanelPoint>& current, bool score) {
  std::vector<PanelPoint> pts;
  if (episodes) {
    for (const auto& e : *episodes) {
      if (!score && e.evaluation) continue;
      pts.push_back({double(e.episode), score ? e.score : e.diff, e.evaluation, false});
    }
  }
  if (current && (score || !current->eval)) pts.push_back(*current);
  return pts;
}

}  // namespace

void MetricsPlot::draw_panel(QPainter& p, const QRectF& r, const QString& title, bool score) {
  const QFontMetricsF fm(font());
  p.setPen(theme::executed());
  QFont tf = font();
  tf.setBold(true);
  p.setFont(tf);
  p.drawText(QRectF(r.left(), r.top(), r.width(), fm.height()), Qt::AlignLeft, title);
  p.setFont(font());
  QFont small = font();
  small.setPointSizeF(small.pointSizeF() * 0.85);
  const QFontMetricsF sm(small);
  const double axis_w = sm.horizontalAdvance("-0.00e-00") + 6;
  const QRectF plot(r.left() + axis_w, r.top() + fm.height() + 4, r.width() - axis_w,
                    r.height() - fm.height() - 6 - sm.height());
  p.fillRect(plot, theme::panel());
  p.setPen(theme::grid());
  p.drawRect(plot);

  std::optional<PanelPoint> current;
  if (current_active_) {
    current = PanelPoint{double(current_episode_), score ? current_score_ : current_diff_,
                         current_eval_, true};
  }
  const std::vector<PanelPoint> pts = panel_points(episodes_.get(), current, score);
  if (pts.empty()) {
    p.setPen(theme::text_dim());
    p.setFont(small);
    p.drawText(plot, Qt::AlignCenter, tr("no episode finished yet"));
    return;
  }
  const PanelScale sc = scale_for(plot, pts, score);
  p.setFont(small);
  draw_axes(p, r, sc, axis_w, sm, tr("episode %1").arg(qint64(sc.xmax)));
  const QColor teach = score ? theme::agent_mean() : theme::expert();
  draw_teaching_line(p, sc, pts, teach);
  draw_markers(p, sc, pts, teach, small, sm);
  if (score) draw_evaluation_note(p, plot, small, sm);
}

// The newest evaluation of the agent alone as text, inside the plot's top left corner (the
// diamonds alone are easy to miss).
void MetricsPlot::draw_evaluation_note(QPainter& p, const QRectF& plot, const QFont& small,
                                       const QFontMetricsF& sm) const {
  const QString eval = evaluation_text();
  if (eval.isEmpty()) return;
  p.setFont(small);
  p.setPen(theme::evaluation().darker(140));
  const QRectF box = plot.adjusted(6, 3, -6, 0);
  p.drawText(QRectF(box.left(), box.top(), box.width(), sm.height()), Qt::AlignLeft | Qt::AlignTop,
             sm.elidedText(eval, Qt::ElideRight, box.width()));
}

}  // namespace cubedagger::ui
