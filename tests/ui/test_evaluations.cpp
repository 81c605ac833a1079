// The panel of the agent-alone evaluations: it shows the results of a real session as they arrive
// (teaching episodes with an evaluation after each), draws its chart again only when a result
// arrives, keeps the results in the session file as each one ends, shows them again when the
// session is resumed, and opens files without them (older files) or with a malformed one.

#include <sqlite3.h>

#include <QLabel>
#include <QTabWidget>
#include <QTableWidget>
#include <QtTest>
#include <cmath>

#include "cubedagger/record/session_store.hpp"
#include "cubedagger/ui/evaluations_view.hpp"
#include "cubedagger/ui/main_window.hpp"
#include "session_recording.hpp"
#include "session_results.hpp"
#include "studio_window_test.hpp"
#include "test_support.hpp"

using namespace cubedagger;

namespace {

// Runs one SQL statement on a session file, as a file written by an older studio would read.
bool exec_sql(const QString& path, const char* sql) {
  sqlite3* db = nullptr;
  if (sqlite3_open(path.toUtf8().constData(), &db) != SQLITE_OK) return false;
  const bool ok = sqlite3_exec(db, sql, nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_close(db);
  return ok;
}

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

}  // namespace

class EvaluationsTest : public test::StudioWindowTest {
  Q_OBJECT
 private:
  ui::EvaluationsView* view() const { return window_->evaluations(); }

  // A recorded pendulum session of `episodes` teaching episodes, the agent evaluated alone after
  // each, run to its end; returns its file.
  QString record_session(int episodes, const QString& name) {
    const QString file = dir_.filePath(name + ".cdsession");
    auto s = test::small_pendulum();
    s.auto_episodes = episodes;
    s.auto_evaluate_every = 1;
    s.record_path = file;
    if (!window_->start_session(s)) return {};
    window_->start_episode();
    if (!QTest::qWaitFor([&] { return snap()->phase == session::Phase::kFinished; }, 60000))
      return {};
    // The last result reaches the view through the GUI thread's event queue.
    if (!QTest::qWaitFor([&] { return view()->entries().size() == snap()->episodes->size(); }))
      return {};
    return file;
  }

  // The view's entries are the loop's finished episodes, in order, value for value.
  void compare_with_loop(std::size_t earlier) {
    const auto& loop_episodes = *snap()->episodes;
    QTRY_COMPARE_WITH_TIMEOUT(view()->entries().size(), earlier + loop_episodes.size(), 5000);
    std::int64_t teaching =
        view()->entries()[earlier].teaching - (loop_episodes[0].evaluation ? 0 : 1);
    for (std::size_t i = 0; i < loop_episodes.size(); ++i) {
      const auto& shown = view()->entries()[earlier + i];
      const auto& e = loop_episodes[i];
      QCOMPARE(shown.result.evaluation, e.evaluation);
      QCOMPARE(shown.result.score, e.score);
      QCOMPARE(shown.result.expert_share, e.expert_share);
      QCOMPARE(shown.result.diff, e.diff);
      QCOMPARE(shown.result.steps, e.steps);
      if (!e.evaluation) ++teaching;
      QCOMPARE(shown.teaching, teaching);
      QVERIFY(!shown.earlier);
    }
  }

 private slots:
  void init() {
    open_window(false);
    window_->set_question_handler(
        [](const QString&, const QString&, const QStringList&) { return 0; });
  }
  void cleanup() { close_window(); }

  void showsASessionsResultsAsTheyArrive() {
    QCOMPARE(window_->plot_tabs()->currentWidget(), static_cast<QWidget*>(view()));
    // Live: an episode the operator starts, then an evaluation, each shown once it ends while
    // the session goes on.
    auto s = test::small_pendulum();
    s.episode_steps = 400;  // 2 s at 200 Hz
    QVERIFY(window_->start_session(s));
    QVERIFY(view()->summary_text().contains("no evaluation yet"));
    window_->start_episode();
    QTRY_COMPARE_WITH_TIMEOUT(view()->entries().size(), std::size_t(1), 30000);
    QVERIFY(!view()->entries()[0].result.evaluation);
    QCOMPARE(view()->evaluation_count(), 0);
    window_->evaluate();
    QTRY_COMPARE_WITH_TIMEOUT(view()->entries().size(), std::size_t(2), 30000);
    QVERIFY(view()->entries()[1].result.evaluation);
    QCOMPARE(view()->table()->rowCount(), 1);
    compare_with_loop(0);
    // Drawn again only when a result arrives: a second of display frames of a running episode
    // leaves the chart as it was, the episode's end draws it anew.
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kTeaching, 5000);
    QTest::qWait(100);
    const std::int64_t drawn = view()->redraws(), frames = window_->frames();
    QVERIFY(drawn > 0);
    QTest::qWait(1000);
    QVERIFY2(snap()->phase == session::Phase::kTeaching, "the episode ended too early");
    QVERIFY2(window_->frames() > frames + 10, qPrintable(QString::number(window_->frames())));
    QCOMPARE(view()->redraws(), drawn);
    window_->end_episode();
    QTRY_COMPARE_WITH_TIMEOUT(view()->entries().size(), std::size_t(3), 10000);
    QTRY_VERIFY_WITH_TIMEOUT(view()->redraws() > drawn, 5000);

    // An unattended schedule (--evaluate-every 1): three taught, each followed by the agent
    // alone.
    s.episode_steps = 60;
    s.auto_episodes = 3;
    s.auto_evaluate_every = 1;
    QVERIFY(window_->start_session(s));
    QVERIFY(view()->entries().empty());
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 60000);
    compare_with_loop(0);
    QCOMPARE(view()->teaching_count(), 3);
    QCOMPARE(view()->evaluation_count(), 3);
    QVERIFY(view()->entries()[1].result.evaluation);
    QCOMPARE(view()->entries()[1].teaching, 1);  // the evaluation after the first episode
    // The table: one row per evaluation, its score and the teaching episode before it.
    QTableWidget* t = view()->table();
    QCOMPARE(t->rowCount(), 3);
    for (int r = 0; r < 3; ++r) {
      const auto& eval = view()->entries()[std::size_t(2 * r + 1)].result;
      const auto& taught = view()->entries()[std::size_t(2 * r)].result;
      QCOMPARE(t->item(r, 1)->text(), QString::number(r + 1));
      QCOMPARE(t->item(r, 2)->text(), view()->score_text(eval.score));
      QCOMPARE(t->item(r, 3)->text(), QString::number(taught.score, 'g', 3));
      QCOMPARE(t->item(r, 4)->text(),
               QStringLiteral("%1 %").arg(100 * taught.expert_share, 0, 'f', 0));
    }
    QVERIFY2(view()->summary_text().contains("after 3 teaching episodes"),
             qPrintable(view()->summary_text()));
    // A new session starts empty.
    QVERIFY(window_->start_session(s));
    QVERIFY(view()->entries().empty());
    QCOMPARE(view()->table()->rowCount(), 0);
  }

  void keepsTheResultsInTheSessionFileAndShowsThemOnResume() {
    const QString file = record_session(2, "resumed");
    QVERIFY2(!file.isEmpty(), qPrintable(window_->error_text()));
    compare_with_loop(0);
    // In the file as each episode ended: read while the session still runs (the recorder's
    // writer has committed them; nothing waits for the session's end).
    QVERIFY(window_->loop()->recording_status(5.0).ok());
    const studio::StoredResults stored = studio::read_stored_results(file.toStdString());
    const auto live = view()->entries();
    QCOMPARE(stored.episodes.size(), live.size());
    QCOMPARE(stored.from_rows, std::int64_t(0));
    QVERIFY(stored.problems.empty());
    for (std::size_t i = 0; i < live.size(); ++i) {
      QCOMPARE(stored.episodes[i].episode, std::int64_t(i));
      QCOMPARE(stored.episodes[i].evaluation, live[i].result.evaluation);
      QVERIFY(same(stored.episodes[i].score, live[i].result.score));
      QVERIFY(same(stored.episodes[i].expert_share, live[i].result.expert_share));
      QVERIFY(same(stored.episodes[i].diff, live[i].result.diff));
      QCOMPARE(stored.episodes[i].steps, live[i].result.steps);
    }
    window_->end_session();
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));

    // Resumed: the earlier results are shown at once, this run's follow them.
    QVERIFY2(window_->resume_from(file), qPrintable(window_->error_text()));
    QCOMPARE(view()->entries().size(), live.size());
    for (std::size_t i = 0; i < live.size(); ++i) {
      QVERIFY(view()->entries()[i].earlier);
      QCOMPARE(view()->entries()[i].result.score, live[i].result.score);
      QCOMPARE(view()->entries()[i].result.expert_share, live[i].result.expert_share);
    }
    QVERIFY(view()->problem_text().isEmpty());
    QVERIFY(view()->note_text().isEmpty());
    QCOMPARE(view()->table()->rowCount(), 2);
    window_->start_episode();  // the same schedule: 2 taught, each followed by an evaluation
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 60000);
    compare_with_loop(live.size());
    QCOMPARE(view()->teaching_count(), 4);
    QCOMPARE(view()->table()->rowCount(), 4);
    QCOMPARE(view()->table()->item(3, 1)->text(), QStringLiteral("4"));
    window_->end_session();
    const studio::StoredResults after = studio::read_stored_results(file.toStdString());
    QCOMPARE(after.episodes.size(), std::size_t(8));
    QCOMPARE(after.episodes.back().episode, std::int64_t(7));
  }

  void opensAFileWithoutStoredResults() {
    const QString file = record_session(2, "older");
    QVERIFY2(!file.isEmpty(), qPrintable(window_->error_text()));
    const auto live = view()->entries();
    window_->end_session();
    // As a file recorded before the results were stored reads: no such meta value.
    QVERIFY(exec_sql(file, "DELETE FROM meta WHERE key LIKE 'episode_result/%'"));
    {
      record::SessionStore store(file.toStdString(), record::OpenMode::kReadOnly);
      QCOMPARE(QString::fromStdString(store.verify()), QStringLiteral("ok"));
    }
    QVERIFY2(window_->resume_from(file), qPrintable(window_->error_text()));
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));
    QVERIFY(view()->problem_text().isEmpty());
    QVERIFY2(view()->note_text().contains("4 of the 4 earlier episodes"),
             qPrintable(view()->note_text()));
    // The kind and the score come from the episode table; the expert's share was never stored.
    QCOMPARE(view()->entries().size(), live.size());
    for (std::size_t i = 0; i < live.size(); ++i) {
      QCOMPARE(view()->entries()[i].result.evaluation, live[i].result.evaluation);
      QCOMPARE(view()->entries()[i].result.score, live[i].result.score);
      QCOMPARE(view()->entries()[i].result.steps, live[i].result.steps);
      QVERIFY(std::isnan(view()->entries()[i].result.expert_share));
    }
    QCOMPARE(view()->table()->item(1, 4)->text(), QStringLiteral("\u2013"));
    QCOMPARE(view()->evaluation_count(), 2);
  }

  void aMalformedStoredResultIsNamedAndTheSessionStillResumes() {
    const QString file = record_session(2, "malformed");
    QVERIFY2(!file.isEmpty(), qPrintable(window_->error_text()));
    const auto live = view()->entries();
    window_->end_session();
    {
      record::SessionStore store(file.toStdString(), record::OpenMode::kReadWrite);
      store.begin_transaction();
      store.set_meta(studio::episode_result_key(1), "{\"evaluation\": true, \"score\": ");
      store.set_meta(studio::episode_result_key(2), "{\"evaluation\": false}");
      store.commit();
    }
    const studio::StoredResults stored = studio::read_stored_results(file.toStdString());
    QCOMPARE(stored.problems.size(), std::size_t(2));
    QVERIFY2(QString::fromStdString(stored.problems[0]).contains("episode_result/1"),
             stored.problems[0].c_str());
    QVERIFY2(QString::fromStdString(stored.problems[1]).contains("'steps' is missing"),
             stored.problems[1].c_str());

    QVERIFY2(window_->resume_from(file), qPrintable(window_->error_text()));
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));
    const QString problem = view()->problem_text();
    QVERIFY2(problem.contains("2 stored result(s)") && problem.contains("episode_result/1") &&
                 problem.contains("episode_result/2") && problem.contains("opens regardless"),
             qPrintable(problem));
    QVERIFY(view()->findChild<QLabel*>("evaluationsProblem")->isVisibleTo(view()));
    // Every episode is still shown: the two from their rows, the others as stored.
    QCOMPARE(view()->entries().size(), live.size());
    QCOMPARE(view()->entries()[1].result.score, live[1].result.score);
    QVERIFY(std::isnan(view()->entries()[1].result.expert_share));
    QCOMPARE(view()->entries()[0].result.expert_share, live[0].result.expert_share);
    // The resumed session teaches on and its results are stored.
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 60000);
    window_->end_session();
    const studio::StoredResults after = studio::read_stored_results(file.toStdString());
    QCOMPARE(after.episodes.size(), std::size_t(8));
    QCOMPARE(after.problems.size(), std::size_t(2));
  }

  void scoresOfTheScoopingRobotCountBalls() {
    // The panel alone, fed results as the loop hands them over: balls out of three.
    ui::EvaluationsView v;
    v.resize(400, 520);
    const auto sink = v.begin_session(QStringLiteral("scoop"));
    QCOMPARE(v.scale().full, 3.0);
    session::EpisodeSummary taught;
    taught.score = 3;
    taught.expert_share = 0.62;
    session::EpisodeSummary alone;
    alone.evaluation = true;
    alone.score = 2;
    sink(taught);  // queued: nothing until the GUI thread runs the call
    sink(alone);
    QVERIFY(v.entries().empty());
    QTRY_COMPARE(v.entries().size(), std::size_t(2));
    QCOMPARE(v.table()->item(0, 2)->text(), QStringLiteral("2 of 3 balls"));
    QCOMPARE(v.table()->item(0, 3)->text(), QStringLiteral("3"));
    QCOMPARE(v.table()->item(0, 4)->text(), QStringLiteral("62 %"));
    alone.score = 3;
    sink(alone);
    QTRY_COMPARE(v.table()->rowCount(), 2);
    QCOMPARE(v.table()->item(1, 2)->text(), QStringLiteral("all 3 balls"));
    QCOMPARE(v.table()->item(1, 3)->text(), QStringLiteral("\u2013"));  // no teaching between
    QVERIFY2(v.summary_text().contains("all 3 balls"), qPrintable(v.summary_text()));
    QVERIFY2(!v.summary_text().contains("best"), qPrintable(v.summary_text()));
    alone.score = 1;
    sink(alone);
    QTRY_COMPARE(v.table()->rowCount(), 3);
    QVERIFY2(v.summary_text().contains("after 1 teaching episode: <b>1 of 3 balls</b> (evaluation "
                                       "3); best all 3 balls, after 1"),
             qPrintable(v.summary_text()));
    // A result of an earlier session still queued is dropped.
    sink(alone);
    v.begin_session(QStringLiteral("scoop"));
    QTest::qWait(50);
    QVERIFY(v.entries().empty());
    QCOMPARE(ui::ScoreScale::for_task(QStringLiteral("pendulum")).full, 0.0);
  }
};

QTEST_MAIN(EvaluationsTest)
#include "test_evaluations.moc"
