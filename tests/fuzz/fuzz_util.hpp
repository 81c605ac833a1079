#pragma once
// Shared by the fuzz targets: each defines LLVMFuzzerTestOneInput (libFuzzer's entry point).
// Without libFuzzer, replay_main.cpp calls it on every file of the seed corpus.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace cubedagger::fuzz {

/// Decoders must refuse malformed input with an exception; anything else (a crash, a hang, an
/// allocation beyond the stated limits) is what the fuzzer finds.
template <typename Fn>
void expect_clean(Fn fn) {
  try {
    fn();
  } catch (const std::exception&) {
    // A clear refusal: fine. (std::bad_alloc is a std::exception too, but libFuzzer's
    // -malloc_limit_mb reports an oversized allocation before it could be thrown.)
  }
}

/// The input as a file (the file decoders take paths), removed at the end of the scope.
class TempFile {
 public:
  TempFile(const std::uint8_t* data, std::size_t size, const char* suffix) {
    const char* dir = std::getenv("TMPDIR");
    std::string tmpl = std::string(dir && *dir ? dir : "/tmp") + "/cubedagger-fuzz-XXXXXX" + suffix;
    std::vector<char> name(tmpl.begin(), tmpl.end());
    name.push_back('\0');
    const int fd = ::mkstemps(name.data(), static_cast<int>(std::string(suffix).size()));
    if (fd < 0) return;
    path_ = name.data();
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::write(fd, data + done, size - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    ::close(fd);
  }
  ~TempFile() {
    if (!path_.empty()) {
      ::unlink(path_.c_str());
      for (const char* extra : {"-wal", "-shm", "-journal", ".lock"})
        ::unlink((path_ + extra).c_str());
    }
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }
  bool ok() const { return !path_.empty(); }

 private:
  std::string path_;
};

}  // namespace cubedagger::fuzz
