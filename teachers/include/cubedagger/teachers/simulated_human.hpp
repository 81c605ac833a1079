#pragma once
// A simulated human teacher: an devices::InputDevice that replays a cubedagger::Expert through the
// same input path as a SpaceMouse, with a reaction delay and Gaussian noise.
//
// The control loop calls observe() with the observation of every step. The expert acts on it at
// once (on the caller's thread; experts are cheap and deterministic); the action becomes visible
// in latest() only `reaction_delay_ms` later, with noise added, so the teacher always answers a
// slightly old situation, as a person does.

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>

#include "cubedagger/devices/input.hpp"
#include "cubedagger/environment.hpp"
#include "cubedagger/random.hpp"
#include "cubedagger/types.hpp"

namespace cubedagger::teachers {

struct SimulatedHumanOptions {
  /// Time between an observation and the moment the teacher's answer to it is visible (ms), >= 0.
  double reaction_delay_ms = 200.0;
  /// Standard deviation of the Gaussian noise added to each action dimension (normalised units,
  /// the action range is [-1, 1]); the noisy action is clamped to [-1, 1]. >= 0.
  double noise_std = 0.05;
  /// Seed of the noise: the k-th answer always gets the k-th noise draw of this stream.
  std::uint64_t seed = 0;
  /// kSteady: time is the steady clock (live sessions). kManual: time is what the caller passes to
  /// observe(obs, time_s), or advances by control_period_s on observe(obs): deterministic runs
  /// that go faster or slower than real time.
  enum class Clock { kSteady, kManual } clock = Clock::kSteady;
  double control_period_s = 1.0 / 30.0;  ///< step of the kManual clock on observe(obs)
  /// The answer to an observation becomes visible this many control periods of `period_s` later
  /// (the release rule of SimulatedHuman, with its rounding tolerance): what a teacher that
  /// anticipates its own delay must look ahead by.
  int delay_in_periods(double period_s) const;
};

class SimulatedHuman final : public devices::InputDevice {
 public:
  /// `expert` is used on the thread that calls observe(). `action_dim` is the expert's action
  /// size; the first min(action_dim, 6) dimensions appear as axes, all of them in last_action().
  /// Throws std::invalid_argument for a null expert, action_dim < 1 or negative delay / noise.
  SimulatedHuman(std::shared_ptr<Expert> expert, int action_dim, SimulatedHumanOptions options);

  std::string name() const override;
  void start() override;
  void stop() override;
  devices::InputState latest() const override;
  devices::DeviceStatus status() const override;

  /// The current observation (call once per control step, before reading latest()).
  void observe(const VecF& observation);
  /// As observe(observation), at `time_s` on the kManual clock (ignored by the kSteady clock).
  void observe(const VecF& observation, double time_s);
  /// Forget pending answers and call the expert's reset() (start of an episode).
  void reset();

  /// The full delayed, noisy action currently visible (action_dim entries; zero before the first
  /// answer is due).
  Vec last_action() const;
  /// Time at which the visible answer's observation was made (s, on the device's clock); -1 if
  /// none.
  double last_observation_time_s() const;

 private:
  struct Pending {
    double time_s;
    Vec action;  // noisy, clamped
  };
  double now_s() const;
  void release_due_locked(double now) const;

  std::shared_ptr<Expert> expert_;
  int action_dim_;
  SimulatedHumanOptions options_;

  mutable std::mutex mutex_;
  Rng rng_;
  mutable std::deque<Pending> pending_;
  mutable Vec visible_;
  mutable double visible_time_s_ = -1;
  mutable std::int64_t released_ = 0;
  double manual_time_s_ = 0;
  bool observed_ = false;
  bool started_ = false;
  Vec scratch_;
};

/// A simulated person at a spring-return six-axis device driving a target by rate control (see
/// session::RateTeacher): each control tick it looks at the gap between the expert's absolute
/// target and the target it drives, and deflects the virtual puck in proportion to it, seen by
/// the device `reaction_delay_ms` later (rounded to whole ticks), with Gaussian noise, clamped
/// to [-1, 1]. A released puck (zero gap) holds the target. Deterministic for a seed.
struct SimulatedOperatorOptions {
  double reaction_delay_ms = 200.0;  ///< >= 0
  double noise_std = 0.05;           ///< deflection noise (of full deflection), >= 0
  /// Deflection per unit of gap (normalised action units): 4 gives full deflection at a gap of
  /// 0.25. With a rate of v units/s the loop closes at gain * v per second.
  double gain = 4.0;
  /// Gaps smaller than this read as zero (a person does not correct what they cannot see).
  double dead_band = 0.01;
  std::uint64_t seed = 0;
  double control_period_s = 1.0 / 30.0;  ///< one observe() per period
};

class SimulatedOperator final : public devices::InputDevice {
 public:
  /// Throws std::invalid_argument for a null expert, action_dim outside 1..6 or bad options.
  SimulatedOperator(std::shared_ptr<Expert> expert, int action_dim,
                    SimulatedOperatorOptions options);
  std::string name() const override;
  void start() override;
  void stop() override;
  devices::InputState latest() const override;
  devices::DeviceStatus status() const override;

  /// One control tick: the observation, and the target the device currently drives.
  void observe(const VecF& observation, const Vec& driven_target);
  /// Forget pending deflections and reset the expert (start of an episode).
  void reset();
  /// The expert's absolute target at the last observe() (what the operator aims for).
  Vec intent() const;

 private:
  std::shared_ptr<Expert> expert_;
  int action_dim_;
  SimulatedOperatorOptions options_;
  std::size_t delay_ticks_ = 0;
  mutable std::mutex mutex_;
  Rng rng_;
  std::deque<std::array<double, 6>> pending_;
  std::array<double, 6> visible_{};
  Vec intent_, scratch_;
  std::int64_t events_ = 0;
  bool started_ = false;
};

}  // namespace cubedagger::teachers
