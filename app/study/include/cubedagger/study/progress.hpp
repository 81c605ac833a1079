#pragma once
// A progress bar on stderr for long work: redrawn in place on a terminal, one line every few
// percent otherwise (logs, CI), silent when disabled.

#include <chrono>
#include <string>

namespace cubedagger::study {

class ProgressBar {
 public:
  /// `total` units of work; `label` is printed before the bar.
  ProgressBar(std::string label, long long total, bool enabled = true);
  ~ProgressBar();
  /// Set the units done so far and an optional short status (e.g. "score -12.3").
  void update(long long done, const std::string& status = "");
  /// Finish the bar (prints the final state and a newline).
  void finish(const std::string& status = "");

 private:
  void draw(bool final_line);
  std::string label_;
  long long total_ = 1;
  long long done_ = 0;
  std::string status_;
  bool enabled_ = true;
  bool tty_ = false;
  bool finished_ = false;
  int last_percent_printed_ = -100;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

/// "1h02m", "3m05s", "12.3s".
std::string format_duration(double seconds);

}  // namespace cubedagger::study
