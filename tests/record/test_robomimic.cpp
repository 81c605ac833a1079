// robomimic HDF5: a session round-trips through export and import, h5py reads the export, and
// files that do not follow the layout are refused with a message naming what is missing.

#include <gtest/gtest.h>
#include <hdf5.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "cubedagger/record/json.hpp"
#include "cubedagger/record/robomimic.hpp"
#include "cubedagger/record/session_store.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kK = 3, kA = 2, kS = 5;
constexpr int kEpisodes = 3, kSteps = 25;

// Three episodes of known steps: 0 and 1 teaching (ended), 2 a deployment left unfinished.
void write_session(const std::string& path) {
  SessionStore store(path, OpenMode::kReadWrite);
  StepRecord r;
  r.resize(kK, kA, kS);
  store.begin_transaction();
  for (int e = 0; e < kEpisodes; ++e) {
    EpisodeInfo info;
    info.episode = e;
    info.task = "pendulum";
    info.method = e == 2 ? "Agent" : "C3";
    info.mode = e == 2 ? "deploy" : "teach";
    info.params_json = R"({"control_period_s":0.05,"method":{"name":"C3"}})";
    info.state_dim = kS;
    info.action_dim = kA;
    info.heads = kK;
    store.put_episode(info);
    for (int s = 0; s < kSteps; ++s) {
      test::fill_known_step(r, e, s);
      store.put_step(r, test::known_reward(e, s), r.has_expert, 1000 + s);
    }
    if (e < 2) store.end_episode(e, 2000.0, "success", 1.0);
  }
  store.commit();
}

TEST(Robomimic, SessionRoundTripsThroughExportAndImport) {
  TempDir dir;
  const std::string session = dir.file("s.cdsession");
  const std::string h5 = dir.file("s.hdf5");
  write_session(session);
  SessionStore store(session, OpenMode::kReadOnly);
  ExportResult ex = export_robomimic(store, h5);
  EXPECT_EQ(ex.demos, kEpisodes);
  EXPECT_EQ(ex.samples, kEpisodes * kSteps);
  EXPECT_FALSE(std::filesystem::exists(h5 + ".partial"));

  ImportedDemos in = import_robomimic(h5);
  EXPECT_EQ(in.state_dim, kS);
  EXPECT_EQ(in.action_dim, kA);
  EXPECT_EQ(in.obs_keys, std::vector<std::string>{"state"});
  EXPECT_EQ(in.env_args["env_name"].get<std::string>(), "pendulum");
  EXPECT_EQ(in.env_args["env_kwargs"]["state_dim"].get<std::int64_t>(), kS);
  EXPECT_EQ(in.env_args["env_kwargs"]["control_period_s"].get<double>(), 0.05);
  ASSERT_EQ(in.demos.size(), std::size_t(kEpisodes));
  std::int64_t labelled = 0;
  StepRecord want;
  want.resize(kK, kA, kS);
  for (int e = 0; e < kEpisodes; ++e) {
    const Demo& d = in.demos[std::size_t(e)];
    EXPECT_EQ(d.name, "demo_" + std::to_string(e));
    ASSERT_EQ(d.samples, kSteps);
    EXPECT_EQ(d.attributes["mode"].get<std::string>(), e == 2 ? "deploy" : "teach");
    for (int s = 0; s < kSteps; ++s) {
      test::fill_known_step(want, e, s);
      for (int i = 0; i < kS; ++i) ASSERT_EQ(d.states[std::size_t(s * kS + i)], want.state[i]);
      const Vec& label = want.has_expert ? want.expert_action : want.executed;
      for (int i = 0; i < kA; ++i) {
        ASSERT_EQ(d.actions[std::size_t(s * kA + i)], label[i]);
        ASSERT_EQ(d.executed[std::size_t(s * kA + i)], want.executed[i]);
      }
      EXPECT_EQ(d.rewards[std::size_t(s)], test::known_reward(e, s));
      EXPECT_EQ(d.has_expert[std::size_t(s)], want.has_expert ? 1 : 0);
      // Only an episode that really ended is done; the unfinished deployment is not.
      EXPECT_EQ(d.dones[std::size_t(s)], (s == kSteps - 1 && e < 2) ? 1 : 0);
      labelled += want.has_expert ? 1 : 0;
    }
  }
  EXPECT_EQ(in.to_dataset()->size(), labelled);

  // Import into a new session and export that again: the same arrays come out.
  const std::string session2 = dir.file("imported.cdsession");
  write_imported_session(in, session2);
  SessionStore store2(session2, OpenMode::kReadOnly);
  EXPECT_EQ(store2.total_steps(), kEpisodes * kSteps);
  EXPECT_EQ(store2.episodes()[0].method, "imported");
  EXPECT_EQ(store2.episodes()[0].heads, 0);
  export_robomimic(store2, dir.file("again.hdf5"));
  ImportedDemos again = import_robomimic(dir.file("again.hdf5"));
  ASSERT_EQ(again.demos.size(), in.demos.size());
  for (std::size_t n = 0; n < in.demos.size(); ++n) {
    EXPECT_EQ(again.demos[n].states, in.demos[n].states);
    EXPECT_EQ(again.demos[n].actions, in.demos[n].actions);
    EXPECT_EQ(again.demos[n].executed, in.demos[n].executed);
    EXPECT_EQ(again.demos[n].rewards, in.demos[n].rewards);
    EXPECT_EQ(again.demos[n].has_expert, in.demos[n].has_expert);
  }
  // Import never overwrites.
  try {
    write_imported_session(in, session2);
    FAIL();
  } catch (const SessionError& e) {
    EXPECT_NE(std::string(e.what()).find("already exists"), std::string::npos) << e.what();
  }
}

TEST(Robomimic, TeachOnlyLeavesDeploymentOut) {
  TempDir dir;
  write_session(dir.file("s.cdsession"));
  SessionStore store(dir.file("s.cdsession"), OpenMode::kReadOnly);
  ExportOptions o;
  o.teach_only = true;
  EXPECT_EQ(export_robomimic(store, dir.file("s.hdf5"), o).demos, 2);
}

TEST(Robomimic, ExportReplacesAnOlderFileWhole) {
  TempDir dir;
  write_session(dir.file("s.cdsession"));
  {
    std::ofstream old(dir.file("s.hdf5"));
    old << "an older export";
  }
  SessionStore store(dir.file("s.cdsession"), OpenMode::kReadOnly);
  export_robomimic(store, dir.file("s.hdf5"));
  EXPECT_EQ(import_robomimic(dir.file("s.hdf5")).samples(), kEpisodes * kSteps);
}

std::string run_command(const std::string& cmd, int* status) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  *status = ::pclose(p);
  return out;
}

TEST(Robomimic, H5pyReadsTheExportOutsideOurCode) {
  const char* python = std::getenv("CUBEDAGGER_PYTHON");
  const char* script = std::getenv("CUBEDAGGER_READ_ROBOMIMIC");
  ASSERT_TRUE(python && script) << "CUBEDAGGER_PYTHON and CUBEDAGGER_READ_ROBOMIMIC must be set "
                                   "(tests/record/CMakeLists.txt does it)";
  TempDir dir;
  write_session(dir.file("s.cdsession"));
  SessionStore store(dir.file("s.cdsession"), OpenMode::kReadOnly);
  export_robomimic(store, dir.file("s.hdf5"));
  const ImportedDemos in = import_robomimic(dir.file("s.hdf5"));

  int status = -1;
  const std::string out =
      run_command(std::string(python) + " " + script + " " + dir.file("s.hdf5"), &status);
  ASSERT_EQ(status, 0) << out;
  Json j = json_parse(out, "read_robomimic.py output");
  EXPECT_EQ(j["total"].get<std::int64_t>(), kEpisodes * kSteps);
  EXPECT_EQ(j["env_args"]["env_name"].get<std::string>(), "pendulum");
  const Json& demos = j["demos"];
  ASSERT_TRUE(demos.is_array());
  ASSERT_EQ(demos.size(), in.demos.size());
  for (std::size_t n = 0; n < demos.size(); ++n) {
    const Demo& d = in.demos[n];
    double state_sum = 0, action_sum = 0, reward_sum = 0;
    std::int64_t dones = 0;
    for (float v : d.states) state_sum += double(v);
    for (double v : d.actions) action_sum += v;
    for (double v : d.rewards) reward_sum += v;
    for (std::int64_t v : d.dones) dones += v;
    EXPECT_EQ(demos[n]["name"].get<std::string>(), d.name);
    EXPECT_EQ(demos[n]["num_samples"].get<std::int64_t>(), d.samples);
    EXPECT_EQ(demos[n]["state_dim"].get<std::int64_t>(), kS);
    EXPECT_EQ(demos[n]["action_dim"].get<std::int64_t>(), kA);
    EXPECT_NEAR(demos[n]["state_sum"].get<double>(), state_sum, 1e-9);
    EXPECT_NEAR(demos[n]["action_sum"].get<double>(), action_sum, 1e-9);
    EXPECT_NEAR(demos[n]["reward_sum"].get<double>(), reward_sum, 1e-9);
    EXPECT_EQ(demos[n]["dones_sum"].get<std::int64_t>(), dones);
    // next_obs, as robomimic loads it by default: the observation one step later, the last step
    // its own; its sum is the states' sum minus the first row plus the last row.
    double first_row = 0, last_row = 0;
    for (int i = 0; i < kS; ++i) {
      first_row += double(d.states[std::size_t(i)]);
      last_row += double(d.states[std::size_t((d.samples - 1) * kS + i)]);
    }
    EXPECT_TRUE(demos[n]["next_is_shifted"].get<bool>()) << d.name;
    EXPECT_NEAR(demos[n]["next_state_sum"].get<double>(), state_sum - first_row + last_row, 1e-6);
    EXPECT_EQ(demos[n]["states_shape"], Json::array({d.samples, 0}));
  }
  EXPECT_EQ(j["ac_dim"].get<std::int64_t>(), kA);
  EXPECT_EQ(j["obs_shapes"], Json::parse(R"({"state":[5]})"));
  // Filter keys per mode, for robomimic's config.train.hdf5_filter_key.
  EXPECT_EQ(j["masks"], Json::parse(R"({"deploy":["demo_2"],"teach":["demo_0","demo_1"]})"));
  // env_args: robomimic's generic type, not robosuite (whose wrapper would be imported).
  EXPECT_EQ(j["env_args"]["type"].get<int>(), 2);

  // Without next_obs, robomimic's default load fails, and so does the reader.
  {
    hid_t f = H5Fopen(dir.file("s.hdf5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    EXPECT_GE(H5Ldelete(f, "data/demo_1/next_obs", H5P_DEFAULT), 0);
    H5Fclose(f);
  }
  const std::string no_next =
      run_command(std::string(python) + " " + script + " " + dir.file("s.hdf5") + " 2>&1", &status);
  EXPECT_NE(status, 0);
  EXPECT_NE(no_next.find("demo_1 has no 'next_obs'"), std::string::npos) << no_next;

  // The reader is not a rubber stamp: a file without the layout fails it.
  {
    hid_t f = H5Fcreate(dir.file("empty.hdf5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5Fclose(f);
  }
  run_command(std::string(python) + " " + script + " " + dir.file("empty.hdf5") + " 2>&1", &status);
  EXPECT_NE(status, 0);
}

// Small hand-made HDF5 files for the import's error paths.
class Hdf5Writer {
 public:
  explicit Hdf5Writer(const std::string& path)
      : file_(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT)) {}
  ~Hdf5Writer() { H5Fclose(file_); }
  void group(const char* name) {
    hid_t g = H5Gcreate2(file_, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Gclose(g);
  }
  void matrix(const char* name, hsize_t rows, hsize_t cols, double fill) {
    std::vector<double> v(rows * cols);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = fill + double(i);
    hsize_t dims[2] = {rows, cols};
    hid_t space = H5Screate_simple(cols ? 2 : 1, dims, nullptr);
    hid_t ds =
        H5Dcreate2(file_, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dclose(ds);
    H5Sclose(space);
  }

 private:
  hid_t file_;
};

std::string import_error(const std::string& path) {
  try {
    import_robomimic(path);
  } catch (const SessionError& e) {
    return e.what();
  }
  return "";
}

TEST(Robomimic, ImportReadsRobomimicLowDimObservationKeys) {
  TempDir dir;
  const std::string path = dir.file("lowdim.hdf5");
  {
    Hdf5Writer w(path);
    w.group("data");
    w.group("data/demo_0");
    w.group("data/demo_0/obs");
    w.matrix("data/demo_0/obs/robot0_eef_pos", 4, 3, 0.0);
    w.matrix("data/demo_0/obs/object", 4, 2, 100.0);
    w.matrix("data/demo_0/actions", 4, 7, 0.5);
  }
  ImportedDemos in = import_robomimic(path);
  EXPECT_EQ(in.state_dim, 5);
  EXPECT_EQ(in.action_dim, 7);
  EXPECT_EQ((in.obs_keys), (std::vector<std::string>{"object", "robot0_eef_pos"}));
  ASSERT_EQ(in.demos.size(), 1u);
  // Row 1: object (name order first) then robot0_eef_pos.
  EXPECT_EQ(in.demos[0].states[5], 102.0f);
  EXPECT_EQ(in.demos[0].states[7], 3.0f);
  EXPECT_EQ(in.demos[0].dones.back(), 1);  // no dones: the last sample ends the demo
  EXPECT_EQ(in.to_dataset()->size(), 4);
}

TEST(Robomimic, ImportRefusesFilesOutsideTheLayout) {
  TempDir dir;
  {
    std::ofstream f(dir.file("text.hdf5"));
    f << "not hdf5";
  }
  EXPECT_NE(import_error(dir.file("text.hdf5")).find("not an HDF5 file"), std::string::npos);
  EXPECT_NE(import_error(dir.file("missing.hdf5")).find("does not exist"), std::string::npos);
  {
    Hdf5Writer w(dir.file("nodata.hdf5"));
    w.group("stuff");
  }
  EXPECT_NE(import_error(dir.file("nodata.hdf5")).find("no 'data' group"), std::string::npos);
  {
    Hdf5Writer w(dir.file("noactions.hdf5"));
    w.group("data");
    w.group("data/demo_0");
    w.group("data/demo_0/obs");
    w.matrix("data/demo_0/obs/state", 3, 2, 0.0);
  }
  EXPECT_NE(import_error(dir.file("noactions.hdf5")).find("'data/demo_0' has no 'actions'"),
            std::string::npos)
      << import_error(dir.file("noactions.hdf5"));
  {
    Hdf5Writer w(dir.file("rows.hdf5"));
    w.group("data");
    w.group("data/demo_0");
    w.group("data/demo_0/obs");
    w.matrix("data/demo_0/obs/state", 3, 2, 0.0);
    w.matrix("data/demo_0/actions", 4, 2, 0.0);
  }
  const std::string rows = import_error(dir.file("rows.hdf5"));
  EXPECT_NE(rows.find("has 3 rows, 'actions' has 4"), std::string::npos) << rows;
}

// A file found by fuzzing on which HDF5 itself loops forever (reading a string attribute through a
// damaged global heap): the import's worker is stopped after its time bound and the file refused.
TEST(Robomimic, ImportRefusesAFileOnWhichHdf5Loops) {
  const char* looping = std::getenv("CUBEDAGGER_HDF5_LOOPING_FILE");
  ASSERT_TRUE(looping) << "CUBEDAGGER_HDF5_LOOPING_FILE must be set (tests/record/CMakeLists.txt)";
  ASSERT_TRUE(std::filesystem::exists(looping)) << looping;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string error = import_error(looping);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(error.find("did not finish reading it within 5 s"), std::string::npos) << error;
  EXPECT_NE(error.find("malformed or damaged"), std::string::npos) << error;
  EXPECT_LT(seconds, 30.0);
}

}  // namespace
}  // namespace cubedagger::record
