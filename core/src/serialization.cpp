#include "cubedagger/serialization.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "cubedagger/file_io.hpp"

namespace cubedagger {

namespace {

constexpr char kMagic[8] = {'C', 'D', 'A', 'G', 'P', 'O', 'L', '1'};
constexpr std::size_t kHeaderSize = 8 + 4 + 8;   // magic, version, payload size
constexpr std::size_t kTrailerSize = 4;          // CRC-32
constexpr std::int64_t kMaxPolicyDim = 1 << 20;  // any one state, action, head or layer size
// Largest policy file load_policy_file reads (a policy at the paper's largest size is ~1 MB).
constexpr std::uint64_t kMaxPolicyFileBytes = std::uint64_t(1) << 30;

// Little-endian writer and bounds-checked reader of the payload.
class Writer {
 public:
  std::vector<std::uint8_t> bytes;
  template <class T>
  void put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the format is little-endian, as is every supported host
    bytes.insert(bytes.end(), b, b + sizeof(T));
  }
  void put_floats(const float* p, std::size_t n) {
    const auto* b = reinterpret_cast<const std::uint8_t*>(p);
    bytes.insert(bytes.end(), b, b + n * sizeof(float));
  }
  void put_string(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
  }
};

class Reader {
 public:
  Reader(const std::uint8_t* p, std::size_t n, const std::string& origin)
      : p_(p), n_(n), origin_(origin) {}
  template <class T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + o_, sizeof(T));
    o_ += sizeof(T);
    return v;
  }
  void get_floats(float* dst, std::size_t n) {
    if (n > (n_ - o_) / sizeof(float)) corrupt("a parameter block runs past the end");
    std::memcpy(dst, p_ + o_, n * sizeof(float));
    o_ += n * sizeof(float);
  }
  std::string get_string() {
    const auto len = get<std::uint32_t>();
    need(len);
    std::string s(reinterpret_cast<const char*>(p_ + o_), len);
    o_ += len;
    return s;
  }
  std::size_t remaining() const { return n_ - o_; }
  [[noreturn]] void corrupt(const std::string& what) const {
    throw std::runtime_error("policy file '" + origin_ + "' is corrupt (" + what +
                             ") although its checksum matches; it was written by a faulty "
                             "program. Use another copy or retrain the policy");
  }

 private:
  void need(std::size_t k) const {
    if (k > n_ - o_) corrupt("a field runs past the end of the payload");
  }
  const std::uint8_t* p_;
  std::size_t n_, o_ = 0;
  const std::string& origin_;
};

std::string errno_text() { return std::strerror(errno); }

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t seed) {
  // zlib's CRC-32 (IEEE 802.3); a running value continues with the next range like `seed`.
  return std::uint32_t(::crc32_z(seed, static_cast<const Bytef*>(data), size));
}

std::vector<std::uint8_t> encode_policy(const PolicyFile& file) {
  const EnsemblePolicy& pol = file.policy;
  const PolicyConfig& c = pol.config();
  if (pol.layers().empty())
    throw std::invalid_argument("cannot encode an empty (default-constructed) policy");
  Writer w;
  w.put_string(file.method);
  w.put<std::int64_t>(file.episodes);
  w.put<std::int32_t>(c.state_dim);
  w.put<std::int32_t>(c.action_dim);
  w.put<std::int32_t>(c.heads);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(c.hidden.size()));
  for (int h : c.hidden) w.put<std::int32_t>(h);
  w.put<std::uint8_t>(static_cast<std::uint8_t>(c.activation));
  w.put<float>(c.log_scale_min);
  w.put<float>(c.log_scale_max);
  w.put<float>(pol.slack_domain());
  w.put_floats(pol.input_mean().data(), static_cast<std::size_t>(pol.input_mean().size()));
  w.put_floats(pol.input_inv_std().data(), static_cast<std::size_t>(pol.input_inv_std().size()));
  w.put<std::uint32_t>(static_cast<std::uint32_t>(pol.layers().size()));
  for (const auto& l : pol.layers()) {
    w.put<std::uint32_t>(static_cast<std::uint32_t>(l.weight.rows()));
    w.put<std::uint32_t>(static_cast<std::uint32_t>(l.weight.cols()));
    w.put_floats(l.weight.data(), static_cast<std::size_t>(l.weight.size()));
    w.put_floats(l.bias.data(), static_cast<std::size_t>(l.bias.size()));
  }
  w.put<std::uint64_t>(file.optimizer_state.size());
  for (double v : file.optimizer_state) w.put<double>(v);

  const std::vector<std::uint8_t>& payload = w.bytes;
  Writer out;
  out.bytes.reserve(kHeaderSize + payload.size() + kTrailerSize);
  out.bytes.insert(out.bytes.end(), kMagic, kMagic + 8);
  out.put<std::uint32_t>(kPolicyFormatVersion);
  out.put<std::uint64_t>(payload.size());
  out.bytes.insert(out.bytes.end(), payload.begin(), payload.end());
  out.put<std::uint32_t>(crc32(payload.data(), payload.size()));
  return std::move(out.bytes);
}

namespace {

// The payload a policy file's envelope holds.
struct Payload {
  const std::uint8_t* data;
  std::size_t size;
};

// Checks the envelope (magic, header, version, exact length, CRC-32) and returns its payload.
Payload open_envelope(const std::vector<std::uint8_t>& bytes, const std::string& origin) {
  const std::string where = "policy file '" + origin + "'";
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 8) != 0)
    throw std::runtime_error(where +
                             " is not a CubeDAgger policy (its first bytes are not \"CDAGPOL1\"); "
                             "choose a policy file saved by CubeDAgger Studio");
  if (bytes.size() < kHeaderSize)
    throw std::runtime_error(where + " is truncated (" + std::to_string(bytes.size()) +
                             " bytes, the header alone needs " + std::to_string(kHeaderSize) +
                             "); the copy is incomplete: copy it again or retrain");
  std::uint32_t version;
  std::uint64_t payload_size;
  std::memcpy(&version, bytes.data() + 8, 4);
  std::memcpy(&payload_size, bytes.data() + 12, 8);
  if (version != kPolicyFormatVersion)
    throw std::runtime_error(where + " uses format version " + std::to_string(version) +
                             ", but this build reads version " +
                             std::to_string(kPolicyFormatVersion) +
                             "; open it with the CubeDAgger Studio release that wrote it, or "
                             "retrain the policy with this one");
  const std::size_t avail = bytes.size() - kHeaderSize;
  if (payload_size > avail || avail - payload_size < kTrailerSize)
    throw std::runtime_error(where + " is truncated (" + std::to_string(bytes.size()) +
                             " bytes, the header announces " +
                             std::to_string(kHeaderSize + payload_size + kTrailerSize) +
                             "); the copy is incomplete: copy it again or retrain");
  if (avail - payload_size > kTrailerSize)
    throw std::runtime_error(where + " has " + std::to_string(avail - payload_size - kTrailerSize) +
                             " unexpected bytes after its checksum; it is damaged: use another "
                             "copy or retrain");
  const std::uint8_t* payload = bytes.data() + kHeaderSize;
  std::uint32_t stored_crc;
  std::memcpy(&stored_crc, payload + payload_size, 4);
  const std::uint32_t crc = crc32(payload, static_cast<std::size_t>(payload_size));
  if (crc != stored_crc)
    throw std::runtime_error(where +
                             " is corrupted (checksum mismatch); the file was damaged on "
                             "disk or in transfer: use another copy or retrain");
  return {payload, static_cast<std::size_t>(payload_size)};
}

// The policy's configuration fields, in payload order.
PolicyConfig read_config(Reader& r) {
  PolicyConfig c;
  c.state_dim = r.get<std::int32_t>();
  c.action_dim = r.get<std::int32_t>();
  c.heads = r.get<std::int32_t>();
  const auto n_hidden = r.get<std::uint32_t>();
  if (n_hidden > 64) r.corrupt("implausible number of hidden layers");
  c.hidden.resize(n_hidden);
  for (auto& h : c.hidden) h = r.get<std::int32_t>();
  const auto act = r.get<std::uint8_t>();
  if (act > static_cast<std::uint8_t>(Activation::kSilu)) r.corrupt("unknown activation");
  c.activation = static_cast<Activation>(act);
  c.log_scale_min = r.get<float>();
  c.log_scale_max = r.get<float>();
  return c;
}

// Bound every size before allocating anything: each dimension, then the exact number of floats
// the configuration needs against the bytes that are left (so a policy never allocates more
// than its file holds); then the configuration's own checks.
void check_config_sizes(const Reader& r, const PolicyConfig& c) {
  auto dim_ok = [](std::int64_t v) { return v > 0 && v <= kMaxPolicyDim; };
  if (!dim_ok(c.state_dim) || !dim_ok(c.action_dim) || !dim_ok(c.heads))
    r.corrupt("implausible sizes: state_dim " + std::to_string(c.state_dim) + ", action_dim " +
              std::to_string(c.action_dim) + ", heads " + std::to_string(c.heads) +
              " (each must be 1.." + std::to_string(kMaxPolicyDim) + ")");
  for (std::size_t i = 0; i < c.hidden.size(); ++i)
    if (!dim_ok(c.hidden[i]))
      r.corrupt("hidden layer " + std::to_string(i) + " has an implausible size " +
                std::to_string(c.hidden[i]));
  // In double: exact up to 2^53, far above any size that passes the test below.
  const double S = c.state_dim, A = c.action_dim, K = c.heads;
  double floats = 2 * S, fan_in = S;
  for (int h : c.hidden) {
    floats += double(h) * fan_in + h;
    fan_in = h;
  }
  floats += 2 * K * A * (fan_in + 1) + 2 * A * (fan_in + 1);
  const double layer_headers = 4.0 + 8.0 * double(c.hidden.size() + 3);
  if (floats * sizeof(float) + layer_headers > double(r.remaining()))
    r.corrupt("its sizes need " + std::to_string(floats) + " parameters, more than the " +
              std::to_string(r.remaining()) + " bytes that follow hold");
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    r.corrupt(e.what());
  }
}

// The input normalisation's mean and inverse standard deviation.
void read_input_normalization(Reader& r, EnsemblePolicy& policy, int state_dim) {
  VecF mean(state_dim), inv_std(state_dim);
  r.get_floats(mean.data(), static_cast<std::size_t>(state_dim));
  r.get_floats(inv_std.data(), static_cast<std::size_t>(state_dim));
  policy.set_input_normalization(mean, inv_std);
}

// Each layer's weights and biases, its stored shape checked against the configuration's.
void read_layers(Reader& r, EnsemblePolicy& policy) {
  const auto n_layers = r.get<std::uint32_t>();
  auto& layers = policy.layers();
  if (n_layers != layers.size())
    r.corrupt("it stores " + std::to_string(n_layers) + " layers, its configuration needs " +
              std::to_string(layers.size()));
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto rows = r.get<std::uint32_t>();
    const auto cols = r.get<std::uint32_t>();
    if (rows != layers[i].weight.rows() || cols != layers[i].weight.cols())
      r.corrupt("layer " + std::to_string(i) + " is " + std::to_string(rows) + " x " +
                std::to_string(cols) + ", its configuration needs " +
                std::to_string(layers[i].weight.rows()) + " x " +
                std::to_string(layers[i].weight.cols()));
    r.get_floats(layers[i].weight.data(), static_cast<std::size_t>(layers[i].weight.size()));
    r.get_floats(layers[i].bias.data(), static_cast<std::size_t>(layers[i].bias.size()));
  }
}

// The optimiser state, the payload's last field.
std::vector<double> read_optimizer_state(Reader& r) {
  const auto n_opt = r.get<std::uint64_t>();
  if (n_opt > r.remaining() / sizeof(double)) r.corrupt("the optimiser state runs past the end");
  std::vector<double> state(static_cast<std::size_t>(n_opt));
  for (auto& v : state) v = r.get<double>();
  return state;
}

}  // namespace

PolicyFile decode_policy(const std::vector<std::uint8_t>& bytes, const std::string& origin) {
  const Payload payload = open_envelope(bytes, origin);
  Reader r(payload.data, payload.size, origin);
  PolicyFile f;
  f.method = r.get_string();
  f.episodes = r.get<std::int64_t>();
  const PolicyConfig c = read_config(r);
  const float slack = r.get<float>();
  check_config_sizes(r, c);
  f.policy = EnsemblePolicy(c, 0);
  read_input_normalization(r, f.policy, c.state_dim);
  f.policy.set_slack_domain(slack);
  read_layers(r, f.policy);
  f.optimizer_state = read_optimizer_state(r);
  if (r.remaining() != 0)
    r.corrupt(std::to_string(r.remaining()) + " bytes are left over after the last field");
  return f;
}

std::string write_failure_advice(int err, const std::string& folder) {
  switch (err) {
    case ENOSPC:
    case EDQUOT:
      return "the disk is full. Free some space on that disk or choose another folder";
    case EROFS:
    case EACCES:
    case EPERM:
      return "the folder '" + folder +
             "' is read-only. Choose a writable folder, or make it writable (remount the disk "
             "read-write, fix its permissions)";
    case EIO:
      return "the disk reported an I/O error; it may be failing. Copy your files to another "
             "disk, check this one (dmesg, smartctl) and save to another disk";
    case ENOENT:
      return "the folder '" + folder + "' does not exist. Create it or choose another folder";
    default:
      return std::strerror(err);
  }
}

void write_file_atomic(const std::string& path, const void* data, std::size_t size,
                       const std::string& what) {
  std::string dir = ".";
  if (const auto slash = path.find_last_of('/'); slash != std::string::npos)
    dir = slash == 0 ? "/" : path.substr(0, slash);
  auto fail = [&](const std::string& step, int err) {
    throw std::runtime_error("cannot save " + what + " '" + path + "': " + step + " failed (" +
                             std::strerror(err) + "): " + write_failure_advice(err, dir) +
                             ". The previous file, if any, is unchanged.");
  };
  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) fail("creating a temporary file", errno);
  const std::string tmp(name.data());
  auto fail_open = [&](const std::string& step) {
    const int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    fail(step, err);
  };
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, bytes + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail_open("writing");
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, 0644) != 0) fail_open("setting permissions");
  if (::fsync(fd) != 0) fail_open("flushing to disk");
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    fail("closing", err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    fail("renaming the temporary file into place", err);
  }
  // Make the rename itself durable.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void save_policy_file(const std::string& path, const PolicyFile& file) {
  const std::vector<std::uint8_t> bytes = encode_policy(file);
  write_file_atomic(path, bytes.data(), bytes.size(), "policy file");
}

PolicyFile load_policy_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw std::runtime_error("cannot open policy file '" + path + "' (" + errno_text() +
                             "); check the path and that the file is readable");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0 || static_cast<std::uint64_t>(size) > kMaxPolicyFileBytes)
    throw std::runtime_error("policy file '" + path + "' is " + std::to_string(size) +
                             " bytes, more than any policy this build writes (at most " +
                             std::to_string(kMaxPolicyFileBytes >> 20) +
                             " MiB); it is not a policy file or it is damaged");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (in.gcount() != size) in.setstate(std::ios::badbit);
  if (in.bad())
    throw std::runtime_error("cannot read policy file '" + path + "' (" + errno_text() +
                             "); check the disk and the file's permissions");
  return decode_policy(bytes, path);
}

}  // namespace cubedagger
