#pragma once
// The simulated tasks (MuJoCo 2.2) and their simulated experts, by name.

#include <memory>
#include <string>
#include <vector>

#include "cubedagger/environment.hpp"

namespace cubedagger::sim {

/// Names of the simulation tasks: "pendulum" (small and fast, for tests), "pusher",
/// "halfcheetah-headstand", "hexaant".
std::vector<std::string> task_names();

/// The directory holding resources/ (MJCF models, expert weights): $CUBEDAGGER_RESOURCE_DIR if set,
/// else the installed share/cubedagger-studio, else the source tree's resources/.
std::string resource_dir();

/// The installed resource directory that belongs to an executable at `executable_path`
/// (<prefix>/bin/x -> <prefix>/share/cubedagger-studio), or "" when it has no models/ folder.
/// resource_dir() applies it to /proc/self/exe.
std::string installed_resource_dir(const std::string& executable_path);

/// A new instance of a task. Throws std::invalid_argument naming the known tasks when `name` is
/// unknown, and std::runtime_error with the file and the reason when its MJCF model is missing,
/// malformed or does not match the task's expected sizes. `model_path` overrides the task's
/// default model file (for tests and for users editing a model).
std::unique_ptr<Environment> make_task(const std::string& name, const std::string& model_path = "");

/// The simulated expert of a task (deterministic function of the observation). Throws
/// std::invalid_argument for an unknown task and std::runtime_error when a resource the expert
/// needs (its kinematic model or weight file) is missing or malformed.
std::unique_ptr<Expert> make_expert(const std::string& task);

/// Install MuJoCo error and warning handlers that throw and record instead of exiting the
/// process. make_task() calls it; a program that uses MuJoCo directly (rendering) may call it
/// first. Idempotent and thread-safe.
void install_mujoco_handlers();

}  // namespace cubedagger::sim
