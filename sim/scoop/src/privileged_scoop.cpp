#include "cubedagger/scoop/privileged_scoop.hpp"

namespace cubedagger::scoop {

void PrivilegedScoopEnvironment::observe(VecF& observation) const {
  const PrivilegedObservation p = robot_.privileged();
  observation.resize(observation_dim());
  observation.head(kPoseDim) = robot_.to_normalised(p.torso_pose).cast<float>();
  int at = kPoseDim;
  if (with_target_) {
    observation.segment(at, kPoseDim) = robot_.to_normalised(robot_.target()).cast<float>();
    at += kPoseDim;
  }
  for (int b = 0; b < kBalls; ++b)
    observation.segment(at + 3 * b, 3) =
        (net_frame_ ? p.ball_in_net_frame : p.ball_position)[std::size_t(b)].cast<float>();
}

void PrivilegedScoopEnvironment::reset(std::uint64_t seed, VecF& observation) {
  VecF pose;
  robot_.reset(seed, pose);
  observe(observation);
}

Environment::StepResult PrivilegedScoopEnvironment::step(const Vec& action, VecF& observation) {
  VecF pose;
  const StepResult r = robot_.step(action, pose);
  observe(observation);
  return r;
}

}  // namespace cubedagger::scoop
