#pragma once
// A session file with camera frames, written straight through SessionStore, for the tests of
// what reads one back (the replay's seeks in test_session_frames, the replay window in
// test_replay). No test framework here: the GTest and the QtTest suites both include it.

#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <string>

#include "cubedagger/record/frame_codec.hpp"
#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record::test {

/// What the session's steps and frames hold.
struct FramedSession {
  FramedSession(int k, int a, int s) : heads(k), action_dim(a), state_dim(s) {}
  int heads, action_dim, state_dim;
  /// Fills step s of episode e (sized heads, action_dim, state_dim); returns its reward.
  std::function<double(StepRecord& r, int e, int s)> step;
  /// The camera image kept at step s.
  std::function<cv::Mat(int s)> image;
  std::int64_t first_camera_frame = 0;  ///< step s keeps camera frame first_camera_frame + s
  /// The score each episode ends with.
  std::function<double(int e)> score = [](int) { return 0.0; };
  /// Called with the store before the one transaction commits (e.g. to add metadata).
  std::function<void(SessionStore&)> before_commit;
};

/// Writes `episodes` episodes of `steps` steps of `s` to a new file at `path` (the last episode
/// an agent-alone evaluation, "deploy"), a frame every `every` steps (0: none), closed clean.
/// False when a frame would not encode.
inline bool write_framed_session(const std::string& path, int episodes, int steps, int every,
                                 const FramedSession& s) {
  SessionStore store(path, OpenMode::kReadWrite);
  FrameOptions o;
  o.every_steps = every;
  store.begin_transaction();
  store.set_meta(kFrameOptionsKey, frame_options_json(o));
  StepRecord r;
  r.resize(s.heads, s.action_dim, s.state_dim);
  for (int e = 0; e < episodes; ++e) {
    EpisodeInfo info;
    info.episode = e;
    info.task = "pendulum";
    info.method = "C3";
    info.mode = e == episodes - 1 ? "deploy" : "teach";
    info.state_dim = s.state_dim;
    info.action_dim = s.action_dim;
    info.heads = s.heads;
    store.put_episode(info);
    for (int t = 0; t < steps; ++t) {
      const double reward = s.step(r, e, t);
      store.put_step(r, reward, true, 0);
      if (every <= 0 || t % every != 0) continue;
      FrameRow f;
      f.episode = e;
      f.step = t;
      f.camera_frame = s.first_camera_frame + t;
      if (!encode_frame(s.image(t), o, f.jpeg, f.width, f.height)) return false;
      store.put_frame(f);
    }
    store.end_episode(e, 0, "truncated", s.score(e));
  }
  if (s.before_commit) s.before_commit(store);
  store.commit();
  store.close_clean();
  return true;
}

}  // namespace cubedagger::record::test
