// The robot programs' loop (robot_loop.hpp).

#include "cubedagger/devices/robot_loop.hpp"

#include <algorithm>
#include <stdexcept>

namespace cubedagger::devices::link {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

RobotLoop::RobotLoop(RobotSide& side, double rate_hz)
    : side_(side), period_ns_(std::int64_t(1e9 / rate_hz)) {
  if (!(rate_hz > 0) || period_ns_ <= 0)
    throw std::invalid_argument("RobotLoop: the control rate must be positive");
}

void RobotLoop::pump(int timeout_ms) {
  const RobotState state = side_.pump(timeout_ms);
  if (after_pump) after_pump(state, side_.now_ns());
}

void RobotLoop::run(double duration_s, const volatile std::sig_atomic_t& stop) {
  const std::int64_t t0 = side_.now_ns();
  std::int64_t next = t0;  // when the next control step is due
  while (!stop) {
    const std::int64_t now = side_.now_ns();
    if (duration_s > 0 && double(now - t0) * 1e-9 >= duration_s) break;
    if (now < next) {
      // Datagrams as they come; the rule at least every 2 ms, and once more at the step.
      pump(int(std::min<std::int64_t>(2, (next - now) / 1'000'000 + 1)));
      continue;
    }
    pump(0);
    next += period_ns_;
    const std::int64_t t = side_.now_ns();
    if (next < t) next = t + period_ns_;  // overrun: no burst
    ++steps_;
    if (control_step) control_step(t);
  }
}

const volatile std::sig_atomic_t& stop_on_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return g_stop;
}

}  // namespace cubedagger::devices::link
