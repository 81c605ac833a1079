#include "cubedagger/ui/history.hpp"

#include <algorithm>

namespace cubedagger::ui {

StepHistory::StepHistory(int capacity) : ring_(std::size_t(std::max(2, capacity))) {}

bool StepHistory::add(const session::Snapshot& s) {
  if (!s.has_record || s.episode_step == 0) return false;
  if (s.episode == last_episode_ && s.episode_step == last_step_) return false;
  last_episode_ = s.episode;
  last_step_ = s.episode_step;
  Sample& x = ring_[std::size_t(next_)];
  const StepRecord& r = s.record;
  x.tick = s.tick;
  x.serial = ++serial_;
  x.episode = s.episode;
  x.step = s.episode_step;
  x.has_expert = r.has_expert;
  x.stopped = s.protective_stop;
  x.expert = r.expert_action;
  x.executed = r.executed;
  x.command = s.command;
  x.agent = r.agent_action;
  x.p = r.p;
  x.rho = r.rho;
  x.weights = r.weights;
  x.candidates = r.candidates;
  x.source = r.source;
  next_ = (next_ + 1) % capacity();
  count_ = std::min(count_ + 1, capacity());
  return true;
}

void StepHistory::clear() {
  next_ = 0;
  count_ = 0;
  last_episode_ = last_step_ = -1;
  ++generation_;
}

const StepHistory::Sample& StepHistory::at(int i) const {
  const int start = count_ < capacity() ? 0 : next_;
  return ring_[std::size_t((start + i) % capacity())];
}

}  // namespace cubedagger::ui
