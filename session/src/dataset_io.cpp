#include "cubedagger/session/dataset_io.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <stdexcept>

#include "cubedagger/file_io.hpp"
#include "cubedagger/serialization.hpp"

namespace cubedagger::session {
namespace {

constexpr char kMagic[8] = {'C', 'D', 'A', 'G', 'D', 'A', 'T', '1'};

template <typename T>
void put(std::vector<std::uint8_t>& out, const T& v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}

template <typename T>
T get(const std::vector<std::uint8_t>& in, std::size_t& pos, const std::string& path) {
  if (pos + sizeof(T) > in.size()) {
    throw std::runtime_error("dataset file '" + path + "' is truncated: save the dataset again");
  }
  T v;
  std::memcpy(&v, in.data() + pos, sizeof(T));
  pos += sizeof(T);
  return v;
}

}  // namespace

void save_dataset(const std::string& path, const Dataset& dataset, std::int64_t rows) {
  const std::int64_t n = rows < 0 ? dataset.size() : std::min(rows, dataset.size());
  const int sd = dataset.state_dim(), ad = dataset.action_dim();
  std::vector<std::uint8_t> body;
  body.reserve(24 + static_cast<std::size_t>(n) * static_cast<std::size_t>(sd + ad) * 4);
  put(body, kDatasetFormatVersion);
  put(body, sd);
  put(body, ad);
  put(body, n);
  for (std::int64_t i = 0; i < n; ++i) {
    const auto* s = reinterpret_cast<const std::uint8_t*>(dataset.state_row(i));
    body.insert(body.end(), s, s + sizeof(float) * static_cast<std::size_t>(sd));
    const auto* a = reinterpret_cast<const std::uint8_t*>(dataset.action_row(i));
    body.insert(body.end(), a, a + sizeof(float) * static_cast<std::size_t>(ad));
  }
  const std::uint32_t crc = crc32(body.data(), body.size());
  std::vector<std::uint8_t> file(kMagic, kMagic + sizeof(kMagic));
  file.insert(file.end(), body.begin(), body.end());
  put(file, crc);
  write_file_atomic(path, file.data(), file.size(), "dataset file");
}

DatasetRows load_dataset(const std::string& path, int state_dim, int action_dim) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open dataset file '" + path + "': check the path");
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  f.seekg(0, std::ios::beg);
  if (size < 0 || static_cast<std::uint64_t>(size) > kMaxDatasetFileBytes)
    throw std::runtime_error("dataset file '" + path + "' is " + std::to_string(size) +
                             " bytes, more than this build reads (" +
                             std::to_string(kMaxDatasetFileBytes >> 20) +
                             " MiB): it is not a dataset file or it is damaged");
  std::vector<std::uint8_t> all(static_cast<std::size_t>(size));
  f.read(reinterpret_cast<char*>(all.data()), size);
  if (f.gcount() != size)
    throw std::runtime_error("cannot read dataset file '" + path + "': " + std::strerror(errno));
  return decode_dataset(all, path, state_dim, action_dim);
}

DatasetRows decode_dataset(const std::vector<std::uint8_t>& all, const std::string& path,
                           int state_dim, int action_dim) {
  if (all.size() < sizeof(kMagic) + 4 || std::memcmp(all.data(), kMagic, sizeof(kMagic)) != 0) {
    throw std::runtime_error("'" + path +
                             "' is not a CubeDAgger dataset file (wrong magic): choose a file "
                             "saved with 'Save dataset'");
  }
  std::vector<std::uint8_t> body(all.begin() + sizeof(kMagic), all.end() - 4);
  std::uint32_t crc = 0;
  std::memcpy(&crc, all.data() + all.size() - 4, 4);
  std::size_t pos = 0;
  const auto version = get<std::uint32_t>(body, pos, path);
  if (version != kDatasetFormatVersion) {
    throw std::runtime_error("dataset file '" + path + "' has format version " +
                             std::to_string(version) + ", this program reads version " +
                             std::to_string(kDatasetFormatVersion) +
                             ": use a matching release of CubeDAgger Studio");
  }
  DatasetRows r;
  r.state_dim = get<int>(body, pos, path);
  r.action_dim = get<int>(body, pos, path);
  r.rows = get<std::int64_t>(body, pos, path);
  // Bound every size before multiplying or allocating: the rows must fit in the bytes present.
  constexpr int kMaxDim = 1 << 20;
  if (r.state_dim <= 0 || r.action_dim <= 0 || r.rows < 0 || r.state_dim > kMaxDim ||
      r.action_dim > kMaxDim) {
    throw std::runtime_error("dataset file '" + path + "' has an invalid header: it is corrupted");
  }
  const std::size_t row_bytes = static_cast<std::size_t>(r.state_dim + r.action_dim) * 4;
  const std::size_t have = body.size() - pos;
  const std::size_t expected = static_cast<std::uint64_t>(r.rows) <= have / row_bytes
                                   ? static_cast<std::size_t>(r.rows) * row_bytes
                                   : std::numeric_limits<std::size_t>::max();
  if (have != expected) {
    throw std::runtime_error("dataset file '" + path + "' is truncated (" + std::to_string(have) +
                             " data bytes for " + std::to_string(r.rows) +
                             " rows): save the dataset again");
  }
  if (crc32(body.data(), body.size()) != crc) {
    throw std::runtime_error("dataset file '" + path +
                             "' is corrupted (checksum mismatch): save the dataset again");
  }
  if ((state_dim > 0 && state_dim != r.state_dim) ||
      (action_dim > 0 && action_dim != r.action_dim)) {
    throw std::runtime_error("dataset file '" + path + "' holds states of " +
                             std::to_string(r.state_dim) + " and actions of " +
                             std::to_string(r.action_dim) + " dimensions, the session uses " +
                             std::to_string(state_dim) + " and " + std::to_string(action_dim) +
                             ": load it into a session of the same task");
  }
  r.states.resize(static_cast<std::size_t>(r.rows) * static_cast<std::size_t>(r.state_dim));
  r.actions.resize(static_cast<std::size_t>(r.rows) * static_cast<std::size_t>(r.action_dim));
  std::vector<float> arow(static_cast<std::size_t>(r.action_dim));
  for (std::int64_t i = 0; i < r.rows; ++i) {
    std::memcpy(r.states.data() + i * r.state_dim, body.data() + pos,
                4 * static_cast<std::size_t>(r.state_dim));
    pos += 4 * static_cast<std::size_t>(r.state_dim);
    std::memcpy(arow.data(), body.data() + pos, 4 * static_cast<std::size_t>(r.action_dim));
    pos += 4 * static_cast<std::size_t>(r.action_dim);
    for (int j = 0; j < r.action_dim; ++j)
      r.actions[static_cast<std::size_t>(i * r.action_dim + j)] = arow[static_cast<std::size_t>(j)];
  }
  return r;
}

void append_rows(const DatasetRows& rows, Dataset& dataset) {
  if (rows.state_dim != dataset.state_dim() || rows.action_dim != dataset.action_dim()) {
    throw std::runtime_error(
        "dataset sizes differ (" + std::to_string(rows.state_dim) + "/" +
        std::to_string(rows.action_dim) + " vs " + std::to_string(dataset.state_dim()) + "/" +
        std::to_string(dataset.action_dim()) + "): load it into a session of the same task");
  }
  for (std::int64_t i = 0; i < rows.rows; ++i) {
    dataset.append(rows.states.data() + i * rows.state_dim,
                   rows.actions.data() + i * rows.action_dim);
  }
}

}  // namespace cubedagger::session
