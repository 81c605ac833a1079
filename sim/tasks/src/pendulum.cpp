// Task "pendulum": torque-limited swing-up; expert: energy pumping then a PD (LQR-like) catch.

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cubedagger/sim/mujoco_task.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "task_factories.hpp"

namespace cubedagger::sim::detail {
namespace {

double wrap_angle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

ModelSpec pendulum_spec() {
  ModelSpec s;
  s.task = "pendulum";
  s.default_file = "pendulum.xml";
  s.nq = 1;
  s.nv = 1;
  s.nu = 1;
  s.bodies = {"pole"};
  s.frame_skip = 5;
  s.episode_steps = 200;
  s.observation_dim = 3;
  return s;
}

class Pendulum final : public MujocoTask {
 public:
  explicit Pendulum(const std::string& path) : MujocoTask(pendulum_spec(), path) {}

 protected:
  void initial_state(Rng& rng) override {
    data_->qpos[0] = std::numbers::pi + rng.uniform(-0.3, 0.3);
    data_->qvel[0] = rng.uniform(-0.3, 0.3);
  }
  void observe(VecF& obs) const override {
    obs[0] = static_cast<float>(std::cos(data_->qpos[0]));
    obs[1] = static_cast<float>(std::sin(data_->qpos[0]));
    obs[2] = static_cast<float>(data_->qvel[0]);
  }
  double reward(const Vec& a) const override {
    const double th = wrap_angle(data_->qpos[0]);
    const double w = data_->qvel[0];
    return -(th * th + 0.1 * w * w + 0.01 * a[0] * a[0]);
  }
};

/// Energy-based swing-up (Astrom & Furuta 2000) with a PD catch near the top. Its constants
/// (inertia about the hinge, m g l_c, torque limit) are read from the task's model once.
class PendulumExpert final : public Expert {
 public:
  PendulumExpert() {
    mjModel* m = load_model_checked(resource_dir_model());
    mjData* d = mj_makeData(m);
    mj_forward(m, d);
    inertia_ = d->qM[0];  // 1 x 1 joint-space inertia, kg m^2
    const int b = mj_name2id(m, mjOBJ_BODY, "pole");
    mgl_ = m->body_mass[b] * std::hypot(m->body_ipos[3 * b], m->body_ipos[3 * b + 2]) *
           -m->opt.gravity[2];
    torque_max_ = m->actuator_ctrlrange[1] * m->actuator_gear[0];
    mj_deleteData(d);
    mj_deleteModel(m);
    // Closed-loop natural frequency 6 rad/s, damping ratio 0.9 around the upright state.
    const double wn = 6.0;
    kp_ = mgl_ + inertia_ * wn * wn;
    kd_ = 2.0 * 0.9 * inertia_ * wn;
  }
  std::string name() const override { return "pendulum energy swing-up + PD"; }
  void act(const VecF& obs, Vec& action) override {
    const double c = obs[0], s = obs[1], w = obs[2];
    const double th = std::atan2(s, c);                               // 0 = upright
    const double energy = 0.5 * inertia_ * w * w + mgl_ * (c - 1.0);  // 0 at upright rest, J
    double u;
    if (c > std::cos(0.7) && std::abs(energy) < 0.4 * mgl_) {
      u = -(kp_ * th + kd_ * w);
    } else {
      // Pump energy towards E = 0: power u w has the sign of -E.
      const double gain = 10.0 / mgl_;
      const double dir = std::abs(w) < 1e-3 ? 1.0 : (w > 0 ? 1.0 : -1.0);
      u = torque_max_ * std::clamp(-gain * energy, -1.0, 1.0) * dir;
    }
    action.resize(1);
    action[0] = std::clamp(u / torque_max_, -1.0, 1.0);
  }

 private:
  static std::string resource_dir_model();
  double inertia_ = 0, mgl_ = 0, torque_max_ = 1, kp_ = 0, kd_ = 0;
};

std::string PendulumExpert::resource_dir_model() { return resource_dir() + "/models/pendulum.xml"; }

}  // namespace

std::unique_ptr<Environment> make_pendulum(const std::string& model_path) {
  return std::make_unique<Pendulum>(model_path);
}
std::unique_ptr<Expert> make_pendulum_expert() { return std::make_unique<PendulumExpert>(); }

}  // namespace cubedagger::sim::detail
