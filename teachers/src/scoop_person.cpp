// ScoopPerson: a person at the scooping robot from the manual-control literature (docs/person.md).

#include "cubedagger/teachers/scoop_person.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

#include "cubedagger/scoop/scoop_expert.hpp"

namespace cubedagger::teachers {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr const char* kPoseNames[scoop::kPoseDim] = {"x", "y", "z", "roll", "pitch", "yaw"};

bool positive(double v) { return v > 0.0 && std::isfinite(v); }
bool non_negative(double v) { return v >= 0.0 && std::isfinite(v); }

// Errors within the tolerance are let be; beyond it, the excess is corrected.
double dead_zone(double e, double tolerance) {
  if (e > tolerance) return e - tolerance;
  if (e < -tolerance) return e + tolerance;
  return 0.0;
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// A point given in the net's frame at `pose`, in the world (the inverse of in_net_frame).
Eigen::Vector3d from_net_frame(const Vec& pose, const Eigen::Vector3d& in_net) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(pose[5], Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pose[4], Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pose[3], Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return pose.head<3>() + r * in_net;
}

}  // namespace

const char* to_string(PersonPredictor p) {
  switch (p) {
    case PersonPredictor::kInternalModel:
      return "internal-model";
    case PersonPredictor::kConstantVelocity:
      return "constant-velocity";
    case PersonPredictor::kOptimalControl:
      return "optimal-control";
  }
  return "unknown";
}

PersonPredictor person_predictor_from_string(const std::string& name) {
  if (name == "internal-model") return PersonPredictor::kInternalModel;
  if (name == "constant-velocity") return PersonPredictor::kConstantVelocity;
  if (name == "optimal-control") return PersonPredictor::kOptimalControl;
  throw std::invalid_argument("person: unknown predictor '" + name +
                              "' (internal-model, constant-velocity or optimal-control)");
}

void PersonOptions::validate() const {
  auto need = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("person: ") + what);
  };
  need(non_negative(delay_ms), "delay_ms must be a finite value >= 0");
  need(non_negative(observation_noise_ratio), "observation_noise_ratio must be finite and >= 0");
  need(positive(position_scale_m) && positive(angle_scale_rad),
       "position_scale_m and angle_scale_rad must be finite and > 0");
  need(positive(crossover_rad_s), "crossover_rad_s must be finite and > 0");
  need(non_negative(tolerance_m) && non_negative(tolerance_rad),
       "tolerance_m and tolerance_rad must be finite and >= 0");
  need(positive(neuromuscular_lag_s), "neuromuscular_lag_s must be finite and > 0");
  need(non_negative(motor_noise_ratio), "motor_noise_ratio must be finite and >= 0");
  need(non_negative(sweep_speed_m_s), "sweep_speed_m_s must be finite and >= 0");
  need(positive(motion_time_s), "motion_time_s must be finite and > 0");
  need(predictor == PersonPredictor::kInternalModel ||
           predictor == PersonPredictor::kConstantVelocity ||
           predictor == PersonPredictor::kOptimalControl,
       "predictor must be internal-model, constant-velocity or optimal-control");
  need(non_negative(disturbance_deviation), "disturbance_deviation must be finite and >= 0");
  need(positive(disturbance_time_s), "disturbance_time_s must be finite and > 0");
  need(non_negative(press_speed_m_s), "press_speed_m_s must be finite and >= 0");
}

int PersonOptions::delay_steps(double period_s) const {
  // The same rounding as SimulatedHuman: up to whole periods, exact multiples kept.
  return std::max(0, int(std::ceil((delay_ms * 1e-3 - 1e-9) / period_s)));
}

Percept percept_of(const scoop::ScoopRobot& robot) {
  const scoop::PrivilegedObservation o = robot.privileged();
  Percept p;
  p.pose = o.torso_pose;
  p.balls = o.ball_position;
  return p;
}

std::array<double, scoop::kPoseDim> speed_limits(const scoop::ScoopRobot& robot) {
  std::array<double, scoop::kPoseDim> s{};
  for (int i = 0; i < scoop::kPoseDim; ++i)
    s[std::size_t(i)] =
        i < 3 ? robot.config().max_linear_speed_m_s : robot.config().max_angular_speed_rad_s;
  return s;
}

void ScoopPerson::Track::predict(double dt, double q) {
  p += v * dt;
  pp += 2 * dt * pv + dt * dt * vv + q * dt * dt * dt / 3;
  pv += dt * vv + q * dt * dt / 2;
  vv += q * dt;
}

void ScoopPerson::Track::update(double z, double r) {
  const double s = pp + r;
  const double k0 = pp / s, k1 = pv / s;
  const double innovation = z - p;
  p += k0 * innovation;
  v += k1 * innovation;
  vv -= k1 * pv;
  pv *= 1 - k0;
  pp *= 1 - k0;
}

ScoopPerson::ScoopPerson(const scoop::ScoopRobot& robot,
                         const std::array<double, scoop::kPoseDim>& speed, PersonOptions options,
                         double period_s)
    : robot_(robot), speed_(speed), options_(options), period_s_(period_s), rng_(options.seed) {
  options_.validate();
  if (!positive(period_s_)) throw std::invalid_argument("person: period_s must be > 0");
  for (double v : speed_)
    if (!positive(v))
      throw std::invalid_argument("person: the speed at full deflection must be > 0 on every axis");
  delay_ = options_.delay_steps(period_s_);
  // Observation noise: white of intensity rho_y pi sigma_y^2, a sample's variance that over dt.
  // Process noise: white acceleration of intensity v^2 / T_c, the velocity changing by the speed
  // limit v about once per T_c (the pace of the task's motions).
  const double lin = robot.config().max_linear_speed_m_s;
  const double ang = robot.config().max_angular_speed_rad_s;
  const double per_sample = options_.observation_noise_ratio * kPi / period_s_;
  for (int c = 0; c < kCoords; ++c) {
    const bool angle = c >= 3 && c < scoop::kPoseDim;
    const double scale = angle ? options_.angle_scale_rad : options_.position_scale_m;
    r_[std::size_t(c)] = per_sample * scale * scale;
    q_[std::size_t(c)] = (angle ? ang * ang : lin * lin) / options_.motion_time_s;
  }
  servo_lag_s_ = robot.servo_lag_s();
  build_chain_steps();
  // The internal model's disturbance b: Gauss-Markov, stationary std v d sqrt(pi / 2).
  disturbance_decay_ = std::exp(-period_s_ / options_.disturbance_time_s);
  for (int i = 0; i < scoop::kPoseDim; ++i) {
    const double sd = speed_[std::size_t(i)] * options_.disturbance_deviation * std::sqrt(kPi / 2);
    disturbance_var_[std::size_t(i)] = sd * sd;
  }
  commanded_ = Vec::Zero(scoop::kPoseDim);
  deflection_ = Vec::Zero(scoop::kPoseDim);
  goal_ = Vec::Zero(scoop::kPoseDim);
}

void ScoopPerson::reset() {
  pending_.clear();
  tracking_ = false;
  present_ = Percept{};
  commanded_.setZero();
  deflection_.setZero();
  own_.clear();
  model_deflection_.fill(0.0);
  model_lead_.fill(0.0);
  model_servo_.fill(0.0);
}

void ScoopPerson::check_finite(const Percept& seen) {
  for (int i = 0; i < scoop::kPoseDim; ++i)
    if (!std::isfinite(seen.pose[i]))
      throw std::runtime_error(std::string("the person lost sight of the robot: the torso's ") +
                               kPoseNames[i] + " is not finite");
  for (int b = 0; b < scoop::kBalls; ++b)
    if (!seen.balls[std::size_t(b)].allFinite())
      throw std::runtime_error(std::string("the person lost sight of the ") + scoop::ball_name(b) +
                               " ball: its position is not finite");
}

const Vec& ScoopPerson::step() { return step(percept_of(robot_)); }

const Vec& ScoopPerson::step(const Percept& seen) {
  check_finite(seen);
  perceive(seen);
  if (!tracking_) {  // nothing has come through the delay yet; the puck is at rest
    if (internal_model()) own_.push_back(Own{});
    return deflection_;
  }
  estimate_present();
  act();
  return deflection_;
}

void ScoopPerson::perceive(const Percept& seen) {
  // Seen now with noise, reaching the estimator delay_ steps later.
  Percept noisy = seen;
  for (int c = 0; c < kCoords; ++c) {
    const double n = std::sqrt(r_[std::size_t(c)]) * rng_.normal();
    if (c < scoop::kPoseDim)
      noisy.pose[c] += n;
    else
      noisy.balls[std::size_t((c - scoop::kPoseDim) / 3)][(c - scoop::kPoseDim) % 3] += n;
  }
  pending_.push_back(noisy);
  if (int(pending_.size()) <= delay_) return;
  const Percept z = pending_.front();
  pending_.pop_front();
  for (int c = 0; c < kCoords; ++c) {
    const double value =
        c < scoop::kPoseDim
            ? z.pose[c]
            : z.balls[std::size_t((c - scoop::kPoseDim) / 3)][(c - scoop::kPoseDim) % 3];
    Track& k = tracks_[std::size_t(c)];
    if (c < scoop::kPoseDim && optimal_control()) {
      filter_chain(c, value);
      continue;
    }
    if (c < scoop::kPoseDim && internal_model()) {
      filter_pose(c, value);
      continue;
    }
    if (!tracking_) {
      k = Track{};
      k.p = value;
      k.pp = r_[std::size_t(c)];
      k.vv = q_[std::size_t(c)] * options_.motion_time_s;
    } else {
      k.predict(period_s_, q_[std::size_t(c)]);
      k.update(value, r_[std::size_t(c)]);
    }
  }
  // The oldest own step is now in the filter's past.
  if (internal_model() && tracking_ && int(own_.size()) > delay_) own_.pop_front();
  tracking_ = true;
}

void ScoopPerson::filter_pose(int i, double z) {
  // The OCM's estimator of pose axis i at the observation's time: the position driven by the
  // person's own command through the internal model (p += Delta m) and by the disturbance b
  // (p += dt b, b Gauss-Markov), the motor noise through the plant as process noise.
  Track& k = tracks_[std::size_t(i)];
  const auto a = std::size_t(i);
  const double r = r_[a];
  if (!tracking_) {
    k = Track{};
    k.p = z;
    k.pp = r;
    k.vv = disturbance_var_[a];
    return;
  }
  const Own& own = own_.front();  // the step from the last observation to this one
  const double dt = period_s_, phi = disturbance_decay_;
  const double v = speed_[a], u = own.command[a];
  const double q_p = v * v * options_.motor_noise_ratio * kPi * u * u * dt;
  const double q_b = disturbance_var_[a] * (1 - phi * phi);
  k.p += own.moved[a] + dt * k.v;
  k.v *= phi;
  const double pp = k.pp + 2 * dt * k.pv + dt * dt * k.vv + q_p;
  const double pv = phi * (k.pv + dt * k.vv);
  const double vv = phi * phi * k.vv + q_b;
  k.pp = pp;
  k.pv = pv;
  k.vv = vv;
  k.update(z, r);
}

void ScoopPerson::estimate_present() {
  // The tracks describe the robot delay_ steps ago; the internal model carries them over the
  // delay at the velocity it has seen.
  const double lead = delay_ * period_s_;
  // The OCM's predictor: what the own commands of the delay moved, and b over the delay.
  std::array<double, scoop::kPoseDim> own_moved{};
  for (const Own& o : own_)
    for (std::size_t i = 0; i < own_moved.size(); ++i) own_moved[i] += o.moved[i];
  double b_lead = 0;
  for (int s = 0; s < delay_; ++s) b_lead += period_s_ * std::pow(disturbance_decay_, s);
  for (int c = 0; c < kCoords; ++c) {
    const Track& k = tracks_[std::size_t(c)];
    double value = c < scoop::kPoseDim && internal_model()
                       ? k.p + own_moved[std::size_t(c)] + b_lead * k.v
                       : k.p + lead * k.v;
    if (c < scoop::kPoseDim && optimal_control()) {
      // The OCM's predictor: the chain's mean run over the delay with the own known deflections.
      Chain5 x = chain_[std::size_t(c)].x;
      for (const Own& o : own_) advance_chain(c, o.deflection[std::size_t(c)], x);
      value = x[0];
    }
    if (c < scoop::kPoseDim)
      present_.pose[c] = value;
    else
      present_.balls[std::size_t((c - scoop::kPoseDim) / 3)][(c - scoop::kPoseDim) % 3] = value;
  }
  if (internal_model() && options_.carry_balls) carry_balls();
}

void ScoopPerson::carry_balls() {
  // A ball the filter places in the net at the observation's time goes where the net goes.
  Vec then(scoop::kPoseDim);
  for (int i = 0; i < scoop::kPoseDim; ++i) then[i] = pose_then(i);
  for (int b = 0; b < scoop::kBalls; ++b) {
    Eigen::Vector3d ball;
    for (int j = 0; j < 3; ++j) ball[j] = tracks_[std::size_t(scoop::kPoseDim + 3 * b + j)].p;
    const Eigen::Vector3d in_net = scoop::ScoopRobot::in_net_frame(then, ball);
    if (scoop::ScoopRobot::inside_net_box(in_net))
      present_.balls[std::size_t(b)] = from_net_frame(present_.pose, in_net);
  }
}

void ScoopPerson::act() {
  // The plan: the field expert's target on the estimated present, the net judged from it too.
  scoop::PrivilegedObservation o;
  o.torso_pose = present_.pose;
  for (int b = 0; b < scoop::kBalls; ++b) {
    o.ball_position[std::size_t(b)] = present_.balls[std::size_t(b)];
    o.ball_in_net_frame[std::size_t(b)] =
        scoop::ScoopRobot::in_net_frame(present_.pose, present_.balls[std::size_t(b)]);
    o.in_net[std::size_t(b)] =
        scoop::ScoopRobot::inside_net_box(o.ball_in_net_frame[std::size_t(b)]);
  }
  scoop::ReactiveScoopExpert::Decision decision{};
  const Vec goal = scoop::ReactiveScoopExpert::field_target(o, robot_, &decision);
  decision_ = decision;
  // Precognitive path: the sweep is a stroke of known speed, pushed open-loop along the heading;
  // the compensatory path below corrects what is off.
  Vec feedforward = Vec::Zero(scoop::kPoseDim);
  if (decision == scoop::ReactiveScoopExpert::Decision::kSweep) {
    feedforward[0] = options_.sweep_speed_m_s * std::cos(present_.pose[5]) / speed_[0];
    feedforward[1] = options_.sweep_speed_m_s * std::sin(present_.pose[5]) / speed_[1];
    feedforward[2] = -options_.press_speed_m_s / speed_[2];  // the net held on the floor
  }
  // The OCM's gain on the disturbance state: the estimated velocity the person did not command,
  // carried to the present, taken back out of the command.
  if (internal_model() && options_.cancel_disturbance) {
    for (int i = 0; i < scoop::kPoseDim; ++i)
      feedforward[i] -= disturbance_now(i) / speed_[std::size_t(i)];
  }
  const double motor = std::sqrt(options_.motor_noise_ratio * kPi / period_s_);
  const double alpha = 1.0 - std::exp(-period_s_ / options_.neuromuscular_lag_s);
  for (int i = 0; i < scoop::kPoseDim; ++i) {
    const double g = std::clamp(goal[i], robot_.pose_lower()[std::size_t(i)],
                                robot_.pose_upper()[std::size_t(i)]);
    const bool angle = i >= 3;
    const double e = angle ? wrap(g - present_.pose[i]) : g - present_.pose[i];
    const double tol = angle ? options_.tolerance_rad : options_.tolerance_m;
    // Crossover model on a rate-commanded element: gain omega_c / v_max.
    const double u_c = std::clamp(
        feedforward[i] + options_.crossover_rad_s / speed_[std::size_t(i)] * dead_zone(e, tol),
        -1.0, 1.0);
    goal_[i] = g;
    commanded_[i] = u_c;
    const double noisy = u_c + motor * std::abs(u_c) * rng_.normal();
    deflection_[i] = std::clamp(deflection_[i] + alpha * (noisy - deflection_[i]), -1.0, 1.0);
  }
  if (internal_model()) predict_own(commanded_);
}

void ScoopPerson::predict_own(const Vec& commanded) {
  // The internal model of one step: u_c through the neuromuscular lag, times the speed limit,
  // moves the target (within the pose bounds, anchored at the estimated present); the robot's
  // filter (three 90 Hz ticks, rate-limited) carries the setpoint toward it, and the PD servo
  // (a first-order lag of kv / kp) the pose toward the setpoint.
  constexpr int kTicks = scoop::ScoopRobot::kTicksPerStep;
  const double tick = period_s_ / kTicks;
  const double lag = 1.0 - std::exp(-period_s_ / options_.neuromuscular_lag_s);
  const double filter_tc = robot_.config().filter_time_constant_s;
  const double follow = filter_tc > 0 ? 1.0 - std::exp(-tick / filter_tc) : 1.0;
  Own own;
  for (int i = 0; i < scoop::kPoseDim; ++i) {
    const auto a = std::size_t(i);
    double& d = model_deflection_[a];
    d = std::clamp(d + lag * (commanded[i] - d), -1.0, 1.0);
    const double here = present_.pose[i];
    double setpoint = here + model_servo_[a];
    const double target = std::clamp(setpoint + model_lead_[a] + d * speed_[a] * period_s_,
                                     robot_.pose_lower()[a], robot_.pose_upper()[a]);
    const double limit =
        (i < 3 ? robot_.config().max_linear_speed_m_s : robot_.config().max_angular_speed_rad_s) *
        tick;
    const double servo = servo_lag_s_[a] > 0 ? 1.0 - std::exp(-tick / servo_lag_s_[a]) : 1.0;
    double pose = here;
    for (int t = 0; t < kTicks; ++t) {
      setpoint += std::clamp(follow * (target - setpoint), -limit, limit);
      pose += servo * (setpoint - pose);
    }
    own.moved[a] = pose - here;
    own.command[a] = commanded[i];
    own.deflection[a] = d;
    model_lead_[a] = target - setpoint;
    model_servo_[a] = setpoint - pose;
  }
  own_.push_back(own);
}

double ScoopPerson::pose_then(int i) const {
  return optimal_control() ? chain_[std::size_t(i)].x[0] : tracks_[std::size_t(i)].p;
}

double ScoopPerson::disturbance_now(int i) const {
  // b at the observation's time, carried over the delay (Gauss-Markov: it decays).
  const double b = optimal_control() ? chain_[std::size_t(i)].x[4] : tracks_[std::size_t(i)].v;
  return std::pow(disturbance_decay_, delay_) * b;
}

// The chain's step as the Kalman filter sees it (the bounds and the rate limit left out): the
// target moves by dt (v m + b) beyond the known deflection's share, then three 90 Hz ticks of
// the robot's filter (setpoint) and the servo (pose). State [pose, setpoint, target, m, b].
void ScoopPerson::build_chain_steps() {
  const int ticks = scoop::ScoopRobot::kTicksPerStep;
  const double tick = period_s_ / ticks;
  const double tc = robot_.config().filter_time_constant_s;
  const double follow = tc > 0 ? 1.0 - std::exp(-tick / tc) : 1.0;
  for (int i = 0; i < scoop::kPoseDim; ++i) {
    const auto a = std::size_t(i);
    const double servo = servo_lag_s_[a] > 0 ? 1.0 - std::exp(-tick / servo_lag_s_[a]) : 1.0;
    Cov5 target = Cov5::Identity();
    target(2, 3) = period_s_ * speed_[a];
    target(2, 4) = period_s_;
    Cov5 tick_step = Cov5::Identity();
    tick_step(1, 1) = 1 - follow;  // setpoint toward the target
    tick_step(1, 2) = follow;
    Cov5 servo_step = Cov5::Identity();
    servo_step(0, 0) = 1 - servo;  // pose toward the new setpoint
    servo_step(0, 1) = servo;
    Cov5 step = target;
    for (int t = 0; t < ticks; ++t) step = servo_step * tick_step * step;
    chain_step_[a] = step;
  }
}

void ScoopPerson::advance_chain(int i, double known_deflection, Chain5& x) const {
  const auto a = std::size_t(i);
  const int ticks = scoop::ScoopRobot::kTicksPerStep;
  const double tick = period_s_ / ticks;
  const double tc = robot_.config().filter_time_constant_s;
  const double follow = tc > 0 ? 1.0 - std::exp(-tick / tc) : 1.0;
  const double servo = servo_lag_s_[a] > 0 ? 1.0 - std::exp(-tick / servo_lag_s_[a]) : 1.0;
  const double limit =
      (i < 3 ? robot_.config().max_linear_speed_m_s : robot_.config().max_angular_speed_rad_s) *
      tick;
  // The motor noise's share after the lag and the disturbance, at their means, decay first.
  x[3] *= 1.0 - (1.0 - std::exp(-period_s_ / options_.neuromuscular_lag_s));
  x[4] *= disturbance_decay_;
  x[2] = std::clamp(x[2] + period_s_ * (speed_[a] * (known_deflection + x[3]) + x[4]),
                    robot_.pose_lower()[a], robot_.pose_upper()[a]);
  for (int t = 0; t < ticks; ++t) {
    x[1] += std::clamp(follow * (x[2] - x[1]), -limit, limit);
    x[0] += servo * (x[1] - x[0]);
  }
}

void ScoopPerson::filter_chain(int i, double z) {
  // The OCM's Kalman filter of pose axis i at the observation's time.
  const auto a = std::size_t(i);
  Chain& k = chain_[a];
  const double r = r_[a];
  if (!tracking_) {
    k = Chain{};
    k.x << z, z, z, 0, 0;
    k.p.diagonal() << r, r, r, 0, disturbance_var_[a];
    return;
  }
  const Own& own = own_.front();  // the step from the last observation to this one
  const double lag = std::exp(-period_s_ / options_.neuromuscular_lag_s);
  const double u = own.command[a];
  // Decay of m and b, with their noises: the motor noise n of intensity rho_u pi u_c^2 through
  // the lag's (1 - lag), and b's Gauss-Markov innovation.
  Cov5 decay = Cov5::Identity();
  decay(3, 3) = lag;
  decay(4, 4) = disturbance_decay_;
  Cov5 p = decay * k.p * decay.transpose();
  p(3, 3) += (1 - lag) * (1 - lag) * options_.motor_noise_ratio * kPi * u * u / period_s_;
  p(4, 4) += disturbance_var_[a] * (1 - disturbance_decay_ * disturbance_decay_);
  p = chain_step_[a] * p * chain_step_[a].transpose();
  advance_chain(i, own.deflection[a], k.x);
  // The observation of the pose.
  const double s = p(0, 0) + r;
  const Chain5 gain = p.col(0) / s;
  k.x += gain * (z - k.x[0]);
  k.p = p - gain * p.row(0);
}

PersonTeacher::PersonTeacher(const scoop::ScoopRobot& robot, PersonOptions options)
    : robot_(robot),
      person_(robot, speed_limits(robot), options, robot.control_period_s()),
      target_(Vec::Zero(scoop::kPoseDim)) {}

void PersonTeacher::reset() {
  person_.reset();
  have_target_ = false;
}

void PersonTeacher::act(const VecF& /*observation*/, Vec& action) {
  const Vec& u = person_.step();
  action.resize(scoop::kPoseDim);
  if (robot_.config().action == scoop::ScoopActionMode::kRate) {
    action = u;
    return;
  }
  // A SpaceMouse on a pose target: the person's own target moves by the deflection.
  if (!have_target_) {
    target_ = robot_.to_normalised(robot_.target()).cwiseMax(-1.0).cwiseMin(1.0);
    have_target_ = true;
  }
  const Vec& step = robot_.rate_step();
  for (int i = 0; i < scoop::kPoseDim; ++i)
    target_[i] = std::clamp(target_[i] + u[i] * step[i], -1.0, 1.0);
  action = target_;
}

}  // namespace cubedagger::teachers
