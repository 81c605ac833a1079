#include "cubedagger/ui/replay_window.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <QComboBox>
#include <QElapsedTimer>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QKeyEvent>
#include <QLabel>
#include <QMouseEvent>
#include <QPainter>
#include <QPushButton>
#include <QSplitter>
#include <QTableWidget>
#include <QTimer>
#include <QVBoxLayout>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "cubedagger/record/json.hpp"
#include "cubedagger/ui/dimension_strip.hpp"
#include "cubedagger/ui/image_view.hpp"
#include "cubedagger/ui/theme.hpp"
#include "cubedagger/ui/weight_bars.hpp"

namespace cubedagger::ui {
namespace {

constexpr int kDimColumns = 5;  // p_i, rho_i, a, a^pi, a^c
constexpr double kSpeeds[] = {0.1, 0.25, 0.5, 1, 2, 4, 8, 16};

QString number(double v) {
  if (!std::isfinite(v)) return QStringLiteral("%1").arg(v);
  return QString::number(v, 'f', 3);
}

bool is_evaluation(const record::EpisodeInfo& e) { return e.mode == "deploy"; }

// The expert's share and Diff of an episode as the studio stores its result in the meta table
// ("episode_result/N", JSON); empty cells when the file has none (or a malformed one).
QStringList stored_result(const record::SessionReplay& replay, std::int64_t episode) {
  const std::string text = replay.meta("episode_result/" + std::to_string(episode));
  if (text.empty()) return {QString(), QString()};
  try {
    const record::Json j = record::json_parse(text, "episode_result");
    QStringList out;
    for (const char* name : {"expert_share", "diff"}) {
      const double v = record::json_number(record::json_member(j, name), name);
      out << (std::isfinite(v) ? QString::number(v, 'f', 3) : QString());
    }
    return out;
  } catch (const std::exception&) {
    return {QString(), QString()};
  }
}

}  // namespace

// --- ReplayTimeline ------------------------------------------------------------------------------

ReplayTimeline::ReplayTimeline(QWidget* parent) : QWidget(parent) {
  setObjectName("replayTimeline");
  setCursor(Qt::PointingHandCursor);
  setToolTip(tr("Click or drag to seek; teaching episodes grey, agent-alone evaluations green"));
}

void ReplayTimeline::set_episodes(std::int64_t steps, std::vector<std::int64_t> starts,
                                  std::vector<bool> evaluation) {
  steps_ = steps;
  starts_ = std::move(starts);
  evaluation_ = std::move(evaluation);
  update();
}

void ReplayTimeline::set_position(std::int64_t position) {
  if (position == position_) return;
  position_ = position;
  update();
}

double ReplayTimeline::x_of(std::int64_t position) const {
  const double w = std::max(1, width() - 12);
  return 6 + w * double(position) / double(std::max<std::int64_t>(1, steps_ - 1));
}

std::int64_t ReplayTimeline::position_at(double x) const {
  const double w = std::max(1, width() - 12);
  const double f = std::clamp((x - 6) / w, 0.0, 1.0);
  return std::int64_t(std::lround(f * double(std::max<std::int64_t>(0, steps_ - 1))));
}

void ReplayTimeline::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), palette().window());
  const QRectF band(6, 8, std::max(1, width() - 12), height() - 16);
  p.fillRect(band, theme::panel());
  for (std::size_t e = 0; e < starts_.size(); ++e) {
    const std::int64_t end = e + 1 < starts_.size() ? starts_[e + 1] : steps_;
    if (end <= starts_[e]) continue;
    const double x0 = x_of(starts_[e]), x1 = x_of(end - 1);
    QColor c = evaluation_[e] ? theme::evaluation() : theme::text_dim();
    c.setAlpha(e % 2 ? 110 : 70);
    p.fillRect(QRectF(x0, band.top(), std::max(1.0, x1 - x0), band.height()), c);
    p.setPen(QPen(theme::grid(), 1));
    p.drawLine(QPointF(x0, band.top() - 4), QPointF(x0, band.bottom()));
  }
  if (steps_ > 0) {
    const double x = x_of(position_);
    p.setRenderHint(QPainter::Antialiasing);
    p.setPen(QPen(theme::stop(), 2));
    p.drawLine(QPointF(x, 2), QPointF(x, height() - 2));
    p.setBrush(theme::stop());
    p.drawEllipse(QPointF(x, height() / 2.0), 4, 4);
  }
}

void ReplayTimeline::mousePressEvent(QMouseEvent* e) {
  if (e->button() == Qt::LeftButton) emit seek_requested(position_at(e->position().x()));
}

void ReplayTimeline::mouseMoveEvent(QMouseEvent* e) {
  if (e->buttons() & Qt::LeftButton) emit seek_requested(position_at(e->position().x()));
}

// --- ReplayWindow --------------------------------------------------------------------------------

ReplayWindow::ReplayWindow(QWidget* parent)
    : QWidget(parent), play_clock_(std::make_unique<QElapsedTimer>()) {
  setObjectName("replayWindow");
  setWindowTitle(tr("CubeDAgger Studio - replay"));
  build();
}

ReplayWindow::~ReplayWindow() { cancel_check(); }

void ReplayWindow::cancel_check() {
  if (check_) check_->cancel();
  if (check_thread_.joinable()) check_thread_.join();
  check_.reset();
}

void ReplayWindow::start_check(const QString& path) {
  cancel_check();
  check_done_ = false;
  check_label_->setText(tr("checking the file..."));
  check_label_->setStyleSheet(QString());
  check_ = std::make_shared<record::SessionReplay::FileCheck>(path.toStdString());
  check_thread_ = std::thread([this, check = check_] {
    // Below the GUI thread: the check may take as long as it needs, a seek may not wait for it.
    (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
    const std::string result = check->run();
    if (result.empty()) return;  // cancelled
    // Queued to the GUI thread; the destructor joins this thread before the window goes, and a
    // newer check's cancel() makes this one return above.
    QMetaObject::invokeMethod(
        this,
        [this, check, result] {
          if (check != check_) return;
          check_done_ = true;
          const bool ok = result.rfind("ok", 0) == 0;
          check_label_->setText(ok ? tr("file check: %1").arg(QString::fromStdString(result))
                                   : tr("FILE DAMAGED: %1").arg(QString::fromStdString(result)));
          if (!ok)
            check_label_->setStyleSheet(
                QStringLiteral("color: %1; font-weight: bold").arg(theme::stop().name()));
        },
        Qt::QueuedConnection);
  });
}

QString ReplayWindow::check_text() const { return check_label_->text(); }

void ReplayWindow::build() {
  auto* layout = new QVBoxLayout(this);
  title_ = new QLabel(tr("No session open: File > Replay session... opens one."), this);
  title_->setFont(theme::heading());
  title_->setWordWrap(true);
  layout->addWidget(title_);
  layout->addWidget(build_views(), 1);

  where_ = new QLabel(this);
  where_->setFont(theme::mono(10));
  layout->addWidget(where_);
  timeline_ = new ReplayTimeline(this);
  layout->addWidget(timeline_);
  connect(timeline_, &ReplayTimeline::seek_requested, this, [this](qint64 p) {
    set_playing(false);
    seek(p);
  });
  layout->addLayout(build_controls());
  connect_controls();

  scores_ = new QLabel(this);
  scores_->setWordWrap(true);
  layout->addWidget(scores_);
  layout->addWidget(build_episodes());

  timer_ = new QTimer(this);
  timer_->setInterval(15);
  connect(timer_, &QTimer::timeout, this, [this] { tick(); });
  setFocusPolicy(Qt::StrongFocus);
  resize(1280, 860);
}

// The camera frame beside the weights and the table of the step's values per dimension.
QSplitter* ReplayWindow::build_views() {
  auto* split = new QSplitter(Qt::Horizontal, this);
  frame_ = new ImageView(tr("Camera frame"), split);
  frame_->setObjectName("replayFrame");
  frame_->installEventFilter(this);  // a resized view scales the frame again (smoothly)
  frame_->set_placeholder(tr("no session open"));
  auto* right = new QWidget(split);
  auto* rl = new QVBoxLayout(right);
  rl->setContentsMargins(0, 0, 0, 0);
  weights_ = new WeightBars(right);
  rl->addWidget(weights_);
  dims_ = new QTableWidget(0, kDimColumns, right);
  dims_->setObjectName("replayDimensions");
  dims_->setHorizontalHeaderLabels(
      {tr("p_i"), tr("\u03c1_i"), tr("expert a"), tr("agents a^\u03c0"), tr("executed a^c")});
  dims_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  dims_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  dims_->setFocusPolicy(Qt::NoFocus);
  rl->addWidget(dims_);
  split->addWidget(frame_);
  split->addWidget(right);
  split->setStretchFactor(0, 3);
  split->setStretchFactor(1, 2);
  return split;
}

// The transport buttons, the speed, the file check and the seek time in one row.
QHBoxLayout* ReplayWindow::build_controls() {
  auto* controls = new QHBoxLayout();
  auto button = [&](const QString& text, const QString& tip, const char* name) {
    auto* b = new QPushButton(text, this);
    b->setToolTip(tip);
    b->setObjectName(name);
    b->setFocusPolicy(Qt::NoFocus);
    controls->addWidget(b);
    return b;
  };
  prev_ep_ = button(tr("|\u25c0 Episode"), tr("The previous episode's start (Page Up)"), "prevEp");
  back_ = button(tr("\u25c0 Step"), tr("One step back (Left; Shift: 10)"), "stepBack");
  play_ = button(tr("\u25b6 Play"), tr("Play or pause (Space)"), "play");
  forward_ = button(tr("Step \u25b6"), tr("One step on (Right; Shift: 10)"), "stepForward");
  next_ep_ = button(tr("Episode \u25b6|"), tr("The next episode's start (Page Down)"), "nextEp");
  controls->addWidget(new QLabel(tr("Speed"), this));
  speed_box_ = new QComboBox(this);
  speed_box_->setObjectName("speed");
  speed_box_->setFocusPolicy(Qt::NoFocus);
  for (double s : kSpeeds) speed_box_->addItem(QStringLiteral("%1\u00d7").arg(s), s);
  speed_box_->setCurrentIndex(3);
  controls->addWidget(speed_box_);
  check_label_ = new QLabel(this);
  check_label_->setObjectName("replayCheck");
  check_label_->setWordWrap(true);
  controls->addWidget(check_label_, 1);
  status_ = new QLabel(this);
  status_->setObjectName("replayStatus");
  controls->addWidget(status_);
  return controls;
}

void ReplayWindow::connect_controls() {
  connect(play_, &QPushButton::clicked, this, [this] { set_playing(!playing_); });
  connect(back_, &QPushButton::clicked, this, [this] { step_by(-1); });
  connect(forward_, &QPushButton::clicked, this, [this] { step_by(1); });
  auto jump_episode = [this](int direction) {
    if (!replay_) return;
    set_playing(false);
    const auto& starts = replay_->episode_starts();
    std::size_t e = replay_->episode_at(position_);
    if (direction < 0 && position_ == starts[e] && e > 0) --e;
    if (direction > 0) e = std::min(e + 1, starts.size() - 1);
    seek(starts[e]);
  };
  connect(prev_ep_, &QPushButton::clicked, this, [jump_episode] { jump_episode(-1); });
  connect(next_ep_, &QPushButton::clicked, this, [jump_episode] { jump_episode(1); });
  connect(speed_box_, &QComboBox::currentIndexChanged, this,
          [this](int i) { set_speed(speed_box_->itemData(i).toDouble()); });
}

// The episodes table: a click on a row jumps to that episode's start.
QTableWidget* ReplayWindow::build_episodes() {
  episodes_ = new QTableWidget(0, 7, this);
  episodes_->setObjectName("replayEpisodes");
  episodes_->setHorizontalHeaderLabels({tr("Episode"), tr("Kind"), tr("Steps"), tr("Outcome"),
                                        tr("Score"), tr("Expert's share"), tr("Diff |a - a^c|")});
  episodes_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  episodes_->verticalHeader()->hide();
  episodes_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  episodes_->setSelectionBehavior(QAbstractItemView::SelectRows);
  episodes_->setFocusPolicy(Qt::NoFocus);
  episodes_->setMaximumHeight(170);
  connect(episodes_, &QTableWidget::cellClicked, this, [this](int row, int) {
    if (!replay_ || row < 0 || std::size_t(row) >= replay_->episode_starts().size()) return;
    set_playing(false);
    seek(replay_->episode_starts()[std::size_t(row)]);
  });
  return episodes_;
}

bool ReplayWindow::open(const QString& path) {
  std::unique_ptr<record::SessionReplay> replay;
  try {
    replay = std::make_unique<record::SessionReplay>(path.toStdString());
  } catch (const std::exception& e) {
    error_ = QString::fromStdString(e.what());
    return false;
  }
  set_playing(false);
  replay_ = std::move(replay);
  error_.clear();
  // The recorded rate, from the first episode with enough steps: playing at 1x replays it.
  rate_hz_ = 30;
  const auto& starts = replay_->episode_starts();
  for (std::size_t e = 0; e < starts.size(); ++e) {
    const std::int64_t end = e + 1 < starts.size() ? starts[e + 1] : replay_->size();
    const std::int64_t n = std::min<std::int64_t>(end - starts[e], 31);
    if (n < 2) continue;
    try {
      const double t0 = replay_->seek(starts[e]).row.record.time_s;
      const double t1 = replay_->seek(starts[e] + n - 1).row.record.time_s;
      if (t1 > t0) rate_hz_ = double(n - 1) / (t1 - t0);
    } catch (const std::exception&) {
      // A damaged step: the seek that reaches it says so.
    }
    break;
  }
  const QFileInfo info(path);
  const auto& episodes = replay_->episodes();
  std::int64_t evaluations = 0;
  for (const auto& e : episodes) evaluations += is_evaluation(e) ? 1 : 0;
  const QString frames = replay_->frame_count() > 0
                             ? tr("%1 camera frames (every %2 steps)")
                                   .arg(replay_->frame_count())
                                   .arg(std::max(1, replay_->frame_options().every_steps))
                             : tr("no camera frames");
  title_->setText(tr("%1: %2 %3, %4 episodes (agent-alone evaluations: %5), %6 steps at %7 Hz, "
                     "%8")
                      .arg(info.fileName(),
                           QString::fromStdString(episodes.empty() ? "" : episodes.front().task),
                           QString::fromStdString(episodes.empty() ? "" : episodes.front().method))
                      .arg(episodes.size())
                      .arg(evaluations)
                      .arg(replay_->size())
                      .arg(rate_hz_, 0, 'f', rate_hz_ < 100 ? 1 : 0)
                      .arg(frames));
  setWindowTitle(tr("%1 - CubeDAgger Studio replay").arg(info.fileName()));
  std::vector<bool> evaluation;
  for (const auto& e : episodes) evaluation.push_back(is_evaluation(e));
  timeline_->set_episodes(replay_->size(), starts, evaluation);
  fill_episodes();
  position_ = -1;
  start_check(path);
  return seek(0);
}

void ReplayWindow::fill_episodes() {
  const auto& episodes = replay_->episodes();
  const auto& starts = replay_->episode_starts();
  episodes_->setRowCount(int(episodes.size()));
  QStringList evals;
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const auto& ep = episodes[e];
    const std::int64_t end = e + 1 < starts.size() ? starts[e + 1] : replay_->size();
    const QStringList cells =
        QStringList{QString::number(ep.episode),
                    is_evaluation(ep) ? tr("agent alone") : tr("teaching"),
                    QString::number(end - starts[e]),
                    QString::fromStdString(ep.ended ? ep.outcome : "unfinished"),
                    QString::number(ep.score, 'g', 4)} +
        stored_result(*replay_, ep.episode);
    for (int c = 0; c < cells.size(); ++c) {
      auto* item = new QTableWidgetItem(cells[c]);
      if (is_evaluation(ep)) item->setForeground(theme::evaluation().darker(130));
      episodes_->setItem(int(e), c, item);
    }
    if (is_evaluation(ep)) evals << QString::number(ep.score, 'g', 4);
  }
  scores_->setProperty("evaluations", evals.join(QStringLiteral(", ")));
}

bool ReplayWindow::seek(std::int64_t position) {
  if (!replay_) return false;
  position = std::clamp<std::int64_t>(position, 0, replay_->size() - 1);
  if (position == position_) return true;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    shown_ = replay_->seek(position);
  } catch (const std::exception& e) {
    error_ = QString::fromStdString(e.what());
    status_->setText(error_);
    set_playing(false);
    return false;
  }
  position_ = position;
  show_step();
  last_seek_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  status_->setText(tr("seek %1 ms").arg(last_seek_ms_, 0, 'f', 1));
  return true;
}

bool ReplayWindow::eventFilter(QObject* watched, QEvent* e) {
  if (watched == frame_ && e->type() == QEvent::Resize && !frame_image_.isNull())
    frame_->set_image(frame_image_, frame_->caption());
  return QWidget::eventFilter(watched, e);
}

void ReplayWindow::show_step() {
  const StepRecord& r = shown_.row.record;
  timeline_->set_position(position_);
  where_->setText(position_text());
  frame_image_ = QImage();
  if (shown_.has_frame) {
    const cv::Mat& m = shown_.image;
    frame_image_ = QImage(m.data, m.cols, m.rows, int(m.step), QImage::Format_BGR888).copy();
    frame_->set_image(frame_image_, frame_text());
  } else {
    frame_->set_placeholder(frame_text());
  }
  weights_->set_step(r.weights, r.has_expert, r.source, false);
  const int dims = int(r.executed.size());
  if (dims_->rowCount() != dims) {
    dims_->setRowCount(dims);
    for (int i = 0; i < dims; ++i) {
      dims_->setVerticalHeaderItem(i, new QTableWidgetItem(tr("dim %1").arg(i)));
      for (int c = 0; c < kDimColumns; ++c) dims_->setItem(i, c, new QTableWidgetItem());
    }
  }
  for (int i = 0; i < dims; ++i) {
    dims_->item(i, 0)->setText(format_p(r.p[i]));
    dims_->item(i, 1)->setText(number(r.rho[i]));
    dims_->item(i, 2)->setText(r.has_expert ? number(r.expert_action[i]) : tr("none"));
    dims_->item(i, 3)->setText(number(r.agent_action[i]));
    dims_->item(i, 4)->setText(number(r.executed[i]));
  }
  scores_->setText(scores_text());
  if (episodes_->currentRow() != int(shown_.episode)) episodes_->selectRow(int(shown_.episode));
}

QString ReplayWindow::episode_label(std::size_t e) const {
  const auto& ep = replay_->episodes()[e];
  return (is_evaluation(ep) ? tr("evaluation (agent alone) ") : tr("teaching episode ")) +
         QString::number(ep.episode);
}

QString ReplayWindow::position_text() const {
  if (!replay_) return {};
  const StepRecord& r = shown_.row.record;
  return tr("%1, step %2 (t = %3 s) | %4 / %5 | policy v%6 | reward %7 | %8%9")
      .arg(episode_label(shown_.episode))
      .arg(shown_.key.step)
      .arg(r.time_s, 0, 'f', 2)
      .arg(position_ + 1)
      .arg(replay_->size())
      .arg(r.policy_version)
      .arg(shown_.row.reward, 0, 'g', 4)
      .arg(shown_.row.in_dataset ? tr("in the dataset") : tr("not in the dataset"))
      .arg(r.policy_fault ? tr(" | POLICY FAULT (agent ignored)") : QString());
}

QString ReplayWindow::frame_text() const {
  if (!replay_) return tr("no session open");
  if (!shown_.has_frame) {
    if (replay_->frame_count() > 0)
      return tr("no camera frame kept up to this step of the episode");
    return QString::fromStdString(replay_->no_frames_reason());
  }
  // The frame is the camera's newest when the step was recorded; the step's state was built
  // from the frame its record names.
  const std::int64_t age = shown_.key.step - shown_.frame.step;
  const std::int64_t state_frame = shown_.row.record.camera_frame;
  return tr("camera frame %1, %2x%3 px%4%5")
      .arg(shown_.frame.camera_frame)
      .arg(shown_.frame.width)
      .arg(shown_.frame.height)
      .arg(age > 0 ? tr(", kept %1 steps before").arg(age) : QString())
      .arg(state_frame >= 0 && state_frame != shown_.frame.camera_frame
               ? tr(" (the state used frame %1)").arg(state_frame)
               : QString());
}

bool ReplayWindow::frame_shown() const { return frame_->has_image(); }

QString ReplayWindow::dimension_cell(int row, int column) const {
  const QTableWidgetItem* item = dims_->item(row, column);
  return item ? item->text() : QString();
}

QString ReplayWindow::episode_cell(int row, int column) const {
  const QTableWidgetItem* item = episodes_->item(row, column);
  return item ? item->text() : QString();
}

QString ReplayWindow::scores_text() const {
  if (!replay_) return {};
  const auto& ep = replay_->episodes()[shown_.episode];
  const QString evals = scores_->property("evaluations").toString();
  return tr("This episode: score %1 (%2). Agent-alone evaluations' scores over the session: %3.")
      .arg(ep.score, 0, 'g', 4)
      .arg(QString::fromStdString(ep.ended ? ep.outcome : "unfinished"))
      .arg(evals.isEmpty() ? tr("none recorded") : evals);
}

void ReplayWindow::step_by(std::int64_t steps) {
  set_playing(false);
  seek(position_ + steps);
}

void ReplayWindow::set_playing(bool on) {
  if (on && (!replay_ || position_ >= replay_->size() - 1)) on = replay_ && seek(0);
  playing_ = on;
  play_->setText(on ? tr("\u25ae\u25ae Pause") : tr("\u25b6 Play"));
  if (on) {
    play_origin_ = double(position_);
    play_clock_->start();
    timer_->start();
  } else {
    timer_->stop();
  }
}

void ReplayWindow::set_speed(double factor) {
  if (playing_) {  // go on from here at the new speed
    play_origin_ = double(position_);
    play_clock_->restart();
  }
  speed_ = factor;
}

void ReplayWindow::tick() {
  if (!playing_ || !replay_) return;
  const double elapsed_s = double(play_clock_->nsecsElapsed()) * 1e-9;
  const auto target = std::int64_t(play_origin_ + elapsed_s * rate_hz_ * speed_);
  if (target >= replay_->size() - 1) {
    seek(replay_->size() - 1);
    set_playing(false);
    return;
  }
  if (target != position_ && !seek(target)) set_playing(false);
}

void ReplayWindow::keyPressEvent(QKeyEvent* e) {
  const std::int64_t n = (e->modifiers() & Qt::ShiftModifier) ? 10 : 1;
  switch (e->key()) {
    case Qt::Key_Space:
      set_playing(!playing_);
      break;
    case Qt::Key_Left:
      step_by(-n);
      break;
    case Qt::Key_Right:
      step_by(n);
      break;
    case Qt::Key_Home:
      step_by(-position_);
      break;
    case Qt::Key_End:
      step_by(steps() - 1 - position_);
      break;
    case Qt::Key_PageUp:
      prev_ep_->click();
      break;
    case Qt::Key_PageDown:
      next_ep_->click();
      break;
    default:
      QWidget::keyPressEvent(e);
  }
}

}  // namespace cubedagger::ui
