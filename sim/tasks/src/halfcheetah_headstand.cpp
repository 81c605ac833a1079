// Task "halfcheetah-headstand": the planar cheetah rewarded for moving forward head-down.
// Expert: a linear policy on normalised observations trained by ARS (cubedagger-sim-ars).

#include "cubedagger/sim/linear_policy.hpp"
#include "cubedagger/sim/mujoco_task.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "task_factories.hpp"

namespace cubedagger::sim::detail {
namespace {

ModelSpec cheetah_spec() {
  ModelSpec s;
  s.task = "halfcheetah-headstand";
  s.default_file = "halfcheetah_headstand.xml";
  s.nq = 9;
  s.nv = 9;
  s.nu = 6;
  s.bodies = {"torso", "bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"};
  s.frame_skip = 5;
  s.episode_steps = 500;
  s.observation_dim = 17;
  s.disturbance_scale = 0.5;  // the paper halves it for the cheetah (instability)
  return s;
}

class HalfCheetahHeadstand final : public MujocoTask {
 public:
  explicit HalfCheetahHeadstand(const std::string& path)
      : MujocoTask(cheetah_spec(), path), torso_(body_id("torso")) {}

  /// 1 when the torso points straight down (head first), -1 when straight up.
  double head_down() const { return -data_->xmat[9 * torso_ + 6]; }

 protected:
  void initial_state(Rng& rng) override {
    for (int i = 0; i < model_->nq; ++i) data_->qpos[i] = model_->qpos0[i] + rng.uniform(-0.1, 0.1);
    for (int i = 0; i < model_->nv; ++i) data_->qvel[i] = 0.1 * rng.normal();
  }
  void observe(VecF& obs) const override {
    for (int i = 1; i < model_->nq; ++i) obs[i - 1] = static_cast<float>(data_->qpos[i]);
    for (int i = 0; i < model_->nv; ++i)
      obs[model_->nq - 1 + i] = static_cast<float>(kVelocityUnit * data_->qvel[i]);
  }
  double reward(const Vec& a) const override {
    return kPostureWeight * head_down() + data_->qvel[0] - kControlWeight * a.squaredNorm();
  }
  /// A fall ends the episode: once the cheetah had time to tip onto its head, a torso that no
  /// longer points head-down (less than 30 degrees below the horizontal) has fallen off it.
  /// This makes the headstand unstable in the paper's sense: a mistake is not recovered from.
  bool terminated() const override {
    return data_->time > kSettleS && head_down() < kFallenHeadDown;
  }

 private:
  /// The velocities are observed in units of 10 m/s and 10 rad/s (see the task's row in
  /// docs/tasks.md): in m/s and rad/s the joint rates spread 15 to 70 times as widely as the
  /// angles on the expert's trajectories, and the paper's learner does not normalise its inputs.
  static constexpr double kVelocityUnit = 0.1;
  static constexpr double kSettleS = 2.0;
  static constexpr double kFallenHeadDown = 0.5;
  static constexpr double kPostureWeight = 3.0;
  static constexpr double kControlWeight = 0.1;
  int torso_;
};

}  // namespace

std::unique_ptr<Environment> make_halfcheetah_headstand(const std::string& model_path) {
  return std::make_unique<HalfCheetahHeadstand>(model_path);
}

std::unique_ptr<Expert> make_halfcheetah_headstand_expert() {
  return std::make_unique<LinearExpert>(
      "halfcheetah-headstand linear (ARS)",
      LinearPolicy::load(resource_dir() + "/experts/halfcheetah-headstand.txt"));
}

}  // namespace cubedagger::sim::detail
