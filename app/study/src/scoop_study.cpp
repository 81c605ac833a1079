#include "cubedagger/study/scoop_study.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "cubedagger/random.hpp"
#include "cubedagger/scoop/privileged_scoop.hpp"
#include "cubedagger/scoop/protocol.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/visual_scoop.hpp"
#include "cubedagger/study/job_runner.hpp"
#include "cubedagger/study/progress.hpp"
#include "cubedagger/study/study.hpp"
#include "cubedagger/study/table.hpp"
#include "cubedagger/teachers/scoop_person.hpp"
#include "cubedagger/teachers/simulated_human.hpp"

namespace cubedagger::study {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::uint64_t kPerturbStream = 0x7363'7065'7274'0000ULL;  // "scpert"
constexpr double kPerturbCorrelation = 0.95;  // AR(1) coefficient per control step

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The environment of a rung, with access to its robot for the scripted expert.
struct ScoopEnv {
  std::unique_ptr<Environment> env;
  scoop::ScoopRobot* robot = nullptr;
};

ScoopEnv make_env(const ScoopStudyOptions& o) {
  scoop::ScoopConfig robot;
  robot.episode_steps = o.steps;
  robot.action = o.action;
  robot.balls = o.balls;
  ScoopEnv e;
  if (o.state == ScoopState::kPrivileged) {
    auto p = std::make_unique<scoop::PrivilegedScoopEnvironment>(robot, !o.measured_pose,
                                                                 o.balls_in_net_frame);
    e.robot = &p->robot();
    e.env = std::move(p);
  } else {
    scoop::VisualScoopConfig v;
    v.robot = robot;
    v.pose = o.measured_pose ? scoop::PoseSource::kMeasured : scoop::PoseSource::kTarget;
    v.camera_width = o.camera_width;
    v.camera_height = o.camera_height;
    v.encoder = o.encoder;
    v.blind = o.state == ScoopState::kBlind;
    v.with_ball_positions = o.state == ScoopState::kVisualBalls;
    auto p = std::make_unique<scoop::VisualScoopEnvironment>(v);
    e.robot = &p->robot();
    e.env = std::move(p);
  }
  return e;
}

// Does not own: the expert lives in the trial.
struct BorrowedExpert final : Expert {
  explicit BorrowedExpert(Expert& e) : inner(e) {}
  std::string name() const override { return inner.name(); }
  void reset() override { inner.reset(); }
  void act(const VecF& obs, Vec& a) override { inner.act(obs, a); }
  Expert& inner;
};

std::string trial_dir_name(const std::string& condition, const std::string& teacher, int trial) {
  return condition + "_" + teacher + "/trial_" + std::to_string(trial);
}

Table episodes_table(const ScoopTrialResult& r) {
  Table t({"episode", "steps", "score", "diff", "expert_share", "dataset_rows", "train_loss",
           "fit_error", "fit_error_moving", "collect_s", "train_s"});
  for (const auto& e : r.episodes)
    t.add_row({std::to_string(e.episode), std::to_string(e.steps), std::to_string(e.score),
               fmt(e.diff), fmt(e.expert_share), std::to_string(e.rows), fmt(e.train_loss),
               fmt(e.fit_error), fmt(e.fit_error_moving), fmt(e.collect_s), fmt(e.train_s)});
  return t;
}

// Per teaching episode and pose axis, the mean |a_i - a^c_i| (deviations.csv).
Table deviations_table(const ScoopTrialResult& r) {
  Table t({"episode", "x", "y", "z", "roll", "pitch", "yaw"});
  for (const auto& e : r.episodes) {
    std::vector<std::string> row{std::to_string(e.episode)};
    for (double d : e.diff_axis) row.push_back(fmt(d));
    t.add_row(row);
  }
  return t;
}

Table tests_table(const ScoopTrialResult& r) {
  Table t(
      {"after_episode", "final", "env_seed", "steps", "score", "features_zeroed", "label_error"});
  for (const auto& x : r.tests)
    t.add_row({std::to_string(x.after_episode), x.final_test ? "1" : "0",
               std::to_string(x.env_seed), std::to_string(x.steps), std::to_string(x.score),
               x.features_zeroed ? "1" : "0", fmt(x.label_error)});
  return t;
}

// Whether the teacher's label moves the robot's target by more than half the speed limit in
// some dimension (a rate label of more than 0.5 with rate actions).
bool moves_target(const scoop::ScoopRobot& robot, const double* label) {
  const bool rate = robot.config().action == scoop::ScoopActionMode::kRate;
  const Vec t = robot.to_normalised(robot.target());
  for (int i = 0; i < scoop::kPoseDim; ++i)
    if ((rate ? std::abs(label[i]) : std::abs(label[i] - t[i]) / robot.rate_step()[i]) > 0.5)
      return true;
  return false;
}

// Mean |mean_k mu_k - a| over up to 2000 evenly spaced dataset rows: of `rows`, or of all rows
// when it is null.
double fit_error(const Engine& engine, const std::vector<std::int64_t>* rows = nullptr) {
  const Dataset& d = engine.dataset();
  const std::int64_t n = rows == nullptr ? d.size() : std::int64_t(rows->size());
  if (n == 0) return 0;
  const EnsemblePolicy policy = engine.policy();
  PolicyOutput out;
  out.resize(engine.heads(), engine.action_dim());
  const std::int64_t samples = std::min<std::int64_t>(n, 2000);
  double sum = 0;
  for (std::int64_t k = 0; k < samples; ++k) {
    const std::int64_t i =
        rows == nullptr ? k * n / samples : (*rows)[std::size_t(k * n / samples)];
    policy.act(d.state_row(i), out);
    const float* a = d.action_row(i);
    for (int j = 0; j < engine.action_dim(); ++j) {
      double mean = 0;
      for (int h = 0; h < engine.heads(); ++h) mean += out.mean(h, j);
      sum += std::abs(mean / engine.heads() - a[j]);
    }
  }
  return sum / double(samples * engine.action_dim());
}

// The mean of the image features over the dataset's states (the policy's training set).
VecF training_feature_mean(const Engine& engine) {
  const Dataset& d = engine.dataset();
  VecF mean = VecF::Zero(vision::kFeatureDim);
  for (std::int64_t i = 0; i < d.size(); ++i)
    mean += Eigen::Map<const VecF>(d.state_row(i) + vision::kPoseDim, vision::kFeatureDim);
  if (d.size() > 0) mean /= float(d.size());
  return mean;
}

constexpr EnumName<ScoopState> kStateNames[] = {
    {ScoopState::kPrivileged, "privileged"},
    {ScoopState::kVisual, "visual"},
    {ScoopState::kBlind, "blind"},
    {ScoopState::kVisualBalls, "visual-balls"},
};

}  // namespace

std::span<const EnumName<ScoopState>> enum_names(ScoopState) { return kStateNames; }

const char* to_string(ScoopState s) { return enum_name(s); }

bool has_image_features(ScoopState s) {
  return s == ScoopState::kVisual || s == ScoopState::kVisualBalls;
}

namespace {
constexpr EnumName<ScoopStudyOptions::ControlFeatures> kControlNames[] = {
    {ScoopStudyOptions::ControlFeatures::kZero, "zero"},
    {ScoopStudyOptions::ControlFeatures::kMean, "mean"},
    {ScoopStudyOptions::ControlFeatures::kOtherSeed, "other-seed"},
};
}  // namespace

std::span<const EnumName<ScoopStudyOptions::ControlFeatures>> enum_names(
    ScoopStudyOptions::ControlFeatures) {
  return kControlNames;
}

const char* to_string(ScoopStudyOptions::ControlFeatures c) { return enum_name(c); }

ScoopStudyOptions::ControlFeatures control_features_from_string(const std::string& name) {
  if (const auto c = enum_from_name<ScoopStudyOptions::ControlFeatures>(name)) return *c;
  throw std::invalid_argument(
      "unknown control features '" + name + "': use " +
      enum_name_list<ScoopStudyOptions::ControlFeatures>() +
      " (zero: features and reservoir input zeroed; mean: the training set's mean features; "
      "other-seed: the same step of the test before, on another seed)");
}

ScoopState scoop_state_from_string(const std::string& name) {
  if (const auto s = enum_from_name<ScoopState>(name)) return *s;
  throw std::invalid_argument("unknown learning state '" + name + "': use " +
                              enum_name_list<ScoopState>() +
                              " (privileged: pose and ball positions; visual: the paper's 902-D "
                              "state; blind: visual with the image features zeroed; visual-balls: "
                              "visual and the balls' exact positions)");
}

std::uint64_t scoop_teaching_seed(std::uint64_t seed, int trial, int episode) {
  return scoop::protocol_teaching_seed(seed, trial, episode);
}

std::uint64_t scoop_test_seed(std::uint64_t seed, int trial, int test_index) {
  return scoop::protocol_test_seed(seed, trial, test_index);
}

void ScoopStudyOptions::apply_preset(LearningPreset preset) {
  const LearningSettings p = learning_preset(preset);
  hidden = p.hidden;
  heads = p.heads;
  lr = p.optimizer.lr;
  optimizer = p.optimizer.kind;
  bias_correction = p.optimizer.bias_correction;
  itp_budget = p.itp_budget;
  epochs_per_episode = p.epochs_per_episode;
  normalization = p.normalization;
  normalization_floor = p.normalization_std_floor;
  multiplier_lr_scale = p.multiplier_lr_scale;
  nll_beta = p.nll_beta;
  action = p.rate_actions ? scoop::ScoopActionMode::kRate : scoop::ScoopActionMode::kTarget;
  sigma_bar = p.sigma_bar("C3");
}

EngineConfig scoop_engine_config(const ScoopStudyOptions& o, const std::string& condition,
                                 int state_dim, std::uint64_t seed) {
  EngineConfig c;
  if (condition == "C3-white") {
    c.method = MethodConfig::by_name("C3");
    c.method.name = "C3-white";
    c.method.noise = NoiseKind::kWhite;
  } else if (condition == "EV1" || condition == "EV2" || condition == "C1" || condition == "C2" ||
             condition == "C3" || condition == "BC" || condition == "DAgger" ||
             condition == "Agent") {
    c.method = MethodConfig::by_name(condition);
  } else {
    throw std::invalid_argument("unknown scoop-study condition '" + condition +
                                "': use EV1, EV2, C1, C2, C3-white, C3, BC, DAgger or Agent");
  }
  c.method.sigma_bar = o.sigma_bar;
  c.policy.state_dim = state_dim;
  c.policy.action_dim = scoop::kPoseDim;
  c.policy.heads = o.heads;
  c.policy.hidden = o.hidden;
  c.optimizer = o.optimizer == OptimizerKind::kAdam ? OptimizerConfig::adam(o.lr)
                                                    : OptimizerConfig::adaterm(o.lr);
  c.optimizer.bias_correction = o.bias_correction;
  c.consensus.itp_budget = o.itp_budget;
  c.control_period_s = 1.0 / 30.0;
  c.normalization = o.normalization;
  c.epochs_per_episode = o.epochs_per_episode;
  c.normalization_std_floor = o.normalization_floor;
  c.multiplier_lr_scale = o.multiplier_lr_scale;
  c.nll_beta = o.nll_beta;
  c.training = TrainingMode::kSynchronous;
  c.seed = seed;
  return c;
}

namespace {

// One trial of the protocol: its robot, expert, teacher and engine, its teaching episodes and
// its agent-alone tests. run() plays them in the protocol's order.
class ScoopTrial {
 public:
  ScoopTrial(const ScoopStudyOptions& o, const std::string& condition, const std::string& teacher,
             int trial, const std::function<void()>& on_step,
             const std::function<void(const ScoopTrialResult&)>& on_change)
      : t_start_(Clock::now()), o_(o), trial_(trial), on_step_(on_step), on_change_(on_change) {
    if (teacher != "expert" && teacher != "human" && teacher != "person")
      throw std::invalid_argument("unknown teacher '" + teacher +
                                  "': use expert, human or person (docs/person.md)");
    se_ = make_env(o);
    expert_ = scoop::make_scoop_expert(o.expert, *se_.robot, o.expert_rate_limited);
    if (teacher == "human") start_human();
    // The simulated person (docs/person.md): it looks at the robot, not at the learning state.
    if (teacher == "person") {
      teachers::PersonOptions p;
      p.seed = scoop::protocol_person_seed(o.seed, trial);
      person_ = std::make_unique<teachers::PersonTeacher>(*se_.robot, p);
    }
    const std::uint64_t engine_seed = scoop::protocol_engine_seed(o.seed, trial);
    engine_ = std::make_unique<Engine>(
        scoop_engine_config(o, condition, se_.env->observation_dim(), engine_seed));
    mean_deploy_ = o.deploy_mean || engine_->config().method.rule == RuleKind::kSwitch;
    obs_.resize(se_.env->observation_dim());
    check_control_tests();
  }

  ScoopTrialResult run(const std::function<void(const Engine&)>& on_end) {
    if (o_.test_untrained) run_test(0, false, false);
    for (int e = 0; e < o_.episodes; ++e) {
      teach_episode(e);
      if (on_change_) on_change_(result_);
      if (o_.test_every > 0 && (e + 1) % o_.test_every == 0) run_test(e + 1, false, false);
    }
    for (int k = 0; k < o_.final_tests; ++k) {
      run_test(o_.episodes, true, false);
      if (o_.blind_final_tests) run_test(o_.episodes, true, true);
    }
    if (human_) human_->stop();
    if (on_end) on_end(*engine_);
    result_.wall_s = seconds_since(t_start_);
    return std::move(result_);
  }

 private:
  using ControlFeatures = ScoopStudyOptions::ControlFeatures;

  void start_human() {
    teachers::SimulatedHumanOptions h;
    h.reaction_delay_ms = o_.human_delay_ms;
    h.noise_std = o_.human_noise;
    h.seed = scoop::protocol_human_seed(o_.seed, trial_);
    h.clock = teachers::SimulatedHumanOptions::Clock::kManual;
    h.control_period_s = se_.env->control_period_s();
    std::shared_ptr<Expert> teacher_expert;
    if (o_.human_anticipates) {
      // The answer to the observation of one call is released (and executed) this many control
      // periods later.
      teacher_expert = std::make_shared<scoop::AnticipatingScoopTeacher>(
          o_.expert, *se_.robot, o_.expert_rate_limited, h.delay_in_periods(h.control_period_s));
    } else {
      teacher_expert = std::make_shared<BorrowedExpert>(*expert_);
    }
    human_ = std::make_unique<teachers::SimulatedHuman>(teacher_expert, scoop::kPoseDim, h);
    human_->start();
  }

  // The control tests' features other than zero: the policy's own training-set mean, or those
  // of the same step of the test run just before the control's own test (another seed).
  void check_control_tests() {
    visual_env_ = dynamic_cast<scoop::VisualScoopEnvironment*>(se_.env.get());
    if (o_.blind_final_tests && (visual_env_ == nullptr || !has_image_features(o_.state)))
      throw std::invalid_argument(
          "blind final tests need the image features (--state visual or visual-balls)");
    record_features_ = o_.blind_final_tests && o_.control_features == ControlFeatures::kOtherSeed;
    if (record_features_ && !o_.test_untrained &&
        (o_.test_every <= 0 || o_.episodes < o_.test_every))
      throw std::invalid_argument(
          "--control-features other-seed takes the features of the test before each final "
          "test: the first final test needs one (--test-every N with N <= --episodes, or "
          "--test-untrained)");
  }

  void start_control() {
    if (o_.control_features == ControlFeatures::kZero) {
      visual_env_->set_blind(true);
    } else if (o_.control_features == ControlFeatures::kMean) {
      mean_features_ = training_feature_mean(*engine_);
      visual_env_->set_feature_source([this](std::int64_t) { return &mean_features_; });
    } else {
      visual_env_->set_feature_source([this](std::int64_t step) {
        return &features_before_[std::min<std::size_t>(std::size_t(step),
                                                       features_before_.size() - 1)];
      });
    }
  }

  void record_features(bool zeroed) {
    if (record_features_ && !zeroed)
      features_now_.push_back(obs_.segment(vision::kPoseDim, vision::kFeatureDim));
  }

  // One row of a test's trace: pose, target, action, the expert's label, the agent's action.
  void trace_row(Table& trace, int step, const StepRecord& rec) const {
    const scoop::ScoopRobot& robot = *se_.robot;
    const Vec q = robot.to_normalised(robot.torso_pose());
    std::vector<std::string> row{std::to_string(step)};
    const Vec target = robot.to_normalised(robot.target());
    for (int i : {0, 1, 2, 4, 5}) row.push_back(fmt(q[i]));
    for (int i : {0, 1, 2, 4, 5}) row.push_back(fmt(target[i]));
    for (int i : {0, 1, 2, 4, 5}) row.push_back(fmt(action_[i]));
    for (int i : {0, 1, 2, 4, 5}) row.push_back(fmt(expert_action_[i]));
    for (int i : {0, 1, 2, 4, 5}) row.push_back(fmt(rec.agent_action[i]));
    row.push_back(std::to_string(robot.score()));
    trace.add_row(row);
  }

  // The agent alone on a test seed; `zeroed` is a control test (features zeroed or replaced).
  void run_test(int after_episode, bool final_test, bool zeroed) {
    ScoopTest t;
    t.after_episode = after_episode;
    t.final_test = final_test;
    t.features_zeroed = zeroed;
    // A control test repeats the seed of the test before it and leaves the others' seeds as
    // they are without control tests.
    if (!zeroed) ++test_index_;
    t.env_seed = scoop_test_seed(o_.seed, trial_, test_index_ - 1);
    if (zeroed) start_control();
    if (record_features_ && !zeroed) {
      features_before_.swap(features_now_);
      features_now_.clear();
    }
    se_.env->reset(t.env_seed, obs_);
    record_features(zeroed);
    expert_->reset();
    std::unique_ptr<Table> trace;
    if (o_.trace_tests)
      trace = std::make_unique<Table>(std::vector<std::string>{
          "step",    "x",       "y",     "z",   "pitch", "yaw",     "t_x",     "t_y",   "t_z",
          "t_pitch", "t_yaw",   "a_x",   "a_y", "a_z",   "a_pitch", "a_yaw",   "e_x",   "e_y",
          "e_z",     "e_pitch", "e_yaw", "m_x", "m_y",   "m_z",     "m_pitch", "m_yaw", "score"});
    double label_error = 0;
    for (int s = 0; s < o_.steps; ++s) {
      const StepRecord& rec = engine_->deploy_step(obs_.data());
      // EnsembleDAgger deploys the mean of its ensemble; CubeDAgger its agent-only consensus.
      action_ = mean_deploy_ && !rec.policy_fault ? rec.agent_action : rec.executed;
      // The expert's label in the agent's state (it does not act).
      expert_->act(obs_, expert_action_);
      label_error += (action_ - expert_action_).cwiseAbs().mean();
      if (trace && s % 5 == 0) trace_row(*trace, s, rec);
      se_.env->step(action_, obs_);
      record_features(zeroed);
      t.steps = s + 1;
      if (on_step_) on_step_();
      if (o_.end_test_when_done && se_.robot->score() == scoop::kBalls) break;
    }
    t.score = se_.robot->score();
    t.label_error = t.steps > 0 ? label_error / t.steps : 0;
    if (zeroed) {
      visual_env_->set_blind(false);
      visual_env_->set_feature_source({});
    }
    if (trace) result_.traces.emplace_back(int(result_.tests.size()), trace->to_csv());
    result_.tests.push_back(t);
    if (on_change_) on_change_(result_);
  }

  // The teacher's label for this step, or null when it has none yet (the simulated human's
  // first reaction delay: no teacher, nothing recorded).
  const double* teacher_label() {
    if (human_) {
      human_->observe(obs_);
      if (human_->last_observation_time_s() < 0) return nullptr;
      expert_action_ = human_->last_action();
    } else if (person_) {
      person_->act(obs_, expert_action_);
    } else {
      expert_->act(obs_, expert_action_);
    }
    return expert_action_.data();
  }

  // Perturbed demonstrations: the executed action drifts off the teacher's by a smooth AR(1)
  // deviation while the label stays the teacher's, so the data shows how the teacher corrects a
  // deviation (the states an imitator's own errors lead to).
  void perturb(Vec& deviation, Rng& rng) {
    for (int i = 0; i < scoop::kPoseDim; ++i) {
      deviation[i] =
          kPerturbCorrelation * deviation[i] +
          std::sqrt(1 - kPerturbCorrelation * kPerturbCorrelation) * o_.teach_noise * rng.normal();
      action_[i] = std::clamp(action_[i] + deviation[i], -1.0, 1.0);
    }
  }

  // Teaching episode e (0-based) and the training after it.
  void teach_episode(int e) {
    const auto t0 = Clock::now();
    se_.env->reset(scoop_teaching_seed(o_.seed, trial_, e), obs_);
    expert_->reset();
    if (human_) human_->reset();
    if (person_) person_->reset();
    engine_->begin_episode();
    Rng perturb_rng(
        Rng::derive(Rng::derive(Rng::derive(o_.seed, kPerturbStream), std::uint64_t(trial_)),
                    std::uint64_t(e)));
    Vec deviation = Vec::Zero(scoop::kPoseDim);
    int done_at = -1;
    int steps = 0;
    for (int s = 0; s < o_.steps; ++s) {
      const double* teach = teacher_label();
      const std::int64_t row = engine_->dataset().size();
      const bool moves = teach != nullptr && moves_target(*se_.robot, teach);
      const StepRecord& rec = engine_->step(obs_.data(), teach);
      if (moves && engine_->dataset().size() > row) moving_rows_.push_back(row);
      action_ = rec.executed;
      if (o_.teach_noise > 0) perturb(deviation, perturb_rng);
      se_.env->step(action_, obs_);
      steps = s + 1;
      if (on_step_) on_step_();
      if (done_at < 0 && se_.robot->score() == scoop::kBalls) done_at = s;
      if (o_.end_teaching_after_done >= 0 && done_at >= 0 &&
          s - done_at >= o_.end_teaching_after_done)
        break;
    }
    ScoopEpisode ep;
    ep.episode = e + 1;
    ep.steps = steps;
    ep.score = se_.robot->score();
    ep.diff = engine_->episode_metrics().diff();
    for (int i = 0; i < scoop::kPoseDim; ++i)
      ep.diff_axis[std::size_t(i)] = engine_->episode_metrics().diff_axis(i);
    ep.expert_share = engine_->episode_metrics().expert_share();
    ep.collect_s = seconds_since(t0);
    const auto t1 = Clock::now();
    engine_->end_episode();
    ep.train_s = seconds_since(t1);
    ep.rows = engine_->dataset().size();
    ep.train_loss = engine_->training_progress().last_loss;
    ep.fit_error = fit_error(*engine_);
    ep.fit_error_moving = fit_error(*engine_, &moving_rows_);
    const std::string err = engine_->training_progress().error;
    if (!err.empty()) throw std::runtime_error(err);
    result_.episodes.push_back(ep);
  }

  const Clock::time_point t_start_;  // the trial's wall time counts its set-up too
  const ScoopStudyOptions& o_;
  const int trial_;
  const std::function<void()>& on_step_;
  const std::function<void(const ScoopTrialResult&)>& on_change_;
  ScoopEnv se_;
  std::unique_ptr<Expert> expert_;
  std::unique_ptr<teachers::SimulatedHuman> human_;
  std::unique_ptr<teachers::PersonTeacher> person_;
  std::unique_ptr<Engine> engine_;
  bool mean_deploy_ = false;
  ScoopTrialResult result_;
  VecF obs_;
  Vec action_ = Vec::Zero(scoop::kPoseDim);
  Vec expert_action_ = Vec::Zero(scoop::kPoseDim);
  int test_index_ = 0;
  std::vector<std::int64_t> moving_rows_;  // dataset rows where the teacher moved the target
  scoop::VisualScoopEnvironment* visual_env_ = nullptr;
  bool record_features_ = false;
  VecF mean_features_;
  std::vector<VecF> features_now_, features_before_;
};

}  // namespace

ScoopTrialResult run_scoop_trial(const ScoopStudyOptions& o, const std::string& condition,
                                 const std::string& teacher, int trial,
                                 const std::function<void()>& on_step,
                                 const std::function<void(const ScoopTrialResult&)>& on_change,
                                 const std::function<void(const Engine&)>& on_end) {
  return ScoopTrial(o, condition, teacher, trial, on_step, on_change).run(on_end);
}

namespace {

std::string options_json(const ScoopStudyOptions& o) {
  nlohmann::ordered_json j;
  j["conditions"] = o.conditions;
  j["teachers"] = o.teachers;
  j["expert"] = scoop::to_string(o.expert);
  j["expert_rate_limited"] = o.expert_rate_limited;
  j["trials"] = o.trials;
  j["episodes"] = o.episodes;
  j["steps"] = o.steps;
  j["test_every"] = o.test_every;
  j["final_tests"] = o.final_tests;
  j["test_untrained"] = o.test_untrained;
  j["end_test_when_done"] = o.end_test_when_done;
  j["end_teaching_after_done"] = o.end_teaching_after_done;
  j["state"] = to_string(o.state);
  j["pose"] = o.measured_pose ? "measured" : "target";
  j["ball_frame"] = o.balls_in_net_frame ? "net" : "world";
  j["action"] = scoop::to_string(o.action);
  j["deploy"] = o.deploy_mean ? "mean" : "rule";
  j["camera"] = {o.camera_width, o.camera_height};
  j["hidden"] = o.hidden;
  j["heads"] = o.heads;
  j["lr"] = o.lr;
  j["optimizer"] = to_string(o.optimizer);
  j["epochs_per_episode"] = o.epochs_per_episode;
  j["itp_budget"] = o.itp_budget;
  j["normalization"] = to_string(o.normalization);
  j["normalization_floor"] = o.normalization_floor;
  j["bias_correction"] = to_string(o.bias_correction);
  j["multiplier_lr_scale"] = o.multiplier_lr_scale;
  j["nll_beta"] = o.nll_beta;
  // Written only when it is not the paper's, so that a study written before the option resumes.
  if (o.sigma_bar != 0.1) j["sigma_bar"] = o.sigma_bar;
  if (o.blind_final_tests) j["blind_final_tests"] = true;
  if (o.control_features != ScoopStudyOptions::ControlFeatures::kZero)
    j["control_features"] = to_string(o.control_features);
  if (o.balls != scoop::BallLayout::kAround) j["balls"] = scoop::to_string(o.balls);
  if (o.encoder != "builtin") j["encoder"] = o.encoder;
  j["human_delay_ms"] = o.human_delay_ms;
  j["human_noise"] = o.human_noise;
  // Written only when the human teaches, so that studies without it resume as before.
  if (std::find(o.teachers.begin(), o.teachers.end(), "human") != o.teachers.end())
    j["human_anticipates"] = o.human_anticipates;
  // The simulated person's parameters (docs/person.md), only when it teaches: a study resumed
  // with other defaults is another study.
  if (std::find(o.teachers.begin(), o.teachers.end(), "person") != o.teachers.end()) {
    const teachers::PersonOptions p;
    j["person"] = {{"delay_ms", p.delay_ms},
                   {"observation_noise_ratio", p.observation_noise_ratio},
                   {"position_scale_m", p.position_scale_m},
                   {"angle_scale_rad", p.angle_scale_rad},
                   {"crossover_rad_s", p.crossover_rad_s},
                   {"tolerance_m", p.tolerance_m},
                   {"tolerance_rad", p.tolerance_rad},
                   {"neuromuscular_lag_s", p.neuromuscular_lag_s},
                   {"motor_noise_ratio", p.motor_noise_ratio},
                   {"sweep_speed_m_s", p.sweep_speed_m_s},
                   {"motion_time_s", p.motion_time_s},
                   {"predictor", teachers::to_string(p.predictor)},
                   {"disturbance_deviation", p.disturbance_deviation},
                   {"disturbance_time_s", p.disturbance_time_s},
                   {"press_speed_m_s", p.press_speed_m_s},
                   {"carry_balls", p.carry_balls},
                   {"cancel_disturbance", p.cancel_disturbance}};
  }
  j["teach_noise"] = o.teach_noise;
  j["seed"] = o.seed;
  return j.dump(2) + "\n";
}

// options.json: written by the study's first invocation; a resumed study must have the same.
void check_or_write_options(const ScoopStudyOptions& o) {
  const fs::path opts_file = o.out / "options.json";
  const std::string opts = options_json(o);
  if (fs::exists(opts_file)) {
    if (read_text(opts_file) != opts)
      throw std::runtime_error(
          "scoop-study: " + opts_file.string() +
          " holds other options than these; resume with the same options, or choose another --out");
  } else {
    write_text_atomic(opts_file, opts);
  }
}

struct TrialJob {
  std::string condition, teacher;
  int trial;
  fs::path dir;
};

// The trials without their "done" marker, trial by trial across the conditions, so that an
// interrupted study has every condition.
std::vector<TrialJob> unfinished_trials(const ScoopStudyOptions& o) {
  std::vector<TrialJob> jobs;
  for (int trial = 0; trial < o.trials; ++trial)
    for (const auto& teacher : o.teachers)
      for (const auto& condition : o.conditions) {
        TrialJob j{condition, teacher, trial, o.out / trial_dir_name(condition, teacher, trial)};
        if (!fs::exists(j.dir / "done")) jobs.push_back(j);
      }
  return jobs;
}

}  // namespace

int run_scoop_study(const ScoopStudyOptions& o) {
  const auto t0 = Clock::now();
  fs::create_directories(o.out);
  check_or_write_options(o);
  // Provenance: the build, the CPU and the exact command of every invocation.
  record_provenance(o.out, o.command, "runs.log");
  const std::vector<TrialJob> jobs = unfinished_trials(o);
  // Every teaching episode is o.steps steps; a test at most o.steps.
  const int tests = (o.test_every > 0 ? o.episodes / o.test_every : 0) +
                    o.final_tests * (o.blind_final_tests ? 2 : 1) + (o.test_untrained ? 1 : 0);
  const long long per_trial = (long long)(o.episodes + tests) * o.steps;
  ProgressBar bar("scoop-study", per_trial * (long long)jobs.size(), o.progress);
  std::mutex bar_mutex;
  std::atomic<long long> done_units{0};
  std::atomic<int> trials_done{0};
  // The trials on o.jobs threads; the first that fails stops the others from starting.
  std::string error;
  try {
    run_jobs(jobs.size(), o.jobs, [&](std::size_t k) -> std::string {
      const TrialJob& j = jobs[k];
      try {
        fs::create_directories(j.dir);
        long long trial_units = 0;
        auto on_step = [&] {
          ++trial_units;
          const long long d = ++done_units;
          if (d % 200 == 0) {
            std::lock_guard<std::mutex> lock(bar_mutex);
            bar.update(d, std::to_string(trials_done.load()) + "/" + std::to_string(jobs.size()) +
                              " trials");
          }
        };
        auto on_change = [&](const ScoopTrialResult& r) {
          write_text_atomic(j.dir / "episodes.csv", episodes_table(r).to_csv());
          write_text_atomic(j.dir / "tests.csv", tests_table(r).to_csv());
          write_text_atomic(j.dir / "deviations.csv", deviations_table(r).to_csv());
          for (const auto& [index, csv] : r.traces) {
            const fs::path f = j.dir / ("test_" + std::to_string(index) + "_trace.csv");
            if (!fs::exists(f)) write_text_atomic(f, csv);
          }
        };
        const ScoopTrialResult r =
            run_scoop_trial(o, j.condition, j.teacher, j.trial, on_step, on_change);
        on_change(r);
        write_text_atomic(j.dir / "done", "wall_s " + fmt(r.wall_s) + "\n");
        // Tests that ended early count as done for the bar.
        done_units += per_trial - trial_units;
        ++trials_done;
        return {};
      } catch (const std::exception& ex) {
        throw std::runtime_error(j.condition + "/" + j.teacher + " trial " +
                                 std::to_string(j.trial) + ": " + ex.what());
      }
    });
  } catch (const std::exception& e) {
    error = e.what();
  }
  bar.finish(std::to_string(trials_done.load()) + " trials in " +
             format_duration(seconds_since(t0)));
  if (!error.empty()) {
    std::fprintf(stderr,
                 "scoop-study: %s\n(finished trials are kept; run the same command again "
                 "to resume)\n",
                 error.c_str());
    return 1;
  }
  write_scoop_report(o.out);
  std::printf("%s", read_text(o.out / "summary.md").c_str());
  std::printf("wall time %s for %zu trials\n", format_duration(seconds_since(t0)).c_str(),
              jobs.size());
  return 0;
}

}  // namespace cubedagger::study
