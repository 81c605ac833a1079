#pragma once
// Factories of the individual tasks and experts (internal to the sim library).

#include <memory>
#include <string>

#include "cubedagger/environment.hpp"

namespace cubedagger::sim::detail {

std::unique_ptr<Environment> make_pendulum(const std::string& model_path);
std::unique_ptr<Expert> make_pendulum_expert();
std::unique_ptr<Environment> make_pusher(const std::string& model_path);
std::unique_ptr<Expert> make_pusher_expert();
std::unique_ptr<Environment> make_hexaant(const std::string& model_path);
std::unique_ptr<Expert> make_hexaant_expert();
std::unique_ptr<Environment> make_halfcheetah_headstand(const std::string& model_path);
std::unique_ptr<Expert> make_halfcheetah_headstand_expert();

}  // namespace cubedagger::sim::detail
