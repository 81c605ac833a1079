// The session file: what is written reads back bit for bit, and files that must be refused are
// refused with a clear message and left untouched.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_config.hpp"
#include "cubedagger/record/session_store.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kK = 3, kA = 2, kS = 7;

EpisodeInfo make_info(std::int64_t episode) {
  EpisodeInfo e;
  e.episode = episode;
  e.task = "pendulum";
  e.method = "C3";
  e.params_json = R"({"method":{"name":"C3"}})";
  e.seed = 0xFFFFFFFFFFFFFFF0ull;  // needs all 64 bits
  e.start_unix_s = 1700000000.25 + double(episode);
  e.state_dim = kS;
  e.action_dim = kA;
  e.heads = kK;
  return e;
}

// A session with `episodes` ended episodes of `steps` known steps each.
void write_session(const std::string& path, int episodes, int steps) {
  SessionStore store(path, OpenMode::kReadWrite);
  StepRecord r;
  r.resize(kK, kA, kS);
  store.begin_transaction();
  for (int e = 0; e < episodes; ++e) {
    store.put_episode(make_info(e));
    for (int s = 0; s < steps; ++s) {
      test::fill_known_step(r, e, s);
      store.put_step(r, test::known_reward(e, s), r.has_expert, 1700000000000000000LL + s);
    }
    store.end_episode(e, 1700000100.5 + e, "success", 1.25 * e);
  }
  store.commit();
  store.close_clean();
}

SessionErrorKind open_error(const std::string& path, OpenMode mode, std::string* message) {
  try {
    SessionStore store(path, mode);
  } catch (const SessionError& e) {
    *message = e.what();
    return e.kind();
  }
  *message = "";
  return SessionErrorKind::kIo;
}

void exec_sql(const std::string& path, const char* sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_close(db);
}

TEST(SessionStore, StepsAndEpisodesReadBackExactly) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 3, 40);
  SessionStore store(path, OpenMode::kReadOnly);
  EXPECT_EQ(store.meta("format"), kSessionFormat);
  EXPECT_EQ(store.total_steps(), 120);
  EXPECT_EQ(store.next_episode(), 3);
  auto eps = store.episodes();
  ASSERT_EQ(eps.size(), 3u);
  for (int e = 0; e < 3; ++e) {
    const EpisodeInfo want = make_info(e);
    EXPECT_EQ(eps[e].episode, e);
    EXPECT_EQ(eps[e].task, "pendulum");
    EXPECT_EQ(eps[e].method, "C3");
    EXPECT_EQ(eps[e].params_json, want.params_json);
    EXPECT_EQ(eps[e].seed, want.seed);
    EXPECT_EQ(eps[e].software_version, CUBEDAGGER_VERSION);
    EXPECT_EQ(eps[e].start_unix_s, want.start_unix_s);
    EXPECT_TRUE(eps[e].ended);
    EXPECT_EQ(eps[e].outcome, "success");
    EXPECT_EQ(eps[e].score, 1.25 * e);
    EXPECT_EQ(eps[e].end_unix_s, 1700000100.5 + e);
    std::int64_t n = 0;
    store.for_each_step(e, [&](const StepRow& row) {
      EXPECT_TRUE(test::matches_known(row.record, row.reward, e, n));
      EXPECT_EQ(row.in_dataset, row.record.has_expert);
      EXPECT_EQ(row.wall_time_ns, 1700000000000000000LL + n);
      ++n;
    });
    EXPECT_EQ(n, 40);
  }
  EXPECT_EQ(store.integrity_check(), "ok");
}

TEST(SessionStore, CleanCloseLeavesOneSelfContainedFile) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 1, 5);
  EXPECT_FALSE(std::filesystem::exists(path + "-wal"));
  EXPECT_FALSE(std::filesystem::exists(path + "-shm"));
  EXPECT_FALSE(std::filesystem::exists(path + ".lock"));
}

TEST(SessionStore, OneWriterAtATime) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  auto first = std::make_unique<SessionStore>(path, OpenMode::kReadWrite);
  std::string msg;
  EXPECT_EQ(open_error(path, OpenMode::kReadWrite, &msg), SessionErrorKind::kInUse);
  EXPECT_NE(msg.find("being recorded by another process (pid " + std::to_string(::getpid())),
            std::string::npos)
      << msg;
  // Readers are welcome meanwhile.
  { SessionStore reader(path, OpenMode::kReadOnly); }
  first.reset();
  SessionStore second(path, OpenMode::kReadWrite);
  EXPECT_EQ(second.meta("format"), kSessionFormat);
}

TEST(SessionStore, PolicySnapshotsKeepTheirBytes) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  std::vector<std::uint8_t> a(1000), b(3 * 1024 * 1024);
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = std::uint8_t(i * 7);
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = std::uint8_t(i * 13 + 1);
  {
    SessionStore store(path, OpenMode::kReadWrite);
    EXPECT_FALSE(store.latest_policy().has_value());
    store.put_policy(1, 1, 10.0, a);
    store.put_policy(2, 2, 20.0, b);
  }
  SessionStore store(path, OpenMode::kReadOnly);
  EXPECT_EQ(store.policy_count(), 2);
  auto p = store.latest_policy();
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->episodes, 2);
  EXPECT_EQ(p->policy_version, 2);
  EXPECT_EQ(p->bytes, b);
}

TEST(SessionStore, ReopeningForRecordingMarksUnfinishedEpisodesInterrupted) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  {
    SessionStore store(path, OpenMode::kReadWrite);
    StepRecord r;
    r.resize(kK, kA, kS);
    store.put_episode(make_info(0));
    test::fill_known_step(r, 0, 0);
    store.put_step(r, 0.0, true, 2000000000LL);
    // Steps of an episode nobody announced still land under a stub episode.
    test::fill_known_step(r, 5, 0);
    store.put_step(r, 0.0, true, 3000000000LL);
  }
  {
    SessionStore ro(path, OpenMode::kReadOnly);
    EXPECT_FALSE(ro.episode(0)->ended);  // reading never changes the file
    EXPECT_EQ(ro.next_episode(), 6);
    EXPECT_EQ(ro.episode(5)->state_dim, kS);
  }
  SessionStore store(path, OpenMode::kReadWrite);
  auto e = store.episode(0);
  ASSERT_TRUE(e.has_value());
  EXPECT_TRUE(e->ended);
  EXPECT_EQ(e->outcome, "interrupted");
  EXPECT_DOUBLE_EQ(e->end_unix_s, 2.0);
}

TEST(SessionStore, MissingFileForReadingNamesThePath) {
  TempDir dir;
  std::string msg;
  EXPECT_EQ(open_error(dir.file("nope.cdsession"), OpenMode::kReadOnly, &msg),
            SessionErrorKind::kNotFound);
  EXPECT_NE(msg.find("nope.cdsession"), std::string::npos) << msg;
  EXPECT_FALSE(std::filesystem::exists(dir.file("nope.cdsession")));
}

TEST(SessionStore, MissingFolderForRecordingSaysSo) {
  TempDir dir;
  std::string msg;
  open_error(dir.file("no/such/folder/s.cdsession"), OpenMode::kReadWrite, &msg);
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
}

TEST(SessionStore, NewerVersionIsRefusedAndLeftUntouched) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 1, 3);
  exec_sql(path,
           "PRAGMA user_version=7; UPDATE meta SET value='9.0.0' WHERE key='software_version'");
  const std::string before = test::read_bytes(path);
  for (OpenMode mode : {OpenMode::kReadOnly, OpenMode::kReadWrite}) {
    std::string msg;
    EXPECT_EQ(open_error(path, mode, &msg), SessionErrorKind::kNewerVersion);
    EXPECT_NE(msg.find("newer"), std::string::npos) << msg;
    EXPECT_NE(msg.find("9.0.0"), std::string::npos) << msg;
    EXPECT_NE(msg.find("Upgrade"), std::string::npos) << msg;
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
  }
  EXPECT_EQ(test::read_bytes(path), before);
  EXPECT_FALSE(std::filesystem::exists(path + "-wal"));
}

TEST(SessionStore, NonSqliteFileIsRefusedAndLeftUntouched) {
  TempDir dir;
  const std::string path = dir.file("notes.txt");
  {
    std::ofstream out(path);
    out << "these are my notes, not a session\n";
  }
  const std::string before = test::read_bytes(path);
  for (OpenMode mode : {OpenMode::kReadOnly, OpenMode::kReadWrite}) {
    std::string msg;
    EXPECT_EQ(open_error(path, mode, &msg), SessionErrorKind::kNotASession);
    EXPECT_NE(msg.find("not a CubeDAgger session"), std::string::npos) << msg;
  }
  EXPECT_EQ(test::read_bytes(path), before);
}

TEST(SessionStore, ForeignSqliteDatabaseIsRefusedAndLeftUntouched) {
  TempDir dir;
  const std::string path = dir.file("other.db");
  exec_sql(path, "CREATE TABLE contacts(name TEXT); INSERT INTO contacts VALUES ('ada');");
  const std::string before = test::read_bytes(path);
  std::string msg;
  EXPECT_EQ(open_error(path, OpenMode::kReadWrite, &msg), SessionErrorKind::kNotASession);
  EXPECT_NE(msg.find("not a CubeDAgger session"), std::string::npos) << msg;
  EXPECT_EQ(test::read_bytes(path), before);
}

TEST(SessionStore, CorruptFileIsDetectedAndLeftUntouched) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 4, 60);
  // Overwrite the middle of the file (b-tree pages of the steps table) with garbage.
  std::string bytes = test::read_bytes(path);
  ASSERT_GT(bytes.size(), 64u * 1024u);
  for (std::size_t i = bytes.size() / 3; i < bytes.size() / 3 + 20000; ++i)
    bytes[i] = char((i * 131) ^ 0x5A);
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
  }
  for (OpenMode mode : {OpenMode::kReadOnly, OpenMode::kReadWrite}) {
    std::string msg;
    EXPECT_EQ(open_error(path, mode, &msg), SessionErrorKind::kCorrupt) << msg;
    EXPECT_NE(msg.find("corrupt"), std::string::npos) << msg;
    EXPECT_NE(msg.find("left untouched"), std::string::npos) << msg;
  }
  EXPECT_EQ(test::read_bytes(path), bytes);
}

TEST(SessionStore, TruncatedFileIsDetected) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 4, 60);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  const std::string before = test::read_bytes(path);
  std::string msg;
  EXPECT_EQ(open_error(path, OpenMode::kReadWrite, &msg), SessionErrorKind::kCorrupt) << msg;
  EXPECT_EQ(test::read_bytes(path), before);
}

TEST(SessionStore, MalformedStepBlobIsReportedNotMisread) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 1, 3);
  exec_sql(path, "UPDATE steps SET means = x'0102' WHERE step = 1");
  SessionStore store(path, OpenMode::kReadOnly);
  try {
    store.steps(0);
    FAIL() << "a 2-byte means blob was accepted";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kCorrupt);
    EXPECT_NE(std::string(e.what()).find("means"), std::string::npos) << e.what();
  }
}

TEST(SessionStore, EmptyFileLeftByACrashBeforeTheFirstCommitStartsCleanly) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  { std::ofstream out(path); }
  std::string msg;
  EXPECT_EQ(open_error(path, OpenMode::kReadOnly, &msg), SessionErrorKind::kNotASession);
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
  SessionStore store(path, OpenMode::kReadWrite);
  EXPECT_EQ(store.meta("format"), kSessionFormat);
}

TEST(SessionConfig, EngineConfigRoundTripsThroughJson) {
  EngineConfig c;
  c.policy = PolicyConfig::real_robot();
  c.policy.activation = Activation::kSilu;
  c.method = MethodConfig::by_name("EV1");
  c.method.delta_bar = 0.123456789012345678;
  c.optimizer = OptimizerConfig::adam(3e-4);
  c.optimizer.k_dof = HUGE_VAL;
  c.consensus.itp_budget = 8;
  c.control_period_s = 1.0 / 30.0;
  c.training = TrainingMode::kBackground;
  c.seed = 0xFEDCBA9876543210ull;
  const std::string text = json_dump(engine_config_json(c));
  EngineConfig d = engine_config_from_json(json_parse(text));
  EXPECT_EQ(json_dump(engine_config_json(d)), text);
  EXPECT_EQ(d.seed, c.seed);
  EXPECT_EQ(d.method.name, "EV1");
  EXPECT_EQ(d.method.rule, c.method.rule);
  EXPECT_EQ(d.method.delta_bar, c.method.delta_bar);
  EXPECT_EQ(d.policy.hidden, c.policy.hidden);
  EXPECT_EQ(d.policy.state_dim, 902);
  EXPECT_EQ(d.optimizer.kind, OptimizerKind::kAdam);
  EXPECT_TRUE(std::isinf(d.optimizer.k_dof));
  EXPECT_EQ(d.consensus.itp_budget, 8);
  EXPECT_EQ(d.control_period_s, c.control_period_s);
  EXPECT_EQ(d.training, TrainingMode::kBackground);
}

TEST(SessionConfig, ReadsTheOldRuleSpellings) {
  // Files written before the engine's one name table spelled these rules with an underscore.
  EXPECT_EQ(engine_config_from_json(json_parse(R"({"method":{"name":"BC","rule":"expert_only"}})"))
                .method.rule,
            RuleKind::kExpertOnly);
  EXPECT_EQ(engine_config_from_json(json_parse(R"({"method":{"rule":"agent_only"}})")).method.rule,
            RuleKind::kAgentOnly);
  const std::string now = json_dump(engine_config_json([] {
    EngineConfig c;
    c.method = MethodConfig::by_name("BC");
    return c;
  }()));
  EXPECT_NE(now.find("\"rule\":\"expert-only\""), std::string::npos) << now;
  EXPECT_THROW(engine_config_from_json(json_parse(R"({"method":{"rule":"sometimes"}})")),
               std::runtime_error);
}

TEST(SessionConfig, BadParametersNameTheMember) {
  try {
    engine_config_from_json(json_parse(R"({"method":{"name":"C3","sigma_bar":"big"}})"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("method.sigma_bar"), std::string::npos) << e.what();
  }
  try {
    json_parse(R"({"a": [1, 2,)", "params");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("params: invalid JSON at offset"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cubedagger::record
