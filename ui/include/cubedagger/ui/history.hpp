#pragma once
// A short history of the engine's steps as the GUI saw them, for the traces and the p_i
// sparklines. Filled from snapshots at display rate (the GUI never asks the loop for more).

#include <cstdint>
#include <vector>

#include "cubedagger/session/teaching_loop.hpp"

namespace cubedagger::ui {

class StepHistory {
 public:
  struct Sample {
    std::int64_t tick = 0, episode = 0, step = 0;
    /// Counts the samples added since the history was made (never reset): what a widget has
    /// already drawn is named by the serial of its newest sample and the generation.
    std::int64_t serial = 0;
    bool has_expert = false;
    bool stopped = false;
    Vec expert, executed, command, agent, p, rho, weights;
    Mat candidates;
    ActionSource source = ActionSource::kExpert;
  };

  explicit StepHistory(int capacity = 300);
  /// Add the snapshot's step if it is a new one (another episode or step than the last added).
  /// Returns true when added.
  bool add(const session::Snapshot& s);
  void clear();
  int size() const { return count_; }
  int capacity() const { return int(ring_.size()); }
  /// i = 0 is the oldest sample, size() - 1 the newest.
  const Sample& at(int i) const;
  const Sample& newest() const { return at(count_ - 1); }
  /// Changes on every clear(): samples drawn before it are no longer in the history.
  std::int64_t generation() const { return generation_; }

 private:
  std::vector<Sample> ring_;
  int next_ = 0, count_ = 0;
  std::int64_t last_episode_ = -1, last_step_ = -1;
  std::int64_t serial_ = 0, generation_ = 0;
};

}  // namespace cubedagger::ui
