// Sessions recorded from the real engine: the summary counts them, replay reproduces the
// recorded executed actions from the stored candidates, and resume brings the engine back.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>

#include "cubedagger/engine.hpp"
#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_config.hpp"
#include "cubedagger/record/session_tools.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kS = 4, kA = 2;

EngineConfig small_engine(const std::string& method) {
  EngineConfig c;
  c.policy = PolicyConfig::simulation(kS, kA);
  c.policy.heads = 4;
  c.policy.hidden = {16, 16};
  c.method = MethodConfig::by_name(method);
  c.batch_size = 20;
  c.seed = 7;
  return c;
}

RecorderConfig recorder_for(const EngineConfig& c) {
  return test::recorder_config(c.policy.heads, c.policy.action_dim, c.policy.state_dim);
}

void synthetic_state(std::int64_t episode, int t, float* s) {
  s[0] = float(std::sin(0.1 * t + double(episode)));
  s[1] = float(std::cos(0.13 * t));
  s[2] = float(0.5 * std::sin(0.07 * t + 1.0));
  s[3] = 1.0f;
}
void synthetic_expert(const float* s, double* a) {
  a[0] = std::tanh(0.8 * s[0] - 0.3 * s[1]);
  a[1] = std::tanh(0.5 * s[2] + 0.2 * s[0]);
}

struct RunTotals {
  std::vector<double> diff;   // per episode, computed here from the engine's records
  std::vector<double> score;  // per episode
  bool closed = false;        // the recorder closed with every step committed
  std::string message;        // the recorder's status at its close
};

// `episodes` teaching episodes of `steps`, recorded; every 5th step has no expert, HG-DAgger's
// gate is held on every 4th. Optionally the engine is then deployed for one recorded episode.
RunTotals run(Engine& engine, Recorder& rec, int episodes, int steps, bool deploy = false) {
  RunTotals totals;
  float s[kS];
  double a[kA];
  for (int e = 0; e < episodes; ++e) {
    const std::int64_t index = engine.episode();
    engine.begin_episode();
    rec.begin_episode(episode_info(index, "synthetic", engine.config()));
    double diff = 0, score = 0;
    int expert_steps = 0;
    for (int t = 0; t < steps; ++t) {
      synthetic_state(index, t, s);
      synthetic_expert(s, a);
      const bool has_expert = t % 5 != 4;
      const StepRecord& r = engine.step(s, has_expert ? a : nullptr, t % 4 == 0);
      const double reward = -std::abs(r.executed[0] - a[0]);
      EXPECT_TRUE(rec.push(r, reward));
      score += reward;
      if (r.has_expert) {
        diff += (r.expert_action - r.executed).cwiseAbs().mean();
        ++expert_steps;
      }
    }
    engine.end_episode();
    rec.end_episode(index, "truncated", score);
    rec.save_policy(engine.policy_file(), engine.episode(),
                    engine.training_progress().policy_version);
    totals.diff.push_back(diff / expert_steps);
    totals.score.push_back(score);
  }
  if (deploy) {
    const std::int64_t index = engine.episode();
    rec.begin_episode(episode_info(index, "synthetic", engine.config(), "deploy"));
    for (int t = 0; t < steps; ++t) {
      synthetic_state(index, t, s);
      const StepRecord& r = engine.deploy_step(s);
      EXPECT_EQ(r.episode, index);
      rec.push(r, 0.0, false);
    }
    rec.end_episode(index, "success", 0.0);
  }
  EXPECT_TRUE(rec.flush(10.0)) << rec.status().message;
  return totals;
}

// run() into a new recording at `path`, closed at the end (as the engine's process ending would).
RunTotals record_run(const std::string& path, Engine& engine, int episodes, int steps,
                     bool deploy = false) {
  Recorder rec(path, recorder_for(engine.config()));
  RunTotals totals = run(engine, rec, episodes, steps, deploy);
  totals.closed = rec.close();
  totals.message = rec.status().message;
  return totals;
}

// A session file in a fresh folder.
struct SessionFile {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
};

class ReplayEveryMethod : public ::testing::TestWithParam<std::string> {};

TEST_P(ReplayEveryMethod, ReproducesTheRecordedExecutedActions) {
  const SessionFile f;
  Engine engine(small_engine(GetParam()));
  const RunTotals recorded = record_run(f.path, engine, 3, 60, /*deploy=*/true);
  ASSERT_TRUE(recorded.closed) << recorded.message;
  SessionStore store(f.path, OpenMode::kReadOnly);
  ASSERT_EQ(store.episodes().size(), 4u);
  for (std::int64_t e = 0; e < 4; ++e) {
    ReplayResult res = replay_episode(store, e);
    EXPECT_EQ(res.steps, 60);
    EXPECT_TRUE(res.ok()) << GetParam() << " episode " << e << ": " << res.mismatches
                          << " mismatches, first at step " << res.first_mismatch_step
                          << ", max error " << res.max_abs_error;
    EXPECT_LE(res.max_abs_error, 1e-12);
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, ReplayEveryMethod,
                         ::testing::Values("C3", "C2", "EV1", "EV2", "BC", "DAgger", "HG-DAgger"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

TEST(Replay, DetectsATamperedExecutedAction) {
  const SessionFile f;
  Engine engine(small_engine("C3"));
  record_run(f.path, engine, 1, 30);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(f.path.c_str(), &db), SQLITE_OK);
  // Nudge the first executed dimension of step 7 by 1e-9.
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT executed FROM steps WHERE episode=0 AND step=7", -1, &st,
                               nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  std::vector<double> ex(kA);
  std::memcpy(ex.data(), sqlite3_column_blob(st, 0), sizeof(double) * kA);
  sqlite3_finalize(st);
  ex[0] += 1e-9;
  ASSERT_EQ(sqlite3_prepare_v2(db, "UPDATE steps SET executed=? WHERE episode=0 AND step=7", -1,
                               &st, nullptr),
            SQLITE_OK);
  sqlite3_bind_blob(st, 1, ex.data(), int(sizeof(double) * kA), SQLITE_STATIC);
  ASSERT_EQ(sqlite3_step(st), SQLITE_DONE);
  sqlite3_finalize(st);
  sqlite3_close(db);

  SessionStore store(f.path, OpenMode::kReadOnly);
  ReplayResult res = replay_episode(store, 0);
  EXPECT_EQ(res.mismatches, 1);
  EXPECT_EQ(res.first_mismatch_step, 7);
  EXPECT_NEAR(res.max_abs_error, 1e-9, 1e-12);
}

TEST(Replay, MissingEpisodeSaysHowToListThem) {
  const SessionFile f;
  Engine engine(small_engine("C3"));
  record_run(f.path, engine, 1, 5);
  SessionStore store(f.path, OpenMode::kReadOnly);
  try {
    replay_episode(store, 9);
    FAIL();
  } catch (const SessionError& e) {
    EXPECT_NE(std::string(e.what()).find("no episode 9"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cubedagger inspect"), std::string::npos) << e.what();
  }
}

TEST(Summary, CountsEpisodesStepsDiffAndScore) {
  const SessionFile f;
  Engine engine(small_engine("C3"));
  const RunTotals totals = record_run(f.path, engine, 3, 50);
  SessionStore store(f.path, OpenMode::kReadOnly);
  SessionSummary s = summarize(store);
  ASSERT_EQ(s.episodes.size(), 3u);
  EXPECT_EQ(s.total_steps, 150);
  EXPECT_EQ(s.dataset_rows, 120);  // 4 of every 5 steps had an expert
  EXPECT_EQ(s.policy_snapshots, 3);
  EXPECT_EQ(s.methods.at("C3"), 3);
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(s.episodes[e].steps, 50);
    EXPECT_EQ(s.episodes[e].expert_steps, 40);
    EXPECT_NEAR(s.episodes[e].diff, totals.diff[e], 1e-12);
    EXPECT_NEAR(s.episodes[e].reward_sum, totals.score[e], 1e-9);
    EXPECT_EQ(s.episodes[e].info.score, totals.score[e]);
    EXPECT_GT(s.episodes[e].duration_s, 0.0);
  }
  const std::string text = format_summary(s);
  EXPECT_NE(text.find("3 episodes, 150 steps"), std::string::npos) << text;
  EXPECT_NE(text.find("C3 (3)"), std::string::npos) << text;
  EXPECT_NE(text.find("truncated"), std::string::npos) << text;
}

TEST(Resume, RestoresDatasetPolicyOptimiserAndEpisodeCounter) {
  const SessionFile f;
  const std::string& path = f.path;
  EngineConfig c = small_engine("C2");  // no exploration noise: continuation is comparable
  Engine original(c);
  record_run(path, original, 2, 60);  // the "crash": everything but the file is gone

  SessionStore store(path, OpenMode::kReadOnly);
  EngineConfig stored = session_engine_config(store);
  EXPECT_EQ(json_dump(engine_config_json(stored)), json_dump(engine_config_json(c)));
  Engine resumed(stored);
  ResumeResult res = resume_session(path, resumed);
  EXPECT_TRUE(res.policy_restored);
  EXPECT_EQ(res.next_episode, 2);
  EXPECT_EQ(resumed.episode(), original.episode());
  EXPECT_EQ(res.dataset_rows, original.dataset().size());
  ASSERT_EQ(resumed.dataset().size(), original.dataset().size());
  for (std::int64_t i = 0; i < original.dataset().size(); ++i) {
    for (int k = 0; k < kS; ++k)
      ASSERT_EQ(resumed.dataset().state_row(i)[k], original.dataset().state_row(i)[k]);
    for (int k = 0; k < kA; ++k)
      ASSERT_EQ(resumed.dataset().action_row(i)[k], original.dataset().action_row(i)[k]);
  }
  const PolicyFile a = original.policy_file(), b = resumed.policy_file();
  EXPECT_TRUE(a.policy.same_parameters(b.policy));
  EXPECT_EQ(a.optimizer_state, b.optimizer_state);
  EXPECT_NE(res.message.find("next episode 2"), std::string::npos) << res.message;

  // Going on: the next episode acts exactly as the uninterrupted engine would, and is recorded
  // into the same file under the next index.
  Recorder rec(path, recorder_for(c));
  EXPECT_EQ(rec.first_free_episode(), 2);
  float s[kS];
  double act[kA];
  original.begin_episode();
  resumed.begin_episode();
  rec.begin_episode(episode_info(resumed.episode(), "synthetic", resumed.config()));
  for (int t = 0; t < 40; ++t) {
    synthetic_state(2, t, s);
    synthetic_expert(s, act);
    const Vec want = original.step(s, act).executed;
    const StepRecord& got = resumed.step(s, act);
    ASSERT_EQ(got.episode, 2);
    ASSERT_EQ(got.executed, want) << "step " << t;
    rec.push(got, 0.0);
  }
  resumed.end_episode();
  rec.end_episode(2, "truncated", 0.0);
  ASSERT_TRUE(rec.close());
  SessionStore after(path, OpenMode::kReadOnly);
  EXPECT_EQ(after.step_count(2), 40);
  ASSERT_EQ(after.episodes().size(), 3u);
}

TEST(Resume, RefusesAnEngineOfOtherSizes) {
  const SessionFile f;
  const std::string& path = f.path;
  {
    Engine engine(small_engine("C3"));
    record_run(path, engine, 1, 10);
  }
  EngineConfig other = small_engine("C3");
  other.policy.state_dim = kS + 1;
  Engine engine(other);
  try {
    resume_session(path, engine);
    FAIL();
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kMismatch);
    EXPECT_NE(std::string(e.what()).find("state"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cubedagger::record
