// Task "pusher": a 7-DoF arm pushes a cylinder to a goal. Expert: a scripted fingertip path
// (lift, move behind the object on the goal line, lower, push) tracked by resolved-rate control
// whose reach torques are a function of the observed positions alone, not of the joint rates.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "cubedagger/sim/mujoco_task.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "task_factories.hpp"

namespace cubedagger::sim::detail {
namespace {

constexpr int kArmDof = 7;
/// Start and nominal posture of the arm (rad): elbow bent, fingertip above the table.
constexpr double kNominalPose[kArmDof] = {0.0, -0.6, 0.0, -1.2, 0.0, 0.3, 0.0};
/// Null-space pull per joint towards kNominalPose (1/s): the roll joints are held, the pan,
/// lift, elbow and wrist flex stay free for reaching down to the table.
constexpr double kPostureGain[kArmDof] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0};
/// Joints the pusher expert moves to place the fingertip: pan, lift, elbow, wrist flex.
constexpr int kReachDof = 4;
constexpr int kReachJoints[kReachDof] = {0, 1, 3, 5};

ModelSpec pusher_spec() {
  ModelSpec s;
  s.task = "pusher";
  s.default_file = "pusher.xml";
  s.nq = 9;
  s.nv = 9;
  s.nu = 7;
  s.bodies = {"tips_arm", "object", "goal"};
  s.sites = {"fingertip"};
  s.frame_skip = 5;
  s.episode_steps = 200;
  s.observation_dim = 23;
  return s;
}

class Pusher final : public MujocoTask {
 public:
  explicit Pusher(const std::string& path)
      : MujocoTask(pusher_spec(), path),
        tip_(site_id("fingertip")),
        object_(body_id("object")),
        goal_(body_id("goal")) {
    if (model_->body_mocapid[goal_] < 0) {
      throw std::runtime_error("MJCF model file '" + model_path_ +
                               "': body 'goal' must be a mocap body. Fix: add mocap=\"true\".");
    }
  }

 protected:
  void initial_state(Rng& rng) override {
    for (int i = 0; i < kArmDof; ++i) {
      data_->qpos[i] = kNominalPose[i] + rng.uniform(-0.05, 0.05);
      data_->qvel[i] = rng.uniform(-0.005, 0.005);
    }
    double x, y;
    do {
      x = rng.uniform(-0.3, 0.0);
      y = rng.uniform(-0.2, 0.2);
    } while (std::hypot(x, y) < 0.17);
    data_->qpos[7] = x;
    data_->qpos[8] = y;
  }
  void observe(VecF& obs) const override {
    for (int i = 0; i < kArmDof; ++i) {
      obs[i] = static_cast<float>(data_->qpos[i]);
      obs[kArmDof + i] = static_cast<float>(data_->qvel[i]);
    }
    for (int k = 0; k < 3; ++k) {
      obs[14 + k] = static_cast<float>(data_->site_xpos[3 * tip_ + k]);
      obs[17 + k] = static_cast<float>(data_->xpos[3 * object_ + k]);
      obs[20 + k] = static_cast<float>(data_->xpos[3 * goal_ + k]);
    }
  }
  double reward(const Vec& a) const override {
    double d_goal = 0, d_tip = 0;
    for (int k = 0; k < 3; ++k) {
      d_goal += std::pow(data_->xpos[3 * object_ + k] - data_->xpos[3 * goal_ + k], 2);
      d_tip += std::pow(data_->site_xpos[3 * tip_ + k] - data_->xpos[3 * object_ + k], 2);
    }
    return -std::sqrt(d_goal) - 0.5 * std::sqrt(d_tip) - 0.1 * a.squaredNorm();
  }

 private:
  int tip_, object_, goal_;
};

/// Scripted pushing. Every quantity comes from the observation; the arm's kinematics (for the
/// fingertip Jacobian) come from the task's model evaluated at the observed joint angles.
class PusherExpert final : public Expert {
 public:
  PusherExpert() : model_(load_model_checked(resource_dir() + "/models/pusher.xml")) {
    check_model(model_, pusher_spec(), resource_dir() + "/models/pusher.xml");
    data_ = mj_makeData(model_);
    tip_ = mj_name2id(model_, mjOBJ_SITE, "fingertip");
    torque_max_ = model_->actuator_ctrlrange[1];
  }
  ~PusherExpert() override {
    mj_deleteData(data_);
    mj_deleteModel(model_);
  }
  PusherExpert(const PusherExpert&) = delete;
  PusherExpert& operator=(const PusherExpert&) = delete;

  std::string name() const override { return "pusher scripted path, resolved-rate from positions"; }

  void act(const VecF& obs, Vec& action) override {
    if (obs.size() != 23)
      throw std::invalid_argument("pusher expert: observation must have 23 entries");
    for (int i = 0; i < kArmDof; ++i) {
      data_->qpos[i] = obs[i];
      data_->qvel[i] = obs[kArmDof + i];
    }
    mj_kinematics(model_, data_);
    mj_comPos(model_, data_);
    mjtNum jacp[3 * 9];
    mj_jacSite(model_, data_, jacp, nullptr, tip_);

    const Eigen::Vector3d tip(obs[14], obs[15], obs[16]);
    const Eigen::Vector3d obj(obs[17], obs[18], obs[19]);
    const Eigen::Vector3d goal(obs[20], obs[21], obs[22]);
    const Eigen::Vector3d target = waypoint(tip, obj, goal);

    // The pan, lift, elbow and wrist-flex joints place the fingertip (one redundant DoF); the
    // three roll joints are held at zero by a PD law.
    Eigen::Matrix<double, 3, kReachDof> J;
    Eigen::Matrix<double, kReachDof, 1> q, q_nom, gain;
    for (int c = 0; c < kReachDof; ++c) {
      const int j = kReachJoints[c];
      for (int r = 0; r < 3; ++r) J(r, c) = jacp[r * model_->nv + j];
      q[c] = obs[j];
      q_nom[c] = kNominalPose[j];
      gain[c] = kPostureGain[j];
    }
    // Resolved-rate control: a fingertip velocity towards the waypoint, mapped to joint rates by
    // damped least squares, plus a null-space pull towards the nominal posture. The torques are
    // those that hold the joints at these rates against the model's joint damping: a function
    // of the positions alone, with no feedback on the observed joint rates. Along the expert's
    // own path the observed rates follow the desired ones, so the data cannot tell a learner
    // how a rate feedback answers rates off that path; one that got it wrong left the path
    // (docs/tasks.md, "Why BC fails or succeeds").
    Eigen::Vector3d err = target - tip;
    if (err.norm() > kMaxStep) err *= kMaxStep / err.norm();
    const Eigen::Vector3d v_des = kKp * err;
    const Eigen::Matrix3d jjt =
        J * J.transpose() + kDlsDamping * kDlsDamping * Eigen::Matrix3d::Identity();
    const Eigen::Matrix<double, kReachDof, 3> j_pinv = J.transpose() * jjt.inverse();
    const Eigen::Matrix<double, kReachDof, kReachDof> null =
        Eigen::Matrix<double, kReachDof, kReachDof>::Identity() - j_pinv * J;
    const Eigen::Matrix<double, kReachDof, 1> qd_des =
        j_pinv * v_des + null * gain.cwiseProduct(q_nom - q);
    const Eigen::Matrix<double, kReachDof, 1> tau_reach = kJointDamping * qd_des;
    Eigen::Matrix<double, kArmDof, 1> tau;
    for (int i = 0; i < kArmDof; ++i) tau[i] = -kRollKp * obs[i] - kRollKd * obs[kArmDof + i];
    for (int c = 0; c < kReachDof; ++c) tau[kReachJoints[c]] = tau_reach[c];
    action.resize(kArmDof);
    for (int i = 0; i < kArmDof; ++i) action[i] = std::clamp(tau[i] / torque_max_, -1.0, 1.0);
  }

 private:
  /// Where the fingertip should go next (world frame, m).
  static Eigen::Vector3d waypoint(const Eigen::Vector3d& tip, const Eigen::Vector3d& obj,
                                  const Eigen::Vector3d& goal) {
    Eigen::Vector2d u = (goal - obj).head<2>();
    const double dist_goal = u.norm();
    u = dist_goal > 1e-6 ? Eigen::Vector2d(u / dist_goal) : Eigen::Vector2d(1, 0);
    const Eigen::Vector2d d = (tip - obj).head<2>();
    const double along = d.dot(u);
    const Eigen::Vector2d lateral = d - along * u;
    const double z_push = obj.z();
    const double z_high = obj.z() + kLift;
    const Eigen::Vector2d behind = obj.head<2>() - kContact * u;

    const bool aligned = along < -0.6 * kContact && lateral.norm() < kAlignTolerance;
    const bool low = tip.z() < z_push + 0.5 * kLift;
    if (aligned && low) {
      if (dist_goal < kGoalTolerance) {
        // Done: rest the fingertip against the object where it is.
        const Eigen::Vector2d out = d.norm() > 1e-6 ? Eigen::Vector2d(d / d.norm()) : -u;
        const Eigen::Vector2d p = obj.head<2>() + kContact * out;
        return {p.x(), p.y(), z_push};
      }
      // Push along the goal line at a speed that falls as the object nears the goal, while
      // correcting the fingertip's lateral offset from that line.
      const double speed = std::min(kPushSpeed, kPushSlowdown * dist_goal);  // m/s
      const Eigen::Vector2d p = tip.head<2>() + (speed / kKp) * u - kLateralGain * lateral;
      return {p.x(), p.y(), z_push};
    }
    const double dist_behind = (tip.head<2>() - behind).norm();
    if (dist_behind < kDescendRadius) return {behind.x(), behind.y(), z_push};
    // Away from the pushing pose: rise first, then travel above the object.
    if (tip.z() < z_high - 0.03) return {tip.x(), tip.y(), z_high};
    return {behind.x(), behind.y(), z_high};
  }

  // 1/s, fingertip velocity per position error. Without rate feedback the joints reach their
  // rates with the lag of their inertia against the damping; 6 /s, the gain used with rate
  // feedback, then overshoots (worst of 42 episodes -75.3 against -51.6).
  static constexpr double kKp = 3.0;
  static constexpr double kJointDamping = 1.0;     // N m s/rad, the model's joint damping
  static constexpr double kRollKp = 2.0;           // N m/rad, roll joints held at zero
  static constexpr double kRollKd = 0.2;           // N m s/rad
  static constexpr double kDlsDamping = 0.05;      // m, damped least squares
  static constexpr double kMaxStep = 0.15;         // m, largest position error fed back
  static constexpr double kLift = 0.12;            // m above the object centre while travelling
  static constexpr double kContact = 0.09;         // m, object radius + fingertip radius + margin
  static constexpr double kAlignTolerance = 0.03;  // m
  static constexpr double kDescendRadius = 0.05;   // m
  static constexpr double kPushSpeed = 0.25;       // m/s, largest pushing speed
  static constexpr double kPushSlowdown = 2.0;     // 1/s, pushing speed per metre to the goal
  static constexpr double kLateralGain = 0.5;
  static constexpr double kGoalTolerance = 0.02;  // m

  mjModel* model_;
  mjData* data_ = nullptr;
  int tip_ = -1;
  double torque_max_ = 2;
};

}  // namespace

std::unique_ptr<Environment> make_pusher(const std::string& model_path) {
  return std::make_unique<Pusher>(model_path);
}
std::unique_ptr<Expert> make_pusher_expert() { return std::make_unique<PusherExpert>(); }

}  // namespace cubedagger::sim::detail
