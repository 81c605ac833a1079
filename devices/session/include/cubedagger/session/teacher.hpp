#pragma once
// Who teaches: the source of the expert action a at each control tick. Either a simulated expert
// (a function of the environment's observation) or a six-axis input device operated by a person
// (SpaceMouse, keyboard/mouse fallback, simulated human), whose axes map onto action dimensions.

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cubedagger/devices/input.hpp"
#include "cubedagger/devices/status.hpp"
#include "cubedagger/environment.hpp"

namespace cubedagger::session {

class Teacher {
 public:
  virtual ~Teacher() = default;
  virtual std::string name() const = 0;
  virtual void start() {}
  virtual void stop() {}
  /// Called when an episode begins.
  virtual void reset() {}
  /// The expert action for `observation` into `action` (|A| entries, normalised to [-1, 1]).
  /// Returns false when no expert action is available this tick (device lost): the agent then
  /// acts alone and nothing is recorded. `gate` receives HG-DAgger's takeover signal. Never
  /// blocks.
  virtual bool act(const VecF& observation, Vec& action, bool& gate) = 0;
  virtual devices::DeviceStatus status() const = 0;
  /// The raw device state, for the GUI's device panel (nothing for simulated experts).
  virtual std::optional<devices::InputState> input() const { return std::nullopt; }
  /// What the robot was sent after each tick (a^c, or the hold action). `restart` is true at the
  /// start of an episode and on every tick that held (stop, pause, lost teacher, no state): the
  /// robot is then where the hold left it. A teacher that drives a target by rate starts there.
  virtual void observe_command(const Vec& /*command*/, bool /*restart*/) {}
};

/// A simulated expert acting on the observation.
class SimulatedExpertTeacher final : public Teacher {
 public:
  explicit SimulatedExpertTeacher(std::unique_ptr<Expert> expert);
  std::string name() const override;
  void reset() override;
  bool act(const VecF& observation, Vec& action, bool& gate) override;
  devices::DeviceStatus status() const override;

 private:
  std::unique_ptr<Expert> expert_;
};

/// Maps six device axes onto the action dimensions: action_i = clamp(gain_i * axes[axis_i]).
struct AxisMap {
  std::vector<int> axis;     ///< device axis (0..5: x y z rx ry rz) per action dimension
  std::vector<double> gain;  ///< scale per action dimension (sign flips the direction)
  int gate_button = 0;       ///< the button whose press is HG-DAgger's takeover signal
  /// The identity mapping for |A| <= 6 dimensions (dimension i from axis i, gain 1). Throws
  /// std::invalid_argument for |A| > 6 (a six-axis device cannot drive it: use a simulated expert).
  static AxisMap identity(int action_dim);
};

/// A person teaching through an InputDevice. The device's reader thread owns the device; this
/// class only reads its latest state.
class DeviceTeacher final : public Teacher {
 public:
  DeviceTeacher(std::shared_ptr<devices::InputDevice> device, AxisMap map);
  std::string name() const override;
  void start() override;
  void stop() override;
  bool act(const VecF& observation, Vec& action, bool& gate) override;
  devices::DeviceStatus status() const override;
  std::optional<devices::InputState> input() const override;
  const std::shared_ptr<devices::InputDevice>& device() const { return device_; }

 private:
  std::shared_ptr<devices::InputDevice> device_;
  AxisMap map_;
};

}  // namespace cubedagger::session
