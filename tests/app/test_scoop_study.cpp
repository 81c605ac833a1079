// Tests of app/study/src/scoop_study.cpp: a short, seeded version of the real-robot protocol on the
// simulated scooping robot, its reproducibility, its resumable study directory, and the rung of
// the learning ladder that zeroes the camera features.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <set>
#include <vector>

#include "cubedagger/scoop/visual_scoop.hpp"
#include "cubedagger/study/scoop_study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study {
namespace {

namespace fs = std::filesystem;

ScoopStudyOptions short_protocol() {
  ScoopStudyOptions o;
  o.state = ScoopState::kPrivileged;
  o.episodes = 3;
  o.steps = 240;
  o.test_every = 3;
  o.final_tests = 2;
  o.test_untrained = true;
  o.hidden = {48, 48};
  o.heads = 4;
  o.lr = 1e-3;
  o.normalization = InputNormalization::kNone;
  o.progress = false;
  return o;
}

TEST(ScoopStudy, ShortProtocolIsSeededAndBitReproducible) {
  const ScoopStudyOptions o = short_protocol();
  const ScoopTrialResult a = run_scoop_trial(o, "C3", "expert", 0);
  const ScoopTrialResult b = run_scoop_trial(o, "C3", "expert", 0);
  ASSERT_EQ(a.episodes.size(), 3u);
  ASSERT_EQ(a.tests.size(), 1u + 1u + 2u);  // untrained, after episode 3, two final tests
  for (std::size_t i = 0; i < a.episodes.size(); ++i) {
    EXPECT_EQ(a.episodes[i].score, b.episodes[i].score);
    EXPECT_EQ(a.episodes[i].diff, b.episodes[i].diff);
    EXPECT_EQ(a.episodes[i].fit_error, b.episodes[i].fit_error);
    EXPECT_EQ(a.episodes[i].rows, b.episodes[i].rows);
  }
  for (std::size_t i = 0; i < a.tests.size(); ++i) {
    EXPECT_EQ(a.tests[i].env_seed, b.tests[i].env_seed);
    EXPECT_EQ(a.tests[i].score, b.tests[i].score);
    EXPECT_EQ(a.tests[i].steps, b.tests[i].steps);
  }
  // The scripted expert teaches: it scoops while it holds most of the weight.
  EXPECT_GE(a.episodes[0].score, 2);
  EXPECT_EQ(a.tests[0].after_episode, 0);
  EXPECT_TRUE(a.tests.back().final_test);
}

TEST(ScoopStudy, TestSeedsAreDisjointFromTeachingSeeds) {
  std::set<std::uint64_t> teach;
  for (int trial = 0; trial < 3; ++trial)
    for (int e = 0; e < 30; ++e) teach.insert(scoop_teaching_seed(0, trial, e));
  EXPECT_EQ(teach.size(), 90u);
  for (int trial = 0; trial < 3; ++trial)
    for (int k = 0; k < 20; ++k) EXPECT_EQ(teach.count(scoop_test_seed(0, trial, k)), 0u);
}

// The ensemble fits the recorded teacher: the mean error on the dataset falls as episodes add
// data and epochs (the closed-loop score is the study's, docs/learning.md).
TEST(ScoopStudy, TrainingFitsTheTeachersActions) {
  ScoopStudyOptions o = short_protocol();
  o.episodes = 4;
  o.epochs_per_episode = 5;
  o.test_every = 0;
  o.final_tests = 0;
  o.test_untrained = false;
  const ScoopTrialResult r = run_scoop_trial(o, "BC", "expert", 1);
  ASSERT_EQ(r.episodes.size(), 4u);
  EXPECT_LT(r.episodes.back().fit_error, 0.6 * r.episodes.front().fit_error);
  EXPECT_EQ(r.episodes.back().rows, 4 * 240);
}

// The short protocol cut to one teaching episode of `steps` steps, then `final_tests` tests.
ScoopStudyOptions one_episode(int steps, int final_tests) {
  ScoopStudyOptions o = short_protocol();
  o.episodes = 1;
  o.steps = steps;
  o.test_every = 0;
  o.final_tests = final_tests;
  o.test_untrained = false;
  return o;
}

// A study of one trial of `condition`: one teaching episode of `steps` steps, then one test.
ScoopStudyOptions one_episode_study(const fs::path& dir, const std::string& condition, int steps) {
  fs::remove_all(dir);
  ScoopStudyOptions o = one_episode(steps, 1);
  o.out = dir;
  o.conditions = {condition};
  o.trials = 1;
  return o;
}

TEST(ScoopStudy, StudyDirectoryResumesAndRefusesOtherOptions) {
  const fs::path dir = fs::temp_directory_path() / "cubedagger_scoop_study_test";
  ScoopStudyOptions o = one_episode_study(dir, "EV1", 60);
  ASSERT_EQ(run_scoop_study(o), 0);
  const fs::path trial = dir / "EV1_expert" / "trial_0";
  ASSERT_TRUE(fs::exists(trial / "done"));
  const Table tests = Table::read(trial / "tests.csv", {"after_episode", "final", "score"});
  EXPECT_EQ(tests.rows(), 1u);
  EXPECT_TRUE(fs::exists(dir / "summary.md"));
  EXPECT_TRUE(fs::exists(dir / "scoop_study.png"));
  // Provenance: the build and the command of every invocation.
  EXPECT_NE(read_text(dir / "build.json").find("\"cpu_simd\""), std::string::npos);
  EXPECT_NE(read_text(dir / "runs.log").find("commit="), std::string::npos);
  // A second run finds the trial done and leaves it alone.
  const auto stamp = fs::last_write_time(trial / "tests.csv");
  ASSERT_EQ(run_scoop_study(o), 0);
  EXPECT_EQ(fs::last_write_time(trial / "tests.csv"), stamp);
  ScoopStudyOptions other = o;
  other.lr = 5e-4;
  EXPECT_THROW(run_scoop_study(other), std::runtime_error);
  EXPECT_THROW(run_scoop_trial(o, "EV3", "expert", 0), std::invalid_argument);
  EXPECT_THROW(run_scoop_trial(o, "C3", "robot", 0), std::invalid_argument);
  fs::remove_all(dir);
}

// The simulated human answers 200 ms late. Labelling the state it saw, the scripted expert then
// misses the balls; anticipating its delay on a model of the robot, it scoops all three while it
// is in control (behaviour cloning: the teacher always acts).
TEST(ScoopStudy, AnticipatingSimulatedHumanTeachesDespiteItsDelay) {
  ScoopStudyOptions o = one_episode_study(fs::path(), "BC", 450);
  o.action = scoop::ScoopActionMode::kRate;
  o.teachers = {"human"};
  o.human_delay_ms = 200;
  o.human_noise = 0.05;
  o.final_tests = 0;
  o.human_anticipates = true;
  const ScoopTrialResult anticipating = run_scoop_trial(o, "BC", "human", 0);
  o.human_anticipates = false;
  const ScoopTrialResult late = run_scoop_trial(o, "BC", "human", 0);
  ASSERT_EQ(anticipating.episodes.size(), 1u);
  ASSERT_EQ(late.episodes.size(), 1u);
  EXPECT_EQ(anticipating.episodes[0].score, 3);
  EXPECT_LT(late.episodes[0].score, anticipating.episodes[0].score);
}

// The simulated person teaches through the protocol: its deflections are the labels (rate
// actions), recorded as the dataset's rows, the same for a seed and different across trials.
TEST(ScoopStudy, SimulatedPersonTeachesThroughTheProtocol) {
  ScoopStudyOptions o = one_episode_study(fs::path(), "BC", 150);
  o.action = scoop::ScoopActionMode::kRate;
  o.teachers = {"person"};
  o.final_tests = 0;
  const ScoopTrialResult a = run_scoop_trial(o, "BC", "person", 0);
  const ScoopTrialResult b = run_scoop_trial(o, "BC", "person", 0);
  const ScoopTrialResult other = run_scoop_trial(o, "BC", "person", 1);
  ASSERT_EQ(a.episodes.size(), 1u);
  EXPECT_EQ(a.episodes[0].rows, 150);
  EXPECT_EQ(a.episodes[0].train_loss, b.episodes[0].train_loss);
  EXPECT_NE(a.episodes[0].train_loss, other.episodes[0].train_loss);
  EXPECT_EQ(a.episodes[0].expert_share, 1.0);  // behaviour cloning: the person drives
  EXPECT_THROW(run_scoop_trial(o, "BC", "someone", 0), std::invalid_argument);
  // A study taught by the person records its parameters with the options.
  const fs::path dir = fs::temp_directory_path() / "cubedagger_scoop_study_person_test";
  ScoopStudyOptions study = one_episode_study(dir, "BC", 30);
  study.teachers = {"person"};
  study.final_tests = 0;
  ASSERT_EQ(run_scoop_study(study), 0);
  EXPECT_NE(read_text(dir / "options.json").find("\"crossover_rad_s\": 4.0"), std::string::npos)
      << read_text(dir / "options.json");
  fs::remove_all(dir);
}

// The report counts the control tests with the features zeroed apart from the final tests, and
// reads tests.csv files written before those columns existed.
TEST(ScoopStudy, ReportKeepsTheControlTestsApartFromTheFinalTests) {
  const fs::path dir = fs::temp_directory_path() / "cubedagger_scoop_report_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "C3_expert" / "trial_0");
  fs::create_directories(dir / "EV1_expert" / "trial_0");
  const std::string episodes = "episode,score,diff\n1,3,0.1\n";
  std::ofstream(dir / "C3_expert" / "trial_0" / "episodes.csv") << episodes;
  std::ofstream(dir / "EV1_expert" / "trial_0" / "episodes.csv") << episodes;
  std::ofstream(dir / "C3_expert" / "trial_0" / "tests.csv")
      << "after_episode,final,env_seed,steps,score,features_zeroed,label_error\n"
         "1,1,7,100,3,0,0.1\n1,1,7,1800,1,1,0.5\n1,1,8,1800,2,0,0.3\n1,1,8,1800,0,1,0.6\n";
  std::ofstream(dir / "EV1_expert" / "trial_0" / "tests.csv")
      << "after_episode,final,env_seed,steps,score\n1,1,7,100,3\n";
  write_scoop_report(dir);
  const Table t = Table::read(dir / "summary.csv", {"group", "final_tests", "zeroed_tests"});
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_EQ(t.cell(0, "group"), "C3_expert");
  EXPECT_EQ(t.number(0, "final_tests"), 2);
  EXPECT_EQ(t.number(0, "final_all_three"), 1);
  EXPECT_DOUBLE_EQ(t.number(0, "final_mean_balls"), 2.5);
  EXPECT_NEAR(t.number(0, "final_label_error"), 0.2, 1e-12);
  EXPECT_EQ(t.number(0, "zeroed_tests"), 2);
  EXPECT_EQ(t.number(0, "zeroed_all_three"), 0);
  EXPECT_DOUBLE_EQ(t.number(0, "zeroed_mean_balls"), 0.5);
  EXPECT_EQ(t.number(1, "final_tests"), 1);
  EXPECT_EQ(t.number(1, "zeroed_tests"), 0);
  fs::remove_all(dir);
}

// The learning works on the ladder's easiest rung: behaviour cloning on the privileged state with
// the default expert (field, rate labels) and the paper's learning settings, 10 short episodes.
// The agent alone, on held-apart seeds, scoops more than the untrained agent (docs/learning.md:
// 4 balls in these 4 final tests against 0 untrained, about 15 s).
TEST(ScoopStudy, TrainedAgentAloneScoopsMoreThanTheUntrainedOne) {
  ScoopStudyOptions o = short_protocol();
  const ScoopStudyOptions papers;  // the paper's learning rate and input normalisation
  o.lr = papers.lr;
  o.normalization = papers.normalization;
  o.episodes = 10;
  o.steps = 900;
  o.test_every = 0;
  o.final_tests = 4;
  o.hidden = {512, 256};
  const ScoopTrialResult r = run_scoop_trial(o, "BC", "expert", 0);
  ASSERT_EQ(r.tests.size(), 5u);
  ASSERT_EQ(r.tests[0].after_episode, 0);
  int trained = 0;
  for (std::size_t i = 1; i < r.tests.size(); ++i) trained += r.tests[i].score;
  const int untrained = r.tests[0].score * (int(r.tests.size()) - 1);
  EXPECT_GE(trained, untrained + 1)
      << "trained: " << trained << " balls in 4 tests; untrained: " << r.tests[0].score
      << " in one";
  for (const auto& e : r.episodes)
    EXPECT_EQ(e.score, 3) << "the expert teaches episode " << e.episode;
}

// The test traces hold, every 5th step, the agent's pose and action and the expert's label in the
// agent's state; with rate labels the expert's label is the target one bounded step on.
TEST(ScoopStudy, TestTracesHoldTheExpertsLabelInTheAgentsState) {
  ScoopStudyOptions o = short_protocol();
  o.episodes = 1;
  o.steps = 60;
  o.test_every = 0;
  o.final_tests = 1;
  o.test_untrained = true;
  o.trace_tests = true;
  const ScoopTrialResult r = run_scoop_trial(o, "BC", "expert", 0);
  ASSERT_EQ(r.traces.size(), 2u);
  EXPECT_EQ(r.traces[0].first, 0);
  EXPECT_EQ(r.traces[1].first, 1);
  const std::string& csv = r.traces[1].second;
  EXPECT_EQ(csv.rfind("step,x,y,z,pitch,yaw,t_x,t_y,t_z,t_pitch,t_yaw,a_x", 0), 0u)
      << csv.substr(0, 80);
  // 60 steps, every 5th: 12 rows and the header.
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 13);
}

// With rate actions (a departure, docs/learning.md) the agent's action and the expert's label are
// rates: the teacher still scoops, and the choice is recorded with the study and must match on
// resume.
TEST(ScoopStudy, RateActionsTeachAndAreRecordedWithTheStudy) {
  const fs::path dir = fs::temp_directory_path() / "cubedagger_scoop_study_rate_test";
  ScoopStudyOptions o = one_episode_study(dir, "BC", 300);
  o.action = scoop::ScoopActionMode::kRate;
  ASSERT_EQ(run_scoop_study(o), 0);
  const Table episodes =
      Table::read(dir / "BC_expert" / "trial_0" / "episodes.csv", {"episode", "score"});
  ASSERT_EQ(episodes.rows(), 1u);
  EXPECT_EQ(episodes.cell(0, "score"), "3") << "the rate-labelled expert teaches on a rate robot";
  std::ifstream in(dir / "options.json");
  const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("\"action\": \"rate\""), std::string::npos) << json;
  ScoopStudyOptions other = o;
  other.action = scoop::ScoopActionMode::kTarget;
  EXPECT_THROW(run_scoop_study(other), std::runtime_error);
  fs::remove_all(dir);
}

// deviations.csv holds each teaching episode's |a_i - a^c_i| per pose axis; their mean is the
// episode's diff of episodes.csv.
TEST(ScoopStudy, DeviationsPerAxisAverageToTheEpisodesDiff) {
  const fs::path dir = fs::temp_directory_path() / "cubedagger_scoop_study_deviations_test";
  ScoopStudyOptions o = one_episode_study(dir, "C3", 300);
  o.action = scoop::ScoopActionMode::kRate;
  o.episodes = 2;     // the first is the expert's alone (nothing trained yet)
  o.sigma_bar = 1.0;  // the protocol's: the agent takes a share of a^c
  ASSERT_EQ(run_scoop_study(o), 0);
  const fs::path trial = dir / "C3_expert" / "trial_0";
  const Table episodes = Table::read(trial / "episodes.csv", {"episode", "diff"});
  const Table deviations =
      Table::read(trial / "deviations.csv", {"episode", "x", "y", "z", "roll", "pitch", "yaw"});
  ASSERT_EQ(deviations.rows(), 2u);
  ASSERT_EQ(episodes.rows(), 2u);
  for (std::size_t r = 0; r < 2; ++r) {
    double sum = 0;
    for (const char* axis : {"x", "y", "z", "roll", "pitch", "yaw"}) {
      EXPECT_GE(deviations.number(r, axis), 0.0) << axis;
      sum += deviations.number(r, axis);
    }
    const double diff = episodes.number(r, "diff");
    EXPECT_NEAR(sum / 6, diff, 1e-6 + 1e-5 * diff) << "episode " << r + 1;
  }
  EXPECT_GT(episodes.number(1, "diff"), 0.0) << "C3's executed action departs from the label";
  fs::remove_all(dir);
}

// The paper's ablation ladder from EnsembleDAgger to CubeDAgger, and one sigma_bar for all.
TEST(ScoopStudy, LadderConditionsAndSigmaBarReachTheEngine) {
  ScoopStudyOptions o = short_protocol();
  const EngineConfig ev2 = scoop_engine_config(o, "EV2", 21, 1);
  EXPECT_EQ(ev2.method.rule, RuleKind::kSwitch);
  EXPECT_DOUBLE_EQ(ev2.method.delta_bar, 0.1);
  EXPECT_FALSE(ev2.method.controlled);
  const EngineConfig c1 = scoop_engine_config(o, "C1", 21, 1);
  EXPECT_EQ(c1.method.rule, RuleKind::kSwitch);
  EXPECT_TRUE(c1.method.controlled);
  EXPECT_DOUBLE_EQ(c1.method.sigma_bar, 0.1) << "the paper's";
  EXPECT_THROW(scoop_engine_config(o, "EV3", 21, 1), std::invalid_argument);
  o.sigma_bar = 0.7;
  for (const char* c : {"EV1", "EV2", "C1", "C2", "C3", "C3-white"})
    EXPECT_DOUBLE_EQ(scoop_engine_config(o, c, 21, 1).method.sigma_bar, 0.7) << c;

  // Recorded with the study when it is not the paper's; a study of the paper's resumes as before.
  const fs::path dir = fs::temp_directory_path() / "cubedagger_scoop_study_sigma_bar_test";
  ScoopStudyOptions s = one_episode_study(dir, "C1", 120);
  s.final_tests = 0;
  s.sigma_bar = 0.5;
  ASSERT_EQ(run_scoop_study(s), 0);
  std::ifstream in(dir / "options.json");
  const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("\"sigma_bar\": 0.5"), std::string::npos) << json;
  ScoopStudyOptions paper = s;
  paper.sigma_bar = 0.1;
  EXPECT_THROW(run_scoop_study(paper), std::runtime_error) << "other options, same directory";
  fs::remove_all(dir);
}

// The ladder's control rung: with the camera features zeroed, the state's 384 feature entries
// are zero and the reservoir runs on the pose alone, so a policy that still scoops replays a path.
// One teaching episode of `steps` steps on a state with the camera (160 x 120), then `final_tests`
// tests.
ScoopStudyOptions one_camera_episode(ScoopState state, int steps, int final_tests) {
  ScoopStudyOptions o = one_episode(steps, final_tests);
  o.state = state;
  o.camera_width = 160;
  o.camera_height = 120;
  return o;
}

// The camera's scene at 160 x 120, `adjust`ed; null, with the reason in `why`, where no EGL
// display can be made.
std::unique_ptr<scoop::VisualScoopEnvironment> small_camera_scene(
    std::string& why, const std::function<void(scoop::VisualScoopConfig&)>& adjust = {}) {
  scoop::VisualScoopConfig cfg;
  cfg.camera_width = 160;
  cfg.camera_height = 120;
  if (adjust) adjust(cfg);
  try {
    return std::make_unique<scoop::VisualScoopEnvironment>(cfg);
  } catch (const std::exception& e) {
    why = e.what();
    return nullptr;
  }
}

TEST(ScoopStudy, BlindRungZeroesTheCameraFeatures) {
  std::string why;
  const auto sighted = small_camera_scene(why);
  if (!sighted) GTEST_SKIP() << "no EGL display can be made here: " << why;
  const auto blind = small_camera_scene(why, [](scoop::VisualScoopConfig& c) { c.blind = true; });
  ASSERT_TRUE(blind) << why;
  VecF s, b;
  sighted->reset(3, s);
  blind->reset(3, b);
  Vec a = Vec::Zero(6);
  for (int t = 0; t < 5; ++t) {
    sighted->step(a, s);
    blind->step(a, b);
  }
  ASSERT_EQ(b.size(), 902);
  EXPECT_EQ(b.segment(6, 384).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(s.segment(6, 384).cwiseAbs().maxCoeff(), 0.1f);
  EXPECT_EQ(b.head(6), s.head(6));
  EXPECT_GT((b.tail(512) - s.tail(512)).cwiseAbs().maxCoeff(), 1e-3f);
  // And the blind rung runs through the protocol.
  const ScoopStudyOptions o = one_camera_episode(ScoopState::kBlind, 60, 1);
  const ScoopTrialResult r = run_scoop_trial(o, "C3", "expert", 0);
  EXPECT_EQ(r.episodes.size(), 1u);
  EXPECT_EQ(r.tests.size(), 1u);
}

TEST(ScoopStudy, VisualBallsRungAppendsTheBallsPositions) {
  std::string why;
  const auto env =
      small_camera_scene(why, [](scoop::VisualScoopConfig& c) { c.with_ball_positions = true; });
  if (!env) GTEST_SKIP() << "no EGL display can be made here: " << why;
  EXPECT_EQ(env->observation_dim(), 911);
  VecF s;
  env->reset(5, s);
  Vec a = Vec::Zero(6);
  env->step(a, s);
  ASSERT_EQ(s.size(), 911);
  const scoop::PrivilegedObservation p = env->robot().privileged();
  for (int b = 0; b < scoop::kBalls; ++b)
    EXPECT_EQ(s.segment(902 + 3 * b, 3), p.ball_position[std::size_t(b)].cast<float>());
  EXPECT_GT(s.segment(6, 384).cwiseAbs().maxCoeff(), 0.1f);
  EXPECT_EQ(scoop_state_from_string("visual-balls"), ScoopState::kVisualBalls);
}

TEST(ScoopStudy, BlindFinalTestsRepeatEachFinalTestWithTheFeaturesZeroed) {
  ScoopStudyOptions o = one_camera_episode(ScoopState::kVisual, 40, 2);
  o.blind_final_tests = true;
  ScoopTrialResult r;
  try {
    r = run_scoop_trial(o, "C3", "expert", 0);
  } catch (const std::runtime_error& e) {
    GTEST_SKIP() << "no EGL display can be made here: " << e.what();
  }
  ASSERT_EQ(r.tests.size(), 4u);
  for (int k = 0; k < 2; ++k) {
    const ScoopTest& seen = r.tests[std::size_t(2 * k)];
    const ScoopTest& zeroed = r.tests[std::size_t(2 * k + 1)];
    EXPECT_TRUE(seen.final_test && zeroed.final_test);
    EXPECT_FALSE(seen.features_zeroed);
    EXPECT_TRUE(zeroed.features_zeroed);
    EXPECT_EQ(zeroed.env_seed, seen.env_seed);
    // The untrained-by-much agent acts on what it sees: without the features it acts otherwise.
    EXPECT_NE(zeroed.label_error, seen.label_error);
    for (const ScoopTest* t : {&seen, &zeroed}) {
      EXPECT_TRUE(std::isfinite(t->label_error));
      EXPECT_GT(t->label_error, 0.0);
    }
  }
  // The control tests leave the seeds of the other tests as they are without them.
  o.blind_final_tests = false;
  const ScoopTrialResult plain = run_scoop_trial(o, "C3", "expert", 0);
  ASSERT_EQ(plain.tests.size(), 2u);
  EXPECT_EQ(plain.tests[0].env_seed, r.tests[0].env_seed);
  EXPECT_EQ(plain.tests[1].env_seed, r.tests[2].env_seed);
  EXPECT_EQ(plain.tests[1].score, r.tests[2].score);
  EXPECT_EQ(plain.tests[1].label_error, r.tests[2].label_error);
  // They need the visual state.
  o.state = ScoopState::kPrivileged;
  o.blind_final_tests = true;
  EXPECT_THROW(run_scoop_trial(o, "C3", "expert", 0), std::invalid_argument);
}

// The in-distribution controls' plumbing: features from elsewhere replace the frame's in the
// state and in the reservoir's input.
TEST(ScoopStudy, AFeatureSourceReplacesTheFramesFeaturesInTheStateAndTheReservoir) {
  std::string why;
  const auto a = small_camera_scene(why);
  if (!a) GTEST_SKIP() << "no EGL display can be made here: " << why;
  const auto owned_b = small_camera_scene(why);
  ASSERT_TRUE(owned_b) << why;
  scoop::VisualScoopEnvironment& b = *owned_b;
  // b runs another seed (other balls) but sees a's features, step by step.
  std::vector<VecF> seen;
  b.set_feature_source([&](std::int64_t step) { return &seen[std::size_t(step)]; });
  VecF sa, sb;
  a->reset(3, sa);
  seen.push_back(sa.segment(6, 384));
  b.reset(8, sb);
  const Vec hold = Vec::Zero(6);
  for (int t = 0; t < 5; ++t) {
    a->step(hold, sa);
    seen.push_back(sa.segment(6, 384));
    b.step(hold, sb);
  }
  EXPECT_EQ(sb, sa) << "the same pose and features must give the same state and reservoir";
  // Its own frames show other balls.
  b.set_feature_source({});
  a->step(hold, sa);
  b.step(hold, sb);
  EXPECT_GT((sb.segment(6, 384) - sa.segment(6, 384)).cwiseAbs().maxCoeff(), 1e-3f);
}

TEST(ScoopStudy, InDistributionControlsReplaceTheFeaturesOfTheControlTestsOnly) {
  ScoopStudyOptions o = one_camera_episode(ScoopState::kVisual, 40, 2);
  o.blind_final_tests = true;
  ScoopTrialResult zero;
  try {
    zero = run_scoop_trial(o, "C3", "expert", 0);
  } catch (const std::runtime_error& e) {
    GTEST_SKIP() << "no EGL display can be made here: " << e.what();
  }
  o.control_features = ScoopStudyOptions::ControlFeatures::kMean;
  const ScoopTrialResult mean = run_scoop_trial(o, "C3", "expert", 0);
  // other-seed needs a test before the first final test.
  o.control_features = ScoopStudyOptions::ControlFeatures::kOtherSeed;
  EXPECT_THROW(run_scoop_trial(o, "C3", "expert", 0), std::invalid_argument);
  o.test_untrained = true;
  const ScoopTrialResult other = run_scoop_trial(o, "C3", "expert", 0);
  o.control_features = ScoopStudyOptions::ControlFeatures::kZero;
  const ScoopTrialResult zero_after_untrained = run_scoop_trial(o, "C3", "expert", 0);
  ASSERT_EQ(zero.tests.size(), 4u);
  ASSERT_EQ(mean.tests.size(), 4u);
  ASSERT_EQ(other.tests.size(), 5u);  // the untrained test first
  for (int k = 0; k < 2; ++k) {
    const std::size_t seen = std::size_t(2 * k), control = seen + 1;
    // The sighted tests are the same whatever the controls see.
    EXPECT_EQ(mean.tests[seen].label_error, zero.tests[seen].label_error);
    EXPECT_EQ(other.tests[seen + 1].label_error, zero_after_untrained.tests[seen + 1].label_error);
    // The controls see other features than zero, and than each other.
    EXPECT_TRUE(mean.tests[control].features_zeroed);
    EXPECT_NE(mean.tests[control].label_error, zero.tests[control].label_error);
    EXPECT_NE(other.tests[control + 1].label_error,
              zero_after_untrained.tests[control + 1].label_error);
    EXPECT_NE(other.tests[control + 1].label_error, mean.tests[control].label_error);
    EXPECT_EQ(other.tests[control + 1].env_seed, other.tests[seen + 1].env_seed);
  }
  EXPECT_EQ(control_features_from_string("other-seed"),
            ScoopStudyOptions::ControlFeatures::kOtherSeed);
  EXPECT_THROW(control_features_from_string("noise"), std::invalid_argument);
}

}  // namespace
}  // namespace cubedagger::study
