#pragma once
// The scooping robot with a privileged learning state, the easiest rung of the learning ladder
// (docs/learning.md): no camera, the state is what the scripted expert reads.
//
// Observation (21): the measured torso pose normalised like the action (6), the commanded target
// pose (the previous action, normalised, 6), then the three balls' world positions x, y, z in
// metres (front, right, left).

#include "cubedagger/environment.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::scoop {

constexpr int kPrivilegedStateDim = 2 * kPoseDim + 3 * kBalls;  ///< 21

class PrivilegedScoopEnvironment final : public Environment {
 public:
  explicit PrivilegedScoopEnvironment(ScoopConfig config = {}) : robot_(config) {}

  std::string name() const override { return "scoop-privileged"; }
  int observation_dim() const override { return kPrivilegedStateDim; }
  int action_dim() const override { return kPoseDim; }
  double control_period_s() const override { return robot_.control_period_s(); }
  int episode_steps() const override { return robot_.episode_steps(); }

  void reset(std::uint64_t seed, VecF& observation) override;
  StepResult step(const Vec& action, VecF& observation) override;

  ScoopRobot& robot() { return robot_; }
  const ScoopRobot& robot() const { return robot_; }

 private:
  void observe(VecF& observation) const;
  ScoopRobot robot_;
};

}  // namespace cubedagger::scoop
