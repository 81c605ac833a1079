// cubedagger-spacemouse-monitor [--config FILE] [--seconds S]: prints the SpaceMouse state ten
// times a second, to check the device, the daemon and an axis configuration without the GUI.
// Without --config it reads the application's own settings (default_spacemouse_config_path()).

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "cubedagger/devices/spacemouse.hpp"
#include "cubedagger/options/options.hpp"

using namespace cubedagger::devices;

int main(int argc, char** argv) {
  cubedagger::options::ArgParser p(
      "cubedagger-spacemouse-monitor",
      "Prints the SpaceMouse state ten times a second, to check the device, the daemon and an\n"
      "axis configuration without the GUI.");
  p.option("config", "FILE", "axis configuration (default: the application's own settings)")
      .option("seconds", "S", "stop after S seconds (0: until interrupted)", "0");
  return cubedagger::options::run_main(p, argc, argv, [&] {
    std::string config_path = p.get("config");
    const double seconds = p.get_double("seconds", 0, 1e9);  // 0 = until interrupted
    if (config_path.empty()) config_path = default_spacemouse_config_path();
    std::printf("configuration: %s\n", config_path.empty() ? "(defaults)" : config_path.c_str());
    std::string error;
    const SpaceMouseConfig config = load_spacemouse_config_or_defaults(config_path, &error);
    if (!error.empty()) std::fprintf(stderr, "%s\n", error.c_str());
    SpaceMouse mouse(config);
    mouse.start();
    const auto t0 = std::chrono::steady_clock::now();
    std::string last_message;
    while (seconds <= 0 ||
           std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(seconds)) {
      const InputState s = mouse.latest();
      const DeviceStatus st = mouse.status();
      if (st.message != last_message) {
        std::printf("[%s] %s\n", to_string(st.health), st.message.c_str());
        last_message = st.message;
      }
      std::printf(
          "axes % .3f % .3f % .3f % .3f % .3f % .3f  buttons 0x%02x  deadman %s  events %lld\r",
          s.axes[0], s.axes[1], s.axes[2], s.axes[3], s.axes[4], s.axes[5], s.buttons,
          s.deadman_ok ? "ok" : "released", static_cast<long long>(s.events));
      std::fflush(stdout);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    std::printf("\n");
    return 0;
  });
}
