#pragma once
// The study's one job runner: jobs started in order, at most so many at a time, each on a thread
// of its own. A sweep's job is a `cubedagger run` process that its thread waits for
// (run_process); a scoop study's job is a trial in this process.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace cubedagger::study {

/// A job that ended with a failure: its index and why (the job's own words).
struct JobFailure {
  std::size_t index = 0;
  std::string why;
};

/// Runs job(0), ..., job(count - 1), started in that order, at most `at_once` (at least 1) at a
/// time. A job returns an empty string when it succeeded, otherwise why it failed; the others
/// go on. After each job, on_finished(index, why) is called, one call at a time, in the order
/// the jobs finish. A job that throws stops the runner: no further job starts, the running ones
/// finish, and run_jobs rethrows the first exception. Returns the failures in the order they
/// finished.
std::vector<JobFailure> run_jobs(
    std::size_t count, int at_once, const std::function<std::string(std::size_t)>& job,
    const std::function<void(std::size_t, const std::string&)>& on_finished = {});

/// How a process ended: its exit code, or the signal that killed it.
struct ProcessExit {
  int exit_code = -1;  ///< -1 when it did not exit by itself
  int signal = 0;      ///< the signal that killed it, 0 when it exited
  bool ok() const { return exit_code == 0; }
};

/// Starts `exe` with `args`, its stdout and stderr to `log` (created with its folder, or
/// truncated) and stdin closed, and waits for it. Throws std::runtime_error naming `exe` when it
/// cannot be started.
ProcessExit run_process(const std::string& exe, const std::vector<std::string>& args,
                        const std::filesystem::path& log);

}  // namespace cubedagger::study
