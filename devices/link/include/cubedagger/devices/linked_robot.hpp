#pragma once
// A robot over the UDP robot link (docs/devices.md, "Robot link"): each control step's normalised
// action (the target pose, or with rate actions the target's rate, which moves the target on) is
// sent as the 6-D target pose in physical units, one datagram per step, without ever
// waiting for the network. The robot side holds the last target after 100 ms without a datagram
// and stops safely after 500 ms, so a pause, an idle loop between episodes or a lost studio never
// leaves the robot moving. A hold or the protective stop goes out as the link's hold or
// protective-stop flag, never as a target; the robot latches the stop until the release that
// goes out when the loop leaves it. The robot reports its state and measured pose back at the
// control rate: holds, a start after a stop and the device panel use it, and the observation is
// the target pose sent last, normalised (what the simulated scooping robot observes too), or
// with `observe_measured` the measured pose. Moving to the home pose is an action of its own
// (request_home()). A real robot reports no reward.

#include <array>
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cubedagger/devices/robot_link.hpp"
#include "cubedagger/devices/status.hpp"
#include "cubedagger/environment.hpp"

namespace cubedagger::devices::link {

struct LinkedRobotConfig {
  std::string name = "scoop";
  std::string host = "127.0.0.1";  ///< numeric IPv4 address of the robot
  int port = 0;
  /// The link key file the robot side reads too (empty: the insecure zero key, which only a
  /// robot side started with --insecure, on the loopback, takes).
  std::string key_file;
  int episode_steps = 1800;
  double control_period_s = 1.0 / 30.0;
  /// Physical pose bounds that the normalised [-1, 1] action maps to (x y z in m, rx ry rz rad).
  std::array<double, 6> lower{}, upper{};
  /// The pose the robot starts an episode from (physical units).
  std::array<double, 6> home{};
  /// Largest change of each target dimension from one datagram to the next (m, rad): the robot
  /// side refuses a farther one, so a target action far away is approached at this pace.
  std::array<double, 6> max_step = devices::link::ReceiverLogic::Rule{}.max_step;
  /// The robot's workspace (its profile's box): targets are kept inside it, and the sender
  /// refuses any outside (a hold goes out instead).
  devices::link::TargetLimits workspace;
  /// Speed of a move to the home pose (m/s, rad/s per dimension).
  std::array<double, 6> home_speed{0.1, 0.1, 0.1, 0.3, 0.3, 0.3};
  /// The observation: false the target pose sent last (the simulated robot's), true the pose the
  /// robot measures and reports (until its first report, the target).
  bool observe_measured = false;
  /// Empty: the action is the target pose. Six entries: the action is the target's rate, -1..1
  /// moving each normalised target dimension by up to this much per period (what
  /// scoop::ScoopRobot::rate_step() gives at its speed limits); 0 leaves the target where it is.
  std::vector<double> rate_step;
};

class LinkedRobot final : public Environment {
 public:
  /// Throws std::invalid_argument for a bad address or port (naming it and the fix),
  /// std::runtime_error for a key file that cannot be used (naming the fix).
  explicit LinkedRobot(LinkedRobotConfig config);
  /// Sends the end-of-stream datagram: the robot stops at once instead of after the time-out.
  ~LinkedRobot() override;

  std::string name() const override { return config_.name; }
  int observation_dim() const override { return 6; }
  int action_dim() const override { return 6; }
  double control_period_s() const override { return config_.control_period_s; }
  int episode_steps() const override { return config_.episode_steps; }
  /// Without a rate step the action is the robot's absolute pose target (a spring-return teacher
  /// drives it by rate control), with one the target's rate (a device's deflection is the label).
  bool action_is_target() const override { return config_.rate_step.empty(); }
  /// What keeps the robot where it is: where it reports it is (else the target sent last),
  /// normalised, or the rate 0. (A hold itself goes out as the link's hold flag.)
  void hold_action(Vec& action) const override;
  /// The next episode starts from where the robot is (its report), never from the home pose.
  void reset(std::uint64_t seed, VecF& observation) override;
  StepResult step(const Vec& action, VecF& observation) override;
  /// Sends the link's own flags, never a target: kHold a hold datagram (the robot keeps its last
  /// target), kStop a protective-stop datagram (the robot stops where it is and stays stopped
  /// while they come).
  StepResult hold(HoldKind kind, const Vec& action, VecF& observation) override;

  /// The link's health as the studio sees it: the sender's own (the receiver's host reports
  /// nobody listening, ...), what was sent last and how long ago, and so what the robot does by
  /// the link's rule: tracking (a target under 100 ms ago; "late" past two periods), holding (a
  /// hold datagram, or nothing for 100 ms), stopped (a protective stop, nothing for 500 ms).
  /// Thread-safe.
  devices::DeviceStatus status() const;
  std::int64_t sent() const { return sender_.sent(); }
  /// Moves the robot to the home pose at `home_speed` while the loop holds (between episodes, in
  /// a pause); an episode's first step or a stop ends the move. Thread-safe.
  void request_home() { home_requested_.store(true); }
  bool moving_home() const { return home_requested_.load(); }
  /// Seconds since the robot's newest report arrived (-1 before the first). Thread-safe.
  double report_age_s() const;
  /// The newest authenticated report of the robot (none before its first).
  std::optional<devices::link::RobotReport> report() const { return sender_.report(); }

 private:
  /// The share of the robot side's largest step that one datagram moves the target at most (the
  /// robot measures the step from the pose it reported a moment ago: a margin for the motion).
  static constexpr double kStepShare = 0.9;
  double normalised(int i) const;  ///< target_[i] in [-1, 1]
  double normalised_pose(const std::array<double, 6>& pose, int i) const;
  std::string reported() const;  ///< the robot's newest report, for status()
  void rebase(const devices::link::RobotReport& report);
  /// Sends the release of a protective stop instead of the step's datagram while the robot has
  /// not yet reported taking it; false once it has (or when no stop was sent).
  bool releasing();
  /// One step of the move home (a target at most home_speed * period from the last); false when
  /// no move is asked for or it arrived.
  bool step_home();
  void send(std::uint16_t flags);  ///< target_ with `flags`, noting when
  void observe(VecF& observation) const;
  LinkedRobotConfig config_;
  devices::link::RobotLinkSender sender_;
  std::array<double, 6> target_{};
  std::atomic<std::int64_t> last_send_ns_{0};  // steady clock; 0 before the first datagram
  std::atomic<std::uint16_t> last_flags_{0};
  std::atomic<std::int64_t> targets_since_ns_{0};  // first of the current run of targets; 0: none
  bool release_pending_ = false;  // a protective stop was sent: release it when the loop goes on
  std::int64_t release_sent_ns_ = 0;  // the first release datagram of this release
  std::atomic<bool> home_requested_{false};
};

}  // namespace cubedagger::devices::link
