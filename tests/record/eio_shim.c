// Fault injection for the tests: an LD_PRELOAD library that makes writes to chosen files fail
// with EIO, as a dying disk does. CUBEDAGGER_EIO_PATH names a substring of the files' paths
// (e.g. "s.cdsession" also matches its -wal); CUBEDAGGER_EIO_AFTER is how many writes to them
// succeed first (default 0). write, pwrite, pwrite64, writev, fsync and fdatasync are covered.

#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/uio.h>
#include <unistd.h>

static atomic_long g_writes;

// True when `fd` is one of the chosen files and its quota of good writes is spent.
static int should_fail(int fd) {
  const char* want = getenv("CUBEDAGGER_EIO_PATH");
  if (!want || !*want || fd < 0) return 0;
  char link[64], target[4096];
  snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  const ssize_t n = readlink(link, target, sizeof target - 1);
  if (n <= 0) return 0;
  target[n] = '\0';
  if (!strstr(target, want)) return 0;
  const char* after = getenv("CUBEDAGGER_EIO_AFTER");
  const long limit = after ? atol(after) : 0;
  return atomic_fetch_add(&g_writes, 1) >= limit;
}

// The next definition of `name` (libc's), looked up once. POSIX's idiom for a function pointer
// from dlsym.
#define REAL(name, ret, ...)      \
  typedef ret (*name##_fn)(__VA_ARGS__); \
  static name##_fn real_##name;   \
  if (!real_##name) *(void**)(&real_##name) = dlsym(RTLD_NEXT, #name)

ssize_t write(int fd, const void* buf, size_t n) {
  REAL(write, ssize_t, int, const void*, size_t);
  if (should_fail(fd)) {
    errno = EIO;
    return -1;
  }
  return real_write(fd, buf, n);
}

ssize_t pwrite(int fd, const void* buf, size_t n, off_t off) {
  REAL(pwrite, ssize_t, int, const void*, size_t, off_t);
  if (should_fail(fd)) {
    errno = EIO;
    return -1;
  }
  return real_pwrite(fd, buf, n, off);
}

ssize_t pwrite64(int fd, const void* buf, size_t n, off64_t off) {
  REAL(pwrite64, ssize_t, int, const void*, size_t, off64_t);
  if (should_fail(fd)) {
    errno = EIO;
    return -1;
  }
  return real_pwrite64(fd, buf, n, off);
}

ssize_t writev(int fd, const struct iovec* iov, int count) {
  REAL(writev, ssize_t, int, const struct iovec*, int);
  if (should_fail(fd)) {
    errno = EIO;
    return -1;
  }
  return real_writev(fd, iov, count);
}

int fsync(int fd) {
  REAL(fsync, int, int);
  if (should_fail(fd)) {
    errno = EIO;
    return -1;
  }
  return real_fsync(fd);
}

int fdatasync(int fd) {
  REAL(fdatasync, int, int);
  if (should_fail(fd)) {
    errno = EIO;
    return -1;
  }
  return real_fdatasync(fd);
}
