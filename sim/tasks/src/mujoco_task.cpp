#include "cubedagger/sim/mujoco_task.hpp"

#include <cmath>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "cubedagger/sim/tasks.hpp"

namespace cubedagger::sim {
namespace {

/// Thrown by the MuJoCo error handler. MuJoCo's mju_user_error must not return; throwing is
/// acceptable here because (1) libmujoco is built with unwind tables (.eh_frame), so the
/// exception propagates through its C frames; (2) the engine holds no heap resources across a
/// call that could leak: its scratch memory is the mjData stack, which mj_resetData() reclaims;
/// (3) we never step an mjData again after an error until it was reset (MujocoTask::broken_).
struct MujocoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

thread_local std::string t_last_warning;

void throwing_error_handler(const char* message) { throw MujocoError(message); }
void recording_warning_handler(const char* message) { t_last_warning = message; }

const char* warning_fix(int w) {
  switch (w) {
    case mjWARN_CONTACTFULL:
      return "raise <size nconmax> in the model";
    case mjWARN_CNSTRFULL:
      return "raise <size njmax> in the model";
    case mjWARN_INERTIA:
      return "give every body a positive mass and inertia";
    default:
      return "the physics diverged: lower the timestep, add damping, or reset the task";
  }
}

const char* warning_name(int w) {
  switch (w) {
    case mjWARN_INERTIA:
      return "near-singular inertia matrix";
    case mjWARN_CONTACTFULL:
      return "contact buffer full";
    case mjWARN_CNSTRFULL:
      return "constraint buffer full";
    case mjWARN_BADQPOS:
      return "bad number (NaN/Inf/huge) in qpos";
    case mjWARN_BADQVEL:
      return "bad number (NaN/Inf/huge) in qvel";
    case mjWARN_BADQACC:
      return "bad number (NaN/Inf/huge) in qacc";
    case mjWARN_BADCTRL:
      return "bad number in ctrl";
    default:
      return "warning";
  }
}

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = &throwing_error_handler;
    mju_user_warning = &recording_warning_handler;
  });
}

mjModel* load_model_checked(const std::string& path) {
  install_mujoco_handlers();
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw std::runtime_error("MJCF model file '" + path +
                             "' does not exist or is not a file. Fix: pass an existing model "
                             "path, or set CUBEDAGGER_RESOURCE_DIR to the folder that holds "
                             "models/ (now: '" +
                             resource_dir() + "').");
  }
  char error[1024] = "";
  mjModel* m = nullptr;
  try {
    m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  } catch (const MujocoError& e) {
    throw std::runtime_error("MJCF model file '" + path + "' could not be compiled: " + e.what() +
                             ". Fix: correct the model (see the MuJoCo 2.2 XML reference).");
  }
  if (m == nullptr) {
    throw std::runtime_error("MJCF model file '" + path +
                             "' is malformed or cannot be compiled: " + error +
                             ". Fix: correct the XML (see the MuJoCo 2.2 XML reference) or use "
                             "the model shipped in resources/models/.");
  }
  return m;
}

void check_model(const mjModel* m, const ModelSpec& spec, const std::string& path) {
  std::ostringstream problems;
  auto expect = [&](const char* what, int want, int have) {
    if (want != have) problems << "\n  - expected " << what << " = " << want << ", found " << have;
  };
  expect("nq (generalized coordinates)", spec.nq, m->nq);
  expect("nv (degrees of freedom)", spec.nv, m->nv);
  expect("nu (actuators)", spec.nu, m->nu);
  for (const auto& b : spec.bodies) {
    if (mj_name2id(m, mjOBJ_BODY, b.c_str()) < 0) problems << "\n  - missing body '" << b << "'";
  }
  for (const auto& s : spec.sites) {
    if (mj_name2id(m, mjOBJ_SITE, s.c_str()) < 0) problems << "\n  - missing site '" << s << "'";
  }
  for (int i = 0; i < m->nu; ++i) {
    if (!m->actuator_ctrllimited[i] ||
        !(m->actuator_ctrlrange[2 * i] < m->actuator_ctrlrange[2 * i + 1])) {
      problems << "\n  - actuator " << i << " has no ctrlrange (normalised actions need one)";
    }
  }
  const std::string p = problems.str();
  if (!p.empty()) {
    throw std::runtime_error("MJCF model file '" + path + "' does not match task '" + spec.task +
                             "':" + p + "\nFix: use resources/models/" + spec.default_file +
                             " or keep its joints, actuators and names when editing it.");
  }
}

MujocoTask::MujocoTask(ModelSpec spec, const std::string& model_path)
    : spec_(std::move(spec)),
      model_path_(model_path.empty() ? resource_dir() + "/models/" + spec_.default_file
                                     : model_path) {
  model_ = load_model_checked(model_path_);
  try {
    check_model(model_, spec_, model_path_);
    data_ = mj_makeData(model_);
  } catch (const std::exception& e) {
    mj_deleteModel(model_);
    if (dynamic_cast<const MujocoError*>(&e) != nullptr) {
      throw std::runtime_error("task '" + spec_.task + "': MuJoCo could not allocate data for '" +
                               model_path_ + "': " + e.what());
    }
    throw;
  }
  mj_forward(model_, data_);
}

MujocoTask::~MujocoTask() {
  if (data_ != nullptr) mj_deleteData(data_);
  if (model_ != nullptr) mj_deleteModel(model_);
}

int MujocoTask::body_id(const std::string& name) const {
  return mj_name2id(model_, mjOBJ_BODY, name.c_str());
}
int MujocoTask::site_id(const std::string& name) const {
  return mj_name2id(model_, mjOBJ_SITE, name.c_str());
}

void MujocoTask::reset(std::uint64_t seed, VecF& observation) {
  mj_resetData(model_, data_);
  Rng rng(seed);
  initial_state(rng);
  try {
    mj_forward(model_, data_);
  } catch (const MujocoError& e) {
    broken_ = true;
    throw std::runtime_error("task '" + spec_.task + "', reset: MuJoCo error: " + e.what());
  }
  for (int w = 0; w < mjNWARNING; ++w) warning_counts_[w] = data_->warning[w].number;
  step_ = 0;
  broken_ = false;
  observation.resize(spec_.observation_dim);
  observe(observation);
}

void MujocoTask::check_physics(const char* where) {
  static constexpr int kFatal[] = {mjWARN_BADQPOS, mjWARN_BADQVEL,     mjWARN_BADQACC,
                                   mjWARN_BADCTRL, mjWARN_CONTACTFULL, mjWARN_CNSTRFULL};
  for (int w : kFatal) {
    if (data_->warning[w].number != warning_counts_[w]) {
      broken_ = true;
      std::ostringstream msg;
      msg << "task '" << spec_.task << "', step " << step_ << " (" << where << "): MuJoCo reported "
          << warning_name(w) << " at t = " << data_->time << " s"
          << (t_last_warning.empty() ? "" : " (\"" + t_last_warning + "\")")
          << ". Fix: " << warning_fix(w) << "; reset() the task before stepping again.";
      t_last_warning.clear();
      throw std::runtime_error(msg.str());
    }
  }
  for (int i = 0; i < model_->nq; ++i) {
    if (!std::isfinite(data_->qpos[i])) {
      broken_ = true;
      throw std::runtime_error("task '" + spec_.task + "', step " + std::to_string(step_) +
                               ": the state became NaN/Inf. Fix: reset() the task.");
    }
  }
}

Environment::StepResult MujocoTask::step(const Vec& action, VecF& observation) {
  if (action.size() != spec_.nu) {
    throw std::invalid_argument("task '" + spec_.task + "': action has " +
                                std::to_string(action.size()) + " entries, expected " +
                                std::to_string(spec_.nu));
  }
  if (broken_) {
    throw std::runtime_error("task '" + spec_.task +
                             "': stepped after a physics error; call reset() first");
  }
  for (int i = 0; i < spec_.nu; ++i) {
    if (!std::isfinite(action[i])) {
      throw std::runtime_error("task '" + spec_.task + "', step " + std::to_string(step_) +
                               ": action entry " + std::to_string(i) + " is not finite");
    }
    const double a = std::clamp(action[i], -1.0, 1.0);
    const double lo = model_->actuator_ctrlrange[2 * i];
    const double hi = model_->actuator_ctrlrange[2 * i + 1];
    data_->ctrl[i] = lo + 0.5 * (a + 1.0) * (hi - lo);
  }
  try {
    for (int k = 0; k < spec_.frame_skip; ++k) mj_step(model_, data_);
  } catch (const MujocoError& e) {
    broken_ = true;
    throw std::runtime_error(
        "task '" + spec_.task + "', step " + std::to_string(step_) + ": MuJoCo error: " + e.what() +
        ". Fix: check the model (sizes, <size nstack>), then reset() the task.");
  }
  check_physics("mj_step");
  ++step_;
  observation.resize(spec_.observation_dim);
  observe(observation);
  return evaluate(action);
}

void MujocoTask::set_state(const Vec& qpos, const Vec& qvel, VecF& observation) {
  if (qpos.size() != model_->nq || qvel.size() != model_->nv) {
    throw std::invalid_argument("task '" + spec_.task + "': set_state needs qpos of " +
                                std::to_string(model_->nq) + " and qvel of " +
                                std::to_string(model_->nv) + " entries");
  }
  for (int i = 0; i < model_->nq; ++i) data_->qpos[i] = qpos[i];
  for (int i = 0; i < model_->nv; ++i) data_->qvel[i] = qvel[i];
  mj_forward(model_, data_);
  broken_ = false;
  observation.resize(spec_.observation_dim);
  observe(observation);
}

Environment::StepResult MujocoTask::evaluate(const Vec& action) const {
  Vec clipped = action.cwiseMax(-1.0).cwiseMin(1.0);
  StepResult r;
  r.reward = reward(clipped);
  r.terminated = terminated();
  return r;
}

}  // namespace cubedagger::sim
