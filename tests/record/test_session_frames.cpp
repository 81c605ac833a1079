// Session format 3: the camera frames a session keeps, the replay's seeks through the indexes,
// format-2 files (kept in tests/record/data, written by the previous release's recorder) that
// still open, resume and are upgraded in place, and the replay's answers to bad input.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "cubedagger/engine.hpp"
#include "cubedagger/record/frame_codec.hpp"
#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_config.hpp"
#include "cubedagger/record/session_replay.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/record/session_tools.hpp"
#include "framed_session.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kS = 5, kA = 3, kK = 2;

// A camera-like image whose content depends on `n` (a bright square that moves).
cv::Mat test_image(int n, int width = 640, int height = 480) {
  cv::Mat m(height, width, CV_8UC3, cv::Scalar(40, 60, 80));
  const int x = (n * 37) % (width - 120), y = (n * 23) % (height - 120);
  cv::rectangle(m, cv::Rect(x, y, 120, 120), cv::Scalar(230, 200, 30), cv::FILLED);
  return m;
}

void exec_sql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  const std::string msg = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << msg;
}

// Episodes of `steps` known steps each, a frame every `every` steps of test_image(step).
void write_session(const std::string& path, int episodes, int steps, int every) {
  test::FramedSession s(kK, kA, kS);
  s.step = [](StepRecord& r, int e, int t) {
    test::fill_known_step(r, e, t);
    return test::known_reward(e, t);
  };
  s.image = [](int t) { return test_image(t); };
  s.first_camera_frame = 1000;
  s.score = [](int e) { return 2.0 * e; };
  ASSERT_TRUE(test::write_framed_session(path, episodes, steps, every, s));
}

double mean_abs_difference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  const cv::Scalar m = cv::mean(d);
  return (m[0] + m[1] + m[2]) / 3;
}

TEST(SessionFrames, FramesRoundTripThroughTheRecorder) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  FrameOptions o;
  o.every_steps = 1;
  {
    RecorderConfig rc = test::recorder_config(kK, kA, kS);
    Recorder rec(path, rc);
    rec.set_meta(kFrameOptionsKey, frame_options_json(o));
    EpisodeInfo info;
    info.episode = 0;
    rec.begin_episode(info);
    StepRecord r;
    r.resize(kK, kA, kS);
    for (int s = 0; s < 20; ++s) {
      test::fill_known_step(r, 0, s);
      ASSERT_TRUE(rec.push(r, 0.5, true));
      FrameRow f;
      f.episode = 0;
      f.step = s;
      f.camera_frame = 100 + s;
      ASSERT_TRUE(encode_frame(test_image(s), o, f.jpeg, f.width, f.height));
      EXPECT_EQ(f.width, 160);
      EXPECT_EQ(f.height, 120);
      EXPECT_TRUE(rec.put_frame(std::move(f)));
    }
    rec.end_episode(0, "truncated", 1);
    ASSERT_TRUE(rec.close());
    EXPECT_EQ(rec.status().frames_written, 20u);
    EXPECT_EQ(rec.status().frames_dropped, 0u);
  }
  SessionStore store(path, OpenMode::kReadOnly);
  EXPECT_EQ(store.schema_version(), 3);
  EXPECT_EQ(store.frame_count(), 20);
  EXPECT_EQ(store.verify(), "ok");
  for (int s : {0, 7, 19}) {
    const auto f = store.frame_at_or_before({0, s});
    ASSERT_TRUE(f);
    EXPECT_EQ(f->step, s);
    EXPECT_EQ(f->camera_frame, 100 + s);
    const cv::Mat got = decode_frame(f->jpeg, "frame");
    cv::Mat want;
    cv::resize(test_image(s), want, cv::Size(160, 120), 0, 0, cv::INTER_AREA);
    ASSERT_EQ(got.size(), want.size());
    EXPECT_LT(mean_abs_difference(got, want), 4.0) << "step " << s;
  }
  EXPECT_EQ(frame_options_from_json(store.meta(kFrameOptionsKey), path).every_steps, 1);
}

TEST(SessionFrames, ReplaySeeksShowTheStepAndTheNewestFrameUpToIt) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 3, 10, 4);
  SessionReplay replay(path);
  ASSERT_EQ(replay.size(), 30);
  ASSERT_EQ(replay.episodes().size(), 3u);
  EXPECT_EQ(replay.episode_starts(), (std::vector<std::int64_t>{0, 10, 20}));
  EXPECT_EQ(replay.frame_count(), 9);  // steps 0, 4 and 8 of each episode
  EXPECT_EQ(replay.frame_options().every_steps, 4);
  EXPECT_EQ(replay.no_frames_reason(), "");
  for (std::int64_t p : {0, 6, 13, 29}) {
    const auto s = replay.seek(p);
    const std::int64_t e = p / 10, step = p % 10;
    EXPECT_EQ(s.key, (StepKey{e, step}));
    EXPECT_EQ(s.episode, std::size_t(e));
    EXPECT_TRUE(test::matches_known(s.row.record, s.row.reward, e, step));
    ASSERT_TRUE(s.has_frame);
    EXPECT_EQ(s.frame.step, step / 4 * 4);
    EXPECT_EQ(s.frame.camera_frame, 1000 + step / 4 * 4);
    EXPECT_EQ(s.image.cols, 160);
  }
  EXPECT_EQ(replay.seek(-5).position, 0);
  EXPECT_EQ(replay.seek(99).position, 29);
}

TEST(SessionFrames, ASessionWithoutFramesSaysWhy) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 1, 5, 0);
  SessionReplay replay(path);
  EXPECT_EQ(replay.frame_count(), 0);
  EXPECT_FALSE(replay.seek(2).has_frame);
  EXPECT_NE(replay.no_frames_reason().find("frames off"), std::string::npos)
      << replay.no_frames_reason();
  EXPECT_NE(replay.no_frames_reason().find("--record-frames"), std::string::npos);
}

std::string format2_copy(const TempDir& dir) {
  const char* fixture = std::getenv("CUBEDAGGER_FORMAT2_SESSION");
  if (!fixture) throw std::runtime_error("CUBEDAGGER_FORMAT2_SESSION is not set");
  const std::string path = dir.file("old.cdsession");
  std::filesystem::copy_file(fixture, path);
  return path;
}

TEST(SessionFrames, AFormatTwoFileIsReadAsItWas) {
  TempDir dir;
  const std::string path = format2_copy(dir);
  const std::string before = test::read_bytes(path);
  {
    SessionStore store(path, OpenMode::kReadOnly);
    EXPECT_EQ(store.schema_version(), 2);
    EXPECT_EQ(store.frame_count(), 0);
    EXPECT_EQ(store.verify(), "ok");
    SessionReplay replay(path);
    EXPECT_EQ(replay.size(), 12);
    EXPECT_FALSE(replay.seek(7).has_frame);
    EXPECT_NE(replay.no_frames_reason().find("format 2"), std::string::npos)
        << replay.no_frames_reason();
  }
  EXPECT_EQ(test::read_bytes(path), before);  // reading never writes
}

TEST(SessionFrames, AFormatTwoFileResumesAndIsUpgradedInPlace) {
  TempDir dir;
  const std::string path = format2_copy(dir);
  std::vector<StepRow> old_steps;
  {
    SessionStore store(path, OpenMode::kReadOnly);
    old_steps = store.steps(1);
  }
  // Resume as the studio and `cubedagger run --resume` do: the engine from the file's
  // configuration, its dataset and policy restored, then a recorder on the same file.
  EngineConfig config;
  {
    SessionStore store(path, OpenMode::kReadOnly);
    config = session_engine_config(store);
  }
  Engine engine(config);
  const ResumeResult res = resume_session(path, engine);
  EXPECT_EQ(res.next_episode, 2);
  EXPECT_TRUE(res.policy_restored);
  EXPECT_EQ(res.dataset_rows, 12);
  {
    RecorderConfig rc = test::recorder_config(2, 2, 3);
    Recorder rec(path, rc);
    EXPECT_EQ(rec.first_free_episode(), 2);
    rec.begin_episode(episode_info(2, "synthetic", engine.config()));
    engine.begin_episode();
    FrameOptions o;
    o.every_steps = 1;
    for (int t = 0; t < 4; ++t) {
      const float s[3] = {0.1f * float(t), -0.2f, 0.6f};
      const double a[2] = {0.5, -0.25 * t};
      ASSERT_TRUE(rec.push(engine.step(s, a, false), 0.1 * t, true));
      FrameRow f;
      f.episode = 2;
      f.step = t;
      ASSERT_TRUE(encode_frame(test_image(t), o, f.jpeg, f.width, f.height));
      ASSERT_TRUE(rec.put_frame(std::move(f)));
    }
    engine.end_episode();
    rec.end_episode(2, "truncated", 0.5);
    ASSERT_TRUE(rec.close());
  }
  SessionStore store(path, OpenMode::kReadOnly);
  EXPECT_EQ(store.schema_version(), 3);
  EXPECT_EQ(store.meta("upgraded_from_format"), "2");
  EXPECT_EQ(store.meta("schema_version"), "3");
  EXPECT_EQ(store.verify(), "ok");
  EXPECT_EQ(store.episodes().size(), 3u);
  EXPECT_EQ(store.frame_count(), 4);
  const std::vector<StepRow> again = store.steps(1);
  ASSERT_EQ(again.size(), old_steps.size());
  for (std::size_t i = 0; i < again.size(); ++i) {
    EXPECT_EQ(again[i].record.state, old_steps[i].record.state);
    EXPECT_EQ(again[i].record.executed, old_steps[i].record.executed);
  }
  EXPECT_EQ(SessionReplay(path).size(), 16);
}

SessionErrorKind replay_error(const std::string& path, std::string* message) {
  try {
    SessionReplay replay(path);
  } catch (const SessionError& e) {
    *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << path << " opened for replay";
  return SessionErrorKind::kIo;
}

TEST(SessionFrames, ReplayRefusesBadFilesNamingTheProblemAndTheFix) {
  TempDir dir;
  std::string msg;
  EXPECT_EQ(replay_error(dir.file("none.cdsession"), &msg), SessionErrorKind::kNotFound);
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;

  const std::string text = dir.file("notes.cdsession");
  std::ofstream(text) << "not a session\n";
  EXPECT_EQ(replay_error(text, &msg), SessionErrorKind::kNotASession);
  EXPECT_NE(msg.find("choose a session file"), std::string::npos) << msg;

  const std::string other = dir.file("other.db");
  exec_sql(other, "CREATE TABLE t(x);");
  EXPECT_EQ(replay_error(other, &msg), SessionErrorKind::kNotASession);
  EXPECT_NE(msg.find("not a CubeDAgger session"), std::string::npos) << msg;

  const std::string newer = dir.file("newer.cdsession");
  write_session(newer, 1, 3, 1);
  exec_sql(newer, "PRAGMA user_version=9;");
  EXPECT_EQ(replay_error(newer, &msg), SessionErrorKind::kNewerVersion);
  EXPECT_NE(msg.find("Upgrade CubeDAgger Studio"), std::string::npos) << msg;

  const std::string corrupt = dir.file("corrupt.cdsession");
  write_session(corrupt, 2, 40, 1);
  {
    // Overwrite a page in the middle of the file (the steps' and frames' b-trees).
    std::fstream f(corrupt, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(std::streamoff(std::filesystem::file_size(corrupt) / 2));
    const std::string junk(8192, '\x5a');
    f.write(junk.data(), std::streamsize(junk.size()));
  }
  // The replay opens without reading the whole file: the damage is refused at open when it is
  // in what the open reads, else reported by the seek that reaches it, and always by the file
  // check the window runs in the background; the store's full open refuses the file.
  try {
    SessionReplay replay(corrupt);
    for (std::int64_t p = 0; p < replay.size(); ++p) replay.seek(p);
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kCorrupt) << e.what();
    EXPECT_NE(std::string(e.what()).find(corrupt), std::string::npos) << e.what();
  }
  SessionReplay::FileCheck check(corrupt);
  const std::string found = check.run();
  EXPECT_NE(found.rfind("ok", 0), 0u) << found;
  EXPECT_FALSE(found.empty());
  try {
    SessionStore store(corrupt, OpenMode::kReadOnly);
    ADD_FAILURE() << "the full open read a corrupt file";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kCorrupt) << e.what();
    EXPECT_NE(std::string(e.what()).find(".recover"), std::string::npos) << e.what();
  }

  const std::string empty = dir.file("empty.cdsession");
  { SessionStore store(empty, OpenMode::kReadWrite); }
  EXPECT_EQ(replay_error(empty, &msg), SessionErrorKind::kMismatch);
  EXPECT_NE(msg.find("holds no steps"), std::string::npos) << msg;
}

TEST(SessionFrames, TheFileCheckFindsNothingOnAGoodFileAndCanBeCancelled) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 2, 30, 3);
  EXPECT_EQ(SessionReplay::FileCheck(path).run(), "ok");
  SessionReplay::FileCheck cancelled(path);
  cancelled.cancel();
  EXPECT_EQ(cancelled.run(), "");  // cancelled: no verdict
}

TEST(SessionFrames, ADamagedFrameIsNamedWhenItIsShown) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  write_session(path, 1, 6, 1);
  exec_sql(path, "UPDATE frames SET jpeg = x'00112233' WHERE step = 3");
  SessionReplay replay(path);
  EXPECT_TRUE(replay.seek(2).has_frame);
  try {
    replay.seek(3);
    FAIL() << "a damaged frame was shown";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kCorrupt);
    EXPECT_NE(std::string(e.what()).find("step 3 of episode 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not a JPEG"), std::string::npos) << e.what();
  }
  SessionStore store(path, OpenMode::kReadOnly);
  EXPECT_NE(store.verify().find("the frame of step 3 of episode 0 fails its checksum"),
            std::string::npos)
      << store.verify();
}

}  // namespace
}  // namespace cubedagger::record
