#pragma once
// Files of aggregated datasets {(s, a)}, so that an operator can keep the demonstrations of a
// session and continue teaching later. Layout: 8-byte magic "CDAGDAT1", u32 format version,
// i32 |S|, i32 |A|, i64 rows, rows x (|S| + |A|) float32 (state then action), u32 CRC-32 of
// everything after the magic. Refused with a std::runtime_error naming the file and the problem
// when truncated, corrupted, of another version, or of other sizes than expected.

#include <cstdint>
#include <string>
#include <vector>

#include "cubedagger/dataset.hpp"

namespace cubedagger::session {

inline constexpr std::uint32_t kDatasetFormatVersion = 1;

/// Rows read from a dataset file, ready to be appended to an engine's dataset.
struct DatasetRows {
  int state_dim = 0, action_dim = 0;
  std::int64_t rows = 0;
  std::vector<float> states;    ///< rows x state_dim
  std::vector<double> actions;  ///< rows x action_dim
};

/// Write the first `rows` rows of `dataset` (all when negative) atomically (temporary file and
/// rename). Safe while the control loop appends: rows already appended never move.
void save_dataset(const std::string& path, const Dataset& dataset, std::int64_t rows = -1);
/// Read a dataset file; `state_dim` / `action_dim` > 0 are checked against the file's sizes.
DatasetRows load_dataset(const std::string& path, int state_dim = 0, int action_dim = 0);
/// The same from the file's bytes (`path` names it in messages). Every size is bounded by the
/// bytes present before anything is allocated.
DatasetRows decode_dataset(const std::vector<std::uint8_t>& bytes, const std::string& path,
                           int state_dim = 0, int action_dim = 0);
/// Largest dataset file load_dataset reads.
inline constexpr std::uint64_t kMaxDatasetFileBytes = std::uint64_t(4) << 30;
/// Append rows to a dataset (sizes must match).
void append_rows(const DatasetRows& rows, Dataset& dataset);

}  // namespace cubedagger::session
