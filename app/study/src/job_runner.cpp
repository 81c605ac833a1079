#include "cubedagger/study/job_runner.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace cubedagger::study {

std::vector<JobFailure> run_jobs(
    std::size_t count, int at_once, const std::function<std::string(std::size_t)>& job,
    const std::function<void(std::size_t, const std::string&)>& on_finished) {
  std::mutex mutex;  // guards everything below and the calls of on_finished
  std::size_t next = 0;
  std::exception_ptr thrown;
  std::vector<JobFailure> failures;
  auto worker = [&] {
    for (;;) {
      std::size_t k = 0;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (next >= count || thrown) return;
        k = next++;
      }
      std::string why;
      try {
        why = job(k);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!thrown) thrown = std::current_exception();
        return;
      }
      std::lock_guard<std::mutex> lock(mutex);
      if (!why.empty()) failures.push_back({k, why});
      if (on_finished) on_finished(k, why);
    }
  };
  const std::size_t threads_wanted =
      std::min<std::size_t>(std::size_t(std::max(1, at_once)), count);
  std::vector<std::thread> threads;
  threads.reserve(threads_wanted);
  for (std::size_t i = 0; i < threads_wanted; ++i) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (thrown) std::rethrow_exception(thrown);
  return failures;
}

ProcessExit run_process(const std::string& exe, const std::vector<std::string>& args,
                        const std::filesystem::path& log) {
  std::filesystem::create_directories(log.parent_path());
  std::vector<std::string> argv_s{exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, STDIN_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw std::runtime_error("cannot start " + exe + ": " + std::strerror(rc));
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR)
      throw std::runtime_error("waitpid failed: " + std::string(std::strerror(errno)));
  }
  ProcessExit x;
  if (WIFEXITED(status)) x.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) x.signal = WTERMSIG(status);
  return x;
}

}  // namespace cubedagger::study
