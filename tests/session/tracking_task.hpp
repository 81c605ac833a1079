#pragma once
// A small deterministic task for the loop's tests: a point x follows a moving target; the state is
// (x, target, velocity of the target); the action moves x by 0.1 a per step.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <memory>
#include <stdexcept>

#include "cubedagger/environment.hpp"

namespace cubedagger::test {

class TrackingTask final : public Environment {
 public:
  explicit TrackingTask(int steps = 40, int fail_at_step = -1)
      : steps_(steps), fail_at_(fail_at_step) {}
  std::string name() const override { return "tracking"; }
  int observation_dim() const override { return 3; }
  int action_dim() const override { return 1; }
  double control_period_s() const override { return 0.05; }
  int episode_steps() const override { return steps_; }
  void reset(std::uint64_t seed, VecF& obs) override {
    x_ = 0.1 * double(seed % 7);
    t_ = 0;
    k_ = 0;
    observe(obs);
  }
  StepResult step(const Vec& a, VecF& obs) override {
    if (a.size() != 1) throw std::invalid_argument("tracking: action of wrong size");
    if (fail_at_ >= 0 && k_ == fail_at_)
      throw std::runtime_error("simulated physics error at step " + std::to_string(k_));
    last_action_ = a[0];
    x_ += 0.1 * a[0];
    t_ += 0.05;
    ++k_;
    observe(obs);
    return {-std::abs(x_ - target()), false};
  }
  double target() const { return 0.5 * std::sin(t_); }
  double last_action() const { return last_action_; }
  int steps_taken() const { return k_; }

 private:
  void observe(VecF& obs) const {
    obs.resize(3);
    obs << float(x_), float(target()), float(0.5 * std::cos(t_));
  }
  int steps_, fail_at_;
  double x_ = 0, t_ = 0, last_action_ = 0;
  int k_ = 0;
};

class TrackingExpert final : public Expert {
 public:
  std::string name() const override { return "tracking expert"; }
  void act(const VecF& obs, Vec& a) override {
    a.resize(1);
    a[0] = std::clamp(5.0 * double(obs[1] - obs[0]), -1.0, 1.0);
  }
};

// A robot whose action is an absolute position target (as the scooping robot's pose): x moves
// halfway to the target each step; holding sends the measured x. The target to follow sits at
// 0.6, far from the middle of the range, so a zero command would visibly pull it away.
class PoseTask final : public Environment {
 public:
  explicit PoseTask(int steps = 40) : steps_(steps) {}
  std::string name() const override { return "pose"; }
  int observation_dim() const override { return 3; }
  int action_dim() const override { return 1; }
  double control_period_s() const override { return 0.05; }
  int episode_steps() const override { return steps_; }
  bool action_is_target() const override { return true; }
  void hold_action(Vec& a) const override {
    a.resize(1);
    a[0] = x_;
  }
  void reset(std::uint64_t, VecF& obs) override {
    x_ = 0.0;
    k_ = 0;
    observe(obs);
  }
  StepResult step(const Vec& a, VecF& obs) override {
    if (on_step) on_step(k_);
    return move(a, obs);
  }
  // Counts how the loop holds, then holds as the default does (the step of the hold action).
  StepResult hold(HoldKind kind, const Vec& a, VecF& obs) override {
    ++(kind == HoldKind::kStop ? stops_ : holds_);
    if (kind == HoldKind::kStop && on_stop) on_stop();
    return move(a, obs);
  }
  /// Called on the loop's thread: at the start of every commanded step (with the steps taken so
  /// far), and of every hold for a protective stop.
  std::function<void(int)> on_step;
  std::function<void()> on_stop;
  double x() const { return x_; }
  double last_action() const { return last_action_; }
  int steps_taken() const { return k_; }
  int stop_ticks() const { return stops_.load(); }  ///< hold(kStop) calls
  int hold_ticks() const { return holds_.load(); }  ///< hold(kHold) calls

 private:
  StepResult move(const Vec& a, VecF& obs) {
    last_action_ = a[0];
    x_ += 0.5 * (std::clamp(a[0], -1.0, 1.0) - x_);
    ++k_;
    observe(obs);
    return {-std::abs(x_ - 0.6), false};
  }
  void observe(VecF& obs) const {
    obs.resize(3);
    obs << float(x_), 0.6f, 0.0f;
  }
  int steps_;
  double x_ = 0, last_action_ = 0;
  int k_ = 0;
  std::atomic<int> stops_{0}, holds_{0};
};

// Drives the pose target straight to 0.6.
class PoseExpert final : public Expert {
 public:
  std::string name() const override { return "pose expert"; }
  void act(const VecF&, Vec& a) override {
    a.resize(1);
    a[0] = 0.6;
  }
};

}  // namespace cubedagger::test
