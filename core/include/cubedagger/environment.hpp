#pragma once
// What a learning run needs of a robot or a simulated task, and of an expert. Pure interfaces:
// simulated tasks (MuJoCo) and real robots implement them in devices/.

#include <cstdint>
#include <string>

#include "cubedagger/types.hpp"

namespace cubedagger {

/// How a tick that sends no command holds the robot (Environment::hold).
enum class HoldKind {
  kHold,  ///< pause, lost teacher, a tick without a fresh command: keep still, ready to go on
  kStop,  ///< the protective stop: stop where it is and take all authority away
};

/// Actions are normalised: every dimension lies in [-1, 1] and the environment maps it to its
/// actuators. Observations are float vectors of observation_dim() entries.
class Environment {
 public:
  virtual ~Environment() = default;
  virtual std::string name() const = 0;
  virtual int observation_dim() const = 0;
  virtual int action_dim() const = 0;
  virtual double control_period_s() const = 0;  ///< seconds between two actions
  virtual int episode_steps() const = 0;        ///< steps of one episode (truncation)
  /// Largest magnitude of the paper's disturbance per action dimension (normalised units).
  virtual double disturbance_scale() const { return 1.0; }
  /// True when the action is an absolute target the robot moves to and stays at (a pose), false
  /// when it is an effort or a rate (zero = no motion). A teacher with a spring-return device
  /// drives a target by rate control.
  virtual bool action_is_target() const { return false; }
  /// The action that holds the robot where it is now (protective stop, lost teacher, a tick
  /// without a fresh command): for a target robot its measured pose, normalised; by default zero,
  /// which for an effort or rate action cuts the actuation.
  virtual void hold_action(Vec& action) const { action.setZero(action_dim()); }

  /// Start an episode from the initial-state distribution drawn with `seed`.
  virtual void reset(std::uint64_t seed, VecF& observation) = 0;

  struct StepResult {
    double reward = 0;
    bool terminated = false;  ///< the task failed or finished before truncation
  };
  /// Apply a normalised action for one control period. Throws std::runtime_error when the
  /// simulation becomes invalid (a physics error), naming the task and the step.
  virtual StepResult step(const Vec& action, VecF& observation) = 0;
  /// One control period without a command: the robot holds (kHold) or is stopped (kStop) where it
  /// is while the physics runs on. `action` is what hold_action() gave this tick. By default the
  /// step of that action; a robot with a stop and a hold of its own (a robot over a link with
  /// protective-stop and hold flags) sends those instead.
  virtual StepResult hold(HoldKind kind, const Vec& action, VecF& observation) {
    (void)kind;
    return step(action, observation);
  }
};

/// A simulated expert: a deterministic function of what it observes.
class Expert {
 public:
  virtual ~Expert() = default;
  virtual std::string name() const = 0;
  /// Called at the start of each episode (for experts with internal state such as a phase).
  virtual void reset() {}
  virtual void act(const VecF& observation, Vec& action) = 0;
};

}  // namespace cubedagger
