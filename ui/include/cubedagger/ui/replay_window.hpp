#pragma once
// The replay of a recorded session (File > Replay session..., cubedagger-studio --replay FILE):
// a timeline over every stored step with the episodes' boundaries, play, pause, step and speed
// (keys: space, left and right, shift for 10 steps, page up/down for episodes, home and end),
// and for the step under the cursor the camera frame the session kept, the consensus weights, the
// per-dimension p_i and rho_i, the actions (the expert's a, the agents' mean a^pi and the
// executed a^c) and the episodes' scores, the agent-alone evaluations among them. Each seek
// reads one step and one frame through the file's indexes (record::SessionReplay); nothing else
// is loaded.

#include <QImage>
#include <QString>
#include <QWidget>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include "cubedagger/record/session_replay.hpp"

class QComboBox;
class QElapsedTimer;
class QHBoxLayout;
class QLabel;
class QPushButton;
class QSplitter;
class QTableWidget;
class QTimer;

namespace cubedagger::ui {

class ImageView;
class WeightBars;

/// The timeline: one band per episode (teaching episodes grey, agent-alone evaluations green),
/// ticks at the boundaries and the cursor. Click or drag to seek.
class ReplayTimeline : public QWidget {
  Q_OBJECT
 public:
  explicit ReplayTimeline(QWidget* parent = nullptr);
  /// Timeline length, each episode's first position and whether it was an evaluation.
  void set_episodes(std::int64_t steps, std::vector<std::int64_t> starts,
                    std::vector<bool> evaluation);
  void set_position(std::int64_t position);
  std::int64_t position() const { return position_; }
  QSize sizeHint() const override { return {900, 44}; }
  QSize minimumSizeHint() const override { return {300, 36}; }

 signals:
  void seek_requested(qint64 position);

 protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent* e) override;
  void mouseMoveEvent(QMouseEvent* e) override;

 private:
  std::int64_t position_at(double x) const;
  double x_of(std::int64_t position) const;
  std::int64_t steps_ = 0, position_ = 0;
  std::vector<std::int64_t> starts_;
  std::vector<bool> evaluation_;
};

class ReplayWindow : public QWidget {
  Q_OBJECT
 public:
  explicit ReplayWindow(QWidget* parent = nullptr);
  ~ReplayWindow() override;

  /// Open a session file; false (and error_text()) when it cannot be replayed: missing, not a
  /// session, corrupt, a newer format, no steps. The window then keeps what it showed.
  bool open(const QString& path);
  QString error_text() const { return error_; }
  bool is_open() const { return replay_ != nullptr; }

  /// Show timeline position `position` (clamped). Returns false when the step could not be read
  /// (error_text() says why; the window shows it).
  bool seek(std::int64_t position);
  void step_by(std::int64_t steps);
  void set_playing(bool on);
  bool playing() const { return playing_; }
  /// Playback speed, a factor of the recorded rate.
  void set_speed(double factor);

  // What is shown (for tests and the accessible names).
  std::int64_t position() const { return position_; }
  std::int64_t steps() const { return replay_ ? replay_->size() : 0; }
  const record::SessionReplay::Step& shown() const { return shown_; }
  QString position_text() const;
  QString frame_text() const;  ///< the frame's caption, or why there is none
  bool frame_shown() const;
  const WeightBars& weight_bars() const { return *weights_; }
  /// The text of dimension `row` in `column` of the table (0 p_i, 1 rho_i, 2 a, 3 a^pi, 4 a^c).
  QString dimension_cell(int row, int column) const;
  QString scores_text() const;
  /// The episodes table: row = episode, column 0 index .. 4 score, 5 expert's share, 6 Diff.
  QString episode_cell(int row, int column) const;
  double last_seek_ms() const { return last_seek_ms_; }
  /// The whole file's check, which runs on a thread of its own after open() (the window opens
  /// at once and is used meanwhile): "checking the file...", "file check: ok" or the damage found.
  QString check_text() const;
  bool check_running() const { return check_thread_.joinable() && !check_done_; }

 protected:
  void keyPressEvent(QKeyEvent* e) override;
  bool eventFilter(QObject* watched, QEvent* e) override;

 private:
  void build();
  // The parts build() lays out top to bottom.
  QSplitter* build_views();
  QHBoxLayout* build_controls();
  void connect_controls();
  QTableWidget* build_episodes();
  void fill_episodes();
  void show_step();
  void tick();
  void start_check(const QString& path);
  void cancel_check();
  QString episode_label(std::size_t e) const;

  std::unique_ptr<record::SessionReplay> replay_;
  record::SessionReplay::Step shown_;
  QImage frame_image_;  // the shown frame as decoded (the view scales it to its size)
  std::int64_t position_ = 0;
  bool playing_ = false;
  double speed_ = 1, rate_hz_ = 30;
  double play_origin_ = 0;  // timeline position when playing started (fractional)
  std::unique_ptr<QElapsedTimer> play_clock_;
  double last_seek_ms_ = 0;
  QString error_;
  std::shared_ptr<record::SessionReplay::FileCheck> check_;
  std::thread check_thread_;
  bool check_done_ = false;

  QLabel *title_ = nullptr, *where_ = nullptr, *scores_ = nullptr, *status_ = nullptr,
         *check_label_ = nullptr;
  ImageView* frame_ = nullptr;
  WeightBars* weights_ = nullptr;
  QTableWidget* dims_ = nullptr;
  QTableWidget* episodes_ = nullptr;
  ReplayTimeline* timeline_ = nullptr;
  QPushButton *play_ = nullptr, *back_ = nullptr, *forward_ = nullptr, *prev_ep_ = nullptr,
              *next_ep_ = nullptr;
  QComboBox* speed_box_ = nullptr;
  QTimer* timer_ = nullptr;
};

}  // namespace cubedagger::ui
