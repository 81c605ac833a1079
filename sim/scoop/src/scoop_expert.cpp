#include "cubedagger/scoop/scoop_expert.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cubedagger::scoop {
namespace {

constexpr double kHighZ = 0.50;       // m, travel height (net well above the balls)
constexpr double kLowZ = 0.265;       // m, net on the floor (on its lower stop)
constexpr double kPressZ = 0.245;     // m, net pressed 2 cm up its sprung slide (field form)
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

// A physical target pose as the normalised action, within [-1, 1].
void to_action(const ScoopRobot& robot, const Vec& target, Vec& action) {
  action = robot.to_normalised(target);
  for (int i = 0; i < kPoseDim; ++i) action[i] = std::clamp(action[i], -1.0, 1.0);
}

// The ball the state-feedback experts go for: the first, in the paper's order, that `skip` does
// not rule out and whose approach point (kApproach before it on the ray from the home position:
// a direction that depends on the ball alone, within the torso's yaw range wherever the torso
// stands) lies inside the workspace. ball -1: none left.
struct Aim {
  int ball = -1;
  Eigen::Vector2d position, dir, station;
};
template <class Skip>
Aim aim(const PrivilegedObservation& o, const ScoopRobot& robot, const Eigen::Vector2d& fwd,
        Skip skip) {
  const auto& lower = robot.pose_lower();
  const auto& upper = robot.pose_upper();
  for (int b = 0; b < kBalls; ++b) {
    if (skip(b)) continue;
    const Eigen::Vector2d d = o.ball_position[std::size_t(b)].head<2>();
    const Eigen::Vector2d u = d.norm() > 1e-6 ? Eigen::Vector2d(d / d.norm()) : fwd;
    const Eigen::Vector2d s = d - kApproach * u;
    if (s.x() < lower[0] || s.x() > upper[0] || s.y() < lower[1] || s.y() > upper[1]) continue;
    return {b, d, u, s};
  }
  return {};
}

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
  to_action(robot_, target, action);
}

namespace {

// The reactive expert's geometry (see the class comment). Heights and tilts as above.
constexpr double kLaneHigh = 0.04;    // m, lateral offset of the ball that starts a lowering
constexpr double kLaneLow = 0.08;     // m, lateral offset tolerated once the net is low
constexpr double kLaneYaw = 0.25;     // rad, bearing error tolerated in the lane
constexpr double kLaneFar = 0.62;     // m, farthest ball distance ahead that counts as the lane
constexpr double kLowerMin = 0.38;    // m, the net is lowered only this far behind the ball
constexpr double kSweepLead = 0.10;   // m, sweep target ahead of the torso (speed: rate limit)
constexpr double kLowTol = 0.03;      // m above kLowZ counts as low
constexpr double kTakenDepth = 0.17;  // m, a ball this deep in the net box is taken
constexpr double kTakenLift = 0.03;   // m, or this far off the floor inside the net box

// The field form: the same decisions as weights that change smoothly with the state.
constexpr double kLaneIn = 0.05, kLaneOut = 0.12;    // m, lateral offset: fully in / out
constexpr double kYawIn = 0.08, kYawOut = 0.30;      // rad, heading error: fully in / out
constexpr double kBehindFar = 0.75;                  // m behind the ball: lane starts (out)
constexpr double kBehindFarIn = 0.62;                // m behind the ball: lane fully in
constexpr double kNearHigh = 0.45, kNearLow = 0.06;  // m behind the ball where the lane ends
constexpr double kNearBand = 0.05;                   // m, width of that end
constexpr double kLowIn = 0.02, kLowOut = 0.04;      // m above kLowZ: low / not low
constexpr double kHighIn = 0.15, kHighOut = 0.06;    // m below kHighZ: free to travel

// 0 at `out`, 1 at `in`, smooth in between (either order).
double ramp(double x, double out, double in) {
  double t = (x - out) / (in - out);
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

}  // namespace

bool ReactiveScoopExpert::taken(const Eigen::Vector3d& in_net_frame, const Eigen::Vector3d& world) {
  return ScoopRobot::inside_net_box(in_net_frame) &&
         (in_net_frame.x() < kTakenDepth || world.z() > kBallRadius + kTakenLift);
}

void ReactiveScoopExpert::act(const VecF& observation, Vec& action) {
  if (field_) {
    act_field(observation, action);
    return;
  }
  const PrivilegedObservation o = robot_.privileged();
  const Vec pose = o.torso_pose;
  Vec target = pose;  // x y z roll pitch yaw, physical
  target[3] = 0;
  const Eigen::Vector2d torso = pose.head<2>();
  const double yaw = pose[5];
  const Eigen::Vector2d fwd(std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d left(-fwd.y(), fwd.x());

  // The first ball not yet taken.
  const Aim a = aim(o, robot_, fwd, [&](int b) {
    return taken(o.ball_in_net_frame[std::size_t(b)], o.ball_position[std::size_t(b)]);
  });
  ball_ = a.ball;
  const Eigen::Vector2d& dir = a.dir;
  const Eigen::Vector2d& station = a.station;
  if (ball_ < 0) {
    decision_ = Decision::kDone;
    target[2] = kHighZ;
    target[4] = kCarryPitch;
  } else {
    const Eigen::Vector2d d = o.ball_position[std::size_t(ball_)].head<2>() - torso;
    const double ahead = d.dot(fwd), side = d.dot(left);
    const double bearing = std::atan2(dir.y(), dir.x());
    const bool low = pose[2] < kLowZ + kLowTol;
    const bool level = std::abs(pose[4]) < kArriveLevel;
    const bool in_lane = std::abs(side) < (low ? kLaneLow : kLaneHigh) && ahead > kSweepEnd &&
                         ahead < kLaneFar && std::abs(wrap(bearing - yaw)) < kLaneYaw;
    if (in_lane && low && level) {
      decision_ = Decision::kSweep;
      const Eigen::Vector2d goal = torso + kSweepLead * fwd + side * left;
      target[0] = goal.x();
      target[1] = goal.y();
      target[2] = kLowZ;
      target[4] = 0;
      target[5] = ahead > 0.2 ? bearing : yaw;
    } else if (in_lane && ahead > kLowerMin) {
      decision_ = Decision::kLower;
      target[0] = station.x();
      target[1] = station.y();
      target[2] = kLowZ;
      target[4] = 0;
      target[5] = bearing;
    } else if (pose[2] < kHighZ - kArriveHighZ) {
      decision_ = Decision::kRaise;
      target[2] = kHighZ;
      target[4] = kCarryPitch;
    } else {
      decision_ = Decision::kTravel;
      target[0] = station.x();
      target[1] = station.y();
      target[2] = kHighZ;
      target[4] = kCarryPitch;
      target[5] = bearing;
    }
  }
  to_action(robot_, target, action);
}

// The field form of the same rule: the lane weight c says how far the torso stands in the ball's
// lane (lateral offset, heading, distance behind the ball, with the near end moving from 0.38 m
// to 0.06 m as the net comes down); the net goes low and level as c rises and high and tilted
// as it falls; the torso moves toward the approach point out of the lane, holds its place while
// the net comes down, sweeps forward once the net is low; away from the lane it travels only as
// fast as the net has risen. No two nearby states get opposite labels, so a learner that blurs
// the function a little still moves along the expert's path instead of stopping between two.
void ReactiveScoopExpert::act_field(const VecF& /*observation*/, Vec& action) {
  const Vec target = field_target(robot_.privileged(), robot_, &decision_, &ball_);
  to_action(robot_, target, action);
}

Vec ReactiveScoopExpert::field_target(const PrivilegedObservation& o, const ScoopRobot& robot,
                                      Decision* decision_out, int* ball_out) {
  Decision decided = Decision::kTravel;
  const Vec pose = o.torso_pose;
  Vec target = pose;
  target[3] = 0;
  const Eigen::Vector2d torso = pose.head<2>();
  const double yaw = pose[5];
  const Eigen::Vector2d fwd(std::cos(yaw), std::sin(yaw));

  // A ball in the net's mouth, on the floor (entering, or a carried one that rolled forward as
  // the net came level): keep sweeping forward until it lies deep in the net.
  double mouth = 0;
  for (int b = 0; b < kBalls; ++b) {
    const auto& n = o.ball_in_net_frame[std::size_t(b)];
    if (!ScoopRobot::inside_net_box(n)) continue;
    const double on_floor = ramp(o.ball_position[std::size_t(b)].z(), kBallRadius + kTakenLift,
                                 kBallRadius + 0.5 * kTakenLift);
    mouth = std::max(mouth, on_floor * ramp(n.x(), kTakenDepth, kTakenDepth + 0.03));
  }
  mouth *= ramp(pose[2] - kLowZ, kLowOut, kLowIn);

  // The first ball outside the net.
  const Aim a = aim(o, robot, fwd, [&](int b) {
    return ScoopRobot::inside_net_box(o.ball_in_net_frame[std::size_t(b)]);
  });
  const int aimed = a.ball;
  const Eigen::Vector2d& u = a.dir;
  const Eigen::Vector2d& ball = a.position;
  if (aimed < 0) {
    decided = Decision::kDone;
    target[2] = kHighZ;
    target[4] = kCarryPitch;
  } else {
    const Eigen::Vector2d perp(-u.y(), u.x());
    const Eigen::Vector2d rel = torso - ball;
    const double behind = -rel.dot(u);  // distance behind the ball along the approach ray
    const double lat = rel.dot(perp);
    const double heading = std::atan2(u.y(), u.x());
    const double yaw_err = wrap(yaw - heading);
    const double height = pose[2] - kLowZ;
    const double low = ramp(height, kLowOut, kLowIn);
    const double free = ramp(height, (kHighZ - kLowZ) - kHighIn, (kHighZ - kLowZ) - kHighOut);
    const double near_end = kNearHigh + (kNearLow - kNearHigh) * low;
    const double c =
        ramp(std::abs(lat), kLaneOut, kLaneIn) * ramp(std::abs(yaw_err), kYawOut, kYawIn) *
        ramp(behind, kBehindFar, kBehindFarIn) * ramp(behind, near_end - kNearBand, near_end);
    // Along the ray: out of the lane to the approach point; in it, hold, then sweep once low.
    const double along_goal =
        (1 - c) * kApproach + c * std::max(behind - kSweepLead * low, kSweepEnd - 0.05);
    const double lat_goal = 0;
    Eigen::Vector2d goal = ball - along_goal * u + lat_goal * perp;
    // Low and out of the lane: rise before travelling (the net would drag through the balls).
    const double move = std::max(c, free);
    goal = torso + move * (goal - torso);
    target[0] = goal.x();
    target[1] = goal.y();
    target[2] = kHighZ + (kPressZ - kHighZ) * c;
    target[4] = kCarryPitch * (1 - c);
    // Turn toward the ball only as the net rises (or in the lane), like the travel.
    target[5] = yaw + move * wrap(heading - yaw);
    if (c > 0.5)
      decided = low > 0.5 ? Decision::kSweep : Decision::kLower;
    else
      decided = free < 0.5 ? Decision::kRaise : Decision::kTravel;
  }
  if (mouth > 0) {
    const Eigen::Vector2d ahead = torso + kSweepLead * fwd;
    target[0] += mouth * (ahead.x() - target[0]);
    target[1] += mouth * (ahead.y() - target[1]);
    target[2] += mouth * (kPressZ - target[2]);
    target[4] += mouth * (0 - target[4]);
    target[5] += mouth * wrap(yaw - target[5]);
    if (mouth > 0.5) decided = Decision::kSweep;
  }
  if (decision_out != nullptr) *decision_out = decided;
  if (ball_out != nullptr) *ball_out = aimed;
  return target;
}

RateLimitedScoopExpert::RateLimitedScoopExpert(std::unique_ptr<Expert> inner,
                                               const ScoopRobot& robot)
    : RateLimitedScoopExpert(*inner, robot) {
  owned_ = std::move(inner);
}

RateLimitedScoopExpert::RateLimitedScoopExpert(Expert& inner, const ScoopRobot& robot)
    : inner_(inner), robot_(robot), step_(robot.rate_step()), goal_(kPoseDim) {}

void RateLimitedScoopExpert::act(const VecF& observation, Vec& action) {
  inner_.act(observation, goal_);
  const Vec t = robot_.to_normalised(robot_.target());
  action.resize(kPoseDim);
  const bool rate = robot_.config().action == ScoopActionMode::kRate;
  for (int i = 0; i < kPoseDim; ++i) {
    const double next =
        std::clamp(t[i] + std::clamp(goal_[i] - t[i], -step_[i], step_[i]), -1.0, 1.0);
    // With rate actions the label is that move as a fraction of the largest one.
    action[i] = rate ? std::clamp((next - t[i]) / step_[i], -1.0, 1.0) : next;
  }
}

AnticipatingScoopTeacher::AnticipatingScoopTeacher(ScoopExpertKind kind, const ScoopRobot& robot,
                                                   bool rate_labels, int lookahead_steps)
    : robot_(robot),
      model_(std::make_unique<ScoopRobot>(robot.config())),
      lookahead_(lookahead_steps) {
  if (lookahead_steps < 0)
    throw std::invalid_argument("AnticipatingScoopTeacher: lookahead_steps must not be negative");
  inner_ = make_scoop_expert(kind, *model_, rate_labels);
}

AnticipatingScoopTeacher::~AnticipatingScoopTeacher() = default;

std::string AnticipatingScoopTeacher::name() const {
  return inner_->name() + "-anticipating-" + std::to_string(lookahead_);
}

void AnticipatingScoopTeacher::reset() {
  inner_->reset();
  given_.clear();
}

void AnticipatingScoopTeacher::act(const VecF& observation, Vec& action) {
  model_->copy_state_from(robot_);
  for (const Vec& a : given_) model_->step(a, model_observation_);
  inner_->act(observation, action);
  if (lookahead_ == 0) return;
  if (int(given_.size()) == lookahead_) given_.erase(given_.begin());
  given_.push_back(action);
}

namespace {
constexpr EnumName<ScoopExpertKind> kExpertNames[] = {
    {ScoopExpertKind::kPhased, "phased"},
    {ScoopExpertKind::kReactive, "reactive"},
    {ScoopExpertKind::kField, "field"},
};
}  // namespace

std::span<const EnumName<ScoopExpertKind>> enum_names(ScoopExpertKind) { return kExpertNames; }

const char* to_string(ScoopExpertKind k) { return enum_name(k); }

ScoopExpertKind scoop_expert_from_string(const std::string& name) {
  if (const auto k = enum_from_name<ScoopExpertKind>(name)) return *k;
  throw std::invalid_argument("unknown scooping expert '" + name + "': use " +
                              enum_name_list<ScoopExpertKind>() +
                              " (field: a smooth function of the state; reactive: the same with "
                              "sharp switches; phased: a phase machine)");
}

std::unique_ptr<Expert> make_scoop_expert(ScoopExpertKind kind, const ScoopRobot& robot,
                                          bool rate_labels) {
  std::unique_ptr<Expert> e;
  if (kind == ScoopExpertKind::kPhased)
    e = std::make_unique<ScoopExpert>(robot);
  else
    e = std::make_unique<ReactiveScoopExpert>(robot, kind == ScoopExpertKind::kField);
  if (!rate_labels) {
    if (robot.config().action == ScoopActionMode::kRate)
      throw std::invalid_argument(
          "the scripted experts' goals are target poses, not rates: with rate actions use rate "
          "labels (--expert-labels rate)");
    return e;
  }
  return std::make_unique<RateLimitedScoopExpert>(std::move(e), robot);
}

}  // namespace cubedagger::scoop
