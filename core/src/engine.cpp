#include "cubedagger/engine.hpp"

#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace cubedagger {
namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double us_since(std::int64_t t0_ns) { return double(now_ns() - t0_ns) * 1e-3; }

// Sub-streams of the session seed.
constexpr std::uint64_t kStreamPolicyInit = 1;
constexpr std::uint64_t kStreamNoise = 2;
constexpr std::uint64_t kStreamShuffle = 3;

LossConfig loss_config_of(const EngineConfig& c) {
  LossConfig l;
  l.controlled = c.method.controlled;
  l.sigma_bar = c.method.sigma_bar;
  l.eps = c.eps;
  l.multiplier_lr_scale = c.multiplier_lr_scale;
  l.nll_beta = c.nll_beta;
  return l;
}

void validate(const EngineConfig& c) {
  std::ostringstream err;
  if (c.policy.state_dim <= 0) err << "state_dim must be positive; ";
  if (c.policy.action_dim <= 0) err << "action_dim must be positive; ";
  if (c.policy.heads < 1) err << "heads (K) must be at least 1; ";
  if (c.batch_size < 1) err << "batch_size must be at least 1; ";
  if (c.epochs_per_episode < 1) err << "epochs_per_episode must be at least 1; ";
  if (!(c.control_period_s > 0)) err << "control_period_s must be positive; ";
  if (!(c.eps > 0 && c.eps < 0.5)) err << "eps must lie in (0, 0.5); ";
  if (!(c.multiplier_lr_scale > 0) || !std::isfinite(c.multiplier_lr_scale))
    err << "multiplier_lr_scale must be finite and positive; ";
  if (!(c.nll_beta >= 0 && c.nll_beta <= 1)) err << "nll_beta must be in [0, 1]; ";
  if (!(c.normalization_std_floor > 0) || !std::isfinite(c.normalization_std_floor))
    err << "normalization_std_floor must be finite and positive; ";
  if (c.consensus.itp_budget < 1) err << "the ITP budget must be at least 1; ";
  const std::string s = err.str();
  if (!s.empty()) throw std::invalid_argument("Engine configuration: " + s.substr(0, s.size() - 2));
}

// Agent-only deployment keeps the session's thresholds and the method's deployment (the
// ensemble mean for EnsembleDAgger and the baselines, the consensus for C2 and C3).
MethodConfig deployment_method(const MethodConfig& m) {
  MethodConfig d = MethodConfig::by_name("Agent");
  d.sigma_bar = m.sigma_bar;
  d.deployment = m.deployment;
  return d;
}

bool same_shape(const PolicyConfig& a, const PolicyConfig& b) {
  return a.state_dim == b.state_dim && a.action_dim == b.action_dim && a.heads == b.heads &&
         a.hidden == b.hidden && a.activation == b.activation;
}

std::string describe(const PolicyConfig& c) {
  std::ostringstream o;
  o << c.state_dim;
  for (int h : c.hidden) o << " -> " << h;
  o << " -> " << c.heads << " heads x " << c.action_dim << " actions (" << to_string(c.activation)
    << ")";
  return o.str();
}

}  // namespace

Engine::Engine(const EngineConfig& config)
    : config_((validate(config), config)),
      dataset_(config.policy.state_dim, config.policy.action_dim),
      rule_(make_rule(config.method, config.consensus)),
      deploy_rule_(make_rule(deployment_method(config.method), config.consensus)),
      shuffle_rng_(Rng::derive(config.seed, kStreamShuffle)) {
  NoiseConfig noise;
  noise.kind = config_.method.noise;
  noise.dt_s = config_.control_period_s;
  noise.time_constant_s = config_.method.noise_time_constant_s;
  noise_ = ColoredNoise(noise, heads(), action_dim(), Rng::derive(config_.seed, kStreamNoise));

  const LossConfig loss = loss_config_of(config_);
  training_policy_ = std::make_unique<EnsemblePolicy>(config_.policy,
                                                      Rng::derive(config_.seed, kStreamPolicyInit));
  training_policy_->set_slack_domain(float(loss.domain()));
  trainer_ = std::make_unique<PolicyTrainer>(*training_policy_, config_.optimizer, loss);
  acting_ = std::make_shared<const EnsemblePolicy>(*training_policy_);
  published_ = acting_;

  rec_.resize(heads(), action_dim(), state_dim());
  out_.resize(heads(), action_dim());
  metrics_.diff_axis_sum.setZero(action_dim());
  // One forward pass sizes the policy's scratch buffers, so that step() never allocates.
  acting_->act(rec_.state.data(), out_);
  episode_start_ns_ = now_ns();
  if (config_.training == TrainingMode::kBackground) {
    thread_ = std::thread([this] { training_thread_main(); });
  }
}

Engine::~Engine() {
  stop_.store(true);
  { std::lock_guard<std::mutex> lock(work_mutex_); }
  work_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Engine::begin_episode() {
  noise_.restart();
  step_ = 0;
  metrics_ = EpisodeMetrics{};
  metrics_.diff_axis_sum.setZero(action_dim());
  mixing_beta_ =
      config_.method.dagger_beta0 * std::pow(config_.method.dagger_decay, double(episode_));
  episode_start_ns_ = now_ns();
}

void Engine::pick_up_new_policy() {
  if (published_version_.load(std::memory_order_acquire) == acting_version_) return;
  std::lock_guard<std::mutex> lock(publish_mutex_);
  acting_ = published_;
  acting_version_ = published_version_.load(std::memory_order_relaxed);
}

void Engine::evaluate_policy(const float* state, bool with_noise) {
  StepRecord& rec = rec_;
  const std::int64_t t0 = now_ns();
  for (int i = 0; i < state_dim(); ++i) rec.state[i] = state[i];
  acting_->act(state, out_);
  rec.timings.policy_us = us_since(t0);

  const std::int64_t t1 = now_ns();
  rec.means = out_.mean.cast<double>();
  rec.scales = out_.log_scale.cast<double>().array().exp().matrix();
  if (with_noise && config_.method.noise != NoiseKind::kNone) {
    noise_.sample(rec.noise);
    const double gain = NoiseConfig::gain(heads());
    rec.candidates = rec.means + (gain * rec.scales.array() * rec.noise.array()).matrix();
  } else {
    rec.noise.setZero();
    rec.candidates = rec.means;
  }
  rec.timings.noise_us = us_since(t1);
  rec.policy_fault =
      !rec.state.allFinite() || !rec.candidates.allFinite() || !rec.scales.allFinite();
}

void Engine::finish_step(StepRecord& rec, const float* state, std::int64_t t0_ns) {
  (void)state;
  rec.episode = episode_;
  rec.step = step_++;
  rec.time_s = double(t0_ns - episode_start_ns_) * 1e-9;
  rec.policy_version = acting_version_;
  rec.timings.total_us = us_since(t0_ns);
}

// When the policy faults, the agent is ignored: the expert acts if present, else the previous
// executed action is held (rec.executed still holds it).
static void fault_fallback(StepRecord& rec, int heads) {
  rec.candidates.setZero();
  rec.agent_action.setZero();
  rec.weights.setZero();
  rec.rho.setZero();
  rec.p.setConstant(1.0);
  if (rec.has_expert) {
    rec.executed = rec.expert_action;
    rec.weights[heads] = 1.0;
    rec.source = ActionSource::kExpert;
  } else {
    if (!rec.executed.allFinite()) rec.executed.setZero();
    rec.source = ActionSource::kAgent;
  }
}

const StepRecord& Engine::step(const float* state, const double* expert, bool gate, bool record) {
  const std::int64_t t0 = now_ns();
  pick_up_new_policy();
  StepRecord& rec = rec_;
  evaluate_policy(state, /*with_noise=*/true);

  const std::int64_t t2 = now_ns();
  rec.has_expert = expert != nullptr;
  if (expert) {
    for (int i = 0; i < action_dim(); ++i) rec.expert_action[i] = expert[i];
    if (!rec.expert_action.allFinite()) {
      // A non-finite expert command is no command: the agent acts alone and nothing is recorded.
      // (The teaching loop never gets here: it pauses on such a teacher as a teacher lost.)
      rec.has_expert = false;
      rec.expert_action.setZero();
    }
  } else {
    rec.expert_action.setZero();
  }
  rec.gate = gate;
  rec.mixing_beta = mixing_beta_;
  if (rec.policy_fault) {
    fault_fallback(rec, heads());
  } else if (rec.has_expert) {
    rule_->decide(rec);
  } else {
    deploy_rule_->decide(rec);
  }
  rec.timings.decision_us = us_since(t2);

  if (rec.has_expert) {
    metrics_.diff_sum += (rec.expert_action - rec.executed).cwiseAbs().mean();
    metrics_.diff_axis_sum += (rec.expert_action - rec.executed).cwiseAbs();
    double share = 0.0;
    switch (rec.source) {
      case ActionSource::kExpert:
        share = 1.0;
        break;
      case ActionSource::kAgent:
        share = 0.0;
        break;
      case ActionSource::kConsensus:
        share = rec.weights[heads()];
        break;
      case ActionSource::kMixture:
        share = rec.mixing_beta;
        break;
    }
    metrics_.expert_share_sum += share;
    ++metrics_.steps;
    if (record && rec.state.allFinite())
      dataset_.append(rec.state.data(), rec.expert_action.data());
  }
  finish_step(rec, state, t0);
  return rec;
}

const StepRecord& Engine::deploy_step(const float* state) {
  const std::int64_t t0 = now_ns();
  pick_up_new_policy();
  StepRecord& rec = rec_;
  evaluate_policy(state, /*with_noise=*/false);
  const std::int64_t t2 = now_ns();
  rec.has_expert = false;
  rec.expert_action.setZero();
  rec.gate = false;
  rec.mixing_beta = 0.0;
  if (rec.policy_fault) {
    fault_fallback(rec, heads());
  } else {
    deploy_rule_->decide(rec);
  }
  rec.timings.decision_us = us_since(t2);
  finish_step(rec, state, t0);
  return rec;
}

void Engine::end_episode() {
  ++episode_;
  const std::int64_t rows = dataset_.size();
  if (rows == 0) return;
  if (config_.training == TrainingMode::kSynchronous) {
    for (int k = 0; k < config_.epochs_per_episode; ++k) train_epoch(rows);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(work_mutex_);
    // An epoch still in training when the next episode ends is followed by one epoch over all
    // rows at that time: requests coalesce instead of queueing up.
    pending_rows_ = rows;
  }
  work_cv_.notify_all();
}

void Engine::wait_for_training() {
  if (config_.training == TrainingMode::kSynchronous) return;
  std::unique_lock<std::mutex> lock(work_mutex_);
  work_cv_.wait(lock, [this] { return (!busy_ && pending_rows_ < 0) || stop_.load(); });
}

void Engine::training_thread_main() {
  for (;;) {
    std::int64_t rows;
    {
      std::unique_lock<std::mutex> lock(work_mutex_);
      work_cv_.wait(lock, [this] { return pending_rows_ >= 0 || stop_.load(); });
      if (stop_.load()) return;
      rows = pending_rows_;
      pending_rows_ = -1;
      busy_ = true;
    }
    for (int k = 0; k < config_.epochs_per_episode && !stop_.load(); ++k) train_epoch(rows);
    {
      std::lock_guard<std::mutex> lock(work_mutex_);
      busy_ = false;
    }
    work_cv_.notify_all();
  }
}

void Engine::train_epoch(std::int64_t rows) {
  const std::int64_t t0 = now_ns();
  const int batch = config_.batch_size;
  const std::int64_t batches = (rows + batch - 1) / batch;
  {
    std::lock_guard<std::mutex> lock(progress_mutex_);
    progress_.running = true;
    progress_.batches_done = 0;
    progress_.batches_total = batches;
  }
  // Snapshot of the parameters before the epoch, restored if the epoch diverges.
  const EnsemblePolicy before = *training_policy_;
  const std::vector<double> optimizer_before = trainer_->optimizer().state();

  const bool fit =
      config_.normalization == InputNormalization::kEveryEpoch ||
      (config_.normalization == InputNormalization::kFirstEpoch && !normalization_fitted_);
  if (fit) {
    VecF mean, stddev;
    dataset_.state_moments(rows, mean, stddev);
    VecF inv_std(stddev.size());
    const float floor = float(config_.normalization_std_floor);
    for (Eigen::Index i = 0; i < stddev.size(); ++i) inv_std[i] = 1.0f / std::max(stddev[i], floor);
    training_policy_->set_input_normalization(mean, inv_std);
    normalization_fitted_ = true;
  }

  // Every row once, in uniformly random order (Fisher-Yates with the session's shuffle stream).
  std::vector<std::int64_t> order(static_cast<std::size_t>(rows));
  std::iota(order.begin(), order.end(), std::int64_t(0));
  for (std::int64_t i = rows - 1; i > 0; --i) {
    const auto j = std::int64_t(shuffle_rng_.below(std::uint64_t(i + 1)));
    std::swap(order[std::size_t(i)], order[std::size_t(j)]);
  }
  MatF states, actions;
  double loss_sum = 0.0;
  std::string error;
  for (std::int64_t b = 0; b < batches && !stop_.load(); ++b) {
    const std::int64_t begin = b * batch;
    const int n = int(std::min<std::int64_t>(batch, rows - begin));
    dataset_.gather(order.data() + begin, n, states, actions);
    const TrainStats s = trainer_->update(states, actions);
    const double loss = s.nll + s.constraint;
    if (!std::isfinite(loss)) {
      std::ostringstream o;
      o << "training produced a non-finite loss at epoch " << progress_.epoch + 1 << ", batch "
        << b + 1 << " of " << batches
        << "; the previous policy keeps acting. Lower the learning rate or check the recorded "
           "states and expert actions for NaN or huge values.";
      error = o.str();
      break;
    }
    loss_sum += loss * n;
    std::lock_guard<std::mutex> lock(progress_mutex_);
    progress_.batches_done = b + 1;
  }
  if (!error.empty()) {
    *training_policy_ = before;
    trainer_->optimizer().set_state(optimizer_before);
  } else {
    publish(*training_policy_, trainer_->optimizer().state());
  }
  std::lock_guard<std::mutex> lock(progress_mutex_);
  progress_.running = false;
  progress_.error = error;
  if (error.empty()) {
    ++progress_.epoch;
    progress_.last_loss = loss_sum / double(rows);
    progress_.rows = rows;
    progress_.policy_version = published_version_.load();
  }
  progress_.last_epoch_s = double(now_ns() - t0) * 1e-9;
}

void Engine::publish(const EnsemblePolicy& trained, std::vector<double> optimizer_state) {
  auto snapshot = std::make_shared<const EnsemblePolicy>(trained);
  std::lock_guard<std::mutex> lock(publish_mutex_);
  published_ = std::move(snapshot);
  published_optimizer_state_ = std::move(optimizer_state);
  published_version_.fetch_add(1, std::memory_order_release);
}

TrainingProgress Engine::training_progress() const {
  std::lock_guard<std::mutex> lock(progress_mutex_);
  return progress_;
}

EnsemblePolicy Engine::policy() const {
  std::lock_guard<std::mutex> lock(publish_mutex_);
  return *published_;
}

PolicyFile Engine::policy_file() const {
  PolicyFile f;
  {
    std::lock_guard<std::mutex> lock(publish_mutex_);
    f.policy = *published_;
    f.optimizer_state = published_optimizer_state_;
  }
  f.method = config_.method.name;
  f.episodes = episode_;
  return f;
}

Engine::PreparedPolicy Engine::prepare_policy(PolicyFile file) const {
  if (!same_shape(file.policy.config(), config_.policy)) {
    throw std::runtime_error("the policy file's network (" + describe(file.policy.config()) +
                             ") does not match this session's (" + describe(config_.policy) +
                             "): start a session with the same task and network sizes, or train "
                             "a new policy");
  }
  PreparedPolicy p;
  p.training = std::move(file.policy);
  p.training.set_slack_domain(float(loss_config_of(config_).domain()));
  p.acting = std::make_shared<const EnsemblePolicy>(p.training);
  p.optimizer_state = std::move(file.optimizer_state);
  p.episodes = file.episodes;
  return p;
}

void Engine::install_locked(PreparedPolicy&& p) {
  *training_policy_ = std::move(p.training);
  // A loaded policy brings its normalisation; a first-epoch fit keeps it.
  normalization_fitted_ = p.episodes > 0;
  std::vector<double> state = std::move(p.optimizer_state);
  if (!state.empty()) {
    trainer_->optimizer().set_state(state);
  } else {
    state = trainer_->optimizer().state();
  }
  std::lock_guard<std::mutex> lock(publish_mutex_);
  published_ = std::move(p.acting);
  published_optimizer_state_ = std::move(state);
  published_version_.fetch_add(1, std::memory_order_release);
}

void Engine::load_policy(const PolicyFile& file) {
  PreparedPolicy p = prepare_policy(file);
  wait_for_training();
  std::lock_guard<std::mutex> lock(work_mutex_);
  install_locked(std::move(p));
}

bool Engine::training_idle() const {
  if (config_.training == TrainingMode::kSynchronous) return true;
  std::unique_lock<std::mutex> lock(work_mutex_, std::try_to_lock);
  return lock.owns_lock() && !busy_ && pending_rows_ < 0;
}

void Engine::require_idle(const char* what) const {
  if (config_.training == TrainingMode::kBackground && (busy_ || pending_rows_ >= 0))
    throw std::runtime_error(std::string(what) +
                             " refused: an epoch is training on the dataset (try again once the "
                             "training bar is idle)");
}

void Engine::install_policy(PreparedPolicy&& prepared) {
  // Held while installing: the training thread cannot claim an epoch in between.
  std::lock_guard<std::mutex> lock(work_mutex_);
  require_idle("installing a policy");
  install_locked(std::move(prepared));
}

void Engine::replace_dataset(Dataset& rows) {
  if (rows.state_dim() != dataset_.state_dim() || rows.action_dim() != dataset_.action_dim())
    throw std::runtime_error(
        "the dataset's rows have " + std::to_string(rows.state_dim()) + " state and " +
        std::to_string(rows.action_dim()) + " action dimensions, the session's " +
        std::to_string(dataset_.state_dim()) + " and " + std::to_string(dataset_.action_dim()) +
        ": load one of a session of the same task");
  std::lock_guard<std::mutex> lock(work_mutex_);
  require_idle("replacing the dataset");
  dataset_.swap(rows);
}

}  // namespace cubedagger
