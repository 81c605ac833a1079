#include <cstdlib>
#include <filesystem>
#include <string>

#include "cubedagger/sim/tasks.hpp"

namespace cubedagger::sim {

std::string installed_resource_dir(const std::string& executable_path) {
  namespace fs = std::filesystem;
  const fs::path share =
      fs::path(executable_path).parent_path().parent_path() / CUBEDAGGER_INSTALL_RESOURCE_DIR;
  std::error_code ec;
  return fs::is_directory(share / "models", ec) ? share.string() : std::string();
}

std::string resource_dir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("CUBEDAGGER_RESOURCE_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  // Installed layout: <prefix>/bin/<exe> and <prefix>/share/cubedagger-studio/models.
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    if (std::string installed = installed_resource_dir(exe.string()); !installed.empty()) {
      return installed;
    }
  }
  return CUBEDAGGER_SOURCE_RESOURCE_DIR;
}

}  // namespace cubedagger::sim
