#include "cubedagger/ui/evaluations_view.hpp"

#include <QHeaderView>
#include <QImage>
#include <QLabel>
#include <QPainter>
#include <QPainterPath>
#include <QTableWidget>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>

#include "cubedagger/ui/theme.hpp"

namespace cubedagger::ui {
namespace {

// Grid steps of 1, 2 or 5 times a power of ten, at most `most` of them over `span`.
double nice_step(double span, int most) {
  const double raw = std::max(span, 1e-9) / std::max(1, most);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10 * mag;
}

// A plot's rectangle and its value ranges: x in teaching episodes, y in the plot's unit.
struct Frame {
  QRectF plot;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  QPointF map(double x, double y) const {
    return {plot.left() + plot.width() * (x - x0) / (x1 - x0),
            plot.bottom() - plot.height() * (y - y0) / (y1 - y0)};
  }
};

QPolygonF diamond(QPointF c, double r) {
  return QPolygonF({c + QPointF(0, -r), c + QPointF(r, 0), c + QPointF(0, r), c + QPointF(-r, 0)});
}

QString percent(double share) {
  return std::isfinite(share) ? QStringLiteral("%1 %").arg(100 * share, 0, 'f', 0)
                              : QStringLiteral("\u2013");
}

}  // namespace

ScoreScale ScoreScale::for_task(const QString& task) {
  // The scooping robot scores a ball when it is lifted in the net and held there: three balls.
  if (task == QStringLiteral("scoop")) return {QStringLiteral("balls"), 3};
  return {};
}

// The chart: the score of every episode over the session's teaching episodes (teaching
// episodes as a line, the agent alone as diamonds) above the expert's share of a^c. Drawn into a
// cached image when the results or the size change; a paint only copies the image.
class EvaluationsView::Chart : public QWidget {
 public:
  explicit Chart(const EvaluationsView& view, QWidget* parent) : QWidget(parent), view_(view) {
    setObjectName("evaluationsChart");
    setAttribute(Qt::WA_OpaquePaintEvent);
    setMinimumHeight(220);
  }
  void changed() {
    dirty_ = true;
    update();
  }
  std::int64_t redraws() const { return redraws_; }
  QSize sizeHint() const override { return {380, 300}; }

 protected:
  void paintEvent(QPaintEvent*) override {
    const qreal dpr = devicePixelRatioF();
    const QSize px = (QSizeF(size()) * dpr).toSize();
    if (dirty_ || cache_.size() != px) {
      cache_ = QImage(px, QImage::Format_RGB32);
      cache_.setDevicePixelRatio(dpr);
      QPainter c(&cache_);
      c.setRenderHint(QPainter::Antialiasing);
      render(c);
      dirty_ = false;
      ++redraws_;
    }
    QPainter p(this);
    p.drawImage(0, 0, cache_);
  }

 private:
  void render(QPainter& p);
  double legend(QPainter& p, double top);
  void axes(QPainter& p, const Frame& f, double step, const QString& title, bool x_labels,
            bool percent_labels);
  void scores(QPainter& p, const Frame& f);
  void shares(QPainter& p, const Frame& f);
  QFont small() const {
    QFont s = font();
    s.setPointSizeF(s.pointSizeF() * 0.85);
    return s;
  }

  const EvaluationsView& view_;
  QImage cache_;
  bool dirty_ = true;
  std::int64_t redraws_ = 0;
};

void EvaluationsView::Chart::render(QPainter& p) {
  p.fillRect(rect(), palette().window());
  const auto& entries = view_.entries();
  const QFontMetricsF sm(small());
  const double top = legend(p, 2);
  const double axis_w = sm.horizontalAdvance(QStringLiteral("100 %")) + 10;
  const double bottom = height() - 2 * sm.height() - 4;  // tick labels and the x axis' title
  const double title_h = QFontMetricsF(font()).height() + 2;
  const double usable = bottom - top - 2 * title_h - 10;
  const double score_h = usable * 0.58;
  Frame s, e;
  s.plot = QRectF(axis_w, top + title_h, width() - axis_w - 10, score_h);
  e.plot = QRectF(axis_w, s.plot.bottom() + 10 + title_h, s.plot.width(), usable - score_h);
  std::int64_t teaching = 0;
  for (const auto& x : entries) teaching = std::max(teaching, x.teaching);
  s.x0 = e.x0 = 0;
  s.x1 = e.x1 = double(std::max<std::int64_t>(teaching, 4)) + 1;
  const ScoreScale& scale = view_.scale();
  double lo = 0, hi = scale.full > 0 ? scale.full : 0;
  for (const auto& x : entries) {
    lo = std::min(lo, x.result.score);
    hi = std::max(hi, x.result.score);
  }
  if (hi - lo < 1e-9) hi = lo + 1;
  const double step = scale.full > 0 && lo >= 0 && hi <= scale.full ? 1 : nice_step(hi - lo, 4);
  s.y0 = std::floor(lo / step) * step;
  s.y1 = std::ceil(hi / step) * step;
  const double pad = 0.08 * (s.y1 - s.y0);
  s.y0 -= pad;
  s.y1 += pad;
  e.y0 = -0.06;
  e.y1 = 1.06;
  const QString unit = scale.unit == QStringLiteral("score") ? tr("sum of rewards") : scale.unit;
  axes(p, s, step, tr("Score per episode (%1)").arg(unit), false, false);
  axes(p, e, 0.5, tr("Expert's share of a^c per teaching episode"), true, true);
  if (entries.empty()) {
    p.setPen(theme::text_dim());
    p.setFont(small());
    p.drawText(s.plot, Qt::AlignCenter | Qt::TextWordWrap,
               tr("No episode finished yet: teaching episodes and evaluations of the agent "
                  "alone (Evaluate agent, Ctrl+T) appear here"));
    return;
  }
  shares(p, e);
  scores(p, s);
}

// One row of swatches: the teaching score, the agent alone, all balls, the expert's share.
// Returns where the plots may start.
double EvaluationsView::Chart::legend(QPainter& p, double top) {
  p.setFont(small());
  const QFontMetricsF sm(small());
  const double row = sm.height() + 4;
  const bool full = view_.scale().full > 0;
  struct Item {
    QString text;
    int kind;  // 0 teaching dot, 1 agent alone diamond, 2 full score, 3 expert's share
  };
  std::vector<Item> items = {{tr("teaching (expert + agents)"), 0}, {tr("agent alone"), 1}};
  if (full) items.push_back({tr("all %1 %2").arg(view_.scale().full).arg(view_.scale().unit), 2});
  items.push_back({tr("expert's share"), 3});
  double x = 4, y = top + row / 2;
  for (const auto& it : items) {
    const double w = 20 + sm.horizontalAdvance(it.text) + 12;
    if (x > 4 && x + w > width()) {
      x = 4;
      y += row;
    }
    const QPointF c(x + 7, y);
    if (it.kind == 0 || it.kind == 3) {
      const QColor col = it.kind == 0 ? theme::agent_mean() : theme::expert();
      p.setPen(QPen(col, 1.6));
      p.drawLine(c - QPointF(7, 0), c + QPointF(7, 0));
      p.setBrush(col);
      p.drawEllipse(c, 2.8, 2.8);
    } else {
      p.setPen(QPen(theme::evaluation().darker(130), 1.4));
      p.setBrush(theme::evaluation());
      p.drawPolygon(diamond(c, 5.5));
      if (it.kind == 2) {
        p.setBrush(Qt::NoBrush);
        p.drawEllipse(c, 8, 8);
      }
    }
    p.setBrush(Qt::NoBrush);
    p.setPen(theme::text_dim());
    p.drawText(QPointF(x + 20, y + sm.ascent() / 2 - 1), it.text);
    x += w;
  }
  return y + row / 2 + 2;
}

void EvaluationsView::Chart::axes(QPainter& p, const Frame& f, double step, const QString& title,
                                  bool x_labels, bool percent_labels) {
  QFont bold = font();
  bold.setBold(true);
  p.setFont(bold);
  p.setPen(theme::executed());
  const double th = QFontMetricsF(bold).height();
  p.drawText(QRectF(4, f.plot.top() - th - 1, width() - 8, th), Qt::AlignLeft, title);
  p.fillRect(f.plot, theme::panel());
  p.setFont(small());
  const QFontMetricsF sm(small());
  for (double y = std::ceil(f.y0 / step) * step; y <= f.y1 + 1e-9; y += step) {
    const QPointF a = f.map(f.x0, y);
    p.setPen(QPen(theme::grid(), 1));
    p.drawLine(QPointF(f.plot.left(), a.y()), QPointF(f.plot.right(), a.y()));
    p.setPen(theme::text_dim());
    const QString label = percent_labels ? percent(y) : QString::number(y, 'g', 4);
    p.drawText(QRectF(0, a.y() - sm.height() / 2, f.plot.left() - 4, sm.height()),
               Qt::AlignRight | Qt::AlignVCenter, label);
  }
  const double xstep = nice_step(f.x1 - f.x0, 6);
  for (double x = std::max(1.0, xstep); x <= f.x1; x += xstep) {
    const QPointF a = f.map(x, f.y0);
    p.setPen(QPen(theme::grid(), 1, Qt::DotLine));
    p.drawLine(QPointF(a.x(), f.plot.top()), QPointF(a.x(), f.plot.bottom()));
    if (!x_labels) continue;
    p.setPen(theme::text_dim());
    p.drawText(QRectF(a.x() - 20, f.plot.bottom() + 1, 40, sm.height()), Qt::AlignCenter,
               QString::number(x, 'g', 6));
  }
  p.setPen(theme::grid().darker(115));
  p.drawRect(f.plot);
  if (x_labels) {
    p.setPen(theme::text_dim());
    p.drawText(
        QRectF(f.plot.left(), f.plot.bottom() + sm.height() + 1, f.plot.width(), sm.height()),
        Qt::AlignCenter, tr("teaching episodes so far"));
  }
}

void EvaluationsView::Chart::scores(QPainter& p, const Frame& f) {
  const auto& entries = view_.entries();
  QPainterPath line;
  bool first = true;
  for (const auto& x : entries) {
    if (x.result.evaluation || x.result.stopped) continue;
    const QPointF pt = f.map(double(x.teaching), x.result.score);
    if (first) line.moveTo(pt);
    if (!first) line.lineTo(pt);
    first = false;
  }
  p.setPen(QPen(theme::agent_mean(), 1.6));
  p.drawPath(line);
  p.setBrush(theme::agent_mean());
  for (const auto& x : entries)
    if (!x.result.evaluation && !x.result.stopped)
      p.drawEllipse(f.map(double(x.teaching), x.result.score), 2.8, 2.8);
  // The agent alone on top, its score written beside it while there is room for the labels.
  const double full = view_.scale().full;
  const int evaluations = view_.evaluation_count();
  const QFontMetricsF sm(small());
  p.setFont(small());
  for (const auto& x : entries) {
    if (!x.result.evaluation) continue;
    // Between the teaching episode before it and the next one.
    const QPointF c = f.map(double(x.teaching) + 0.5, x.result.score);
    p.setPen(QPen(theme::evaluation().darker(130), 1.4));
    p.setBrush(x.result.stopped ? QBrush(Qt::NoBrush) : QBrush(theme::evaluation()));
    p.drawPolygon(diamond(c, 6));
    p.setBrush(Qt::NoBrush);
    if (full > 0 && x.result.score >= full) p.drawEllipse(c, 9, 9);
    if (evaluations > 12) continue;
    const QString v = QString::number(x.result.score, 'g', 4);
    const double w = sm.horizontalAdvance(v);
    p.setPen(theme::evaluation().darker(160));
    const double left = c.x() + 10 + w + 2 > f.plot.right() ? c.x() - 10 - w - 2 : c.x() + 10;
    p.drawText(QRectF(left, c.y() - sm.height() / 2, w + 2, sm.height()), Qt::AlignCenter, v);
  }
}

void EvaluationsView::Chart::shares(QPainter& p, const Frame& f) {
  // Above one half the expert steers (the banner's rule).
  p.setPen(QPen(theme::expert().lighter(140), 1, Qt::DashLine));
  const QPointF half = f.map(f.x0, 0.5);
  p.drawLine(QPointF(f.plot.left(), half.y()), QPointF(f.plot.right(), half.y()));
  QPainterPath line;
  bool first = true;
  std::vector<QPointF> dots;
  for (const auto& x : view_.entries()) {
    if (x.result.evaluation || x.result.stopped || !std::isfinite(x.result.expert_share)) continue;
    const QPointF pt = f.map(double(x.teaching), x.result.expert_share);
    if (first) line.moveTo(pt);
    if (!first) line.lineTo(pt);
    first = false;
    dots.push_back(pt);
  }
  p.setPen(QPen(theme::expert(), 1.6));
  p.drawPath(line);
  p.setBrush(theme::expert());
  for (const QPointF& d : dots) p.drawEllipse(d, 2.8, 2.8);
  p.setBrush(Qt::NoBrush);
}

EvaluationsView::EvaluationsView(QWidget* parent) : QWidget(parent) {
  setObjectName("evaluationsView");
  auto* l = new QVBoxLayout(this);
  l->setContentsMargins(4, 4, 4, 4);
  l->setSpacing(4);
  summary_ = new QLabel(this);
  summary_->setObjectName("evaluationsSummary");
  summary_->setWordWrap(true);
  l->addWidget(summary_);
  note_label_ = new QLabel(this);
  note_label_->setObjectName("evaluationsNote");
  note_label_->setWordWrap(true);
  note_label_->setStyleSheet(QStringLiteral("QLabel { color: %1; }").arg(theme::text_dim().name()));
  note_label_->hide();
  l->addWidget(note_label_);
  problem_label_ = new QLabel(this);
  problem_label_->setObjectName("evaluationsProblem");
  problem_label_->setWordWrap(true);
  problem_label_->setStyleSheet(
      "QLabel { background: #FFF4E0; color: #7A4A00; border: 1px solid #E0A810;"
      " border-radius: 4px; padding: 4px; }");
  problem_label_->hide();
  l->addWidget(problem_label_);
  chart_ = new Chart(*this, this);
  l->addWidget(chart_, 1);
  table_ = new QTableWidget(0, 5, this);
  table_->setObjectName("evaluationsTable");
  table_->setHorizontalHeaderLabels(
      {tr("Eval."), tr("After"), tr("Agent alone"), tr("Teaching"), tr("Expert's share")});
  const QStringList tips = {
      tr("Evaluation of the agent alone, counted over the session"),
      tr("Teaching episodes finished before it"),
      tr("The agent's score acting alone (nothing enters the dataset)"),
      tr("Mean score of the teaching episodes since the evaluation before (expert and agents "
         "together)"),
      tr("Mean expert's share of a^c in those teaching episodes (1 - the agents' weight)")};
  for (int c = 0; c < tips.size(); ++c) table_->horizontalHeaderItem(c)->setToolTip(tips[c]);
  table_->verticalHeader()->hide();
  table_->verticalHeader()->setDefaultSectionSize(QFontMetrics(font()).height() + 6);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setSelectionMode(QAbstractItemView::NoSelection);
  table_->setFocusPolicy(Qt::NoFocus);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->horizontalHeader()->setSectionResizeMode(2, QHeaderView::Stretch);
  // A few rows high (it scrolls past them): the chart takes the rest.
  table_->setMaximumHeight(table_->horizontalHeader()->sizeHint().height() +
                           4 * table_->verticalHeader()->defaultSectionSize() + 4);
  l->addWidget(table_, 0);
  rebuild();
}

EvaluationsView::~EvaluationsView() = default;

session::EpisodeSink EvaluationsView::begin_session(const QString& task) {
  scale_ = ScoreScale::for_task(task);
  earlier_.clear();
  live_.clear();
  note_.clear();
  problem_.clear();
  const std::uint64_t generation = ++generation_;
  rebuild();
  // The loop thread only copies the result into a queued call: the view is its context object,
  // so a call still queued when the view is gone is dropped with it (the window stops the loop
  // before its widgets go).
  return [this, generation](const session::EpisodeSummary& s) {
    QMetaObject::invokeMethod(
        this, [this, generation, s] { add_from(generation, s); }, Qt::QueuedConnection);
  };
}

void EvaluationsView::set_earlier(EarlierResults earlier) {
  earlier_ = std::move(earlier.episodes);
  note_ = std::move(earlier.note);
  problem_ = std::move(earlier.problem);
  rebuild();
}

void EvaluationsView::add_from(std::uint64_t generation, const session::EpisodeSummary& s) {
  if (generation == generation_) add_result(s);
}

void EvaluationsView::add_result(const session::EpisodeSummary& result) {
  live_.push_back(result);
  rebuild();
}

void EvaluationsView::rebuild() {
  entries_.clear();
  entries_.reserve(earlier_.size() + live_.size());
  std::int64_t teaching = 0;
  for (const auto* list : {&earlier_, &live_}) {
    for (const auto& r : *list) {
      if (!r.evaluation && !r.stopped) ++teaching;
      entries_.push_back({r, teaching, list == &earlier_});
    }
  }
  summary_->setText(summary_text());
  note_label_->setText(note_);
  note_label_->setVisible(!note_.isEmpty());
  problem_label_->setText(problem_);
  problem_label_->setVisible(!problem_.isEmpty());
  fill_table();
  chart_->changed();
}

void EvaluationsView::fill_table() {
  table_->setRowCount(evaluation_count());
  int row = 0, n = 0;
  double score_sum = 0, share_sum = 0;
  int shares = 0;
  for (const auto& e : entries_) {
    const auto& r = e.result;
    if (!r.evaluation) {
      if (r.stopped) continue;
      ++n;
      score_sum += r.score;
      if (std::isfinite(r.expert_share)) {
        share_sum += r.expert_share;
        ++shares;
      }
      continue;
    }
    const QStringList cells = {
        QString::number(row + 1), QString::number(e.teaching),
        r.stopped ? tr("stopped (%1)").arg(score_text(r.score)) : score_text(r.score),
        n > 0 ? QString::number(score_sum / n, 'g', 3) : QStringLiteral("\u2013"),
        shares > 0 ? percent(share_sum / shares) : QStringLiteral("\u2013")};
    for (int c = 0; c < cells.size(); ++c) {
      auto* item = new QTableWidgetItem(cells[c]);
      const Qt::Alignment left = Qt::AlignLeft | Qt::AlignVCenter;
      item->setTextAlignment(c == 2 ? left : Qt::Alignment(Qt::AlignRight | Qt::AlignVCenter));
      if (c == 2 && scale_.full > 0 && r.score >= scale_.full && !r.stopped) {
        QFont f = item->font();
        f.setBold(true);
        item->setFont(f);
        item->setForeground(theme::evaluation().darker(140));
      }
      table_->setItem(row, c, item);
    }
    ++row;
    n = shares = 0;
    score_sum = share_sum = 0;
  }
  if (row > 0) table_->scrollToBottom();
}

int EvaluationsView::evaluation_count() const {
  return int(std::count_if(entries_.begin(), entries_.end(),
                           [](const Entry& e) { return e.result.evaluation; }));
}

int EvaluationsView::teaching_count() const {
  return entries_.empty() ? 0 : int(entries_.back().teaching);
}

QString EvaluationsView::score_text(double score) const {
  if (scale_.full > 0 && std::abs(score - std::round(score)) < 1e-9) {
    if (score >= scale_.full) return tr("all %1 %2").arg(scale_.full).arg(scale_.unit);
    return tr("%1 of %2 %3").arg(score).arg(scale_.full).arg(scale_.unit);
  }
  return QString::number(score, 'g', 4);
}

QString EvaluationsView::summary_text() const {
  const Entry* last = nullptr;
  const Entry* best = nullptr;
  for (const auto& e : entries_) {
    if (!e.result.evaluation || e.result.stopped) continue;
    last = &e;
    if (!best || e.result.score > best->result.score) best = &e;
  }
  if (!last)
    return tr(
        "<b>Agent alone</b>: no evaluation yet (Evaluate agent, Ctrl+T; unattended "
        "--evaluate-every N)");
  const QString after = last->teaching == 1 ? tr("after 1 teaching episode")
                                            : tr("after %1 teaching episodes").arg(last->teaching);
  QString text = tr("<b>Agent alone</b> %1: <b>%2</b> (evaluation %3)")
                     .arg(after)
                     .arg(score_text(last->result.score))
                     .arg(evaluation_count());
  if (best->result.score > last->result.score)
    text += tr("; best %1, after %2").arg(score_text(best->result.score)).arg(best->teaching);
  return text;
}

QString EvaluationsView::note_text() const { return note_; }
QString EvaluationsView::problem_text() const { return problem_; }
std::int64_t EvaluationsView::redraws() const { return chart_->redraws(); }

}  // namespace cubedagger::ui
