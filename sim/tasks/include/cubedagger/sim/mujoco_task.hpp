#pragma once
// The common part of every simulated task: loading and checking its MJCF model, mapping
// normalised actions to actuator controls, stepping the physics with a frame skip, and turning
// MuJoCo errors and numerical instabilities into exceptions that name the task and the step.

#include <mujoco/mujoco.h>

#include <cstdint>
#include <string>
#include <vector>

#include "cubedagger/environment.hpp"
#include "cubedagger/random.hpp"

namespace cubedagger::sim {

/// What a task expects of its model; checked when the model is loaded.
struct ModelSpec {
  std::string task;                 ///< task name, e.g. "pendulum"
  std::string default_file;         ///< file name under <resource_dir>/models/
  int nq = 0;                       ///< generalized coordinates
  int nv = 0;                       ///< degrees of freedom
  int nu = 0;                       ///< actuators (= action dimension)
  std::vector<std::string> bodies;  ///< bodies the task reads by name
  std::vector<std::string> sites;   ///< sites the task reads by name
  int frame_skip = 5;               ///< physics steps per control step
  int episode_steps = 200;          ///< steps of one episode
  int observation_dim = 0;          ///< entries of the observation
  double disturbance_scale = 1.0;   ///< see Environment::disturbance_scale()
};

/// Load an MJCF file, throwing std::runtime_error naming the file, the problem and the fix when
/// it is missing or malformed. The caller owns the result (mj_deleteModel).
mjModel* load_model_checked(const std::string& path);

/// Throw std::runtime_error when `m` does not have the sizes and names of `spec`.
void check_model(const mjModel* m, const ModelSpec& spec, const std::string& path);

/// A MuJoCo task. Subclasses draw the initial state, write the observation and compute the
/// reward from the current state (rewards are functions of the state after the step and the
/// action, so tests can evaluate them on crafted states).
class MujocoTask : public Environment {
 public:
  MujocoTask(ModelSpec spec, const std::string& model_path);
  ~MujocoTask() override;
  MujocoTask(const MujocoTask&) = delete;
  MujocoTask& operator=(const MujocoTask&) = delete;

  std::string name() const override { return spec_.task; }
  int observation_dim() const override { return spec_.observation_dim; }
  int action_dim() const override { return spec_.nu; }
  double control_period_s() const override { return model_->opt.timestep * spec_.frame_skip; }
  int episode_steps() const override { return spec_.episode_steps; }
  double disturbance_scale() const override { return spec_.disturbance_scale; }

  void reset(std::uint64_t seed, VecF& observation) final;
  /// Actions outside [-1, 1] are clipped; a wrong size gives std::invalid_argument and a NaN
  /// action std::runtime_error. After a physics error the task must be reset before stepping.
  StepResult step(const Vec& action, VecF& observation) final;

  /// Set qpos and qvel (sizes nq and nv), recompute the derived quantities and write the
  /// observation. For tests and for replaying recorded states.
  void set_state(const Vec& qpos, const Vec& qvel, VecF& observation);
  /// The reward and termination of the current state for `action` (what step() returns).
  StepResult evaluate(const Vec& action) const;

  /// Read-only physics for rendering and inspection (owned by this task).
  const mjModel* model() const { return model_; }
  const mjData* data() const { return data_; }
  const std::string& model_path() const { return model_path_; }
  /// Steps since the last reset.
  std::int64_t step_index() const { return step_; }
  /// Physics time since the last reset, s.
  double time_s() const { return data_->time; }

 protected:
  /// Draw the initial qpos/qvel into data_ (data_ was just reset to the model's defaults).
  virtual void initial_state(Rng& rng) = 0;
  /// Write observation_dim() entries.
  virtual void observe(VecF& observation) const = 0;
  virtual double reward(const Vec& action) const = 0;
  virtual bool terminated() const { return false; }

  int body_id(const std::string& name) const;
  int site_id(const std::string& name) const;

  ModelSpec spec_;
  std::string model_path_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;

 private:
  void check_physics(const char* where);
  std::int64_t step_ = 0;
  bool broken_ = false;
  int warning_counts_[mjNWARNING]{};
};

}  // namespace cubedagger::sim
