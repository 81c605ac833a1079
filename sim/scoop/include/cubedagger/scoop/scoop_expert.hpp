#pragma once
// The scripted expert of the scooping robot: scoops the balls in the paper's order (front, right,
// left) from the privileged observation (ball positions, measured torso pose).

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "cubedagger/environment.hpp"
#include "cubedagger/names.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::scoop {

/// Per ball: raise the net, travel to an approach point 0.5 m before the ball on the ray from the
/// home position (yawed to face it), lower the net to the floor, sweep it under the ball at
/// 0.51 m/s to 0.08 m past the ball's position, then lift and tilt the net back until the ball
/// counts. A ball that does not count after the lift is tried again (twice at most), then skipped.
/// The action is a deterministic function of robot.privileged() and the expert's phase, which
/// reset() clears; the observation argument of act() is not needed.
class ScoopExpert final : public Expert {
 public:
  explicit ScoopExpert(const ScoopRobot& robot) : robot_(robot) {}
  std::string name() const override { return "scoop-scripted"; }
  void reset() override;
  void act(const VecF& observation, Vec& action) override;

  enum class Phase : std::uint8_t { kRaise, kTravel, kLower, kPush, kLift, kDone };
  Phase phase() const { return phase_; }
  int current_ball() const { return ball_; }

 private:
  void next_ball();

  const ScoopRobot& robot_;
  Phase phase_ = Phase::kRaise;
  int ball_ = 0;
  int attempts_ = 0;
  int phase_steps_ = 0;
  double heading_ = 0;
  Eigen::Vector2d push_xy_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d sweep_goal_ = Eigen::Vector2d::Zero();
};

/// A scripted expert whose action is a function of the current state alone: the measured torso
/// pose and the three balls' positions, which the privileged learning state holds. It keeps no
/// phase, no timer and no fixed goal, so every state has exactly one label and a learner that
/// reproduces the function reproduces the expert (the phased ScoopExpert above labels the same
/// pose "up" in one phase and "down" in another; docs/learning.md measures what that does to
/// behaviour cloning). Each step it reads the situation off the state:
///   - the ball to scoop is the first of front, right, left that is not yet taken (inside the
///     net box and either deep in it or lifted off the floor); none left: hold high;
///   - the net low and level with that ball ahead in its lane: sweep forward through it;
///   - the ball ahead in the lane, far enough, the net not yet low: lower the net where it is;
///   - otherwise with the net low: raise it; with the net high: travel to the approach point
///     0.5 m before the ball on the ray from the home position to it, yawed along that ray.
/// A missed sweep ends with the ball behind the net's opening, which is "not in the lane" and
/// so starts the next attempt by itself.
class ReactiveScoopExpert final : public Expert {
 public:
  /// field: the same rule with smooth weights in place of the switches (act_field in the .cpp).
  explicit ReactiveScoopExpert(const ScoopRobot& robot, bool field = false)
      : robot_(robot), field_(field) {}
  std::string name() const override { return field_ ? "scoop-field" : "scoop-reactive"; }
  void reset() override {}
  void act(const VecF& observation, Vec& action) override;

  /// What act() decided at the last call, for tests and traces.
  enum class Decision : std::uint8_t { kSweep, kLower, kRaise, kTravel, kDone };
  Decision decision() const { return decision_; }
  int current_ball() const { return ball_; }
  /// Is this ball taken, from its position in the net frame and in the world?
  static bool taken(const Eigen::Vector3d& in_net_frame, const Eigen::Vector3d& world);
  /// The field form's target pose (physical units) for the state `o`, which need not be the
  /// robot's own (a simulated person plans on its estimate of the present); `robot` gives the
  /// pose bounds only. What act() of the field expert aims at, with the decision and the ball.
  static Vec field_target(const PrivilegedObservation& o, const ScoopRobot& robot,
                          Decision* decision = nullptr, int* ball = nullptr);

 private:
  void act_field(const VecF& observation, Vec& action);

  const ScoopRobot& robot_;
  bool field_ = false;
  Decision decision_ = Decision::kTravel;
  int ball_ = 0;
};

/// A scripted expert as a person with a rate-controlled device gives it (the paper's teacher
/// drives the pose target with a SpaceMouse): each label is the robot's current target moved
/// toward the inner expert's goal by at most what the robot's setpoint travels in one control
/// period (its linear and angular speed limits), so that consecutive labels never jump and every
/// label is "the target, one step on". With the target in the learning state, as the paper's
/// state has it, the label stays a function of the state (docs/learning.md).
class RateLimitedScoopExpert final : public Expert {
 public:
  /// Does not own `inner`, which must outlive this expert.
  RateLimitedScoopExpert(Expert& inner, const ScoopRobot& robot);
  /// Owns `inner` (not null).
  RateLimitedScoopExpert(std::unique_ptr<Expert> inner, const ScoopRobot& robot);
  std::string name() const override { return inner_.name() + "-rate"; }
  void reset() override { inner_.reset(); }
  void act(const VecF& observation, Vec& action) override;
  /// Largest change of each normalised target dimension per label. With a robot whose actions
  /// are rates (ScoopActionMode::kRate) the label is the move divided by it, in [-1, 1].
  const Vec& step() const { return step_; }
  /// The expert whose goals the labels move toward.
  Expert& inner() const { return inner_; }

 private:
  std::unique_ptr<Expert> owned_;
  Expert& inner_;
  const ScoopRobot& robot_;
  Vec step_, goal_;
};

/// The scooping robot's scripted experts, by the names the tools take.
enum class ScoopExpertKind : std::uint8_t { kPhased, kReactive, kField };
/// Its names in the form of the engine's one table (cubedagger/names.hpp), found by
/// enum_from_name and enum_name_list.
std::span<const EnumName<ScoopExpertKind>> enum_names(ScoopExpertKind);
const char* to_string(ScoopExpertKind k);  ///< "phased", "reactive", "field"
/// Throws std::invalid_argument naming the choices.
ScoopExpertKind scoop_expert_from_string(const std::string& name);
/// A new expert of this kind reading `robot`; with rate_labels, inside a RateLimitedScoopExpert.
/// A robot with rate actions needs rate labels (std::invalid_argument otherwise).
std::unique_ptr<Expert> make_scoop_expert(ScoopExpertKind kind, const ScoopRobot& robot,
                                          bool rate_labels = false);

/// A teacher that answers late yet anticipates, as a skilled person does: each label is meant to
/// act `lookahead_steps` control periods after the state it is computed from (the reaction delay
/// of teachers::SimulatedHuman, which calls act() at observation time and releases the answer that
/// much later). It copies the robot's state into a model of its own, replays on it the labels it
/// gave in the last `lookahead_steps` calls (which the robot executes in those periods when the
/// teacher is in control), and labels the predicted state with the inner expert. Where the robot
/// executed something else (an agent's action, the consensus, noise), the prediction is off by
/// that much: what the teacher cannot foresee is what the agent does.
class AnticipatingScoopTeacher final : public Expert {
 public:
  /// An expert of `kind` (with rate labels when `rate_labels`) on a model copy of `robot`.
  AnticipatingScoopTeacher(ScoopExpertKind kind, const ScoopRobot& robot, bool rate_labels,
                           int lookahead_steps);
  ~AnticipatingScoopTeacher() override;
  std::string name() const override;
  void reset() override;
  void act(const VecF& observation, Vec& action) override;
  int lookahead_steps() const { return lookahead_; }
  /// The model the labels are computed on (its state: the prediction of the last act()).
  const ScoopRobot& model() const { return *model_; }

 private:
  const ScoopRobot& robot_;
  std::unique_ptr<ScoopRobot> model_;
  std::unique_ptr<Expert> inner_;
  int lookahead_;
  std::vector<Vec> given_;  ///< the last labels, oldest first (at most lookahead_)
  VecF model_observation_;  ///< the model's observations while it replays them (not used)
};

}  // namespace cubedagger::scoop
