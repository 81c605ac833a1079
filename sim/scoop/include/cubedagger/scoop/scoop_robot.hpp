#pragma once
// A simulated scooping robot in MuJoCo 2.2, standing in for the quadruped of the paper's
// real-robot experiment: a torso moved to a 6-D target pose, a net under it and three balls.
//
// Action (6, normalised [-1, 1]), by ScoopConfig::action: the torso target pose x, y, z (m),
// roll, pitch, yaw (rad) (kTarget, the paper's), or the target's rate (kRate: -1..1 moves the
// target by up to the speed limits in one control period, as a SpaceMouse moves it; 0 leaves it
// where it is). Target poses are mapped linearly between the lower and upper pose bounds (the torso
// joints' ranges in the model: x [-0.6, 1.4], y [-1.2, 1.2], z [0.235, 0.55] where the net touches
// the floor at 0.265 and rides up its sprung slide below that (the model's net_lift joint), roll
// [-0.3, 0.3], pitch [-0.35, 0.35], yaw [-2, 2]). Actions arrive at 30 Hz; the internal
// controller runs at 90 Hz: a first-order filter with a rate limit moves its setpoint toward the
// target, and joint-space PD actuators track the setpoint over 5 physics steps per tick.
// Observation (6): the current target pose, normalised. The learning state of the visual setting
// comes from the camera (see visual_scoop.hpp); the scripted expert reads privileged().
// Reward: +1 when a ball becomes scooped (inside the net volume and lifted at least 6 cm above
// the floor for hold_steps consecutive steps); a scooped ball stays counted. Score = reward sum.

#include <mujoco/mujoco.h>

#include <array>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cubedagger/environment.hpp"
#include "cubedagger/names.hpp"

namespace cubedagger::scoop {

constexpr int kPoseDim = 6;            ///< x, y, z, roll, pitch, yaw
constexpr int kBalls = 3;              ///< front, right, left (the paper's scooping order)
constexpr double kBallRadius = 0.035;  ///< m, as in the model: a resting ball's centre height
const char* ball_name(int ball);       ///< "front", "right", "left"

/// What the action means: the target pose (the paper's) or its rate.
enum class ScoopActionMode : std::uint8_t { kTarget, kRate };
/// Its names in the form of the engine's one table (cubedagger/names.hpp): "target", "rate".
std::span<const EnumName<ScoopActionMode>> enum_names(ScoopActionMode);
const char* to_string(ScoopActionMode m);

/// Where the three balls start (before the jitter).
///   around: front (0.85, 0), right (0.3, -0.65), left (0.3, 0.65), around the robot; from the
///           home pose the onboard camera sees only the front ball.
///   in-view: front (0.85, 0), right (0.65, -0.4), left (0.65, 0.4), in front of the robot, all
///           three in the onboard camera's view from the home pose, as in the paper ("three balls
///           are positioned around the net within the range captured").
enum class BallLayout : std::uint8_t { kAround, kInView };
/// Its names in the form of the engine's one table: "around", "in-view".
std::span<const EnumName<BallLayout>> enum_names(BallLayout);
const char* to_string(BallLayout l);
/// Throws std::invalid_argument naming the choices.
BallLayout ball_layout_from_string(const std::string& name);

struct ScoopConfig {
  std::string model_path;                  ///< empty: <resource_dir>/models/scoop.xml
  int episode_steps = 1800;                ///< 60 s at 30 Hz
  double filter_time_constant_s = 0.08;    ///< first-order filter of the target, s
  double max_linear_speed_m_s = 0.6;       ///< rate limit of the setpoint, m/s
  double max_angular_speed_rad_s = 1.5;    ///< rate limit of the setpoint, rad/s
  double lift_height_m = 0.06;             ///< ball centre above its resting height to count
  int hold_steps = 10;                     ///< control steps in the net and lifted to count
  double ball_jitter_m = 0.1;              ///< half-width of the uniform ball placement noise
  BallLayout balls = BallLayout::kAround;  ///< where the balls start
  ScoopActionMode action = ScoopActionMode::kTarget;  ///< what the action means
};

/// What the scripted expert sees and the learner does not.
struct PrivilegedObservation {
  Eigen::Matrix<double, kPoseDim, 1> torso_pose;          ///< measured, physical units
  std::array<Eigen::Vector3d, kBalls> ball_position;      ///< world frame, m
  std::array<Eigen::Vector3d, kBalls> ball_in_net_frame;  ///< in the net frame, m (see net_box)
  std::array<bool, kBalls> in_net{};                      ///< inside the net volume now
  std::array<bool, kBalls> scooped{};                     ///< counted (latched)
};

/// The physics state the renderer needs, copied under a mutex after every reset and step.
struct PhysicsSnapshot {
  std::vector<double> qpos;
  double time_s = 0;
  std::int64_t sequence = -1;  ///< increases with every published snapshot (across episodes)
  std::int64_t step = 0;       ///< control step inside the episode
};

class ScoopRobot final : public Environment {
 public:
  /// Loads and checks the model. Throws std::runtime_error naming the file, the problem and the
  /// fix when it is missing, malformed or lacks the joints, bodies or camera the task reads.
  explicit ScoopRobot(ScoopConfig config = {});
  ~ScoopRobot() override;
  ScoopRobot(const ScoopRobot&) = delete;
  ScoopRobot& operator=(const ScoopRobot&) = delete;

  std::string name() const override { return "scoop"; }
  int observation_dim() const override { return kPoseDim; }
  int action_dim() const override { return kPoseDim; }
  double control_period_s() const override { return 1.0 / 30.0; }
  int episode_steps() const override { return config_.episode_steps; }

  /// Torso at the home pose (x 0, y 0, z 0.40, level), balls at the slots of the configured
  /// layout (BallLayout) plus seeded jitter.
  void reset(std::uint64_t seed, VecF& observation) override;
  /// With kTarget the action is the absolute torso target and holding sends the measured pose as
  /// the target; with kRate holding is the rate that brings the target back to the measured pose
  /// (at most the speed limits per period), so the robot stops where it is either way.
  bool action_is_target() const override { return config_.action == ScoopActionMode::kTarget; }
  void hold_action(Vec& action) const override;
  /// Largest change of each normalised target dimension in one control period at the speed
  /// limits: what a rate action of 1 moves the target by.
  const Vec& rate_step() const { return rate_step_; }
  /// The speed limits (m/s, rad/s) as normalised target units per second, per dimension (the
  /// range [-1, 1] is 2 units wide): what a rate action of 1 moves the target by in a second.
  Vec max_rate_per_s() const;
  /// The rate step of a robot that takes one action every `period_s` seconds at the same speed
  /// limits (a real robot over the link, driven at the loop's rate): max_rate_per_s() *
  /// period_s. This simulated robot's own is rate_step_for(control_period_s()).
  Vec rate_step_for(double period_s) const;
  /// Actions outside [-1, 1] are clipped; a wrong size gives std::invalid_argument, a NaN
  /// std::invalid_argument; a physics failure std::runtime_error naming the step.
  StepResult step(const Vec& action, VecF& observation) override;

  // Pose conversions between normalised [-1, 1] and physical units.
  const std::array<double, kPoseDim>& pose_lower() const { return lower_; }
  const std::array<double, kPoseDim>& pose_upper() const { return upper_; }
  Vec to_physical(const Vec& normalised) const;
  Vec to_normalised(const Vec& physical) const;

  /// Per pose axis, how long the torso's joint-space PD servo lags a ramp of its setpoint,
  /// kv / kp of the loaded model's actuator (s; 0 without damping).
  std::array<double, kPoseDim> servo_lag_s() const;

  /// Measured torso pose (physical units).
  Vec torso_pose() const;
  /// How far the floor has pushed the net up its sprung slide (m; 0 in the air, and for a
  /// model without the net_lift joint).
  double net_lift() const;
  /// The internal controller's setpoint and the last target (physical units).
  Vec setpoint() const;
  Vec target() const;
  /// 90 Hz controller ticks and physics steps since reset.
  std::int64_t controller_ticks() const { return ticks_; }
  std::int64_t physics_steps() const { return physics_steps_; }
  static constexpr int kTicksPerStep = 3;    ///< 90 Hz / 30 Hz
  static constexpr int kPhysicsPerTick = 5;  ///< 450 Hz / 90 Hz

  PrivilegedObservation privileged() const;
  const ScoopConfig& config() const { return config_; }
  int score() const;
  std::int64_t step_index() const { return step_; }

  /// Test and tooling hooks: teleport the torso (physical pose; setpoint and target follow) or a
  /// ball (world position, at rest). Publishes a snapshot.
  void set_torso_pose(const Vec& physical);
  void place_ball(int ball, const Eigen::Vector3d& position);
  /// Make this robot's whole state (physics, controller, scoring, step count) that of `other`,
  /// which must run the same model (std::invalid_argument otherwise): a copy to simulate ahead
  /// without touching the original (the anticipating teacher). Publishes a snapshot.
  void copy_state_from(const ScoopRobot& other);

  /// Net volume in the net frame (the torso frame): x [0, 0.30], y [-0.13, 0.13], z [-0.26,
  /// -0.12] m, where the floor of the net is at z = -0.256.
  static bool inside_net_box(const Eigen::Vector3d& p_net);
  /// A world point in the net frame of a torso at `pose` (physical x y z roll pitch yaw,
  /// R = Rz(yaw) Ry(pitch) Rx(roll)): for the robot's own pose, what privileged() reports as
  /// ball_in_net_frame. Lets a model judge the net from an estimated pose.
  static Eigen::Vector3d in_net_frame(const Vec& pose, const Eigen::Vector3d& world);

  // Rendering support: the model is shared read-only with renderer threads.
  std::shared_ptr<const mjModel> model() const { return model_; }
  /// Copy the newest snapshot into `out` if its sequence is newer than `newer_than`, waiting at
  /// most `timeout_ms` for one. Returns true if `out` was updated.
  bool wait_snapshot(PhysicsSnapshot& out, std::int64_t newer_than, int timeout_ms) const;
  std::int64_t snapshot_sequence() const;

 private:
  void controller_tick();
  void update_scoring(double& reward);
  void publish_snapshot();
  void observe(VecF& observation) const;
  Eigen::Vector3d ball_in_net_frame(int ball) const;

  ScoopConfig config_;
  std::shared_ptr<mjModel> model_;
  mjData* data_ = nullptr;
  std::array<int, kPoseDim> qpos_adr_{};  ///< pose dimension -> qpos address of its joint
  std::array<int, kPoseDim> dof_adr_{};
  std::array<int, kPoseDim> actuator_{};  ///< pose dimension -> actuator
  std::array<int, kBalls> ball_qpos_adr_{};
  std::array<int, kBalls> ball_dof_adr_{};
  std::array<int, kBalls> ball_body_{};
  int torso_body_ = -1;
  int net_lift_adr_ = -1;
  std::array<double, kPoseDim> lower_{}, upper_{};
  Vec target_, setpoint_;
  Vec rate_step_;  ///< normalised target change per period at the speed limits
  std::array<int, kBalls> hold_{};
  std::array<bool, kBalls> scooped_{};
  std::int64_t step_ = 0, ticks_ = 0, physics_steps_ = 0;

  mutable std::mutex snapshot_mutex_;
  mutable std::condition_variable snapshot_cv_;
  PhysicsSnapshot snapshot_;
};

}  // namespace cubedagger::scoop
