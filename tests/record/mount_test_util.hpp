#pragma once
// Real disk faults for the recording tests: a private mount namespace for the test process, and
// mounts inside it (a small tmpfs for a full disk, a read-only bind mount for a read-only folder;
// chmod does not stop root). Nothing outside the test process sees them.

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace cubedagger::record::test {

// Enters a private mount namespace once, before any test runs (while the process has a single
// thread, as unshare(CLONE_NEWNS) needs).
class MountNamespace : public ::testing::Environment {
 public:
  void SetUp() override {
    if (::unshare(CLONE_NEWNS) != 0) {
      error_ = std::string("unshare(CLONE_NEWNS) failed: ") + std::strerror(errno);
      return;
    }
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      error_ = std::string("making / private failed: ") + std::strerror(errno);
      return;
    }
    ok_ = true;
  }
  static bool ok() { return ok_; }
  static const std::string& error() { return error_; }

 private:
  static inline bool ok_ = false;
  static inline std::string error_;
};
[[maybe_unused]] inline auto* const kMountNamespace =
    ::testing::AddGlobalTestEnvironment(new MountNamespace);

#define REQUIRE_MOUNTS()                                                       \
  if (!::cubedagger::record::test::MountNamespace::ok())                       \
  GTEST_SKIP() << "needs root (CAP_SYS_ADMIN) for a private mount namespace: " \
               << ::cubedagger::record::test::MountNamespace::error()

// A mount on `dir` for the scope of the object.
class Mount {
 public:
  /// A filesystem of type `fstype` (e.g. "tmpfs" with options "size=1m").
  Mount(const std::string& dir, const char* fstype, const char* options) : dir_(dir) {
    if (::mount(fstype, dir.c_str(), fstype, 0, options) != 0)
      throw std::runtime_error(std::string("mount failed: ") + std::strerror(errno));
  }
  /// A read-only bind mount of `dir` onto itself.
  explicit Mount(const std::string& dir) : dir_(dir) {
    if (::mount(dir.c_str(), dir.c_str(), nullptr, MS_BIND, nullptr) != 0 ||
        ::mount(nullptr, dir.c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY, nullptr) != 0)
      throw std::runtime_error(std::string("read-only bind mount failed: ") + std::strerror(errno));
  }
  ~Mount() { ::umount2(dir_.c_str(), MNT_DETACH); }
  Mount(const Mount&) = delete;
  Mount& operator=(const Mount&) = delete;

 private:
  std::string dir_;
};

}  // namespace cubedagger::record::test
