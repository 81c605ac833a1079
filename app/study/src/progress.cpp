#include "cubedagger/study/progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <iostream>

namespace cubedagger::study {

std::string format_duration(double seconds) {
  char buf[32];
  if (seconds < 0) seconds = 0;
  if (seconds < 60) {
    std::snprintf(buf, sizeof buf, "%.1fs", seconds);
  } else if (seconds < 3600) {
    const int s = static_cast<int>(seconds);
    std::snprintf(buf, sizeof buf, "%dm%02ds", s / 60, s % 60);
  } else {
    const int m = static_cast<int>(seconds / 60);
    std::snprintf(buf, sizeof buf, "%dh%02dm", m / 60, m % 60);
  }
  return buf;
}

ProgressBar::ProgressBar(std::string label, long long total, bool enabled)
    : label_(std::move(label)),
      total_(total > 0 ? total : 1),
      enabled_(enabled),
      tty_(::isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {
  if (enabled_) draw(false);
}

ProgressBar::~ProgressBar() {
  if (!finished_ && enabled_ && tty_) std::cerr << "\n";
}

void ProgressBar::update(long long done, const std::string& status) {
  done_ = done;
  status_ = status;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const int percent = static_cast<int>(100 * done_ / total_);
  if (tty_) {
    if (now - last_draw_ < std::chrono::milliseconds(100) && done_ < total_) return;
    draw(false);
  } else if (percent >= last_percent_printed_ + 10 || done_ >= total_) {
    draw(false);
    last_percent_printed_ = percent;
  }
  last_draw_ = now;
}

void ProgressBar::finish(const std::string& status) {
  if (finished_) return;
  if (!status.empty()) status_ = status;
  finished_ = true;
  if (enabled_) draw(true);
}

void ProgressBar::draw(bool final_line) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double frac = static_cast<double>(done_) / static_cast<double>(total_);
  constexpr int kWidth = 28;
  const int filled = static_cast<int>(frac * kWidth + 1e-9);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '.');
  std::string eta;
  if (done_ > 0 && done_ < total_) {
    eta = " eta " + format_duration(elapsed * (1.0 - frac) / frac);
  }
  char head[64];
  std::snprintf(head, sizeof head, "] %3d%% %lld/%lld ", static_cast<int>(100 * frac), done_,
                total_);
  std::string line = label_ + " [" + bar + head + format_duration(elapsed) + eta;
  if (!status_.empty()) line += "  " + status_;
  if (tty_) {
    std::cerr << "\r\033[K" << line << (final_line ? "\n" : "") << std::flush;
  } else {
    std::cerr << line << "\n" << std::flush;
  }
}

}  // namespace cubedagger::study
