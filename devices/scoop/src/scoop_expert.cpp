#include "cubedagger/scoop/scoop_expert.hpp"

#include <algorithm>
#include <cmath>

namespace cubedagger::scoop {
namespace {

constexpr double kHighZ = 0.50;       // m, travel height (net well above the balls)
constexpr double kLowZ = 0.265;       // m, net on the floor
constexpr double kCarryPitch = -0.2;  // rad, nose up: held balls roll to the back wall
constexpr double kApproach = 0.5;     // m, torso to ball distance at the approach point
constexpr double kSweepEnd = 0.08;    // m, torso to ball distance at the end of the sweep
constexpr double kPushStep = 0.017;   // m per control step (0.51 m/s): fast enough for the
                                      // ball to roll up the net's lip instead of off it
// Arrival tolerances. A phase ends well before the pose settles on its goal, so that in every
// state the expert's next target lies at least this far from the current pose: a learner that
// copies its own pose is then never right, and a fit error smaller than the tolerance still
// takes it into the next phase (docs/learning.md).
constexpr double kArriveXY = 0.08;     // m
constexpr double kArriveYaw = 0.15;    // rad
constexpr double kArriveLowZ = 0.02;   // m above kLowZ
constexpr double kArriveLevel = 0.06;  // rad of pitch
constexpr double kArriveHighZ = 0.06;  // m below kHighZ
constexpr int kPhaseTimeout = 300;     // control steps (10 s) before a phase gives up
constexpr int kMaxAttempts = 2;

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

}  // namespace

void ScoopExpert::reset() {
  phase_ = Phase::kRaise;
  ball_ = -1;
  attempts_ = 0;
  phase_steps_ = 0;
  next_ball();
}

void ScoopExpert::next_ball() {
  const PrivilegedObservation o = robot_.privileged();
  attempts_ = 0;
  do {
    ++ball_;
  } while (ball_ < kBalls && o.scooped[std::size_t(ball_)]);
  phase_ = ball_ < kBalls ? Phase::kRaise : Phase::kDone;
  phase_steps_ = 0;
}

void ScoopExpert::act(const VecF& /*observation*/, Vec& action) {
  const PrivilegedObservation o = robot_.privileged();
  const Vec pose = o.torso_pose;
  Vec target = pose;  // x y z roll pitch yaw, physical
  target[3] = 0;
  ++phase_steps_;
  auto go = [&](Phase p) {
    phase_ = p;
    phase_steps_ = 0;
  };
  if (phase_ != Phase::kDone && o.scooped[std::size_t(ball_)] && phase_ != Phase::kLift) {
    next_ball();
  }
  if (phase_ != Phase::kDone && phase_steps_ > kPhaseTimeout) {
    // Stuck: try this ball again from the top, or give it up.
    if (++attempts_ >= kMaxAttempts) {
      next_ball();
    } else {
      go(Phase::kRaise);
    }
  }
  Eigen::Vector2d ball = Eigen::Vector2d::Zero();
  if (phase_ != Phase::kDone) ball = o.ball_position[std::size_t(ball_)].head<2>();
  const Eigen::Vector2d dir(std::cos(heading_), std::sin(heading_));
  switch (phase_) {
    case Phase::kRaise: {
      target[2] = kHighZ;
      target[4] = kCarryPitch;
      // The heading is fixed for the whole attempt: from the home position toward the ball.
      heading_ = std::atan2(ball.y(), ball.x());
      if (pose[2] > kHighZ - kArriveHighZ) go(Phase::kTravel);
      break;
    }
    case Phase::kTravel: {
      const Eigen::Vector2d approach = ball - kApproach * dir;
      target[0] = approach.x();
      target[1] = approach.y();
      target[2] = kHighZ;
      target[4] = kCarryPitch;
      target[5] = heading_;
      const double err = (pose.head<2>() - approach).norm();
      if (err < kArriveXY && std::abs(wrap(pose[5] - heading_)) < kArriveYaw) go(Phase::kLower);
      break;
    }
    case Phase::kLower: {
      const Eigen::Vector2d approach = ball - kApproach * dir;
      target[0] = approach.x();
      target[1] = approach.y();
      target[2] = kLowZ;
      target[4] = 0;
      target[5] = heading_;
      if (pose[2] < kLowZ + kArriveLowZ && std::abs(pose[4]) < kArriveLevel) {
        push_xy_ = pose.head<2>();
        sweep_goal_ = ball - kSweepEnd * dir;
        go(Phase::kPush);
      }
      break;
    }
    case Phase::kPush: {
      // Sweep the net under the ball at a steady speed to a goal fixed when the sweep began.
      Eigen::Vector2d delta = sweep_goal_ - push_xy_;
      if (delta.norm() > kPushStep) delta *= kPushStep / delta.norm();
      push_xy_ += delta;
      target[0] = push_xy_.x();
      target[1] = push_xy_.y();
      target[2] = kLowZ;
      target[4] = 0;
      target[5] = heading_;
      if ((sweep_goal_ - pose.head<2>()).norm() < 0.04) go(Phase::kLift);
      break;
    }
    case Phase::kLift: {
      target[0] = push_xy_.x();
      target[1] = push_xy_.y();
      target[2] = kHighZ;
      target[4] = kCarryPitch;
      target[5] = heading_;
      if (o.scooped[std::size_t(ball_)]) {
        next_ball();
      } else if (pose[2] > kHighZ - 0.02 && phase_steps_ > 45) {
        // Lifted but the ball did not stay in: try again.
        if (++attempts_ >= kMaxAttempts) {
          next_ball();
        } else {
          go(Phase::kRaise);
        }
      }
      break;
    }
    case Phase::kDone: {
      target[2] = kHighZ;
      target[4] = kCarryPitch;
      break;
    }
  }
  action = robot_.to_normalised(target);
  for (int i = 0; i < kPoseDim; ++i) action[i] = std::clamp(action[i], -1.0, 1.0);
}

}  // namespace cubedagger::scoop
