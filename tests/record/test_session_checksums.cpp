// Session files detect their own corruption (format 2): every single-byte change anywhere in a
// file that alters what it stores (a step, an episode, a policy, the configuration, a row count)
// is caught by SessionStore::verify() (`cubedagger inspect --check`); a change in free space that
// alters nothing may pass. What a flip altered is told by reading every row of every table
// through SQLite directly and comparing with the original.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_store.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kK = 3, kA = 2, kS = 8;

std::string recorded(const TempDir& dir) {
  const std::string path = dir.file("s.cdsession");
  RecorderConfig c = test::recorder_config(kK, kA, kS);
  Recorder rec(path, c);
  StepRecord r;
  r.resize(kK, kA, kS);
  for (int e = 0; e < 3; ++e) {
    EpisodeInfo info;
    info.episode = e;
    info.task = "synthetic";
    info.method = "C3";
    info.params_json = R"({"method":"C3","heads":3})";
    rec.begin_episode(info);
    for (int s = 0; s < 25; ++s) {
      test::fill_known_step(r, e, s);
      rec.push(r, test::known_reward(e, s));
    }
    rec.end_episode(e, "truncated", 1.0 + e);
  }
  if (!rec.close()) throw std::runtime_error(rec.status().message);
  SessionStore store(path, OpenMode::kReadWrite);
  store.begin_transaction();
  for (int p = 0; p < 2; ++p)
    store.put_policy(p + 1, p + 1, 1.7e9 + p, std::vector<std::uint8_t>(64, std::uint8_t(7 + p)));
  store.commit();
  store.close_clean();
  return path;
}

// Every row of every table as text (values with their types), or "ERROR ..." when SQLite cannot
// read the file: what the file stores, as SQLite itself sees it.
std::string contents(const std::string& path) {
  sqlite3* db = nullptr;
  std::string out;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return "ERROR open";
  }
  auto run = [&](const std::string& sql, const std::function<void(sqlite3_stmt*)>& row) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) {
      out += "ERROR prepare " + sql + "\n";
      sqlite3_finalize(st);
      return;
    }
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) row(st);
    if (rc != SQLITE_DONE) out += "ERROR step " + sql + "\n";
    sqlite3_finalize(st);
  };
  std::vector<std::string> tables;
  // SQLite's own bookkeeping (sqlite_sequence: the next AUTOINCREMENT id) is not stored data.
  run("SELECT name FROM sqlite_master WHERE type='table' AND name NOT LIKE 'sqlite_%' ORDER BY "
      "name",
      [&](sqlite3_stmt* st) {
        tables.push_back(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
      });
  out += "PRAGMA user_version ";
  run("PRAGMA user_version",
      [&](sqlite3_stmt* st) { out += std::to_string(sqlite3_column_int(st, 0)); });
  for (const std::string& t : tables) {
    out += "\n" + t + ":";
    run("SELECT * FROM \"" + t + "\" ORDER BY rowid", [&](sqlite3_stmt* st) {
      out += "\n";
      for (int i = 0; i < sqlite3_column_count(st); ++i) {
        const int type = sqlite3_column_type(st, i);
        out += std::to_string(type) + ":";
        const auto* b = static_cast<const char*>(sqlite3_column_blob(st, i));
        out += std::string(b ? b : "", std::size_t(sqlite3_column_bytes(st, i))) + "|";
      }
    });
  }
  sqlite3_close(db);
  return out;
}

// True when verify() (or opening) reports the file as damaged.
bool caught(const std::string& path, std::string* why) {
  try {
    SessionStore store(path, OpenMode::kReadOnly);
    *why = store.verify();
    return *why != "ok";
  } catch (const std::exception& e) {
    *why = e.what();
    return true;
  }
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(bytes.data(), std::streamsize(bytes.size()));
}

TEST(SessionChecksums, AnIntactFileVerifies) {
  TempDir dir;
  const std::string path = recorded(dir);
  SessionStore store(path, OpenMode::kReadOnly);
  EXPECT_EQ(store.schema_version(), kSessionSchemaVersion);
  EXPECT_EQ(store.verify(), "ok");
}

TEST(SessionChecksums, EverySingleByteFlipThatChangesStoredDataIsCaught) {
  TempDir dir;
  const std::string path = recorded(dir);
  const std::string original = test::read_bytes(path);
  const std::string truth = contents(path);
  ASSERT_EQ(truth.find("ERROR"), std::string::npos);
  const std::string copy = dir.file("flipped.cdsession");
  std::mt19937_64 rng(20261214);
  std::uniform_int_distribution<std::size_t> where(0, original.size() - 1);
  std::uniform_int_distribution<int> bit(0, 7);
  int changed = 0, caught_changed = 0, free_space = 0, free_flagged = 0;
  const int kFlips = 600;
  for (int i = 0; i < kFlips; ++i) {
    std::string bytes = original;
    const std::size_t at = where(rng);
    bytes[at] = static_cast<char>(bytes[at] ^ (1 << bit(rng)));
    write_bytes(copy, bytes);
    for (const char* extra : {"-wal", "-shm", "-journal"}) std::filesystem::remove(copy + extra);
    const std::string now = contents(copy);
    const bool altered = now != truth;
    std::string why;
    const bool flagged = caught(copy, &why);
    if (altered) {
      ++changed;
      caught_changed += flagged ? 1 : 0;
      std::size_t d = 0;
      while (d < now.size() && d < truth.size() && now[d] == truth[d]) ++d;
      const std::size_t from = truth.rfind('\n', d) == std::string::npos ? 0 : truth.rfind('\n', d);
      EXPECT_TRUE(flagged) << "a flip of byte " << at << " (page " << at / 4096 + 1
                           << ") changed stored data and passed the check; first change near: "
                           << ::testing::PrintToString(truth.substr(from, 80)) << " -> "
                           << ::testing::PrintToString(now.substr(from, 80));
    } else {
      ++free_space;
      free_flagged += flagged ? 1 : 0;
    }
  }
  std::printf(
      "%d single-bit flips over %zu bytes: %d changed stored data (%d caught), %d changed nothing "
      "SQLite reads (%d of them flagged anyway)\n",
      kFlips, original.size(), changed, caught_changed, free_space, free_flagged);
  EXPECT_GT(changed, kFlips / 4) << "the flips rarely hit data: the test would prove little";
}

TEST(SessionChecksums, ADeletedStepEpisodeOrPolicyIsCaught) {
  TempDir dir;
  const std::string path = recorded(dir);
  const std::string original = test::read_bytes(path);
  for (const char* sql : {"DELETE FROM steps WHERE episode=1 AND step=24",
                          "DELETE FROM steps WHERE episode=2 AND step=3",
                          "DELETE FROM steps WHERE episode=0; DELETE FROM episodes WHERE episode=0",
                          "UPDATE steps SET reward = reward + 1 WHERE episode=0 AND step=5",
                          "UPDATE episodes SET params_json='{\"method\":\"C2\"}' WHERE episode=2",
                          "UPDATE meta SET value='x' WHERE key='software_version'"}) {
    write_bytes(path, original);
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sql;
    sqlite3_close(db);
    std::string why;
    EXPECT_TRUE(caught(path, &why)) << sql;
    std::printf("%s -> %s\n", sql, why.c_str());
  }
}

TEST(SessionChecksums, AFormatOneFileIsReadButNeverWritten) {
  TempDir dir;
  const std::string path = dir.file("old.cdsession");
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  // The format-1 schema, as the previous release wrote it.
  const char* v1 =
      "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
      "CREATE TABLE episodes(episode INTEGER PRIMARY KEY, task TEXT NOT NULL DEFAULT '', method "
      "TEXT NOT NULL DEFAULT '', mode TEXT NOT NULL DEFAULT 'teach', params_json TEXT NOT NULL "
      "DEFAULT '{}', seed INTEGER NOT NULL DEFAULT 0, software_version TEXT NOT NULL DEFAULT '', "
      "start_unix_s REAL NOT NULL DEFAULT 0, end_unix_s REAL NOT NULL DEFAULT 0, ended INTEGER NOT "
      "NULL DEFAULT 0, outcome TEXT NOT NULL DEFAULT '', score REAL NOT NULL DEFAULT 0, state_dim "
      "INTEGER NOT NULL DEFAULT 0, action_dim INTEGER NOT NULL DEFAULT 0, heads INTEGER NOT NULL "
      "DEFAULT 0);"
      "CREATE TABLE steps(episode INTEGER NOT NULL, step INTEGER NOT NULL, time_s REAL NOT NULL, "
      "wall_time_ns INTEGER NOT NULL, has_expert INTEGER NOT NULL, in_dataset INTEGER NOT NULL, "
      "source INTEGER NOT NULL, mixing_beta REAL NOT NULL, gate INTEGER NOT NULL, policy_version "
      "INTEGER NOT NULL, camera_frame INTEGER NOT NULL, policy_fault INTEGER NOT NULL, reward REAL "
      "NOT NULL, state BLOB, expert_action BLOB, means BLOB, scales BLOB, noise BLOB, candidates "
      "BLOB, weights BLOB, rho BLOB, p BLOB, agent_action BLOB, executed BLOB, timings BLOB, "
      "PRIMARY KEY(episode, step));"
      "CREATE TABLE policies(id INTEGER PRIMARY KEY AUTOINCREMENT, episodes INTEGER NOT NULL, "
      "policy_version INTEGER NOT NULL, unix_s REAL NOT NULL, bytes BLOB NOT NULL);"
      "PRAGMA user_version=1;"
      "INSERT INTO meta VALUES('format','cubedagger-session'),('schema_version','1'),"
      "('software_version','0.1.0');"
      "INSERT INTO episodes(episode, task, method, ended, outcome, state_dim, action_dim, heads) "
      "VALUES (0, 'pendulum', 'C3', 1, 'truncated', 1, 1, 0);"
      "INSERT INTO steps VALUES (0, 0, 0.0, 0, 1, 1, 0, 0.0, 0, 0, -1, 0, 0.5, x'0000803f', "
      "x'000000000000f03f', x'', x'', x'', x'', x'', x'', x'', x'', x'000000000000f03f', x'');";
  ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
  const std::string before = test::read_bytes(path);
  {
    SessionStore store(path, OpenMode::kReadOnly);
    EXPECT_EQ(store.schema_version(), 1);
    ASSERT_EQ(store.steps(0).size(), 1u);
    EXPECT_EQ(store.steps(0)[0].reward, 0.5);
    EXPECT_NE(store.verify().find("no checksums"), std::string::npos) << store.verify();
  }
  try {
    SessionStore store(path, OpenMode::kReadWrite);
    FAIL() << "a format-1 file was opened for recording";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kOlderVersion) << e.what();
    EXPECT_NE(std::string(e.what()).find("format 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("new session file"), std::string::npos) << e.what();
  }
  EXPECT_EQ(test::read_bytes(path), before);
}

}  // namespace
}  // namespace cubedagger::record
