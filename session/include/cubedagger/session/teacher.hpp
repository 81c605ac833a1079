#pragma once
// Who teaches: the source of the expert action a at each control tick. Either a simulated expert
// (a function of the environment's observation) or a six-axis input device operated by a person
// (SpaceMouse, keyboard/mouse fallback, simulated human), whose axes map onto action dimensions.

#include <array>
#include <functional>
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
  /// Returns false when no expert action is available this tick (device lost, deadman
  /// released): the teaching loop then pauses the episode as a teacher lost, the robot holds and
  /// nothing is recorded; the agent never takes over. A non-finite action is treated the same.
  /// `gate` receives HG-DAgger's takeover signal. Never blocks.
  virtual bool act(const VecF& observation, Vec& action, bool& gate) = 0;
  virtual devices::DeviceStatus status() const = 0;
  /// Whether the operator is there to watch and take over: a device connected, with its deadman
  /// held where one is configured. The agent acts alone (an evaluation) only while it is: the
  /// loop pauses the run as a teacher lost otherwise. A simulated teacher's presence is its
  /// status. Called at every tick of an agent-alone run: never blocks.
  virtual bool present() const { return status().ok(); }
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
  /// For a robot whose action is a rate (a deflection of 1 moves at `max_rate_per_s`, its
  /// speed limits in normalised units per second): the identity mapping with gain_i =
  /// speed_i / max_rate_per_s_i, so that a full deflection moves at `speed` (units per second,
  /// the SpaceMouse settings' rate speed), and at most at the speed limits (the action is
  /// clamped to [-1, 1]). Throws std::invalid_argument for sizes that differ or a speed or
  /// limit that is not finite and positive (a speed may be 0).
  static AxisMap rate_speed(const std::vector<double>& speed,
                            const std::vector<double>& max_rate_per_s);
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
  bool present() const override;
  std::optional<devices::InputState> input() const override;
  const std::shared_ptr<devices::InputDevice>& device() const { return device_; }

 private:
  std::shared_ptr<devices::InputDevice> device_;
  AxisMap map_;
};

/// Where a rate-controlled target starts each tick (docs/devices.md, "Rate control").
enum class RateOrigin {
  /// The teacher's target integrates on its own: a clean label of the person's intent. It starts
  /// from the robot's pose at the start of an episode and after every hold.
  kOwn,
  /// From the last executed a^c each tick: no jump when authority changes, but a passive teacher
  /// then labels the agent's own motion.
  kExecuted,
};
const char* to_string(RateOrigin o);
/// "own" or "executed"; throws std::invalid_argument naming the choices.
RateOrigin rate_origin_from_string(const std::string& name);

struct RateControl {
  /// Speed of the target at full deflection per action dimension, in normalised units per second
  /// (the range [-1, 1] is 2 units wide); one entry applies to every dimension.
  std::vector<double> speed{0.5};
  RateOrigin origin = RateOrigin::kOwn;
  double period_s = 1.0 / 30.0;  ///< control period (s): one act() per period
};

/// A person driving a robot whose action is an absolute target (a pose) with a spring-return
/// device: the deflection moves the target at the configured speed within [-1, 1], a released
/// device holds it. The expert action recorded is that target. No action (act() false) while
/// the device is disconnected or its deadman released.
class RateTeacher final : public Teacher {
 public:
  /// Throws std::invalid_argument for a null device, a bad axis map or a negative speed.
  RateTeacher(std::shared_ptr<devices::InputDevice> device, AxisMap map, RateControl rate);
  std::string name() const override;
  void start() override;
  void stop() override;
  bool act(const VecF& observation, Vec& action, bool& gate) override;
  devices::DeviceStatus status() const override;
  bool present() const override;
  std::optional<devices::InputState> input() const override;
  void observe_command(const Vec& command, bool restart) override;
  /// Called at the start of act() with the observation and the current target (a simulated
  /// operator uses it to decide its deflection). Set before the loop starts.
  void set_before_act(std::function<void(const VecF& observation, const Vec& target)> hook);
  /// Called by reset() at the start of each episode (a simulated operator resets its expert).
  void set_on_reset(std::function<void()> hook) { on_reset_ = std::move(hook); }
  void reset() override {
    if (on_reset_) on_reset_();
  }
  const Vec& target() const { return target_; }
  const RateControl& rate() const { return rate_; }

 private:
  std::shared_ptr<devices::InputDevice> device_;
  AxisMap map_;
  RateControl rate_;
  Vec target_;
  bool have_target_ = false;
  std::function<void(const VecF&, const Vec&)> before_act_;
  std::function<void()> on_reset_;
};

}  // namespace cubedagger::session
