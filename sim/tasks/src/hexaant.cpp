// Task "hexaant": a six-legged ant walking forward. Expert: an alternating-tripod gait, a
// function of the gait clock phase in the observation, with heading feedback from the
// observed torso orientation (stride lengths differ left/right to turn back to +x).

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cubedagger/sim/mujoco_task.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "task_factories.hpp"

namespace cubedagger::sim::detail {
namespace {

constexpr int kLegs = 6;
constexpr double kGaitPeriodS = 0.8;  // s, one stride of the gait clock
constexpr int kJointOffset = 7;       // qpos index of the first leg joint (after the free joint)
constexpr int kObsJoints = 13;        // observation index of the first joint angle
constexpr int kObsPhase = 31;         // observation index of sin(phase), then cos(phase)
const char* const kLegNames[kLegs] = {"lf", "lm", "lb", "rf", "rm", "rb"};

ModelSpec hexaant_spec() {
  ModelSpec s;
  s.task = "hexaant";
  s.default_file = "hexaant.xml";
  s.nq = 7 + 18;
  s.nv = 6 + 18;
  s.nu = 18;
  s.bodies = {"torso"};
  for (const char* leg : kLegNames) s.bodies.push_back(std::string(leg) + "_shin");
  s.frame_skip = 5;
  s.episode_steps = 500;
  s.observation_dim = 33;
  return s;
}

class HexaAnt final : public MujocoTask {
 public:
  explicit HexaAnt(const std::string& path)
      : MujocoTask(hexaant_spec(), path), torso_(body_id("torso")) {}

 protected:
  void initial_state(Rng& rng) override {
    for (int i = 0; i < model_->nq; ++i) {
      const double noise = i < 3 ? 0.0 : (i < 7 ? 0.02 : 0.05);
      data_->qpos[i] = model_->qpos0[i] + rng.uniform(-noise, noise);
    }
    // Renormalise the quaternion after the noise.
    mju_normalize4(data_->qpos + 3);
    for (int i = 0; i < model_->nv; ++i) data_->qvel[i] = 0.05 * rng.normal();
  }
  void observe(VecF& obs) const override {
    obs[0] = static_cast<float>(data_->qpos[2]);
    for (int k = 0; k < 4; ++k) obs[1 + k] = static_cast<float>(data_->qpos[3 + k]);
    for (int k = 0; k < 6; ++k) obs[5 + k] = static_cast<float>(data_->qvel[k]);
    // obs[11], obs[12]: torso z-axis vertical component and heading error (redundant with the
    // quaternion, but they spare a learner the quaternion algebra).
    obs[11] = static_cast<float>(upright());
    obs[12] = static_cast<float>(heading_rad());
    for (int j = 0; j < 18; ++j)
      obs[kObsJoints + j] = static_cast<float>(data_->qpos[kJointOffset + j]);
    const double phase = 2.0 * std::numbers::pi * data_->time / kGaitPeriodS;
    obs[kObsPhase] = static_cast<float>(std::sin(phase));
    obs[kObsPhase + 1] = static_cast<float>(std::cos(phase));
  }
  double reward(const Vec& a) const override {
    const double healthy = terminated() ? 0.0 : kHealthyReward;
    return data_->qvel[0] + healthy - kControlWeight * a.squaredNorm();
  }
  bool terminated() const override { return data_->qpos[2] < kMinHeightM || upright() < 0.2; }

 private:
  /// z component of the torso's z axis (1 upright, -1 upside down).
  double upright() const { return data_->xmat[9 * torso_ + 8]; }
  /// Yaw of the torso's x axis from +x, rad.
  double heading_rad() const {
    return std::atan2(data_->xmat[9 * torso_ + 3], data_->xmat[9 * torso_ + 0]);
  }
  // 0.05 per step (1.25 over a whole episode of standing): small enough that standing still
  // (the zero action) earns a small part of the expert's score, which comes from walking.
  static constexpr double kHealthyReward = 0.05;
  static constexpr double kControlWeight = 0.05;
  static constexpr double kMinHeightM = 0.12;
  int torso_;
};

/// Alternating tripod: legs lf, rm, lb swing while rf, lm, rb push, then the other way round.
/// Joint targets come from the observed phase; the heading error shortens the strides on one
/// side to steer back to +x. Actions are normalised joint targets.
class HexaAntExpert final : public Expert {
 public:
  HexaAntExpert() {
    mjModel* m = load_model_checked(resource_dir() + "/models/hexaant.xml");
    try {
      check_model(m, hexaant_spec(), resource_dir() + "/models/hexaant.xml");
    } catch (...) {
      mj_deleteModel(m);
      throw;
    }
    for (int i = 0; i < 18; ++i) {
      lo_[i] = m->actuator_ctrlrange[2 * i];
      hi_[i] = m->actuator_ctrlrange[2 * i + 1];
    }
    mj_deleteModel(m);
  }
  std::string name() const override { return "hexaant tripod gait"; }
  void act(const VecF& obs, Vec& action) override {
    if (obs.size() != 33)
      throw std::invalid_argument("hexaant expert: observation must have 33 entries");
    const double phase = std::atan2(obs[kObsPhase], obs[kObsPhase + 1]);
    const double heading = obs[12];
    const double turn = std::clamp(kHeadingGain * heading, -0.5, 0.5);
    action.resize(18);
    for (int leg = 0; leg < kLegs; ++leg) {
      const bool left = leg < 3;
      const bool group_a = leg == 0 || leg == 2 || leg == 4;  // lf, lb, rm
      const double psi = phase + (group_a ? 0.0 : std::numbers::pi);
      const double lift = std::max(0.0, std::sin(psi));  // swing half of the cycle
      const double fore = -std::cos(psi);  // -1 back .. +1 front, forward while lifted
      // Heading > 0 (turned left): lengthen left strides, shorten right ones.
      const double stride = kStrideRad * (1.0 + (left ? turn : -turn));
      const double side = left ? 1.0 : -1.0;
      const double yaw = -side * stride * fore;
      const double pitch = kStancePitch - kLiftPitch * lift;
      const double knee = kStanceKnee + kLiftKnee * lift;
      const double target[3] = {yaw, pitch, knee};
      for (int k = 0; k < 3; ++k) {
        const int i = 3 * leg + k;
        action[i] = std::clamp(2.0 * (target[k] - lo_[i]) / (hi_[i] - lo_[i]) - 1.0, -1.0, 1.0);
      }
    }
  }

 private:
  static constexpr double kStrideRad = 0.35;    // hip yaw amplitude
  static constexpr double kStancePitch = 0.25;  // rad, thigh slightly down in stance
  static constexpr double kLiftPitch = 0.75;    // rad, thigh raise in swing
  static constexpr double kStanceKnee = -0.2;   // rad
  static constexpr double kLiftKnee = 0.75;     // rad, knee fold in swing
  static constexpr double kHeadingGain = 1.0;   // 1/rad
  double lo_[18]{}, hi_[18]{};
};

}  // namespace

std::unique_ptr<Environment> make_hexaant(const std::string& model_path) {
  return std::make_unique<HexaAnt>(model_path);
}
std::unique_ptr<Expert> make_hexaant_expert() { return std::make_unique<HexaAntExpert>(); }

}  // namespace cubedagger::sim::detail
