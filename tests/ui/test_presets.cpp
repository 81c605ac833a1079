// One definition of the learning settings (cubedagger/presets.hpp): the studio's engine for the
// scooping robot is scoop-study's for the protocol, field by field, both as the preset gives it
// and as scoop-study's defaults with the protocol's four options; the studio's simulated tasks
// train as `cubedagger run` does; and every departure the studio uses is named in its summary.

#include <QtTest>

#include "cubedagger/presets.hpp"
#include "cubedagger/record/session_config.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/scoop_study.hpp"
#include "cubedagger/ui/session_settings.hpp"
#include "test_support.hpp"

using namespace cubedagger;

namespace {

// The engine configuration as the session file stores it: every field the engine reads.
QString as_json(const EngineConfig& c) {
  return QString::fromStdString(record::engine_config_json(c).dump());
}

// The studio's settings for a task as a new session starts them.
ui::SessionSettings studio(const QString& task, const QString& method) {
  ui::SessionSettings s;
  s.task = task;
  s.method = method;
  s.apply_task_defaults();
  s.apply_method_defaults();
  return s;
}

}  // namespace

class PresetsTest : public QObject {
  Q_OBJECT
 private slots:
  void studioScoopTrainsAsScoopStudysProtocol() {
    const ui::SessionSettings s = studio("scoop", "C3");
    QCOMPARE(s.action, QStringLiteral("rate"));
    EngineConfig mine = s.engine_config();
    // scoop-study's protocol: its defaults with the README's four options.
    study::ScoopStudyOptions o;
    o.action = scoop::ScoopActionMode::kRate;
    o.nll_beta = 1;
    o.epochs_per_episode = 10;
    o.sigma_bar = 1;
    const EngineConfig theirs = study::scoop_engine_config(o, "C3", 902, mine.seed);
    study::ScoopStudyOptions p;
    p.apply_preset(LearningPreset::kScoopProtocol);
    QVERIFY(p.action == scoop::ScoopActionMode::kRate);
    const EngineConfig preset = study::scoop_engine_config(p, "C3", 902, mine.seed);
    // What the teaching loop sets for itself: the sizes of its parts, the robot's period and
    // background training.
    mine.policy.state_dim = theirs.policy.state_dim;
    mine.policy.action_dim = theirs.policy.action_dim;
    mine.control_period_s = theirs.control_period_s;
    mine.training = theirs.training;
    QCOMPARE(as_json(mine), as_json(theirs));
    QCOMPARE(as_json(preset), as_json(theirs));
    QVERIFY(mine.normalization == InputNormalization::kNone);
    QVERIFY(mine.optimizer.bias_correction == BiasCorrection::kAdaptive);
  }

  void everyDepartureOfTheStudioIsNamed() {
    const ui::SessionSettings s = studio("scoop", "C3");
    QCOMPARE(s.learning_summary(), test::kScoopDepartures);
    QCOMPARE(s.learning_summary(true), test::kScoopDeparturesShort);
    // A resumed session names its own file's settings.
    ui::SessionSettings old = s;
    old.normalization = InputNormalization::kEveryEpoch;
    old.bias_correction = BiasCorrection::kStep;
    QVERIFY2(old.learning_summary().contains("input normalisation every-epoch"),
             qPrintable(old.learning_summary()));
    QVERIFY(!old.learning_summary().contains("bias"));
    QVERIFY(old.engine_config().normalization == InputNormalization::kEveryEpoch);
    QCOMPARE(studio("pendulum", "C3").learning_summary(),
             QStringLiteral("the paper's learning settings"));
  }

  void studioSimulatedTasksTrainAsRunDoes() {
    const ui::SessionSettings s = studio("pendulum", "C3");
    EngineConfig mine = s.engine_config();
    auto env = sim::make_task("pendulum");
    const EngineConfig theirs = study::simulation_engine_config(*env, "C3", mine.seed);
    mine.policy.state_dim = theirs.policy.state_dim;
    mine.policy.action_dim = theirs.policy.action_dim;
    mine.control_period_s = theirs.control_period_s;
    mine.training = theirs.training;
    QCOMPARE(as_json(mine), as_json(theirs));
    // A new SessionSettings is the pendulum's preset.
    EngineConfig fresh = ui::SessionSettings{}.engine_config();
    fresh.policy.state_dim = theirs.policy.state_dim;
    fresh.policy.action_dim = theirs.policy.action_dim;
    fresh.control_period_s = theirs.control_period_s;
    fresh.training = theirs.training;
    QCOMPARE(as_json(fresh), as_json(theirs));
  }

  void presetsHaveNames() {
    for (const auto& n : enum_names(LearningPreset{}))
      QVERIFY(learning_preset_from_string(n.name) == n.value);
    QVERIFY_THROWS_EXCEPTION(std::invalid_argument, learning_preset_from_string("fast"));
    // The engine's own default is the paper's, the simulation study's.
    QVERIFY(EngineConfig{}.normalization ==
            learning_preset(LearningPreset::kSimulationStudy).normalization);
  }
};

QTEST_GUILESS_MAIN(PresetsTest)
#include "test_presets.moc"
