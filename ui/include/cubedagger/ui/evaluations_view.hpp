#pragma once
// The agent alone over the session: each evaluation's score (on the scooping robot the balls
// scooped, and whether all three), beside each teaching episode's score and the expert's share
// of a^c, so that an operator sees whether the agent is learning. Results reach the view as they
// arrive: the loop hands each finished episode to a queued call into the GUI thread (it never
// waits for the GUI), and the chart is drawn again only then (or when its size changes). A
// resumed session first shows the results its file kept.

#include <QString>
#include <QWidget>
#include <cstdint>
#include <vector>

#include "cubedagger/session/teaching_loop.hpp"

class QLabel;
class QTableWidget;

namespace cubedagger::ui {

/// What a task's score counts: on the scooping robot balls, three at most; elsewhere the sum of
/// rewards (no full score).
struct ScoreScale {
  QString unit = QStringLiteral("score");
  double full = 0;  ///< the largest score (the scooping robot's three balls); 0: none
  static ScoreScale for_task(const QString& task);
};

/// Results a session file kept from before this run (a resumed session), in the file's order.
struct EarlierResults {
  std::vector<session::EpisodeSummary> episodes;
  /// Said under the title (e.g. "recorded before results were stored: 4 episodes without the
  /// expert's share"); empty when there is nothing to say.
  QString note;
  /// A stored result that could not be read, named with its key and what the panel shows
  /// instead; empty when every stored result was read.
  QString problem;
};

class EvaluationsView : public QWidget {
  Q_OBJECT
 public:
  /// One finished episode as the view shows it.
  struct Entry {
    session::EpisodeSummary result;
    /// Teaching episodes finished before it, counting this one when it is a teaching episode
    /// (the x axis: an evaluation after 5 teaching episodes is drawn at 5.5, between the fifth
    /// and the sixth).
    std::int64_t teaching = 0;
    bool earlier = false;  ///< read from the session file (a resumed session)
  };

  explicit EvaluationsView(QWidget* parent = nullptr);
  ~EvaluationsView() override;

  /// A new session on `task`: forgets what is shown and returns the hand-off for the session's
  /// loop (TeachingLoop::set_result_sink). It runs on the loop thread and only posts the result
  /// into this view's thread as a queued call; results of an earlier session still queued are
  /// dropped.
  session::EpisodeSink begin_session(const QString& task);
  /// The results the session file kept, shown before this run's.
  void set_earlier(EarlierResults earlier);
  /// One finished episode (GUI thread).
  void add_result(const session::EpisodeSummary& result);

  const std::vector<Entry>& entries() const { return entries_; }
  int evaluation_count() const;
  int teaching_count() const;
  const ScoreScale& scale() const { return scale_; }
  /// The newest evaluation in words ("after 5 teaching episodes: 2 of 3 balls"), or what the
  /// panel waits for.
  QString summary_text() const;
  QString note_text() const;
  QString problem_text() const;
  /// Times the chart has been drawn (into its cached image): once per result or size change.
  std::int64_t redraws() const;
  QTableWidget* table() const { return table_; }
  /// The evaluation's score as the table writes it ("2 of 3 balls", "all 3 balls").
  QString score_text(double score) const;

 private:
  class Chart;
  void rebuild();  ///< entries, texts and table from earlier_ and live_
  void fill_table();
  void add_from(std::uint64_t generation, const session::EpisodeSummary& result);

  ScoreScale scale_;
  std::vector<session::EpisodeSummary> earlier_, live_;
  std::vector<Entry> entries_;
  std::uint64_t generation_ = 0;
  QString note_, problem_;
  QLabel* summary_ = nullptr;
  QLabel* note_label_ = nullptr;
  QLabel* problem_label_ = nullptr;
  Chart* chart_ = nullptr;
  QTableWidget* table_ = nullptr;
};

}  // namespace cubedagger::ui
