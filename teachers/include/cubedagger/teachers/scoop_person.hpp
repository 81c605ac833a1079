#pragma once
// A simulated person at the scooping robot, from the manual-control literature (docs/person.md):
// it sees the robot's pose and the balls late and noisily, estimates the present from the robot's
// observed motion (a Kalman filter and a predictor over its delay), plans with the field expert's
// rule on that estimate, and deflects a SpaceMouse by a crossover-model feedback law with a
// tolerance, through a neuromuscular lag with signal-dependent motor noise. Runs on the step
// clock: one step() per control period.

#include <array>
#include <cstdint>
#include <deque>
#include <string>

#include <Eigen/Core>

#include "cubedagger/environment.hpp"
#include "cubedagger/random.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::teachers {

/// How the person carries its estimate of the robot's pose over the perceptual delay
/// (docs/person.md, change 3).
enum class PersonPredictor {
  /// The optimal-control model's: a Kalman filter driven by the person's own commanded
  /// deflection through an internal model of the lag and the robot, corrected by the delayed
  /// observations, and a predictor over the delay with the same internal model.
  kInternalModel,
  /// A constant-velocity Kalman filter per coordinate, extrapolated over the delay (as
  /// registered first).
  kConstantVelocity,
  /// The optimal-control model's estimator with the robot's chain, the motor noise after the
  /// lag and the disturbance in its state, and its predictor (docs/person.md, change 8).
  kOptimalControl,
};
/// "internal-model", "constant-velocity" or "optimal-control".
const char* to_string(PersonPredictor p);
/// The inverse of to_string; throws std::invalid_argument naming the accepted values.
PersonPredictor person_predictor_from_string(const std::string& name);

/// The model's parameters; each default and its source is in docs/person.md.
struct PersonOptions {
  double delay_ms = 200.0;                ///< perceptual delay, rounded up to whole steps
  double observation_noise_ratio = 0.01;  ///< rho_y (-20 dB): V_y = rho_y pi sigma_y^2
  double position_scale_m = 0.01;         ///< sigma_y of positions
  double angle_scale_rad = 0.0105;        ///< sigma_y of angles (0.6 deg)
  double crossover_rad_s = 4.0;           ///< omega_c of the crossover model
  double tolerance_m = 0.02;              ///< dead zone of position errors
  double tolerance_rad = 0.0105;          ///< dead zone of angle errors (0.6 deg)
  double neuromuscular_lag_s = 0.1;       ///< T_N of the first-order lag
  double motor_noise_ratio = 0.003;       ///< rho_u (-25 dB): V_u = rho_u pi u_c^2
  /// The sweep's stroke, pushed open-loop along the heading (m/s; 0: none): the precognitive
  /// path of McRuer's successive organisation of perception.
  double sweep_speed_m_s = 0.51;
  /// The estimator's process noise: the velocity changes by the speed limit about once in this
  /// time (s), q = v^2 / T_c.
  double motion_time_s = 1.0;
  PersonPredictor predictor = PersonPredictor::kInternalModel;
  /// The internal model's disturbance (the velocity the person did not command): first-order
  /// Gauss-Markov with this time constant (s) and a standard deviation of the speed limit x
  /// disturbance_deviation x sqrt(pi / 2) (the deflection whose mean absolute value this is).
  double disturbance_deviation = 0.25;
  double disturbance_time_s = 3.0;
  /// While the plan sweeps, the stroke also presses the net down at this speed (m/s; 0: not).
  double press_speed_m_s = 0.51;
  /// In the internal model, a ball inside the net's box at the observation's time moves with
  /// the net over the delay (the internal-model predictor only).
  bool carry_balls = true;
  /// The control law takes the estimated disturbance (the velocity the person did not command)
  /// back out of its command (the internal-model predictor only).
  bool cancel_disturbance = false;
  std::uint64_t seed = 0;  ///< of the observation and motor noise
  /// Throws std::invalid_argument naming the first bad field (negative, zero where a positive
  /// value is needed, or not finite).
  void validate() const;
  /// The delay in control periods of `period_s` (at least 0).
  int delay_steps(double period_s) const;
};

/// What a person at the robot sees: the torso's measured pose (physical x y z roll pitch yaw)
/// and the balls' world positions (m).
struct Percept {
  Eigen::Matrix<double, scoop::kPoseDim, 1> pose =
      Eigen::Matrix<double, scoop::kPoseDim, 1>::Zero();
  std::array<Eigen::Vector3d, scoop::kBalls> balls{};
};
/// The robot's percept now (from privileged(): the measured pose and the balls, nothing else).
Percept percept_of(const scoop::ScoopRobot& robot);

class ScoopPerson {
 public:
  /// `robot` gives the pose bounds and the speed limits (the robot must outlive this);
  /// `speed` is the speed at full deflection per pose axis (m/s, rad/s), > 0. Throws
  /// std::invalid_argument for bad options or speeds.
  ScoopPerson(const scoop::ScoopRobot& robot, const std::array<double, scoop::kPoseDim>& speed,
              PersonOptions options, double period_s = 1.0 / 30.0);
  /// Start of an episode: forget what was seen, release the puck (the noise stream goes on).
  void reset();
  /// One control period: perceive `seen` (now), return the deflection, 6 axes within [-1, 1].
  /// Zero until the first percept has come through the delay. Throws std::runtime_error naming
  /// the value when `seen` is not finite (the teacher is lost; nothing is updated).
  const Vec& step(const Percept& seen);
  /// step(percept_of(robot)).
  const Vec& step();

  /// The estimate of the present (after the last step; the percept seen last before any).
  const Percept& estimate() const { return present_; }
  /// The deflection commanded by the feedback law before noise and lag.
  const Vec& commanded() const { return commanded_; }
  /// The plan's goal pose (physical, within the pose bounds) and its decision at the last step,
  /// both from the estimate of the present.
  const Vec& goal() const { return goal_; }
  scoop::ReactiveScoopExpert::Decision decision() const { return decision_; }
  const Vec& deflection() const { return deflection_; }
  int delay_steps() const { return delay_; }
  const PersonOptions& options() const { return options_; }

 private:
  // A constant-velocity Kalman filter of one coordinate.
  struct Track {
    double p = 0, v = 0, pp = 0, pv = 0, vv = 0;  // estimate and covariance
    void predict(double dt, double q);
    void update(double z, double r);
  };
  static constexpr int kCoords = scoop::kPoseDim + 3 * scoop::kBalls;
  // What the internal model says one step of the person's own command did to the pose.
  struct Own {
    std::array<double, scoop::kPoseDim> moved{};       // displacement Delta m per pose axis
    std::array<double, scoop::kPoseDim> command{};     // the commanded deflection u_c of that step
    std::array<double, scoop::kPoseDim> deflection{};  // u_c through the lag, as the model knows it
  };
  // The optimal-control estimator's state of one pose axis at the observation's time: pose,
  // setpoint, target, the motor noise's share of the deflection, the disturbance b.
  using Chain5 = Eigen::Matrix<double, 5, 1>;
  using Cov5 = Eigen::Matrix<double, 5, 5>;
  struct Chain {
    Chain5 x = Chain5::Zero();
    Cov5 p = Cov5::Zero();
  };
  static void check_finite(const Percept& seen);
  // Both predictors that use the own commands (the own_ buffer).
  bool internal_model() const { return options_.predictor != PersonPredictor::kConstantVelocity; }
  bool optimal_control() const { return options_.predictor == PersonPredictor::kOptimalControl; }
  void filter_chain(int i, double z);
  void build_chain_steps();
  // One step of the chain's mean for axis i with the known deflection: the target's rate, its
  // bounds, the robot's filter and servo.
  void advance_chain(int i, double known_deflection, Chain5& x) const;
  double pose_then(int i) const;
  double disturbance_now(int i) const;
  void perceive(const Percept& seen);
  void filter_pose(int i, double z);
  void estimate_present();
  void carry_balls();
  void act();
  void predict_own(const Vec& commanded);

  const scoop::ScoopRobot& robot_;
  std::array<double, scoop::kPoseDim> speed_;
  PersonOptions options_;
  double period_s_;
  int delay_ = 0;
  Rng rng_;
  std::deque<Percept> pending_;  ///< percepts on their way, oldest first
  std::array<Track, kCoords> tracks_{};
  std::array<double, kCoords> q_{}, r_{};  ///< process and observation noise per coordinate
  // The internal model (kInternalModel): the own commands' effect, oldest first, from the step
  // of the filter's last observation on; the model's deflection and target lead per pose axis.
  std::deque<Own> own_;
  std::array<double, scoop::kPoseDim> model_deflection_{};
  std::array<double, scoop::kPoseDim> model_lead_{};   ///< the model's target minus its setpoint
  std::array<double, scoop::kPoseDim> model_servo_{};  ///< the model's setpoint minus its pose
  std::array<double, scoop::kPoseDim> servo_lag_s_{};  ///< of the robot's PD servo, kv / kp
  std::array<double, scoop::kPoseDim> disturbance_var_{};  ///< of b, stationary
  double disturbance_decay_ = 1.0;                         ///< of b per step
  std::array<Chain, scoop::kPoseDim> chain_{};             ///< kOptimalControl
  std::array<Cov5, scoop::kPoseDim> chain_step_{};         ///< the chain's linear step per axis
  bool tracking_ = false;
  Percept present_;
  Vec commanded_, deflection_, goal_;
  scoop::ReactiveScoopExpert::Decision decision_ = scoop::ReactiveScoopExpert::Decision::kTravel;
};

/// The person as the scooping robot's teacher (`person` in scoop-study and the studio): each
/// act() is one step of ScoopPerson on the robot, its speed at full deflection the robot's speed
/// limits; the label is what a SpaceMouse gives on this robot: with rate actions the deflection,
/// with target-pose actions the person's own target moved by deflection x rate_step() (the
/// studio's RateOrigin::kOwn), which starts from the robot's target at the first act() after
/// reset() or restart(). The observation argument is not read: the person looks at the robot.
class PersonTeacher final : public Expert {
 public:
  PersonTeacher(const scoop::ScoopRobot& robot, PersonOptions options);
  std::string name() const override { return "person"; }
  void reset() override;
  void act(const VecF& observation, Vec& action) override;
  /// The target starts again from the robot's (after a hold, when the robot stopped where the
  /// hold left it).
  void restart() { have_target_ = false; }
  const ScoopPerson& person() const { return person_; }

 private:
  const scoop::ScoopRobot& robot_;
  ScoopPerson person_;
  Vec target_;  ///< normalised, target-pose actions only
  bool have_target_ = false;
};

/// The speed at full deflection that makes a deflection of 1 move the target by rate_step() per
/// control period (the robot's speed limits), per pose axis in m/s and rad/s.
std::array<double, scoop::kPoseDim> speed_limits(const scoop::ScoopRobot& robot);

}  // namespace cubedagger::teachers
