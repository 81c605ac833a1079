#pragma once
// Writing files so that a failure never loses the previous one and always says what to do.

#include <cstddef>
#include <string>

namespace cubedagger {

/// Write `size` bytes to `path` atomically (temporary file in the same folder, fsync, rename).
/// On failure (full disk, read-only folder, I/O error) throws std::runtime_error naming `what`
/// and `path`, the cause and the fix; the previous file is left as it was.
void write_file_atomic(const std::string& path, const void* data, std::size_t size,
                       const std::string& what);
/// What to do about a failed write with errno `err` in `folder` (a sentence without a period).
std::string write_failure_advice(int err, const std::string& folder);

}  // namespace cubedagger
