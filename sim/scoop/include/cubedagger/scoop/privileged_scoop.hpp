#pragma once
// The scooping robot with a privileged learning state, the easiest rung of the learning ladder
// (docs/learning.md): no camera, the state is what the scripted expert reads.
//
// Observation: the measured torso pose normalised like the action (6), with_target: the commanded
// target pose (the previous action, normalised, 6), then the three balls' world positions x, y, z
// in metres (front, right, left; or in the net frame): 21 values, or 15 without the target. The
// target makes the previous action part of the state, which lets a learner copy it
// (docs/learning.md).

#include "cubedagger/environment.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::scoop {

constexpr int kPrivilegedStateDim = 2 * kPoseDim + 3 * kBalls;  ///< 21, with the target

class PrivilegedScoopEnvironment final : public Environment {
 public:
  /// balls_in_net_frame: the balls' positions in the net (torso) frame instead of the world's,
  /// so that "this ball is in the net" is a box test on three inputs.
  explicit PrivilegedScoopEnvironment(ScoopConfig config = {}, bool with_target = true,
                                      bool balls_in_net_frame = false)
      : robot_(config), with_target_(with_target), net_frame_(balls_in_net_frame) {}

  std::string name() const override { return "scoop-privileged"; }
  int observation_dim() const override {
    return with_target_ ? kPrivilegedStateDim : kPrivilegedStateDim - kPoseDim;
  }
  int action_dim() const override { return kPoseDim; }
  double control_period_s() const override { return robot_.control_period_s(); }
  int episode_steps() const override { return robot_.episode_steps(); }

  void reset(std::uint64_t seed, VecF& observation) override;
  StepResult step(const Vec& action, VecF& observation) override;
  bool action_is_target() const override { return robot_.action_is_target(); }
  void hold_action(Vec& action) const override { robot_.hold_action(action); }

  ScoopRobot& robot() { return robot_; }
  const ScoopRobot& robot() const { return robot_; }

 private:
  void observe(VecF& observation) const;
  ScoopRobot robot_;
  bool with_target_ = true;
  bool net_frame_ = false;
};

}  // namespace cubedagger::scoop
