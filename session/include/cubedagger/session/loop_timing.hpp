#pragma once
// Timing statistics of a fixed-rate loop: wake-up jitter (how late each tick starts after its
// absolute deadline), the work of each tick, and the achieved rate. Updated by the loop thread
// without allocation; read as a plain value copy.

#include <array>
#include <cstdint>
#include <vector>

namespace cubedagger::session {

/// A summary of the loop's timing, as the status bar and the performance report show it.
struct LoopTimingStats {
  double target_hz = 0;       ///< requested rate (0 = free running)
  double rate_hz = 0;         ///< ticks per second over the last 64 ticks
  std::int64_t ticks = 0;     ///< ticks since the loop started
  std::int64_t overruns = 0;  ///< ticks that started after the next deadline had passed
  double jitter_p50_us = 0;   ///< wake-up lateness, whole run
  double jitter_p99_us = 0;
  double jitter_worst_us = 0;
  double recent_jitter_p99_us = 0;    ///< over the last few seconds
  double recent_jitter_worst_us = 0;  ///< over the same ticks (the last 256)
  double recent_work_worst_us = 0;    ///< the longest tick's work over the same ticks
  std::int64_t training_ticks = 0;    ///< ticks that ran while an epoch was training
  double training_jitter_p50_us = 0;  ///< wake-up lateness of those ticks
  double training_jitter_p99_us = 0;
  double training_jitter_worst_us = 0;
  double work_p50_us = 0;  ///< time from wake-up to the end of the tick, whole run
  double work_p99_us = 0;
  double work_worst_us = 0;
  bool realtime = false;  ///< the loop thread runs under SCHED_FIFO
};

/// Histogram of durations with 1 us bins up to `kMaxUs` (longer ones land in the last bin while
/// `worst` keeps their exact value). Percentiles are read in O(bins).
class DurationHistogram {
 public:
  static constexpr int kMaxUs = 50000;
  DurationHistogram() : bins_(kMaxUs + 1, 0) {}
  void add(double us);
  void clear();
  std::int64_t count() const { return count_; }
  double worst_us() const { return worst_us_; }
  /// The q-quantile (0 <= q <= 1) in microseconds; 0 when empty.
  double quantile_us(double q) const;

 private:
  std::vector<std::uint32_t> bins_;
  std::int64_t count_ = 0;
  double worst_us_ = 0;
};

/// Everything the loop needs to account its ticks.
class LoopTimer {
 public:
  explicit LoopTimer(double target_hz = 0) : target_hz_(target_hz) {}
  /// One tick: `lateness_us` after its deadline, `work_us` spent in it, at steady time `now_ns`;
  /// `training` when an epoch was training beside it.
  void record(double lateness_us, double work_us, std::int64_t now_ns, bool overrun,
              bool training = false);
  void set_realtime(bool on) { realtime_ = on; }
  /// Recomputes the quantiles (a few tens of microseconds); call about once a second.
  LoopTimingStats stats() const;

 private:
  static constexpr int kRecent = 256;
  double target_hz_;
  DurationHistogram jitter_, work_, training_jitter_;
  std::array<double, kRecent> recent_{}, recent_work_{};
  int recent_count_ = 0, recent_next_ = 0;
  std::int64_t ticks_ = 0, overruns_ = 0;
  std::array<std::int64_t, 64> stamps_{};  // ring of tick times for the rate
  int stamp_next_ = 0;
  bool realtime_ = false;
};

}  // namespace cubedagger::session
