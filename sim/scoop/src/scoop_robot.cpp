#include "cubedagger/scoop/scoop_robot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>

#include "cubedagger/random.hpp"
#include "cubedagger/sim/mujoco_task.hpp"
#include "cubedagger/sim/tasks.hpp"

namespace cubedagger::scoop {
namespace {

// Pose dimension -> joint name (the joints are nested x, y, z, yaw, pitch, roll in the model, so
// the torso orientation is R = Rz(yaw) Ry(pitch) Rx(roll)).
constexpr std::array<const char*, kPoseDim> kPoseJoint{"torso_x",    "torso_y",     "torso_z",
                                                       "torso_roll", "torso_pitch", "torso_yaw"};
constexpr std::array<const char*, kBalls> kBallBody{"ball_front", "ball_right", "ball_left"};
constexpr std::array<double, 2 * kBalls> kBallSlotAround{0.85, 0.0, 0.3, -0.65, 0.3, 0.65};
constexpr std::array<double, 2 * kBalls> kBallSlotInView{0.85, 0.0, 0.65, -0.4, 0.65, 0.4};
constexpr std::array<double, kPoseDim> kHome{0.0, 0.0, 0.40, 0.0, 0.0, 0.0};

[[noreturn]] void model_error(const std::string& path, const std::string& problem) {
  throw std::runtime_error("scoop model '" + path + "': " + problem +
                           "; fix: use resources/models/scoop.xml or keep its joint, actuator, "
                           "body and camera names when editing it");
}

}  // namespace

const char* ball_name(int ball) {
  static constexpr std::array<const char*, kBalls> names{"front", "right", "left"};
  return (ball >= 0 && ball < kBalls) ? names[std::size_t(ball)] : "?";
}

ScoopRobot::ScoopRobot(ScoopConfig config) : config_(std::move(config)) {
  sim::install_mujoco_handlers();
  if (config_.episode_steps <= 0 || config_.hold_steps <= 0 || config_.filter_time_constant_s < 0 ||
      config_.max_linear_speed_m_s <= 0 || config_.max_angular_speed_rad_s <= 0) {
    throw std::invalid_argument(
        "scoop: episode_steps, hold_steps and the speed limits must be positive and the filter "
        "time constant not negative");
  }
  const std::string path =
      config_.model_path.empty() ? sim::resource_dir() + "/models/scoop.xml" : config_.model_path;
  mjModel* m = sim::load_model_checked(path);
  model_ = std::shared_ptr<mjModel>(m, [](mjModel* p) { mj_deleteModel(p); });

  if (std::abs(m->opt.timestep * kPhysicsPerTick * kTicksPerStep - 1.0 / 30.0) > 1e-9) {
    model_error(path, "the timestep must be 1/450 s (5 physics steps per 90 Hz controller tick)");
  }
  for (int i = 0; i < kPoseDim; ++i) {
    const int j = mj_name2id(m, mjOBJ_JOINT, kPoseJoint[std::size_t(i)]);
    if (j < 0) model_error(path, std::string("missing joint '") + kPoseJoint[std::size_t(i)] + "'");
    if (!m->jnt_limited[j]) {
      model_error(path, std::string("joint '") + kPoseJoint[std::size_t(i)] +
                            "' needs a range (it gives the pose bounds)");
    }
    const int a = mj_name2id(m, mjOBJ_ACTUATOR, kPoseJoint[std::size_t(i)]);
    if (a < 0 || m->actuator_trnid[2 * a] != j) {
      model_error(path, std::string("missing actuator '") + kPoseJoint[std::size_t(i)] +
                            "' on the joint of the same name");
    }
    qpos_adr_[std::size_t(i)] = m->jnt_qposadr[j];
    dof_adr_[std::size_t(i)] = m->jnt_dofadr[j];
    actuator_[std::size_t(i)] = a;
    lower_[std::size_t(i)] = m->jnt_range[2 * j];
    upper_[std::size_t(i)] = m->jnt_range[2 * j + 1];
  }
  torso_body_ = mj_name2id(m, mjOBJ_BODY, "torso");
  if (torso_body_ < 0) model_error(path, "missing body 'torso'");
  const int lift = mj_name2id(m, mjOBJ_JOINT, "net_lift");  // optional: a rigid net has none
  net_lift_adr_ = lift >= 0 ? m->jnt_qposadr[lift] : -1;
  for (int b = 0; b < kBalls; ++b) {
    const int body = mj_name2id(m, mjOBJ_BODY, kBallBody[std::size_t(b)]);
    if (body < 0 || m->body_jntnum[body] != 1 || m->jnt_type[m->body_jntadr[body]] != mjJNT_FREE) {
      model_error(
          path, std::string("missing body '") + kBallBody[std::size_t(b)] + "' with a free joint");
    }
    ball_body_[std::size_t(b)] = body;
    ball_qpos_adr_[std::size_t(b)] = m->jnt_qposadr[m->body_jntadr[body]];
    ball_dof_adr_[std::size_t(b)] = m->jnt_dofadr[m->body_jntadr[body]];
  }
  if (mj_name2id(m, mjOBJ_CAMERA, "front_camera") < 0) {
    model_error(path, "missing camera 'front_camera'");
  }
  // Gravity compensation of the vertical actuator: the constant term of its affine bias.
  const int z_act = actuator_[2];
  m->actuator_biasprm[z_act * mjNBIAS] = m->body_subtreemass[torso_body_] * -m->opt.gravity[2];

  rate_step_ = Vec(kPoseDim);
  for (int i = 0; i < kPoseDim; ++i) {
    const double half = 0.5 * (upper_[std::size_t(i)] - lower_[std::size_t(i)]);
    const double v = i < 3 ? config_.max_linear_speed_m_s : config_.max_angular_speed_rad_s;
    rate_step_[i] = v * control_period_s() / half;
  }
  data_ = mj_makeData(m);
  target_ = Vec::Zero(kPoseDim);
  setpoint_ = Vec::Zero(kPoseDim);
  VecF unused;
  reset(0, unused);
}

ScoopRobot::~ScoopRobot() {
  if (data_ != nullptr) mj_deleteData(data_);
}

Vec ScoopRobot::to_physical(const Vec& n) const {
  Vec p(kPoseDim);
  for (int i = 0; i < kPoseDim; ++i) {
    const double u = std::clamp(n[i], -1.0, 1.0);
    p[i] = lower_[std::size_t(i)] +
           0.5 * (u + 1.0) * (upper_[std::size_t(i)] - lower_[std::size_t(i)]);
  }
  return p;
}

Vec ScoopRobot::to_normalised(const Vec& p) const {
  Vec n(kPoseDim);
  for (int i = 0; i < kPoseDim; ++i) {
    n[i] =
        2.0 * (p[i] - lower_[std::size_t(i)]) / (upper_[std::size_t(i)] - lower_[std::size_t(i)]) -
        1.0;
  }
  return n;
}

Vec ScoopRobot::torso_pose() const {
  Vec p(kPoseDim);
  for (int i = 0; i < kPoseDim; ++i) p[i] = data_->qpos[qpos_adr_[std::size_t(i)]];
  return p;
}

double ScoopRobot::net_lift() const {
  return net_lift_adr_ >= 0 ? data_->qpos[net_lift_adr_] : 0.0;
}

void ScoopRobot::hold_action(Vec& action) const {
  const Vec here = to_normalised(torso_pose()).cwiseMax(-1.0).cwiseMin(1.0);
  if (config_.action == ScoopActionMode::kTarget) {
    action = here;
    return;
  }
  action = (here - to_normalised(target_)).cwiseQuotient(rate_step_).cwiseMax(-1.0).cwiseMin(1.0);
}

Vec ScoopRobot::max_rate_per_s() const {
  Vec v(kPoseDim);
  for (int i = 0; i < kPoseDim; ++i) {
    const double half = 0.5 * (upper_[std::size_t(i)] - lower_[std::size_t(i)]);
    v[i] = (i < 3 ? config_.max_linear_speed_m_s : config_.max_angular_speed_rad_s) / half;
  }
  return v;
}

Vec ScoopRobot::rate_step_for(double period_s) const {
  if (!(period_s > 0) || !std::isfinite(period_s))
    throw std::invalid_argument("scoop: a rate step needs a control period > 0 s");
  return max_rate_per_s() * period_s;
}

Vec ScoopRobot::setpoint() const { return setpoint_; }
Vec ScoopRobot::target() const { return target_; }

void ScoopRobot::reset(std::uint64_t seed, VecF& observation) {
  mjModel* m = model_.get();
  mj_resetData(m, data_);
  for (int i = 0; i < kPoseDim; ++i) {
    data_->qpos[qpos_adr_[std::size_t(i)]] = kHome[std::size_t(i)];
    target_[i] = setpoint_[i] = kHome[std::size_t(i)];
    data_->ctrl[actuator_[std::size_t(i)]] = kHome[std::size_t(i)];
  }
  Rng rng(Rng::derive(seed, 0x5C00Bull));
  const auto& slot = config_.balls == BallLayout::kInView ? kBallSlotInView : kBallSlotAround;
  for (int b = 0; b < kBalls; ++b) {
    const double x = slot[std::size_t(2 * b)] + rng.uniform(-1.0, 1.0) * config_.ball_jitter_m;
    const double y = slot[std::size_t(2 * b + 1)] + rng.uniform(-1.0, 1.0) * config_.ball_jitter_m;
    double* q = data_->qpos + ball_qpos_adr_[std::size_t(b)];
    q[0] = x;
    q[1] = y;
    q[2] = kBallRadius;
    q[3] = 1;
    q[4] = q[5] = q[6] = 0;
  }
  mj_forward(m, data_);
  hold_.fill(0);
  scooped_.fill(false);
  step_ = ticks_ = physics_steps_ = 0;
  publish_snapshot();
  observe(observation);
}

void ScoopRobot::observe(VecF& observation) const {
  observation = to_normalised(target_).cast<float>();
}

void ScoopRobot::controller_tick() {
  // First-order filter toward the target with a rate limit, at 90 Hz.
  const double dt = 1.0 / 90.0;
  const double alpha = config_.filter_time_constant_s > 0
                           ? 1.0 - std::exp(-dt / config_.filter_time_constant_s)
                           : 1.0;
  for (int i = 0; i < kPoseDim; ++i) {
    const double limit =
        (i < 3 ? config_.max_linear_speed_m_s : config_.max_angular_speed_rad_s) * dt;
    setpoint_[i] += std::clamp(alpha * (target_[i] - setpoint_[i]), -limit, limit);
    data_->ctrl[actuator_[std::size_t(i)]] = setpoint_[i];
  }
  ++ticks_;
}

Environment::StepResult ScoopRobot::step(const Vec& action, VecF& observation) {
  if (action.size() != kPoseDim) {
    throw std::invalid_argument("scoop: action has " + std::to_string(action.size()) +
                                " entries, expected 6 (x, y, z, roll, pitch, yaw)");
  }
  if (!action.allFinite()) {
    throw std::invalid_argument("scoop: action contains NaN or Inf at step " +
                                std::to_string(step_));
  }
  if (config_.action == ScoopActionMode::kTarget) {
    target_ = to_physical(action);
  } else {
    const Vec rate = action.cwiseMax(-1.0).cwiseMin(1.0);
    target_ = to_physical(
        (to_normalised(target_) + rate.cwiseProduct(rate_step_)).cwiseMax(-1.0).cwiseMin(1.0));
  }
  const mjModel* m = model_.get();
  for (int t = 0; t < kTicksPerStep; ++t) {
    controller_tick();
    for (int s = 0; s < kPhysicsPerTick; ++s) {
      try {
        mj_step(m, data_);
      } catch (const std::runtime_error& e) {
        throw std::runtime_error("scoop: MuJoCo error at step " + std::to_string(step_) + ": " +
                                 e.what() + "; reset the task");
      }
      ++physics_steps_;
    }
    for (int w :
         {mjWARN_BADQACC, mjWARN_BADQVEL, mjWARN_BADQPOS, mjWARN_CONTACTFULL, mjWARN_CNSTRFULL}) {
      if (data_->warning[w].number > 0) {
        std::ostringstream msg;
        msg << "scoop: the physics became invalid at step " << step_ << " (MuJoCo warning " << w
            << ", info " << data_->warning[w].lastinfo
            << "); reset the task, and if it repeats lower the actuator gains in the model";
        data_->warning[w].number = 0;
        throw std::runtime_error(msg.str());
      }
    }
  }
  ++step_;
  StepResult result;
  update_scoring(result.reward);
  publish_snapshot();
  observe(observation);
  return result;
}

namespace {
constexpr EnumName<ScoopActionMode> kActionNames[] = {
    {ScoopActionMode::kTarget, "target"},
    {ScoopActionMode::kRate, "rate"},
};
constexpr EnumName<BallLayout> kLayoutNames[] = {
    {BallLayout::kAround, "around"},
    {BallLayout::kInView, "in-view"},
};
}  // namespace

std::span<const EnumName<ScoopActionMode>> enum_names(ScoopActionMode) { return kActionNames; }

const char* to_string(ScoopActionMode m) { return enum_name(m); }

std::span<const EnumName<BallLayout>> enum_names(BallLayout) { return kLayoutNames; }

const char* to_string(BallLayout l) { return enum_name(l); }

BallLayout ball_layout_from_string(const std::string& name) {
  if (const auto l = enum_from_name<BallLayout>(name)) return *l;
  throw std::invalid_argument("unknown ball layout '" + name + "': use " +
                              enum_name_list<BallLayout>());
}

bool ScoopRobot::inside_net_box(const Eigen::Vector3d& p) {
  return p.x() >= 0.0 && p.x() <= 0.30 && std::abs(p.y()) <= 0.13 && p.z() >= -0.26 &&
         p.z() <= -0.12;
}

Eigen::Vector3d ScoopRobot::in_net_frame(const Vec& pose, const Eigen::Vector3d& world) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(pose[5], Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pose[4], Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pose[3], Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return r.transpose() * (world - pose.head<3>());
}

Eigen::Vector3d ScoopRobot::ball_in_net_frame(int b) const {
  const int body = ball_body_[std::size_t(b)];
  const Eigen::Map<const Eigen::Vector3d> ball(data_->xpos + 3 * body);
  const Eigen::Map<const Eigen::Vector3d> torso(data_->xpos + 3 * torso_body_);
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> r(data_->xmat +
                                                                         9 * torso_body_);
  return r.transpose() * (ball - torso);
}

void ScoopRobot::update_scoring(double& reward) {
  for (int b = 0; b < kBalls; ++b) {
    const double z = data_->xpos[3 * ball_body_[std::size_t(b)] + 2];
    const bool held =
        inside_net_box(ball_in_net_frame(b)) && z >= kBallRadius + config_.lift_height_m;
    hold_[std::size_t(b)] = held ? hold_[std::size_t(b)] + 1 : 0;
    if (!scooped_[std::size_t(b)] && hold_[std::size_t(b)] >= config_.hold_steps) {
      scooped_[std::size_t(b)] = true;
      reward += 1.0;
    }
  }
}

std::array<double, kPoseDim> ScoopRobot::servo_lag_s() const {
  // The actuators are "general" with force = gain ctrl + bias1 q + bias2 qdot: kp = gain,
  // kv = -bias2 (resources/models/scoop.xml).
  std::array<double, kPoseDim> lag{};
  for (int i = 0; i < kPoseDim; ++i) {
    const int a = actuator_[std::size_t(i)];
    const double kp = model_->actuator_gainprm[a * mjNGAIN];
    const double kv = -model_->actuator_biasprm[a * mjNBIAS + 2];
    lag[std::size_t(i)] = kp > 0 && kv > 0 ? kv / kp : 0.0;
  }
  return lag;
}

PrivilegedObservation ScoopRobot::privileged() const {
  PrivilegedObservation o;
  o.torso_pose = torso_pose();
  for (int b = 0; b < kBalls; ++b) {
    o.ball_position[std::size_t(b)] =
        Eigen::Map<const Eigen::Vector3d>(data_->xpos + 3 * ball_body_[std::size_t(b)]);
    o.ball_in_net_frame[std::size_t(b)] = ball_in_net_frame(b);
    o.in_net[std::size_t(b)] = inside_net_box(o.ball_in_net_frame[std::size_t(b)]);
    o.scooped[std::size_t(b)] = scooped_[std::size_t(b)];
  }
  return o;
}

int ScoopRobot::score() const { return int(std::count(scooped_.begin(), scooped_.end(), true)); }

void ScoopRobot::set_torso_pose(const Vec& physical) {
  if (physical.size() != kPoseDim) throw std::invalid_argument("scoop: pose needs 6 entries");
  for (int i = 0; i < kPoseDim; ++i) {
    const double v = std::clamp(physical[i], lower_[std::size_t(i)], upper_[std::size_t(i)]);
    data_->qpos[qpos_adr_[std::size_t(i)]] = v;
    data_->qvel[dof_adr_[std::size_t(i)]] = 0;
    target_[i] = setpoint_[i] = v;
    data_->ctrl[actuator_[std::size_t(i)]] = v;
  }
  mj_forward(model_.get(), data_);
  publish_snapshot();
}

void ScoopRobot::place_ball(int ball, const Eigen::Vector3d& position) {
  if (ball < 0 || ball >= kBalls) throw std::invalid_argument("scoop: ball index must be 0..2");
  double* q = data_->qpos + ball_qpos_adr_[std::size_t(ball)];
  q[0] = position.x();
  q[1] = position.y();
  q[2] = position.z();
  q[3] = 1;
  q[4] = q[5] = q[6] = 0;
  for (int k = 0; k < 6; ++k) data_->qvel[ball_dof_adr_[std::size_t(ball)] + k] = 0;
  mj_forward(model_.get(), data_);
  publish_snapshot();
}

void ScoopRobot::copy_state_from(const ScoopRobot& other) {
  if (&other == this) return;
  const mjModel* a = model_.get();
  const mjModel* b = other.model_.get();
  if (a->nq != b->nq || a->nv != b->nv || a->nu != b->nu || a->na != b->na ||
      a->nbody != b->nbody || a->opt.timestep != b->opt.timestep)
    throw std::invalid_argument(
        "scoop: copy_state_from needs a robot of the same model (sizes or timestep differ)");
  mj_copyData(data_, a, other.data_);
  target_ = other.target_;
  setpoint_ = other.setpoint_;
  hold_ = other.hold_;
  scooped_ = other.scooped_;
  step_ = other.step_;
  ticks_ = other.ticks_;
  physics_steps_ = other.physics_steps_;
  publish_snapshot();
}

void ScoopRobot::publish_snapshot() {
  {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    snapshot_.qpos.assign(data_->qpos, data_->qpos + model_->nq);
    snapshot_.time_s = data_->time;
    snapshot_.step = step_;
    ++snapshot_.sequence;
  }
  snapshot_cv_.notify_all();
}

std::int64_t ScoopRobot::snapshot_sequence() const {
  std::lock_guard<std::mutex> lock(snapshot_mutex_);
  return snapshot_.sequence;
}

bool ScoopRobot::wait_snapshot(PhysicsSnapshot& out, std::int64_t newer_than,
                               int timeout_ms) const {
  std::unique_lock<std::mutex> lock(snapshot_mutex_);
  if (!snapshot_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                             [&] { return snapshot_.sequence > newer_than; })) {
    return false;
  }
  out.qpos = snapshot_.qpos;
  out.time_s = snapshot_.time_s;
  out.sequence = snapshot_.sequence;
  out.step = snapshot_.step;
  return true;
}

}  // namespace cubedagger::scoop
