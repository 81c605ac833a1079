#include "cubedagger/sim/tasks.hpp"

#include <stdexcept>

#include "task_factories.hpp"

namespace cubedagger::sim {
namespace {
std::string known_tasks() {
  std::string s;
  for (const auto& n : task_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}
}  // namespace

std::vector<std::string> task_names() {
  return {"pendulum", "pusher", "halfcheetah-headstand", "hexaant"};
}

std::unique_ptr<Environment> make_task(const std::string& name, const std::string& model_path) {
  install_mujoco_handlers();
  if (name == "pendulum") return detail::make_pendulum(model_path);
  if (name == "pusher") return detail::make_pusher(model_path);
  if (name == "hexaant") return detail::make_hexaant(model_path);
  if (name == "halfcheetah-headstand") return detail::make_halfcheetah_headstand(model_path);
  throw std::invalid_argument("unknown simulation task '" + name +
                              "'; known tasks: " + known_tasks());
}

std::unique_ptr<Expert> make_expert(const std::string& task) {
  install_mujoco_handlers();
  if (task == "pendulum") return detail::make_pendulum_expert();
  if (task == "pusher") return detail::make_pusher_expert();
  if (task == "hexaant") return detail::make_hexaant_expert();
  if (task == "halfcheetah-headstand") return detail::make_halfcheetah_headstand_expert();
  throw std::invalid_argument("no simulated expert for unknown task '" + task +
                              "'; known tasks: " + known_tasks());
}

}  // namespace cubedagger::sim
