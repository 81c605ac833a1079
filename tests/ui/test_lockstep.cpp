// A lockstep studio session is a scoop-study trial: the studio's teaching loop, with the
// factory's teacher, state builder and engine, taught by the scripted expert or by the simulated
// person on the simulated scooping robot for two episodes (training between them) and one
// agent-alone evaluation,
// reproduces `run_scoop_trial` with the same seed and settings exactly: the per-episode rows, the
// test's score, the dataset's bytes and the policy's bytes.

#include <QtTest>
#include <cstring>
#include <vector>

#include "cubedagger/serialization.hpp"
#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/study/scoop_study.hpp"
#include "studio_factory.hpp"

using namespace cubedagger;

namespace {

constexpr int kSteps = 60;
constexpr int kSeed = 3;

// Small enough to train in seconds; the same in both.
ui::SessionSettings studio_settings(const QString& teacher) {
  ui::SessionSettings s;
  s.task = QStringLiteral("scoop");
  s.method = QStringLiteral("C3");
  s.apply_task_defaults();
  s.apply_method_defaults();
  s.teacher = teacher;
  s.hidden = QStringLiteral("32,16");
  s.heads = 4;
  s.epochs_per_episode = 2;
  s.episode_steps = kSteps;
  s.seed = kSeed;
  s.lockstep = true;
  s.auto_episodes = 2;
  s.auto_evaluate_every = 2;
  return s;
}

study::ScoopStudyOptions study_options() {
  study::ScoopStudyOptions o;
  o.apply_preset(LearningPreset::kScoopProtocol);
  o.conditions = {"C3"};
  o.hidden = {32, 16};
  o.heads = 4;
  o.epochs_per_episode = 2;
  o.episodes = 2;
  o.steps = kSteps;
  o.test_every = 2;
  o.final_tests = 0;
  o.end_test_when_done = false;  // the studio's evaluation runs its whole episode
  o.seed = kSeed;
  o.progress = false;
  return o;
}

std::vector<float> dataset_bytes(const Dataset& d, int state_dim, int action_dim) {
  std::vector<float> out;
  for (std::int64_t i = 0; i < d.size(); ++i) {
    out.insert(out.end(), d.state_row(i), d.state_row(i) + state_dim);
    out.insert(out.end(), d.action_row(i), d.action_row(i) + action_dim);
  }
  return out;
}

}  // namespace

class LockstepTest : public QObject {
  Q_OBJECT
 private slots:
  void aLockstepSessionIsAScoopStudyTrial_data() {
    QTest::addColumn<QString>("teacher");
    QTest::newRow("scripted expert") << QStringLiteral("expert");
    // The person's delay, noise and lag run on the loop's step count: the same in both.
    QTest::newRow("simulated person") << QStringLiteral("person");
  }

  void aLockstepSessionIsAScoopStudyTrial() {
    QFETCH(QString, teacher);
    // The study's trial.
    std::vector<float> study_data;
    std::vector<std::uint8_t> study_policy;
    const study::ScoopTrialResult trial = study::run_scoop_trial(
        study_options(), "C3", teacher.toStdString(), 0, {}, {}, [&](const Engine& e) {
          study_data = dataset_bytes(e.dataset(), e.state_dim(), e.action_dim());
          study_policy = encode_policy(e.policy_file());
        });
    QCOMPARE(int(trial.episodes.size()), 2);
    QCOMPARE(int(trial.tests.size()), 1);

    // The studio's session.
    studio::StudioFactory factory;
    factory.set_scene_fps(0);
    std::unique_ptr<session::TeachingLoop> loop = factory.create(studio_settings(teacher), nullptr);
    loop->start();
    QVERIFY(loop->post(session::Command::kStartEpisode));
    QVERIFY2(loop->wait_finished(600), loop->snapshot()->environment_status.message.c_str());
    const auto snap = loop->snapshot();
    const std::vector<std::uint8_t> studio_policy = encode_policy(loop->policy_file());
    loop->stop();
    const Engine& engine = loop->engine();
    const std::vector<float> studio_data =
        dataset_bytes(engine.dataset(), engine.state_dim(), engine.action_dim());

    // Teaching episodes, then the evaluation after the second.
    const auto& episodes = *snap->episodes;
    QCOMPARE(int(episodes.size()), 3);
    for (int e = 0; e < 2; ++e) {
      const session::EpisodeSummary& mine = episodes[std::size_t(e)];
      const study::ScoopEpisode& theirs = trial.episodes[std::size_t(e)];
      QVERIFY(!mine.evaluation);
      QCOMPARE(int(mine.steps), theirs.steps);
      QCOMPARE(mine.score, double(theirs.score));
      QCOMPARE(mine.diff, theirs.diff);
      QCOMPARE(mine.expert_share, theirs.expert_share);
    }
    QVERIFY(episodes[2].evaluation);
    QCOMPARE(int(episodes[2].steps), trial.tests[0].steps);
    QCOMPARE(episodes[2].score, double(trial.tests[0].score));
    QCOMPARE(snap->training.epoch, std::int64_t(4));  // 2 passes after each episode
    QCOMPARE(studio_data.size(), study_data.size());
    QVERIFY(std::memcmp(studio_data.data(), study_data.data(),
                        studio_data.size() * sizeof(float)) == 0);
    QVERIFY(studio_policy == study_policy);
  }
};

QTEST_MAIN(LockstepTest)
#include "test_lockstep.moc"
