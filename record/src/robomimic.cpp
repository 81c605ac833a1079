#include "cubedagger/record/robomimic.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>

#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_config.hpp"

namespace cubedagger::record {
namespace {

// Owns one HDF5 identifier.
class H5Id {
 public:
  H5Id() = default;
  H5Id(hid_t id, herr_t (*closer)(hid_t)) : id_(id), closer_(closer) {}
  ~H5Id() { reset(); }
  H5Id(H5Id&& o) noexcept : id_(o.id_), closer_(o.closer_) { o.id_ = -1; }
  H5Id& operator=(H5Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      closer_ = o.closer_;
      o.id_ = -1;
    }
    return *this;
  }
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  void reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = -1;
  }
  hid_t get() const { return id_; }
  /// Give up ownership (the caller closes it).
  hid_t release() {
    hid_t id = id_;
    id_ = -1;
    return id;
  }
  bool valid() const { return id_ >= 0; }
  operator hid_t() const { return id_; }  // NOLINT

 private:
  hid_t id_ = -1;
  herr_t (*closer_)(hid_t) = nullptr;
};

// HDF5 prints its error stack to stderr by default; our messages say what went wrong instead.
void quiet_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

[[noreturn]] void write_failure(const std::string& path, const std::string& what) {
  const int err = errno;
  std::string msg = "cannot write robomimic file '" + path + "': " + what;
  if (err == ENOSPC || err == EDQUOT)
    throw SessionError(SessionErrorKind::kDiskFull,
                       msg +
                           ": the disk is full. Free some space or export to another folder; "
                           "an existing file of that name was left as it was.");
  if (err == EROFS || err == EACCES || err == EPERM)
    throw SessionError(SessionErrorKind::kReadOnly,
                       msg +
                           ": the folder is read-only. Export to a writable folder; an "
                           "existing file of that name was left as it was.");
  throw SessionError(SessionErrorKind::kIo,
                     msg + (err ? std::string(" (") + std::strerror(err) + ")" : std::string()) +
                         ". An existing file of that name was left as it was.");
}

void write_string_attr(hid_t obj, const char* name, const std::string& value) {
  H5Id type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id attr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const char* p = value.c_str();
  if (!attr.valid() || H5Awrite(attr, type, &p) < 0)
    throw std::runtime_error(std::string("attribute ") + name);
}

void write_int_attr(hid_t obj, const char* name, std::int64_t value) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id attr(H5Acreate2(obj, name, H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid() || H5Awrite(attr, H5T_NATIVE_INT64, &value) < 0)
    throw std::runtime_error(std::string("attribute ") + name);
}

void write_double_attr(hid_t obj, const char* name, double value) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id attr(H5Acreate2(obj, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid() || H5Awrite(attr, H5T_NATIVE_DOUBLE, &value) < 0)
    throw std::runtime_error(std::string("attribute ") + name);
}

// A 1-D (cols == 0) or 2-D dataset.
void write_dataset(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, const void* data,
                   hsize_t rows, hsize_t cols) {
  hsize_t dims[2] = {rows, cols};
  H5Id space(H5Screate_simple(cols ? 2 : 1, dims, nullptr), H5Sclose);
  H5Id ds(H5Dcreate2(loc, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) throw std::runtime_error(std::string("dataset ") + name);
  if (rows > 0 && H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw std::runtime_error(std::string("dataset ") + name);
}

// A 2-D dataset that may have no columns (robomimic's placeholder `states`).
void write_empty_columns(hid_t loc, const char* name, hsize_t rows) {
  hsize_t dims[2] = {rows, 0};
  H5Id space(H5Screate_simple(2, dims, nullptr), H5Sclose);
  H5Id ds(H5Dcreate2(loc, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
          H5Dclose);
  if (!ds.valid()) throw std::runtime_error(std::string("dataset ") + name);
}

// A 1-D dataset of fixed-length byte strings, as numpy's dtype 'S' (robomimic's filter keys).
void write_names(hid_t loc, const char* name, const std::vector<std::string>& names) {
  std::size_t width = 1;
  for (const std::string& n : names) width = std::max(width, n.size());
  std::vector<char> packed(names.size() * width, '\0');
  for (std::size_t i = 0; i < names.size(); ++i)
    std::copy(names[i].begin(), names[i].end(), packed.begin() + std::ptrdiff_t(i * width));
  H5Id type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, width);
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  hsize_t dims[1] = {names.size()};
  H5Id space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  H5Id ds(H5Dcreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) throw std::runtime_error(std::string("dataset ") + name);
  if (!names.empty() && H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, packed.data()) < 0)
    throw std::runtime_error(std::string("dataset ") + name);
}

H5Id make_group(hid_t loc, const char* name) {
  H5Id g(H5Gcreate2(loc, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.valid()) throw std::runtime_error(std::string("group ") + name);
  return g;
}

// HDF5 keeps state per process that a failure can leave broken: a file whose close failed (full
// disk, I/O error) is closed again by HDF5's exit handler, which then crashes, and a malformed
// file can crash the library while it is read. So both directions run in a forked child: a crash
// there becomes a clear message here, and the caller's process never holds a broken HDF5 state.
// The child reports "<kind digit><message>" through a pipe and leaves with _exit (no exit
// handlers, so HDF5's cleanup never runs on a failed file). HDF5 also loops forever on some
// malformed files (a damaged global heap under a string attribute): with `limit_s` > 0 a child
// that has not reported within that many seconds is killed and the file refused.
template <typename Fn>
std::string run_in_child(const std::string& path, const std::string& doing, Fn fn,
                         double limit_s = 0) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw SessionError(SessionErrorKind::kIo, "cannot " + doing + " '" + path +
                                                  "': no pipe for the worker (" +
                                                  std::strerror(errno) + ").");
  std::fflush(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw SessionError(SessionErrorKind::kIo, "cannot " + doing + " '" + path +
                                                  "': cannot start the worker (" +
                                                  std::strerror(errno) + ").");
  }
  if (pid == 0) {
    // A worker never outlives its caller (a caller killed while HDF5 loops in the worker).
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(0);  // it died before the line above
    ::close(fds[0]);
    std::string report;
    try {
      report = "-" + fn();
    } catch (const SessionError& e) {
      report = std::to_string(int(e.kind())) + e.what();
    } catch (const std::exception& e) {
      report = std::to_string(int(SessionErrorKind::kIo)) + e.what();
    }
    for (std::size_t done = 0; done < report.size();) {
      const ssize_t n = ::write(fds[1], report.data() + done, report.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      done += std::size_t(n);
    }
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string report;
  char buf[4096];
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  bool timed_out = false;
  while (true) {
    if (limit_s > 0) {
      const double left =
          std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
      pollfd pfd{fds[0], POLLIN, 0};
      const int ready = left > 0 ? ::poll(&pfd, 1, int(std::ceil(left * 1000))) : 0;
      if (ready < 0 && errno == EINTR) continue;
      if (ready == 0) {
        timed_out = true;
        break;
      }
    }
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    report.append(buf, std::size_t(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    char limit[32];
    std::snprintf(limit, sizeof limit, "%.0f", limit_s);
    throw SessionError(SessionErrorKind::kCorrupt,
                       "cannot " + doing + " '" + path +
                           "': the HDF5 library did not finish reading it within " + limit +
                           " s (it loops on this file); the file is malformed or damaged. "
                           "Nothing was changed.");
  }
  if (WIFSIGNALED(status) || report.empty())
    throw SessionError(SessionErrorKind::kCorrupt,
                       "cannot " + doing + " '" + path + "': the HDF5 library crashed (" +
                           (WIFSIGNALED(status) ? std::string(strsignal(WTERMSIG(status)))
                                                : std::string("no report")) +
                           "); the file is malformed or damaged. Nothing was changed.");
  if (report[0] == '-') return report.substr(1);
  const int kind = report[0] - '0';
  throw SessionError(static_cast<SessionErrorKind>(kind), report.substr(1));
}
}  // namespace

namespace {

// What the session's teaching episodes say of it: the task, the method, the sizes, the control
// period and the parameters of the last one that stored them.
struct SessionHeader {
  std::string task, method;
  int S = 0, A = 0;  // state and action dimensions
  double period = 0;
  Json params = Json::object();
};

SessionHeader session_header(const std::vector<EpisodeInfo>& episodes) {
  SessionHeader h;
  for (const EpisodeInfo& e : episodes) {
    if (e.mode != "teach") continue;
    h.task = e.task;
    h.method = e.method;
    h.S = e.state_dim;
    h.A = e.action_dim;
    if (!e.params_json.empty() && e.params_json != "{}") {
      h.params = json_parse(e.params_json, "parameters of episode " + std::to_string(e.episode));
      if (h.params.contains("control_period_s"))
        h.period = json_number(h.params["control_period_s"], "control_period_s");
    }
  }
  return h;
}

// One episode's steps as robomimic's columns (the label is the expert's action where it gave
// one, otherwise the executed action).
struct DemoColumns {
  std::vector<float> states;
  std::vector<double> actions, executed, rewards;
  std::vector<std::int64_t> dones;
  std::vector<std::uint8_t> has_expert;
};

void read_demo(const SessionStore& store, const EpisodeInfo& e, int S, int A, DemoColumns& c) {
  c = DemoColumns{};
  store.for_each_step(e.episode, [&](const StepRow& row) {
    const StepRecord& r = row.record;
    c.states.insert(c.states.end(), r.state.data(), r.state.data() + S);
    const Vec& label = r.has_expert ? r.expert_action : r.executed;
    c.actions.insert(c.actions.end(), label.data(), label.data() + A);
    c.executed.insert(c.executed.end(), r.executed.data(), r.executed.data() + A);
    c.rewards.push_back(row.reward);
    c.dones.push_back(0);
    c.has_expert.push_back(r.has_expert ? 1 : 0);
  });
  if (!c.dones.empty() && e.ended && e.outcome != "interrupted") c.dones.back() = 1;
}

// data/<name>: the episode's observations, next observations, actions and attributes.
void write_demo(const H5Id& data, const std::string& name, const EpisodeInfo& e,
                const DemoColumns& c, int S, int A) {
  const hsize_t rows = c.rewards.size();
  H5Id demo = make_group(data, name.c_str());
  H5Id obs = make_group(demo, "obs");
  write_dataset(obs, "state", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, c.states.data(), rows, hsize_t(S));
  // next_obs[t] = obs[t + 1]; the last step has no recorded successor, so it repeats its own
  // observation (as robomimic's D4RL conversion does); offline RL masks it by `dones`.
  std::vector<float> next_states(c.states.begin() + S, c.states.end());
  next_states.insert(next_states.end(), c.states.end() - S, c.states.end());
  H5Id next_obs = make_group(demo, "next_obs");
  write_dataset(next_obs, "state", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, next_states.data(), rows,
                hsize_t(S));
  // No simulator state to restore (robomimic's `states` are robosuite's MuJoCo states): an
  // N x 0 placeholder, as robomimic documents for datasets from other sources.
  write_empty_columns(demo, "states", rows);
  write_dataset(demo, "actions", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, c.actions.data(), rows,
                hsize_t(A));
  write_dataset(demo, "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, c.rewards.data(), rows, 0);
  write_dataset(demo, "dones", H5T_STD_I64LE, H5T_NATIVE_INT64, c.dones.data(), rows, 0);
  write_dataset(demo, "executed_actions", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, c.executed.data(),
                rows, hsize_t(A));
  write_dataset(demo, "has_expert", H5T_STD_U8LE, H5T_NATIVE_UINT8, c.has_expert.data(), rows, 0);
  write_int_attr(demo, "num_samples", std::int64_t(rows));
  write_int_attr(demo, "cubedagger_episode", e.episode);
  write_string_attr(demo, "method", e.method);
  write_string_attr(demo, "mode", e.mode);
  write_string_attr(demo, "outcome", e.outcome);
  write_double_attr(demo, "score", e.score);
}

// robomimic's filter keys: mask/<mode> lists the demos of each mode (teach, deploy), for
// config.train.hdf5_filter_key.
void write_masks(const H5Id& file, const std::map<std::string, std::vector<std::string>>& masks) {
  H5Id mask = make_group(file, "mask");
  for (const auto& [mode, names] : masks) {
    // A mode is a dataset name: only plain words (a session file may hold anything).
    const bool plain = !mode.empty() && std::all_of(mode.begin(), mode.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    });
    if (plain) write_names(mask, mode.c_str(), names);
  }
}

// The whole file's contents; `failed_part` names the part being written (for the message when
// it fails).
void write_export(const H5Id& file, const SessionStore& store, const ExportOptions& options,
                  ExportResult& res, std::string& failed_part) {
  H5Id data = make_group(file, "data");
  const auto episodes = store.episodes();
  SessionHeader h = session_header(episodes);
  std::int64_t n = 0;
  std::map<std::string, std::vector<std::string>> masks;  // mode -> demo names
  DemoColumns columns;
  for (const EpisodeInfo& e : episodes) {
    if (options.teach_only && e.mode != "teach") continue;
    if (h.S == 0) {
      h.S = e.state_dim;
      h.A = e.action_dim;
      h.task = e.task;
    }
    if (e.state_dim != h.S || e.action_dim != h.A)
      throw SessionError(SessionErrorKind::kMismatch,
                         "cannot export '" + store.path() + "': episode " +
                             std::to_string(e.episode) + " has other sizes (" +
                             std::to_string(e.state_dim) + ", " + std::to_string(e.action_dim) +
                             ") than the session (" + std::to_string(h.S) + ", " +
                             std::to_string(h.A) + ").");
    read_demo(store, e, h.S, h.A, columns);
    if (columns.rewards.empty()) continue;
    const std::string name = "demo_" + std::to_string(n);
    failed_part = name;
    write_demo(data, name, e, columns, h.S, h.A);
    masks[e.mode].push_back(name);
    res.samples += std::int64_t(columns.rewards.size());
    ++n;
  }
  failed_part = "data";
  const Json kwargs = {{"state_dim", h.S},
                       {"action_dim", h.A},
                       {"control_period_s", json_value(h.period)},
                       {"method", h.method},
                       {"cubedagger_params", h.params},
                       {"source_session", store.path()}};
  const Json env = {{"env_name", h.task}, {"type", 2}, {"env_kwargs", kwargs}};
  write_string_attr(data, "env_args", json_dump(env));
  write_int_attr(data, "total", res.samples);
  failed_part = "mask";
  write_masks(file, masks);
  write_string_attr(file, "cubedagger_version", CUBEDAGGER_VERSION);
  res.demos = n;
  errno = 0;
  if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) throw std::runtime_error("flush");
}

// The finished file made durable, then renamed over `path` (nothing replaced before).
void move_into_place(const std::string& tmp, const std::string& path) {
  int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd >= 0) {
    errno = 0;
    const bool synced = ::fsync(fd) == 0;
    const int err = errno;
    ::close(fd);
    if (!synced) {
      std::remove(tmp.c_str());
      errno = err;
      write_failure(path, "fsync failed");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    errno = err;
    write_failure(path, "renaming the finished file into place failed");
  }
}

ExportResult export_in_process(const SessionStore& store, const std::string& path,
                               const ExportOptions& options) {
  quiet_hdf5();
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    throw SessionError(SessionErrorKind::kIo,
                       "cannot export to '" + path + "': it is a folder. Give a file name.");
  const std::string tmp = path + ".partial";
  ExportResult res;
  std::string failed_part;
  {
    errno = 0;
    H5Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file.valid()) write_failure(path, "cannot create '" + tmp + "'");
    try {
      write_export(file, store, options, res, failed_part);
    } catch (const SessionError&) {
      file.reset();
      std::remove(tmp.c_str());
      throw;
    } catch (const std::exception& e) {
      const int err = errno;
      file.reset();
      std::remove(tmp.c_str());
      errno = err;
      write_failure(path, std::string("writing ") + e.what() +
                              (failed_part.empty() ? "" : " of " + failed_part) + " failed");
    }
    errno = 0;
    if (H5Fclose(file.release()) < 0) {
      std::remove(tmp.c_str());
      write_failure(path, "closing the file failed");
    }
  }
  // Durable before it replaces anything.
  move_into_place(tmp, path);
  return res;
}

}  // namespace

ExportResult export_robomimic(const SessionStore& store, const std::string& path,
                              const ExportOptions& options) {
  const std::string session = store.path();
  std::string report;
  try {
    report = run_in_child(path, "export to", [&] {
      const SessionStore own(session, OpenMode::kReadOnly);  // never a forked SQLite connection
      const ExportResult r = export_in_process(own, path, options);
      return std::to_string(r.demos) + " " + std::to_string(r.samples);
    });
  } catch (...) {
    (void)std::remove((path + ".partial").c_str());  // whatever the worker left behind
    throw;
  }
  ExportResult res;
  long long demos = 0, samples = 0;
  if (std::sscanf(report.c_str(), "%lld %lld", &demos, &samples) != 2)
    throw SessionError(SessionErrorKind::kIo, "export to '" + path + "': the worker's report '" +
                                                  report + "' is unreadable.");
  res.demos = demos;
  res.samples = samples;
  (void)std::remove((path + ".partial").c_str());  // when the worker crashed mid-way
  return res;
}

std::int64_t ImportedDemos::samples() const {
  std::int64_t n = 0;
  for (const Demo& d : demos) n += d.samples;
  return n;
}

std::unique_ptr<Dataset> ImportedDemos::to_dataset() const {
  auto data = std::make_unique<Dataset>(state_dim, action_dim);
  append_to(*data);
  return data;
}

void ImportedDemos::append_to(Dataset& data) const {
  for (const Demo& d : demos)
    for (std::int64_t i = 0; i < d.samples; ++i)
      if (d.has_expert[std::size_t(i)])
        data.append(d.states.data() + i * state_dim, d.actions.data() + i * action_dim);
}

namespace {

// How long the worker may take to read a file before it is refused: a base and a slowest rate.
constexpr double kImportBaseLimitS = 5.0;
constexpr double kImportMinBytesPerS = 20e6;

// Largest dataset import reads, and the largest state or action width.
constexpr hsize_t kMaxImportDatasetBytes = hsize_t(2) << 30;
constexpr hsize_t kMaxImportWidth = 1 << 20;

[[noreturn]] void bad_file(const std::string& path, const std::string& what) {
  throw SessionError(SessionErrorKind::kNotASession,
                     "'" + path + "' is not a readable robomimic file: " + what +
                         ". Expected data/demo_N/{obs, actions, rewards, dones} (see "
                         "docs/sessions.md).");
}

bool exists(hid_t loc, const std::string& name) {
  return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0;
}

std::vector<std::string> members(hid_t group) {
  H5G_info_t info{};
  std::vector<std::string> out;
  if (H5Gget_info(group, &info) < 0) return out;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    ssize_t n =
        H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (n < 0) continue;
    std::string name(std::size_t(n), '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), std::size_t(n) + 1,
                       H5P_DEFAULT);
    out.push_back(name);
  }
  return out;
}

// Dimensions of a dataset (empty when it cannot be read).
std::vector<hsize_t> shape_of(hid_t ds) {
  H5Id space(H5Dget_space(ds), H5Sclose);
  int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) return {};
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return dims;
}

template <typename T>
std::vector<T> read_all(const std::string& path, hid_t loc, const std::string& name, hid_t mem_type,
                        std::vector<hsize_t>* shape) {
  H5Id ds(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) bad_file(path, "cannot open dataset '" + name + "'");
  *shape = shape_of(ds);
  if (shape->empty() || shape->size() > 4)
    bad_file(path, "dataset '" + name + "' is not a 1-D to 4-D array");
  // Bound the size before allocating: no overflow, and no more than kMaxImportDatasetBytes.
  hsize_t count = 1;
  for (hsize_t d : *shape) {
    if (d != 0 && count > kMaxImportDatasetBytes / sizeof(T) / d)
      bad_file(path, "dataset '" + name + "' is larger than " +
                         std::to_string(kMaxImportDatasetBytes >> 20) + " MiB");
    count *= d;
  }
  std::vector<T> out(count);
  if (count > 0 && H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    bad_file(path, "dataset '" + name + "' cannot be read as numbers");
  return out;
}

std::string read_string_attr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0) return {};
  H5Id attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  H5Id type(H5Aget_type(attr), H5Tclose);
  if (H5Tget_class(type) != H5T_STRING) return {};
  if (H5Tis_variable_str(type) > 0) {
    H5Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem, H5T_VARIABLE);
    H5Tset_cset(mem, H5Tget_cset(type));
    char* p = nullptr;
    if (H5Aread(attr, mem, &p) < 0 || !p) return {};
    std::string s(p);
    H5free_memory(p);
    return s;
  }
  std::size_t size = H5Tget_size(type);
  std::string s(size, '\0');
  H5Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem, size);
  if (H5Aread(attr, mem, s.data()) < 0) return {};
  s.resize(std::strlen(s.c_str()));
  return s;
}

bool read_number_attr(hid_t obj, const char* name, double* v) {
  if (H5Aexists(obj, name) <= 0) return false;
  H5Id attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  H5Id type(H5Aget_type(attr), H5Tclose);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_INTEGER && cls != H5T_FLOAT) return false;
  return H5Aread(attr, H5T_NATIVE_DOUBLE, v) >= 0;
}

// demo_2 before demo_10.
std::int64_t demo_number(const std::string& name) {
  auto us = name.find_last_of('_');
  if (us == std::string::npos) return -1;
  char* end = nullptr;
  long long n = std::strtoll(name.c_str() + us + 1, &end, 10);
  return (end && *end == '\0' && end != name.c_str() + us + 1) ? n : -1;
}

}  // namespace

namespace {

// The file, opened read-only, and its 'data' group.
struct OpenedFile {
  H5Id file;
  H5Id data;
};

OpenedFile open_data_group(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw SessionError(SessionErrorKind::kNotFound,
                       "robomimic file '" + path + "' does not exist. Check the path.");
  if (H5Fis_hdf5(path.c_str()) <= 0) bad_file(path, "it is not an HDF5 file");
  OpenedFile f;
  f.file = H5Id(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!f.file.valid()) bad_file(path, "HDF5 cannot open it (damaged or unreadable)");
  if (!exists(f.file, "data")) bad_file(path, "it has no 'data' group");
  f.data = H5Id(H5Gopen2(f.file, "data", H5P_DEFAULT), H5Gclose);
  if (!f.data.valid()) bad_file(path, "'data' is not a group");
  return f;
}

// data.attrs['env_args'] as JSON (an empty object when absent).
Json read_env_args(const std::string& path, hid_t data) {
  const std::string env = read_string_attr(data, "env_args");
  if (env.empty()) return Json::object();
  try {
    return json_parse(env, path + " data.attrs['env_args']");
  } catch (const std::exception& e) {
    bad_file(path, e.what());
  }
}

// The demo_N groups of 'data', in demo-number order.
std::vector<std::string> demo_names(const std::string& path, hid_t data) {
  std::vector<std::string> names;
  for (const std::string& m : members(data))
    if (m.rfind("demo", 0) == 0) names.push_back(m);
  std::stable_sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) {
    return demo_number(a) < demo_number(b);
  });
  if (names.empty()) bad_file(path, "'data' holds no demo_N groups");
  return names;
}

// One demo group being read: the file's path, the group's name within it, and its handle.
struct DemoGroup {
  const std::string& path;
  std::string where;  // "data/demo_N"
  hid_t demo;
};

// actions into d (and d.samples); returns the action width.
int read_actions(const DemoGroup& g, Demo& d) {
  std::vector<hsize_t> shape;
  d.actions = read_all<double>(g.path, g.demo, "actions", H5T_NATIVE_DOUBLE, &shape);
  if (shape.size() != 2) bad_file(g.path, "'" + g.where + "/actions' is not a 2-D array");
  d.samples = std::int64_t(shape[0]);
  if (shape[1] < 1 || shape[1] > kMaxImportWidth)
    bad_file(g.path, "'" + g.where + "/actions' has " + std::to_string(shape[1]) + " columns");
  return int(shape[1]);
}

// Observations: obs/state, else every obs/ dataset side by side in name order. Fills d.states
// (d.samples rows), sets *state_dim and returns the keys read.
std::vector<std::string> read_states(const DemoGroup& g, Demo& d, int* state_dim) {
  const std::string& path = g.path;
  const std::string& where = g.where;
  const auto rows = hsize_t(d.samples);
  H5Id obs(H5Gopen2(g.demo, "obs", H5P_DEFAULT), H5Gclose);
  if (!obs.valid()) bad_file(path, "'" + where + "/obs' is not a group");
  std::vector<std::string> keys;
  if (exists(obs, "state"))
    keys = {"state"};
  else
    keys = members(obs);
  if (keys.empty()) bad_file(path, "'" + where + "/obs' holds no observation");
  std::vector<std::vector<float>> parts;
  std::vector<int> widths;
  std::vector<hsize_t> shape;
  int S = 0;
  for (const std::string& k : keys) {
    parts.push_back(read_all<float>(path, obs, k, H5T_NATIVE_FLOAT, &shape));
    if (shape.empty() || shape[0] != rows)
      bad_file(path, "'" + where + "/obs/" + k + "' has " +
                         (shape.empty() ? std::string("no") : std::to_string(shape[0])) +
                         " rows, 'actions' has " + std::to_string(rows));
    hsize_t w = 1;
    for (std::size_t i = 1; i < shape.size(); ++i) w *= shape[i];  // bounded by read_all
    if (w < 1 || w + hsize_t(S) > kMaxImportWidth)
      bad_file(path, "'" + where + "/obs' has more than " + std::to_string(kMaxImportWidth) +
                         " state dimensions (or an empty key '" + k + "')");
    widths.push_back(int(w));
    S += int(w);
  }
  d.states.resize(std::size_t(rows) * std::size_t(S));
  for (hsize_t r = 0; r < rows; ++r) {
    int off = 0;
    for (std::size_t k = 0; k < parts.size(); ++k) {
      std::copy_n(parts[k].data() + r * hsize_t(widths[k]), widths[k],
                  d.states.data() + r * hsize_t(S) + hsize_t(off));
      off += widths[k];
    }
  }
  *state_dim = S;
  return keys;
}

// The optional per-sample datasets (rewards, dones, executed_actions, has_expert), with their
// defaults where absent.
void read_optional_rows(const DemoGroup& g, Demo& d, int A) {
  const auto rows = hsize_t(d.samples);
  std::vector<hsize_t> shape;
  auto read_rows = [&](const char* key, auto& vec, hid_t mem, std::size_t width, auto fill_value) {
    if (!exists(g.demo, key)) {
      vec.assign(std::size_t(rows) * width, fill_value);
      return false;
    }
    using T = typename std::decay_t<decltype(vec)>::value_type;
    vec = read_all<T>(g.path, g.demo, key, mem, &shape);
    if (vec.size() != std::size_t(rows) * width)
      bad_file(g.path, "'" + g.where + "/" + key + "' has " + std::to_string(vec.size()) +
                           " values, expected " + std::to_string(std::size_t(rows) * width));
    return true;
  };
  read_rows("rewards", d.rewards, H5T_NATIVE_DOUBLE, 1, 0.0);
  read_rows("dones", d.dones, H5T_NATIVE_INT64, 1, std::int64_t(0));
  if (!exists(g.demo, "dones") && rows > 0) d.dones.back() = 1;
  if (!read_rows("executed_actions", d.executed, H5T_NATIVE_DOUBLE, std::size_t(A), 0.0))
    d.executed = d.actions;
  read_rows("has_expert", d.has_expert, H5T_NATIVE_UINT8, 1, std::uint8_t(1));
}

// method, mode, outcome, score and cubedagger_episode, where the demo has them.
void read_demo_attributes(hid_t demo, Demo& d) {
  for (const char* key : {"method", "mode", "outcome"}) {
    std::string v = read_string_attr(demo, key);
    if (!v.empty()) d.attributes[key] = v;
  }
  double v = 0;
  if (read_number_attr(demo, "score", &v)) d.attributes["score"] = json_value(v);
  if (read_number_attr(demo, "cubedagger_episode", &v))
    d.attributes["cubedagger_episode"] = json_value(v);
}

// One demo group into out.demos; the first sets out's sizes, the others must match them.
void read_demo(const std::string& path, hid_t data, const std::string& name, ImportedDemos& out) {
  const std::string where = "data/" + name;
  H5Id demo(H5Gopen2(data, name.c_str(), H5P_DEFAULT), H5Gclose);
  if (!demo.valid()) bad_file(path, "'" + where + "' is not a group");
  for (const char* need : {"obs", "actions"})
    if (!exists(demo, need)) bad_file(path, "'" + where + "' has no '" + need + "'");
  const DemoGroup g{path, where, demo};
  Demo d;
  d.name = name;
  const int A = read_actions(g, d);
  int S = 0;
  std::vector<std::string> keys = read_states(g, d, &S);
  if (out.demos.empty()) {
    out.state_dim = S;
    out.action_dim = A;
    out.obs_keys = keys;
  } else if (S != out.state_dim || A != out.action_dim) {
    bad_file(path, "'" + where + "' has " + std::to_string(S) + " state and " + std::to_string(A) +
                       " action dimensions, the first demo " + std::to_string(out.state_dim) +
                       " and " + std::to_string(out.action_dim));
  }
  read_optional_rows(g, d, A);
  read_demo_attributes(demo, d);
  out.demos.push_back(std::move(d));
}

ImportedDemos import_in_process(const std::string& path) {
  quiet_hdf5();
  const OpenedFile f = open_data_group(path);
  ImportedDemos out;
  out.path = path;
  out.env_args = read_env_args(path, f.data);
  for (const std::string& name : demo_names(path, f.data)) read_demo(path, f.data, name, out);
  return out;
}

}  // namespace

ImportedDemos import_robomimic(const std::string& path) {
  // Read it once in a worker process: a file that crashes HDF5 is refused, and only a file that
  // read cleanly there is read here.
  // HDF5 reads a well-formed file at far more than 20 MB/s; the bound only ends a library that
  // loops on a malformed one.
  struct stat st {};
  const double bytes = ::stat(path.c_str(), &st) == 0 ? double(st.st_size) : 0.0;
  run_in_child(
      path, "import",
      [&] {
        (void)import_in_process(path);
        return std::string();
      },
      kImportBaseLimitS + bytes / kImportMinBytesPerS);
  return import_in_process(path);
}

void write_imported_session(const ImportedDemos& in, const std::string& session_path) {
  struct stat st {};
  if (::stat(session_path.c_str(), &st) == 0)
    throw SessionError(SessionErrorKind::kMismatch,
                       "'" + session_path +
                           "' already exists; import writes a new session only. Choose another "
                           "name or remove the file.");
  SessionStore store(session_path, OpenMode::kReadWrite);
  const int S = in.state_dim, A = in.action_dim;
  StepRecord r;
  r.resize(0, A, S);
  r.weights.resize(0);
  const Json& name = json_member(in.env_args, "env_name");
  std::string task = name.is_string() ? name.get<std::string>() : std::string();
  double period = 0;
  const Json& kw_period = json_member(json_member(in.env_args, "env_kwargs"), "control_period_s");
  if (kw_period.is_number()) period = kw_period.get<double>();
  const double now = double(unix_time_ns()) * 1e-9;
  store.begin_transaction();
  try {
    store.set_meta("imported_from", in.path);
    for (std::size_t n = 0; n < in.demos.size(); ++n) {
      const Demo& d = in.demos[n];
      EpisodeInfo e;
      e.episode = std::int64_t(n);
      e.task = task;
      e.method = "imported";
      e.mode = "teach";
      const Json params = {{"source", in.path}, {"demo", d.name}, {"attributes", d.attributes}};
      e.params_json = json_dump(params);
      e.start_unix_s = now;
      e.end_unix_s = now;
      e.ended = true;
      const Json& outcome = json_member(d.attributes, "outcome");
      e.outcome = outcome.is_string() ? outcome.get<std::string>() : std::string("imported");
      double score = 0;
      for (double rw : d.rewards) score += rw;
      e.score = score;
      e.state_dim = S;
      e.action_dim = A;
      e.heads = 0;
      store.put_episode(e);
      for (std::int64_t i = 0; i < d.samples; ++i) {
        r.episode = e.episode;
        r.step = i;
        r.time_s = double(i) * period;
        std::copy_n(d.states.data() + i * S, S, r.state.data());
        std::copy_n(d.actions.data() + i * A, A, r.expert_action.data());
        std::copy_n(d.executed.data() + i * A, A, r.executed.data());
        r.has_expert = d.has_expert[std::size_t(i)] != 0;
        r.source = ActionSource::kExpert;
        store.put_step(r, d.rewards[std::size_t(i)], r.has_expert,
                       static_cast<std::int64_t>((now + r.time_s) * 1e9));
      }
    }
    store.commit();
  } catch (...) {
    store.rollback();
    throw;
  }
  store.close_clean();
}

}  // namespace cubedagger::record
