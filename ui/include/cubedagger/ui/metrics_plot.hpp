#pragma once
// Per-episode metrics across the session: the paper's Diff (|a - a^c| during data collection) and
// Score (sum of rewards), teaching episodes as a line, evaluations of the agent alone as green
// diamonds, and the episode in progress as a hollow marker.

#include <QWidget>
#include <memory>
#include <vector>

#include "cubedagger/session/teaching_loop.hpp"

namespace cubedagger::ui {

class MetricsPlot : public QWidget {
  Q_OBJECT
 public:
  explicit MetricsPlot(QWidget* parent = nullptr);
  void set_episodes(std::shared_ptr<const std::vector<session::EpisodeSummary>> episodes);
  /// The episode in progress (drawn hollow); `active` false hides it.
  void set_current(bool active, std::int64_t episode, double score, double diff, bool evaluation);
  QSize sizeHint() const override { return {380, 300}; }
  int episode_count() const { return episodes_ ? int(episodes_->size()) : 0; }
  /// The newest evaluation of the agent alone as text ("agent alone, episode 5: score 123"), or
  /// empty before the first one. Shown above the score panel.
  QString evaluation_text() const;

 protected:
  void paintEvent(QPaintEvent*) override;

 private:
  void draw_panel(QPainter& p, const QRectF& r, const QString& title, bool score);
  void draw_evaluation_note(QPainter& p, const QRectF& plot, const QFont& small,
                            const QFontMetricsF& sm) const;
  std::shared_ptr<const std::vector<session::EpisodeSummary>> episodes_;
  bool current_active_ = false, current_eval_ = false;
  std::int64_t current_episode_ = 0;
  double current_score_ = 0, current_diff_ = 0;
};

}  // namespace cubedagger::ui
