#include "cubedagger/session/loop_timing.hpp"

#include <algorithm>
#include <cmath>

namespace cubedagger::session {

void DurationHistogram::add(double us) {
  if (!(us >= 0)) us = 0;  // also maps NaN to 0
  const int bin = us >= kMaxUs ? kMaxUs : static_cast<int>(us);
  ++bins_[static_cast<std::size_t>(bin)];
  ++count_;
  worst_us_ = std::max(worst_us_, us);
}

void DurationHistogram::clear() {
  std::fill(bins_.begin(), bins_.end(), 0u);
  count_ = 0;
  worst_us_ = 0;
}

double DurationHistogram::quantile_us(double q) const {
  if (count_ == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  // The smallest bin whose cumulative count reaches ceil(q * n); report the bin's upper edge
  // (a conservative estimate within 1 us), capped by the exact worst value.
  const auto target =
      std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(q * double(count_))));
  std::int64_t seen = 0;
  for (int b = 0; b <= kMaxUs; ++b) {
    seen += bins_[static_cast<std::size_t>(b)];
    if (seen >= target) return std::min(double(b + 1), worst_us_);
  }
  return worst_us_;
}

void LoopTimer::record(double lateness_us, double work_us, std::int64_t now_ns, bool overrun,
                       bool training) {
  jitter_.add(lateness_us);
  if (training) training_jitter_.add(lateness_us);
  work_.add(work_us);
  recent_[static_cast<std::size_t>(recent_next_)] = lateness_us;
  recent_work_[static_cast<std::size_t>(recent_next_)] = work_us;
  recent_next_ = (recent_next_ + 1) % kRecent;
  recent_count_ = std::min(recent_count_ + 1, kRecent);
  stamps_[static_cast<std::size_t>(stamp_next_)] = now_ns;
  stamp_next_ = (stamp_next_ + 1) % static_cast<int>(stamps_.size());
  ++ticks_;
  if (overrun) ++overruns_;
}

LoopTimingStats LoopTimer::stats() const {
  LoopTimingStats s;
  s.target_hz = target_hz_;
  s.ticks = ticks_;
  s.overruns = overruns_;
  s.realtime = realtime_;
  s.jitter_p50_us = jitter_.quantile_us(0.50);
  s.jitter_p99_us = jitter_.quantile_us(0.99);
  s.jitter_worst_us = jitter_.worst_us();
  s.training_ticks = training_jitter_.count();
  s.training_jitter_p50_us = training_jitter_.quantile_us(0.50);
  s.training_jitter_p99_us = training_jitter_.quantile_us(0.99);
  s.training_jitter_worst_us = training_jitter_.worst_us();
  s.work_p50_us = work_.quantile_us(0.50);
  s.work_p99_us = work_.quantile_us(0.99);
  s.work_worst_us = work_.worst_us();
  if (recent_count_ > 0) {
    std::array<double, kRecent> copy{};
    std::copy_n(recent_.begin(), recent_count_, copy.begin());
    s.recent_jitter_worst_us = *std::max_element(copy.begin(), copy.begin() + recent_count_);
    s.recent_work_worst_us =
        *std::max_element(recent_work_.begin(), recent_work_.begin() + recent_count_);
    const auto k = static_cast<std::ptrdiff_t>(std::ceil(0.99 * recent_count_)) - 1;
    std::nth_element(copy.begin(), copy.begin() + k, copy.begin() + recent_count_);
    s.recent_jitter_p99_us = copy[static_cast<std::size_t>(k)];
  }
  const auto n = static_cast<std::int64_t>(stamps_.size());
  const std::int64_t have = std::min(ticks_, n);
  if (have >= 2) {
    const int newest = (stamp_next_ + static_cast<int>(n) - 1) % static_cast<int>(n);
    const int oldest = have < n ? 0 : stamp_next_;
    const double span_s = double(stamps_[static_cast<std::size_t>(newest)] -
                                 stamps_[static_cast<std::size_t>(oldest)]) *
                          1e-9;
    if (span_s > 0) s.rate_hz = double(have - 1) / span_s;
  }
  return s;
}

}  // namespace cubedagger::session
